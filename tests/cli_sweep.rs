//! End-to-end tests of `forcelab sweep`, its shards and merge, and `forcelab figures`.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::{forcelab, scratch_dir};

const SCENARIO: &str = "assets/scenarios/sweep-flat-wall.toml";

/// The CSV without the wall_s column (the only one that depends on the machine's load).
pub fn without_timing(text: &str) -> Vec<String> {
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "wall_s").unwrap();
    text.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != col)
                .map(|(_, v)| v)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

#[test]
fn sweep_is_deterministic_whatever_the_threads_and_shards() {
    let dir = scratch_dir("sweep-determinism");
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let grid = [
        "--grid",
        "controller.gamma=0:0.6:0.2",
        "--grid",
        "environment.stiffness=20000:60000:20000",
    ];
    let one = forcelab(
        &[
            &["sweep", SCENARIO],
            &grid[..],
            &["--out", &path("one.csv"), "--jobs", "1"],
        ]
        .concat(),
    );
    assert!(one.success, "{}", one.stderr);
    assert!(one.stdout.contains("12 runs"), "{}", one.stdout);
    // One thread: the runs' own wall times fill most of the sweep's, never more than all of it.
    let efficiency: f64 = one
        .stdout
        .split("parallel efficiency ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no parallel efficiency in {}", one.stdout));
    assert!(efficiency > 20.0 && efficiency <= 101.0, "{}", one.stdout);
    let two = forcelab(
        &[
            &["sweep", SCENARIO],
            &grid[..],
            &["--out", &path("two.csv"), "--jobs", "2"],
        ]
        .concat(),
    );
    assert!(two.success, "{}", two.stderr);
    let a = std::fs::read_to_string(path("one.csv")).unwrap();
    let b = std::fs::read_to_string(path("two.csv")).unwrap();
    assert_eq!(without_timing(&a), without_timing(&b));
    assert_eq!(a.lines().count(), 13);
    assert!(a.lines().nth(1).unwrap().starts_with("0,0,20000,"), "{a}");
    for (i, name) in ["s1.csv", "s2.csv", "s3.csv"].iter().enumerate() {
        let shard = format!("{}/3", i + 1);
        let r = forcelab(
            &[
                &["sweep", SCENARIO],
                &grid[..],
                &["--out", &path(name), "--shard", &shard],
            ]
            .concat(),
        );
        assert!(r.success, "{}", r.stderr);
        assert!(
            r.stdout.contains(&format!("4 runs (shard {shard} of 12)")),
            "{}",
            r.stdout
        );
    }
    let merged = forcelab(&[
        "sweep",
        "merge",
        &path("merged.csv"),
        &path("s3.csv"),
        &path("s1.csv"),
        &path("s2.csv"),
    ]);
    assert!(merged.success, "{}", merged.stderr);
    assert_eq!(
        without_timing(&std::fs::read_to_string(path("merged.csv")).unwrap()),
        without_timing(&a)
    );
    let missing = forcelab(&["sweep", "merge", &path("bad.csv"), &path("s1.csv"), &path("s3.csv")]);
    assert!(
        !missing.success
            && missing
                .stderr
                .contains("4 of the grid's 12 points are missing from the shards (points 1, 4, 7, 10)"),
        "{}",
        missing.stderr
    );
    let twice = forcelab(&[
        "sweep",
        "merge",
        &path("bad.csv"),
        &path("s1.csv"),
        &path("s1.csv"),
        &path("s2.csv"),
        &path("s3.csv"),
    ]);
    assert!(
        !twice.success && twice.stderr.contains("grid point 0 appears twice"),
        "{}",
        twice.stderr
    );
}

