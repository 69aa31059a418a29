//! Sweep heat maps: a metric over two swept parameters, each cell marked with what became of
//! its run (stable, oscillating, bouncing or diverged), with the stability boundaries drawn
//! over it (`forcelab sweep --plot`).

use std::path::Path;

use plotters::prelude::*;

use crate::plot::{Chart, SIZE, colour, colour_bar, plot_err, range};

/// One cell of a heat map.
pub struct Cell {
    /// Parameter values (x, y).
    pub x: f64,
    /// Second parameter.
    pub y: f64,
    /// The metric (None: not defined, e.g. diverged).
    pub value: Option<f64>,
    /// What became of the run.
    pub status: CellStatus,
}

/// A heat map cell's run, as the sweep judged it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellStatus {
    /// Stable: the metric's colour.
    Stable,
    /// In contact throughout, but the force oscillates without ringing down at the run's
    /// standing end: the metric's colour with a magenta ring.
    Oscillating,
    /// Bouncing, diverged or refused: dark grey with a white cross.
    Failed,
}

/// The oscillating cells' ring.
const OSCILLATING: RGBColor = RGBColor(230, 0, 230);

/// The failed cells' crosses and the oscillating cells' rings, each in the legend where the map
/// has one.
fn draw_markers<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>, cells: &[Cell]) -> Result<(), String> {
    if cells.iter().any(|c| c.status == CellStatus::Failed) {
        chart
            .draw_series(
                cells
                    .iter()
                    .filter(|c| c.status == CellStatus::Failed)
                    .map(|c| Cross::new((c.x, c.y), 4, WHITE.stroke_width(1))),
            )
            .map_err(|e| e.to_string())?
            .label("bouncing or diverged (grey, crossed)")
            .legend(|(x, y)| Cross::new((x + 10, y), 4, BLACK.stroke_width(1)));
    }
    if cells.iter().any(|c| c.status == CellStatus::Oscillating) {
        chart
            .draw_series(
                cells
                    .iter()
                    .filter(|c| c.status == CellStatus::Oscillating)
                    .map(|c| Circle::new((c.x, c.y), 4, OSCILLATING.stroke_width(2))),
            )
            .map_err(|e| e.to_string())?
            .label("oscillating: does not ring down standing")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, OSCILLATING.stroke_width(2)));
    }
    Ok(())
}

/// Boundary curves (label, points in the map's axes; red, then orange) over a heat map, with
/// the legend (theirs and the cell markers'); the parts outside the map's ranges are left out.
fn draw_boundaries<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    boundaries: &[(&str, Vec<(f64, f64)>)],
    x_range: &std::ops::Range<f64>,
    y_range: &std::ops::Range<f64>,
) -> Result<(), String> {
    let colours = [RED, RGBColor(255, 140, 0)];
    for (i, (label, line)) in boundaries.iter().enumerate().filter(|(_, (_, l))| !l.is_empty()) {
        let colour = colours[i % colours.len()];
        chart
            .draw_series(LineSeries::new(
                line.iter()
                    .copied()
                    .filter(|(x, y)| x_range.contains(x) && y_range.contains(y)),
                colour.stroke_width(3),
            ))
            .map_err(|e| e.to_string())?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3)));
    }
    {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// A heat map of `cells` over two parameters, with boundary curves (label, points in the map's
/// axes; red, then orange) drawn over it; failed cells (bouncing, diverged, refused) are dark
/// grey with a cross, oscillating ones keep their colour inside a magenta ring.
pub fn heat_map(
    cells: &[Cell],
    (x_name, y_name, metric): (&str, &str, &str),
    boundaries: &[(&str, Vec<(f64, f64)>)],
    path: &Path,
) -> anyhow::Result<()> {
    // Drawn under a temporary name, renamed when complete (crate::export::with_atomic).
    let final_path = path;
    crate::export::with_atomic(final_path, |path| {
        let err = plot_err(final_path);
        let xs: Vec<f64> = dedup_sorted(cells.iter().map(|c| c.x));
        let ys: Vec<f64> = dedup_sorted(cells.iter().map(|c| c.y));
        let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
        let (dx, dy) = (step(&xs), step(&ys));
        let x_range = (xs[0] - dx / 2.0)..(xs[xs.len() - 1] + dx / 2.0);
        let y_range = (ys[0] - dy / 2.0)..(ys[ys.len() - 1] + dy / 2.0);
        let (vlo, vhi) = range(cells.iter().filter_map(|c| c.value), 0.0);
        let root = BitMapBackend::new(path, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (main, legend) = root.split_horizontally(SIZE.0 - 130);
        let mut chart = ChartBuilder::on(&main)
            .caption(format!("{metric} over {x_name} and {y_name}"), ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x_range.clone(), y_range.clone())
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(x_name)
            .y_desc(y_name)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        chart
            .draw_series(cells.iter().map(|c| {
                let fill = match (c.status, c.value) {
                    (CellStatus::Failed, _) | (_, None) => RGBColor(70, 70, 70),
                    (_, Some(v)) => colour(if vhi > vlo { (v - vlo) / (vhi - vlo) } else { 0.5 }),
                };
                Rectangle::new(
                    [(c.x - dx / 2.0, c.y - dy / 2.0), (c.x + dx / 2.0, c.y + dy / 2.0)],
                    fill.filled(),
                )
            }))
            .map_err(|e| err(e.to_string()))?;
        draw_markers(&mut chart, cells).map_err(&err)?;
        draw_boundaries(&mut chart, boundaries, &x_range, &y_range).map_err(&err)?;
        colour_bar(&legend, vlo, vhi.max(vlo + 1e-12), metric).map_err(&err)?;
        root.present().map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}

fn dedup_sorted(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(1.0));
    if v.is_empty() {
        v.push(0.0);
    }
    v
}
