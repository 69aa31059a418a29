//! Fitting the simulation to a measured log (`forcelab fit`): the parameters a user otherwise
//! guesses (the contact's stiffness, damping and friction, where the surface really is, the
//! sensor's bias and delay) from a log of the robot, each with its standard deviation, the
//! correlations, and those the log does not excite reported as not identifiable, left at the
//! prior.
//!
//! This is the equation-error stage: no simulation. [`contact`]: the measured force against
//! the penetration computed from the measured joint angles; [`joints`]: each joint's friction
//! from the commanded torque minus the rigid-body model, when the log has torques. Its rows are solved robustly
//! ([`lsq`]); the joint rates come from the log or from its angles filtered and differentiated
//! without lag ([`signal`]).

pub mod contact;
pub mod joints;
pub mod lsq;
pub mod signal;

use serde::Serialize;
use thiserror::Error;

use crate::measured::MeasuredLog;
use crate::scenario::LoadedScenario;
use crate::sim::SimModel;

pub use contact::{ContactFitOptions, SampleCounts};

/// A fit that cannot be made.
#[derive(Debug, Error)]
pub enum FitError {
    /// The log and the scenario do not go together, or the log has nothing to fit.
    #[error("{log}: {message}")]
    Log {
        /// The log's file.
        log: String,
        /// What is wrong.
        message: String,
    },
    /// The fitted scenario does not load (a fitted value out of its field's range).
    #[error("the fitted scenario: {0}")]
    Scenario(crate::scenario::ScenarioError),
}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitParameter {
    /// The scenario's TOML path (as `--set` takes it), or a name for what the scenario has
    /// no field for (`surface_offset_m`, `sensor_delay_s`).
    pub name: String,
    /// The fitted value, or the prior where not identifiable.
    pub value: f64,
    /// Its standard deviation (None where not identifiable).
    pub std: Option<f64>,
    /// The prior's value.
    pub prior: f64,
    /// Whether the log determines it.
    pub identifiable: bool,
    /// The unit.
    pub unit: &'static str,
    /// Why it is not identifiable, or what to know about it.
    pub note: String,
}

/// The residual of the fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Residual {
    /// The robust scale of the force residual (1.4826 MAD), N.
    pub sigma_n: f64,
    /// Its weighted RMS, N.
    pub rms_n: f64,
    /// Rows (force components) fitted.
    pub rows: usize,
    /// Samples in contact, away from the surface, sliding.
    pub samples_in_contact: usize,
    /// Samples away from the surface.
    pub samples_free: usize,
    /// Samples in contact and sliding.
    pub samples_sliding: usize,
}

/// A fit's whole answer (`forcelab fit --json` prints it).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitReport {
    /// The log's file.
    pub log: String,
    /// The log's samples.
    pub samples: usize,
    /// The stage that made the numbers.
    pub stage: &'static str,
    /// The parameters.
    pub parameters: Vec<FitParameter>,
    /// The correlation matrix of the identifiable parameters, in [`Self::correlation_names`]'
    /// order.
    pub correlation: Vec<Vec<f64>>,
    /// The names of the correlation matrix's rows.
    pub correlation_names: Vec<String>,
    /// The residual.
    pub residual: Residual,
    /// The sensor's delay (the force's lag behind the kinematics), s.
    pub lag_s: f64,
    /// The commanded torque's shift against the angles the joints' stage found, samples (None
    /// without torques in the log).
    pub torque_shift_samples: Option<usize>,
}

impl FitReport {
    /// The parameter called `name`.
    pub fn parameter(&self, name: &str) -> Option<&FitParameter> {
        self.parameters.iter().find(|p| p.name == name)
    }
}

/// How to fit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitOptions {
    /// The contact stage's settings.
    pub contact: ContactFitOptions,
    /// Parameters held at the prior (their names as in the report).
    pub fixed: Vec<String>,
    /// The joints' stage's settings.
    pub joints: joints::JointFitOptions,
}

