//! # forcelab (the app crate)
//!
//! The `forcelab` program: the command line (`cli`), the figures (`plot`), the Rerun export
//! (`record`) and the desktop GUI (`gui`), over the headless core (sim-core) and two crates of
//! their own that the CLI and the GUI share: the wgpu renderer (`forcelab-render`, here as
//! [`render`]) and the gain tuner (`forcelab-tune`, here as [`tune`]). The binary is a thin
//! `main` over [`cli::run`]; the integration tests in `tests/` use the renderer directly for
//! golden images.

pub mod args;
pub mod cli;
pub mod export;
pub mod gui;
pub mod plot;
pub mod plot_map;
pub mod plot_part;
pub mod record;
pub mod scenarios;
pub mod tip_path;

pub use forcelab_render as render;
pub use forcelab_tune as tune;
