//! Inverse kinematics for initial poses: damped Newton iterations in the arm's task space
//! ([`TaskSpace`]): on the position of a point (three to five joints), or on position and
//! orientation (six or more), with the controller's task Jacobian and orientation error; a
//! redundant arm takes the minimum-norm step (damped least squares), so it stays near the seed.

use glam::{DMat3, DVec3};

use crate::control::{TaskSpace, orientation_error};
use crate::dynamics::{Workspace, forward_kinematics, frame_jacobian};
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::Model;

/// Joint angles that put `point_in_body` of `body` at `target_world` (and, for six joints,
/// keep the body's orientation at `orientation_world`), starting from `seed`.
pub fn solve(
    model: &Model,
    body: usize,
    point_in_body: DVec3,
    target_world: DVec3,
    orientation_world: Option<DMat3>,
    seed: &[f64],
) -> Result<JointArray, String> {
    let n = model.dof();
    let task_space = TaskSpace::for_arm(n).map_err(|e| format!("inverse kinematics: {e}"))?;
    let mut ws = Workspace::new(model);
    let mut q = [0.0; MAX_DOF];
    q[..n].copy_from_slice(&seed[..n]);
    for _ in 0..200 {
        forward_kinematics(model, &mut ws, &q);
        let x = ws.world_from_body[body];
        let err_p = target_world - x.transform_point(point_in_body);
        let mut rhs = [0.0; MAX_DOF];
        rhs[..3].copy_from_slice(&err_p.to_array());
        let mut residual = err_p.length();
        if task_space == TaskSpace::Pose6 {
            let e_rot = orientation_error(&orientation_world.unwrap_or(x.rotation), &x.rotation);
            rhs[3..6].copy_from_slice(&e_rot.to_array());
            residual = residual.max(e_rot.length());
        }
        if residual < 1e-12 {
            return check_limits(model, q);
        }
        let jac = frame_jacobian(model, &ws, body, point_in_body);
        let Some(step) = task_space.solve(&jac, n, &rhs) else {
            return Err("the arm is at a singular pose; change initial_q_rad (the IK seed)".to_string());
        };
        rhs = step;
        // Damp long steps: at most 0.2 rad per joint per iteration.
        let longest = rhs[..n].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let scale = if longest > 0.2 { 0.2 / longest } else { 1.0 };
        for i in 0..n {
            q[i] += scale * rhs[i];
        }
    }
    Err(format!(
        "inverse kinematics did not converge to {target_world:?}; the point may be out of reach, or try another initial_q_rad"
    ))
}

fn check_limits(model: &Model, q: JointArray) -> Result<JointArray, String> {
    for (i, j) in model.joints.iter().enumerate() {
        if q[i] < j.lower || q[i] > j.upper {
            return Err(format!(
                "the solution puts joint '{}' at {:.4} rad, outside its limits [{:.4}, {:.4}]; try another initial_q_rad",
                j.name, q[i], j.lower, j.upper
            ));
        }
    }
    Ok(q)
}
