//! `forcelab tune` end to end on the paper's crack: the search against a dense grid of the same
//! box, the margin on every reported point, an impossible requirement, determinism, Ctrl-C,
//! and the tuned scenario reproducing the reported objective. docs/tuning.md has the numbers.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Command, Stdio};

use forcelab_tests::{forcelab_bin, scratch_dir};

const BOX: [&str; 6] = [
    "--vary",
    "controller.gains.force.b=200:800",
    "--vary",
    "controller.gamma=0.05:0.6",
    "--vary",
    "controller.alpha=0.5:4",
];

fn tune(dir: &std::path::Path, extra: &[&str]) -> std::process::Output {
    Command::new(forcelab_bin())
        .current_dir(dir)
        .args(["tune", "builtin:paper-crack-integral"])
        .args(BOX)
        .args(["--margin", "0.9"])
        .args(extra)
        .output()
        .unwrap()
}

fn best_objective(stdout: &str) -> f64 {
    let line = stdout.lines().find(|l| l.starts_with("best:")).expect("a best line");
    let after = line.split("objective ").nth(1).unwrap();
    after.split_whitespace().next().unwrap().parse().unwrap()
}

/// Nelder-Mead with 100 points reaches the best of a 1000-point grid over the same box within
/// 2 %; every acceptable point of both is within the margin by the bisected bound; the tuned
/// file reproduces the objective.
#[test]
fn the_search_matches_a_dense_grid_with_a_tenth_of_its_runs() {
    let dir = scratch_dir("tune-grid");
    let grid = tune(&dir, &["--method", "grid10", "--out", "grid.toml", "--csv", "grid.csv"]);
    let grid_text = String::from_utf8_lossy(&grid.stdout);
    assert!(
        grid.status.success(),
        "{grid_text}{}",
        String::from_utf8_lossy(&grid.stderr)
    );
    let nm = tune(
        &dir,
        &[
            "--method",
            "nelder-mead",
            "--max-points",
            "100",
            "--out",
            "nm.toml",
            "--csv",
            "nm.csv",
            "--plot",
            "nm.png",
        ],
    );
    let nm_text = String::from_utf8_lossy(&nm.stdout);
    assert!(nm.status.success(), "{nm_text}{}", String::from_utf8_lossy(&nm.stderr));
    let (g, n) = (best_objective(&grid_text), best_objective(&nm_text));
    println!("grid (1000 points): {g:.4} N; nelder-mead (100 points): {n:.4} N\n{nm_text}");
    assert!(n <= 1.02 * g, "{n} vs the grid's {g}");
    assert!(nm_text.contains("lower than the scenario's own values"), "{nm_text}");
    // The reported margins (bisected bounds) are within 90 %.
    let margins = nm_text.lines().find(|l| l.starts_with("best:")).unwrap();
    let pct: Vec<f64> = ["gamma at ", "alpha at "]
        .iter()
        .filter_map(|k| margins.split(k).nth(1)?.split(' ').next()?.parse().ok())
        .collect();
    assert_eq!(pct.len(), 2, "{margins}");
    assert!(pct.iter().all(|p| *p <= 90.0), "{margins}");
    // Acceptable rows of the CSV: all within the margin.
    let csv = std::fs::read_to_string(dir.join("nm.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(rows.len() <= 100);
    for r in rows {
        let f: Vec<&str> = r.split(',').collect();
        if f[8] == "1" {
            assert_eq!(f[5], "1", "a feasible row outside the margin: {r}");
        }
    }
    // The tuned scenario runs to the reported objective.
    let run = Command::new(forcelab_bin())
        .current_dir(&dir)
        .args(["run", "nm.toml", "--json"])
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let rms = json["metrics"]["rms_error_moving_n"].as_f64().unwrap();
    assert!((rms - n).abs() < 1e-4, "{rms} vs {n}");
    let head = std::fs::read_to_string(dir.join("nm.toml")).unwrap();
    assert!(head.starts_with("# Tuned by `forcelab tune`") && head.contains("# Margin: gamma and alpha at most 90 %"));
}

#[test]
fn a_requirement_no_point_meets_is_reported_as_such() {
    let dir = scratch_dir("tune-impossible");
    let out = tune(
        &dir,
        &["--require", "rms<=0.01", "--max-points", "12", "--out", "t.toml"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("no point of the") && err.contains("meets the requirements"),
        "{err}"
    );
    assert!(!dir.join("t.toml").exists(), "no tuned file for a failed search");
}

#[test]
fn a_seed_gives_the_same_search_on_any_thread_count() {
    let dir = scratch_dir("tune-seed");
    let a = tune(
        &dir,
        &[
            "--method",
            "swarm",
            "--max-points",
            "18",
            "--seed",
            "7",
            "--jobs",
            "1",
            "--csv",
            "a.csv",
            "--out",
            "a.toml",
        ],
    );
    let b = tune(
        &dir,
        &[
            "--method",
            "swarm",
            "--max-points",
            "18",
            "--seed",
            "7",
            "--jobs",
            "2",
            "--csv",
            "b.csv",
            "--out",
            "b.toml",
        ],
    );
    let c = tune(
        &dir,
        &[
            "--method",
            "swarm",
            "--max-points",
            "18",
            "--seed",
            "8",
            "--csv",
            "c.csv",
            "--out",
            "c.toml",
        ],
    );
    for o in [&a, &b, &c] {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    assert_eq!(read("a.csv"), read("b.csv"));
    assert_ne!(read("a.csv"), read("c.csv"), "another seed searches elsewhere");
}

#[test]
fn ctrl_c_stops_the_search_and_keeps_the_best_so_far() {
    let dir = scratch_dir("tune-ctrlc");
    let mut child = Command::new(forcelab_bin())
        .current_dir(&dir)
        .args(["tune", "builtin:paper-crack-integral"])
        .args(BOX)
        .args(["--max-points", "100000", "--out", "t.toml", "--csv", "t.csv"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Progress lines go to stderr; wait for the third, then interrupt.
    let stderr = child.stderr.take().unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(stderr));
    let mut seen = 0;
    while seen < 3 {
        let line = lines.next().expect("progress").unwrap();
        if line.starts_with("tune:") {
            seen += 1;
        }
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("stopped by Ctrl-C: the best so far"), "{text}");
    assert!(
        std::fs::read_to_string(dir.join("t.toml"))
            .unwrap()
            .contains("# Tuned by")
    );
}

/// Robust tuning over k_e 20-200 kN/m and a 5-15 kg payload: the tuned gains are within the
/// 90 % margin at every sample, where the paper's gains are not.
#[test]
fn robust_tuning_finds_gains_stable_at_every_sample() {
    let dir = scratch_dir("tune-robust");
    let out = Command::new(forcelab_bin())
        .current_dir(&dir)
        .args(["tune", "builtin:paper-crack-integral"])
        .args([
            "--vary",
            "controller.gains.force.b=200:800",
            "--vary",
            "controller.gamma=0.02:0.6:log",
            "--vary",
            "controller.alpha=0.2:4:log",
        ])
        .args([
            "--robust",
            "environment.stiffness=20000:200000",
            "--robust",
            "plant.payload.mass_kg=5:15",
        ])
        .args([
            "--robust-samples",
            "6",
            "--margin",
            "0.9",
            "--stiffness-range",
            "20000:200000",
        ])
        .args(["--method", "nelder-mead", "--max-points", "60", "--out", "robust.toml"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    println!("{text}");
    let table: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("| environment.stiffness="))
        .collect();
    assert_eq!(table.len(), 6, "{text}");
    for row in &table {
        let tuned = row.rsplit('|').nth(1).unwrap();
        assert!(!tuned.contains("UNSTABLE"), "{row}");
    }
    assert!(
        table.iter().any(|r| r.split('|').nth(2).unwrap().contains("UNSTABLE")),
        "the paper's gains fail somewhere"
    );
}

/// The objective of the scenario's own values, from the first line.
fn own_objective(stdout: &str) -> f64 {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("scenario's own values:"))
        .expect("an own-values line");
    let after = line.split("objective ").nth(1).expect("acceptable own values");
    after.split_whitespace().next().unwrap().parse().unwrap()
}

/// The search starts from the scenario's own values (the first row of its CSV) and never hands
/// back worse than them when they are acceptable; the default search (Nelder-Mead) ends on its
/// convergence test, which it names, not on its budget. Three scenarios, the defaults
/// otherwise; and the case, the swarm with a 36-point budget that handed back 0.5815 N
/// against the own values' 0.5556 N before the own values were its first candidate.
#[test]
fn the_tuner_never_returns_worse_than_an_acceptable_start() {
    let dir = scratch_dir("tune-start");
    // The box of the issue that found the swarm handing back worse than the own gains.
    let crack_box = [
        "--vary",
        "controller.gamma=0.01:0.6",
        "--vary",
        "controller.alpha=0.5:4",
        "--vary",
        "controller.gains.force.b=100:1000",
    ];
    let swarm_36 = [&crack_box[..], &["--method", "swarm", "--max-points", "36"]].concat();
    let cases: [(&str, &[&str]); 4] = [
        ("builtin:paper-crack-integral", &crack_box),
        (
            "builtin:sweep-flat-wall",
            &[
                "--vary",
                "controller.gamma=0.05:0.5",
                "--vary",
                "controller.gains.force.b=100:1000:log",
            ],
        ),
        (
            "builtin:ur5e-crack-integral",
            &[
                "--vary",
                "controller.gamma=0.02:0.6:log",
                "--vary",
                "controller.gains.force.b=300:3000:log",
            ],
        ),
        ("builtin:paper-crack-integral", &swarm_36),
    ];
    for (k, (scenario, args)) in cases.iter().enumerate() {
        let csv = format!("s{k}.csv");
        let out = Command::new(forcelab_bin())
            .current_dir(&dir)
            .args(["tune", scenario])
            .args(*args)
            .args(["--margin", "0.9", "--out", &format!("s{k}.toml"), "--csv", &csv])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
        println!("{scenario} {args:?}:\n{text}");
        let (own, best) = (own_objective(&text), best_objective(&text));
        assert!(
            best <= own,
            "{scenario}: best {best} above the own values' {own}\n{text}"
        );
        if k < 3 {
            assert!(
                text.contains(", converged: the best fell by less than 0.1 % over the last"),
                "{text}"
            );
        } else {
            assert!(
                text.contains("NOT converged: stopped at the budget of 36 points"),
                "{text}"
            );
        }
        // The first record is the start, judged like the rest.
        let rows = std::fs::read_to_string(dir.join(&csv)).unwrap();
        let first: Vec<&str> = rows.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(&first[..2], &["0", "0"], "{rows}");
        let objective_col = first.len() - 2;
        let own_csv: f64 = first[objective_col].parse().unwrap();
        assert!((own_csv - own).abs() < 1e-4, "{own_csv} vs {own}");
    }
}
