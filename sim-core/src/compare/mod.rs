//! A log beside a simulation (`forcelab compare`): the measured and the simulated force along
//! the surface's normal, tool position and joint torques on one timeline, aligned by the contact
//! onset and refined by the force's least-squares cross-correlation, with the mismatch per
//! channel (RMS, NRMSE, peak, the lag).
//!
//! The simulation is the run the caller hands in: `forcelab compare` runs the scenario made to
//! follow the log's motion ([`log_motion`]: the log's start pose, the path's timing fitted to the
//! log's travel), or with `--scenario-motion` the scenario's own path and timing.

pub mod log_motion;

pub use log_motion::{LogMotion, following, log_motion};

use serde::Serialize;

use crate::fit::contact::{self, Kinematics};
use crate::measured::MeasuredLog;
use crate::sim::SimModel;
use crate::trace::{Trace, TraceRow};

/// One channel on the log's times.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    /// Its name (`force_normal_n`, `tip_x_m`, ..., `tau_<joint>_n_m`).
    pub name: String,
    /// The unit.
    pub unit: &'static str,
    /// The log's times where the simulation covers them, s (the log's clock).
    pub time_s: Vec<f64>,
    /// The log's values.
    pub measured: Vec<f64>,
    /// The simulation's, interpolated onto `time_s` after the lag.
    pub simulated: Vec<f64>,
}

/// How far apart one channel is.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mismatch {
    /// The channel.
    pub name: String,
    /// Its unit.
    pub unit: &'static str,
    /// RMS of simulated minus measured.
    pub rms: f64,
    /// That over the measured values' range (max - min; NaN for a constant channel).
    pub nrmse: f64,
    /// The largest absolute difference.
    pub peak: f64,
    /// Samples compared.
    pub samples: usize,
}

/// A comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// The simulation's time plus this is the log's time, s.
    pub lag_s: f64,
    /// When the log's force first exceeds the threshold (log clock), s.
    pub onset_log_s: Option<f64>,
    /// When the simulation's does (simulation clock), s.
    pub onset_sim_s: Option<f64>,
    /// The channels' mismatch.
    pub mismatch: Vec<Mismatch>,
    /// The channels.
    #[serde(skip)]
    pub channels: Vec<Channel>,
    /// The log's motion the simulation followed (None: the scenario's own).
    pub followed: Option<LogMotion>,
}

/// How to align.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompareOptions {
    /// The force that marks contact, N.
    pub contact_force_n: f64,
    /// How far the cross-correlation moves the onsets' lag either way, s.
    pub search_s: f64,
    /// The window after the log's onset the cross-correlation compares, s.
    pub window_s: f64,
    /// The rate filter for a log without joint rates, Hz.
    pub rate_cutoff_hz: f64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        Self {
            contact_force_n: 2.0,
            search_s: 0.1,
            window_s: 1.0,
            rate_cutoff_hz: 200.0,
        }
    }
}

/// The log beside the simulated `trace` of `model`'s scenario.
pub fn compare(
    model: &SimModel,
    log: &MeasuredLog,
    trace: &Trace,
    options: &CompareOptions,
) -> Result<Comparison, String> {
    if trace.rows.len() < 2 {
        return Err("the simulation has fewer than two samples".into());
    }
    let rates = crate::fit::joint_rates(log, options.rate_cutoff_hz);
    let kin = contact::kinematics(model, log, &rates)?;
    let measured_force: Vec<f64> = (0..log.len())
        .map(|k| kin.normal[k].dot(kin.force_world_n[k]))
        .collect();
    let sim_time: Vec<f64> = trace.rows.iter().map(|r| r.time_s).collect();
    let sim_force: Vec<f64> = trace.rows.iter().map(|r| r.force_n).collect();
    let onset = |t: &[f64], f: &[f64]| f.iter().position(|v| *v > options.contact_force_n).map(|k| t[k]);
    let onset_log_s = onset(&log.time_s, &measured_force);
    let onset_sim_s = onset(&sim_time, &sim_force);
    let lag_s = match (onset_log_s, onset_sim_s) {
        (Some(a), Some(b)) => refine_lag(
            a - b,
            a,
            (&log.time_s, &measured_force),
            (&sim_time, &sim_force),
            options,
        ),
        // No contact in one of them: the clocks' starts.
        _ => log.time_s[0] - sim_time[0],
    };
    let channels = all_channels(log, &kin, (&measured_force, &sim_force), trace, lag_s);
    let mismatch = channels.iter().map(mismatch_of).collect();
    Ok(Comparison {
        lag_s,
        onset_log_s,
        onset_sim_s,
        mismatch,
        channels,
        followed: None,
    })
}

