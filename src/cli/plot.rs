//! A dependency-light loss-curve PNG (log-scale y, raw loss in light grey, a moving average in blue).
use anyhow::Context;
use image::{Rgb, RgbImage};
use std::path::Path;

const W: u32 = 800;
const H: u32 = 450;
const M: i64 = 40;

fn line(img: &mut RgbImage, (x0, y0): (i64, i64), (x1, y1): (i64, i64), c: Rgb<u8>) {
    let n = (x1 - x0).abs().max((y1 - y0).abs()).max(1);
    for i in 0..=n {
        let x = x0 + (x1 - x0) * i / n;
        let y = y0 + (y1 - y0) * i / n;
        if x >= 0 && y >= 0 && (x as u32) < W && (y as u32) < H {
            img.put_pixel(x as u32, y as u32, c);
        }
    }
}

/// Draws `(step, loss)` points to `path` (written to a temp file, then renamed).
pub fn loss_curve_png(points: &[(f64, f64)], path: &Path) -> anyhow::Result<()> {
    let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
    let black = Rgb([0, 0, 0]);
    line(&mut img, (M, M), (M, H as i64 - M), black);
    line(
        &mut img,
        (M, H as i64 - M),
        (W as i64 - M, H as i64 - M),
        black,
    );
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.1 > 0.0 && p.1.is_finite())
        .map(|&(s, l)| (s, l.log10()))
        .collect();
    if pts.len() >= 2 {
        let (x0, x1) = (pts[0].0, pts[pts.len() - 1].0.max(pts[0].0 + 1.0));
        let (ylo, yhi) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let yhi = if yhi - ylo < 1e-9 { ylo + 1.0 } else { yhi };
        // Decade grid lines.
        for d in (ylo.floor() as i64)..=(yhi.ceil() as i64) {
            let y =
                H as i64 - M - ((d as f64 - ylo) / (yhi - ylo) * (H as i64 - 2 * M) as f64) as i64;
            if y > M && y < H as i64 - M {
                line(&mut img, (M, y), (W as i64 - M, y), Rgb([220, 220, 220]));
            }
        }
        let px = |(s, l): (f64, f64)| {
            (
                M + ((s - x0) / (x1 - x0) * (W as i64 - 2 * M) as f64) as i64,
                H as i64 - M - ((l - ylo) / (yhi - ylo) * (H as i64 - 2 * M) as f64) as i64,
            )
        };
        for w in pts.windows(2) {
            line(&mut img, px(w[0]), px(w[1]), Rgb([180, 180, 180]));
        }
        let k = (pts.len() / 50).max(1);
        let smooth: Vec<(f64, f64)> = (0..pts.len())
            .map(|i| {
                let lo = i.saturating_sub(k);
                let hi = (i + k + 1).min(pts.len());
                (
                    pts[i].0,
                    pts[lo..hi].iter().map(|p| p.1).sum::<f64>() / (hi - lo) as f64,
                )
            })
            .collect();
        for w in smooth.windows(2) {
            line(&mut img, px(w[0]), px(w[1]), Rgb([20, 60, 200]));
        }
    }
    let tmp = path.with_extension("tmp.png");
    img.save(&tmp)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}