#[test]
fn sweep_rows_mark_divergence_and_the_map_is_drawn() {
    let dir = scratch_dir("sweep-diverged");
    let out = dir.join("r.csv");
    let map = dir.join("map.png");
    let r = forcelab(&[
        "sweep",
        SCENARIO,
        "--grid",
        "controller.gamma=0.2:20.2:20",
        "--grid",
        "environment.stiffness=40000:40000:1",
        "--grid",
        "simulation.runaway_force_n=100:100:1",
        "--out",
        out.to_str().unwrap(),
        "--plot",
        map.to_str().unwrap(),
    ]);
    assert!(r.success, "{}", r.stderr);
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), 2);
    assert!(rows[0].contains(",stable,"), "{}", rows[0]);
    assert!(
        rows[1].contains(",diverged,") && rows[1].contains("runaway contact force"),
        "{}",
        rows[1]
    );
    let png = std::fs::read(&map).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.len() > 10_000);
}

/// The fourth status: gamma 0.5 at 60 kN/m keeps contact (no loss, no separation) but its
/// force oscillates without ringing down once the path stops (0.73 N RMS over the last 0.25 s,
/// 0.70 N the 0.25 s before; gamma 0.3 rings down to 0.0004 N): `oscillating`, with the
/// oscillation in its own column and the message, a magenta ring on the heat map and its
/// legend, and the count in the summary. Before this status both were `stable`.
#[test]
fn an_oscillation_that_does_not_ring_down_has_its_own_status() {
    let dir = scratch_dir("sweep-oscillating");
    let (out, map) = (dir.join("r.csv"), dir.join("map.png"));
    let r = forcelab(&[
        "sweep",
        SCENARIO,
        "--grid",
        "controller.gamma=0.3:0.5:0.2",
        "--grid",
        "environment.stiffness=60000:61000:1000",
        "--out",
        out.to_str().unwrap(),
        "--plot",
        map.to_str().unwrap(),
    ]);
    assert!(r.success, "{}", r.stderr);
    assert!(r.stdout.contains("stable 2, oscillating 2, bouncing 0"), "{}", r.stdout);
    let mut reader = csv::Reader::from_path(&out).unwrap();
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for row in reader.records() {
        let row = row.unwrap();
        let gamma: f64 = row[col("controller.gamma")].parse().unwrap();
        let oscillation: f64 = row[col("standing_oscillation_n")].parse().unwrap();
        assert_eq!(&row[col("contact_losses")], "0");
        assert_eq!(&row[col("separations")], "0");
        if gamma > 0.4 {
            assert_eq!(&row[col("status")], "oscillating", "{row:?}");
            assert!(oscillation > 0.5, "{row:?}");
            assert!(row[col("message")].contains("it does not ring down"), "{row:?}");
        } else {
            assert_eq!(&row[col("status")], "stable", "{row:?}");
            assert!(oscillation < 0.01, "{row:?}");
        }
    }
    // The ring's magenta, in the cells and in the legend.
    let png = image::open(&map).unwrap().to_rgb8();
    let magenta = png.pixels().filter(|p| p.0 == [230, 0, 230]).count();
    assert!(magenta > 50, "{magenta} magenta pixels");
    // And `forcelab run` says so in a line.
    let run = forcelab(&[
        "run",
        SCENARIO,
        "--set",
        "controller.gamma=0.5",
        "--set",
        "environment.stiffness=60000",
    ]);
    assert!(
        run.stdout
            .contains("does NOT ring down: a limit cycle or a growing oscillation"),
        "{}",
        run.stdout
    );
}

