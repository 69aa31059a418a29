//! `forcelab fit --report DIR`: report.md (the parameters, the residual, the correlations) and
//! its figures: the contact law's force along the log before and after the fit, the residual,
//! the correlation matrix.

use std::fmt::Write as _;
use std::path::Path;

use sim_core::fit::{FitReport, Prediction};

/// Writes report.md, force_fit.png, residual.png and correlation.png into `dir`.
pub fn write(dir: &Path, report: &FitReport, prediction: &Prediction, prior: &str) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
    let rms = |a: &[f64]| {
        let n = a.len().max(1) as f64;
        (a.iter()
            .zip(&prediction.measured_n)
            .map(|(p, m)| (p - m).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let (before, after) = (rms(&prediction.prior_n), rms(&prediction.fitted_n));
    crate::plot::lines_figure(
        "normal force: the log and the contact law, before and after the fit",
        ("log time (s)", "normal force (N)"),
        &prediction.time_s,
        &[
            ("log", &prediction.measured_n),
            ("prior", &prediction.prior_n),
            ("fitted", &prediction.fitted_n),
        ],
        &dir.join("force_fit.png"),
    )?;
    let residual: Vec<f64> = prediction
        .fitted_n
        .iter()
        .zip(&prediction.measured_n)
        .map(|(f, m)| m - f)
        .collect();
    crate::plot::lines_figure(
        "the fit's residual: log minus the fitted contact law",
        ("log time (s)", "residual (N)"),
        &prediction.time_s,
        &[("residual", &residual)],
        &dir.join("residual.png"),
    )?;
    if !report.correlation_names.is_empty() {
        crate::plot::matrix_figure(
            "correlation of the fitted parameters",
            &report.correlation_names,
            &report.correlation,
            &dir.join("correlation.png"),
        )?;
    }
    let md = markdown(report, prior, (before, after));
    crate::export::write_atomic(&dir.join("report.md"), md.as_bytes())
}

/// report.md's text: the numbers, the parameters' table, the correlations.
fn markdown(report: &FitReport, prior: &str, (before, after): (f64, f64)) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Fit of {} to {prior}\n", report.log);
    let _ = writeln!(
        md,
        "{} samples, {} stage. The model's normal force (the contact law, the bias, the sensor's filter and delay, along the log's motion) differs from the log's by {before:.4} N RMS with the prior's values and by {after:.4} N RMS with the fitted ones (force_fit.png, residual.png).\n",
        report.samples, report.stage
    );
    let r = &report.residual;
    let _ = writeln!(
        md,
        "Residual: robust sigma {:.4} N, RMS {:.4} N over {} rows; {} samples in contact, {} away from the surface, {} sliding. Sensor delay {:.4} ms.\n",
        r.sigma_n,
        r.rms_n,
        r.rows,
        r.samples_in_contact,
        r.samples_free,
        r.samples_sliding,
        report.lag_s * 1e3
    );
    let _ = writeln!(
        md,
        "| parameter | value | std | prior | unit | identifiable | note |\n|---|---|---|---|---|---|---|"
    );
    for p in &report.parameters {
        let std = p.std.map_or("-".to_string(), |s| format!("{s:.3e}"));
        let _ = writeln!(
            md,
            "| `{}` | {:.6e} | {std} | {:.6e} | {} | {} | {} |",
            p.name,
            p.value,
            p.prior,
            p.unit,
            if p.identifiable { "yes" } else { "no" },
            p.note
        );
    }
    if !report.correlation_names.is_empty() {
        let _ = writeln!(md, "\n## Correlations (correlation.png)\n");
        let _ = writeln!(
            md,
            "| | {} |",
            report
                .correlation_names
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(md, "|---|{}", "---|".repeat(report.correlation_names.len()));
        for (name, row) in report.correlation_names.iter().zip(&report.correlation) {
            let _ = writeln!(
                md,
                "| `{name}` | {} |",
                row.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>().join(" | ")
            );
        }
    }
    md
}
