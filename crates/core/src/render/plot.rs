//! PNG charts (plotters): training curves (title, labelled axes with values, a legend; the raw
//! per-step values in light grey under their moving average) and metric tables as a grid of bar
//! panels with 95 % interval whiskers. The font (DejaVu Sans Mono, Bitstream Vera licence,
//! `assets/fonts/`) is embedded so a chart needs nothing from the system.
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
    /// The chart's title.
    pub title: &'a str,
    /// Axis labels, with units.
    pub x_label: &'a str,
    /// See `x_label`.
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
    let x = span(pts.iter().map(|p| p.0), false);
    let y = span(pts.iter().map(|p| p.1), chart.log_y);
    let smooth = moving_average(&pts, SMOOTHING_STEPS);
    png(SIZE_PX, path, |root| {
        if chart.log_y {
            draw(root, chart, x, y.log_scale(), &pts, &smooth)
        } else {
            draw(root, chart, x, y, &pts, &smooth)
        }
    })
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Draws a white `size` bitmap with `draw` and writes it to `path` as a PNG (atomically).
fn png(
    size: (u32, u32),
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult,
) -> anyhow::Result<()> {
    let (w, h) = size;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.display()))?;
        draw(&root).map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.display()))?;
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
) -> DrawResult
where
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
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

/// One series' value of one metric: its mean and the half-width of its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bar {
    /// The bar's height.
    pub mean: f64,
    /// Half-width of its 95 % interval (the whisker).
    pub ci95: f64,
}

/// One panel of [`bars_png`]: a metric (its name with unit and direction) and one bar per
/// series, in the order of the series' names.
#[derive(Debug, Clone)]
pub struct Panel {
    /// The metric, with unit and direction.
    pub title: String,
    /// One bar per series.
    pub bars: Vec<Bar>,
}