/// The same parameter change by `sweep --grid` and by `run --set` gives the same run: every
/// metric of the sweep's row equals the run's, printed the same way.
#[test]
fn a_sweep_point_equals_run_set_with_the_same_values() {
    let dir = scratch_dir("sweep-vs-run");
    let out = dir.join("r.csv");
    let sweep = forcelab(&[
        "sweep",
        SCENARIO,
        "--grid",
        "controller.gamma=0.25:0.25:1",
        "--grid",
        "environment.stiffness=55000:55000:1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(sweep.success, "{}", sweep.stderr);
    let text = std::fs::read_to_string(&out).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    let run = forcelab(&[
        "run",
        SCENARIO,
        "--json",
        "--set",
        "controller.gamma=0.25",
        "--set",
        "environment.stiffness=55000",
    ]);
    assert!(run.success, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    let m = &v["metrics"];
    let mut compared = 0;
    for (column, field) in [
        ("first_contact_time_s", "first_contact_time_s"),
        ("impact_peak_n", "impact_peak_n"),
        ("overshoot_percent", "overshoot_percent"),
        ("settling_time_s", "settling_time_s"),
        ("steady_state_error_n", "steady_state_error_n"),
        ("rms_error_moving_n", "rms_error_moving_n"),
        ("max_abs_error_moving_n", "max_abs_error_moving_n"),
    ] {
        let cell = row[header.iter().position(|h| *h == column).unwrap()];
        match m[field].as_f64() {
            Some(x) => {
                // serde_json's default float parser may land one ulp away from the printed
                // shortest decimal; Rust's parse of the CSV cell is exact.
                let y = cell.parse::<f64>().unwrap();
                assert!((x - y).abs() <= f64::EPSILON * x.abs(), "{column}: run {x}, sweep {y}");
                compared += 1;
            }
            None => assert_eq!(cell, "", "{column}"),
        }
    }
    assert!(compared >= 5, "{compared} metrics compared");
}

#[test]
fn sweep_input_errors_come_before_any_work() {
    let dir = scratch_dir("sweep-errors");
    let out = dir.join("r.csv");
    let o = out.to_str().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &["sweep", SCENARIO, "--grid", "controller.gama=0:1:0.1", "--out", o],
            "parameter controller.gama",
        ),
        (
            &["sweep", SCENARIO, "--grid", "controller.gamma=1:0:0.1", "--out", o],
            "the range is reversed",
        ),
        (
            &["sweep", SCENARIO, "--grid", "controller.gamma=0:1:0", "--out", o],
            "STEP must be positive",
        ),
        (
            &["sweep", SCENARIO, "--grid", "controller.gamma=", "--out", o],
            "expected START:STOP:STEP",
        ),
        (
            &[
                "sweep",
                SCENARIO,
                "--grid",
                "controller.gamma=0:1:0.5",
                "--out",
                "/no/such/dir/r.csv",
            ],
            "cannot create /no/such/dir/r.csv",
        ),
        (
            &[
                "sweep",
                SCENARIO,
                "--grid",
                "controller.gamma=0:1:0.5",
                "--out",
                o,
                "--shard",
                "4/3",
            ],
            "expected I/N with 1 <= I <= N",
        ),
    ];
    for (args, expect) in cases {
        let r = forcelab(args);
        assert!(!r.success, "{args:?} should fail");
        assert!(r.stderr.contains(expect), "{args:?}: {}", r.stderr);
        assert!(!r.stdout.contains("runs ("), "{args:?} ran work before failing");
    }
}

#[test]
fn figures_writes_every_figure_and_the_report() {
    let dir = scratch_dir("figures");
    let r = forcelab(&["figures", "--out", dir.to_str().unwrap()]);
    assert!(r.success, "{}", r.stderr);
    let names = (2..=8)
        .map(|k| format!("fig{k}"))
        .chain(["fig8-limit-cycle".to_string()]);
    for name in names {
        let png = std::fs::read(dir.join(format!("{name}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG") && png.len() > 10_000, "{name}");
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("| [fig3](fig3.png) | `paper-crack-integral` |")
            && report.contains("~60 % overshoot")
            && report.contains("| `puma-curved-sheet` | ")
            && report.contains("## Section 5 against the paper"),
        "{report}"
    );
}

#[test]
fn run_plot_writes_a_png_and_bad_paths_fail_first() {
    let dir = scratch_dir("run-plot");
    let png = dir.join("run.png");
    let r = forcelab(&["run", "builtin:sweep-flat-wall", "--plot", png.to_str().unwrap()]);
    assert!(r.success, "{}", r.stderr);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let bad = forcelab(&["run", "builtin:sweep-flat-wall", "--csv", "/no/such/dir/t.csv"]);
    assert!(
        !bad.success && bad.stderr.contains("cannot create /no/such/dir/t.csv") && !bad.stdout.contains("simulated"),
        "{}",
        bad.stderr
    );
}
