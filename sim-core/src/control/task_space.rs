//! The task space the controller works in, chosen when the model is built: the tool ball's
//! position (three joints) or its position and orientation (six joints). One task Jacobian
//! and one orientation error, shared by the controller, the inverse kinematics and the
//! stability analysis.

use glam::{DMat3, DQuat, DVec3};

use crate::dynamics::FrameJacobian;
use crate::linalg::JointMatrix;

/// What the task coordinates are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskSpace {
    /// The tool point's position: 3 task coordinates for 3 joints.
    Position3,
    /// Position and orientation: 6 task coordinates for 6 joints.
    Pose6,
}

/// An arm whose joint count fits no task space the controller has.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "the controller needs 3 moving joints (position task) or 6 (position and orientation); the model has {dof}. Lock joints with robot.locked_joints to reach one of these"
)]
pub struct UnsupportedTaskSpace {
    /// Moving joints of the model.
    pub dof: usize,
}

impl TaskSpace {
    /// The task space for an arm with `dof` moving joints.
    pub fn for_arm(dof: usize) -> Result<Self, UnsupportedTaskSpace> {
        match dof {
            3 => Ok(Self::Position3),
            6 => Ok(Self::Pose6),
            _ => Err(UnsupportedTaskSpace { dof }),
        }
    }

    /// Task coordinates.
    pub fn dim(self) -> usize {
        match self {
            Self::Position3 => 3,
            Self::Pose6 => 6,
        }
    }

    /// The task Jacobian: the linear rows (world axes), then for [`TaskSpace::Pose6`] the
    /// angular rows. Square, since the joint count equals [`Self::dim`].
    pub fn task_jacobian(self, jac: &FrameJacobian) -> JointMatrix {
        let n = self.dim();
        let mut jm = JointMatrix::zeros(n);
        for c in 0..n {
            for r in 0..3 {
                jm.set(r, c, jac.linear[c][r]);
                if self == Self::Pose6 {
                    jm.set(r + 3, c, jac.angular[c][r]);
                }
            }
        }
        jm
    }
}

/// The rotation that takes `actual` to `desired` as a scaled axis (world frame, rad): the
/// shortest one (the quaternion's sign chosen with w >= 0).
pub fn orientation_error(desired: &DMat3, actual: &DMat3) -> DVec3 {
    let e = DQuat::from_mat3(&(*desired * actual.transpose())).normalize();
    let e = if e.w < 0.0 { -e } else { e };
    e.to_scaled_axis()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_space_follows_the_joint_count() {
        assert_eq!(TaskSpace::for_arm(3), Ok(TaskSpace::Position3));
        assert_eq!(TaskSpace::for_arm(6), Ok(TaskSpace::Pose6));
        let e = TaskSpace::for_arm(7).unwrap_err();
        assert!(e.to_string().contains("the model has 7"), "{e}");
        assert!(TaskSpace::for_arm(5).is_err());
    }

    #[test]
    fn orientation_error_is_the_rotation_between_the_frames() {
        let actual = DMat3::from_rotation_z(0.3);
        let axis = DVec3::new(1.0, 2.0, -0.5).normalize();
        let turn = DMat3::from_axis_angle(axis, 0.7);
        let e = orientation_error(&(turn * actual), &actual);
        assert!((e - axis * 0.7).length() < 1e-12, "{e:?}");
        assert!(orientation_error(&actual, &actual).length() < 1e-12);
        // Beyond half a turn the shorter way round is taken.
        let e = orientation_error(&(DMat3::from_rotation_x(3.5) * actual), &actual);
        assert!((e.x + (std::f64::consts::TAU - 3.5)).abs() < 1e-9, "{e:?}");
    }
}
