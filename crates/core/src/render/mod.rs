//! Stick-figure renders of joint motions `[T, J, 3]` (metres, y up): a perspective camera
//! following the root from an oblique angle, a ground grid with the figure's shadow, bones
//! coloured by side and feet coloured by ground contact. GIF animations and PNG contact
//! strips, drawn with our own line rasteriser on `image` buffers (no fonts); training curves as
//! charts in [`plot`]. Robots (any URDF's links, from a retargeted trajectory) as stick figures
//! of segments in [`figure`], with the same camera, ground and colours.
pub mod figure;
pub mod plot;

use crate::eval::physical;
use crate::motion::skeleton::Skeleton;
use anyhow::{bail, ensure, Context, Result};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, Rgb, RgbImage, RgbaImage};
use nalgebra::Vector3;
use ndarray::ArrayView3;
use std::path::Path;

/// Feet count as in contact below this height: the physical metrics' contact height
/// ([`physical::CONTACT_HEIGHT_M`]), so a green foot is one the skate metric counts.
pub const CONTACT_HEIGHT_M: f32 = physical::CONTACT_HEIGHT_M as f32;
/// ... and below this horizontal speed (the skate metric's, [`physical::SKATE_SPEED_M_S`]).
pub const CONTACT_SPEED_M_S: f32 = physical::SKATE_SPEED_M_S as f32;

/// How to render.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Render every `frame_step`-th frame.
    pub frame_step: usize,
    /// Camera azimuth around the figure, degrees (0 = in front, looking at its face at frame 0).
    pub azimuth_deg: f32,
    /// Camera elevation, degrees.
    pub elevation_deg: f32,
    /// Camera distance from the target, metres.
    pub distance_m: f32,
    /// Vertical field of view, degrees.
    pub fov_deg: f32,
    /// Frames in a PNG strip (1 = a single frame).
    pub strip_frames: usize,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 240,
            height: 240,
            frame_step: 2,
            azimuth_deg: 35.0,
            elevation_deg: 20.0,
            distance_m: 3.3,
            fov_deg: 40.0,
            strip_frames: 5,
        }
    }
}

type V = Vector3<f32>;

struct Camera {
    eye: V,
    right: V,
    up: V,
    fwd: V,
    focal_px: f32,
    cx: f32,
    cy: f32,
}

impl Camera {
    fn new(target: V, o: &RenderOptions) -> Camera {
        let (az, el) = (o.azimuth_deg.to_radians(), o.elevation_deg.to_radians());
        let off = V::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos()) * o.distance_m;
        let eye = target + off;
        let fwd = (target - eye).normalize();
        let right = fwd.cross(&V::y()).normalize();
        let up = right.cross(&fwd);
        let focal_px = 0.5 * o.height as f32 / (0.5 * o.fov_deg.to_radians()).tan();
        Camera {
            eye,
            right,
            up,
            fwd,
            focal_px,
            cx: 0.5 * o.width as f32,
            cy: 0.5 * o.height as f32,
        }
    }
    /// Pixel position and depth; `None` behind the camera.
    fn project(&self, p: V) -> Option<(f32, f32, f32)> {
        let d = p - self.eye;
        let z = d.dot(&self.fwd);
        if z < 0.05 {
            return None;
        }
        let x = self.cx + self.focal_px * d.dot(&self.right) / z;
        let y = self.cy - self.focal_px * d.dot(&self.up) / z;
        Some((x, y, z))
    }
}

fn blend(img: &mut RgbImage, x: i32, y: i32, c: [u8; 3], a: f32) {
    if x < 0 || y < 0 || x >= img.width() as i32 || y >= img.height() as i32 {
        return;
    }
    let px = img.get_pixel_mut(x as u32, y as u32);
    for (p, &ck) in px.0.iter_mut().zip(&c) {
        *p = (*p as f32 * (1.0 - a) + ck as f32 * a).round() as u8;
    }
}

