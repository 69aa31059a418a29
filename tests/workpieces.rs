//! Workpieces from meshes: the tessellation study (the analytic curved sheet against its own
//! meshes), the shipped polishing scenarios, the shipped parts against their generator, and a
//! bad mesh through the CLI. docs/workpieces.md reports the numbers these print:
//! `cargo test -p forcelab-tests workpieces:: -- --nocapture`.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::{asset, forcelab_bin, scratch_dir};
use glam::DVec3;
use sim_core::contact::{NormalMode, SurfaceKind};
use sim_core::scenario::{self, LoadedScenario};
use sim_core::sim::Simulation;
use sim_core::workpieces::{ShippedPart, samples, slab_mesh, stl_bytes, write_stl};

fn load(name: &str) -> LoadedScenario {
    scenario::load_file(&asset(&format!("scenarios/{name}.toml"))).unwrap()
}

fn moving_rms(loaded: LoadedScenario) -> f64 {
    let mut sim = Simulation::new(loaded).unwrap();
    sim.run().unwrap();
    let m = sim.metrics();
    assert_eq!(m.contact_losses, 0);
    m.rms_error_moving_n.unwrap()
}

/// puma-curved-sheet (the 6-DOF PUMA on the analytic sheet, R = 1 m, with its encoders,
/// delay and sensor noise) against the same sheet as an STL tessellated at 1, 5 and 20 mm,
/// with smooth and with face normals. Smooth normals: within 10 % of the analytic moving RMS
/// error at 1 mm and 25 % at 5 mm.
#[test]
fn tessellation_study_smooth_normals_match_the_analytic_sheet() {
    let analytic = load("puma-curved-sheet");
    let SurfaceKind::CurvedSheet { radius_m, center_x_m } = analytic.scenario.environment.surface else {
        panic!("puma-curved-sheet is on the analytic curved sheet");
    };
    let [x0, x1] = analytic.scenario.environment.placement.x_range_m;
    let hw = analytic.scenario.environment.placement.half_width_m;
    let reference = moving_rms(analytic.clone());
    let dir = scratch_dir("tessellation");
    let mut table = vec![format!("analytic sheet: moving RMS error {reference:.4} N")];
    let mut ratio = std::collections::HashMap::new();
    for spacing_mm in [1.0, 5.0, 20.0] {
        let h = spacing_mm * 1e-3;
        let mesh = slab_mesh(&samples(x0, x1, h), &samples(-hw, hw, h), 0.002, &|x, _| {
            (radius_m * radius_m - (x - center_x_m).powi(2)).sqrt() - radius_m
        });
        let file = dir.join(format!("sheet-{spacing_mm}mm.stl"));
        write_stl(&file, &mesh, "curved sheet").unwrap();
        for normals in [NormalMode::Smooth, NormalMode::Faceted] {
            let mut l = analytic.clone();
            l.scenario.environment.surface = SurfaceKind::Mesh {
                file: file.display().to_string(),
                scale: 1.0,
                normals,
            };
            let rms = moving_rms(l);
            ratio.insert((spacing_mm as u32, normals), rms / reference);
            table.push(format!(
                "{spacing_mm:>4} mm {normals:?}: {} triangles, moving RMS error {rms:.4} N ({:+.1} %)",
                mesh.1.len(),
                100.0 * (rms / reference - 1.0)
            ));
        }
    }
    println!("{}", table.join("\n"));
    let r1 = ratio[&(1, NormalMode::Smooth)];
    let r5 = ratio[&(5, NormalMode::Smooth)];
    assert!((r1 - 1.0).abs() <= 0.10, "1 mm: {r1}");
    assert!((r5 - 1.0).abs() <= 0.25, "5 mm: {r5}");
}

