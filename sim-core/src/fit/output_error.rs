//! The output-error refinement of the contact stage: the contact law and the sensor simulated
//! along the log's motion, their parameters moved until the simulated force matches the
//! measured one (robust Gauss-Newton from the equation-error answer).
//!
//! The equation-error stage ([`super::contact`]) regresses each sample's measured force on
//! that sample's penetration; a sensor whose low-pass filter lags the force breaks it (the lag
//! reads as negative damping, held at 0). Here the model's force is an output: per sample the
//! contact law on the log's kinematics (unilateral: no force where the ball is out of the
//! surface, `max(0, k depth + c depth')` in it, Coulomb friction with the prior's ramp), in the
//! sensor's axes plus the bias, through the prior scenario's first-order low-pass (the
//! simulator's own discretisation) and delayed by a fractional number of samples, and back in
//! world axes. Every sample counts (in contact, away, at a contact loss), with Huber's weights.
//! The Jacobian is central differences of that simulation (a cheap one: no dynamics), the
//! step a robust linear solve ([`super::lsq`]) halved until the robust cost falls. The motion is
//! the log's: the position is an input here, not an output (the arm's closed loop is not
//! simulated).

use glam::DVec3;

use super::contact::{Kinematics, P};
use super::lsq::{Rows, robust_scale};

/// The refined values' order: the contact stage's unknowns as physical values (stiffness N/m,
/// the surface's offset at the placement's origin m, damping N s/m, friction coefficient, bias
/// on the sensor's x, y, z N, the tilts rad), then the delay s.
pub const Q: usize = P + 1;
/// The delay's index in the refined values.
pub const DELAY: usize = P;

/// The most samples whose residual rows enter a step (evenly strided; the simulation itself
/// runs over every sample, so that the filter sees the whole force).
pub const MAX_ROW_SAMPLES: usize = 40_000;
/// The most Gauss-Newton steps.
const MAX_STEPS: usize = 40;

/// The parts of the model the refinement does not fit: the prior's sensor filter and
/// friction ramp, the log's sample period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorModel {
    /// The sensor's first-order low-pass cut-off, Hz (None: no filter).
    pub cutoff_hz: Option<f64>,
    /// The friction's smoothing speed, m/s.
    pub smoothing_m_per_s: f64,
    /// The log's (mean) sample period, s.
    pub period_s: f64,
    /// The longest delay allowed, s.
    pub max_delay_s: f64,
}

impl SensorModel {
    /// The prior `model`'s sensor filter and friction ramp, for a log sampled every `period_s`,
    /// with delays up to `max_delay_s`.
    pub fn of(model: &crate::sim::SimModel, period_s: f64, max_delay_s: f64) -> Self {
        Self {
            cutoff_hz: model.sensor.cutoff_hz,
            smoothing_m_per_s: model.environment.params.friction_smoothing_m_per_s,
            period_s,
            max_delay_s,
        }
    }
}

/// The refinement's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Refinement {
    /// The values, in [`Q`]'s order (those not varied at their start).
    pub values: [f64; Q],
    /// Their covariance, `Q x Q` row-major (NaN for those not varied or not determined).
    pub covariance: Vec<f64>,
    /// Which values were varied and determined.
    pub varied: [bool; Q],
    /// The force residual's weighted RMS at the start (the equation-error answer), N.
    pub start_rms_n: f64,
    /// The same at the answer, N.
    pub rms_n: f64,
    /// The residual's robust scale at the answer, N.
    pub sigma_n: f64,
    /// Residual rows (three per sample used).
    pub rows: usize,
    /// Steps taken.
    pub steps: usize,
}

