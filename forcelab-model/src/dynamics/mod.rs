//! Rigid-body algorithms on a [`crate::RobotModel`] with a mutable [`DynamicsWorkspace`], one algorithm per
//! file, Pinocchio-style: `rnea(&model, &mut ws, q, qd, qdd, ext)`.
//!
//! Conventions: joint vectors are slices of length `model.dof()` (shorter slices panic, as an
//! out-of-bounds index: callers validate lengths at their input boundary); angles in rad,
//! torques in N m; gravity is `model.gravity_world`; external forces act ON the robot.

mod crba;
mod crba_z;
mod fk;
mod forward_dynamics;
mod gravity;
mod jacobian;
mod rnea;
mod workspace;

pub use crba::crba;
pub use fk::{forward_kinematics, link_pose};
pub use forward_dynamics::{forward_dynamics, forward_dynamics_from_transforms, forward_dynamics_in_place};
pub use gravity::gravity_torque;
pub use jacobian::{FrameJacobian, frame_jacobian, frame_jacobian_into, frame_jdot_qdot, point_velocity};
pub use rnea::rnea;
pub use workspace::{DynamicsWorkspace, ExternalForce};

// The algorithm tests' helpers (the shipped PUMA, an independent DH forward kinematics, seeded
// states), public so that the tiers above test against the same arm; not part of the API.
#[doc(hidden)]
pub mod test_support;
#[cfg(test)]
mod tree_tests;
