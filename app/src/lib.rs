//! # forcelab (the app crate)
//!
//! Everything of ForceLab that is not the headless core: the command line (`cli`), the figures
//! (`plot`), the Rerun export (`record`), the wgpu renderer (`render`) and the desktop GUI
//! (`gui`). The `forcelab` binary is a thin `main` over [`cli::run`]; the integration tests in
//! `tests/` use the renderer directly for golden images.

pub mod args;
pub mod cli;
pub mod export;
pub mod gui;
pub mod plot;
pub mod plot_part;
pub mod record;
pub mod render;
pub mod scenarios;
pub mod tip_path;
pub mod tune;
