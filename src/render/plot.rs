//! Training curves as PNG charts (plotters): title, labelled axes with values, a legend; the raw
//! per-step values in light grey under their moving average. The font (DejaVu Sans Mono, Bitstream
//! Vera licence, `assets/fonts/`) is embedded so a chart needs nothing from the system.
use anyhow::Context;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

const SIZE_PX: (u32, u32) = (900, 500);
/// Steps in the moving average drawn over the raw values.
pub const SMOOTHING_STEPS: usize = 50;
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSansMono.ttf");

/// What a chart shows.
#[derive(Debug, Clone, Copy)]
pub struct Chart<'a> {
    pub title: &'a str,
    /// Axis labels, with units.
    pub x_label: &'a str,
    pub y_label: &'a str,
    /// Logarithmic y axis (losses); non-positive values are left out.
    pub log_y: bool,
}

/// Registers the embedded font as plotters' `sans-serif` (once per process).
pub(crate) fn register_font() {
    static REGISTER: std::sync::Once = std::sync::Once::new();
    REGISTER.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the embedded font does not parse"));
    });
}

/// `(x, y)` points of one quantity, drawn raw and as their moving average.
pub fn curve_png(points: &[(f64, f64)], chart: &Chart, path: &Path) -> anyhow::Result<()> {
    register_font();
    let pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite() && (!chart.log_y || p.1 > 0.0))
        .collect();
    let (w, h) = SIZE_PX;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE_PX).into_drawing_area();
        let x = span(pts.iter().map(|p| p.0), false);
        let y = span(pts.iter().map(|p| p.1), chart.log_y);
        let smooth = moving_average(&pts, SMOOTHING_STEPS);
        if chart.log_y {
            draw(&root, chart, x, y.log_scale(), &pts, &smooth)
        } else {
            draw(&root, chart, x, y, &pts, &smooth)
        }
        .map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.display()))?;
        root.present()
            .map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.display()))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).context("chart buffer size")?;
    crate::motion::io::write_atomic_with(path, |wr| {
        img.write_to(wr, image::ImageFormat::Png)
            .context("encoding PNG")?;
        Ok(())
    })
    .with_context(|| format!("writing {}", path.display()))
}

fn draw<Y>(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    chart: &Chart,
    x: Range<f64>,
    y: Y,
    raw: &[(f64, f64)],
    smooth: &[(f64, f64)],
) -> Result<(), Box<dyn std::error::Error>>
where
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    root.fill(&WHITE)?;
    let mut c = ChartBuilder::on(root)
        .caption(chart.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(x, y)?;
    c.configure_mesh()
        .x_desc(chart.x_label)
        .x_label_formatter(&|x| format!("{x}"))
        .y_desc(chart.y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let grey = RGBColor(190, 190, 190);
    c.draw_series(LineSeries::new(raw.iter().copied(), &grey))?
        .label("per step")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey));
    let blue = RGBColor(31, 119, 180);
    c.draw_series(LineSeries::new(
        smooth.iter().copied(),
        blue.stroke_width(2),
    ))?
    .label(format!("mean of {SMOOTHING_STEPS} steps"))
    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2)));
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

/// A non-empty range covering `v` with a 5 % margin (a factor on a log axis).
fn span(v: impl Iterator<Item = f64>, log: bool) -> Range<f64> {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if !lo.is_finite() {
        return if log { 0.1..1.0 } else { 0.0..1.0 };
    }
    if log {
        let (lo, hi) = (lo.ln(), hi.ln().max(lo.ln() + 1e-3));
        let m = 0.05 * (hi - lo);
        (lo - m).exp()..(hi + m).exp()
    } else {
        let hi = hi.max(lo + 1e-9);
        let m = 0.05 * (hi - lo);
        lo - m..hi + m
    }
}

/// The mean of each point and the `n - 1` before it (fewer at the start).
fn moving_average(pts: &[(f64, f64)], n: usize) -> Vec<(f64, f64)> {
    let mut sum = 0.0;
    pts.iter()
        .enumerate()
        .map(|(i, &(x, y))| {
            sum += y;
            if i >= n {
                sum -= pts[i - n].1;
            }
            (x, sum / (i + 1).min(n) as f64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_is_a_png_with_ink_where_the_axes_and_the_title_are() {
        let dir = tempfile::tempdir().unwrap();
        let pts: Vec<(f64, f64)> = (1..=200).map(|s| (s as f64, 1.0 / s as f64)).collect();
        for log_y in [true, false] {
            let path = dir.path().join(format!("c{log_y}.png"));
            let chart = Chart {
                title: "loss",
                x_label: "step",
                y_label: "loss",
                log_y,
            };
            curve_png(&pts, &chart, &path).unwrap();
            let img = image::open(&path).unwrap().to_rgb8();
            assert_eq!(img.dimensions(), SIZE_PX);
            // The title row (top 40 px) has dark text pixels; so does the y-axis label column.
            let dark = |x0: u32, x1: u32, y0: u32, y1: u32| {
                (x0..x1)
                    .flat_map(|x| (y0..y1).map(move |y| (x, y)))
                    .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 100))
                    .count()
            };
            assert!(dark(300, 600, 0, 40) > 20, "no title");
            assert!(dark(0, 40, 100, 400) > 20, "no y label");
        }
        // No points at all still draws a (blank) chart.
        let chart = Chart {
            title: "empty",
            x_label: "step",
            y_label: "y",
            log_y: true,
        };
        curve_png(&[], &chart, &dir.path().join("e.png")).unwrap();
    }

    #[test]
    fn the_moving_average_covers_the_last_n_points() {
        let pts = [(1.0, 1.0), (2.0, 3.0), (3.0, 5.0)];
        assert_eq!(
            moving_average(&pts, 2),
            vec![(1.0, 1.0), (2.0, 2.0), (3.0, 4.0)]
        );
    }
}
