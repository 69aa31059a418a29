//! The structure's rules, checked on the repository (ARCHITECTURE.md draws them): crates depend
//! downwards only, the headless crates on no GPU, window, UI or Rerun crate, each crate's
//! top-level modules use only lower tiers, and no two files of any crate use each other round
//! a loop. The checker is `forcelab_tests::tiers`; the last tests plant an upward use in a copy
//! of sim-core's source and see it refused.

// Test code: a failed unwrap is a test failure with its location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use forcelab_tests::repo_root;
use forcelab_tests::tiers::{check_tiers, file_loops, locked_closure, normal_dependencies, read_crate};

/// The workspace's crates, bottom tier first: (package, folder).
const CRATE_TIERS: &[&[(&str, &str)]] = &[
    &[("forcelab-model", "forcelab-model")],
    &[("forcelab-control", "forcelab-control")],
    &[("sim-core", "sim-core")],
    &[
        ("forcelab-render", "forcelab-render"),
        ("forcelab-tune", "forcelab-tune"),
        ("forcelab-capi", "forcelab-capi"),
    ],
    // The binary and the Python package: each uses the analyses of the tier under it.
    &[("forcelab", "app"), ("forcelab-py", "forcelab-py")],
    &[("forcelab-tests", "tests")],
];

/// Top-level modules of each crate by tier, bottom first.
const MODULE_TIERS: &[(&str, &[&[&str]])] = &[
    (
        "forcelab-model",
        &[
            &["error", "rng", "spatial", "linalg", "trig", "mesh_file", "puma560"],
            &["description"],
            &["urdf"],
            &["model"],
            &["dynamics"],
            &["robots"],
        ],
    ),
    (
        "forcelab-control",
        &[
            &["reference", "outer", "task_space", "surface_path", "inner"],
            &["realtime", "params"],
            // What the outer loop tracks at a step (the gains from `params`).
            &["targets"],
        ],
    ),
    (
        "sim-core",
        &[
            // forcelab-model's modules, re-exported.
            &[
                "error",
                "rng",
                "spatial",
                "linalg",
                "trig",
                "mesh_file",
                "puma560",
                "description",
                "urdf",
                "model",
                "dynamics",
                "robots",
            ],
            // The one table of tunable fields, below everything that checks a field.
            &["fields", "trace", "workpieces", "measured"],
            &["contact", "metrics", "plant"],
            // forcelab-control, with the surface path's projection onto the part.
            &["control"],
            &["ik", "stability"],
            // Scenario data and its validation.
            &["scenario"],
            &["sim"],
            // The analyses over runs: the name table, renderer snapshots, the generator.
            &["tuning", "scene"],
            // The fit to a measured log: a log, a model, no run.
            &["generate", "deploy", "sweep", "fit"],
            // A log beside a run: the fit's kinematics.
            &["compare"],
        ],
    ),
    (
        "forcelab",
        &[
            &["args", "export", "scenarios", "tip_path"],
            &["plot", "record"],
            &["plot_part", "plot_map", "gui"],
            &["cli"],
        ],
    ),
];

/// Crates that sim-core and the crates under it must never pull in, directly or not.
const NOT_IN_THE_CORE: &[&str] = &[
    "wgpu",
    "winit",
    "egui",
    "eframe",
    "egui-wgpu",
    "egui-winit",
    "rerun",
    "re_sdk",
    "naga",
    "plotters",
];

/// The renderer and the tuner are shared by the CLI and the GUI: neither pulls in a window, UI
/// or Rerun crate (the renderer draws offscreen with wgpu alone).
const NOT_IN_THE_SHARED_CRATES: &[&str] = &["winit", "egui", "eframe", "egui-wgpu", "egui-winit", "rerun", "re_sdk"];

fn crate_folder(package: &str) -> &'static str {
    CRATE_TIERS
        .iter()
        .flat_map(|t| t.iter())
        .find(|(p, _)| *p == package)
        .map(|(_, f)| *f)
        .unwrap_or_else(|| panic!("{package} is not in CRATE_TIERS"))
}

