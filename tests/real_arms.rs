//! Real robot description packages: Pinocchio's example-robot-data (installed from PyPI by
//! `scripts/fetch-robots.sh` into a cache outside the clone, never vendored). Each arm loads
//! with its meshes behind `package://` URIs, its dynamics agree across independent routes at
//! random states, and `forcelab model render` draws it.
//!
//! `scripts/test-all.sh` (and so `.ci/run`) fetches the package and sets FORCELAB_ROBOTS_DIR and
//! FORCELAB_REQUIRE_ROBOTS=1, so these tests fail there when the arms are missing. A plain
//! `cargo test` without the variable tries the script once; when that cannot download, the
//! tests say so on stderr and pass without checking anything.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use forcelab_tests::{forcelab, repo_root, scratch_dir};
use sim_core::dynamics::{DynamicsWorkspace, crba, forward_dynamics, forward_kinematics, frame_jacobian, rnea};
use sim_core::linalg::{JointArray, MAX_DOF};
use sim_core::rng::SplitMix64;
use sim_core::{ModelOptions, RobotModel};

/// One arm of the package: its URDF (relative to the package folder), the tool link, the
/// moving joints it must have, and how many of them are coupled followers.
pub struct Arm {
    pub name: &'static str,
    pub urdf: &'static str,
    pub tool_link: &'static str,
    pub dof: usize,
}

pub const ARMS: [Arm; 6] = [
    Arm {
        name: "panda",
        urdf: "robots/panda_description/urdf/panda.urdf",
        tool_link: "panda_hand",
        // Seven arm joints and the fingers (finger_joint2 mimics finger_joint1).
        dof: 8,
    },
    Arm {
        name: "ur5",
        urdf: "robots/ur_description/urdf/ur5_robot.urdf",
        tool_link: "tool0",
        dof: 6,
    },
    Arm {
        name: "xarm7",
        urdf: "robots/xarm_description/urdf/xarm7.urdf",
        tool_link: "link7",
        dof: 7,
    },
    Arm {
        name: "kinova",
        urdf: "robots/kinova_description/robots/kinova.urdf",
        tool_link: "j2s6s200_end_effector",
        dof: 6,
    },
    Arm {
        name: "z1",
        urdf: "robots/z1_description/urdf/z1.urdf",
        tool_link: "link06",
        dof: 7,
    },
    Arm {
        name: "so101",
        urdf: "robots/so_arm_description/urdf/so101.urdf",
        tool_link: "gripper_link",
        dof: 6,
    },
];

/// What a fetch script gives (its printed path), from `env` when set, else by running
/// `scripts/SCRIPT`; None when the script cannot run here (an error under
/// FORCELAB_REQUIRE_ROBOTS=1, which `scripts/test-all.sh` sets).
pub(crate) fn fetched(env: &str, script: &str) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os(env) {
        return Some(PathBuf::from(p));
    }
    let required = std::env::var_os("FORCELAB_REQUIRE_ROBOTS").is_some_and(|v| v == "1");
    let out = std::process::Command::new(repo_root().join("scripts").join(script)).output();
    match out {
        Ok(o) if o.status.success() => Some(PathBuf::from(String::from_utf8_lossy(&o.stdout).trim())),
        other => {
            let why = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).to_string(),
                Err(e) => e.to_string(),
            };
            assert!(
                !required,
                "FORCELAB_REQUIRE_ROBOTS=1 but scripts/{script} failed: {why}"
            );
            eprintln!("real_arms: scripts/{script} cannot run here, the tests that need it check nothing: {why}");
            None
        }
    }
}

/// The package folder (PREFIX/share/example-robot-data), or None when it cannot be had here.
pub fn robots_dir() -> Option<PathBuf> {
    static DIR: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let dir = fetched("FORCELAB_ROBOTS_DIR", "fetch-robots.sh")?;
        assert!(dir.join("robots").is_dir(), "{} has no robots/ folder", dir.display());
        Some(dir)
    })
    .clone()
}

