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
