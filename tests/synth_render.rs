//! Stick-figure renders and the `synth` / `render` command lines.
use image::AnimationDecoder;
use ndarray::{stack, Axis};
use rand::SeedableRng;
use reindiffuse::motion::skeleton::T2M;
use reindiffuse::render::{foot_contacts, render_gif, render_png, RenderOptions};
use reindiffuse::synth::{generate_family, Family};
use std::process::Command;

fn walk() -> ndarray::Array3<f32> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    generate_family(Family::Walk, &mut rng).joints
}

#[test]
fn gif_and_png_show_the_figure_with_contact_colours() {
    let j = walk();
    let t = j.shape()[0];
    let tmp = tempfile::tempdir().unwrap();
    let o = RenderOptions {
        width: 120,
        height: 100,
        frame_step: 3,
        ..Default::default()
    };
    let gif = tmp.path().join("w.gif");
    render_gif(j.view(), &gif, &o).unwrap();
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    let frames = dec.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), t.div_ceil(3));
    assert_eq!(frames[0].buffer().dimensions(), (120, 100));

    let png = tmp.path().join("w.png");
    render_png(j.view(), &png, &o, None).unwrap();
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (120 * o.strip_frames as u32, 100));
    // Planted (green) and swinging (orange) feet both appear during a walk; bones of both sides.
    let has = |c: [u8; 3]| img.pixels().any(|p| p.0 == c);
    assert!(has([30, 170, 60]) && has([245, 150, 20]));
    assert!(has([40, 90, 200]) && has([200, 50, 50]));
    // Contacts agree with the generator: a planted toe sits on the ground.
    let c = foot_contacts(j.view(), &T2M);
    for (f, cf) in c.iter().enumerate() {
        if cf[1] {
            assert!(j[[f, 10, 1]] < 0.05);
        }
    }
    assert!(render_png(j.view(), &png, &o, Some(t)).is_err());
    assert!(leftover_free(tmp.path()));
}

fn leftover_free(dir: &std::path::Path) -> bool {
    std::fs::read_dir(dir)
        .unwrap()
        .all(|e| !e.unwrap().file_name().to_string_lossy().contains(".tmp-"))
}

#[test]
fn cli_renders_batches_and_reports_bad_input() {
    let bin = env!("CARGO_BIN_EXE_reindiffuse");
    let tmp = tempfile::tempdir().unwrap();
    let j = walk();
    let batch = stack(Axis(0), &[j.view(), j.view()]).unwrap().into_dyn();
    let path = tmp.path().join("batch.npy");
    reindiffuse::motion::io::write_npy(&path, &batch).unwrap();
    let out = tmp.path().join("b.png");
    let ok = Command::new(bin)
        .args([
            "render",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--index",
            "1",
            "--frame",
            "3",
        ])
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(out.exists());
    let bad = Command::new(bin)
        .args([
            "render",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--index"));
    let bad = Command::new(bin)
        .args([
            "render",
            path.to_str().unwrap(),
            "-o",
            "x.bmp",
            "--index",
            "0",
        ])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&bad.stderr).contains(".gif or .png"));

    let corpus = tmp.path().join("c");
    let bad = Command::new(bin)
        .args([
            "synth",
            "--out",
            corpus.to_str().unwrap(),
            "--count",
            "3",
            "--families",
            "walk,fly",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown family 'fly'"));
    assert!(!corpus.exists());
    let bad = Command::new(bin)
        .args(["synth", "--out", corpus.to_str().unwrap(), "--count", "0"])
        .output()
        .unwrap();
    assert!(!bad.status.success() && !corpus.exists());
    let ok = Command::new(bin)
        .args([
            "synth",
            "--out",
            corpus.to_str().unwrap(),
            "--count",
            "3",
            "--seed",
            "2",
            "--families",
            "squat",
        ])
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(corpus.join("new_joint_vecs/000002.npy").exists());
    let again = Command::new(bin)
        .args(["synth", "--out", corpus.to_str().unwrap(), "--count", "3"])
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert!(leftover_free(tmp.path()));
}

/// Arbitrary segments (a robot's links): a GIF frame per `frame_step`, the title drawn at the top
/// left, the segments coloured by side; inconsistent figures are refused.
#[test]
fn figures_of_segments_render_with_a_title() {
    use reindiffuse::render::figure::{render_figure_gif, render_figure_png, Figure};
    // A pelvis swaying sideways with two legs hanging from it, at 50 Hz.
    let frames: Vec<Vec<[f32; 3]>> = (0..50)
        .map(|f| {
            let x = 0.1 * (f as f32 * 0.2).sin();
            vec![[x, 0.8, 0.0], [x + 0.1, 0.0, 0.0], [x - 0.1, 0.0, 0.0]]
        })
        .collect();
    let fig = Figure {
        frames,
        parents: vec![None, Some(0), Some(0)],
        names: vec!["pelvis".into(), "left_leg".into(), "right_leg".into()],
        root: 0,
        facing: [0.0, 0.0, 1.0],
        fps: 50.0,
        title: "Unitree G1".into(),
    };
    let tmp = tempfile::tempdir().unwrap();
    let o = RenderOptions {
        frame_step: 5,
        ..Default::default()
    };
    let gif = tmp.path().join("f.gif");
    render_figure_gif(&fig, &gif, &o).unwrap();
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    let frames: Vec<_> = dec.into_frames().collect::<Result<_, _>>().unwrap();
    assert_eq!(frames.len(), 10);
    let img = frames[0].buffer();
    let count = |x0: u32, x1: u32, y0: u32, y1: u32, p: &dyn Fn(&image::Rgba<u8>) -> bool| {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| p(img.get_pixel(x, y)))
            .count()
    };
    let dark = |p: &image::Rgba<u8>| p[0] < 120 && p[1] < 120 && p[2] < 120;
    assert!(count(0, 120, 0, 24, &dark) > 20, "no title");
    let blue = |p: &image::Rgba<u8>| p[2] > 150 && p[0] < 100;
    let red = |p: &image::Rgba<u8>| p[0] > 150 && p[2] < 100;
    let (w, h) = img.dimensions();
    assert!(count(0, w, 24, h, &blue) > 10 && count(0, w, 24, h, &red) > 10);
    let png = tmp.path().join("f.png");
    render_figure_png(&fig, &png, &o, None).unwrap();
    assert_eq!(image::open(&png).unwrap().width(), 5 * o.width);
    let bad = Figure {
        parents: vec![None, Some(0), Some(7)],
        ..fig.clone()
    };
    assert!(render_figure_gif(&bad, &gif, &o).is_err());
    let short = Figure {
        names: vec!["pelvis".into()],
        ..fig
    };
    assert!(render_figure_png(&short, &png, &o, None).is_err());
}
