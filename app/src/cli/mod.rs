//! Command-line parsing and dispatch. Each subcommand lives in its own module and writes to the
//! given writer, so the integration tests can run the binary and read plain text or JSON.

mod model_cmd;

use std::io::Write;

use clap::{Parser, Subcommand};

/// ForceLab: simulate, tune and understand force-tracking impedance control on a robot arm.
#[derive(Debug, Parser)]
#[command(name = "forcelab", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Inspect and exercise a robot model (URDF).
    #[command(subcommand)]
    Model(model_cmd::ModelCommand),
}

/// Runs the parsed command.
pub fn run(cli: Cli, out: &mut impl Write) -> anyhow::Result<()> {
    match cli.command {
        Command::Model(cmd) => model_cmd::run(cmd, out),
    }
}
