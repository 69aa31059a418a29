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

/// Newest modification time of the files the binary is built from.
fn newest_source() -> std::time::SystemTime {
    fn walk(dir: &Path, newest: &mut std::time::SystemTime) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, newest);
            } else if let Ok(t) = e.metadata().and_then(|m| m.modified()) {
                *newest = (*newest).max(t);
            }
        }
    }
    let root = repo_root();
    let mut newest = std::time::SystemTime::UNIX_EPOCH;
    for d in ["app", "sim-core/src", "assets"] {
        walk(&root.join(d), &mut newest);
    }
    for f in ["Cargo.toml", "Cargo.lock", "sim-core/Cargo.toml"] {
        if let Ok(t) = std::fs::metadata(root.join(f)).and_then(|m| m.modified()) {
            newest = newest.max(t);
        }
    }
    newest
}

/// The `forcelab` binary of this build. `cargo test --workspace` builds it (the app package's
/// own integration tests make cargo produce it); when it is older than its sources (e.g. after
/// `cargo test -p forcelab-tests` alone) it is rebuilt, once per test process. A fresh binary is
/// not rebuilt: a plain `cargo build` resolves dependency features without the tests'
/// dev-dependencies and would rebuild part of the Rerun tree for nothing.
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
            let bin = profile_dir.join(format!("forcelab{}", std::env::consts::EXE_SUFFIX));
            let fresh = std::fs::metadata(&bin)
                .and_then(|m| m.modified())
                .is_ok_and(|t| t >= newest_source());
            if fresh {
                return bin;
            }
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
