//! `forcelab tune --plot`'s figure: the best acceptable objective against the points evaluated,
//! and the acceptable points over the two parameters that rank most with the objective.

use std::path::Path;

use plotters::prelude::*;

use crate::tune::search::Record;
use crate::tune::{Evaluation, Problem};

/// The best acceptable objective after each point evaluated (from the first acceptable one).
fn best_so_far(records: &[Record]) -> Vec<(f64, f64)> {
    let mut best = f64::INFINITY;
    records
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            if r.2.acceptable()
                && let Some(v) = r.2.objective
            {
                best = best.min(v);
            }
            best.is_finite().then_some(((i + 1) as f64, best))
        })
        .collect()
}

/// The two of the `d` parameters whose values rank most with the objective over the
/// acceptable points `ok` (Spearman's rank correlation, in size).
fn most_influential(d: usize, ok: &[&Evaluation]) -> (usize, usize) {
    let rank = |v: Vec<f64>| -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
        let mut r = vec![0.0; v.len()];
        for (k, &i) in idx.iter().enumerate() {
            r[i] = k as f64;
        }
        r
    };
    let objective_rank = rank(ok.iter().filter_map(|e| e.objective).collect());
    let mut influence: Vec<(usize, f64)> = (0..d)
        .map(|k| {
            let xr = rank(ok.iter().map(|e| e.values[k]).collect());
            let n = xr.len() as f64;
            let mean = (n - 1.0) / 2.0;
            let cov: f64 = xr
                .iter()
                .zip(&objective_rank)
                .map(|(a, b)| (a - mean) * (b - mean))
                .sum();
            let var: f64 = xr.iter().map(|a| (a - mean).powi(2)).sum();
            (k, if var > 0.0 { (cov / var).abs() } else { 0.0 })
        })
        .collect();
    influence.sort_by(|a, b| b.1.total_cmp(&a.1));
    (influence[0].0, influence.get(1).map_or(influence[0].0, |p| p.0))
}

/// Convergence (best objective against points evaluated) and the acceptable points over the
/// two parameters whose values rank most with the objective (Spearman).
pub(super) fn plot(path: &Path, problem: &Problem, records: &[Record]) -> anyhow::Result<()> {
    // Drawn under a temporary name, renamed when complete (crate::export::with_atomic).
    let final_path = path;
    crate::export::with_atomic(final_path, |path| {
        let err = |e: String| anyhow::anyhow!("cannot draw {}: {e}", final_path.display());
        let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (left, right) = root.split_horizontally(600);
        let curve = best_so_far(records);
        let (ylo, yhi) = curve
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let (ylo, yhi) = if ylo.is_finite() {
            (ylo * 0.98, yhi * 1.02 + 1e-9)
        } else {
            (0.0, 1.0)
        };
        let mut chart = ChartBuilder::on(&left)
            .caption("best acceptable objective", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..(records.len().max(1) as f64), ylo..yhi)
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("points evaluated")
            .y_desc(problem.spec.objective.text())
            .draw()
            .map_err(|e| err(e.to_string()))?;
        chart
            .draw_series(LineSeries::new(curve, BLUE.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?;
        let ok: Vec<&Evaluation> = records.iter().map(|r| &r.2).filter(|e| e.acceptable()).collect();
        let (kx, ky) = most_influential(problem.spec.vary.len(), &ok);
        let (vx, vy) = (&problem.spec.vary[kx], &problem.spec.vary[ky]);
        let (olo, ohi) = ok
            .iter()
            .filter_map(|e| e.objective)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let mut scatter = ChartBuilder::on(&right)
            .caption("acceptable points (colour: objective, low = dark)", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(vx.lo..vx.hi, vy.lo..vy.hi)
            .map_err(|e| err(e.to_string()))?;
        scatter
            .configure_mesh()
            .x_desc(vx.name.as_str())
            .y_desc(vy.name.as_str())
            .draw()
            .map_err(|e| err(e.to_string()))?;
        scatter
            .draw_series(records.iter().filter(|r| !r.2.acceptable()).map(|r| {
                Cross::new(
                    (r.2.values[kx], r.2.values[ky]),
                    4,
                    RGBColor(200, 60, 60).stroke_width(1),
                )
            }))
            .map_err(|e| err(e.to_string()))?;
        scatter
            .draw_series(ok.iter().filter_map(|e| {
                let v = e.objective?;
                let t = if ohi > olo { (v - olo) / (ohi - olo) } else { 0.0 };
                Some(Circle::new(
                    (e.values[kx], e.values[ky]),
                    5,
                    crate::plot::colour(t).filled(),
                ))
            }))
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
        Ok(())
    })
}
