//! Gravity torque g(q): a specialised pass that needs only each subtree's mass and first mass
//! moment, far cheaper than RNEA with zero velocities.

use crate::dynamics::DynamicsWorkspace;
use crate::linalg::JointArray;
use crate::model::RobotModel;

/// Returns g(q), the torques that hold the arm still against gravity (also in `ws.tau`).
pub fn gravity_torque(model: &RobotModel, ws: &mut DynamicsWorkspace, q: &[f64]) -> JointArray {
    if model.serial {
        gravity_chain(model, ws, q);
    } else {
        gravity_tree(model, ws, q);
    }
    ws.tau
}

/// A chain: one pass out for the poses, one back with the running subtree mass and moment.
fn gravity_chain(model: &RobotModel, ws: &mut DynamicsWorkspace, q: &[f64]) {
    let n = model.dof();
    let mut world_from = crate::spatial::Iso::IDENTITY;
    for i in 0..n {
        let x = model.parent_from_body(i, q[i]);
        ws.parent_from_body[i] = x;
        world_from = world_from.mul(&x);
        ws.world_from_body[i] = world_from;
    }
    let mut mass = 0.0;
    let mut moment = glam::DVec3::ZERO;
    for i in (0..n).rev() {
        if i + 1 < n {
            let x = &ws.parent_from_body[i + 1];
            moment = x.rotation * moment + x.translation * mass;
        }
        let b = &model.bodies[i];
        mass += b.mass_kg;
        moment += b.com * b.mass_kg;
        let tj = &model.tree[i];
        let g_body = ws.world_from_body[i].rotation.mul_transpose_vec3(model.gravity_world);
        ws.tau[i] = if tj.prismatic {
            -tj.axis.dot(g_body * mass)
        } else {
            -tj.axis.dot(moment.cross(g_body))
        };
    }
}

/// A tree: subtree mass and first moment per body, accumulated from the leaves over the
/// parent array; each body's torque lands on its coordinate times the coupling multiplier.
fn gravity_tree(model: &RobotModel, ws: &mut DynamicsWorkspace, q: &[f64]) {
    let nb = model.body_count();
    crate::dynamics::fk::update_transforms(model, ws, q, true);
    for b in 0..nb {
        let body = &model.bodies[b];
        ws.subtree_mass[b] = body.mass_kg;
        ws.moment[b] = body.com * body.mass_kg;
    }
    ws.tau[..model.dof()].fill(0.0);
    for b in (0..nb).rev() {
        let tj = &model.tree[b];
        let mass = ws.subtree_mass[b];
        let moment = ws.moment[b];
        let g_body = ws.world_from_body[b].rotation.mul_transpose_vec3(model.gravity_world);
        let along = if tj.prismatic {
            -tj.axis.dot(g_body * mass)
        } else {
            -tj.axis.dot(moment.cross(g_body))
        };
        ws.tau[tj.coord] += tj.multiplier * along;
        if let Some(p) = tj.parent {
            let x = &ws.parent_from_body[b];
            ws.moment[p] += x.rotation * moment + x.translation * mass;
            ws.subtree_mass[p] += mass;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::rnea;
    use crate::dynamics::test_support::{assert_close, puma, random_states};

    #[test]
    fn equals_rnea_at_rest() {
        let model = puma(true);
        let mut ws = DynamicsWorkspace::new(&model);
        for s in random_states(&model, 200, 23) {
            let g = gravity_torque(&model, &mut ws, &s.q);
            let r = rnea(&model, &mut ws, &s.q, &[0.0; 6], &[0.0; 6], &[]);
            for i in 0..6 {
                assert_close(g[i], r[i], 1e-12, "g");
            }
        }
    }
}
