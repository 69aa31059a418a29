//! Metrics of a run, computed from its trace.
//!
//! Definitions (f_d the desired force of each row, which may change during a run, e = f_d - f
//! the measured error):
//! - first contact: the first step whose true contact force is positive;
//! - impact peak: the largest measured force within 1 s after first contact; overshoot is
//!   `(peak - f_d) / f_d` in %, with the f_d of the peak's row;
//! - settling time: from first contact until the force enters the band `|e| <= band f_d` and
//!   then stays in it for `settle_hold_s` (None if it never does);
//! - steady-state error: mean e over the last `steady_window_s` of the run;
//! - moving in contact: steps where the path reference moves and the controller is in contact,
//!   after the settling time (or 0.5 s after first contact if it never settles); RMS and max |e|;
//! - contact losses: transitions of the controller's contact state from in to out;
//! - separations: transitions of the true contact (the tool touching the surface) from in to
//!   out after first contact. A tool that chatters (the SO-101 standing at the crack's middle
//!   at 80 kN/m: the true force 0-56 N at about 30 Hz) can keep the controller's detector, which
//!   reads the filtered measured force, in contact: contact losses 0, separations in the
//!   hundreds.
//! - standing oscillation: over the run's standing end (the trailing rows in contact where the
//!   path reference no longer moves, from 0.3 s after first contact, at least
//!   [`MIN_STANDING_S`] long), the RMS of the measured force about its least-squares line in
//!   the first and in the second half. A stable loop with a constant reference rings down:
//!   the second half's RMS falls below the first's. One that does not
//!   ([`StandingOscillation::sustained`]: a limit cycle, or a small-signal instability growing)
//!   is what the sweep's `oscillating` status and `forcelab run` report.

use serde::{Deserialize, Serialize};

use crate::trace::{Trace, TraceRow};

/// The numbers that summarise a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Metrics {
    /// Desired force at the start of the run, N.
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
    /// Times the tool left the surface (true contact) after first contact.
    pub separations: usize,
    /// Steps that counted as moving in contact.
    pub moving_samples: usize,
    /// The smallest manipulability `sqrt(det(J J^T))` of the task Jacobian over the run, m^3
    /// (how close the path came to a singularity).
    pub min_manipulability_m3: Option<f64>,
    /// The force's oscillation over the standing end of the run (None: the run does not end
    /// standing in contact for [`MIN_STANDING_S`]).
    pub standing_oscillation: Option<StandingOscillation>,
}

/// The shortest standing end the oscillation is judged on, s.
pub const MIN_STANDING_S: f64 = 0.2;
/// A standing oscillation is sustained when its second half's RMS is at least this fraction of
/// the first half's (it decayed by less than a fifth over half the stretch).
pub const SUSTAINED_RATIO: f64 = 0.8;

/// The force's oscillation over the standing end of a run: RMS about a least-squares line in
/// each half of the stretch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StandingOscillation {
    /// When the stretch starts, s.
    pub from_s: f64,
    /// Its length, s.
    pub length_s: f64,
    /// RMS of the first half, N.
    pub early_rms_n: f64,
    /// RMS of the second half, N.
    pub late_rms_n: f64,
}

impl StandingOscillation {
    /// Does not ring down: the second half's RMS above `floor_n` (what sensor noise and
    /// rounding leave: [`oscillation_floor_n`]) and at least [`SUSTAINED_RATIO`] of the first's.
    pub fn sustained(&self, floor_n: f64) -> bool {
        self.late_rms_n > floor_n && self.late_rms_n >= SUSTAINED_RATIO * self.early_rms_n
    }
}

/// The RMS a standing loop may keep without oscillating: 0.5 % of f_d, or three times the
/// sensor's noise standard deviation where that is more.
pub fn oscillation_floor_n(force_desired_n: f64, noise_std_n: f64) -> f64 {
    (0.005 * force_desired_n.abs()).max(3.0 * noise_std_n)
}

/// RMS of `y` about its least-squares line over `t`.
fn detrended_rms(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (tm, ym) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let stt: f64 = t.iter().map(|a| (a - tm) * (a - tm)).sum();
    let sty: f64 = t.iter().zip(y).map(|(a, b)| (a - tm) * (b - ym)).sum();
    let slope = if stt > 0.0 { sty / stt } else { 0.0 };
    let ss: f64 = t
        .iter()
        .zip(y)
        .map(|(a, b)| {
            let r = b - ym - slope * (a - tm);
            r * r
        })
        .sum();
    (ss / n).sqrt()
}

