//! Metrics of a run, computed from its trace.
//!
//! Definitions (f_d the desired force, e = f_d - f the measured error):
//! - first contact: the first step whose true contact force is positive;
//! - impact peak: the largest measured force within 1 s after first contact; overshoot is
//!   `(peak - f_d) / f_d` in %;
//! - settling time: from first contact until the force enters the band `|e| <= band f_d` and
//!   then stays in it for `settle_hold_s` (None if it never does);
//! - steady-state error: mean e over the last `steady_window_s` of the run;
//! - moving in contact: steps where the path reference moves and the controller is in contact,
//!   after the settling time (or 0.5 s after first contact if it never settles); RMS and max |e|;
//! - contact losses: transitions of the controller's contact state from in to out.

use serde::Serialize;

use crate::scenario::MetricsSpec;
use crate::trace::Trace;

/// The numbers that summarise a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Metrics {
    /// Desired force, N.
    pub force_desired_n: f64,
    /// First true contact, s.
    pub first_contact_time_s: Option<f64>,
    /// Largest measured force within 1 s of first contact, N.
    pub impact_peak_n: Option<f64>,
    /// Overshoot of that peak over f_d, %.
    pub overshoot_percent: Option<f64>,
    /// Time from first contact to settled, s.
    pub settling_time_s: Option<f64>,
    /// Mean error over the last window, N.
    pub steady_state_error_n: f64,
    /// RMS error while moving in contact, N.
    pub rms_error_moving_n: Option<f64>,
    /// Largest |error| while moving in contact, N.
    pub max_abs_error_moving_n: Option<f64>,
    /// Largest |error| while moving in contact, % of f_d.
    pub max_abs_error_moving_percent: Option<f64>,
    /// Contact losses after first contact.
    pub contact_losses: usize,
    /// Steps that counted as moving in contact.
    pub moving_samples: usize,
}

/// Computes the metrics; `moving(t)` says whether the path reference moves at t.
pub fn compute(trace: &Trace, spec: &MetricsSpec, moving: impl Fn(f64) -> bool) -> Metrics {
    let rows = &trace.rows;
    let Some(first) = rows.first() else {
        return Metrics::default();
    };
    let f_d = first.force_desired_n;
    let mut m = Metrics {
        force_desired_n: f_d,
        ..Metrics::default()
    };
    let dt = if rows.len() > 1 {
        rows[1].time_s - rows[0].time_s
    } else {
        0.0
    };
    let contact_idx = rows.iter().position(|r| r.force_true_n > 0.0);
    if let Some(ci) = contact_idx {
        let t_c = rows[ci].time_s;
        m.first_contact_time_s = Some(t_c);
        let peak = rows[ci..]
            .iter()
            .take_while(|r| r.time_s <= t_c + 1.0)
            .map(|r| r.force_n)
            .fold(f64::MIN, f64::max);
        m.impact_peak_n = Some(peak);
        m.overshoot_percent = Some(100.0 * (peak - f_d) / f_d);
        let band = spec.settle_band * f_d;
        let hold = (spec.settle_hold_s / dt.max(1e-12)).round() as usize;
        let mut run = 0usize;
        for (k, r) in rows[ci..].iter().enumerate() {
            if (f_d - r.force_n).abs() <= band {
                run += 1;
                if run >= hold.max(1) {
                    let entered = rows[ci + k + 1 - run].time_s;
                    m.settling_time_s = Some(entered - t_c);
                    break;
                }
            } else {
                run = 0;
            }
        }
        let from = t_c + m.settling_time_s.unwrap_or(0.5);
        let errs: Vec<f64> = rows[ci..]
            .iter()
            .filter(|r| r.time_s >= from && r.in_contact && moving(r.time_s))
            .map(|r| f_d - r.force_n)
            .collect();
        if !errs.is_empty() {
            let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
            let max = errs.iter().fold(0.0_f64, |a, e| a.max(e.abs()));
            m.rms_error_moving_n = Some(rms);
            m.max_abs_error_moving_n = Some(max);
            m.max_abs_error_moving_percent = Some(100.0 * max / f_d);
        }
        m.moving_samples = errs.len();
        m.contact_losses = rows[ci..]
            .windows(2)
            .filter(|w| w[0].in_contact && !w[1].in_contact)
            .count();
    }
    let t_end = rows.last().map_or(0.0, |r| r.time_s);
    let tail: Vec<f64> = rows
        .iter()
        .filter(|r| r.time_s > t_end - spec.steady_window_s)
        .map(|r| f_d - r.force_n)
        .collect();
    m.steady_state_error_n = if tail.is_empty() {
        0.0
    } else {
        tail.iter().sum::<f64>() / tail.len() as f64
    };
    m
}