/// Every shipped polishing scenario tracks f_d within 5 % RMS while moving, never loses
/// contact, stays within 1.5 mm of its path, and while moving holds the tool axis within 1
/// degrees of the path's orientation (the normal under the reference) and within 5 degrees of
/// the normal where the ball actually touches (the weld bead's 12-degree flanks turn the normal
/// 2-4 degrees over the 1 mm the tool lags at a step-over).
#[test]
fn the_polishing_scenarios_track_the_force_the_path_and_the_normal() {
    for name in [
        "puma-polish-door-panel",
        "puma-polish-turbine-blade",
        "puma-grind-weld-plate",
        "panda-polish-door-panel",
        "panda-polish-turbine-blade",
        "panda-grind-weld-plate",
    ] {
        let mut sim = Simulation::new(load(name)).unwrap();
        let tool = *sim.model.tool();
        let axis_in_sensor = DVec3::from_array(sim.model.loaded.scenario.robot.tool_offset_m).normalize();
        let mut worst_axis_deg: f64 = 0.0;
        let mut worst_tracking_deg: f64 = 0.0;
        let mut worst_distance: f64 = 0.0;
        let stops = sim.model.controller.stops().to_vec();
        while !sim.finished() {
            sim.step().unwrap();
            let t = sim.time_s();
            let speed = sim.params.control.path_speed_m_per_s;
            if !sim.data.controller.path.moving_at(speed, t, &stops) {
                continue;
            }
            let row = sim.data.trace.rows.last().unwrap();
            worst_distance = worst_distance.max(row.path_distance_m);
            let frame = sim.scene_frame();
            let body = frame.world_from_body[tool.body];
            let axis = body.rotation * tool.body_from_sensor * axis_in_sensor;
            let normal = DVec3::from_array(row.normal_world);
            worst_axis_deg = worst_axis_deg.max(axis.angle_between(-normal).to_degrees());
            let reference = sim
                .model
                .controller
                .surface_path
                .as_ref()
                .unwrap()
                .point_at(row.path_desired_m);
            let wanted = reference.orientation * axis_in_sensor;
            worst_tracking_deg = worst_tracking_deg.max(axis.angle_between(wanted).to_degrees());
        }
        let m = sim.metrics();
        let rms = m.rms_error_moving_n.unwrap();
        println!(
            "{name}: moving RMS {rms:.3} N ({:.2} % of f_d), max {:.2} N, path distance max {:.3} mm, tool axis within {worst_tracking_deg:.2} deg of the path's orientation and {worst_axis_deg:.2} deg of the contact normal",
            100.0 * rms / m.force_desired_n,
            m.max_abs_error_moving_n.unwrap(),
            worst_distance * 1e3
        );
        assert!(rms <= 0.05 * m.force_desired_n, "{name}: {rms}");
        assert_eq!(m.contact_losses, 0, "{name}");
        assert!(worst_distance < 1.5e-3, "{name}: {worst_distance}");
        assert!(worst_tracking_deg < 1.0, "{name}: {worst_tracking_deg}");
        assert!(worst_axis_deg < 5.0, "{name}: {worst_axis_deg}");
    }
}

/// The committed parts are what the generator writes (`forcelab workpiece make all`).
/// A mesh run keeps a patch of nearby triangles between steps (sim_core::contact::MeshPatch):
/// a rerun, and a branch cloned half way and continued beside the original, give bit-identical
/// traces (the weld plate: its coarse bead has many edges where two faces are equally close).
#[test]
fn mesh_runs_and_their_branches_are_bit_identical() {
    let bits = |sim: &Simulation| {
        let t = &sim.data.trace;
        (t.rows.iter())
            .enumerate()
            .flat_map(|(k, r)| {
                [
                    r.force_true_n.to_bits(),
                    r.normal_world[0].to_bits(),
                    r.tip_m[2].to_bits(),
                    t.joints(k).tau_n_m[2].to_bits(),
                ]
            })
            .collect::<Vec<_>>()
    };
    let mut loaded = load("puma-grind-weld-plate");
    loaded.scenario.duration_s = 12.0;
    let mut whole = Simulation::new(loaded.clone()).unwrap();
    whole.run().unwrap();
    let mut original = Simulation::new(loaded).unwrap();
    while original.control_steps_done() < whole.control_steps_total() / 2 {
        original.step().unwrap();
    }
    let mut branch = original.clone();
    original.run().unwrap();
    branch.run().unwrap();
    assert!(
        whole.metrics().rms_error_moving_n.is_some(),
        "the run reaches the part and moves"
    );
    assert_eq!(bits(&whole), bits(&original));
    assert_eq!(bits(&whole), bits(&branch));
}

