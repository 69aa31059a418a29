//! The contact law's force along a log before and after its fit (`forcelab fit --report`).

use super::{BIAS, DAMPING, FitError, FitOptions, FitReport, OFFSET, STIFFNESS, TILT, contact, joint_rates};
use crate::measured::MeasuredLog;
use crate::sim::SimModel;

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
    /// The same with the fitted values, offset and tilt, from the kinematics `lag_s` earlier, N.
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
        let [x, y] = kin.tilt_lever_m[k];
        let offset = if use_prior {
            0.0
        } else {
            value(OFFSET, false) - value(TILT[0], false) * x - value(TILT[1], false) * y
        };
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
