//! The mutable scratch state of the algorithms (Pinocchio's `Data`, MuJoCo's `mjData`): one per
//! thread, reused every step, never allocating after construction.

use glam::DVec3;

use crate::linalg::{JointArray, JointMatrix, MAX_DOF};
use crate::model::Model;
use crate::spatial::Iso;

/// A force (and optional moment) applied ON the robot at a point of a body, world axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalForce {
    /// Body index.
    pub body: usize,
    /// Application point in the body frame, m.
    pub point_in_body: DVec3,
    /// Force on the robot, world axes, N.
    pub force_world: DVec3,
    /// Pure moment on the robot, world axes, N m.
    pub moment_world: DVec3,
}

/// Scratch state for one model.
#[derive(Clone, Debug)]
pub struct Workspace {
    pub(crate) dof: usize,
    /// `parent_from_body` of the last pass.
    pub(crate) parent_from_body: [Iso; MAX_DOF],
    /// `world_from_body` after [`crate::dynamics::forward_kinematics`].
    pub world_from_body: [Iso; MAX_DOF],
    pub(crate) omega: [DVec3; MAX_DOF],
    pub(crate) domega: [DVec3; MAX_DOF],
    pub(crate) acc: [DVec3; MAX_DOF],
    pub(crate) force: [DVec3; MAX_DOF],
    pub(crate) moment: [DVec3; MAX_DOF],
    pub(crate) composite: [crate::dynamics::crba::Composite; MAX_DOF],
    /// Joint torques of the last [`crate::dynamics::rnea`] or gravity call.
    pub tau: JointArray,
    /// Joint accelerations of the last [`crate::dynamics::forward_dynamics`] call.
    pub qdd: JointArray,
    /// Mass matrix of the last [`crate::dynamics::crba`] call.
    pub mass_matrix: JointMatrix,
    pub(crate) cholesky: JointMatrix,
}

impl Workspace {
    /// A workspace sized for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Self {
            dof: n,
            parent_from_body: [Iso::IDENTITY; MAX_DOF],
            world_from_body: [Iso::IDENTITY; MAX_DOF],
            omega: [DVec3::ZERO; MAX_DOF],
            domega: [DVec3::ZERO; MAX_DOF],
            acc: [DVec3::ZERO; MAX_DOF],
            force: [DVec3::ZERO; MAX_DOF],
            moment: [DVec3::ZERO; MAX_DOF],
            composite: [crate::dynamics::crba::Composite::ZERO; MAX_DOF],
            tau: [0.0; MAX_DOF],
            qdd: [0.0; MAX_DOF],
            mass_matrix: JointMatrix::zeros(n),
            cholesky: JointMatrix::zeros(n),
        }
    }

    /// Number of joints this workspace was made for.
    pub fn dof(&self) -> usize {
        self.dof
    }
}