/// The log as a trace of `model`'s scenario, for drawing beside a run (the GUI's log overlay):
/// per sample its time, the measured force along the prior surface's normal (as `force_n`
/// and `force_true_n`, in contact where it exceeds `options.contact_force_n`), the tool's
/// centre (`tip_m`, and along the task's force axis `tip_force_axis_m`), the joint angles and,
/// where the log has them, the commanded torques (else NaN). The columns a log does not have
/// (the desired force, the integral, the estimates) are NaN.
pub fn log_trace(model: &SimModel, log: &MeasuredLog, options: &CompareOptions) -> Result<Trace, String> {
    let rates = crate::fit::joint_rates(log, options.rate_cutoff_hz);
    let kin = contact::kinematics(model, log, &rates)?;
    let n = log.joint_names.len();
    let u = model.controller.frame.world_from_task.x_axis;
    let mut trace = Trace::new(n);
    let (mut q, mut tau) = (vec![0.0; n], vec![f64::NAN; n]);
    let nan = vec![f64::NAN; n];
    for k in 0..log.len() {
        let force = kin.normal[k].dot(kin.force_world_n[k]);
        let centre = kin.centre[k];
        let row = TraceRow {
            time_s: log.time_s[k],
            force_desired_n: f64::NAN,
            force_n: force,
            force_true_n: force,
            in_contact: force > options.contact_force_n,
            touching: force > options.contact_force_n,
            tip_m: centre.to_array(),
            tip_force_axis_m: u.dot(centre),
            wall_depth_m: f64::NAN,
            wall_estimate_m: f64::NAN,
            path_desired_m: f64::NAN,
            path_m: f64::NAN,
            lateral_error_m: f64::NAN,
            integral_n: f64::NAN,
            stiffness_n_per_m: f64::NAN,
            manipulability_m3: f64::NAN,
            normal_world: kin.normal[k].to_array(),
            force_tangential_n: (kin.force_world_n[k] - kin.normal[k] * force).length(),
            path_distance_m: f64::NAN,
            force_sensor_world_n: kin.force_world_n[k].to_array(),
        };
        log.q_at(k, &mut q);
        if let Some(t) = &log.tau {
            for (j, column) in t.iter().enumerate() {
                tau[j] = column[k];
            }
        }
        trace.push(row, &tau, &nan, &nan, &q);
    }
    Ok(trace)
}

/// Every channel: the normal force, the tool position, the joint torques when the log has them.
fn all_channels(
    log: &MeasuredLog,
    kin: &Kinematics,
    (measured_force, sim_force): (&[f64], &[f64]),
    trace: &Trace,
    lag_s: f64,
) -> Vec<Channel> {
    let sim_time: Vec<f64> = trace.rows.iter().map(|r| r.time_s).collect();
    let mut channels = vec![channel(
        "force_normal_n",
        "N",
        &log.time_s,
        measured_force,
        (&sim_time, sim_force),
        lag_s,
    )];
    let axes = ["tip_x_m", "tip_y_m", "tip_z_m"];
    for (axis, name) in axes.iter().enumerate() {
        let measured: Vec<f64> = kin.centre.iter().map(|c| c.to_array()[axis]).collect();
        let simulated: Vec<f64> = trace.rows.iter().map(|r| r.tip_m[axis]).collect();
        channels.push(channel(
            name,
            "m",
            &log.time_s,
            &measured,
            (&sim_time, &simulated),
            lag_s,
        ));
    }
    if let Some(tau) = &log.tau {
        let names = trace.column_names();
        for (j, measured) in tau.iter().enumerate() {
            let Some(c) = names.iter().position(|n| *n == format!("tau_{j}_n_m")) else {
                continue;
            };
            let name = format!("tau_{}_n_m", log.joint_names[j]);
            channels.push(channel(
                &name,
                "N m",
                &log.time_s,
                measured,
                (&sim_time, &trace.column(c)),
                lag_s,
            ));
        }
    }
    channels
}

