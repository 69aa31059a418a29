//! Inverse kinematics for initial poses: damped Newton iterations in the arm's task space
//! ([`TaskSpace`]): on the position of a point (three to five joints), or on position and
//! orientation (six or more), with the controller's task Jacobian and orientation error; a
//! redundant arm takes the minimum-norm step (damped least squares), so it stays near the seed.

use glam::{DMat3, DVec3};

use crate::control::{TaskSpace, orientation_error};
use crate::dynamics::{DynamicsWorkspace, forward_kinematics, frame_jacobian};
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::RobotModel;

/// Joint angles that put `point_in_body` of `body` at `target_world` (and, for six joints,
/// keep the body's orientation at `orientation_world`), starting from `seed`.
pub fn solve(
    model: &RobotModel,
    body: usize,
    point_in_body: DVec3,
    target_world: DVec3,
    orientation_world: Option<DMat3>,
    seed: &[f64],
) -> Result<JointArray, String> {
    let n = model.dof();
    let task_space = TaskSpace::for_arm(n).map_err(|e| format!("inverse kinematics: {e}"))?;
    let mut ws = DynamicsWorkspace::new(model);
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

fn check_limits(model: &RobotModel, mut q: JointArray) -> Result<JointArray, String> {
    for (i, j) in model.joints.iter().enumerate() {
        // A revolute joint's angle is the same pose a full turn away: bring it into the limits
        // when a turn does (the Newton steps know nothing of limits; a Kinova's joints 2 and 3
        // range over [0.33, 5.95] rad and the solution often comes out below zero).
        if j.joint_type == crate::description::JointType::Revolute {
            let turn = std::f64::consts::TAU;
            if q[i] < j.lower {
                q[i] += turn * ((j.lower - q[i]) / turn).ceil();
            } else if q[i] > j.upper {
                q[i] -= turn * ((q[i] - j.upper) / turn).ceil();
            }
        }
        if q[i] < j.lower || q[i] > j.upper {
            return Err(format!(
                "the solution puts joint '{}' at {:.4} rad, outside its limits [{:.4}, {:.4}]; try another initial_q_rad",
                j.name, q[i], j.lower, j.upper
            ));
        }
    }
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_joint(lower: f64, upper: f64) -> RobotModel {
        let urdf = format!(
            r#"<robot name="one"><link name="base"/>
<link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/><limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/></joint>
</robot>"#
        );
        let desc = crate::urdf::load_urdf_str(&urdf, "one.urdf").unwrap();
        RobotModel::from_description(&desc, &crate::ModelOptions::default()).unwrap()
    }

    /// An angle a full turn outside the limits is the same pose inside them (a Kinova's joints
    /// range over [0.33, 5.95] rad); one that no turn brings inside stays an error.
    #[test]
    fn revolute_solutions_are_brought_into_the_limits_by_full_turns() {
        let m = one_joint(0.33, 5.95);
        let mut q = [0.0; MAX_DOF];
        q[0] = -1.0;
        let inside = check_limits(&m, q).unwrap();
        assert!((inside[0] - (-1.0 + std::f64::consts::TAU)).abs() < 1e-12);
        q[0] = 0.1;
        assert!(check_limits(&m, q).unwrap_err().contains("outside its limits"));
        let narrow = one_joint(-0.5, 0.5);
        q[0] = 0.2 + 2.0 * std::f64::consts::TAU;
        assert!((check_limits(&narrow, q).unwrap()[0] - 0.2).abs() < 1e-12);
    }
}
