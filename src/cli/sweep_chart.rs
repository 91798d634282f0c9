//! The sweep's chart (plotters): error against GPU time, one curve per
//! method with each point labelled by its step — the Pareto front a reader
//! picks from — and error against step beside it. Log axes both.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use super::sources::Contribution;
use super::sweep::{Method, Point};

/// Fonts looked for, in order (Debian's fonts-dejavu-core first).
const FONTS: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Registers the first font found as plotters' "sans-serif".
fn load_font() -> Result<()> {
    let path = FONTS
        .iter()
        .find(|p| Path::new(p).is_file())
        .with_context(|| {
            format!(
                "--chart needs a TrueType font; none of {FONTS:?} exists (apt-get install fonts-dejavu-core)"
            )
        })?;
    let bytes = std::fs::read(path).with_context(|| format!("reading {path}"))?;
    // plotters keeps fonts for the life of the process.
    register_font(
        "sans-serif",
        FontStyle::Normal,
        Box::leak(bytes.into_boxed_slice()),
    )
    .map_err(|_| anyhow!("{path} is not a font plotters can read"))
}

/// Bounds of a log axis around `values`, with a margin.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return 1e-6..1.0;
    }
    let hi = if hi > lo { hi } else { lo * 10.0 };
    lo / 1.6..hi * 1.6
}

