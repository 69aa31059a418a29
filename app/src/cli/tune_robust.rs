//! `forcelab tune --robust-from FIT.json`: the robust variations from a `forcelab fit --json`
//! report.

use anyhow::{Context, bail};

/// The `--robust` ranges of a fit's report: its identifiable parameters the tuner can vary, each
/// over value +- `sigma` std (kept positive where the parameter must be).
pub(super) fn robust_from_fit(path: &std::path::Path, sigma: f64) -> anyhow::Result<Vec<(String, f64, f64)>> {
    if !(sigma.is_finite() && sigma > 0.0) {
        bail!("--robust-sigma {sigma}: expected a positive number of standard deviations");
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("--robust-from {}: cannot read it", path.display()))?;
    let report: serde_json::Value = serde_json::from_str(&text).with_context(|| {
        format!(
            "--robust-from {}: not JSON (expected `forcelab fit --json` output)",
            path.display()
        )
    })?;
    let parameters = report["parameters"].as_array().with_context(|| {
        format!(
            "--robust-from {}: no `parameters` list (expected `forcelab fit --json` output)",
            path.display()
        )
    })?;
    let mut out = Vec::new();
    for p in parameters {
        let (Some(name), Some(value), Some(std)) = (p["name"].as_str(), p["value"].as_f64(), p["std"].as_f64()) else {
            continue;
        };
        if p["identifiable"] != true {
            continue;
        }
        // The fit's names as the tuner takes them; a lower bound where the field has one.
        let (tuner_name, floor) = match name {
            sim_core::fit::STIFFNESS => ("environment.stiffness", Some(1e-3 * value.abs())),
            sim_core::fit::DAMPING | sim_core::fit::FRICTION => (name, Some(0.0)),
            n if sim_core::fit::BIAS.contains(&n) => (n, None),
            _ => continue,
        };
        let lo = value - sigma * std;
        out.push((
            tuner_name.to_string(),
            floor.map_or(lo, |f| lo.max(f)),
            value + sigma * std,
        ));
    }
    if out.is_empty() {
        bail!(
            "--robust-from {}: no identifiable parameter the tuner can vary (the contact's stiffness, damping, friction, the sensor's bias)",
            path.display()
        );
    }
    Ok(out)
}
