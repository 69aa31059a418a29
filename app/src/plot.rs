//! PNG figures with plotters: a run's force and position against time, the paper's figure
//! layouts, and sweep heat maps. Everything here reads finished traces; nothing simulates.

use std::path::Path;

use anyhow::{Context, anyhow};
use plotters::prelude::*;
use sim_core::trace::TraceRow;

/// Figure size in pixels.
pub const SIZE: (u32, u32) = (1000, 700);

const MEASURED: RGBColor = RGBColor(31, 119, 180);
const DESIRED: RGBColor = RGBColor(214, 39, 40);
const WALL: RGBColor = RGBColor(60, 60, 60);
const ESTIMATE: RGBColor = RGBColor(255, 127, 14);

/// A line of a position plot: label, colour, and the trace value it draws.
type Series = (&'static str, RGBColor, fn(&TraceRow) -> f64);

/// The real wall, the estimated wall and the tip, along the force axis.
const POSITION_SERIES: [Series; 3] = [
    ("real wall", WALL, |r| r.wall_depth_m),
    ("estimated wall", ESTIMATE, |r| r.wall_estimate_m),
    ("tip", MEASURED, |r| r.tip_force_axis_m),
];

pub(crate) fn plot_err(path: &Path) -> impl Fn(String) -> anyhow::Error + '_ {
    move |e| anyhow!("cannot draw {}: {e}", path.display())
}

pub(crate) fn range(values: impl Iterator<Item = f64>, pad_frac: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * pad_frac).max(1e-6);
    (lo - pad, hi + pad)
}

pub(crate) type Chart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// A titled chart with light grid lines and axis labels: the frame every figure here shares.
fn chart_on<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    (x_desc, y_desc): (&str, &str),
) -> Result<Chart<'a, DB>, String>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(238, 238, 238))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// Draws the legend box.
fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>, position: SeriesLabelPosition) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())
}

/// Force panel: desired (dashed) and measured (solid) normal force against time.
fn force_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    rows: &[TraceRow],
    title: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let t_end = rows.last().map_or(1.0, |r| r.time_s);
    let (lo, hi) = range(rows.iter().flat_map(|r| [r.force_n, r.force_desired_n, 0.0]), 0.08);
    let mut chart = chart_on(area, title, 0.0..t_end, lo..hi, ("time (s)", "normal force (N)"))?;
    chart
        .draw_series(DashedLineSeries::new(
            rows.iter().map(|r| (r.time_s, r.force_desired_n)),
            10,
            6,
            DESIRED.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label("desired")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], DESIRED.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            rows.iter().map(|r| (r.time_s, r.force_n)),
            MEASURED.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label("measured")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], MEASURED.stroke_width(2)));
    legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    Ok(())
}

