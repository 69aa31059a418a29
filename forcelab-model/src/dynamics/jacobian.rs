//! Geometric Jacobian of a point on a body, and the velocity-product term `J_dot * q_dot`.

use glam::DVec3;

use crate::dynamics::DynamicsWorkspace;
use crate::linalg::MAX_DOF;
use crate::model::RobotModel;

/// `[v; w] = J q_dot`, world axes: `linear[j]` and `angular[j]` are column j (zero beyond the body).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameJacobian {
    /// Linear-velocity rows per joint, m/rad.
    pub linear: [DVec3; MAX_DOF],
    /// Angular-velocity rows per joint, rad/rad.
    pub angular: [DVec3; MAX_DOF],
}

impl FrameJacobian {
    /// All columns zero.
    pub fn zeros() -> Self {
        Self {
            linear: [DVec3::ZERO; MAX_DOF],
            angular: [DVec3::ZERO; MAX_DOF],
        }
    }

    /// Velocity of the point for joint rates `qd`.
    pub fn velocity(&self, qd: &[f64], n: usize) -> (DVec3, DVec3) {
        let mut v = DVec3::ZERO;
        let mut w = DVec3::ZERO;
        for j in 0..n {
            v += self.linear[j] * qd[j];
            w += self.angular[j] * qd[j];
        }
        (v, w)
    }
}

/// Jacobian of `point_in_body` on `body`, after [`crate::dynamics::forward_kinematics`]: the
/// bodies from `body` to the root contribute to their coordinates' columns (times the coupling
/// multiplier); a prismatic joint moves the point along its axis without turning it.
pub fn frame_jacobian(model: &RobotModel, ws: &DynamicsWorkspace, body: usize, point_in_body: DVec3) -> FrameJacobian {
    let mut jac = FrameJacobian::zeros();
    frame_jacobian_into(model, ws, body, point_in_body, &mut jac);
    jac
}

/// [`frame_jacobian`] written into `jac` (the real-time loop builds it where it keeps it; the
/// Jacobian is 1.5 kB). Every column is written: zero where the joint does not move the point.
pub fn frame_jacobian_into(
    model: &RobotModel,
    ws: &DynamicsWorkspace,
    body: usize,
    point_in_body: DVec3,
    jac: &mut FrameJacobian,
) {
    jac.linear = [DVec3::ZERO; MAX_DOF];
    jac.angular = [DVec3::ZERO; MAX_DOF];
    if body >= model.body_count() {
        return;
    }
    let p = ws.world_from_body[body].transform_point(point_in_body);
    let mut k = Some(body);
    while let Some(j) = k {
        let tj = &model.tree[j];
        let x = &ws.world_from_body[j];
        let z = x.rotation * tj.axis * tj.multiplier;
        if tj.prismatic {
            jac.linear[tj.coord] += z;
        } else {
            jac.angular[tj.coord] += z;
            jac.linear[tj.coord] += z.cross(p - x.translation);
        }
        k = tj.parent;
    }
}

/// Linear velocity of the world point `point_world` moving with `body` at joint rates `qd`,
/// after [`crate::dynamics::forward_kinematics`]: `sum_j z_j x (p - o_j) qd_j` over the body's
/// ancestors (the Jacobian's product without building it, for the physics loop).
#[inline]
pub fn point_velocity(
    model: &RobotModel,
    ws: &DynamicsWorkspace,
    body: usize,
    point_world: DVec3,
    qd: &[f64],
) -> DVec3 {
    let mut v = DVec3::ZERO;
    let mut k = if body < model.body_count() { Some(body) } else { None };
    while let Some(j) = k {
        let tj = &model.tree[j];
        let x = &ws.world_from_body[j];
        let z = x.rotation * tj.axis;
        let rate = tj.multiplier * qd[tj.coord];
        v += if tj.prismatic {
            z * rate
        } else {
            z.cross(point_world - x.translation) * rate
        };
        k = tj.parent;
    }
    v
}