impl FitOptions {
    /// Checks the settings (what the CLI's and Python's options become): `--fix` names, the
    /// delay, the thresholds and the rate filter.
    pub fn check(&self) -> Result<(), String> {
        if let Some(bad) = self.fixed.iter().find(|f| !FIXABLE.contains(&f.as_str())) {
            return Err(format!(
                "--fix {bad}: not a fitted parameter; expected one of {}",
                FIXABLE.join(", ")
            ));
        }
        let c = &self.contact;
        let checks = [
            (
                c.max_delay_s.is_finite() && c.max_delay_s >= 0.0,
                "the longest delay searched",
                c.max_delay_s,
                "a delay >= 0 s",
            ),
            (
                c.contact_force_n.is_finite() && c.contact_force_n > 0.0,
                "the contact threshold",
                c.contact_force_n,
                "a force > 0 N",
            ),
            (
                c.free_force_n.is_finite() && c.free_force_n > 0.0,
                "the free-space threshold",
                c.free_force_n,
                "a force > 0 N",
            ),
            (
                c.rate_cutoff_hz.is_finite() && c.rate_cutoff_hz > 0.0,
                "the rate filter's cut-off",
                c.rate_cutoff_hz,
                "a frequency > 0 Hz",
            ),
        ];
        match checks.iter().find(|c| !c.0) {
            Some((_, what, value, expected)) => Err(format!("{what} is {value}; expected {expected}")),
            None => Ok(()),
        }
    }
}

/// The scenario's names of the contact stage's parameters, in the report's order.
pub const STIFFNESS: &str = "environment.contact.stiffness";
/// The contact's damping.
pub const DAMPING: &str = "environment.contact.damping_n_s_per_m";
/// The friction coefficient.
pub const FRICTION: &str = "environment.contact.friction_coefficient";
/// The surface's offset along its normal (no scenario field: it moves the placement's origin).
pub const OFFSET: &str = "surface_offset_m";
/// The sensor's bias per sensor axis.
pub const BIAS: [&str; 3] = ["sensor.bias_n.0", "sensor.bias_n.1", "sensor.bias_n.2"];
/// The sensor's delay (no scenario field: reported).
pub const DELAY: &str = "sensor_delay_s";
/// Every parameter the fit reports (what `--fix` takes).
pub const FIXABLE: [&str; 8] = [STIFFNESS, OFFSET, DAMPING, FRICTION, BIAS[0], BIAS[1], BIAS[2], DELAY];

/// Fits `model`'s contact, sensor and (with torques in the log) joint friction to `log` (the
/// equation-error stage).
pub fn fit(model: &SimModel, log: &MeasuredLog, options: &FitOptions) -> Result<FitReport, FitError> {
    let log_error = |message: String| FitError::Log {
        log: log.source.clone(),
        message,
    };
    let arm_joints: Vec<&str> = model.plant.model.joints.iter().map(|j| j.name.as_str()).collect();
    if log
        .joint_names
        .iter()
        .map(String::as_str)
        .ne(arm_joints.iter().copied())
    {
        return Err(log_error(format!(
            "the log's joints ({}) are not the scenario's arm's ({})",
            log.joint_names.join(", "),
            arm_joints.join(", ")
        )));
    }
    let rates = joint_rates(log, options.contact.rate_cutoff_hz);
    let kin = contact::kinematics(model, log, &rates).map_err(log_error)?;
    let prior = priors(model);
    let mut held = [None; 7];
    for (i, name) in NAMES.iter().enumerate() {
        if options.fixed.iter().any(|f| f == name) {
            held[i] = Some(prior[i]);
        }
    }
    let mut contact_options = options.contact;
    if options.fixed.iter().any(|f| f == DELAY) {
        contact_options.max_delay_s = 0.0;
    }
    let setup = contact::Setup {
        options: contact_options,
        smoothing_m_per_s: model.environment.params.friction_smoothing_m_per_s,
        held,
    };
    let stage = contact::fit(&kin, log.mean_period_s(), &setup).map_err(log_error)?;
    if stage.held[0].is_none()
        && (stage.solution.x[0].is_nan() || stage.solution.x[0] <= 0.0)
        && stage.solution.determined[0]
    {
        return Err(log_error(format!(
            "the fitted contact stiffness is {:.3e} N/m, not positive: the log's force does not grow with the penetration the prior's surface gives (is the surface where the prior puts it, within a few mm, and the force on the tool, not on the surface?)",
            stage.solution.x[0]
        )));
    }
    let mut report = report(log, &stage, &prior, options);
    let bias: Vec<f64> = BIAS
        .iter()
        .map(|b| report.parameter(b).map_or(0.0, |p| p.value))
        .collect();
    let bias = glam::DVec3::new(bias[0], bias[1], bias[2]);
    if let Some(joint_fit) = joints::fit(model, log, &kin, bias, &options.joints) {
        report.parameters.extend(joint_parameters(model, &joint_fit));
        report.torque_shift_samples = Some(joint_fit.shift);
    }
    Ok(report)
}

