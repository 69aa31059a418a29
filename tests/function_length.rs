//! No function outside tests is longer than [`LIMIT`] lines, but for the ones listed in
//! [`STILL_LONG`] (today's, each at most its length today): the list only shrinks. A listed
//! function that has come under the limit must leave the list, and one that grows fails, so the
//! list stays the true state. The lengths are read by `forcelab_tests::fn_length`.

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

/// The functions over the limit today, (file, function, lines now): to be split.
const STILL_LONG: &[(&str, &str, usize)] = &[
    ("sim-core/src/scenario/overrides.rs", "with_overrides", 132),
    ("sim-core/src/contact/surface.rs", "placed", 130),
    ("app/src/gui/app.rs", "window_ui", 129),
    ("app/src/gui/plots.rs", "plot_ui", 129),
    ("sim-core/src/sim/model.rs", "new", 126),
    ("sim-core/src/generate/placement.rs", "find_placement", 124),
    ("app/src/cli/sweep_merge.rs", "merge", 120),
    ("forcelab-render/src/lib.rs", "render", 117),
    ("app/src/cli/tune_cmd.rs", "plot", 115),
    ("forcelab-render/src/draw_list.rs", "build", 115),
    ("sim-core/src/control/surface_path.rs", "build_surface_path", 114),
    ("tests/src/fn_length.rs", "code_only", 110),
    ("forcelab-py/src/analyses.rs", "tune", 104),
    ("app/src/gui/stability_panel.rs", "ui", 105),
    ("forcelab-tune/src/lib.rs", "evaluate", 102),
    ("forcelab-model/src/urdf/extensions.rs", "read_extensions", 100),
    ("app/src/gui/panels.rs", "ui", 100),
    ("sim-core/src/generate/draft.rs", "finish", 98),
    ("forcelab-tune/src/search.rs", "run", 96),
    ("sim-core/src/generate/mod.rs", "new_scenario", 95),
    ("app/src/gui/tune_panel.rs", "ui", 91),
    ("app/src/record/content.rs", "log_static_scene", 89),
    ("forcelab-model/src/model.rs", "from_description", 89),
    ("sim-core/src/generate/draft.rs", "write_header_and_robot", 89),
    ("app/src/gui/mod.rs", "run", 88),
    ("sim-core/src/generate/workpiece.rs", "apply", 88),
    ("sim-core/src/stability/linearise.rs", "linearise", 87),
    ("app/src/cli/tune_cmd.rs", "write_scenario", 85),
    ("sim-core/src/metrics.rs", "compute", 85),
    ("app/src/cli/figures_cmd.rs", "run", 84),
    ("tests/src/tiers.rs", "file_loops", 83),
    ("app/src/plot.rs", "heat_map", 82),
    // Found when the reader stopped taking the `;` of an array type in a signature for the end
    // of a body-less declaration (these were never counted before).
    ("forcelab-model/src/urdf/mod.rs", "read_visual", 93),
    ("sim-core/src/contact/workpiece_repair.rs", "repair", 91),
    ("sim-core/src/contact/crack.rs", "new", 83),
];

#[test]
fn no_function_outside_tests_is_longer_than_the_limit_but_the_listed_ones() {
    let all = function_lengths(&repo_root(), SOURCES);
    assert!(all.len() > 500, "read only {} functions", all.len());
    let mut problems = Vec::new();
    for f in all.iter().filter(|f| f.lines > LIMIT) {
        match STILL_LONG
            .iter()
            .find(|(file, name, _)| *file == f.file && *name == f.name)
        {
            Some((_, _, allowed)) if f.lines <= *allowed => {}
            Some((_, _, allowed)) => problems.push(format!(
                "{}:{} {} grew to {} lines (listed at {allowed}; the limit is {LIMIT}): split it",
                f.file, f.line, f.name, f.lines
            )),
            None => problems.push(format!(
                "{}:{} {} is {} lines, over the limit of {LIMIT}: split it",
                f.file, f.line, f.name, f.lines
            )),
        }
    }
    for (file, name, _) in STILL_LONG {
        let now = all
            .iter()
            .filter(|f| f.file == *file && f.name == *name)
            .map(|f| f.lines)
            .max();
        match now {
            Some(n) if n > LIMIT => {}
            Some(n) => problems.push(format!("{file} {name} is {n} lines now: remove it from STILL_LONG")),
            None => problems.push(format!("{file} {name} is gone: remove it from STILL_LONG")),
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
