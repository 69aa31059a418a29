//! The inner (joint) loop: torques that realise the commanded joint acceleration.
//!
//! Time-delay estimation (eqs. 20-25): `tau_k = Dbar qdd_cmd + w_hat`, with `Dbar = alpha I` and
//! `w_hat = tau_{k-1} - Dbar qdd_{k-1}`, the previous sample's torque and the previous sample's
//! acceleration from measured joint angles by second differences. No robot model. Stable for
//! `0 < alpha < 2 lambda_min(D)` (see sim-core's `stability`).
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

use crate::dynamics::{DynamicsWorkspace, FrameJacobian, rnea};
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::RobotModel;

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

/// The inner loop as a scenario file gives it: TDE's `alpha` may be left out, and is then
/// derived from the arm at its start pose by [`alpha_rule`] when the model is built.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InnerLoopSpec {
    /// Time-delay estimation with `Dbar = alpha I`; `alpha` in kg m^2, or None: by the rule.
    Tde {
        /// The constant inertia estimate, kg m^2 (None: [`alpha_rule`]).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        alpha: Option<f64>,
    },
    /// The nominal model's inverse dynamics plus TDE of what it leaves out.
    NominalTde,
    /// The nominal model's inverse dynamics.
    ComputedTorque,
}

impl From<InnerLoop> for InnerLoopSpec {
    fn from(inner: InnerLoop) -> Self {
        match inner {
            InnerLoop::Tde { alpha } => Self::Tde { alpha: Some(alpha) },
            InnerLoop::NominalTde => Self::NominalTde,
            InnerLoop::ComputedTorque => Self::ComputedTorque,
        }
    }
}

impl InnerLoopSpec {
    /// The inner loop a run uses: a missing alpha from `auto` ([`alpha_rule`]'s alpha).
    pub fn resolve<E>(self, auto: impl FnOnce() -> Result<f64, E>) -> Result<InnerLoop, E> {
        Ok(match self {
            Self::Tde { alpha: Some(alpha) } => InnerLoop::Tde { alpha },
            Self::Tde { alpha: None } => InnerLoop::Tde { alpha: auto()? },
            Self::NominalTde => InnerLoop::NominalTde,
            Self::ComputedTorque => InnerLoop::ComputedTorque,
        })
    }
}

/// What [`alpha_rule`] found at the start pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaRule {
    /// The alpha chosen, kg m^2.
    pub alpha: f64,
    /// The arm's effective mass along the force axis, `1 / (u^T J M^-1 J^T u)`, kg.
    pub m_eff_kg: f64,
    /// `|J# u|^2`: the joint motion per metre along the force axis, squared (rad^2/m^2).
    pub jinv_u2: f64,
    /// The smallest eigenvalue of M(q0), kg m^2.
    pub lambda_min: f64,
}

/// TDE's alpha for an arm, from its mass matrix at the start pose `q0`: `alpha I` should look
/// like the arm's effective mass along the force axis `u` (world frame) at the tool point, so
/// `alpha = m_eff / |J# u|^2` (docs/integral-gain.md), capped at `lambda_min(M(q0))`, below TDE's
/// bound `2 lambda_min` with a factor 2 to spare. `forcelab scenario new` and a scenario that
/// leaves `controller.inner_loop.alpha` out use it.
pub fn alpha_rule(
    model: &RobotModel,
    task: super::TaskSpace,
    q0: &[f64],
    (tool_body, tool_point): (usize, DVec3),
    u: DVec3,
) -> Result<AlphaRule, String> {
    let n = model.dof();
    let mut ws = DynamicsWorkspace::new(model);
    crate::dynamics::forward_kinematics(model, &mut ws, &q0[..n]);
    let jac = crate::dynamics::frame_jacobian(model, &ws, tool_body, tool_point);
    let mut rhs = [0.0; 6];
    rhs[..3].copy_from_slice(&u.to_array());
    let jinv_u = task.solve(&jac, n, &rhs).ok_or("the start pose is singular")?;
    let jinv_u2: f64 = jinv_u[..n].iter().map(|v| v * v).sum();
    let m = crate::dynamics::crba(model, &mut ws, &q0[..n]).clone();
    let mut chol = m.clone();
    chol.cholesky_in_place()
        .map_err(|_| "the mass matrix at the start pose is not positive definite".to_string())?;
    let mut jt_u = [0.0; MAX_DOF];
    for i in 0..n {
        jt_u[i] = jac.linear[i].dot(u);
    }
    let mut y = jt_u;
    chol.cholesky_solve_in_place(&mut y[..n]);
    let m_eff_kg = 1.0 / (0..n).map(|i| jt_u[i] * y[i]).sum::<f64>();
    let lambda_min = m.symmetric_eigenvalues().first().copied().unwrap_or(0.0);
    let alpha = (m_eff_kg / jinv_u2).min(lambda_min);
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(format!(
            "alpha = min(m_eff / |J# u|^2, lambda_min) = min({m_eff_kg} / {jinv_u2}, {lambda_min}) is not a positive inertia"
        ));
    }
    Ok(AlphaRule {
        alpha,
        m_eff_kg,
        jinv_u2,
        lambda_min,
    })
}

/// TDE torques and the estimate w_hat, written into the first `n` entries of `tau` and `w_hat`.
pub(crate) fn tde(
    alpha: f64,
    qdd_cmd: &JointArray,
    tau_prev: &JointArray,
    qdd_prev: &JointArray,
    n: usize,
    (tau, w_hat): (&mut JointArray, &mut JointArray),
) {
    for i in 0..n {
        w_hat[i] = tau_prev[i] - alpha * qdd_prev[i];
        tau[i] = alpha * qdd_cmd[i] + w_hat[i];
    }
}

/// Nominal-plus-TDE torques and the estimate w_hat of the model's error, written into the first
/// `n` entries of `tau` and `w_hat`.
#[allow(clippy::too_many_arguments)] // the two samples' states, spelled out
pub(crate) fn nominal_tde(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd_cmd: &JointArray,
    (q_prev, qd_prev, qdd_prev): (&[f64], &[f64], &[f64]),
    tau_prev: &JointArray,
    (tau, w_hat): (&mut JointArray, &mut JointArray),
) {
    let n = model.dof();
    let model_prev = rnea(model, ws, &q_prev[..n], &qd_prev[..n], &qdd_prev[..n], &[]);
    let model_now = rnea(model, ws, q, qd, qdd_cmd, &[]);
    for i in 0..n {
        w_hat[i] = tau_prev[i] - model_prev[i];
        tau[i] = model_now[i] + w_hat[i];
    }
}

/// Computed-torque torques into `tau`; `h` gets the nominal h (RNEA at qdd = 0) for plots.
pub(crate) fn computed_torque(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    (q, qd, qdd_cmd): (&[f64], &[f64], &JointArray),
    jac: &FrameJacobian,
    f_on_tool: DVec3,
    (tau, h): (&mut JointArray, &mut JointArray),
) {
    let n = model.dof();
    *h = rnea(model, ws, q, qd, &[0.0; MAX_DOF], &[]);
    *tau = rnea(model, ws, q, qd, qdd_cmd, &[]);
    for i in 0..n {
        tau[i] -= jac.linear[i].dot(f_on_tool);
    }
}