/// The force (world axes, N) the model reads at every sample of `kin` with the values `theta`
/// ([`Q`]'s order), into `out` (resized; `scratch` holds the filter's input and output).
pub fn simulate(
    kin: &Kinematics,
    theta: &[f64; Q],
    sensor: &SensorModel,
    scratch: &mut Vec<DVec3>,
    out: &mut Vec<DVec3>,
) {
    let samples = kin.depth_m.len();
    let bias = DVec3::new(theta[4], theta[5], theta[6]);
    scratch.clear();
    scratch.extend(
        (0..samples).map(|j| kin.world_from_sensor[j].transpose() * contact_force(kin, theta, sensor, j) + bias),
    );
    if let Some(fc) = sensor.cutoff_hz {
        // The simulator's sensor: the exact discretisation of dy/dt = (x - y) / tau for a
        // held input, started at the first sample.
        let alpha = 1.0 - (-sensor.period_s * std::f64::consts::TAU * fc).exp();
        for j in 1..samples {
            let y = scratch[j - 1];
            scratch[j] = y + (scratch[j] - y) * alpha;
        }
    }
    let shift = if sensor.period_s > 0.0 {
        theta[DELAY] / sensor.period_s
    } else {
        0.0
    };
    // The delay: `whole` samples (one ahead where the delay is under half a sample: the log is
    // whole), then the rest, in [0.5, 1.5), by a first-order all-pass (Thiran) filter. An
    // all-pass passes every frequency at full gain: an interpolation between samples would
    // smooth the model's force by an amount that changes with the delay's fraction, and a
    // fit whose kinematics carry noise (encoder steps) then prefers half-sample delays.
    let whole = (shift - 0.5).floor();
    let a = {
        let d = shift - whole;
        (1.0 - d) / (1.0 + d)
    };
    let input = |n: usize| {
        let i = (n as f64 - whole).clamp(0.0, (samples - 1) as f64) as usize;
        scratch[i]
    };
    out.clear();
    let mut previous = (input(0), input(0));
    for k in 0..samples {
        let x = input(k);
        let y = if k == 0 { x } else { x * a + previous.0 - previous.1 * a };
        previous = (x, y);
        out.push(kin.world_from_sensor[k] * y);
    }
}

/// The contact law's force on the tool at sample `j` (world axes), with the offset and tilts
/// of `theta` moving the prior's surface.
fn contact_force(kin: &Kinematics, theta: &[f64; Q], sensor: &SensorModel, j: usize) -> DVec3 {
    let d = kin.depth_m[j];
    if !d.is_finite() {
        return DVec3::ZERO;
    }
    let [x, y] = kin.tilt_lever_m[j];
    let depth = d + theta[1] - theta[7] * x - theta[8] * y;
    if depth <= 0.0 {
        return DVec3::ZERO;
    }
    let n = kin.normal[j];
    let normal_force = (theta[0] * depth + theta[2] * kin.depth_rate_m_per_s[j]).max(0.0);
    let mut f = n * normal_force;
    let v = kin.velocity[j];
    let v_t = v - n * n.dot(v);
    let speed = v_t.length();
    if theta[3] != 0.0 && speed > 0.0 {
        let ramp = (speed / sensor.smoothing_m_per_s).min(1.0);
        f -= v_t / speed * (theta[3] * normal_force * ramp);
    }
    f
}

/// The residual rows' samples: from past the longest delay (so that every value of the delay
/// sees the same rows) to the end, strided to at most [`MAX_ROW_SAMPLES`].
fn row_samples(kin: &Kinematics, sensor: &SensorModel) -> Vec<usize> {
    let samples = kin.depth_m.len();
    let first = if sensor.period_s > 0.0 {
        ((sensor.max_delay_s / sensor.period_s).ceil() as usize + 1).min(samples)
    } else {
        0
    };
    let stride = (samples - first).div_ceil(MAX_ROW_SAMPLES).max(1);
    (first..samples).step_by(stride).collect()
}

/// The refinement's working set: the kinematics, the model's fixed parts, the rows' samples.
struct Problem<'a> {
    kin: &'a Kinematics,
    sensor: SensorModel,
    at: Vec<usize>,
    scratch: Vec<DVec3>,
    simulated: Vec<DVec3>,
}

impl Problem<'_> {
    /// The measured minus the simulated force, three rows per sample of `at`.
    fn residuals(&mut self, theta: &[f64; Q]) -> Vec<f64> {
        simulate(self.kin, theta, &self.sensor, &mut self.scratch, &mut self.simulated);
        let mut r = Vec::with_capacity(3 * self.at.len());
        for &k in &self.at {
            let e = self.kin.force_world_n[k] - self.simulated[k];
            r.extend_from_slice(&[e.x, e.y, e.z]);
        }
        r
    }

    /// The simulation's slope d(simulated)/d(value) for each of the `varied` values at `theta`,
    /// by central differences, one column per value over the residual's rows.
    fn jacobian(&mut self, theta: &[f64; Q], varied: &[usize]) -> Vec<Vec<f64>> {
        (varied.iter())
            .map(|&j| {
                let h = step(j, theta[j], &self.sensor);
                let (mut up, mut down) = (*theta, *theta);
                up[j] += h;
                down[j] -= h;
                let (r_up, r_down) = (self.residuals(&up), self.residuals(&down));
                // r = measured - simulated: the simulation's slope is -dr/dtheta.
                r_up.iter().zip(&r_down).map(|(a, b)| (b - a) / (2.0 * h)).collect()
            })
            .collect()
    }
}

