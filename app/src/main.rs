//! `forcelab`: the ForceLab command line and GUI (see the `forcelab` library for the parts).

use std::process::ExitCode;

use forcelab::cli;

use clap::Parser;

fn main() -> ExitCode {
    private_runtime_dir();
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

/// The graphics stack (winit, Vulkan's loaders) prints "error: XDG_RUNTIME_DIR is invalid or
/// not set in the environment." on a machine without a desktop session, in the middle of a run
/// that works: give it a private runtime folder (mode 0700, as the XDG spec asks) when none is
/// set or the one set is not a folder, so that "error:" on stderr means ForceLab's own errors.
fn private_runtime_dir() {
    use std::os::unix::fs::DirBuilderExt;
    let current = std::env::var_os("XDG_RUNTIME_DIR").filter(|v| !v.is_empty());
    if current.as_ref().is_some_and(|d| std::path::Path::new(d).is_dir()) {
        return;
    }
    let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
    let dir = std::env::temp_dir().join(format!("forcelab-runtime-{user}"));
    let made = std::fs::DirBuilder::new().recursive(true).mode(0o700).create(&dir);
    if made.is_ok() {
        // SAFETY: called first thing in main, before any thread exists, so no other thread
        // can read the environment while it changes.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
}
