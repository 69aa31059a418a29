//! Recursive Newton-Euler inverse dynamics (Luh, Walker and Paul 1980), in body frames:
//! `tau = M(q) qdd + C(q, qd) qd + g(q) - sum J_k^T w_k`, where `w_k` are external forces on
//! the robot. Rotor inertia (`model.armature`) adds `armature_i * qdd_i`.

use glam::DVec3;

use crate::dynamics::fk::update_transforms;
use crate::dynamics::{DynamicsWorkspace, ExternalForce};
use crate::linalg::JointArray;
use crate::model::{RobotModel, TreeJoint};
use crate::spatial::{Iso, RigidInertia};

/// Inverse dynamics. Returns the joint torques (also left in `ws.tau`). After the call
/// `ws.parent_from_body` holds the pose of the pass, and `ws.world_from_body` too when `ext`
/// is not empty.
pub fn rnea(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    ext: &[ExternalForce],
) -> JointArray {
    rnea_with_gravity(model, ws, q, qd, qdd, ext, model.gravity_world)
}

/// [`rnea`] with an explicit gravity vector (zero gives `M qdd + C qd`).
pub(crate) fn rnea_with_gravity(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    ext: &[ExternalForce],
    gravity_world: DVec3,
) -> JointArray {
    update_transforms(model, ws, q, !ext.is_empty());
    rnea_pass(model, ws, qd, qdd, ext, gravity_world)
}

/// RNEA on the transforms already in `ws` (from [`update_transforms`]; with world poses when
/// `ext` is not empty). Leaves the torques in `ws.tau` and returns a copy.
pub(crate) fn rnea_pass(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    qd: &[f64],
    qdd: &[f64],
    ext: &[ExternalForce],
    gravity_world: DVec3,
) -> JointArray {
    rnea_pass_in_place(model, ws, qd, qdd, ext, gravity_world);
    ws.tau
}

/// [`rnea_pass`] without the copy: the torques are in `ws.tau`.
pub(crate) fn rnea_pass_in_place(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    qd: &[f64],
    qdd: &[f64],
    ext: &[ExternalForce],
    gravity_world: DVec3,
) {
    if model.serial {
        // The common chain lengths get a copy with n a constant (same arithmetic).
        match model.dof() {
            3 => forward_chain(model, ws, 3, qd, qdd, gravity_world),
            6 => forward_chain(model, ws, 6, qd, qdd, gravity_world),
            7 => forward_chain(model, ws, 7, qd, qdd, gravity_world),
            n => forward_chain(model, ws, n, qd, qdd, gravity_world),
        }
    } else {
        forward_tree(model, ws, qd, qdd, gravity_world);
    }
    for e in ext {
        let b = e.body;
        let r_wb = ws.world_from_body[b].rotation;
        let f = r_wb.mul_transpose_vec3(e.force_world);
        let m = r_wb.mul_transpose_vec3(e.moment_world);
        ws.force[b] -= f;
        ws.moment[b] -= m + e.point_in_body.cross(f);
    }
    let n = model.dof();
    if model.serial {
        match n {
            3 => backward_chain(model, ws, 3, qdd),
            6 => backward_chain(model, ws, 6, qdd),
            7 => backward_chain(model, ws, 7, qdd),
            n => backward_chain(model, ws, n, qdd),
        }
        return;
    }
    let tau = &mut ws.tau;
    // A tree: a body's joint torque lands on its coordinate times the coupling multiplier
    // (tau = G^T tau_body); forces go back to the parent.
    for c in 0..n {
        tau[c] = model.armature[c] * qdd[c];
    }
    for b in (0..model.body_count()).rev() {
        let tj = &model.tree[b];
        let f = ws.force[b];
        let m = ws.moment[b];
        let along = if tj.prismatic { tj.axis.dot(f) } else { tj.axis.dot(m) };
        tau[tj.coord] += tj.multiplier * along;
        if let Some(p) = tj.parent {
            let x = ws.parent_from_body[b];
            let f_p = x.rotation * f;
            ws.force[p] += f_p;
            ws.moment[p] += x.rotation * m + x.translation.cross(f_p);
        }
    }
}