/// A line of `width` pixels with soft edges.
fn line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), c: [u8; 3], width: f32, alpha: f32) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let r = 0.5 * width;
    let (x0, x1) = (a.0.min(b.0) - r - 1.0, a.0.max(b.0) + r + 1.0);
    let (y0, y1) = (a.1.min(b.1) - r - 1.0, a.1.max(b.1) + r + 1.0);
    let (w, h) = (img.width() as f32, img.height() as f32);
    if x1 < 0.0 || y1 < 0.0 || x0 > w || y0 > h {
        return;
    }
    for y in (y0.max(0.0) as i32)..=(y1.min(h - 1.0) as i32) {
        for x in (x0.max(0.0) as i32)..=(x1.min(w - 1.0) as i32) {
            let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
            let t = if len2 > 1e-9 {
                (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (qx, qy) = (a.0 + t * dx - px, a.1 + t * dy - py);
            let d = (qx * qx + qy * qy).sqrt();
            let cov = (r + 0.5 - d).clamp(0.0, 1.0);
            if cov > 0.0 {
                blend(img, x, y, c, cov * alpha);
            }
        }
    }
}

/// A 1-pixel line without anti-aliasing (DDA).
fn hard_line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), c: Rgb<u8>) {
    let n = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as i32;
    for k in 0..=n {
        let u = k as f32 / n as f32;
        let (x, y) = (a.0 + (b.0 - a.0) * u, a.1 + (b.1 - a.1) * u);
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, c);
        }
    }
}

fn disc(img: &mut RgbImage, p: (f32, f32), r: f32, c: [u8; 3]) {
    line(img, p, p, c, 2.0 * r, 1.0);
}

/// Which foot joints touch the ground in each frame (height and horizontal speed below the
/// contact thresholds).
pub fn foot_contacts(joints: ArrayView3<f32>, skel: &Skeleton) -> Vec<[bool; 4]> {
    let t = joints.shape()[0];
    let feet = skel.feet();
    (0..t)
        .map(|f| {
            let mut c = [false; 4];
            for (k, &j) in feet.iter().enumerate() {
                let g = if f + 1 < t {
                    f + 1
                } else {
                    f.saturating_sub(1)
                };
                let dx = joints[[g, j, 0]] - joints[[f, j, 0]];
                let dz = joints[[g, j, 2]] - joints[[f, j, 2]];
                let v = (dx * dx + dz * dz).sqrt() * skel.fps;
                c[k] = joints[[f, j, 1]] < CONTACT_HEIGHT_M && v < CONTACT_SPEED_M_S;
            }
            c
        })
        .collect()
}

fn joint(j: &ArrayView3<f32>, t: usize, i: usize) -> V {
    V::new(j[[t, i, 0]], j[[t, i, 1]], j[[t, i, 2]])
}

/// Camera targets at chest height: a lazy follow of the root (still while the root stays
/// within a dead zone, so in-place motions get a fixed camera and small GIFs), then smoothed.
fn targets(roots: &[V], fps: f32) -> Vec<V> {
    let t = roots.len();
    let dead_m = 0.5;
    let mut raw = Vec::with_capacity(t);
    let r0 = roots[0];
    let mut c = V::new(r0.x, 0.0, r0.z);
    for &r in roots {
        let d = V::new(r.x, 0.0, r.z) - c;
        if d.norm() > dead_m {
            c += d * (1.0 - dead_m / d.norm());
        }
        raw.push(c);
    }
    let w = fps as usize / 2;
    (0..t)
        .map(|f| {
            let (a, b) = (f.saturating_sub(w), (f + w + 1).min(t));
            let s: V = raw[a..b].iter().sum::<V>() / (b - a) as f32;
            V::new(s.x, 0.8, s.z)
        })
        .collect()
}

/// Ground grid, 0.5 m spacing, within 5 m of the target.
fn ground_grid(img: &mut RgbImage, cam: &Camera, target: V) {
    let step = 0.5f32;
    let reach = 5.0f32;
    let gx = (target.x / step).round() * step;
    let gz = (target.z / step).round() * step;
    let n = (reach / step) as i32;
    for k in -n..=n {
        for dir in 0..2 {
            let off = k as f32 * step;
            let (a, b) = if dir == 0 {
                (
                    V::new(gx + off, 0.0, gz - reach),
                    V::new(gx + off, 0.0, gz + reach),
                )
            } else {
                (
                    V::new(gx - reach, 0.0, gz + off),
                    V::new(gx + reach, 0.0, gz + off),
                )
            };
            // Split into pieces so lines near the camera clip cleanly.
            let pieces = 20;
            for s in 0..pieces {
                let p = a + (b - a) * (s as f32 / pieces as f32);
                let q = a + (b - a) * ((s + 1) as f32 / pieces as f32);
                let mid = (p + q) * 0.5;
                // Hard one-colour grid lines: few colours keep GIFs small.
                if (mid - V::new(target.x, 0.0, target.z)).norm() > reach {
                    continue;
                }
                if let (Some(pp), Some(qq)) = (cam.project(p), cam.project(q)) {
                    hard_line(img, (pp.0, pp.1), (qq.0, qq.1), Rgb([200, 200, 192]));
                }
            }
        }
    }
}