/// Pinocchio's python, or None when it cannot be had here.
pub fn pinocchio_python() -> Option<PathBuf> {
    static PY: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    PY.get_or_init(|| fetched("FORCELAB_PINOCCHIO_PYTHON", "fetch-pinocchio.sh"))
        .clone()
}

fn load(arm: &Arm) -> RobotModel {
    let dir = robots_dir().unwrap();
    let desc = sim_core::urdf::load_urdf_file(&dir.join(arm.urdf)).unwrap_or_else(|e| panic!("{}: {e}", arm.name));
    RobotModel::from_description(&desc, &ModelOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", arm.name))
}

fn random(model: &RobotModel, rng: &mut SplitMix64, scale: f64) -> JointArray {
    let mut v = [0.0; MAX_DOF];
    for (i, j) in model.joints.iter().enumerate() {
        v[i] = if scale == 0.0 {
            let (lo, hi) = (j.lower.max(-3.0), j.upper.min(3.0));
            lo + (hi - lo) * rng.next_f64()
        } else {
            scale * (2.0 * rng.next_f64() - 1.0)
        };
    }
    v
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * 1.0_f64.max(a.abs()).max(b.abs())
}

#[test]
fn every_arm_loads_with_its_meshes() {
    if robots_dir().is_none() {
        return;
    }
    for arm in &ARMS {
        let model = load(arm);
        assert_eq!(
            model.dof(),
            arm.dof,
            "{}: joints {:?}",
            arm.name,
            model.joints.iter().map(|j| &j.name).collect::<Vec<_>>()
        );
        let meshes = model
            .visuals
            .iter()
            .filter(|v| matches!(&v.visual.shape, sim_core::description::Shape::Mesh { mesh, .. } if mesh.triangle_count() > 0))
            .count();
        assert!(meshes >= arm.dof, "{}: {meshes} mesh visuals", arm.name);
        let tool = model
            .link(arm.tool_link)
            .unwrap_or_else(|| panic!("{}: no link {}", arm.name, arm.tool_link));
        assert!(tool.body.is_some(), "{}", arm.name);
    }
    // The Panda's second finger mimics the first: a body without a coordinate.
    let panda = load(&ARMS[0]);
    assert_eq!(panda.body_count(), panda.dof() + 1);
    let finger = panda.joint_index("panda_finger_joint1").unwrap();
    assert_eq!(panda.joints[finger].followers.len(), 1);
}

/// RNEA against CRBA + bias, forward dynamics against RNEA, and CRBA against the sum of the
/// bodies' Jacobian quadratic forms, at 50 random states of each arm: to 1e-9 relative.
#[test]
fn every_arm_agrees_with_itself_across_independent_routes() {
    if robots_dir().is_none() {
        return;
    }
    for arm in &ARMS {
        let model = load(arm);
        let n = model.dof();
        let mut ws = DynamicsWorkspace::new(&model);
        let mut rng = SplitMix64::new(2026);
        for k in 0..50 {
            let q = random(&model, &mut rng, 0.0);
            let qd = random(&model, &mut rng, 1.5);
            let qdd = random(&model, &mut rng, 4.0);
            let tau = rnea(&model, &mut ws, &q, &qd, &qdd, &[]);
            let bias = rnea(&model, &mut ws, &q, &qd, &[0.0; MAX_DOF], &[]);
            let m = crba(&model, &mut ws, &q).clone();
            let mut mq = [0.0; MAX_DOF];
            m.mul_vec(&qdd, &mut mq);
            for i in 0..n {
                assert!(
                    close(tau[i], mq[i] + bias[i], 1e-9),
                    "{} state {k} joint {i}: rnea {} vs crba {}",
                    arm.name,
                    tau[i],
                    mq[i] + bias[i]
                );
            }
            let back = forward_dynamics(&model, &mut ws, &q, &qd, &tau, &[]).unwrap();
            for i in 0..n {
                // Relative to the state's accelerations: a light finger makes M ill-conditioned.
                assert!(
                    (back[i] - qdd[i]).abs() < 1e-9 * 4.0 * 1e3,
                    "{} state {k} joint {i}: fd {} vs {}",
                    arm.name,
                    back[i],
                    qdd[i]
                );
            }
            forward_kinematics(&model, &mut ws, &q);
            let mut expect = vec![vec![0.0; n]; n];
            for (b, body) in model.bodies.iter().enumerate() {
                let j = frame_jacobian(&model, &ws, b, body.com);
                let r = ws.world_from_body[b].rotation;
                let iw = r * body.inertia_about_com * r.transpose();
                for a in 0..n {
                    for c in 0..n {
                        expect[a][c] +=
                            body.mass_kg * j.linear[a].dot(j.linear[c]) + j.angular[a].dot(iw * j.angular[c]);
                    }
                }
            }
            let scale = (0..n).map(|i| m.get(i, i)).fold(0.0_f64, f64::max);
            for a in 0..n {
                for c in 0..n {
                    assert!(
                        (m.get(a, c) - expect[a][c]).abs() < 1e-9 * scale,
                        "{} M[{a}][{c}]",
                        arm.name
                    );
                }
            }
        }
    }
}

/// `forcelab model inspect --json` lists the joints in the order of q with their types;
/// `model render` draws each arm (a PNG in the scratch folder, mostly not background).
#[test]
fn the_cli_inspects_and_renders_every_arm() {
    let Some(dir) = robots_dir() else { return };
    let out = scratch_dir("real-arms");
    for arm in &ARMS {
        let urdf = dir.join(arm.urdf);
        let urdf = urdf.to_str().unwrap();
        let run = forcelab(&["model", "inspect", urdf, "--json"]);
        assert!(run.success, "{}: {}", arm.name, run.stderr);
        let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
        let joints = v["joints"].as_array().unwrap();
        assert_eq!(joints.len(), arm.dof, "{}", arm.name);
        for j in joints {
            let t = j["type"].as_str().unwrap();
            assert!(
                ["revolute", "continuous", "prismatic"].contains(&t),
                "{}: {t}",
                arm.name
            );
        }
        let png = out.join(format!("{}.png", arm.name));
        let run = forcelab(&[
            "model",
            "render",
            urdf,
            "--out",
            png.to_str().unwrap(),
            "--size",
            "320x240",
        ]);
        assert!(run.success, "{}: {}", arm.name, run.stderr);
        let image = image::open(&png).unwrap().to_rgba8();
        let corner = *image.get_pixel(0, 0);
        let differs = image
            .pixels()
            .filter(|p| p.0.iter().zip(corner.0).any(|(a, b)| a.abs_diff(b) > 24))
            .count();
        let fraction = differs as f64 / f64::from(image.width() * image.height());
        assert!(
            fraction > 0.03,
            "{}: only {:.1} % of the render is not background",
            arm.name,
            100.0 * fraction
        );
    }
    // The Panda's inspect names the mimic follower under its leader.
    let panda = dir.join(ARMS[0].urdf);
    let run = forcelab(&["model", "inspect", panda.to_str().unwrap()]);
    assert!(run.stdout.contains("mimicked by panda_finger_joint2"), "{}", run.stdout);
}

/// A URI that resolves nowhere is an error naming the URDF line, the URI and the places tried;
/// `--package-path` fixes it.
#[test]
fn a_moved_urdf_needs_its_package_path() {
    let Some(dir) = robots_dir() else { return };
    let out = scratch_dir("real-arms-moved");
    let moved = out.join("ur5_robot.urdf");
    std::fs::copy(dir.join(ARMS[1].urdf), &moved).unwrap();
    let run = forcelab(&["model", "inspect", moved.to_str().unwrap()]);
    assert!(!run.success);
    for part in [
        "ur5_robot.urdf:",
        "package://example-robot-data/robots/ur_description/meshes",
        "not found; tried:",
        "--package-path",
    ] {
        assert!(run.stderr.contains(part), "{part:?} missing in {}", run.stderr);
    }
    let arg = format!("example-robot-data={}", dir.display());
    let run = forcelab(&["model", "inspect", moved.to_str().unwrap(), "--package-path", &arg]);
    assert!(run.success, "{}", run.stderr);
}

/// The independent implementation: Pinocchio (its own URDF parser, RNEA and CRBA) against
/// `forcelab model dynamics --states` at 20 random states of every arm, to 1e-9 relative. The
/// Panda's mimic finger is an independent joint in Pinocchio; the script maps it through G.
#[test]
fn every_arm_matches_pinocchio() {
    let Some(dir) = robots_dir() else { return };
    let Some(python) = pinocchio_python() else { return };
    let out = scratch_dir("real-arms-pinocchio");
    for arm in &ARMS {
        let model = load(arm);
        let urdf = dir.join(arm.urdf);
        let urdf = urdf.to_str().unwrap();
        let mut rng = SplitMix64::new(7);
        let states: Vec<serde_json::Value> = (0..20)
            .map(|_| {
                let q = random(&model, &mut rng, 0.0);
                let qd = random(&model, &mut rng, 1.5);
                let qdd = random(&model, &mut rng, 4.0);
                let n = model.dof();
                serde_json::json!({"q": &q[..n], "qd": &qd[..n], "qdd": &qdd[..n]})
            })
            .collect();
        let states_path = out.join(format!("{}-states.json", arm.name));
        std::fs::write(&states_path, serde_json::to_string(&states).unwrap()).unwrap();
        let inspect = forcelab(&["model", "inspect", urdf, "--json"]);
        assert!(inspect.success, "{}", inspect.stderr);
        let inspect_path = out.join(format!("{}-inspect.json", arm.name));
        std::fs::write(&inspect_path, &inspect.stdout).unwrap();
        let ours = forcelab(&["model", "dynamics", urdf, "--states", states_path.to_str().unwrap()]);
        assert!(ours.success, "{}: {}", arm.name, ours.stderr);
        let ours: serde_json::Value = serde_json::from_str(&ours.stdout).unwrap();
        let reference = std::process::Command::new(&python)
            .arg(repo_root().join("scripts/pinocchio_reference.py"))
            .args([urdf, inspect_path.to_str().unwrap(), states_path.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            reference.status.success(),
            "{}: {}",
            arm.name,
            String::from_utf8_lossy(&reference.stderr)
        );
        let theirs: serde_json::Value = serde_json::from_slice(&reference.stdout).unwrap();
        let mut worst: f64 = 0.0;
        for (k, (a, b)) in ours
            .as_array()
            .unwrap()
            .iter()
            .zip(theirs.as_array().unwrap())
            .enumerate()
        {
            let tau_a = a["rigid_tau"].as_array().unwrap();
            let tau_b = b["tau"].as_array().unwrap();
            for (i, (x, y)) in tau_a.iter().zip(tau_b).enumerate() {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                worst = worst.max((x - y).abs() / 1.0_f64.max(x.abs()).max(y.abs()));
                assert!(
                    close(x, y, 1e-9),
                    "{} state {k} tau[{i}]: ForceLab {x} vs Pinocchio {y}",
                    arm.name
                );
            }
            let m_a = a["rigid_mass_matrix"].as_array().unwrap();
            let m_b = b["mass_matrix"].as_array().unwrap();
            for (r, (ra, rb)) in m_a.iter().zip(m_b).enumerate() {
                for (c, (x, y)) in ra.as_array().unwrap().iter().zip(rb.as_array().unwrap()).enumerate() {
                    let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                    assert!(
                        close(x, y, 1e-9),
                        "{} state {k} M[{r}][{c}]: ForceLab {x} vs Pinocchio {y}",
                        arm.name
                    );
                }
            }
        }
        eprintln!(
            "real_arms: {} agrees with Pinocchio, worst relative torque difference {worst:.1e}",
            arm.name
        );
    }
}

/// Runs `forcelab run SCENARIO [--set ...]` and returns the metric line's value.
fn metric(scenario: &str, set: &[&str], name: &str) -> f64 {
    let mut args = vec!["run", scenario];
    for s in set {
        args.extend(["--set", s]);
    }
    let run = forcelab(&args);
    assert!(run.success, "{scenario}: {}", run.stderr);
    let line = run
        .stdout
        .lines()
        .find(|l| l.starts_with(name))
        .unwrap_or_else(|| panic!("{scenario}: no '{name}' in {}", run.stdout));
    line[name.len()..].split_whitespace().next().unwrap().parse().unwrap()
}

/// `forcelab scenario new` on arms the project has never seen: every arm gets a crack and a
/// flat scenario that run (the generator itself simulates them), and the paper's claims hold
/// (the crack's on all but the Kinova, below): with the integral the RMS force error while
/// moving along the crack is at most a quarter of the error without it, and on the flat table
/// the force settles within 2 % of f_d.
/// Several arms need the generator's fallbacks (docs/any-arm.md): the nominal-model TDE (UR5,
/// Z1, Panda, xArm7, SO-101), 2 kHz control (the SO-101's crack: at 1 kHz the loop standing at
/// the crack's middle at 80 kN/m chatters with either inner loop), the placement retries (the
/// Kinova's and the Z1's tables).
#[test]
fn generated_scenarios_track_force_on_real_arms() {
    let Some(dir) = robots_dir() else { return };
    let out = scratch_dir("real-arms-generated");
    // Not the Kinova's crack: at the paper's gamma 0.3 it tracks at 2.47 N against 8.72 N without
    // the integral (ratio 0.28; a burst at the 3-s stiffness jump), 1.12 N at gamma 0.2
    // (docs/any-arm.md). Its flat table is claimed.
    let crack_claim = ["ur5", "panda", "xarm7", "z1", "so101"];
    let flat_claim = ["ur5", "panda", "xarm7", "kinova", "z1", "so101"];
    let mut report = Vec::new();
    for arm in &ARMS {
        let urdf = dir.join(arm.urdf);
        for task in ["crack", "flat"] {
            let toml = out.join(format!("{}-{task}.toml", arm.name));
            let toml_s = toml.to_str().unwrap();
            let run = forcelab(&[
                "scenario",
                "new",
                "--urdf",
                urdf.to_str().unwrap(),
                "--task",
                task,
                "--out",
                toml_s,
            ]);
            let claimed: &[&str] = if task == "crack" { &crack_claim } else { &flat_claim };
            if !run.success {
                assert!(!claimed.contains(&arm.name), "{} {task}: {}", arm.name, run.stderr);
                assert!(run.stderr.contains("cannot generate a scenario"), "{}", run.stderr);
                report.push(format!("{} {task}: not generated", arm.name));
                continue;
            }
            assert!(run.stdout.contains("checked when generated"), "{}", run.stdout);
            // A raised control rate is said on the law's line only (the other [paper] notes
            // stay as written).
            let text = std::fs::read_to_string(&toml).unwrap();
            let scaled: Vec<&str> = text.lines().filter(|l| l.contains("scaled to")).collect();
            assert!(
                scaled.is_empty() || (scaled.len() == 1 && scaled[0].starts_with("law = ")),
                "{}: {scaled:?}",
                arm.name
            );
            if task == "crack" {
                let with = metric(toml_s, &[], "RMS error moving");
                let without = metric(toml_s, &["controller.law.gamma=0"], "RMS error moving");
                report.push(format!(
                    "{} crack: RMS {with:.2} N with the integral, {without:.2} N without",
                    arm.name
                ));
                if crack_claim.contains(&arm.name) {
                    assert!(with <= 0.25 * without, "{}: {with} vs {without}", arm.name);
                }
            } else {
                let steady = metric(toml_s, &[], "steady-state error");
                report.push(format!("{} flat: steady-state error {steady:.3} N", arm.name));
                if flat_claim.contains(&arm.name) {
                    assert!(steady.abs() <= 0.02 * 20.0, "{}: {steady}", arm.name);
                }
            }
        }
    }
    eprintln!("real_arms generated:\n  {}", report.join("\n  "));
}

/// A Rerun recording of a mesh arm carries its meshes: one static mesh per body, on the body's
/// entity (the Panda's seven links), read back with Rerun's own decoder. (Measured: the 6-s
/// Panda crack recording is 16.0 MB, the PUMA's 2.4 MB.)
#[test]
fn a_recording_of_a_mesh_arm_carries_its_meshes() {
    let Some(dir) = robots_dir() else { return };
    let out = scratch_dir("real-arms-rrd");
    let toml = out.join("panda-crack.toml");
    let urdf = dir.join(ARMS[0].urdf);
    let run = forcelab(&[
        "scenario",
        "new",
        "--urdf",
        urdf.to_str().unwrap(),
        "--task",
        "crack",
        "--out",
        toml.to_str().unwrap(),
    ]);
    assert!(run.success, "{}", run.stderr);
    let rrd = out.join("panda.rrd");
    let run = forcelab(&["run", toml.to_str().unwrap(), "--rrd", rrd.to_str().unwrap()]);
    assert!(run.success, "{}", run.stderr);
    let file = std::fs::File::open(&rrd).unwrap();
    let mut statics = std::collections::BTreeSet::new();
    for msg in re_log_encoding::Decoder::<re_log_types::LogMsg>::decode_eager(std::io::BufReader::new(file)).unwrap() {
        if let re_log_types::LogMsg::ArrowMsg(store, arrow) = msg.unwrap()
            && store.kind() == re_log_types::StoreKind::Recording
        {
            let chunk = re_chunk::Chunk::from_arrow_msg(&arrow).unwrap();
            if chunk.is_static() {
                statics.insert(chunk.entity_path().to_string());
            }
        }
    }
    for link in 1..=7 {
        let entity = format!("/world/arm/panda_link{link}");
        assert!(statics.contains(&entity), "no mesh on {entity}: {statics:?}");
    }
}

/// The shipped Panda (assets/panda.urdf, written from Franka's DH table) has the kinematics of
/// Franka's own description (example-robot-data's panda.urdf): the flange (panda_link8 there)
/// at 50 random joint angles, to 1e-9 m and 1e-9 in the rotation.
#[test]
fn the_shipped_panda_has_the_kinematics_of_franka_s_own_urdf() {
    if robots_dir().is_none() {
        return;
    }
    let ours = sim_core::urdf::load_urdf_str(sim_core::robots::PANDA_URDF_TEXT, "panda.urdf").unwrap();
    let ours = RobotModel::from_description(&ours, &ModelOptions::default()).unwrap();
    let theirs = load(&ARMS[0]);
    let (mut wo, mut wt) = (DynamicsWorkspace::new(&ours), DynamicsWorkspace::new(&theirs));
    let flange_o = ours.links.iter().position(|l| l.name == "panda_flange").unwrap();
    let flange_t = theirs.links.iter().position(|l| l.name == "panda_link8").unwrap();
    let mut rng = SplitMix64::new(8);
    for _ in 0..50 {
        let q = random(&ours, &mut rng, 0.0);
        let mut qt = [0.0; MAX_DOF];
        qt[..7].copy_from_slice(&q[..7]);
        forward_kinematics(&ours, &mut wo, &q);
        forward_kinematics(&theirs, &mut wt, &qt);
        let a = sim_core::dynamics::link_pose(&ours, &wo, flange_o);
        let b = sim_core::dynamics::link_pose(&theirs, &wt, flange_t);
        assert!(
            (a.translation - b.translation).length() < 1e-9,
            "{:?} vs {:?}",
            a.translation,
            b.translation
        );
        assert!(
            (a.rotation - b.rotation)
                .abs()
                .to_cols_array()
                .iter()
                .all(|e| *e < 1e-9)
        );
    }
}
