//! The model's force along a log before and after its fit (`forcelab fit --report`): the
//! contact law and the sensor simulated along the log's motion.

use super::parameters::REFINED_NAMES;
use super::{FitError, FitOptions, FitReport, contact, joint_rates, output_error};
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
    /// The model's force along the normal ([`output_error::simulate`]: the contact law, the bias,
    /// the prior's sensor filter) with the prior's values, no offset, tilt or delay, N.
    pub prior_n: Vec<f64>,
    /// The same with the fitted values, offset, tilt and delay (`lag_s`), N.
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
    let values = |use_prior: bool| {
        let mut theta = [0.0; output_error::Q];
        for (slot, name) in theta.iter_mut().zip(REFINED_NAMES) {
            *slot = value(name, use_prior);
        }
        if !use_prior {
            theta[output_error::DELAY] = report.lag_s;
        }
        theta
    };
    let sensor = output_error::SensorModel::of(model, log.mean_period_s(), options.contact.max_delay_s);
    let (mut scratch, mut prior, mut fitted) = (Vec::new(), Vec::new(), Vec::new());
    output_error::simulate(&kin, &values(true), &sensor, &mut scratch, &mut prior);
    output_error::simulate(&kin, &values(false), &sensor, &mut scratch, &mut fitted);
    let mut out = Prediction {
        time_s: Vec::new(),
        measured_n: Vec::new(),
        prior_n: Vec::new(),
        fitted_n: Vec::new(),
    };
    for k in 0..log.len() {
        if !kin.depth_m[k].is_finite() {
            continue;
        }
        let n = kin.normal[k];
        out.time_s.push(log.time_s[k]);
        out.measured_n.push(n.dot(kin.force_world_n[k]));
        out.prior_n.push(n.dot(prior[k]));
        out.fitted_n.push(n.dot(fitted[k]));
    }
    Ok(out)
}
