//! The joints' equation-error fit: each joint's viscous and Coulomb friction (both directions)
//! from the commanded torque minus the rigid-body model, no simulation.
//!
//! The prior's arm (its payload and rotor inertia included) needs `tau = RNEA(q, qd, qdd, F)`
//! to move as logged with the contact force `F` (the measured force less the contact stage's
//! bias) on the tool; what the drives gave beyond that went into friction:
//! `tau_cmd(t - shift) - RNEA = b qd + c+ s+ + c- s-`, with `s` the prior's smoothed sign of
//! `qd` (`s+` its positive part, `s-` its negative part). Rates and accelerations are the
//! angles low-passed without lag and differentiated; the torque's shift against the angles (the
//! drives' delay, whole samples) is the one with the smallest robust cost.

use glam::DVec3;

use super::contact::Kinematics;
use super::lsq::{Rows, Solution};
use super::signal;
use crate::dynamics::{DynamicsWorkspace, ExternalForce, rnea};
use crate::linalg::MAX_DOF;
use crate::measured::MeasuredLog;
use crate::plant::smooth_sign;
use crate::sim::SimModel;

/// Per joint then sample: angles, rates or accelerations.
type PerJoint = [Vec<f64>];

/// How the joints' rows are made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointFitOptions {
    /// The zero-phase low-pass on the angles before they are differentiated twice, Hz.
    pub rate_cutoff_hz: f64,
    /// The largest shift of the commanded torque searched, samples.
    pub max_torque_shift: usize,
}

impl Default for JointFitOptions {
    fn default() -> Self {
        Self {
            rate_cutoff_hz: 20.0,
            max_torque_shift: 5,
        }
    }
}

/// The joints' answer.
pub struct JointFit {
    /// Per joint: `[viscous, coulomb+, coulomb-]`.
    pub solutions: Vec<Solution>,
    /// Per joint: samples moving forward and backward past twice the sign's ramp.
    pub moving: Vec<(usize, usize)>,
    /// The commanded torque's shift, samples.
    pub shift: usize,
}

/// Fits every joint's friction; None when the log has no commanded torques.
pub fn fit(
    model: &SimModel,
    log: &MeasuredLog,
    kin: &Kinematics,
    bias_sensor_n: DVec3,
    options: &JointFitOptions,
) -> Option<JointFit> {
    let tau = log.tau.as_ref()?;
    let arm = &model.plant.model;
    let n = arm.dof();
    let smoothing = model.plant.friction_smoothing_rad_per_s;
    let smooth: Vec<Vec<f64>> = (log.q.iter())
        .map(|q| signal::zero_phase_lowpass(&log.time_s, q, options.rate_cutoff_hz))
        .collect();
    let qd: Vec<Vec<f64>> = smooth.iter().map(|q| signal::derivative(&log.time_s, q)).collect();
    let qdd: Vec<Vec<f64>> = qd.iter().map(|v| signal::derivative(&log.time_s, v)).collect();
    // Only the samples where some joint moves past the sign's ramp make rows.
    let moving: Vec<bool> = (0..log.len())
        .map(|k| qd.iter().any(|v| v[k].abs() > 2.0 * smoothing))
        .collect();
    let rigid = rigid_torques(model, log, kin, bias_sensor_n, (&smooth, &qd, &qdd), &moving);
    let samples = log.len();
    let rows_at = |shift: usize, j: usize| {
        let mut rows = Rows::new(3);
        for k in shift..samples {
            // Inside the sign's ramp the Coulomb level acts as a slope, one with the viscous
            // term: only samples past it (twice its width) tell the two apart.
            if qd[j][k].abs() <= 2.0 * smoothing {
                continue;
            }
            let s = smooth_sign(qd[j][k], smoothing);
            rows.push(
                &[qd[j][k], s.max(0.0), s.min(0.0)],
                tau[j][k - shift] - rigid[k * n + j],
            );
        }
        rows
    };
    let max_shift = options.max_torque_shift.min(samples / 4);
    let cost = |shift: usize| -> f64 {
        (0..n)
            .filter_map(|j| rows_at(shift, j).solve(3))
            .map(|s| s.cost / s.rows as f64)
            .sum()
    };
    let shift = (0..=max_shift).min_by(|a, b| cost(*a).total_cmp(&cost(*b)))?;
    let solutions: Vec<Solution> = (0..n)
        .map(|j| rows_at(shift, j).solve_correlated(8).unwrap_or_else(Solution::none))
        .collect();
    let moving = (0..n)
        .map(|j| {
            let forward = qd[j].iter().filter(|v| **v > 2.0 * smoothing).count();
            (forward, qd[j].iter().filter(|v| **v < -2.0 * smoothing).count())
        })
        .collect();
    Some(JointFit {
        solutions,
        moving,
        shift,
    })
}

/// `RNEA(q, qd, qdd, F)` of every sample where `wanted`, sample-major (`n` per sample; NaN
/// elsewhere).
fn rigid_torques(
    model: &SimModel,
    log: &MeasuredLog,
    kin: &Kinematics,
    bias_sensor_n: DVec3,
    (q, qd, qdd): (&PerJoint, &PerJoint, &PerJoint),
    wanted: &[bool],
) -> Vec<f64> {
    let arm = &model.plant.model;
    let tool = model.tool();
    let n = arm.dof();
    let mut ws = DynamicsWorkspace::new(arm);
    let mut out = Vec::with_capacity(n * log.len());
    let (mut qk, mut qdk, mut qddk) = ([0.0; MAX_DOF], [0.0; MAX_DOF], [0.0; MAX_DOF]);
    for k in 0..log.len() {
        if !wanted[k] {
            out.extend(std::iter::repeat_n(f64::NAN, n));
            continue;
        }
        for j in 0..n {
            (qk[j], qdk[j], qddk[j]) = (q[j][k], qd[j][k], qdd[j][k]);
        }
        let force = ExternalForce {
            body: tool.body,
            point_in_body: tool.ball_centre_in_body,
            force_world: kin.force_world_n[k] - kin.world_from_sensor[k] * bias_sensor_n,
            moment_world: DVec3::ZERO,
        };
        let tau = rnea(
            arm,
            &mut ws,
            &qk[..n],
            &qdk[..n],
            &qddk[..n],
            std::slice::from_ref(&force),
        );
        out.extend_from_slice(&tau[..n]);
    }
    out
}
