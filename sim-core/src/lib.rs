//! # sim-core
//!
//! The headless core of ForceLab: the true plant, contact, scenarios, the simulation loop, its
//! metrics and the analyses over it (stability bounds, the name table of tunable parameters,
//! scene snapshots for renderers). It depends on no GPU, window, UI or Rerun crate and builds
//! and tests in seconds.
//!
//! The tiers below it are crates of their own, re-exported here under their old paths
//! (`sim_core::dynamics`, `sim_core::control`, ...): `forcelab-model` (URDF, the model, the
//! rigid-body dynamics) and `forcelab-control` (the controllers, the one implementation the
//! simulator and a robot share). ARCHITECTURE.md draws the tiers; `tests/tiers.rs` checks them.
//!
//! Model vs state, as in Pinocchio and MuJoCo: [`RobotModel`] is constant after loading,
//! [`dynamics::DynamicsWorkspace`] is the scratch pad every algorithm writes:
//!
//! ```
//! use sim_core::{RobotModel, ModelOptions, dynamics, puma560, urdf};
//! let desc = urdf::load_urdf_str(puma560::URDF_TEXT, "puma560.urdf").unwrap();
//! let model = RobotModel::from_description(&desc, &ModelOptions::default()).unwrap();
//! let mut ws = dynamics::DynamicsWorkspace::new(&model);
//! let g = dynamics::gravity_torque(&model, &mut ws, &puma560::QN);
//! assert!((g[1] - 31.6399).abs() < 1e-4);
//! ```

pub use forcelab_model::{
    description, dynamics, error, linalg, mesh_file, model, puma560, rng, robots, spatial, trig, urdf,
};

pub mod compare;
pub mod contact;
pub mod control;
pub mod deploy;
pub mod fields;
pub mod fit;
pub mod generate;
pub mod ik;
pub mod measured;
pub mod metrics;
pub mod plant;
pub mod scenario;
pub mod scene;
pub mod sim;
pub mod stability;
pub mod sweep;
pub mod trace;
pub mod tuning;
pub mod workpieces;

pub use error::{DynamicsError, ModelError};
pub use model::{ModelOptions, RobotModel};