/// Each joint's friction parameters from the joints' stage.
fn joint_parameters(model: &SimModel, fit: &joints::JointFit) -> Vec<FitParameter> {
    let mut out = Vec::new();
    for (j, (solution, &(forward, backward))) in fit.solutions.iter().zip(&fit.moving).enumerate() {
        let joint = &model.plant.model.joints[j].name;
        let prior = model.plant.friction[j];
        let kinds = [
            (
                "viscous_n_m_s_per_rad",
                prior.viscous_n_m_s_per_rad,
                "N m s/rad",
                0.1,
                forward + backward,
            ),
            ("coulomb_pos_n_m", prior.coulomb_pos_n_m, "N m", 0.1, forward),
            ("coulomb_neg_n_m", prior.coulomb_neg_n_m, "N m", 0.1, backward),
        ];
        for (i, (kind, prior, unit, floor, moving)) in kinds.into_iter().enumerate() {
            let (value, std) = (solution.x[i], solution.covariance[i * 3 + i].sqrt());
            let scale = value.abs().max(prior.abs()).max(floor);
            let excited = moving >= 100;
            let identifiable = excited && solution.determined[i] && std.is_finite() && std < 0.25 * scale;
            let note = if !excited {
                format!("{moving} samples move the joint that way faster than the friction's smoothing (100 needed)")
            } else if !identifiable {
                format!("the log does not determine it (std {std:.3e} {unit} against a scale of {scale:.3e})")
            } else {
                "written to the fitted scenario's plant.joint_friction (the joint's entry)".to_string()
            };
            out.push(FitParameter {
                name: format!("plant.joint_friction.{joint}.{kind}"),
                value: if identifiable { value } else { prior },
                std: identifiable.then_some(std),
                prior,
                identifiable,
                unit,
                note,
            });
        }
    }
    out
}

/// The log's joint rates per joint then sample: its own, or its angles low-passed at
/// `cutoff_hz` without lag and differentiated.
pub fn joint_rates(log: &MeasuredLog, cutoff_hz: f64) -> Vec<Vec<f64>> {
    match &log.qd {
        Some(qd) => qd.clone(),
        None => (log.q.iter())
            .map(|q| signal::derivative(&log.time_s, &signal::zero_phase_lowpass(&log.time_s, q, cutoff_hz)))
            .collect(),
    }
}

/// The prior's values in [`contact::UNKNOWNS`]' order (the offset's prior is 0).
fn priors(model: &SimModel) -> [f64; 7] {
    let params = model.scenario_params();
    let contact = &model.environment.params;
    let bias = model.sensor.bias_n.unwrap_or([0.0; 3]);
    [
        params.stiffness.stiffness_at(0.0, 0.0),
        0.0,
        contact.damping_n_s_per_m,
        contact.friction_coefficient,
        bias[0],
        bias[1],
        bias[2],
    ]
}

/// The contact stage's parameters' names, in [`contact::UNKNOWNS`]' order (the offset for
/// `k delta`).
const NAMES: [&str; 7] = [STIFFNESS, OFFSET, DAMPING, FRICTION, BIAS[0], BIAS[1], BIAS[2]];

/// The units of [`NAMES`].
const UNITS: [&str; 7] = ["N/m", "m", "N s/m", "1", "N", "N", "N"];
/// What each parameter's size is judged against (a std under a quarter of it counts).
const FLOORS: [f64; 7] = [1000.0, 1e-3, 10.0, 0.02, 0.05, 0.05, 0.05];

/// The parameters from the solution, the identifiability of each, their correlations.
fn report(log: &MeasuredLog, stage: &contact::ContactFit, prior: &[f64; 7], options: &FitOptions) -> FitReport {
    let s = &stage.solution;
    let p = contact::UNKNOWNS.len();
    let (value, cov) = estimates(stage);
    let mut parameters: Vec<FitParameter> = (0..p)
        .map(|i| contact_parameter(i, stage, (value[i], cov[i * p + i]), prior[i], options))
        .collect();
    parameters.push(delay_parameter(stage, options));
    // Correlations among the parameters the solution estimated (held and bound ones have none).
    let kept: Vec<usize> = (0..p)
        .filter(|&i| parameters[i].identifiable && s.determined[i] && stage.held[i].is_none())
        .collect();
    let correlation = (kept.iter())
        .map(|&a| {
            (kept.iter())
                .map(|&b| cov[a * p + b] / (cov[a * p + a] * cov[b * p + b]).sqrt())
                .collect()
        })
        .collect();
    let counts = stage.counts;
    FitReport {
        log: log.source.clone(),
        samples: log.len(),
        stage: "equation error (contact, sensor, joint friction)",
        correlation_names: kept.iter().map(|&i| NAMES[i].to_string()).collect(),
        parameters,
        correlation,
        residual: Residual {
            sigma_n: s.sigma,
            rms_n: s.rms,
            rows: s.rows,
            samples_in_contact: counts.contact,
            samples_free: counts.free,
            samples_sliding: counts.sliding,
        },
        lag_s: stage.delay_s,
        torque_shift_samples: None,
    }
}

