//! The fit's parameters from the stages' solutions: each value with its standard deviation,
//! the prior, whether the log determines it and why not; the correlations.

use super::{
    BIAS, DAMPING, DELAY, FRICTION, FitOptions, FitParameter, FitReport, OFFSET, Residual, STIFFNESS, TILT, contact,
    joints, output_error,
};
use crate::measured::MeasuredLog;
use crate::sim::SimModel;

/// The contact stage's parameters' names, in [`contact::UNKNOWNS`]' order (the offset for
/// `k delta`, the tilts for `k theta`).
pub(super) const NAMES: [&str; contact::P] = [
    STIFFNESS, OFFSET, DAMPING, FRICTION, BIAS[0], BIAS[1], BIAS[2], TILT[0], TILT[1],
];

/// The refinement's values' names, in [`output_error::Q`]'s order: [`NAMES`], then the delay.
pub(super) const REFINED_NAMES: [&str; output_error::Q] = [
    STIFFNESS, OFFSET, DAMPING, FRICTION, BIAS[0], BIAS[1], BIAS[2], TILT[0], TILT[1], DELAY,
];

/// The units of [`NAMES`].
const UNITS: [&str; contact::P] = ["N/m", "m", "N s/m", "1", "N", "N", "N", "rad", "rad"];
/// What each parameter's size is judged against (a std under a quarter of it counts).
const FLOORS: [f64; contact::P] = [1000.0, 1e-3, 10.0, 0.02, 0.05, 0.05, 0.05, 1e-3, 1e-3];

/// The parameters from the solution, the identifiability of each, their correlations.
pub(super) fn report(
    log: &MeasuredLog,
    stage: &contact::ContactFit,
    prior: &[f64; contact::P],
    options: &FitOptions,
) -> FitReport {
    let s = &stage.solution;
    let p = contact::UNKNOWNS.len();
    // The tilts' identifiability first: an identifiable tilt moves the offset to the origin.
    let (value, cov) = estimates(stage, &[]);
    let tilts: Vec<usize> = [7, 8]
        .into_iter()
        .filter(|&i| contact_parameter(i, stage, (value[i], cov[i * p + i]), prior[i], options).identifiable)
        .collect();
    let (value, cov) = estimates(stage, &tilts);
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
        log_notes: log.notes.clone(),
    }
}

/// The values in [`NAMES`]' order (held ones at what they were held at) and their covariance:
/// the tilts `theta = (k theta) / k`, and the offset at the placement's origin, `(k delta) / k`
/// (the offset at the contact points' centre `c`) plus `theta . c` for the tilts in `tilts`
/// (those identifiable: the others are taken as 0), with their variances by the Jacobian of
/// that change of variables.
fn estimates(stage: &contact::ContactFit, tilts: &[usize]) -> (Vec<f64>, Vec<f64>) {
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
    // Each ratio x / k: value, and its row of the Jacobian (d/dk where k is fitted).
    let ratio = |i: usize, g: &mut [f64]| -> f64 {
        g[i * p + i] = 1.0 / k;
        if stage.held[0].is_none() {
            g[i * p] = -s.x[i] / (k * k);
        }
        if k != 0.0 { s.x[i] / k } else { f64::NAN }
    };
    for i in [7, 8].into_iter().filter(|&i| stage.held[i].is_none()) {
        value[i] = ratio(i, &mut g);
    }
    if stage.held[1].is_none() {
        value[1] = ratio(1, &mut g);
    }
    // The offset moved from the contact points' centre to the origin along the tilts.
    let c = stage.lever_centre_m;
    for &i in tilts {
        let lever = c[i - 7];
        value[1] += value[i] * lever;
        for col in 0..p {
            g[p + col] += lever * g[i * p + col];
        }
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
        0..=2 | 7 | 8 => counts.contact >= 20,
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
    } else if i >= 7 && !stage.flat {
        "only a flat part's tilt is fitted".to_string()
    } else if i >= 7 && !identifiable {
        let axis = if i == 7 {
            "x (the path's direction)"
        } else {
            "y (across the path)"
        };
        format!(
            "the contact points do not spread along the surface's {axis} (std {std:.3e} rad): the tilt is one with the offset"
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
    } else if i >= 7 {
        "turns environment.placement.normal (about the placement's origin moved by the offset)".to_string()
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

/// Each joint's friction parameters from the joints' stage.
pub(super) fn joint_parameters(model: &SimModel, fit: &joints::JointFit) -> Vec<FitParameter> {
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

/// The output-error refinement's answer in `report`: each parameter it varied takes its value
/// and std (the note says what the equation-error stage gave), the correlations are among those,
/// the residual and the delay are the refinement's.
pub(super) fn apply_refinement(report: &mut FitReport, refinement: &output_error::Refinement) {
    let names = REFINED_NAMES;
    let kept: Vec<usize> = (0..output_error::Q).filter(|&i| refinement.varied[i]).collect();
    let q = output_error::Q;
    for &i in &kept {
        let Some(p) = report.parameters.iter_mut().find(|p| p.name == names[i]) else {
            continue;
        };
        let start = p.value;
        p.value = refinement.values[i];
        p.std = Some(refinement.covariance[i * q + i].sqrt());
        let from = format!("the equation-error stage gave {start:.4e}");
        p.note = if p.note.starts_with("at its bound 0") {
            format!("{from} (held at its bound 0 there: {})", p.note)
        } else if p.note.is_empty() {
            from
        } else {
            format!("{}; {from}", p.note)
        };
    }
    report.correlation = (kept.iter())
        .map(|&a| {
            (kept.iter())
                .map(|&b| {
                    refinement.covariance[a * q + b]
                        / (refinement.covariance[a * q + a] * refinement.covariance[b * q + b]).sqrt()
                })
                .collect()
        })
        .collect();
    report.correlation_names = kept.iter().map(|&i| names[i].to_string()).collect();
    report.residual.sigma_n = refinement.sigma_n;
    report.residual.rms_n = refinement.rms_n;
    report.residual.rows = refinement.rows;
    if refinement.varied[output_error::DELAY] {
        report.lag_s = refinement.values[output_error::DELAY];
    }
    report.stage = "output error (the contact and the sensor simulated along the log's motion, from the equation-error answer); the joints' friction by equation error";
}
