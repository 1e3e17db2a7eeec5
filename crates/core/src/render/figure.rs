//! Stick figures of arbitrary segments (a robot's links from a retargeted [`Trajectory`]),
//! rendered like the t2m skeletons of [`super::render_gif`]: the same camera following the root
//! from an oblique angle relative to the frame-0 facing, ground grid, shadows, side colours, and
//! a title (the embedded font of [`super::plot`]).
use super::{ground_grid, line, targets, write_gif, write_strip, Camera, RenderOptions, V};
use crate::robot::design::ros_to_hml;
use crate::robot::{Robot, Trajectory};
use anyhow::{ensure, Result};
use image::{Rgb, RgbImage};
use nalgebra::Vector3;
use plotters::prelude::*;
use std::path::Path;

/// A figure of points joined by segments, over time.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Points per frame, metres, y up (HumanML3D axes, as the joints of `render_gif`); every
    /// frame has one per entry of `parents`.
    pub frames: Vec<Vec<[f32; 3]>>,
    /// The point each point hangs from: a segment is drawn from each point to its parent.
    pub parents: Vec<Option<usize>>,
    /// Point names; a `left`/`right` prefix colours the segment to the point blue/red.
    pub names: Vec<String>,
    /// The point the camera follows.
    pub root: usize,
    /// Facing direction at frame 0 (y up; the camera azimuth is relative to it).
    pub facing: [f32; 3],
    /// Frames per second.
    pub fps: f32,
    /// Drawn at the top left of every frame (empty: none).
    pub title: String,
}

impl Figure {
    /// Every link of `robot` (not only the mapped ones) at its FK position in each frame of
    /// `traj` (REP 103, z up, turned into the renders' y up), a segment from each to its parent
    /// link; facing the root link's x axis at frame 0.
    pub fn from_robot(robot: &Robot, traj: &Trajectory, title: &str) -> Result<Figure> {
        ensure!(!traj.frames.is_empty(), "the trajectory has no frames");
        ensure!(
            traj.joint_names == robot.joint_names,
            "the trajectory's joints are not the robot's"
        );
        let mut poses = Vec::new();
        let hml = |p: Vector3<f64>| ros_to_hml([p.x as f32, p.y as f32, p.z as f32]);
        let frames = traj
            .frames
            .iter()
            .map(|f| {
                robot.forward_kinematics(&f.root.isometry(), &f.positions, &mut poses);
                poses.iter().map(|p| hml(p.translation.vector)).collect()
            })
            .collect();
        let facing = hml(traj.frames[0].root.isometry().rotation * Vector3::x());
        Ok(Figure {
            frames,
            parents: robot.links.iter().map(|l| l.parent).collect(),
            names: robot.links.iter().map(|l| l.name.clone()).collect(),
            root: 0,
            facing,
            fps: traj.fps as f32,
            title: title.to_string(),
        })
    }

    fn check(&self) -> Result<()> {
        let n = self.parents.len();
        ensure!(!self.frames.is_empty(), "the figure has no frames");
        ensure!(
            self.names.len() == n && self.root < n,
            "the figure's names or root do not match its points"
        );
        ensure!(
            self.parents.iter().all(|p| p.is_none_or(|p| p < n)),
            "a parent index is out of range"
        );
        ensure!(
            self.frames.iter().all(|f| f.len() == n),
            "every frame needs one position per point"
        );
        ensure!(
            self.frames
                .iter()
                .flatten()
                .flatten()
                .all(|x| x.is_finite()),
            "the figure contains NaN or infinite values"
        );
        ensure!(self.fps > 0.0, "fps must be positive");
        Ok(())
    }

    fn point(&self, t: usize, i: usize) -> V {
        V::from(self.frames[t][i])
    }