/// The values in [`NAMES`]' order (held ones at what they were held at) and their covariance:
/// the offset `delta = (k delta) / k` with its variance by the Jacobian of that change of
/// variables.
fn estimates(stage: &contact::ContactFit) -> (Vec<f64>, Vec<f64>) {
    let s = &stage.solution;
    let p = contact::UNKNOWNS.len();
    let k = stage.held[0].unwrap_or(s.x[0]);
    let mut value = s.x.clone();
    for (v, h) in value.iter_mut().zip(stage.held) {
        if let Some(h) = h {
            *v = h;
        }
    }
    value[0] = k;
    let mut g = vec![0.0; p * p];
    for i in 0..p {
        g[i * p + i] = 1.0;
    }
    if stage.held[1].is_none() {
        value[1] = if k != 0.0 { s.x[1] / k } else { f64::NAN };
        g[p] = if stage.held[0].is_some() {
            0.0
        } else {
            -s.x[1] / (k * k)
        };
        g[p + 1] = 1.0 / k;
    }
    (value, transform(&s.covariance, &g, p))
}

/// Contact parameter `i` from its estimate `(value, variance)`: identifiable when the solution
/// determined it, the motion excites it and its std is under a quarter of its size.
fn contact_parameter(
    i: usize,
    stage: &contact::ContactFit,
    (value, variance): (f64, f64),
    prior: f64,
    options: &FitOptions,
) -> FitParameter {
    let counts = stage.counts;
    let bound = stage.at_bound.iter().find(|b| b.0 == i);
    let std = bound.map_or(variance.sqrt(), |b| b.2);
    let excited = match i {
        0..=2 => counts.contact >= 20,
        // A few samples of a transient's slip are not a slide.
        3 => counts.sliding >= 100,
        _ => true,
    };
    let scale = value.abs().max(prior.abs()).max(FLOORS[i]);
    let fixed = options.fixed.iter().any(|f| f == NAMES[i]);
    let determined = stage.solution.determined[i] || bound.is_some();
    let identifiable = !fixed && determined && excited && std.is_finite() && std < 0.25 * scale;
    let note = if fixed {
        "held at the prior (--fix)".to_string()
    } else if !excited && i == 3 {
        format!(
            "{} samples slide along the surface (100 needed); the friction needs motion along it in contact",
            counts.sliding
        )
    } else if !excited {
        format!(
            "{} samples are in contact; the contact needs the tool pressed on the surface",
            counts.contact
        )
    } else if !identifiable {
        format!(
            "the log does not determine it (std {std:.3e} {} against a scale of {scale:.3e})",
            UNITS[i]
        )
    } else if let Some(&(_, free, free_std)) = bound {
        let why = if i == 2 {
            "a force that lags more than a pure delay, such as a sensor's filter, reads as negative damping"
        } else {
            "no friction, or a model mismatch"
        };
        format!("at its bound 0: the free fit gave {free:.4e} +- {free_std:.1e} ({why})")
    } else if i == 1 {
        "moves environment.placement.origin_m along the surface's normal".to_string()
    } else {
        String::new()
    };
    FitParameter {
        name: NAMES[i].to_string(),
        value: if identifiable { value } else { prior },
        std: identifiable.then_some(std),
        prior,
        identifiable,
        unit: UNITS[i],
        note,
    }
}

