//! Helpers for ForceLab's workspace-level integration tests: find and run the `forcelab`
//! binary, locate the repository's assets, make scratch directories.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// A file under `assets/`.
pub fn asset(rel: &str) -> PathBuf {
    repo_root().join("assets").join(rel)
}

/// The `forcelab` binary of this build, brought up to date once per test process: this
/// package cannot depend on a binary, so `cargo test -p forcelab-tests` alone would otherwise
/// run a stale one. The build is a no-op when `cargo test --workspace` already built it.
pub fn forcelab_bin() -> PathBuf {
    static BUILT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BUILT
        .get_or_init(|| {
            // The test executable lives in target/<profile>/deps/; the binary in target/<profile>/.
            let exe = std::env::current_exe().unwrap_or_default();
            let profile_dir = exe
                .parent()
                .and_then(Path::parent)
                .map(Path::to_path_buf)
                .unwrap_or_default();
            let target_dir = profile_dir.parent().map(Path::to_path_buf).unwrap_or_default();
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            let mut cmd = Command::new(cargo);
            cmd.args(["build", "--quiet", "-p", "forcelab", "--bin", "forcelab"])
                .arg("--target-dir")
                .arg(&target_dir);
            if profile_dir.file_name().is_some_and(|n| n == "release") {
                cmd.arg("--release");
            }
            let status = cmd
                .current_dir(repo_root())
                .status()
                .unwrap_or_else(|e| panic!("cannot run cargo build: {e}"));
            assert!(status.success(), "cargo build -p forcelab failed");
            let bin = profile_dir.join(format!("forcelab{}", std::env::consts::EXE_SUFFIX));
            assert!(bin.exists(), "{} is missing after cargo build", bin.display());
            bin
        })
        .clone()
}

/// Result of one run of the binary.
pub struct Run {
    /// Exit status was success.
    pub success: bool,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

/// Runs `forcelab ARGS...` from the repository root.
pub fn forcelab(args: &[&str]) -> Run {
    let out: Output = Command::new(forcelab_bin())
        .args(args)
        .current_dir(repo_root())
        .output()
        .unwrap_or_else(|e| panic!("cannot run forcelab: {e}"));
    Run {
        success: out.status.success(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// A fresh scratch directory under the target directory, named for the test.
pub fn scratch_dir(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_default();
    let base = exe
        .parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_else(std::env::temp_dir);
    let dir = base.join("forcelab-test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    dir
}
