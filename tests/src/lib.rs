//! Helpers for ForceLab's workspace-level integration tests: find and run the `forcelab`
//! binary, locate the repository's assets, make scratch directories.

// Test-support code: a failed unwrap here is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub mod fn_length;
pub mod slurm_cluster;
pub mod tiers;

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
    for d in [
        "app",
        "sim-core/src",
        "forcelab-model/src",
        "forcelab-control/src",
        "assets",
        "shaders",
    ] {
        walk(&root.join(d), &mut newest);
    }
    for f in [
        "Cargo.toml",
        "Cargo.lock",
        "sim-core/Cargo.toml",
        "forcelab-model/Cargo.toml",
        "forcelab-control/Cargo.toml",
        "forcelab-render/Cargo.toml",
        "forcelab-tune/Cargo.toml",
    ] {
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
            // A test executable lives in target/<profile>/deps/, a program of this package (the
            // Slurm throughput measurement) in target/<profile>/ beside the binary.
            let exe = std::env::current_exe().unwrap_or_default();
            let exe_dir = exe.parent().unwrap_or(Path::new(""));
            let profile_dir = if exe_dir.file_name().is_some_and(|n| n == "deps") {
                exe_dir.parent().unwrap_or(exe_dir)
            } else {
                exe_dir
            }
            .to_path_buf();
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

/// Snapshot tolerances, in ONE place for every image test (renderer and GUI): a pixel fails
/// when any channel differs by more than this (0..255) ...
pub const SNAPSHOT_CHANNEL_THRESHOLD: u8 = 40;
/// ... and an image fails when more than this fraction of its pixels fail. Software
/// rasterisers (lavapipe, llvmpipe) differ from each other in edge coverage and in MSAA
/// resolve, hence a few percent of edge pixels.
pub const SNAPSHOT_MAX_FAILING_FRACTION: f64 = 0.03;

/// How a comparison went.
#[derive(Debug)]
pub struct SnapshotDiff {
    /// Pixels over the channel threshold.
    pub failing: usize,
    /// All pixels.
    pub total: usize,
}

/// Counts the pixels of `actual` that differ from `expected` by more than the threshold (None
/// when the sizes differ).
pub fn compare_images(actual: &image::RgbaImage, expected: &image::RgbaImage) -> Option<SnapshotDiff> {
    if actual.dimensions() != expected.dimensions() {
        return None;
    }
    let failing = actual
        .pixels()
        .zip(expected.pixels())
        .filter(|(a, b)| {
            a.0.iter()
                .zip(b.0.iter())
                .any(|(x, y)| x.abs_diff(*y) > SNAPSHOT_CHANNEL_THRESHOLD)
        })
        .count();
    Some(SnapshotDiff {
        failing,
        total: actual.pixels().len(),
    })
}

/// Compares `actual` with `tests/snapshots/NAME.png` within the tolerances above; with
/// `UPDATE_SNAPSHOTS=1` it writes the file instead. On failure the actual image and a diff
/// mask are written to `target/snapshot-failures/` and the panic names them.
pub fn assert_snapshot(name: &str, actual: &image::RgbaImage) {
    let path = repo_root().join("tests/snapshots").join(format!("{name}.png"));
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some_and(|v| v != "0" && !v.is_empty()) {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).unwrap();
        }
        actual.save(&path).unwrap();
        eprintln!("updated snapshot {}", path.display());
        return;
    }
    let expected = image::open(&path)
        .unwrap_or_else(|e| {
            panic!(
                "snapshot {}: {e} (run with UPDATE_SNAPSHOTS=1 to create it)",
                path.display()
            )
        })
        .to_rgba8();
    let failures = repo_root().join("target/snapshot-failures");
    let diff = compare_images(actual, &expected);
    let ok = diff
        .as_ref()
        .is_some_and(|d| (d.failing as f64) <= SNAPSHOT_MAX_FAILING_FRACTION * d.total as f64);
    if !ok {
        std::fs::create_dir_all(&failures).unwrap();
        let actual_path = failures.join(format!("{name}.actual.png"));
        actual.save(&actual_path).unwrap();
        if actual.dimensions() == expected.dimensions() {
            let mask = image::RgbaImage::from_fn(actual.width(), actual.height(), |x, y| {
                let (a, b) = (actual.get_pixel(x, y), expected.get_pixel(x, y));
                let bad =
                    a.0.iter()
                        .zip(b.0.iter())
                        .any(|(p, q)| p.abs_diff(*q) > SNAPSHOT_CHANNEL_THRESHOLD);
                if bad {
                    image::Rgba([255, 0, 0, 255])
                } else {
                    image::Rgba([b[0] / 3, b[1] / 3, b[2] / 3, 255])
                }
            });
            mask.save(failures.join(format!("{name}.diff.png"))).unwrap();
        }
        panic!(
            "snapshot {name} differs from {}: {:?} (threshold {SNAPSHOT_CHANNEL_THRESHOLD}, at most {:.1} % failing); \
             actual image in {}; UPDATE_SNAPSHOTS=1 regenerates",
            path.display(),
            diff,
            100.0 * SNAPSHOT_MAX_FAILING_FRACTION,
            actual_path.display()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_comparison_counts_only_pixels_over_the_threshold() {
        let a = image::RgbaImage::from_pixel(10, 10, image::Rgba([100, 100, 100, 255]));
        let mut b = a.clone();
        b.put_pixel(0, 0, image::Rgba([100 + SNAPSHOT_CHANNEL_THRESHOLD, 100, 100, 255]));
        b.put_pixel(1, 0, image::Rgba([100, 100 + SNAPSHOT_CHANNEL_THRESHOLD + 1, 100, 255]));
        let d = compare_images(&a, &b).unwrap();
        assert_eq!((d.failing, d.total), (1, 100));
        assert!(compare_images(&a, &image::RgbaImage::new(5, 5)).is_none());
    }
}
