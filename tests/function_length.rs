//! No function outside tests is longer than [`LIMIT`] lines (the lengths are read by
//! `forcelab_tests::fn_length`, which skips strings, comments and test modules). There is no
//! list of exceptions: the last 37 long functions were split along their phases.

// Test code: a failed unwrap is a test failure with its location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::fn_length::function_lengths;
use forcelab_tests::repo_root;

/// The most lines a function may span (its `fn` line to its closing brace).
const LIMIT: usize = 80;

/// The folders whose code is checked.
const SOURCES: &[&str] = &[
    "forcelab-model/src",
    "forcelab-control/src",
    "sim-core/src",
    "forcelab-render/src",
    "forcelab-tune/src",
    "forcelab-capi/src",
    "forcelab-py/src",
    "app/src",
    "tests/src",
];

#[test]
fn no_function_outside_tests_is_longer_than_the_limit() {
    let all = function_lengths(&repo_root(), SOURCES);
    assert!(all.len() > 500, "read only {} functions", all.len());
    let problems: Vec<String> = all
        .iter()
        .filter(|f| f.lines > LIMIT)
        .map(|f| {
            format!(
                "{}:{} {} is {} lines, over the limit of {LIMIT}: split it",
                f.file, f.line, f.name, f.lines
            )
        })
        .collect();
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
