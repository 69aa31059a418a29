//! `forcelab model bench|render|energy`: timing the algorithms on any arm, drawing it, and the
//! integrator's energy check (the rest of `forcelab model` is in `model_cmd.rs`).

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use anyhow::bail;
use sim_core::RobotModel;
use sim_core::dynamics::{DynamicsWorkspace, crba, forward_dynamics, gravity_torque, rnea};
use sim_core::linalg::MAX_DOF;
use sim_core::plant::{Integrator, Plant, PlantState};
use sim_core::rng::SplitMix64;

/// One timed call on a state's (q, qd, qdd or tau) slices, returning a value to keep.
type StateCall<'a> = dyn FnMut(&[f64], &[f64], &[f64]) -> f64 + 'a;

pub(super) fn bench(model: &RobotModel, iters: usize, out: &mut impl Write) -> anyhow::Result<()> {
    if iters < 1000 {
        bail!("--iters {iters}: use at least 1000 calls for a meaningful median");
    }
    let n = model.dof();
    let mut rng = SplitMix64::new(2024);
    // The states packed (3 n values each): 1024 full-size joint arrays would be 768 KiB and
    // measure the cache rather than the algorithms.
    let count = 1024;
    let mut states: Vec<f64> = Vec::with_capacity(count * 3 * n);
    for _ in 0..count {
        let mut s = vec![0.0; 3 * n];
        for i in 0..n {
            let j = &model.joints[i];
            let (lo, hi) = (j.lower.max(-3.0), j.upper.min(3.0));
            s[i] = lo + (hi - lo) * rng.next_f64();
            s[n + i] = 2.0 * rng.next_f64() - 1.0;
            s[2 * n + i] = 2.0 * rng.next_f64() - 1.0;
        }
        states.extend_from_slice(&s);
    }
    let mut ws = DynamicsWorkspace::new(model);
    // Batches of 1024 calls; the median over batches of the per-call time resists noise.
    let batches = (iters / count).max(5);
    let mut sink = 0.0;
    let mut time = |f: &mut StateCall<'_>| -> f64 {
        let mut per_call = Vec::with_capacity(batches);
        for _ in 0..batches {
            let t0 = Instant::now();
            for s in states.chunks_exact(3 * n.max(1)) {
                sink += f(&s[..n], &s[n..2 * n], &s[2 * n..]);
            }
            per_call.push(t0.elapsed().as_nanos() as f64 / count as f64);
        }
        per_call.sort_by(f64::total_cmp);
        per_call[per_call.len() / 2]
    };
    let rnea_ns = time(&mut |q, qd, qdd| rnea(model, &mut ws, q, qd, qdd, &[])[0]);
    let crba_ns = time(&mut |q, _, _| crba(model, &mut ws, q).get(0, 0));
    let fd_ns = time(&mut |q, qd, tau| forward_dynamics(model, &mut ws, q, qd, tau, &[]).map_or(f64::NAN, |a| a[0]));
    let gravity_ns = time(&mut |q, _, _| gravity_torque(model, &mut ws, q)[1]);
    writeln!(out, "rnea_ns {rnea_ns:.1}")?;
    writeln!(out, "crba_ns {crba_ns:.1}")?;
    writeln!(out, "forward_dynamics_ns {fd_ns:.1}")?;
    writeln!(out, "gravity_ns {gravity_ns:.1}")?;
    let crba_pass = if model.has_axis_aligned_chain() {
        "the axis-aligned chain pass (joint axes and fixed rotations on coordinate axes)"
    } else {
        "the general pass"
    };
    writeln!(out, "# CRBA: {crba_pass}")?;
    // Printed so the optimiser cannot drop the work; NaN would mean a failed solve.
    writeln!(
        out,
        "# {} joints, {} calls each, checksum {sink:.3e}",
        n,
        batches * count
    )?;
    Ok(())
}

/// `forcelab model render`: the arm alone, its meshes drawn by the offscreen renderer.
pub(super) fn render(
    model: &RobotModel,
    q: &[f64],
    png: &Path,
    (w, h): (u32, u32),
    camera_spec: Option<&str>,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    let scene = sim_core::scene::arm_scene(model);
    let frame = sim_core::scene::arm_frame(model, q);
    let mut camera = crate::render::default_camera(&scene, &frame);
    if let Some(spec) = camera_spec {
        camera.apply_spec(spec).map_err(|e| anyhow::anyhow!("--camera: {e}"))?;
    }
    let mut offscreen = crate::render::offscreen::Offscreen::new()?;
    offscreen.renderer.set_scene(&scene, &frame);
    let view = crate::render::SceneView {
        frame: &frame,
        tip_path_world_m: &[],
        tip_path_force_n: &[],
        ghost_world_from_body: None,
    };
    let image = offscreen.capture(&view, &camera, w, h)?;
    crate::export::save_png(&image, png)?;
    let triangles: usize = model
        .visuals
        .iter()
        .map(|v| match &v.visual.shape {
            sim_core::description::Shape::Mesh { mesh, .. } => mesh.triangle_count(),
            _ => 0,
        })
        .sum();
    writeln!(
        out,
        "wrote {} ({w}x{h}: {} with {} visuals, {triangles} mesh triangles, on {})",
        png.display(),
        model.name,
        model.visuals.len(),
        offscreen.gpu.describe()
    )?;
    Ok(())
}

pub(super) fn energy(
    model: &RobotModel,
    seconds: f64,
    dt: f64,
    integrator: Integrator,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    let plant = Plant::frictionless(model.clone());
    let n = model.dof();
    let mut ws = DynamicsWorkspace::new(model);
    // The PUMA's test pose, repeated for longer arms and clamped into each joint's limits.
    let q_pattern: [f64; 6] = [0.3, 0.6, 2.5, 0.2, 0.5, 0.1];
    let qd_pattern = [0.5, -0.3, 0.4, 1.0, -0.8, 0.6];
    let q0: Vec<f64> = (0..n)
        .map(|i| q_pattern[i % 6].clamp(model.joints[i].lower, model.joints[i].upper))
        .collect();
    let mut s = PlantState::at_rest(&q0);
    for i in 0..n {
        s.qd[i] = qd_pattern[i % 6];
    }
    let s0_qd = s.qd;
    let e0 = plant.energy(&mut ws, &s.q, &s.qd);
    let steps = (seconds / dt).round() as u64;
    let mut worst: f64 = 0.0;
    let t0 = Instant::now();
    for _ in 0..steps {
        plant.step(&mut ws, &mut s, &[0.0; MAX_DOF], &mut |_, _, _| None, dt, integrator)?;
        worst = worst.max((plant.energy(&mut ws, &s.q, &s.qd) - e0).abs());
    }
    let drift = plant.energy(&mut ws, &s.q, &s.qd) - e0;
    writeln!(
        out,
        "integrator {integrator:?}, dt {dt} s, {seconds} s, {steps} steps, start q {:?} qd {:?}",
        &q0[..n],
        &s0_qd[..n]
    )?;
    writeln!(out, "initial_energy_j {e0:.6}")?;
    writeln!(out, "final_drift_j {drift:.3e}")?;
    writeln!(out, "max_abs_error_j {worst:.3e}")?;
    writeln!(out, "relative_max_error {:.3e}", worst / e0.abs().max(1e-12))?;
    writeln!(out, "wall_s {:.3}", t0.elapsed().as_secs_f64())?;
    Ok(())
}