/// Position panel: the tip, the real wall and the estimated wall along the force axis.
fn position_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    rows: &[TraceRow],
    title: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let t_end = rows.last().map_or(1.0, |r| r.time_s);
    let (lo, hi) = range(
        rows.iter()
            .flat_map(|r| [r.tip_force_axis_m, r.wall_depth_m, r.wall_estimate_m]),
        0.08,
    );
    let mut chart = chart_on(
        area,
        title,
        0.0..t_end,
        lo..hi,
        ("time (s)", "along the force axis (m)"),
    )?;
    for (label, color, f) in POSITION_SERIES {
        chart
            .draw_series(LineSeries::new(
                rows.iter().map(|r| (r.time_s, f(r))),
                color.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    Ok(())
}

/// `forcelab run --plot`: force on top, position below.
pub fn run_plot(rows: &[TraceRow], name: &str, path: &Path) -> anyhow::Result<()> {
    // Drawn under a temporary name, renamed when complete (crate::export::with_atomic).
    let final_path = path;
    crate::export::with_atomic(final_path, |path| {
        let err = plot_err(final_path);
        let root = BitMapBackend::new(path, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let areas = root.split_evenly((2, 1));
        force_panel(&areas[0], rows, &format!("{name}: contact force")).map_err(&err)?;
        position_panel(&areas[1], rows, &format!("{name}: position along the force axis")).map_err(&err)?;
        root.present()
            .map_err(|e| err(e.to_string()))
            .with_context(|| format!("writing {}", final_path.display()))?;
        Ok(())
    })
}

/// A force-only figure (the paper's Figs. 2, 3, 5, 7, 8).
pub fn force_figure(rows: &[TraceRow], title: &str, path: &Path) -> anyhow::Result<()> {
    // Drawn under a temporary name, renamed when complete (crate::export::with_atomic).
    let final_path = path;
    crate::export::with_atomic(final_path, |path| {
        let err = plot_err(final_path);
        let root = BitMapBackend::new(path, (SIZE.0, SIZE.1 / 2 + 80)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        force_panel(&root, rows, title).map_err(&err)?;
        root.present().map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}

/// The force-axis position against time (the layout of the paper's Fig. 6): the tip, the real
/// wall and the estimate.
pub fn position_time_figure(rows: &[TraceRow], title: &str, path: &Path) -> anyhow::Result<()> {
    // Drawn under a temporary name, renamed when complete (crate::export::with_atomic).
    let final_path = path;
    crate::export::with_atomic(final_path, |path| {
        let err = plot_err(final_path);
        let root = BitMapBackend::new(path, (SIZE.0, SIZE.1 / 2 + 80)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        position_panel(&root, rows, title).map_err(&err)?;
        root.present().map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}

/// The paper's Fig. 4: the path coordinate (vertical) against the force
/// axis (horizontal), with the real wall's profile and the estimate.
pub fn position_figure(rows: &[TraceRow], title: &str, path: &Path) -> anyhow::Result<()> {
    // Drawn under a temporary name, renamed when complete (crate::export::with_atomic).
    let final_path = path;
    crate::export::with_atomic(final_path, |path| {
        let err = plot_err(final_path);
        let root = BitMapBackend::new(path, (SIZE.0, SIZE.1)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (xlo, xhi) = range(
            rows.iter()
                .flat_map(|r| [r.tip_force_axis_m, r.wall_depth_m, r.wall_estimate_m]),
            0.1,
        );
        let (ylo, yhi) = range(rows.iter().map(|r| r.tip_m[2]), 0.05);
        let mut chart = chart_on(
            &root,
            title,
            xlo..xhi,
            ylo..yhi,
            ("x: along the force axis (m)", "z (m)"),
        )
        .map_err(&err)?;
        for (label, color, f) in POSITION_SERIES {
            chart
                .draw_series(LineSeries::new(
                    rows.iter().map(|r| (f(r), r.tip_m[2])),
                    color.stroke_width(2),
                ))
                .map_err(|e| err(e.to_string()))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}

/// A vertical bar of [`colour`] from `lo` (bottom) to `hi`, labelled `label`.
pub(crate) fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    lo: f64,
    hi: f64,
    label: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let mut bar = ChartBuilder::on(area)
        .margin(20)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(|e| e.to_string())?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 14))
        .y_desc(label)
        .draw()
        .map_err(|e| e.to_string())?;
    let n = 100;
    bar.draw_series((0..n).map(|i| {
        let a = lo + (hi - lo) * i as f64 / n as f64;
        let b = lo + (hi - lo) * (i + 1) as f64 / n as f64;
        Rectangle::new([(0.0, a), (1.0, b)], colour(i as f64 / n as f64).filled())
    }))
    .map_err(|e| e.to_string())?;
    Ok(())
}

pub(crate) fn colour(t: f64) -> RGBColor {
    // A perceptual blue-to-yellow ramp (approximately viridis), t in [0, 1].
    let stops = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (t.floor() as usize).min(stops.len() - 2);
    let f = t - i as f64;
    let lerp = |a: f64, b: f64| (a + (b - a) * f).round().clamp(0.0, 255.0) as u8;
    RGBColor(
        lerp(stops[i].0, stops[i + 1].0),
        lerp(stops[i].1, stops[i + 1].1),
        lerp(stops[i].2, stops[i + 1].2),
    )
}

const SIMULATED: RGBColor = RGBColor(255, 127, 14);

/// Measured (solid) and simulated (dashed) lines of each channel, one panel per channel stacked
/// in one figure (`forcelab compare`).
pub fn overlay_figure(channels: &[&sim_core::compare::Channel], title: &str, path: &Path) -> anyhow::Result<()> {
    if channels.is_empty() {
        anyhow::bail!("cannot draw {}: no channels", path.display());
    }
    let height = (260 * channels.len() as u32).max(SIZE.1 / 2);
    let root = BitMapBackend::new(path, (SIZE.0, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string()).map_err(plot_err(path))?;
    let panels = root.split_evenly((channels.len(), 1));
    for (area, channel) in panels.iter().zip(channels) {
        let panel_title = if channels.len() == 1 {
            title.to_string()
        } else {
            format!("{title}: {}", channel.name)
        };
        overlay_panel(area, channel, &panel_title).map_err(plot_err(path))?;
    }
    root.present()
        .map_err(|e| e.to_string())
        .map_err(plot_err(path))
        .with_context(|| format!("writing {}", path.display()))
}

fn overlay_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    c: &sim_core::compare::Channel,
    title: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (t0, t1) = match (c.time_s.first(), c.time_s.last()) {
        (Some(a), Some(b)) if b > a => (*a, *b),
        _ => (0.0, 1.0),
    };
    let (lo, hi) = range(c.measured.iter().chain(&c.simulated).copied(), 0.08);
    let y_desc = format!("{} ({})", c.name, c.unit);
    let mut chart = chart_on(area, title, t0..t1, lo..hi, ("log time (s)", &y_desc))?;
    let line = |values: &[f64]| c.time_s.iter().copied().zip(values.iter().copied()).collect::<Vec<_>>();
    chart
        .draw_series(LineSeries::new(line(&c.measured), MEASURED.stroke_width(2)))
        .map_err(|e| e.to_string())?
        .label("log")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], MEASURED.stroke_width(2)));
    chart
        .draw_series(DashedLineSeries::new(
            line(&c.simulated),
            8,
            5,
            SIMULATED.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label("simulation")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], SIMULATED.stroke_width(2)));
    legend(&mut chart, SeriesLabelPosition::LowerRight)
}

/// Colours of [`lines_figure`]'s series, in order.
const LINE_COLOURS: [RGBColor; 4] = [MEASURED, RGBColor(214, 39, 40), RGBColor(44, 160, 44), ESTIMATE];

/// One panel of lines over `x` (`forcelab fit --report`).
pub fn lines_figure(
    title: &str,
    axes: (&str, &str),
    x: &[f64],
    series: &[(&str, &[f64])],
    path: &Path,
) -> anyhow::Result<()> {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string()).map_err(plot_err(path))?;
    let draw = || -> Result<(), String> {
        let (x0, x1) = match (x.first(), x.last()) {
            (Some(a), Some(b)) if b > a => (*a, *b),
            _ => (0.0, 1.0),
        };
        let (lo, hi) = range(series.iter().flat_map(|(_, v)| v.iter().copied()), 0.08);
        let mut chart = chart_on(&root, title, x0..x1, lo..hi, axes)?;
        for ((label, values), colour) in series.iter().zip(LINE_COLOURS.iter().cycle()) {
            let colour = *colour;
            chart
                .draw_series(LineSeries::new(
                    x.iter().copied().zip(values.iter().copied()),
                    colour.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(*label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight)
    };
    draw().map_err(plot_err(path))?;
    root.present().map_err(|e| e.to_string()).map_err(plot_err(path))
}

/// A square matrix in [-1, 1] as coloured cells with their values (blue negative, red positive).
pub fn matrix_figure(title: &str, names: &[String], values: &[Vec<f64>], path: &Path) -> anyhow::Result<()> {
    let n = names.len();
    let root = BitMapBackend::new(path, (SIZE.0, SIZE.0)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string()).map_err(plot_err(path))?;
    let draw = || -> Result<(), String> {
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..n as f64, 0.0..n as f64)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(0)
            .y_labels(0)
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, row) in values.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let v = if v.is_finite() { v.clamp(-1.0, 1.0) } else { 0.0 };
                let shade = |c: f64| (255.0 * (1.0 - v.abs()) + c * v.abs()) as u8;
                let colour = if v >= 0.0 {
                    RGBColor(shade(214.0), shade(39.0), shade(40.0))
                } else {
                    RGBColor(shade(31.0), shade(119.0), shade(180.0))
                };
                let (x, y) = (j as f64, (n - 1 - i) as f64);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x, y), (x + 1.0, y + 1.0)],
                        colour.filled(),
                    )))
                    .map_err(|e| e.to_string())?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{v:.2}"),
                        (x + 0.35, y + 0.55),
                        ("sans-serif", 16),
                    )))
                    .map_err(|e| e.to_string())?;
            }
            let label = names[i]
                .rsplit('.')
                .take(2)
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
                .collect::<Vec<_>>()
                .join(".");
            chart
                .draw_series(std::iter::once(Text::new(
                    label,
                    (0.02, (n - 1 - i) as f64 + 0.15),
                    ("sans-serif", 13),
                )))
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    };
    draw().map_err(plot_err(path))?;
    root.present().map_err(|e| e.to_string()).map_err(plot_err(path))
}