/// The lag near `lag0` (steps of the log's period, `options.search_s` either way) whose
/// simulated force best matches the log's over the window after the log's onset.
fn refine_lag(
    lag0: f64,
    onset_log_s: f64,
    log: (&[f64], &[f64]),
    sim: (&[f64], &[f64]),
    options: &CompareOptions,
) -> f64 {
    let (t_log, f_log) = log;
    let period = (t_log[t_log.len() - 1] - t_log[0]) / (t_log.len() - 1) as f64;
    let steps = (options.search_s / period).round() as i64;
    let window: Vec<usize> = (0..t_log.len())
        .filter(|&k| t_log[k] >= onset_log_s - options.search_s && t_log[k] <= onset_log_s + options.window_s)
        .collect();
    let cost = |lag: f64| {
        let (mut sum, mut count) = (0.0, 0usize);
        for &k in &window {
            if let Some(s) = interpolate(sim, t_log[k] - lag) {
                sum += (s - f_log[k]).powi(2);
                count += 1;
            }
        }
        if count == 0 { f64::INFINITY } else { sum / count as f64 }
    };
    let best = (-steps..=steps)
        .map(|i| lag0 + i as f64 * period)
        .min_by(|a, b| cost(*a).total_cmp(&cost(*b)))
        .unwrap_or(lag0);
    // To the nanosecond: a sum of sample times is no finer, and -1e-18 s reads as -0.
    (best * 1e9).round() / 1e9
}

/// `(times, values)` at `t` by linear interpolation; None outside.
fn interpolate((times, values): (&[f64], &[f64]), t: f64) -> Option<f64> {
    let (first, last) = (*times.first()?, *times.last()?);
    if !(t >= first && t <= last) {
        return None;
    }
    let k = times
        .partition_point(|x| *x <= t)
        .saturating_sub(1)
        .min(times.len() - 2);
    let (t0, t1) = (times[k], times[k + 1]);
    let u = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    Some(values[k] + u * (values[k + 1] - values[k]))
}

/// The channel on the log's times the simulation covers after the lag.
fn channel(
    name: &str,
    unit: &'static str,
    t_log: &[f64],
    measured: &[f64],
    sim: (&[f64], &[f64]),
    lag_s: f64,
) -> Channel {
    let mut c = Channel {
        name: name.to_string(),
        unit,
        time_s: Vec::new(),
        measured: Vec::new(),
        simulated: Vec::new(),
    };
    for (k, &t) in t_log.iter().enumerate() {
        if let Some(s) = interpolate(sim, t - lag_s) {
            c.time_s.push(t);
            c.measured.push(measured[k]);
            c.simulated.push(s);
        }
    }
    c
}

