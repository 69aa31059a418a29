//! The fitted scenario: the prior with the identifiable values written in and a comment block
//! saying what was fitted from which log and how well.

use super::{BIAS, DAMPING, FRICTION, FitError, FitReport, OFFSET, STIFFNESS, TILT};
use crate::scenario::LoadedScenario;
use crate::sim::SimModel;

/// The prior scenario with the identifiable parameters written in (the stiffness made
/// constant, the surface moved along its normal and, for a flat part, its normal turned) and a comment block saying what was fitted
/// from which log and how well; it is loaded back to check it.
pub fn fitted_scenario(prior: &LoadedScenario, model: &SimModel, report: &FitReport) -> Result<String, FitError> {
    let parse_error = |message: String| crate::scenario::ScenarioError::Parse {
        file: prior.source_name.clone(),
        message,
    };
    let mut root: toml::Table =
        (prior.text.parse()).map_err(|e: toml::de::Error| FitError::Scenario(parse_error(e.to_string())))?;
    for p in report.parameters.iter().filter(|p| p.identifiable) {
        match p.name.as_str() {
            STIFFNESS => {
                let mut stiffness = toml::Table::new();
                stiffness.insert("kind".into(), "constant".into());
                stiffness.insert("stiffness_n_per_m".into(), p.value.into());
                table(&mut root, &["environment", "contact"])?.insert("stiffness".into(), stiffness.into());
            }
            DAMPING | FRICTION => {
                let key = p.name.rsplit('.').next().unwrap_or_default();
                table(&mut root, &["environment", "contact"])?.insert(key.into(), p.value.into());
            }
            OFFSET => {
                let normal = model.environment.surface.nominal_normal_world();
                let origin = model.environment.surface.world_from_surface.translation + normal * p.value;
                let placement = table(&mut root, &["environment", "placement"])?;
                placement.insert(
                    "origin_m".into(),
                    toml::Value::Array(origin.to_array().map(toml::Value::from).to_vec()),
                );
            }
            _ if TILT.contains(&p.name.as_str()) => {
                // Both tilts at once (an unidentifiable one is at its prior 0): the normal
                // turned towards the prior surface's x and y axes.
                let surface = &model.environment.surface;
                let axes = surface.world_from_surface.rotation;
                let tilt = |i: usize| report.parameter(TILT[i]).map_or(0.0, |q| q.value);
                let normal =
                    (surface.nominal_normal_world() + axes.x_axis * tilt(0) + axes.y_axis * tilt(1)).normalize();
                table(&mut root, &["environment", "placement"])?.insert(
                    "normal".into(),
                    toml::Value::Array(normal.to_array().map(toml::Value::from).to_vec()),
                );
            }
            _ if BIAS.contains(&p.name.as_str()) => {
                let bias: Vec<f64> = BIAS
                    .iter()
                    .map(|b| report.parameter(b).map_or(0.0, |q| q.value))
                    .collect();
                table(&mut root, &["sensor"])?.insert(
                    "bias_n".into(),
                    toml::Value::Array(bias.into_iter().map(toml::Value::from).collect()),
                );
            }
            _ => {}
        }
    }
    let friction = joint_friction_entries(model, report);
    if !friction.is_empty() {
        table(&mut root, &["plant"])?.insert("joint_friction".into(), toml::Value::Array(friction));
    }
    let body = toml::to_string(&root).map_err(|e| FitError::Scenario(parse_error(e.to_string())))?;
    let text = format!("{}{body}", comment_block(report));
    // Loading it back checks every fitted value against its field's rule.
    let loaded = crate::scenario::load_str(&text, &format!("the fit of {}", prior.source_name), &prior.base_dir)
        .map_err(FitError::Scenario)?;
    SimModel::new(loaded).map_err(FitError::Scenario)?;
    Ok(text)
}

/// `plant.joint_friction` entries for the joints with an identifiable friction parameter (the
/// others of that joint at the prior's values).
fn joint_friction_entries(model: &SimModel, report: &FitReport) -> Vec<toml::Value> {
    const KINDS: [&str; 3] = ["viscous_n_m_s_per_rad", "coulomb_pos_n_m", "coulomb_neg_n_m"];
    let mut out = Vec::new();
    for joint in &model.plant.model.joints {
        let of = |kind: &str| report.parameter(&format!("plant.joint_friction.{}.{kind}", joint.name));
        if !KINDS.iter().any(|k| of(k).is_some_and(|p| p.identifiable)) {
            continue;
        }
        let mut entry = toml::Table::new();
        entry.insert("joint".into(), joint.name.clone().into());
        for kind in KINDS {
            entry.insert(kind.into(), of(kind).map_or(0.0, |p| p.value).into());
        }
        out.push(entry.into());
    }
    out
}

/// The table at `path` under `root`, made where missing (a non-table in the way is replaced).
fn table<'a>(root: &'a mut toml::Table, path: &[&str]) -> Result<&'a mut toml::Table, FitError> {
    let mut t = root;
    for key in path {
        let entry = t.entry((*key).to_string()).or_insert_with(|| toml::Table::new().into());
        if !entry.is_table() {
            *entry = toml::Table::new().into();
        }
        t = match entry {
            toml::Value::Table(inner) => inner,
            other => {
                return Err(FitError::Log {
                    log: "the fitted scenario".into(),
                    message: format!("`{key}` is {other}, not a table"),
                });
            }
        };
    }
    Ok(t)
}

/// `# ` lines: the log, the stage, each parameter with its std and prior, the residual.
fn comment_block(report: &FitReport) -> String {
    let mut s = format!(
        "# Fitted by `forcelab fit` from {} ({} samples), {} stage.\n# Residual: sigma {:.4} N, RMS {:.4} N over {} rows ({} samples in contact, {} away, {} sliding).\n",
        report.log,
        report.samples,
        report.stage,
        report.residual.sigma_n,
        report.residual.rms_n,
        report.residual.rows,
        report.residual.samples_in_contact,
        report.residual.samples_free,
        report.residual.samples_sliding
    );
    for note in &report.log_notes {
        s.push_str(&format!("# The log: {note}.\n"));
    }
    for p in &report.parameters {
        let line = match p.std {
            Some(std) => format!(
                "#   {} = {:.6e} +- {:.2e} {} (prior {:.6e})",
                p.name, p.value, std, p.unit, p.prior
            ),
            None => format!(
                "#   {} = {:.6e} {}: not identifiable, left at the prior ({})",
                p.name, p.value, p.unit, p.note
            ),
        };
        s.push_str(&line);
        s.push('\n');
    }
    s.push('\n');
    s
}
