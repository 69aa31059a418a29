//! Forward dynamics by CRBA + Cholesky: `qdd = M(q)^-1 (tau - b(q, qd) + sum J^T w)`, where the
//! bias b is RNEA at qdd = 0. For six joints this beats ABA's recursion in practice (see
//! BENCHMARKS.md) and reuses the two algorithms that are already cross-checked.

use crate::dynamics::crba::crba_pass;
use crate::dynamics::fk::update_transforms;
use crate::dynamics::rnea::rnea_pass_in_place;
use crate::dynamics::{DynamicsWorkspace, ExternalForce};
use crate::error::DynamicsError;
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::RobotModel;

/// Joint accelerations for applied torques `tau` (also left in `ws.qdd`).
pub fn forward_dynamics(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    ext: &[ExternalForce],
) -> Result<JointArray, DynamicsError> {
    // One kinematics pass serves both the bias (RNEA at qdd = 0) and the mass matrix.
    update_transforms(model, ws, q, !ext.is_empty());
    forward_dynamics_from_transforms(model, ws, qd, tau, ext)
}

/// [`forward_dynamics`] on the transforms already in `ws` (`parent_from_body`, and
/// `world_from_body` when `ext` is not empty), e.g. after [`crate::dynamics::forward_kinematics`]
/// at the same q: lets a caller that needed the poses anyway (contact) skip a second pass.
pub fn forward_dynamics_from_transforms(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    qd: &[f64],
    tau: &[f64],
    ext: &[ExternalForce],
) -> Result<JointArray, DynamicsError> {
    forward_dynamics_in_place(model, ws, qd, tau, ext)?;
    Ok(ws.qdd)
}

/// [`forward_dynamics_from_transforms`] that leaves the accelerations in `ws.qdd` only (no
/// copy of the joint array: the physics loop reads them there).
pub fn forward_dynamics_in_place(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    qd: &[f64],
    tau: &[f64],
    ext: &[ExternalForce],
) -> Result<(), DynamicsError> {
    let n = model.dof();
    rnea_pass_in_place(model, ws, qd, &ZERO_QDD, ext, model.gravity_world);
    for i in 0..n {
        ws.qdd[i] = tau[i] - ws.tau[i];
    }
    crba_pass(model, ws);
    ws.cholesky.copy_lower_from(&ws.mass_matrix);
    ws.cholesky
        .cholesky_in_place()
        .map_err(|e| DynamicsError::MassMatrixNotPositiveDefinite {
            index: e.index,
            value: e.value,
        })?;
    ws.cholesky.cholesky_solve_in_place(&mut ws.qdd[..n]);
    if let Some(joint) = ws.qdd[..n].iter().position(|a| !a.is_finite()) {
        return Err(DynamicsError::NonFiniteAcceleration {
            joint,
            value: ws.qdd[joint],
        });
    }
    Ok(())
}

/// The bias pass's joint accelerations.
static ZERO_QDD: JointArray = [0.0; MAX_DOF];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::rnea;
    use crate::dynamics::test_support::{assert_close, puma, random_states};
    use glam::DVec3;

    /// Forward dynamics inverts RNEA: feed RNEA's torques back, recover qdd to 1e-10.
    #[test]
    fn inverts_rnea_to_1e_10() {
        for rotor in [false, true] {
            let model = puma(rotor);
            let mut ws = DynamicsWorkspace::new(&model);
            for s in random_states(&model, 300, 37) {
                let ext = [ExternalForce {
                    body: 5,
                    point_in_body: DVec3::new(0.0, 0.0, 0.05),
                    force_world: DVec3::new(3.0, -40.0, 12.0),
                    moment_world: DVec3::new(0.1, 0.0, -0.2),
                }];
                let tau = rnea(&model, &mut ws, &s.q, &s.qd, &s.qdd, &ext);
                let qdd = forward_dynamics(&model, &mut ws, &s.q, &s.qd, &tau, &ext).unwrap();
                for i in 0..6 {
                    assert_close(qdd[i], s.qdd[i], 1e-10, "qdd");
                }
            }
        }
    }

    #[test]
    fn nan_state_is_an_error_not_a_panic() {
        let model = puma(true);
        let mut ws = DynamicsWorkspace::new(&model);
        let q = [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(forward_dynamics(&model, &mut ws, &q, &[0.0; 6], &[0.0; 6], &[]).is_err());
    }
}