const BAR_PANEL_PX: (u32, u32) = (330, 270);
/// Room for the title over the panels (plotters' `titled` takes what the 22 px font needs).
const TITLE_ROW_PX: u32 = 40;
/// Gap between the panels and the legend, and one legend line.
const LEGEND_GAP_PX: u32 = 12;
const LEGEND_ROW_PX: u32 = 24;
/// Bar colours by series (tab10's first seven, then round again); the first series is drawn in
/// grey, the reference (a table's `Real` row).
const PALETTE: [RGBColor; 7] = [
    RGBColor(150, 150, 150),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// A grid of bar panels, three a row, one bar per series with its 95 % interval as a whisker, and
/// a legend of the series under them: the figure of a metric table (paper Table 1).
pub fn bars_png(
    title: &str,
    series: &[String],
    panels: &[Panel],
    path: &Path,
) -> anyhow::Result<()> {
    anyhow::ensure!(!panels.is_empty(), "a bar chart needs at least one panel");
    for p in panels {
        anyhow::ensure!(
            p.bars.len() == series.len(),
            "panel {:?} has {} bars for {} series",
            p.title,
            p.bars.len(),
            series.len()
        );
    }
    register_font();
    let cols = panels.len().min(3) as u32;
    let rows = panels.len().div_ceil(3) as u32;
    let (w, h) = (
        cols * BAR_PANEL_PX.0,
        TITLE_ROW_PX + rows * BAR_PANEL_PX.1 + LEGEND_GAP_PX + LEGEND_ROW_PX * series.len() as u32,
    );
    png((w, h), path, |root| {
        draw_bars(root, title, series, panels, (cols, rows))
    })
}

fn draw_bars(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    series: &[String],
    panels: &[Panel],
    (cols, rows): (u32, u32),
) -> DrawResult {
    let root = root.titled(title, ("sans-serif", 22))?;
    let (grid, legend) = root.split_vertically(rows * BAR_PANEL_PX.1);
    let colour = |i: usize| PALETTE[i % PALETTE.len()];
    let n = series.len() as f64;
    for (panel, area) in panels
        .iter()
        .zip(grid.split_evenly((rows as usize, cols as usize)))
    {
        let top = panel
            .bars
            .iter()
            .map(|b| b.mean + b.ci95.max(0.0))
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max);
        let top = if top > 0.0 { 1.15 * top } else { 1.0 };
        let mut c = ChartBuilder::on(&area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(8)
            .y_label_area_size(55)
            .build_cartesian_2d(-0.6..n - 0.4, 0.0..top)?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_labels(6)
            .label_style(("sans-serif", 12))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        if panel.bars.iter().all(|b| b.mean == 0.0 && b.ci95 == 0.0) {
            // An empty panel would read as missing data.
            c.draw_series(std::iter::once(Text::new(
                "0 for every series",
                (n / 2.0 - 1.2, 0.5 * top),
                ("sans-serif", 14).into_font(),
            )))?;
        }
        for (i, b) in panel.bars.iter().enumerate() {
            if !b.mean.is_finite() {
                continue;
            }
            let x = i as f64;
            c.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.35, 0.0), (x + 0.35, b.mean)],
                colour(i).filled(),
            )))?;
            if b.ci95 > 0.0 {
                let (lo, hi) = ((b.mean - b.ci95).max(0.0), b.mean + b.ci95);
                let ink = BLACK.stroke_width(1);
                for seg in [
                    vec![(x, lo), (x, hi)],
                    vec![(x - 0.12, lo), (x + 0.12, lo)],
                    vec![(x - 0.12, hi), (x + 0.12, hi)],
                ] {
                    c.draw_series(std::iter::once(PathElement::new(seg, ink)))?;
                }
            }
        }
    }
    for (i, name) in series.iter().enumerate() {
        let y = 6 + (i as u32 * LEGEND_ROW_PX) as i32;
        legend.draw(&Rectangle::new([(20, y), (40, y + 14)], colour(i).filled()))?;
        legend.draw(&Text::new(
            name.as_str(),
            (50, y),
            ("sans-serif", 14).into_font(),
        ))?;
    }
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
    fn a_bar_grid_has_a_bar_per_series_in_each_panel_and_a_legend() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.png");
        let series = vec!["Real".to_string(), "model".to_string()];
        let panel = |m: f64| Panel {
            title: "metric".into(),
            bars: vec![
                Bar { mean: m, ci95: 0.0 },
                Bar {
                    mean: 2.0 * m,
                    ci95: 0.1 * m,
                },
            ],
        };
        bars_png(
            "table",
            &series,
            &[panel(1.0), panel(0.5), panel(3.0), panel(0.2)],
            &path,
        )
        .unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        // Two rows of three panels, the legend's two lines under them.
        let (w, h) = (
            3 * BAR_PANEL_PX.0,
            TITLE_ROW_PX + 2 * BAR_PANEL_PX.1 + LEGEND_GAP_PX + 2 * LEGEND_ROW_PX,
        );
        assert_eq!(img.dimensions(), (w, h));
        let count = |c: RGBColor, x0: u32, x1: u32, y0: u32, y1: u32| {
            (x0..x1)
                .flat_map(|x| (y0..y1).map(move |y| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y).0 == [c.0, c.1, c.2])
                .count()
        };
        // Each of the four panels holds both series' colours; the empty fifth and sixth none.
        for k in 0..6u32 {
            let (x0, y0) = (
                (k % 3) * BAR_PANEL_PX.0,
                TITLE_ROW_PX + (k / 3) * BAR_PANEL_PX.1,
            );
            let (x1, y1) = (x0 + BAR_PANEL_PX.0, y0 + BAR_PANEL_PX.1);
            for c in [PALETTE[0], PALETTE[1]] {
                let px = count(c, x0, x1, y0, y1);
                assert_eq!(px > 100, k < 4, "panel {k}: {px} pixels of {c:?}");
            }
        }
        // The second series' bars are twice the first's: twice the pixels, within the edges.
        let (real, model) = (
            count(
                PALETTE[0],
                0,
                BAR_PANEL_PX.0,
                TITLE_ROW_PX,
                TITLE_ROW_PX + BAR_PANEL_PX.1,
            ),
            count(
                PALETTE[1],
                0,
                BAR_PANEL_PX.0,
                TITLE_ROW_PX,
                TITLE_ROW_PX + BAR_PANEL_PX.1,
            ),
        );
        let ratio = model as f64 / real as f64;
        assert!((1.8..2.2).contains(&ratio), "bar areas {model} / {real}");
        // The legend's swatches.
        let legend_y = TITLE_ROW_PX + 2 * BAR_PANEL_PX.1;
        assert!(
            count(PALETTE[1], 0, 60, legend_y, h) > 100,
            "no legend swatch"
        );
        // Bars and series must agree.
        let bad = Panel {
            title: "x".into(),
            bars: vec![Bar {
                mean: 1.0,
                ci95: 0.0,
            }],
        };
        assert!(bars_png("t", &series, &[bad], &path).is_err());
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