#[test]
fn crates_depend_downwards_only() {
    let root = repo_root();
    let tier_of = |p: &str| CRATE_TIERS.iter().position(|t| t.iter().any(|(n, _)| *n == p));
    let mut problems = Vec::new();
    for (tier, crates) in CRATE_TIERS.iter().enumerate() {
        for (package, folder) in crates.iter() {
            let manifest = std::fs::read_to_string(root.join(folder).join("Cargo.toml")).unwrap();
            for dep in normal_dependencies(&manifest) {
                if let Some(t) = tier_of(&dep)
                    && t >= tier
                {
                    problems.push(format!("{package} (tier {tier}) depends on {dep} (tier {t})"));
                }
            }
        }
    }
    // Every workspace member is placed.
    let workspace = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    // The `members = [ ... ]` array, over however many lines it takes.
    let start = workspace.find("\nmembers").expect("the workspace lists its members");
    let members = &workspace[start..];
    let members = &members[..members.find(']').expect("the members array closes")];
    let listed: Vec<&str> = members.split('"').skip(1).step_by(2).collect();
    assert!(listed.len() >= 9, "read the members {listed:?}");
    for m in listed {
        assert!(
            CRATE_TIERS.iter().flat_map(|t| t.iter()).any(|(_, f)| *f == m),
            "workspace member {m} is not placed in CRATE_TIERS"
        );
    }
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn the_headless_crates_pull_in_no_gpu_window_ui_or_rerun_crate() {
    let lock = std::fs::read_to_string(repo_root().join("Cargo.lock")).unwrap();
    for core in ["forcelab-model", "forcelab-control", "sim-core"] {
        let closure = locked_closure(&lock, core);
        assert!(
            closure.len() > 3,
            "{core}: its dependencies were not found in Cargo.lock"
        );
        let bad: Vec<&&str> = NOT_IN_THE_CORE.iter().filter(|c| closure.contains(**c)).collect();
        assert!(bad.is_empty(), "{core} depends on {bad:?}");
    }
    for shared in ["forcelab-render", "forcelab-tune"] {
        let closure = locked_closure(&lock, shared);
        let bad: Vec<&&str> = NOT_IN_THE_SHARED_CRATES
            .iter()
            .filter(|c| closure.contains(**c))
            .collect();
        assert!(bad.is_empty(), "{shared} depends on {bad:?}");
    }
    // The check sees such a crate where there is one.
    assert!(locked_closure(&lock, "forcelab").contains("wgpu"));
    assert!(locked_closure(&lock, "forcelab-render").contains("wgpu"));
}

fn src(package: &str) -> PathBuf {
    repo_root().join(crate_folder(package)).join("src")
}

#[test]
fn modules_use_lower_tiers_only() {
    for (package, tiers) in MODULE_TIERS {
        let files = read_crate(&src(package)).unwrap();
        assert!(files.len() > 3, "{package}: no source files read");
        let (violations, unplaced) = check_tiers(&files, tiers);
        let text: Vec<String> = violations.iter().map(ToString::to_string).collect();
        assert!(text.is_empty(), "{package}:\n{}", text.join("\n"));
        assert!(
            unplaced.is_empty(),
            "{package}: modules not in the tier table: {unplaced:?}"
        );
    }
}

#[test]
fn no_files_of_a_crate_use_each_other_round_a_loop() {
    for crates in CRATE_TIERS {
        for (package, _) in crates.iter() {
            let files = read_crate(&src(package)).unwrap();
            let loops = file_loops(&files);
            assert!(loops.is_empty(), "{package}: files that use each other: {loops:#?}");
        }
    }
}

/// A copy of sim-core's source in a scratch folder.
fn copy_of_sim_core(name: &str) -> PathBuf {
    fn copy(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let p = e.unwrap().path();
            let target = to.join(p.file_name().unwrap());
            if p.is_dir() {
                copy(&p, &target);
            } else {
                std::fs::copy(&p, &target).unwrap();
            }
        }
    }
    let dir = forcelab_tests::scratch_dir(name);
    copy(&src("sim-core"), &dir);
    dir
}

#[test]
fn a_planted_upward_use_is_refused() {
    let dir = copy_of_sim_core("tiers-planted");
    let contact = dir.join("contact/mod.rs");
    let mut text = std::fs::read_to_string(&contact).unwrap();
    text.push_str("\n/// Planted.\npub fn planted(s: &crate::sim::Simulation) -> f64 {\n    s.time_s()\n}\n");
    std::fs::write(&contact, text).unwrap();
    let files = read_crate(&dir).unwrap();
    let tiers = MODULE_TIERS.iter().find(|(p, _)| *p == "sim-core").unwrap().1;
    let (violations, _) = check_tiers(&files, tiers);
    assert_eq!(violations.len(), 1, "{violations:#?}");
    let v = &violations[0];
    assert_eq!((v.from.0.as_str(), v.to.0.as_str()), ("contact", "sim"));
    assert_eq!(v.file, Path::new("contact/mod.rs"));
    assert!(
        v.to_string()
            .contains("contact/mod.rs: `contact` (tier 2) uses `sim` (tier 6)"),
        "{v}"
    );
}

#[test]
fn a_planted_loop_between_sibling_files_is_found() {
    let dir = copy_of_sim_core("tiers-loop");
    // sim/data.rs and sim/step.rs name each other directly (not through sim/mod.rs).
    let data = dir.join("sim/data.rs");
    let mut text = std::fs::read_to_string(&data).unwrap();
    text.push_str("\nuse super::step::step as _planted;\n");
    std::fs::write(&data, text).unwrap();
    let step = dir.join("sim/step.rs");
    let mut text = std::fs::read_to_string(&step).unwrap();
    text.push_str("\nuse super::data::SimData as _Planted;\n");
    std::fs::write(&step, text).unwrap();
    let loops = file_loops(&read_crate(&dir).unwrap());
    assert_eq!(
        loops,
        vec![vec![PathBuf::from("sim/data.rs"), PathBuf::from("sim/step.rs")]],
        "{loops:#?}"
    );
    // Test code does not count: the same use inside a test module is no loop.
    let mut text = std::fs::read_to_string(&data).unwrap();
    text = text.replace(
        "use super::step::step as _planted;",
        "#[cfg(test)]\nmod planted {\n    use super::super::step::step;\n}\n",
    );
    std::fs::write(&data, text).unwrap();
    assert!(file_loops(&read_crate(&dir).unwrap()).is_empty());
}