#[test]
fn the_shipped_parts_are_the_generators_output() {
    for part in ShippedPart::ALL {
        let committed = std::fs::read(asset(&format!("workpieces/{}", part.file_name()))).unwrap();
        let generated = stl_bytes(&part.mesh(), &format!("ForceLab {} (generated)", part.name()));
        assert!(
            committed == generated,
            "{} differs: run forcelab workpiece make all --out assets/workpieces",
            part.name()
        );
    }
}

/// A mesh with flipped and duplicate triangles loads with warnings; a scenario naming an empty
/// one stops with the file, line and field.
#[test]
fn the_cli_reports_what_a_mesh_needed_and_refuses_an_unusable_one() {
    let dir = scratch_dir("bad-mesh");
    let mut mesh = ShippedPart::WeldPlate.mesh();
    mesh.1[5].swap(1, 2);
    let dup = mesh.1[7];
    mesh.1.push(dup);
    write_stl(&dir.join("repaired.stl"), &mesh, "repaired").unwrap();
    let out = std::process::Command::new(forcelab_bin())
        .args(["workpiece", "inspect"])
        .arg(dir.join("repaired.stl"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("turned over 1 triangles") && text.contains("dropped 1 duplicate"),
        "{text}"
    );

    std::fs::write(dir.join("empty.stl"), "solid x\nendsolid x\n").unwrap();
    let text = std::fs::read_to_string(asset("scenarios/puma-grind-weld-plate.toml"))
        .unwrap()
        .replace("builtin:weld-plate", "empty.stl");
    std::fs::write(dir.join("bad.toml"), text).unwrap();
    let out = std::process::Command::new(forcelab_bin())
        .arg("run")
        .arg(dir.join("bad.toml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("bad.toml:") && err.contains("environment.surface.file") && err.contains("no triangles"),
        "{err}"
    );
}

/// `scenario new --workpiece`: the user's part placed where the task's table would be, with a
/// raster over it, checked by simulation when generated; the written file runs.
#[test]
fn scenario_new_puts_the_users_part_under_the_arm() {
    let dir = scratch_dir("scenario-new-workpiece");
    std::fs::copy(asset("ur5e.urdf"), dir.join("ur5e.urdf")).unwrap();
    std::fs::copy(asset("workpieces/door-panel.stl"), dir.join("part.stl")).unwrap();
    let out = std::process::Command::new(forcelab_bin())
        .current_dir(&dir)
        .args([
            "scenario",
            "new",
            "--urdf",
            "ur5e.urdf",
            "--task",
            "flat",
            "--workpiece",
            "part.stl",
            "--out",
            "polish.toml",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("checked when generated"), "{text}");
    let scenario = std::fs::read_to_string(dir.join("polish.toml")).unwrap();
    for want in [
        "kind = \"mesh\"",
        "file = \"part.stl\"",
        "[task.surface_path]",
        "kind = \"raster\"",
    ] {
        assert!(scenario.contains(want), "{want} missing:\n{scenario}");
    }
    let mut sim = Simulation::new(scenario::load_file(&dir.join("polish.toml")).unwrap()).unwrap();
    sim.run().unwrap();
    let m = sim.metrics();
    assert!(m.rms_error_moving_n.unwrap() < 0.05 * m.force_desired_n, "{m:?}");
    assert_eq!(m.contact_losses, 0);
}