/// The sensor's delay: identifiable when the cost's curvature gives a std under a quarter of
/// it (or of half a millisecond).
fn delay_parameter(stage: &contact::ContactFit, options: &FitOptions) -> FitParameter {
    let fixed = options.fixed.iter().any(|f| f == DELAY);
    let ok = !fixed && stage.delay_std_s.is_finite() && stage.delay_std_s < 0.25 * stage.delay_s.abs().max(5e-4);
    FitParameter {
        name: DELAY.to_string(),
        value: if ok { stage.delay_s } else { 0.0 },
        std: ok.then_some(stage.delay_std_s),
        prior: 0.0,
        identifiable: ok,
        unit: "s",
        note: if fixed {
            "held at 0 (--fix)".to_string()
        } else {
            "the force's lag behind the kinematics; the scenario has no delay field (its sensor filter lags as well)"
                .to_string()
        },
    }
}

/// `G C G^T` for `p x p` row-major matrices, where `C` is NaN on the rows and columns of the
/// unknowns the solution did not determine: a result that depends on one of those is NaN.
fn transform(c: &[f64], g: &[f64], p: usize) -> Vec<f64> {
    let undetermined: Vec<bool> = (0..p).map(|k| c[k * p + k].is_nan()).collect();
    let clean: Vec<f64> = c.iter().map(|v| if v.is_nan() { 0.0 } else { *v }).collect();
    let depends = |i: usize| (0..p).any(|k| g[i * p + k] != 0.0 && undetermined[k]);
    let mut out = vec![0.0; p * p];
    for i in 0..p {
        for j in 0..p {
            out[i * p + j] = if depends(i) || depends(j) {
                f64::NAN
            } else {
                (0..p)
                    .flat_map(|a| (0..p).map(move |b| (a, b)))
                    .map(|(a, b)| g[i * p + a] * clean[a * p + b] * g[j * p + b])
                    .sum()
            };
        }
    }
    out
}

/// The prior scenario with the identifiable parameters written in (the stiffness made
/// constant, the surface moved along its normal) and a comment block saying what was fitted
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

/// The normal force the contact law predicts along the log, with the prior's values and with
/// the fitted ones, beside the measured one (`forcelab fit --report`).
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    /// The log's times, s.
    pub time_s: Vec<f64>,
    /// The measured force along the prior surface's normal, N.
    pub measured_n: Vec<f64>,
    /// `max(0, k d + c d') + n . R b` with the prior's k, c, b and no offset or delay, N.
    pub prior_n: Vec<f64>,
    /// The same with the fitted values and offset, from the kinematics `lag_s` earlier, N.
    pub fitted_n: Vec<f64>,
}

/// The contact law along `log` before and after the fit `report` of it.
pub fn prediction(
    model: &SimModel,
    log: &MeasuredLog,
    report: &FitReport,
    options: &FitOptions,
) -> Result<Prediction, FitError> {
    let kin =
        contact::kinematics(model, log, &joint_rates(log, options.contact.rate_cutoff_hz)).map_err(|message| {
            FitError::Log {
                log: log.source.clone(),
                message,
            }
        })?;
    let value = |name: &str, use_prior: bool| {
        report
            .parameter(name)
            .map_or(0.0, |p| if use_prior { p.prior } else { p.value })
    };
    let law = |use_prior: bool, k: usize| {
        let bias = glam::DVec3::new(
            value(BIAS[0], use_prior),
            value(BIAS[1], use_prior),
            value(BIAS[2], use_prior),
        );
        let (stiffness, damping) = (value(STIFFNESS, use_prior), value(DAMPING, use_prior));
        let offset = if use_prior { 0.0 } else { value(OFFSET, false) };
        let contact = (stiffness * (kin.depth_m[k] + offset) + damping * kin.depth_rate_m_per_s[k]).max(0.0);
        contact + kin.normal[k].dot(kin.world_from_sensor[k] * bias)
    };
    let period = log.mean_period_s();
    let shift = if period > 0.0 {
        (report.lag_s / period).round().max(0.0) as usize
    } else {
        0
    };
    let mut out = Prediction {
        time_s: Vec::new(),
        measured_n: Vec::new(),
        prior_n: Vec::new(),
        fitted_n: Vec::new(),
    };
    // The prior has no delay: its force at sample k; the fit's is the kinematics `shift`
    // samples before.
    for k in shift..log.len() {
        if !(kin.depth_m[k].is_finite() && kin.depth_m[k - shift].is_finite()) {
            continue;
        }
        out.time_s.push(log.time_s[k]);
        out.measured_n.push(kin.normal[k].dot(kin.force_world_n[k]));
        out.prior_n.push(law(true, k));
        out.fitted_n.push(law(false, k - shift));
    }
    Ok(out)
}
