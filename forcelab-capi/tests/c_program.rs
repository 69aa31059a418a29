//! The C API from C and C++: `tests/c/replay.c` (compiled here with the system's `cc`) replays
//! the simulator's own closed loop on the paper's crack through `libforcelab_capi` and must
//! give the simulator's torques at every step (to 1e-12 N m; they come out identical), and
//! checks the answers to bad input; `examples/cpp/loop_1khz.cpp` (with `c++`) runs its 1 kHz
//! loop for 200 steps.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use sim_core::sim::Simulation;

/// target/<profile>/.
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).unwrap().to_path_buf()
}

/// Where cargo put libforcelab_capi.so: beside this test (target/<profile>/deps/, where a test
/// build leaves it) or in target/<profile>/ (a `cargo build`).
fn lib_dir() -> PathBuf {
    let deps = target_dir().join("deps");
    [deps, target_dir()]
        .into_iter()
        .find(|d| d.join("libforcelab_capi.so").exists())
        .unwrap_or_else(|| {
            panic!(
                "no libforcelab_capi.so under {} (cargo builds it with this test)",
                target_dir().display()
            )
        })
}

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = target_dir().join("forcelab-capi-tests").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Compiles `source` with `compiler` against the library; returns the program.
fn compile(compiler: &str, source: &Path, out: &Path, extra: &[&str]) -> PathBuf {
    let lib_dir = lib_dir();
    let status = Command::new(compiler)
        .args(extra)
        .arg(source)
        .arg("-I")
        .arg(crate_dir().join("include"))
        .arg("-L")
        .arg(&lib_dir)
        .arg(format!("-Wl,-rpath,{}", lib_dir.display()))
        .arg("-lforcelab_capi")
        .arg("-lm")
        .arg("-o")
        .arg(out)
        .status()
        .unwrap_or_else(|e| panic!("cannot run {compiler}: {e} (scripts/setup.sh installs a C and C++ compiler)"));
    assert!(status.success(), "{compiler} failed on {}", source.display());
    out.to_path_buf()
}

fn scenario_path(name: &str) -> PathBuf {
    crate_dir().join("../assets/scenarios").join(format!("{name}.toml"))
}

fn crack_path() -> PathBuf {
    crate_dir().join("../assets/scenarios/paper-crack-integral.toml")
}

#[test]
fn the_c_program_gives_the_simulators_torques_and_handles_bad_input() {
    replay("paper-crack-integral");
}

/// Six joints, the orientation held by the rotational impedance, the PUMA's friction and
/// hardware options: the same, through the C API.
#[test]
fn the_c_program_gives_the_simulators_torques_on_the_pumas_table() {
    replay("puma-flat-surface");
}

fn replay(name: &str) {
    let dir = scratch(&format!("replay-{name}"));
    // The simulator's own closed loop: what its controller read at each step, and what it
    // commanded (the trace's tau).
    let loaded = sim_core::scenario::load_file(&scenario_path(name)).unwrap();
    let mut sim = Simulation::new(loaded).unwrap();
    let n = sim.model.dof();
    let mut inputs = std::io::BufWriter::new(std::fs::File::create(dir.join("inputs.txt")).unwrap());
    let mut rt = sim_core::deploy::rt_controller(sim.loaded(), &[], Default::default()).unwrap();
    while !sim.finished() {
        let s = sim.sense();
        let f = s.force_sensor_n.to_array();
        let mut line = format!("{}", s.time_s);
        for q in &s.q_measured[..n] {
            line.push_str(&format!(" {q}"));
        }
        for v in f {
            line.push_str(&format!(" {v}"));
        }
        writeln!(inputs, "{line}").unwrap();
        rt.step(s.time_s, &s.q_measured[..n], &[], &f);
        sim.actuate(s, *rt.last_step()).unwrap();
    }
    drop(inputs);
    // The same run with the simulator's own controller: its trace is the reference.
    let mut own = Simulation::new(sim.loaded().clone()).unwrap();
    own.run().unwrap();
    assert_eq!(
        own.data.trace, sim.data.trace,
        "the outside loop reproduces the simulator"
    );

    let program = compile(
        "cc",
        &crate_dir().join("tests/c/replay.c"),
        &dir.join("replay"),
        &["-std=c11", "-Wall", "-Werror"],
    );
    let out = Command::new(&program)
        .arg(scenario_path(name))
        .arg(dir.join("inputs.txt"))
        .arg(dir.join("torques.txt"))
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{text}");
    assert!(text.contains("every check passed"), "{text}");

    let torques = std::fs::read_to_string(dir.join("torques.txt")).unwrap();
    let rows: Vec<Vec<f64>> = torques
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    let trace = &own.data.trace;
    assert_eq!(rows.len(), trace.rows.len());
    let mut worst = 0.0f64;
    for (k, row) in rows.iter().enumerate() {
        let tau = &trace.joint_values[4 * n * k..4 * n * k + n];
        assert_eq!(row.len(), n);
        for (a, b) in row.iter().zip(tau) {
            worst = worst.max((a - b).abs());
        }
    }
    eprintln!("{}", text.trim());
    eprintln!(
        "C replay of {name}: {} steps, largest torque difference from the simulator {worst:e} N m",
        rows.len()
    );
    assert!(
        worst <= 1e-12,
        "the C program's torques differ from the simulator's by {worst} N m"
    );
}

#[test]
fn the_cpp_loop_example_compiles_and_runs() {
    let dir = scratch("cpp");
    let program = compile(
        "c++",
        &crate_dir().join("examples/cpp/loop_1khz.cpp"),
        &dir.join("loop_1khz"),
        &["-std=c++17", "-O2", "-Wall", "-Werror"],
    );
    let out = Command::new(&program).arg(crack_path()).arg("200").output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{text}");
    assert!(text.contains("200 steps of 0.0010 s"), "{text}");
    assert!(text.contains("0 faults"), "{text}");
}