/// The linearised rows `r ~ J step` over the columns `keep` of the Jacobian `columns`.
fn linear_rows(columns: &[Vec<f64>], keep: &[usize], r: &[f64]) -> Rows {
    let mut rows = Rows::new(keep.len());
    let mut a = vec![0.0; keep.len()];
    for (i, ri) in r.iter().enumerate() {
        for (slot, &c) in a.iter_mut().zip(keep) {
            *slot = columns[c][i];
        }
        rows.push(&a, *ri);
    }
    rows
}

/// Whether value `j` at `v` stands on its lower bound (0 for the damping, the friction
/// coefficient and the delay).
fn at_lower_bound(j: usize, v: f64) -> bool {
    matches!(j, 2 | 3 | DELAY) && v <= 0.0
}

/// The Gauss-Newton step over the `varied` values: a value on its bound whose step points
/// out of the range is held there and the step solved again without it (an active set), so
/// that a damping or friction the data want negative does not block the others. In
/// `varied`'s order (0 for a held or undetermined value).
fn bounded_step(columns: &[Vec<f64>], varied: &[usize], theta: &[f64; Q], r: &[f64]) -> Option<Vec<f64>> {
    let mut keep: Vec<usize> = (0..varied.len()).collect();
    loop {
        let solution = linear_rows(columns, &keep, r).solve(8)?;
        let blocked: Vec<usize> = (keep.iter().enumerate())
            .filter(|&(a, &c)| at_lower_bound(varied[c], theta[varied[c]]) && solution.x[a] < 0.0)
            .map(|(_, &c)| c)
            .collect();
        if blocked.is_empty() || blocked.len() == keep.len() {
            let mut out = vec![0.0; varied.len()];
            for (a, &c) in keep.iter().enumerate() {
                if solution.determined[a] && !blocked.contains(&c) {
                    out[c] = solution.x[a];
                }
            }
            return Some(out);
        }
        keep.retain(|c| !blocked.contains(c));
    }
}

/// The finite-difference step for value `j` at `v`.
fn step(j: usize, v: f64, sensor: &SensorModel) -> f64 {
    let floor = match j {
        0 => 1.0,
        1 | 7 | 8 => 1e-8,
        2 => 1e-3,
        3 => 1e-6,
        DELAY => 1e-3 * sensor.period_s.max(1e-6),
        _ => 1e-6,
    };
    (1e-6 * v.abs()).max(floor)
}

/// Keeps the values physical: a positive stiffness, damping and friction at or over 0, the
/// delay within `[0, max_delay_s]`.
fn project(theta: &mut [f64; Q], start: &[f64; Q], sensor: &SensorModel) {
    theta[0] = theta[0].max(1e-3 * start[0].abs()).max(1e-9);
    theta[2] = theta[2].max(0.0);
    theta[3] = theta[3].max(0.0);
    theta[DELAY] = theta[DELAY].clamp(0.0, sensor.max_delay_s.max(0.0));
}

/// Huber's cost of the residuals with threshold `c`.
fn huber_cost(r: &[f64], c: f64) -> f64 {
    r.iter()
        .map(|v| {
            let a = v.abs();
            if a <= c { 0.5 * a * a } else { c * a - 0.5 * c * c }
        })
        .sum()
}

/// Huber's weighted RMS of the residuals with threshold `c` (the weights `min(1, c / |r|)`).
fn weighted_rms(r: &[f64], c: f64) -> f64 {
    let (mut cost, mut wsum) = (0.0, 0.0);
    for v in r {
        let w = if c > 0.0 && v.abs() > c { c / v.abs() } else { 1.0 };
        cost += w * v * v;
        wsum += w;
    }
    (cost / wsum.max(1e-300)).sqrt()
}

