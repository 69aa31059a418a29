//! The mutable scratch state of the algorithms (Pinocchio's `Data`, MuJoCo's `mjData`): one per
//! thread, reused every step, never allocating after construction.

use glam::DVec3;

use crate::linalg::{JointArray, JointMatrix, MAX_DOF};
use crate::model::RobotModel;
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

/// Scratch state for one model: per-body arrays sized to the model's bodies, joint-space
/// vectors and matrices sized to its coordinates.
#[derive(Clone, Debug)]
pub struct DynamicsWorkspace {
    pub(crate) dof: usize,
    /// `parent_from_body` of the last pass.
    pub(crate) parent_from_body: Vec<Iso>,
    /// `world_from_body` after [`crate::dynamics::forward_kinematics`].
    pub world_from_body: Vec<Iso>,
    pub(crate) omega: Vec<DVec3>,
    pub(crate) domega: Vec<DVec3>,
    pub(crate) acc: Vec<DVec3>,
    pub(crate) force: Vec<DVec3>,
    pub(crate) moment: Vec<DVec3>,
    pub(crate) composite: Vec<crate::dynamics::crba::Composite>,
    /// Each chain joint's sine and cosine from the last kinematics pass (z-axis chains' CRBA).
    pub(crate) joint_trig: Vec<crate::dynamics::crba_z::JointTrig>,
    /// The mass matrix's columns as spatial forces while the axis-aligned pass carries them up.
    pub(crate) z_columns: Vec<crate::dynamics::crba_z::Column>,
    /// Subtree mass per body (gravity torque).
    pub(crate) subtree_mass: Vec<f64>,
    /// Joint torques of the last [`crate::dynamics::rnea`] or gravity call.
    pub tau: JointArray,
    /// Joint accelerations of the last [`crate::dynamics::forward_dynamics`] call.
    pub qdd: JointArray,
    /// Mass matrix of the last [`crate::dynamics::crba`] call.
    pub mass_matrix: JointMatrix,
    pub(crate) cholesky: JointMatrix,
}

impl DynamicsWorkspace {
    /// A workspace sized for `model` (the only allocation: the algorithms reuse it).
    pub fn new(model: &RobotModel) -> Self {
        let n = model.dof();
        let nb = model.body_count();
        Self {
            dof: n,
            parent_from_body: vec![Iso::IDENTITY; nb],
            world_from_body: vec![Iso::IDENTITY; nb],
            omega: vec![DVec3::ZERO; nb],
            domega: vec![DVec3::ZERO; nb],
            acc: vec![DVec3::ZERO; nb],
            force: vec![DVec3::ZERO; nb],
            moment: vec![DVec3::ZERO; nb],
            composite: vec![crate::dynamics::crba::Composite::ZERO; nb],
            joint_trig: vec![crate::dynamics::crba_z::JointTrig::default(); nb],
            z_columns: vec![crate::dynamics::crba_z::Column::default(); nb],
            subtree_mass: vec![0.0; nb],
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