fn mismatch_of(c: &Channel) -> Mismatch {
    let n = c.measured.len();
    let diff = c.simulated.iter().zip(&c.measured).map(|(s, m)| s - m);
    let rms = (diff.clone().map(|d| d * d).sum::<f64>() / n.max(1) as f64).sqrt();
    let peak = diff.map(f64::abs).fold(0.0, f64::max);
    let (lo, hi) = c
        .measured
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    let range = hi - lo;
    Mismatch {
        name: c.name.clone(),
        unit: c.unit,
        rms: if n == 0 { f64::NAN } else { rms },
        nrmse: if range > 0.0 && n > 0 { rms / range } else { f64::NAN },
        peak: if n == 0 { f64::NAN } else { peak },
        samples: n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_exact_on_samples_and_none_outside() {
        let t = [0.0, 1.0, 2.0];
        let v = [0.0, 10.0, 30.0];
        assert_eq!(interpolate((&t, &v), 1.0), Some(10.0));
        assert_eq!(interpolate((&t, &v), 1.5), Some(20.0));
        assert_eq!(interpolate((&t, &v), 2.0), Some(30.0));
        assert_eq!(interpolate((&t, &v), 2.5), None);
        assert_eq!(interpolate((&t, &v), -0.1), None);
    }

    #[test]
    fn a_shifted_copy_is_found_at_its_shift() {
        // A force rising over 20 ms from 0.3 s in the simulation, at 1000.3 s + 4 ms in the
        // log, with a decaying ring.
        let sim_t: Vec<f64> = (0..1000).map(|k| k as f64 * 1e-3).collect();
        let f = |t: f64| {
            let u = ((t - 0.3) / 0.02).clamp(0.0, 1.0);
            let ring = if t > 0.3 {
                5.0 * (-(t - 0.3) * 20.0).exp() * ((t - 0.3) * 60.0).sin()
            } else {
                0.0
            };
            20.0 * u * u * (3.0 - 2.0 * u) + ring
        };
        let sim_f: Vec<f64> = sim_t.iter().map(|t| f(*t)).collect();
        let log_t: Vec<f64> = (0..1000).map(|k| 1000.0 + k as f64 * 1e-3).collect();
        let log_f: Vec<f64> = log_t.iter().map(|t| f(t - 1000.004)).collect();
        // The onsets' lag is 6 ms off the true shift; the correlation finds it.
        let lag = refine_lag(
            1000.01,
            1000.304,
            (&log_t, &log_f),
            (&sim_t, &sim_f),
            &CompareOptions::default(),
        );
        assert!((lag - 1000.004).abs() < 1e-6, "lag {lag}");
    }

    #[test]
    fn the_mismatch_of_a_channel_is_its_difference() {
        let c = Channel {
            name: "x".into(),
            unit: "m",
            time_s: vec![0.0, 1.0, 2.0, 3.0],
            measured: vec![0.0, 1.0, 2.0, 3.0],
            simulated: vec![0.0, 1.0, 2.0, 5.0],
        };
        let m = mismatch_of(&c);
        assert_eq!((m.rms, m.peak, m.samples), (1.0, 2.0, 4));
        assert!((m.nrmse - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn a_log_drawn_as_a_trace_is_the_run_it_came_from() {
        let (model, log, run) = crate::fit::tests::log_of_a_run();
        let trace = log_trace(&model, &log, &CompareOptions::default()).unwrap();
        assert_eq!((trace.rows.len(), trace.dof), (run.rows.len(), run.dof));
        let (mut force, mut tip) = (0.0_f64, 0.0_f64);
        for (a, b) in trace.rows.iter().zip(&run.rows) {
            assert_eq!(a.time_s, b.time_s);
            force = force.max((a.force_n - b.force_n).abs());
            tip = tip.max((a.tip_force_axis_m - b.tip_force_axis_m).abs());
            assert!(a.force_desired_n.is_nan() && a.integral_n.is_nan());
        }
        // The run's force is the sensor's along the controller's force axis, the log's along the
        // surface's normal under the ball: 17 uN apart on 20 N (the tool's small tilt).
        assert!(force < 1e-4 && tip < 1e-9, "force {force} N, tip {tip} m");
        for k in [0, run.rows.len() / 2, run.rows.len() - 1] {
            assert_eq!(trace.joints(k).q_rad.len(), run.joints(k).q_rad.len());
            for (a, b) in trace.joints(k).q_rad.iter().zip(run.joints(k).q_rad) {
                assert!((a - b).abs() < 1e-12);
            }
            for (a, b) in trace.joints(k).tau_n_m.iter().zip(run.joints(k).tau_n_m) {
                assert!((a - b).abs() < 1e-9);
            }
        }
    }
}
