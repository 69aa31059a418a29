//! scripts/slurm/ end to end on a real (one-node) Slurm cluster: the array job and the merge
//! job submitted by `submit-sweep.sh`, the merged CSV checked row for row against a
//! single-process `forcelab sweep` of the same grid; a requeued shard, a missing shard, a
//! failing job and a drained node. `scripts/test-all.sh` (and so `.ci/run`) sets
//! FORCELAB_REQUIRE_SLURM=1: there a machine without Slurm fails the test instead of skipping.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use forcelab_tests::{forcelab, forcelab_bin, repo_root, scratch_dir};

use crate::cli_sweep::without_timing;
use forcelab_tests::slurm_cluster::{Cluster, JOB_TIMEOUT, SCENARIO, cluster, submit, wait_ok};

/// The merge script run by hand, as a user would after a failure: (success, stderr).
fn merge_by_hand(cluster: &Cluster, out: &Path, shards: usize) -> (bool, String) {
    let o = cluster
        .command("bash")
        .arg(repo_root().join("scripts/slurm/sweep-merge.sbatch"))
        .args([
            shards.to_string(),
            out.display().to_string(),
            forcelab_bin().display().to_string(),
        ])
        .output()
        .unwrap();
    (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn a_sweep_sharded_over_slurm_merges_to_the_single_process_sweep() {
    let Some(mut cluster) = cluster("sweep") else {
        return;
    };
    let dir = scratch_dir("slurm-sweep");
    let grid = ["controller.gamma=0:0.9:0.1", "environment.stiffness=20000:100000:20000"];
    let reference = dir.join("reference.csv");
    let one = forcelab(
        &[
            &["sweep", SCENARIO, "--out", reference.to_str().unwrap()][..],
            &["--grid", grid[0], "--grid", grid[1]],
        ]
        .concat(),
    );
    assert!(one.success, "{}", one.stderr);
    let reference = without_timing(&std::fs::read_to_string(&reference).unwrap());
    assert_eq!(reference.len(), 51, "50 grid points and the header");

    // The array of 4 shards, then the merge that waits for it (afterok).
    let out = dir.join("run");
    let t0 = Instant::now();
    let (array, merge) = submit(&cluster, &out, &grid, 4, &[]);
    let merge_info = cluster.jobs(&merge).unwrap();
    assert!(
        merge_info[0].get("Dependency").starts_with(&format!("afterok:{array}")),
        "the merge job depends on the array: {}",
        merge_info[0].get("Dependency")
    );
    let tasks = cluster.wait(&array, JOB_TIMEOUT).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(tasks.len(), 4, "one task per shard");
    wait_ok(&mut cluster, &merge);
    eprintln!(
        "cli_slurm: 50 runs in 4 shards and the merge took {:.1} s from submission",
        t0.elapsed().as_secs_f64()
    );
    let merged = out.join("sweep.csv");
    assert_eq!(without_timing(&std::fs::read_to_string(&merged).unwrap()), reference);
    for shard in 1..=4 {
        let log = std::fs::read_to_string(out.join(format!("logs/shard-{shard}.out"))).unwrap();
        assert!(log.contains(&format!("shard {shard}/4 done")), "{log}");
    }

    // A shard requeued (as after a preemption) runs again and replaces its own output whole.
    let shard2 = out.join("shard-2.csv");
    let before = std::fs::read_to_string(&shard2).unwrap();
    cluster.run("scontrol", &["requeue", &format!("{array}_2")]);
    // A requeued job waits two minutes before it is eligible again; release it now.
    cluster.run("scontrol", &["update", &format!("jobid={array}_2"), "StartTime=now"]);
    let t0 = Instant::now();
    loop {
        let info = cluster.jobs(&format!("{array}_2")).unwrap();
        if info[0].get("Restarts") == "1" && info[0].get("JobState") == "COMPLETED" {
            break;
        }
        assert!(
            t0.elapsed() < JOB_TIMEOUT,
            "the requeued shard did not run again:\n{}",
            cluster.logs()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let log = std::fs::read_to_string(out.join("logs/shard-2.out")).unwrap();
    assert!(
        log.contains("attempt 1") && log.contains("attempt 2"),
        "both attempts are logged: {log}"
    );
    let after = std::fs::read_to_string(&shard2).unwrap();
    assert_eq!(without_timing(&after), without_timing(&before));
    let temporaries: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(temporaries.is_empty(), "no temporary file left: {temporaries:?}");
    let (ok, err) = merge_by_hand(&cluster, &out, 4);
    assert!(ok, "{err}");
    assert_eq!(without_timing(&std::fs::read_to_string(&merged).unwrap()), reference);

    // A shard missing: the merge names it and shows the end of its log.
    std::fs::rename(out.join("shard-3.csv"), dir.join("shard-3.csv")).unwrap();
    let (ok, err) = merge_by_hand(&cluster, &out, 4);
    assert!(!ok, "a merge with a shard missing fails");
    assert!(
        err.contains("shard 3/4: 12 of its 12 points")
            && err.contains("logs/shard-3.out ends:")
            && err.contains("shard 3/4 done"),
        "{err}"
    );
    // A shard of another grid put in its place is refused, naming the file and line.
    let foreign = forcelab(&[
        "sweep",
        SCENARIO,
        "--grid",
        "controller.gamma=0:0.9:0.1",
        "--grid",
        "environment.stiffness=20000:100000:40000",
        "--shard",
        "3/4",
        "--out",
        out.join("shard-3.csv").to_str().unwrap(),
    ]);
    assert!(foreign.success, "{}", foreign.stderr);
    let (ok, err) = merge_by_hand(&cluster, &out, 4);
    assert!(!ok && err.contains("shard-3.csv:2: a row from another grid"), "{err}");
    std::fs::rename(dir.join("shard-3.csv"), out.join("shard-3.csv")).unwrap();
    let (ok, err) = merge_by_hand(&cluster, &out, 4);
    assert!(ok, "{err}");
}

#[test]
fn a_failing_shard_and_a_drained_node_end_the_wait_with_the_schedulers_reason() {
    let Some(mut cluster) = cluster("failures") else {
        return;
    };
    let dir = scratch_dir("slurm-failures");
    // Every shard fails (a parameter that does not exist): the wait reports FAILED with the
    // forcelab error from the log, and the merge is cancelled (its dependency cannot be met).
    let out = dir.join("bad");
    let (array, merge) = submit(&cluster, &out, &["controller.no_such_gain=0:1:1"], 2, &[]);
    let err = cluster.wait(&array, JOB_TIMEOUT).expect_err("the shards fail");
    assert!(err.contains("is FAILED") && err.contains("exit code 1:0"), "{err}");
    assert!(err.contains("no_such_gain"), "the log's forcelab error is shown: {err}");
    let err = cluster.wait(&merge, JOB_TIMEOUT).expect_err("the merge cannot run");
    assert!(
        err.contains("CANCELLED") || err.contains("DependencyNeverSatisfied"),
        "{err}"
    );
    let (ok, err) = merge_by_hand(&cluster, &out, 2);
    assert!(!ok && err.contains("none of the 2 shards wrote its results"), "{err}");

    // A drained node: the wait stops at once with the node's state and reason.
    let node = cluster.run("sinfo", &["-h", "-N", "-o", "%N"]).trim().to_string();
    cluster.run(
        "scontrol",
        &[
            "update",
            &format!("nodename={node}"),
            "state=drain",
            "reason=forcelab_test_drain",
        ],
    );
    let (array, _) = submit(&cluster, &dir.join("drained"), &["controller.gamma=0:0.1:0.1"], 2, &[]);
    let t0 = Instant::now();
    let err = cluster
        .wait(&array, JOB_TIMEOUT)
        .expect_err("nothing runs on a drained node");
    assert!(err.contains("drain") && err.contains("forcelab_test_drain"), "{err}");
    assert!(t0.elapsed() < Duration::from_secs(30), "reported, not waited out");
    cluster.run("scontrol", &["update", &format!("nodename={node}"), "state=resume"]);
    wait_ok(&mut cluster, &array);
    // Bad arguments to the submit script name what was expected.
    let o = Command::new(repo_root().join("scripts/slurm/submit-sweep.sh"))
        .args([
            "--scenario",
            SCENARIO,
            "--grid",
            "controller.gamma=0:1:1",
            "--shards",
            "0",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && stderr.contains("--shards: expected a positive number"),
        "{stderr}"
    );
}

/// docs/cluster.md quotes the shipped job scripts, not a copy that could drift from them.
#[test]
fn the_cluster_docs_quote_the_shipped_scripts() {
    let doc = std::fs::read_to_string(repo_root().join("docs/cluster.md")).unwrap();
    for script in ["sweep-array.sbatch", "sweep-merge.sbatch"] {
        let text = std::fs::read_to_string(repo_root().join("scripts/slurm").join(script)).unwrap();
        let heading = format!("(`scripts/slurm/{script}`)\n\n```bash\n");
        let at = doc
            .find(&heading)
            .unwrap_or_else(|| panic!("docs/cluster.md has no quote of {script}"));
        let quoted = &doc[at + heading.len()..];
        let quoted = &quoted[..quoted.find("```").unwrap()];
        assert_eq!(
            quoted, text,
            "docs/cluster.md quotes an old {script}: paste the file again"
        );
    }
}