    /// Frames rendered every `o.frame_step`-th.
    fn render(&self, o: &RenderOptions) -> Result<Vec<RgbImage>> {
        self.check()?;
        let f = V::from(self.facing);
        let heading = if f.x.hypot(f.z) > 1e-6 {
            f.x.atan2(f.z).to_degrees()
        } else {
            0.0
        };
        let o = RenderOptions {
            azimuth_deg: o.azimuth_deg + heading,
            ..o.clone()
        };
        let t = self.frames.len();
        let roots: Vec<V> = (0..t).map(|f| self.point(f, self.root)).collect();
        let tg = targets(&roots, self.fps);
        Ok((0..t)
            .step_by(o.frame_step.max(1))
            .map(|f| self.draw(f, tg[f], &o))
            .collect())
    }

    fn draw(&self, t: usize, target: V, o: &RenderOptions) -> RgbImage {
        let mut img = RgbImage::from_pixel(o.width, o.height, Rgb([246, 246, 242]));
        let cam = Camera::new(target, o);
        ground_grid(&mut img, &cam, target);
        let segs: Vec<(usize, usize)> = (self.parents.iter().enumerate())
            .filter_map(|(i, p)| p.map(|p| (p, i)))
            .collect();
        // Shadow on the ground.
        for &(p, i) in &segs {
            let (a, b) = (self.point(t, p), self.point(t, i));
            let (a, b) = (V::new(a.x, 0.0, a.z), V::new(b.x, 0.0, b.z));
            if let (Some(pa), Some(pb)) = (cam.project(a), cam.project(b)) {
                line(
                    &mut img,
                    (pa.0, pa.1),
                    (pb.0, pb.1),
                    [215, 215, 210],
                    3.0,
                    1.0,
                );
            }
        }
        // Segments, far first, coloured by side as the t2m skeleton's bones.
        let mut order: Vec<(f32, usize, usize)> = segs
            .iter()
            .filter_map(|&(p, i)| {
                let m = (self.point(t, p) + self.point(t, i)) * 0.5;
                cam.project(m).map(|q| (q.2, p, i))
            })
            .collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0));
        let scale = o.height as f32 / 240.0;
        for (_, p, i) in order {
            let c = if self.names[i].starts_with("left") {
                [40, 90, 200]
            } else if self.names[i].starts_with("right") {
                [200, 50, 50]
            } else {
                [60, 60, 60]
            };
            if let (Some(a), Some(b)) =
                (cam.project(self.point(t, p)), cam.project(self.point(t, i)))
            {
                line(&mut img, (a.0, a.1), (b.0, b.1), c, 3.0 * scale, 1.0);
            }
        }
        if !self.title.is_empty() {
            title(&mut img, &self.title, scale);
        }
        img
    }
}

/// `text` at the top left, dark grey.
fn title(img: &mut RgbImage, text: &str, scale: f32) {
    super::plot::register_font();
    let (w, h) = img.dimensions();
    let buf: &mut [u8] = img;
    let root = BitMapBackend::with_buffer(buf, (w, h)).into_drawing_area();
    let style = ("sans-serif", 14.0 * scale as f64)
        .into_font()
        .color(&RGBColor(60, 60, 60));
    let m = (5.0 * scale) as i32;
    // Text is decoration: a failure to draw it leaves the frame as it is.
    let _ = root.draw_text(text, &style, (m, m));
    let _ = root.present();
}

/// Renders an animated GIF of `fig` (every `opts.frame_step`-th frame) to `path` (written to a
/// temp file, then renamed).
pub fn render_figure_gif(fig: &Figure, path: &Path, opts: &RenderOptions) -> Result<()> {
    write_gif(fig.render(opts)?, fig.fps, path, opts)
}

/// A PNG of `fig`: `opts.strip_frames` frames spread over the motion side by side (or one frame,
/// `frame`, when given).
pub fn render_figure_png(
    fig: &Figure,
    path: &Path,
    opts: &RenderOptions,
    frame: Option<usize>,
) -> Result<()> {
    let o = RenderOptions {
        frame_step: 1,
        ..opts.clone()
    };
    write_strip(&fig.render(&o)?, path, &o, frame)
}
