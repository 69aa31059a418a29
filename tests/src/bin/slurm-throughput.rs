//! The throughput table of docs/cluster.md, measured by hand (it takes minutes and times the
//! machine it runs on, so it is not a test): a 1000-run grid swept by one `forcelab sweep`
//! process (`--jobs 1` and all cores), then as a Slurm array and merge on the one-node cluster
//! of the tests, in several splits, with Slurm's default scheduler delay and without it.
//! `cargo run -p forcelab-tests --bin slurm-throughput` (as root, with Slurm installed: the
//! same requirements as `tests/cli_slurm.rs`); it prints the table as Markdown.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use forcelab_tests::slurm_cluster::{SCENARIO, cluster_with, submit, unavailable, wait_ok};
use forcelab_tests::{forcelab, scratch_dir};

fn main() {
    if let Some(why) = unavailable() {
        eprintln!("slurm-throughput: the Slurm cluster cannot start here: {why}");
        std::process::exit(2);
    }
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let grid = [
        "controller.gamma=0:0.99:0.01",
        "environment.stiffness=10000:100000:10000",
    ];
    let runs = 1000.0;
    let dir = scratch_dir("slurm-throughput");
    println!("| how | slurm.conf | shards x CPUs | wall (s) | runs/s | runs/s per core used |");
    println!("|---|---|---|---|---|---|");
    for jobs in [1, cores] {
        let out = dir.join(format!("single-{jobs}.csv"));
        let t0 = Instant::now();
        let r = forcelab(
            &[
                &[
                    "sweep",
                    SCENARIO,
                    "--jobs",
                    &jobs.to_string(),
                    "--out",
                    out.to_str().unwrap(),
                ][..],
                &["--grid", grid[0], "--grid", grid[1]],
            ]
            .concat(),
        );
        assert!(r.success, "{}", r.stderr);
        let wall = t0.elapsed().as_secs_f64();
        println!(
            "| single process, --jobs {jobs} | - | - | {wall:.2} | {:.0} | {:.0} |",
            runs / wall,
            runs / wall / jobs as f64
        );
    }
    for (label, conf) in [
        ("Slurm 22.05 defaults", ""),
        (
            "SchedulerParameters=batch_sched_delay=0",
            "SchedulerParameters=batch_sched_delay=0",
        ),
    ] {
        let Some(mut cluster) = cluster_with("throughput", conf) else {
            return;
        };
        for (shards, cpus) in [(1, 1), (1, cores), (2, 1), (8, 1), (32, 1)] {
            let out = dir.join(format!("slurm-{shards}x{cpus}"));
            let t0 = Instant::now();
            let (_, merge) = submit(&cluster, &out, &grid, shards, &["--cpus-per-task", &cpus.to_string()]);
            wait_ok(&mut cluster, &merge);
            let wall = t0.elapsed().as_secs_f64();
            let used = (shards * cpus).min(cores);
            println!(
                "| array + merge | {label} | {shards} x {cpus} | {wall:.2} | {:.0} | {:.0} |",
                runs / wall,
                runs / wall / used as f64
            );
        }
    }
}