/// Refines `start` ([`Q`]'s order) over the values marked in `vary`, the others held; None
/// without a value to vary or rows enough for them. `go_on` is asked before each step (false:
/// stop there with the best values so far).
pub fn refine(
    kin: &Kinematics,
    sensor: &SensorModel,
    start: &[f64; Q],
    vary: &[bool; Q],
    go_on: &mut dyn FnMut() -> bool,
) -> Option<Refinement> {
    let varied: Vec<usize> = (0..Q).filter(|&j| vary[j]).collect();
    let mut problem = Problem {
        kin,
        sensor: *sensor,
        at: row_samples(kin, sensor),
        scratch: Vec::new(),
        simulated: Vec::new(),
    };
    if varied.is_empty() || 3 * problem.at.len() <= varied.len() {
        return None;
    }
    let mut theta = *start;
    let mut r = problem.residuals(&theta);
    let start_scale = 1.345 * robust_scale(&r);
    let start_rms_n = weighted_rms(&r, start_scale);
    let mut steps = 0;
    while steps < MAX_STEPS && go_on() {
        let c = 1.345 * robust_scale(&r);
        let cost = huber_cost(&r, c);
        let columns = problem.jacobian(&theta, &varied);
        let delta = bounded_step(&columns, &varied, &theta, &r)?;
        let mut scale = 1.0;
        let mut accepted = None;
        for _ in 0..12 {
            let mut next = theta;
            for (i, &j) in varied.iter().enumerate() {
                next[j] += scale * delta[i];
            }
            project(&mut next, start, sensor);
            let r_next = problem.residuals(&next);
            let next_cost = huber_cost(&r_next, c);
            if next_cost < cost {
                accepted = Some((next, r_next, next_cost));
                break;
            }
            scale *= 0.5;
        }
        let Some((next, r_next, next_cost)) = accepted else {
            break;
        };
        steps += 1;
        theta = next;
        r = r_next;
        if cost - next_cost <= 1e-10 * cost {
            break;
        }
    }
    // The covariance at the answer (the last linearisation's, Huber-weighted).
    let all: Vec<usize> = (0..varied.len()).collect();
    let solution = linear_rows(&problem.jacobian(&theta, &varied), &all, &r).solve_correlated(8)?;
    let mut covariance = vec![f64::NAN; Q * Q];
    let mut determined = [false; Q];
    for (a, &i) in varied.iter().enumerate() {
        determined[i] = solution.determined[a];
        for (b, &j) in varied.iter().enumerate() {
            covariance[i * Q + j] = solution.covariance[a * varied.len() + b];
        }
    }
    let c = 1.345 * robust_scale(&r);
    Some(Refinement {
        values: theta,
        covariance,
        varied: determined,
        start_rms_n,
        rms_n: weighted_rms(&r, c),
        sigma_n: robust_scale(&r),
        rows: r.len(),
        steps,
    })
}

#[cfg(test)]
mod tests {
    // Test code: a failed unwrap is a test failure with its location.
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;
    use glam::DMat3;

    /// A ball pressed into a flat surface (normal +z) along a smooth depth profile, sliding
    /// along x, the sensor's axes turned about z.
    fn kinematics(samples: usize, period_s: f64) -> Kinematics {
        let mut kin = Kinematics {
            depth_m: Vec::new(),
            depth_rate_m_per_s: Vec::new(),
            normal: Vec::new(),
            velocity: Vec::new(),
            world_from_sensor: Vec::new(),
            force_world_n: Vec::new(),
            centre: Vec::new(),
            tilt_lever_m: Vec::new(),
            flat: true,
        };
        for j in 0..samples {
            let t = j as f64 * period_s;
            // Out of contact for the first 0.2 s, then pressed 1 mm with a 15 Hz ripple.
            let (depth, rate) = if t < 0.2 {
                (-1e-3 + t * 4e-3, 4e-3)
            } else {
                let w = std::f64::consts::TAU * 15.0;
                (
                    (-2e-4 + 1e-3 * (1.0 - (-(t - 0.2) * 20.0).exp()) + 2e-4 * (w * t).sin()).min(2e-3),
                    1e-3 * 20.0 * (-(t - 0.2) * 20.0).exp() + 2e-4 * w * (w * t).cos(),
                )
            };
            kin.depth_m.push(depth);
            kin.depth_rate_m_per_s.push(rate);
            kin.normal.push(DVec3::Z);
            kin.velocity.push(DVec3::new(0.05, 0.0, -rate));
            kin.world_from_sensor.push(DMat3::from_rotation_z(0.3 + t));
            kin.force_world_n.push(DVec3::ZERO);
            kin.centre.push(DVec3::ZERO);
            kin.tilt_lever_m.push([0.05 * t, 0.01]);
        }
        kin
    }