/// The standing end of `rows` (see the module's definitions), from `earliest_s` on.
fn standing_oscillation(
    rows: &[TraceRow],
    earliest_s: f64,
    moving: impl Fn(f64) -> bool,
) -> Option<StandingOscillation> {
    let tail = rows
        .iter()
        .rev()
        .take_while(|r| r.time_s >= earliest_s && r.in_contact && r.touching && !moving(r.time_s))
        .count();
    let stretch = &rows[rows.len() - tail..];
    let (first, last) = (stretch.first()?, stretch.last()?);
    let length_s = last.time_s - first.time_s;
    if length_s < MIN_STANDING_S || stretch.len() < 8 {
        return None;
    }
    let (early, late) = stretch.split_at(stretch.len() / 2);
    let rms = |part: &[TraceRow]| {
        let t: Vec<f64> = part.iter().map(|r| r.time_s).collect();
        let f: Vec<f64> = part.iter().map(|r| r.force_n).collect();
        detrended_rms(&t, &f)
    };
    Some(StandingOscillation {
        from_s: first.time_s,
        length_s,
        early_rms_n: rms(early),
        late_rms_n: rms(late),
    })
}

/// Windows of the metrics (a scenario's `[metrics]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// How long the force must stay within the band for "settled", s.
    #[serde(default = "half_second")]
    pub settle_hold_s: f64,
    /// Band for settling, fraction of f_d.
    #[serde(default = "five_percent")]
    pub settle_band: f64,
    /// Window at the end of the run for the steady-state error, s.
    #[serde(default = "half_second")]
    pub steady_window_s: f64,
}

fn half_second() -> f64 {
    0.5
}

fn five_percent() -> f64 {
    0.05
}

impl Default for MetricsSpec {
    fn default() -> Self {
        Self {
            settle_hold_s: 0.5,
            settle_band: 0.05,
            steady_window_s: 0.5,
        }
    }
}

/// The time from first contact (the first of `from_contact`) until the force enters the
/// settling band and stays there for the hold time; None where it never does.
fn settling_time(from_contact: &[TraceRow], spec: &MetricsSpec, dt: f64) -> Option<f64> {
    let t_c = from_contact.first()?.time_s;
    let hold = (spec.settle_hold_s / dt.max(1e-12)).round() as usize;
    let mut run = 0usize;
    for (k, r) in from_contact.iter().enumerate() {
        if (r.force_desired_n - r.force_n).abs() <= spec.settle_band * r.force_desired_n {
            run += 1;
            if run >= hold.max(1) {
                let entered = from_contact[k + 1 - run].time_s;
                return Some(entered - t_c);
            }
        } else {
            run = 0;
        }
    }
    None
}