/// `J_dot * q_dot` of `point_in_body` on `body` (linear, angular; world axes): the point's
/// classical acceleration when `qdd = 0` and gravity is off. Uses the transforms
/// [`crate::dynamics::forward_kinematics`] left in `ws` for the same `q` (call it first), and
/// fills the rates of bodies `0..=body` (the ancestors have smaller indices; siblings' results
/// are unused).
pub fn frame_jdot_qdot(
    model: &RobotModel,
    ws: &mut DynamicsWorkspace,
    qd: &[f64],
    body: usize,
    point_in_body: DVec3,
) -> (DVec3, DVec3) {
    for b in 0..=body.min(model.body_count().saturating_sub(1)) {
        let tj = &model.tree[b];
        let x = ws.parent_from_body[b];
        let (omega_p, domega_p, acc_p) = match tj.parent {
            Some(p) => (ws.omega[p], ws.domega[p], ws.acc[p]),
            None => (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO),
        };
        let s = tj.axis;
        let qd_b = tj.multiplier * qd[tj.coord];
        let (r, p) = (x.rotation, x.translation);
        let omega_in = r.mul_transpose_vec3(omega_p);
        let acc_in = r.mul_transpose_vec3(acc_p + domega_p.cross(p) + omega_p.cross(omega_p.cross(p)));
        if tj.prismatic {
            ws.omega[b] = omega_in;
            ws.domega[b] = r.mul_transpose_vec3(domega_p);
            ws.acc[b] = acc_in + 2.0 * omega_in.cross(s * qd_b);
        } else {
            ws.omega[b] = omega_in + s * qd_b;
            ws.domega[b] = r.mul_transpose_vec3(domega_p) + omega_in.cross(s * qd_b);
            ws.acc[b] = acc_in;
        }
    }
    let c = point_in_body;
    let (omega, domega, acc) = (ws.omega[body], ws.domega[body], ws.acc[body]);
    let a = acc + domega.cross(c) + omega.cross(omega.cross(c));
    let rot = ws.world_from_body[body].rotation;
    (rot * a, rot * domega)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::forward_kinematics;
    use crate::dynamics::test_support::{puma, random_states};

    fn point_world(model: &RobotModel, ws: &mut DynamicsWorkspace, q: &[f64], p: DVec3) -> (DVec3, glam::DMat3) {
        forward_kinematics(model, ws, q);
        (ws.world_from_body[5].transform_point(p), ws.world_from_body[5].rotation)
    }

    #[test]
    fn point_velocity_equals_the_jacobian_product() {
        let model = puma(true);
        let mut ws = DynamicsWorkspace::new(&model);
        let p = DVec3::new(0.02, 0.01, 0.1);
        for s in random_states(&model, 20, 3) {
            forward_kinematics(&model, &mut ws, &s.q);
            let (v, _) = frame_jacobian(&model, &ws, 5, p).velocity(&s.qd, 6);
            let pw = ws.world_from_body[5].transform_point(p);
            assert!((point_velocity(&model, &ws, 5, pw, &s.qd) - v).length() < 1e-14);
        }
    }

    /// Columns of J against central differences of forward kinematics.
    #[test]
    fn jacobian_matches_finite_differences() {
        let model = puma(true);
        let mut ws = DynamicsWorkspace::new(&model);
        let p = DVec3::new(0.02, 0.01, 0.1);
        let h = 1e-6;
        for s in random_states(&model, 50, 29) {
            forward_kinematics(&model, &mut ws, &s.q);
            let jac = frame_jacobian(&model, &ws, 5, p);
            for j in 0..6 {
                let mut qp = s.q;
                let mut qm = s.q;
                qp[j] += h;
                qm[j] -= h;
                let (xp, rp) = point_world(&model, &mut ws, &qp, p);
                let (xm, rm) = point_world(&model, &mut ws, &qm, p);
                let v = (xp - xm) / (2.0 * h);
                assert!((v - jac.linear[j]).length() < 1e-8, "linear column {j}");
                // Angular: vee(dR R^T).
                let dr = (rp - rm) * (1.0 / (2.0 * h));
                let (_, r0) = point_world(&model, &mut ws, &s.q, p);
                let w = dr * r0.transpose();
                let omega = DVec3::new(w.y_axis.z, w.z_axis.x, w.x_axis.y);
                assert!((omega - jac.angular[j]).length() < 1e-8, "angular column {j}");
            }
        }
    }

    /// J_dot q_dot against d/dt (J q_dot) by central differences along q(t) = q + t qd.
    #[test]
    fn jdot_qdot_matches_finite_differences() {
        let model = puma(true);
        let mut ws = DynamicsWorkspace::new(&model);
        let p = DVec3::new(-0.03, 0.02, 0.07);
        let h = 1e-6;
        for s in random_states(&model, 50, 31) {
            forward_kinematics(&model, &mut ws, &s.q);
            let (lin, ang) = frame_jdot_qdot(&model, &mut ws, &s.qd, 5, p);
            let vel_at = |ws: &mut DynamicsWorkspace, t: f64| {
                let q: Vec<f64> = (0..6).map(|i| s.q[i] + t * s.qd[i]).collect();
                forward_kinematics(&model, ws, &q);
                frame_jacobian(&model, ws, 5, p).velocity(&s.qd, 6)
            };
            let (vp, wp) = vel_at(&mut ws, h);
            let (vm, wm) = vel_at(&mut ws, -h);
            assert!(((vp - vm) / (2.0 * h) - lin).length() < 1e-6, "linear");
            assert!(((wp - wm) / (2.0 * h) - ang).length() < 1e-6, "angular");
        }
    }
}
