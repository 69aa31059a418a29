//! # forcelab-model
//!
//! The lowest tier of ForceLab: the robot as a description and as a model, and the rigid-body
//! algorithms over it. It knows nothing of contact, controllers, scenarios or simulation, so
//! that the controller library (`forcelab-control`) and the simulator (`sim-core`) share one
//! model and one set of dynamics.
//!
//! - [`urdf`] loads and validates a URDF into a [`description::RobotDescription`] (meshes
//!   through [`mesh_file`]);
//! - [`model`] turns a description into the constant [`RobotModel`] (fixed links merged, joints
//!   locked);
//! - [`dynamics`] holds one algorithm per file (forward kinematics, Jacobians, RNEA, CRBA,
//!   gravity, forward dynamics) over a `RobotModel` and a mutable [`dynamics::DynamicsWorkspace`];
//! - [`spatial`], [`linalg`], [`trig`] and [`rng`] are the numerical basics; [`puma560`] and
//!   [`robots`] the shipped arms and their published reference values.
//!
//! Model vs state, as in Pinocchio and MuJoCo: [`RobotModel`] is constant after loading,
//! [`dynamics::DynamicsWorkspace`] is the scratch pad every algorithm writes:
//!
//! ```
//! use forcelab_model::{RobotModel, ModelOptions, dynamics, puma560, urdf};
//! let desc = urdf::load_urdf_str(puma560::URDF_TEXT, "puma560.urdf").unwrap();
//! let model = RobotModel::from_description(&desc, &ModelOptions::default()).unwrap();
//! let mut ws = dynamics::DynamicsWorkspace::new(&model);
//! let g = dynamics::gravity_torque(&model, &mut ws, &puma560::QN);
//! assert!((g[1] - 31.6399).abs() < 1e-4);
//! ```

pub mod description;
pub mod dynamics;
pub mod error;
pub mod linalg;
pub mod mesh_file;
pub mod model;
pub mod puma560;
pub mod rng;
pub mod robots;
pub mod spatial;
pub mod trig;
pub mod urdf;

pub use error::{DynamicsError, ModelError};
pub use model::{ModelOptions, RobotModel};
