//! Gravity torque g(q): a specialised pass that needs only each subtree's mass and first mass
//! moment, far cheaper than RNEA with zero velocities.

use glam::DVec3;

use crate::dynamics::Workspace;
use crate::linalg::JointArray;
use crate::model::Model;

/// Returns g(q), the torques that hold the arm still against gravity (also in `ws.tau`).
pub fn gravity_torque(model: &Model, ws: &mut Workspace, q: &[f64]) -> JointArray {
    let n = model.dof();
    let mut world_from = crate::spatial::Iso::IDENTITY;
    for i in 0..n {
        let x = model.parent_from_body(i, q[i]);
        ws.parent_from_body[i] = x;
        world_from = world_from.mul(&x);
        ws.world_from_body[i] = world_from;
    }
    // Subtree mass and mass moment (sum m c) in each body frame, tip to base.
    let mut tau = [0.0; crate::linalg::MAX_DOF];
    let mut mass = 0.0;
    let mut moment = DVec3::ZERO;
    for i in (0..n).rev() {
        if i + 1 < n {
            let x = &ws.parent_from_body[i + 1];
            moment = x.rotation * moment + x.translation * mass;
        }
        let b = &model.bodies[i];
        mass += b.mass_kg;
        moment += b.com * b.mass_kg;
        // Torque about the axis of the weight m g acting at the subtree COM.
        let g_body = ws.world_from_body[i].rotation.mul_transpose_vec3(model.gravity_world);
        tau[i] = -model.joints[i].axis.dot(moment.cross(g_body));
    }
    ws.tau = tau;
    tau
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::rnea;
    use crate::dynamics::test_support::{assert_close, puma, random_states};

    #[test]
    fn equals_rnea_at_rest() {
        let model = puma(true);
        let mut ws = Workspace::new(&model);
        for s in random_states(&model, 200, 23) {
            let g = gravity_torque(&model, &mut ws, &s.q);
            let r = rnea(&model, &mut ws, &s.q, &[0.0; 6], &[0.0; 6], &[]);
            for i in 0..6 {
                assert_close(g[i], r[i], 1e-12, "g");
            }
        }
    }
}