/// A tick label with at most three significant digits and no trailing zeros.
fn short(v: f64) -> String {
    let digits = (2 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
    let text = format!("{v:.digits$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

/// The RMSE plotted: a perfect point would sit at −∞ on a log axis.
fn plotted(rmse: f64) -> f64 {
    rmse.max(1e-6)
}

/// The RGB buffer of a chart as PNG bytes.
fn png(rgb: Vec<u8>, (width, height): (u32, u32)) -> Result<Vec<u8>> {
    let mut png = std::io::Cursor::new(Vec::new());
    image::RgbImage::from_raw(width, height, rgb)
        .context("chart buffer")?
        .write_to(&mut png, image::ImageFormat::Png)
        .context("encoding the chart")?;
    Ok(png.into_inner())
}

/// The series' legend, boxed, in `corner`.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    corner: SeriesLabelPosition,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(corner)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
}

/// Log–log axes on `area` with the sweep's look: `caption` at its font
/// size, axis descriptions `(x, y)`, six labels each, light grid lines.
type LogLog<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

fn log_log<'a, DB: DrawingBackend + 'a>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    (caption, size): (&str, u32),
    (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
    (x_desc, y_desc): (&str, &str),
) -> std::result::Result<LogLog<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", size))
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(x.log_scale(), y.log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| short(*v))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .light_line_style(RGBColor(236, 236, 236))
        .draw()?;
    Ok(chart)
}

/// Each distinct key of `items`, in the order first seen (a legend's order).
fn first_seen<T, K: PartialEq>(items: &[T], key: impl Fn(&T) -> K) -> Vec<K> {
    let mut out: Vec<K> = Vec::new();
    for item in items {
        let k = key(item);
        if !out.contains(&k) {
            out.push(k);
        }
    }
    out
}

/// The chart's size in pixels.
const SIZE: (u32, u32) = (1200, 520);

/// The chart as PNG bytes: error against time, and error against step.
pub fn draw(points: &[Point], label: &str) -> Result<Vec<u8>> {
    if points.is_empty() {
        bail!("nothing to chart");
    }
    load_font()?;
    let methods: Vec<Method> = first_seen(points, |p| p.method);
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let err = |e: plotters::drawing::DrawingAreaErrorKind<_>| anyhow!("drawing the chart: {e}");
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (title, body) = root.split_vertically(36);
        title
            .titled(&format!("voxray sweep: {label}"), ("sans-serif", 20))
            .map_err(err)?;
        let (left, right) = body.split_horizontally(600);
        let rmse_range = log_range(points.iter().map(|p| plotted(p.error.rmse)));
        for (area, by_time) in [(&left, true), (&right, false)] {
            // Exact integration has no step: a level line across the step axis.
            let x_of = |p: &Point| {
                if by_time {
                    p.ms.max(1e-3)
                } else {
                    p.step.unwrap_or(f64::NAN)
                }
            };
            let x_range = log_range(points.iter().map(x_of).filter(|x| x.is_finite()));
            let caption = if by_time {
                "error against time (points: step δ in voxels)"
            } else {
                "error against step"
            };
            let x_desc = if by_time {
                "GPU ms per frame (median)"
            } else {
                "step δ (voxels)"
            };
            let mut chart = log_log(
                area,
                (caption, 16),
                (x_range.clone(), rmse_range.clone()),
                (x_desc, "RMSE against the reference"),
            )
            .map_err(err)?;
            for (i, &method) in methods.iter().enumerate() {
                let colour = Palette99::pick(i).to_rgba();
                let mine: Vec<&Point> = points.iter().filter(|p| p.method == method).collect();
                let xy = |p: &&Point| (x_of(p), plotted(p.error.rmse));
                let line: Vec<(f64, f64)> = match mine.as_slice() {
                    [one] if one.step.is_none() && !by_time => {
                        let y = plotted(one.error.rmse);
                        vec![(x_range.start, y), (x_range.end, y)]
                    }
                    _ => mine.iter().map(xy).collect(),
                };
                let dots: Vec<&Point> = mine
                    .iter()
                    .copied()
                    .filter(|p| x_of(p).is_finite())
                    .collect();
                chart
                    .draw_series(LineSeries::new(line, colour.stroke_width(2)))
                    .map_err(err)?
                    .label(method.name())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                chart
                    .draw_series(dots.iter().map(|p| Circle::new(xy(p), 4, colour.filled())))
                    .map_err(err)?;
                if by_time {
                    chart
                        .draw_series(dots.iter().map(|p| {
                            let label = p.step.map_or("exact".into(), |s| s.to_string());
                            Text::new(format!(" {label}"), xy(p), ("sans-serif", 12))
                        }))
                        .map_err(err)?;
                }
            }
            // Where the curves are not: error falls toward the lower right in
            // time, and rises with the step.
            let corner = if by_time {
                SeriesLabelPosition::LowerLeft
            } else {
                SeriesLabelPosition::LowerRight
            };
            legend(&mut chart, corner).map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    png(rgb, SIZE)
}

/// The `--sources` chart: RMSE each source adds against the step, one line
/// per source (a step-independent one level across).
pub fn draw_sources(rows: &[Contribution], label: &str) -> Result<Vec<u8>> {
    if rows.is_empty() {
        bail!("nothing to chart");
    }
    load_font()?;
    let sources: Vec<&str> = first_seen(rows, |c| c.source);
    const SIDE: (u32, u32) = (700, 520);
    let mut rgb = vec![0u8; (SIDE.0 * SIDE.1 * 3) as usize];
    {
        let err = |e: plotters::drawing::DrawingAreaErrorKind<_>| anyhow!("drawing the chart: {e}");
        let root = BitMapBackend::with_buffer(&mut rgb, SIDE).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let x_range = log_range(rows.iter().filter_map(|c| c.step));
        let y_range = log_range(rows.iter().map(|c| plotted(c.error.rmse)));
        let mut chart = log_log(
            &root,
            (&format!("error sources: {label}"), 18),
            (x_range.clone(), y_range),
            ("step δ (voxels)", "RMSE the source adds"),
        )
        .map_err(err)?;
        for (i, &source) in sources.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let mine: Vec<&Contribution> = rows.iter().filter(|c| c.source == source).collect();
            let line: Vec<(f64, f64)> = match mine.as_slice() {
                [one] if one.step.is_none() => {
                    let y = plotted(one.error.rmse);
                    vec![(x_range.start, y), (x_range.end, y)]
                }
                _ => mine
                    .iter()
                    .filter_map(|c| Some((c.step?, plotted(c.error.rmse))))
                    .collect(),
            };
            chart
                .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
                .map_err(err)?
                .label(source)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            let dots = mine
                .iter()
                .filter_map(|c| Some((c.step?, plotted(c.error.rmse))));
            chart
                .draw_series(dots.map(|xy| Circle::new(xy, 4, colour.filled())))
                .map_err(err)?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft).map_err(err)?;
        root.present().map_err(err)?;
    }
    png(rgb, SIDE)
}