/// Render frame `t` with the camera aimed at `target`.
fn draw(
    joints: &ArrayView3<f32>,
    skel: &Skeleton,
    t: usize,
    target: V,
    contacts: &[bool; 4],
    o: &RenderOptions,
) -> RgbImage {
    let mut img = RgbImage::from_pixel(o.width, o.height, Rgb([246, 246, 242]));
    let cam = Camera::new(target, o);
    ground_grid(&mut img, &cam, target);
    // Shadow on the ground.
    let nj = joints.shape()[1];
    for i in 1..nj {
        let p = skel.parents[i].unwrap();
        let (a, b) = (joint(joints, t, p), joint(joints, t, i));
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
    // Bones, far first.
    let side = |i: usize| -> [u8; 3] {
        let name = skel.joint_names[i];
        if name.starts_with("left") {
            [40, 90, 200]
        } else if name.starts_with("right") {
            [200, 50, 50]
        } else {
            [60, 60, 60]
        }
    };
    let mut bones: Vec<(f32, usize)> = (1..nj)
        .filter_map(|i| {
            let p = skel.parents[i].unwrap();
            let m = (joint(joints, t, p) + joint(joints, t, i)) * 0.5;
            cam.project(m).map(|q| (q.2, i))
        })
        .collect();
    bones.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    let scale = o.height as f32 / 240.0;
    for (_, i) in bones {
        let p = skel.parents[i].unwrap();
        if let (Some(a), Some(b)) = (
            cam.project(joint(joints, t, p)),
            cam.project(joint(joints, t, i)),
        ) {
            line(&mut img, (a.0, a.1), (b.0, b.1), side(i), 3.0 * scale, 1.0);
        }
    }
    // Head.
    if let Some(hi) = skel.joint_index("head") {
        if let Some(h) = cam.project(joint(joints, t, hi)) {
            disc(&mut img, (h.0, h.1), 4.0 * scale, [60, 60, 60]);
        }
    }
    // Feet by contact: green planted, orange in the air.
    for (k, &j) in skel.feet().iter().enumerate() {
        if let Some(q) = cam.project(joint(joints, t, j)) {
            // A foot (ankle + toe) is planted when its toe joint (the metrics' foot) touches.
            let c = if contacts[k | 1] {
                [30, 170, 60]
            } else {
                [245, 150, 20]
            };
            disc(&mut img, (q.0, q.1), 3.2 * scale, c);
        }
    }
    img
}

fn check(joints: &ArrayView3<f32>) -> Result<&'static Skeleton> {
    let sh = joints.shape();
    ensure!(
        sh.len() == 3 && sh[2] == 3 && sh[0] >= 1,
        "expected joints [T, J, 3], got {:?}",
        sh
    );
    let Some(skel) = Skeleton::for_num_joints(sh[1]) else {
        bail!("no skeleton with {} joints (t2m has 22, KIT 21)", sh[1]);
    };
    ensure!(
        joints.iter().all(|x| x.is_finite()),
        "joints contain NaN or infinite values"
    );
    Ok(skel)
}

fn frames(joints: &ArrayView3<f32>, o: &RenderOptions) -> Result<(Vec<RgbImage>, f32)> {
    let skel = check(joints)?;
    let t = joints.shape()[0];
    // Camera azimuth relative to the figure's frame-0 facing.
    let fj = skel.face_joints;
    let across = (joint(joints, 0, fj[0]) - joint(joints, 0, fj[1]))
        + (joint(joints, 0, fj[2]) - joint(joints, 0, fj[3]));
    let f = V::y().cross(&across);
    let heading = f.x.atan2(f.z).to_degrees();
    let o = RenderOptions {
        azimuth_deg: o.azimuth_deg + heading,
        ..o.clone()
    };
    let roots: Vec<V> = (0..t).map(|f| joint(joints, f, 0)).collect();
    let tg = targets(&roots, skel.fps);
    let contacts = foot_contacts(*joints, skel);
    let imgs = (0..t)
        .step_by(o.frame_step.max(1))
        .map(|f| draw(joints, skel, f, tg[f], &contacts[f], &o))
        .collect();
    Ok((imgs, skel.fps))
}

