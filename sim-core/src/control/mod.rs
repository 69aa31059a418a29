//! The controllers, as the simulator sees them: everything of the `forcelab-control` crate (the
//! one implementation, which also runs on a robot) under `sim_core::control`, plus what only a
//! scenario has: the surface path's pattern and its projection onto the surface
//! ([`surface_path`]), and the tests that drive the controller from a scenario.

pub use forcelab_control::*;

pub mod surface_path;

pub use surface_path::{PathPattern, RasterAxis, SurfacePathSpec, ToolAxis, build_surface_path};

#[cfg(test)]
mod surface_path_tests;
#[cfg(test)]
mod tests;
