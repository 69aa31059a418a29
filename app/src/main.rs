//! `forcelab`: the ForceLab command line and GUI (see the `forcelab` library for the parts).

use std::process::ExitCode;

use forcelab::cli;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    let mut out = std::io::stdout().lock();
    match cli::run(args, &mut out) {
        Ok(()) => ExitCode::SUCCESS,
        // A closed pipe (`forcelab ... | head`) is the reader's choice, not an error.
        Err(err) if is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            // `{:#}` prints the whole context chain on one line: "what we tried: why it failed".
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