    #[test]
    fn a_filtered_delayed_sensors_damping_and_delay_are_recovered_from_a_biased_start() {
        let period_s = 1e-3;
        let mut kin = kinematics(3000, period_s);
        let sensor = SensorModel {
            cutoff_hz: Some(30.0),
            smoothing_m_per_s: 0.01,
            period_s,
            max_delay_s: 0.02,
        };
        let truth: [f64; Q] = [33_000.0, 3e-4, 150.0, 0.2, 0.3, -0.2, 0.25, 0.0, 0.0, 0.004];
        let (mut scratch, mut force) = (Vec::new(), Vec::new());
        simulate(&kin, &truth, &sensor, &mut scratch, &mut force);
        // A few spikes (a contact loss read as a jolt): the robust loss does not follow them.
        for (k, f) in force.iter_mut().enumerate() {
            if k % 311 == 0 {
                *f += DVec3::new(0.0, 0.0, 25.0);
            }
        }
        kin.force_world_n = force;
        // The start an equation-error fit of a filtered sensor gives: damping 0, the delay
        // taking the filter's lag, the stiffness off.
        let start: [f64; Q] = [30_000.0, 2e-4, 0.0, 0.15, 0.2, -0.1, 0.2, 0.0, 0.0, 0.009];
        let mut vary = [true; Q];
        vary[7] = false;
        vary[8] = false;
        let fit = refine(&kin, &sensor, &start, &vary, &mut || true).unwrap();
        for (j, (got, want)) in fit.values.iter().zip(&truth).enumerate() {
            let tolerance = 1e-4 * want.abs().max(1e-3);
            assert!(
                (got - want).abs() <= tolerance,
                "value {j}: {got} against {want} ({fit:?})"
            );
        }
        assert!(
            fit.rms_n < 1e-3 * fit.start_rms_n,
            "{} from {}",
            fit.rms_n,
            fit.start_rms_n
        );
        assert!(fit.varied[2] && !fit.varied[7]);
        assert!(fit.covariance[2 * Q + 2] >= 0.0 && fit.covariance[7 * Q + 7].is_nan());
    }

    #[test]
    fn a_fractional_delay_keeps_the_forces_noise_at_full_strength() {
        // Depth noise of 10 um about 1 mm (encoder steps): the model's force noise must not
        // shrink at half-sample delays (an interpolation halves its variance there, and a fit
        // then trades the delay against a damping the contact does not have).
        let period_s = 1e-3;
        let mut kin = kinematics(4000, period_s);
        for (j, d) in kin.depth_m.iter_mut().enumerate() {
            *d = 1e-3 + 1e-5 * (((j as f64 * 12.9898).sin() * 43_758.545_3).rem_euclid(1.0) * 2.0 - 1.0);
        }
        let sensor = SensorModel {
            cutoff_hz: None,
            smoothing_m_per_s: 0.01,
            period_s,
            max_delay_s: 0.01,
        };
        let spread = |delay_s: f64| {
            let theta: [f64; Q] = [30_000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, delay_s];
            let (mut scratch, mut force) = (Vec::new(), Vec::new());
            simulate(&kin, &theta, &sensor, &mut scratch, &mut force);
            let z: Vec<f64> = force[100..].iter().map(|f| f.z).collect();
            let mean = z.iter().sum::<f64>() / z.len() as f64;
            (z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / z.len() as f64).sqrt()
        };
        let whole = spread(0.003);
        for delay_s in [0.0, 0.0002, 0.0035, 0.0038] {
            let s = spread(delay_s);
            assert!((s / whole - 1.0).abs() < 0.02, "delay {delay_s}: {s} against {whole}");
        }
        // A whole-sample delay is the force that many samples later.
        let theta: [f64; Q] = [30_000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.003];
        let (mut scratch, mut late, mut now) = (Vec::new(), Vec::new(), Vec::new());
        simulate(&kin, &theta, &sensor, &mut scratch, &mut late);
        simulate(
            &kin,
            &[theta[..DELAY].to_vec(), vec![0.0]].concat().try_into().unwrap(),
            &sensor,
            &mut scratch,
            &mut now,
        );
        for k in 10..4000 {
            let expected = kin.world_from_sensor[k] * (kin.world_from_sensor[k - 3].transpose() * now[k - 3]);
            assert!((late[k] - expected).length() < 1e-9, "sample {k}");
        }
    }

    #[test]
    fn a_stop_keeps_the_start_and_nothing_to_vary_is_no_refinement() {
        let period_s = 1e-3;
        let kin = kinematics(500, period_s);
        let sensor = SensorModel {
            cutoff_hz: None,
            smoothing_m_per_s: 0.01,
            period_s,
            max_delay_s: 0.0,
        };
        let start: [f64; Q] = [30_000.0, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(refine(&kin, &sensor, &start, &[false; Q], &mut || true).is_none());
        let stopped = refine(&kin, &sensor, &start, &[true; Q], &mut || false).unwrap();
        assert_eq!(stopped.values, start);
        assert_eq!(stopped.steps, 0);
    }
}