/// Render an animated GIF of `joints` `[T, J, 3]` (t2m or KIT) to `path` (written to a temp
/// file, then renamed).
pub fn render_gif(joints: ArrayView3<f32>, path: &Path, opts: &RenderOptions) -> Result<()> {
    let (imgs, fps) = frames(&joints, opts)?;
    write_gif(imgs, fps, path, opts)
}

/// Encodes frames rendered every `opts.frame_step`-th of a motion at `fps` as a looping GIF.
fn write_gif(imgs: Vec<RgbImage>, fps: f32, path: &Path, opts: &RenderOptions) -> Result<()> {
    let delay_ms = (1000.0 * opts.frame_step.max(1) as f32 / fps).round() as u32;
    let tmp = tmp_path(path);
    let res = (|| -> Result<()> {
        let file = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))?;
        let mut enc = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
        enc.set_repeat(Repeat::Infinite)?;
        // Each frame after the first only carries the rectangle that changed (GIF frames
        // are drawn over the previous one), which keeps fixed-camera renders small.
        let mut prev: Option<RgbImage> = None;
        for img in imgs {
            let (x0, y0, x1, y1) = match &prev {
                None => (0, 0, img.width(), img.height()),
                Some(p) => changed_rect(p, &img),
            };
            let sub = image::imageops::crop_imm(&img, x0, y0, x1 - x0, y1 - y0).to_image();
            let rgba: RgbaImage = image::DynamicImage::ImageRgb8(sub).to_rgba8();
            enc.encode_frame(Frame::from_parts(
                rgba,
                x0,
                y0,
                Delay::from_numer_denom_ms(delay_ms, 1),
            ))
            .with_context(|| format!("encoding {}", path.display()))?;
            prev = Some(img);
        }
        Ok(())
    })();
    finish(res, &tmp, path)
}

/// Render a PNG: `opts.strip_frames` frames spread over the motion side by side (or one
/// frame, `frame`, when given).
pub fn render_png(
    joints: ArrayView3<f32>,
    path: &Path,
    opts: &RenderOptions,
    frame: Option<usize>,
) -> Result<()> {
    let o = RenderOptions {
        frame_step: 1,
        ..opts.clone()
    };
    let (imgs, _) = frames(&joints, &o)?;
    write_strip(&imgs, path, &o, frame)
}

/// Writes `opts.strip_frames` of `imgs` (one per frame of the motion) side by side, or frame
/// `frame`, as a PNG.
fn write_strip(
    imgs: &[RgbImage],
    path: &Path,
    o: &RenderOptions,
    frame: Option<usize>,
) -> Result<()> {
    let t = imgs.len();
    let picks: Vec<usize> = match frame {
        Some(f) => {
            ensure!(f < t, "frame {f} out of range (the motion has {t} frames)");
            vec![f]
        }
        None => {
            let k = o.strip_frames.clamp(1, t);
            (0..k)
                .map(|i| if k == 1 { t / 2 } else { i * (t - 1) / (k - 1) })
                .collect()
        }
    };
    let mut sheet = RgbImage::new(o.width * picks.len() as u32, o.height);
    for (k, &f) in picks.iter().enumerate() {
        image::imageops::replace(&mut sheet, &imgs[f], (k as u32 * o.width) as i64, 0);
    }
    let tmp = tmp_path(path);
    let res = sheet
        .save_with_format(&tmp, image::ImageFormat::Png)
        .with_context(|| format!("cannot write {}", tmp.display()));
    finish(res, &tmp, path)
}

/// Bounding box `[x0, x1) x [y0, y1)` of the pixels that differ (at least 1x1).
fn changed_rect(a: &RgbImage, b: &RgbImage) -> (u32, u32, u32, u32) {
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    for (x, y, p) in b.enumerate_pixels() {
        if a.get_pixel(x, y) != p {
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x + 1);
            y1 = y1.max(y + 1);
        }
    }
    if x1 == 0 {
        (0, 0, 1, 1)
    } else {
        (x0, y0, x1, y1)
    }
}

fn tmp_path(path: &Path) -> std::path::PathBuf {
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

fn finish(res: Result<()>, tmp: &Path, path: &Path) -> Result<()> {
    match res {
        Ok(()) => {
            std::fs::rename(tmp, path).with_context(|| format!("cannot write {}", path.display()))
        }
        Err(e) => {
            let _ = std::fs::remove_file(tmp);
            Err(e)
        }
    }
}