/// One body's motion from its parent's, and its inertial force and moment, body frame:
/// (omega, domega, acc, force, moment).
#[inline(always)]
fn body_motion(
    tj: &TreeJoint,
    x: &Iso,
    body: &RigidInertia,
    (omega_p, domega_p, acc_p): (DVec3, DVec3, DVec3),
    qd_b: f64,
    qdd_b: f64,
) -> (DVec3, DVec3, DVec3, DVec3, DVec3) {
    let s = tj.axis;
    let r = x.rotation;
    let p = x.translation;
    let omega_in = r.mul_transpose_vec3(omega_p);
    let acc_in = r.mul_transpose_vec3(acc_p + domega_p.cross(p) + omega_p.cross(omega_p.cross(p)));
    let (omega, domega, acc) = if tj.prismatic {
        (
            omega_in,
            r.mul_transpose_vec3(domega_p),
            acc_in + s * qdd_b + 2.0 * omega_in.cross(s * qd_b),
        )
    } else {
        let omega = omega_in + s * qd_b;
        let domega = r.mul_transpose_vec3(domega_p) + s * qdd_b + omega_in.cross(s * qd_b);
        (omega, domega, acc_in)
    };
    let c = body.com;
    let acc_com = acc + domega.cross(c) + omega.cross(omega.cross(c));
    let f = acc_com * body.mass_kg;
    let ic = body.inertia_about_com;
    let moment = ic * domega + omega.cross(ic * omega) + c.cross(f);
    (omega, domega, acc, f, moment)
}

/// The forward pass down a chain of `n` bodies, the parent's motion carried in registers.
#[inline(always)]
fn forward_chain(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    n: usize,
    qd: &[f64],
    qdd: &[f64],
    gravity_world: DVec3,
) {
    let (tree, bodies) = (&model.tree[..n], &model.bodies[..n]);
    let x_parent = &ws.parent_from_body[..n];
    let (force, moment) = (&mut ws.force[..n], &mut ws.moment[..n]);
    let (qd, qdd) = (&qd[..n], &qdd[..n]);
    // The base frame is the world frame; a fixed base "accelerates" upward to stand for gravity.
    let mut parent = (DVec3::ZERO, DVec3::ZERO, -gravity_world);
    for i in 0..n {
        let (omega, domega, acc, f, m) = body_motion(&tree[i], &x_parent[i], &bodies[i], parent, qd[i], qdd[i]);
        force[i] = f;
        moment[i] = m;
        parent = (omega, domega, acc);
    }
}

/// The backward pass up a chain: body i is coordinate i, its parent body i - 1.
#[inline(always)]
fn backward_chain(model: &RobotModel, ws: &mut DynamicsWorkspace, n: usize, qdd: &[f64]) {
    let (force, moment) = (&mut ws.force[..n], &mut ws.moment[..n]);
    let x_parent = &ws.parent_from_body[..n];
    let (tree, armature, qdd, tau) = (&model.tree[..n], &model.armature[..n], &qdd[..n], &mut ws.tau[..n]);
    for i in (0..n).rev() {
        let tj = &tree[i];
        let f = force[i];
        let m = moment[i];
        let along = if tj.prismatic { tj.axis.dot(f) } else { tj.axis.dot(m) };
        tau[i] = along + armature[i] * qdd[i];
        if i > 0 {
            let x = x_parent[i];
            let f_p = x.rotation * f;
            force[i - 1] += f_p;
            moment[i - 1] += x.rotation * m + x.translation.cross(f_p);
        }
    }
}

