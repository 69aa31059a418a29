//! # sim-core
//!
//! The headless core of ForceLab: the robot model loaded from URDF, rigid-body dynamics, the
//! true plant, and (in later modules) contact, controllers, scenarios and metrics. It depends
//! on no GPU, window, UI or Rerun crate and builds and tests in seconds.
//!
//! Model vs state, as in Pinocchio and MuJoCo: [`Model`] is constant after loading,
//! [`dynamics::Workspace`] is the scratch pad every algorithm writes:
//!
//! ```
//! use sim_core::{Model, ModelOptions, dynamics, puma560, urdf};
//! let desc = urdf::load_urdf_str(puma560::URDF_TEXT, "puma560.urdf").unwrap();
//! let model = Model::from_description(&desc, &ModelOptions::default()).unwrap();
//! let mut ws = dynamics::Workspace::new(&model);
//! let g = dynamics::gravity_torque(&model, &mut ws, &puma560::QN);
//! assert!((g[1] - 31.6399).abs() < 1e-4);
//! ```

pub mod contact;
pub mod control;
pub mod description;
pub mod dynamics;
pub mod error;
pub mod ik;
pub mod linalg;
pub mod mesh_file;
pub mod metrics;
pub mod model;
pub mod plant;
pub mod puma560;
pub mod rng;
pub mod robots;
pub mod scenario;
pub mod scene;
pub mod sim;
pub mod spatial;
pub mod stability;
pub mod trace;
pub mod trig;
pub mod tuning;
pub mod urdf;
pub mod workpieces;

pub use error::{DynamicsError, ModelError};
pub use model::{Model, ModelOptions};
