//! The inner (joint) loop: torques that realise the commanded joint acceleration.
//!
//! Time-delay estimation (eqs. 20-25): `tau_k = Dbar qdd_cmd + w_hat`, with `Dbar = alpha I` and
//! `w_hat = tau_{k-1} - Dbar qdd_{k-1}`, the previous sample's torque and the previous sample's
//! acceleration from measured joint angles by second differences. No robot model. Stable for
//! `0 < alpha < 2 lambda_min(D)` (see `crate::stability`).
//!
//! Nominal model plus TDE of the remainder (the paper's Section 4 mentions nominal D-hat(q) and
//! h-hat(q, qdot)): `tau_k = D_hat(q_k) qdd_cmd + h_hat(q_k, qd_k) + w_hat`, with
//! `w_hat = tau_{k-1} - D_hat(q_{k-1}) qdd_{k-1} - h_hat(q_{k-1}, qd_{k-1})`: TDE estimates only
//! what the nominal model gets wrong (the unknown tool, friction, contact). Both model terms are
//! one RNEA each.
//!
//! Computed torque, for comparison: `tau = D_hat qdd_cmd + h_hat(q, qd) - J^T f_on_tool`, the
//! nominal model's inverse dynamics plus the measured contact force mapped to the joints. The
//! unknown tool and friction make it wrong.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::dynamics::{FrameJacobian, Workspace, rnea};
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::Model;

/// Which inner loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InnerLoop {
    /// Time-delay estimation with `Dbar = alpha I` (kg m^2).
    Tde {
        /// The constant inertia estimate, kg m^2.
        alpha: f64,
    },
    /// The nominal model's inverse dynamics plus TDE of what it leaves out.
    NominalTde,
    /// The nominal model's inverse dynamics.
    ComputedTorque,
}

/// TDE torques and the estimate w_hat.
pub(crate) fn tde(
    alpha: f64,
    qdd_cmd: &JointArray,
    tau_prev: &JointArray,
    qdd_prev: &JointArray,
    n: usize,
) -> (JointArray, JointArray) {
    let mut tau = [0.0; MAX_DOF];
    let mut w_hat = [0.0; MAX_DOF];
    for i in 0..n {
        w_hat[i] = tau_prev[i] - alpha * qdd_prev[i];
        tau[i] = alpha * qdd_cmd[i] + w_hat[i];
    }
    (tau, w_hat)
}

/// Nominal-plus-TDE torques and the estimate w_hat of the model's error.
#[allow(clippy::too_many_arguments)] // the two samples' states, spelled out
pub(crate) fn nominal_tde(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd_cmd: &JointArray,
    (q_prev, qd_prev, qdd_prev): (&[f64], &[f64], &[f64]),
    tau_prev: &JointArray,
) -> (JointArray, JointArray) {
    let n = model.dof();
    let model_prev = rnea(model, ws, &q_prev[..n], &qd_prev[..n], &qdd_prev[..n], &[]);
    let model_now = rnea(model, ws, q, qd, qdd_cmd, &[]);
    let mut tau = [0.0; MAX_DOF];
    let mut w_hat = [0.0; MAX_DOF];
    for i in 0..n {
        w_hat[i] = tau_prev[i] - model_prev[i];
        tau[i] = model_now[i] + w_hat[i];
    }
    (tau, w_hat)
}

/// Computed-torque torques; the second value is the nominal h (RNEA at qdd = 0) for plots.
pub(crate) fn computed_torque(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd_cmd: &JointArray,
    jac: &FrameJacobian,
    f_on_tool: DVec3,
) -> (JointArray, JointArray) {
    let n = model.dof();
    let h = rnea(model, ws, q, qd, &[0.0; MAX_DOF], &[]);
    let mut tau = rnea(model, ws, q, qd, qdd_cmd, &[]);
    for i in 0..n {
        tau[i] -= jac.linear[i].dot(f_on_tool);
    }
    (tau, h)
}