/// The forward pass over a tree: each body's motion from its parent's (the base for a root
/// body), with the coupling multipliers.
fn forward_tree(model: &RobotModel, ws: &mut DynamicsWorkspace, qd: &[f64], qdd: &[f64], gravity_world: DVec3) {
    for b in 0..model.body_count() {
        let tj = &model.tree[b];
        let parent = match tj.parent {
            Some(p) => (ws.omega[p], ws.domega[p], ws.acc[p]),
            None => (DVec3::ZERO, DVec3::ZERO, -gravity_world),
        };
        let (omega, domega, acc, f, m) = body_motion(
            tj,
            &ws.parent_from_body[b],
            &model.bodies[b],
            parent,
            tj.multiplier * qd[tj.coord],
            tj.multiplier * qdd[tj.coord],
        );
        ws.force[b] = f;
        ws.moment[b] = m;
        ws.omega[b] = omega;
        ws.domega[b] = domega;
        ws.acc[b] = acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::test_support::{assert_close, puma, random_states};
    use crate::dynamics::{crba, forward_kinematics, frame_jacobian};

    /// RNEA equals CRBA * qdd + bias, where the bias is RNEA at qdd = 0: checks RNEA's
    /// acceleration terms against the composite-rigid-body algorithm, an independent method.
    #[test]
    fn rnea_equals_mass_matrix_times_qdd_plus_bias() {
        for rotor in [false, true] {
            let model = puma(rotor);
            let mut ws = DynamicsWorkspace::new(&model);
            for s in random_states(&model, 300, 11) {
                let tau = rnea(&model, &mut ws, &s.q, &s.qd, &s.qdd, &[]);
                let bias = rnea(&model, &mut ws, &s.q, &s.qd, &[0.0; 6], &[]);
                let m = crba(&model, &mut ws, &s.q);
                let mut mq = [0.0; 6];
                m.mul_vec(&s.qdd, &mut mq);
                for i in 0..6 {
                    assert_close(tau[i], mq[i] + bias[i], 1e-11, "tau");
                }
            }
        }
    }

    /// An external force on the tool shifts the torques by exactly -J^T f.
    #[test]
    fn external_force_enters_as_jacobian_transpose() {
        let model = puma(true);
        let mut ws = DynamicsWorkspace::new(&model);
        let point = DVec3::new(0.01, -0.02, 0.05);
        for s in random_states(&model, 50, 3) {
            let f = DVec3::new(s.qd[0], s.qd[1], s.qd[2]) * 20.0;
            let m = DVec3::new(s.qdd[3], -s.qdd[4], s.qdd[5]);
            let ext = [ExternalForce {
                body: 5,
                point_in_body: point,
                force_world: f,
                moment_world: m,
            }];
            let free = rnea(&model, &mut ws, &s.q, &s.qd, &s.qdd, &[]);
            let loaded = rnea(&model, &mut ws, &s.q, &s.qd, &s.qdd, &ext);
            forward_kinematics(&model, &mut ws, &s.q);
            let j = frame_jacobian(&model, &ws, 5, point);
            for i in 0..6 {
                let jt_f = j.linear[i].dot(f) + j.angular[i].dot(m);
                assert_close(loaded[i], free[i] - jt_f, 1e-11, "J^T f");
            }
        }
    }

    /// With qd = 0, qdd = 0 RNEA is the gravity torque; a second, closed-form method sums
    /// m_k g x (c_k - o_i) over the bodies beyond each joint.
    #[test]
    fn static_rnea_equals_sum_of_body_weights_moments() {
        let model = puma(false);
        let mut ws = DynamicsWorkspace::new(&model);
        for s in random_states(&model, 100, 5) {
            let tau = rnea(&model, &mut ws, &s.q, &[0.0; 6], &[0.0; 6], &[]);
            forward_kinematics(&model, &mut ws, &s.q);
            for i in 0..6 {
                let axis = ws.world_from_body[i].rotation * model.tree[i].axis;
                let origin = ws.world_from_body[i].translation;
                let mut moment = DVec3::ZERO;
                for k in i..6 {
                    let c = ws.world_from_body[k].transform_point(model.bodies[k].com);
                    moment += (c - origin).cross(-model.gravity_world * model.bodies[k].mass_kg);
                }
                assert_close(tau[i], axis.dot(moment), 1e-12, "gravity");
            }
        }
    }
}
