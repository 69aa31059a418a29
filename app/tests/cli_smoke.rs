//! Smoke tests of the binary from its own package. Their presence also makes
//! `cargo test --workspace` build `target/<profile>/forcelab`, which the workspace-level tests in
//! `tests/` run.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

#[test]
fn version_and_help_name_the_subcommands() {
    let bin = env!("CARGO_BIN_EXE_forcelab");
    let out = Command::new(bin).arg("--version").output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("forcelab "));
    let help = Command::new(bin).arg("--help").output().unwrap();
    assert!(String::from_utf8_lossy(&help.stdout).contains("model"));
}

#[test]
fn unknown_subcommand_fails_with_usage() {
    let out = Command::new(env!("CARGO_BIN_EXE_forcelab"))
        .arg("frobnicate")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unrecognized subcommand"));
}