/// Computes the metrics; `moving(t)` says whether the path reference moves at t.
pub fn compute(trace: &Trace, spec: &MetricsSpec, moving: impl Fn(f64) -> bool) -> Metrics {
    let rows = &trace.rows;
    let Some(first) = rows.first() else {
        return Metrics::default();
    };
    let mut m = Metrics {
        force_desired_n: first.force_desired_n,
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
        let peak_row = rows[ci..]
            .iter()
            .take_while(|r| r.time_s <= t_c + 1.0)
            .fold(&rows[ci], |best, r| if r.force_n > best.force_n { r } else { best });
        let (peak, f_d_peak) = (peak_row.force_n, peak_row.force_desired_n);
        m.impact_peak_n = Some(peak);
        m.overshoot_percent = Some(100.0 * (peak - f_d_peak) / f_d_peak);
        m.settling_time_s = settling_time(&rows[ci..], spec, dt);
        let from = t_c + m.settling_time_s.unwrap_or(0.5);
        // (error, f_d) of each moving row.
        let errs: Vec<(f64, f64)> = rows[ci..]
            .iter()
            .filter(|r| r.time_s >= from && r.in_contact && moving(r.time_s))
            .map(|r| (r.force_desired_n - r.force_n, r.force_desired_n))
            .collect();
        if !errs.is_empty() {
            let rms = (errs.iter().map(|(e, _)| e * e).sum::<f64>() / errs.len() as f64).sqrt();
            let (max, f_d_max) =
                errs.iter().fold(
                    (0.0_f64, errs[0].1),
                    |a, (e, f_d)| if e.abs() > a.0 { (e.abs(), *f_d) } else { a },
                );
            m.rms_error_moving_n = Some(rms);
            m.max_abs_error_moving_n = Some(max);
            m.max_abs_error_moving_percent = Some(100.0 * max / f_d_max);
        }
        m.moving_samples = errs.len();
        m.contact_losses = rows[ci..]
            .windows(2)
            .filter(|w| w[0].in_contact && !w[1].in_contact)
            .count();
        m.separations = rows[ci..]
            .windows(2)
            .filter(|w| w[0].touching && !w[1].touching)
            .count();
        m.standing_oscillation = standing_oscillation(&rows[ci..], t_c + 0.3, &moving);
    }
    let t_end = rows.last().map_or(0.0, |r| r.time_s);
    let tail: Vec<f64> = rows
        .iter()
        .filter(|r| r.time_s > t_end - spec.steady_window_s)
        .map(|r| r.force_desired_n - r.force_n)
        .collect();
    m.steady_state_error_n = if tail.is_empty() {
        0.0
    } else {
        tail.iter().sum::<f64>() / tail.len() as f64
    };
    m.min_manipulability_m3 = rows
        .iter()
        .map(|r| r.manipulability_m3)
        .filter(|w| w.is_finite())
        .reduce(f64::min);
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::TraceRow;

    /// A 1-kHz trace from `force(t)` and `f_d(t)`, in contact from first touch on.
    fn trace(seconds: f64, f_d: impl Fn(f64) -> f64, force: impl Fn(f64) -> f64) -> Trace {
        let rows = (0..(seconds * 1000.0).round() as usize)
            .map(|k| {
                let t = k as f64 / 1000.0;
                let f = force(t);
                TraceRow {
                    time_s: t,
                    force_desired_n: f_d(t),
                    force_n: f,
                    force_true_n: f,
                    in_contact: f > 0.0,
                    touching: f > 0.0,
                    ..TraceRow::default()
                }
            })
            .collect();
        Trace {
            rows,
            dof: 3,
            joint_values: Vec::new(),
        }
    }

    /// Contact at 0.1 s, a linear rise to a 30-N peak at 0.2 s, a linear fall to 20 N at 0.3 s,
    /// then 20 N with a 0.5-N, 4-Hz sine while the path moves (1-3 s).
    #[test]
    fn metrics_of_a_synthetic_impact_and_tracking_run() {
        let force = |t: f64| {
            if t < 0.1 {
                0.0
            } else if t < 0.2 {
                300.0 * (t - 0.1)
            } else if t < 0.3 {
                30.0 - 100.0 * (t - 0.2)
            } else {
                20.0 + 0.5 * (std::f64::consts::TAU * 4.0 * t).sin()
            }
        };
        let tr = trace(4.0, |_| 20.0, force);
        let m = compute(&tr, &MetricsSpec::default(), |t| (1.0..3.0).contains(&t));
        assert!((m.first_contact_time_s.unwrap() - 0.101).abs() < 1e-12, "{m:?}");
        assert!((m.impact_peak_n.unwrap() - 30.0).abs() < 0.31);
        assert!((m.overshoot_percent.unwrap() - 50.0).abs() < 1.6);
        // The band is 5 % of 20 N = 1 N: entered at 0.29 s (force 21 N), 0.189 s after contact.
        assert!(
            (m.settling_time_s.unwrap() - 0.189).abs() < 1.5e-3,
            "{:?}",
            m.settling_time_s
        );
        // RMS of a 0.5-N sine over whole periods: 0.5 / sqrt 2.
        assert!((m.rms_error_moving_n.unwrap() - 0.5 / 2f64.sqrt()).abs() < 1e-3);
        assert!((m.max_abs_error_moving_n.unwrap() - 0.5).abs() < 1e-3);
        assert!((m.max_abs_error_moving_percent.unwrap() - 2.5).abs() < 5e-3);
        assert_eq!(m.moving_samples, 2000);
        assert_eq!(m.contact_losses, 0);
        assert!(m.steady_state_error_n.abs() < 1e-3);
    }

    /// f_d steps from 20 to 30 N at 2 s and the force follows it exactly: every error is zero
    /// when each row's own f_d is used (the first row's would give 10 N errors).
    #[test]
    fn errors_use_each_rows_desired_force() {
        let f_d = |t: f64| if t < 2.0 { 20.0 } else { 30.0 };
        let tr = trace(4.0, f_d, |t| if t < 0.1 { 0.0 } else { f_d(t) });
        let m = compute(&tr, &MetricsSpec::default(), |t| t >= 1.0);
        assert_eq!(m.force_desired_n, 20.0);
        assert_eq!(m.rms_error_moving_n, Some(0.0));
        assert_eq!(m.max_abs_error_moving_percent, Some(0.0));
        assert_eq!(m.steady_state_error_n, 0.0);
        assert_eq!(m.overshoot_percent, Some(0.0));
    }

    /// The tool chatters (the true contact breaks every 10 ms for 2 ms between 1 and 2 s) while
    /// the controller's detector, on the filtered force, stays in contact: no contact loss, a
    /// hundred separations.
    #[test]
    fn chatter_the_detector_does_not_see_counts_as_separations() {
        let mut tr = trace(3.0, |_| 20.0, |t| if t < 0.1 { 0.0 } else { 20.0 });
        for r in &mut tr.rows {
            let ms = (r.time_s * 1000.0).round() as i64;
            if (1000..2000).contains(&ms) && ms % 10 < 2 {
                r.touching = false;
            }
        }
        let m = compute(&tr, &MetricsSpec::default(), |_| false);
        assert_eq!(m.contact_losses, 0);
        assert_eq!(m.separations, 100);
    }

    #[test]
    fn a_lost_contact_is_counted_and_an_empty_trace_gives_defaults() {
        let force = |t: f64| if t < 0.1 || (1.0..1.01).contains(&t) { 0.0 } else { 20.0 };
        let m = compute(&trace(2.0, |_| 20.0, force), &MetricsSpec::default(), |_| false);
        assert_eq!(m.contact_losses, 1);
        assert_eq!(m.separations, 1);
        assert_eq!(m.rms_error_moving_n, None);
        assert_eq!(
            compute(&Trace::default(), &MetricsSpec::default(), |_| true),
            Metrics::default()
        );
    }

    /// The standing end: a 40-Hz ring that decays (time constant 0.1 s) is not sustained; one of
    /// constant amplitude, or growing, is; noise below the floor is not; a run that moves to
    /// its end has no standing stretch.
    #[test]
    fn a_standing_oscillation_that_does_not_ring_down_is_sustained() {
        use std::f64::consts::TAU;
        let stands_after = |t: f64| (0.2..1.0).contains(&t);
        let ring = |envelope: fn(f64) -> f64| {
            move |t: f64| {
                if t < 0.1 {
                    0.0
                } else {
                    20.0 + envelope(t) * (TAU * 40.0 * t).sin()
                }
            }
        };
        let floor = oscillation_floor_n(20.0, 0.0);
        assert_eq!(floor, 0.1);
        let judge = |force: &dyn Fn(f64) -> f64| {
            let m = compute(&trace(1.5, |_| 20.0, force), &MetricsSpec::default(), stands_after);
            m.standing_oscillation.expect("a standing end from 1.0 to 1.5 s")
        };
        let decaying = judge(&ring(|t| 2.0 * (-(t - 1.0) / 0.1).exp()));
        assert!((decaying.from_s - 1.0).abs() < 1e-9 && (decaying.length_s - 0.499).abs() < 1e-9);
        assert!(decaying.late_rms_n < 0.2 * decaying.early_rms_n, "{decaying:?}");
        assert!(!decaying.sustained(floor));
        let constant = judge(&ring(|_| 0.74));
        assert!((constant.late_rms_n - 0.74 / 2f64.sqrt()).abs() < 0.01, "{constant:?}");
        assert!(constant.sustained(floor));
        let growing = judge(&ring(|t| 0.5 * ((t - 1.0) / 0.3).exp()));
        assert!(growing.sustained(floor), "{growing:?}");
        let tiny = judge(&ring(|_| 0.05));
        assert!(!tiny.sustained(floor), "{tiny:?}");
        // A ramp in the mean (the integral still converging) is not an oscillation.
        let ramp = judge(&|t: f64| if t < 0.1 { 0.0 } else { 20.0 + 0.5 * t });
        assert!(ramp.late_rms_n < 1e-9 && !ramp.sustained(floor), "{ramp:?}");
        let moving_to_the_end = compute(&trace(1.5, |_| 20.0, ring(|_| 0.74)), &MetricsSpec::default(), |t| {
            t > 0.2
        });
        assert_eq!(moving_to_the_end.standing_oscillation, None);
    }
}
