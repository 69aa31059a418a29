//! ForceLab's workspace-level integration tests, as one test binary.
//!
//! Each module is one area: the CLI (`cli_*`), the paper's results (`paper_reproduction`), the
//! offscreen renderer (`render_offscreen`), the GUI driven through egui_kittest (`gui`) and in a
//! real window under Xvfb (`gui_window`), the Slurm scripts on a one-node cluster started by
//! the test (`cli_slurm`, with its harness `forcelab_tests::slurm_cluster`). Filter by module: `cargo test -p forcelab-tests gui::`.

mod cli_compare;
mod cli_fit;
mod cli_fit_losses;
mod cli_model;
mod cli_render;
mod cli_rerun;
mod cli_rrd_log;
mod cli_run;
mod cli_slurm;
mod cli_stability;
mod cli_sweep;
mod cli_tune;
mod cli_xacro;
mod function_length;
mod fuzz;
mod gui;
mod gui_window;
mod gui_workflow;
mod paper_reproduction;
mod real_arms;
mod render_offscreen;
mod tiers;
mod workpieces;
