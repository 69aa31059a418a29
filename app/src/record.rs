//! Rerun recordings of a run (`forcelab run --rrd FILE`): the arm from its URDF visuals with
//! per-link transforms at a visual rate, the surface mesh, the tip's path, the contact point,
//! measured and desired force arrows, and the trace as time series on the `sim_time` timeline,
//! with a blueprint laying out the 3-D view and the plots. The scenario text, seed and
//! controller are stored in the recording.
//!
//! The file is closed properly whatever happens: the stream is flushed when this value is
//! dropped, which also happens while a panic unwinds, and the runner drops it after a simulation
//! error or Ctrl-C (see `run_cmd`).

use std::path::Path;

use anyhow::Context;
use rerun::blueprint::{Blueprint, ContainerLike, Horizontal, Spatial3DView, TimeSeriesView, Vertical};
use sim_core::description::Shape;
use sim_core::sim::Simulation;
use sim_core::spatial::Iso;

/// Entity of the offscreen-rendered frames.
pub const RENDER_ENTITY: &str = "render/frame";

/// Force arrows: metres of arrow per newton (the renderer's scale).
pub const ARROW_M_PER_N: f64 = crate::render::ARROW_M_PER_N as f64;

/// Entity path of a body.
fn body_path(sim: &Simulation, body: Option<usize>) -> String {
    match body {
        Some(b) => format!("world/arm/{}", sim.plant.model.body_names[b]),
        None => "world/arm/base".to_string(),
    }
}

fn f32s(v: glam::DVec3) -> [f32; 3] {
    // Display data: f32 is what the viewer takes.
    v.as_vec3().to_array()
}

fn transform(x: &Iso) -> rerun::Transform3D {
    let r = x.rotation.as_mat3();
    rerun::Transform3D::from_translation_mat3x3(
        f32s(x.translation),
        [r.x_axis.to_array(), r.y_axis.to_array(), r.z_axis.to_array()],
    )
}

fn colour(rgba: [f32; 4]) -> rerun::Color {
    let c = rgba.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
    rerun::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
}

/// The contact point and the measured and desired force arrows of one frame, world frame.
type ContactFrame = ([f32; 3], [f32; 3], [f32; 3]);

/// Picks one arrow's vector out of a [`ContactFrame`].
type ArrowOf = fn(&ContactFrame) -> [f32; 3];

/// A recording in progress. Per-frame data is kept in memory during the run and sent in
/// columns at the end, so that recording costs the simulation loop almost nothing.
pub struct Recorder {
    rec: rerun::RecordingStream,
    visual_period_s: f64,
    next_visual_s: f64,
    frame_times: Vec<f64>,
    /// Per body: world_from_body per frame.
    body_poses: Vec<Vec<Iso>>,
    tip_path: Vec<[f32; 3]>,
    /// Per frame: the contact, when touching.
    contacts: Vec<Option<ContactFrame>>,
}

impl Recorder {
    /// Opens `path` and logs everything static: layout, scenario, arm visuals, surface.
    /// With `frames`, the layout also shows the offscreen-rendered frames (see [`Self::log_image`]).
    pub fn create(path: &Path, sim: &Simulation, visual_rate_hz: f64, frames: bool) -> anyhow::Result<Self> {
        let dof = sim.plant.model.dof();
        let mut plots: Vec<ContainerLike> = vec![
            TimeSeriesView::new("contact force (N)")
                .with_origin("plots/force")
                .into(),
            TimeSeriesView::new("force error f_d - f (N)")
                .with_origin("plots/force_error")
                .into(),
            TimeSeriesView::new("along the force axis (m)")
                .with_origin("plots/position")
                .into(),
            TimeSeriesView::new("joint torques (N m)")
                .with_origin("plots/torque")
                .into(),
        ];
        if matches!(
            sim.controller.config().inner_loop,
            sim_core::control::InnerLoop::Tde { .. }
        ) {
            plots.push(
                TimeSeriesView::new("TDE estimate vs true w (N m)")
                    .with_origin("plots/tde")
                    .into(),
            );
        }
        // The side panels start collapsed: the 3-D view fills the left half, the plots the right.
        let collapsed = rerun::blueprint::components::PanelState::Collapsed;
        let scene_views: ContainerLike = if frames {
            Vertical::new([
                Spatial3DView::new("arm and surface").with_origin("world").into(),
                rerun::blueprint::Spatial2DView::new("rendered frames")
                    .with_origin(RENDER_ENTITY)
                    .into(),
            ])
            .into()
        } else {
            Spatial3DView::new("arm and surface").with_origin("world").into()
        };
        let blueprint = Blueprint::new(Horizontal::new([scene_views, Vertical::new(plots).into()]))
            .with_blueprint_panel(rerun::blueprint::BlueprintPanel::from_state(collapsed))
            .with_selection_panel(rerun::blueprint::SelectionPanel::from_state(collapsed))
            .with_time_panel(
                rerun::blueprint::TimePanel::new()
                    .with_state(collapsed)
                    .with_timeline("sim_time"),
            );
        let rec = rerun::RecordingStreamBuilder::new("forcelab")
            .with_blueprint(blueprint)
            .save(path)
            .with_context(|| format!("cannot create the recording {}", path.display()))?;
        let s = &sim.loaded.scenario;
        rec.log_static("info/scenario", &rerun::TextDocument::new(sim.loaded.text.clone()))?;
        rec.log_static(
            "info/run",
            &rerun::TextDocument::new(format!(
                "scenario: {}\nfile: {}\nseed: {}\ncontroller: {}\n",
                s.name,
                sim.loaded.source_name,
                s.seed,
                serde_json::to_string(&s.controller).unwrap_or_default()
            )),
        )?;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        // The arm: each visual under its body's entity, placed by a static transform.
        for (k, v) in sim.plant.model.visuals.iter().enumerate() {
            let entity = format!(
                "{}/{}_{k}",
                body_path(sim, v.body),
                v.visual.name.replace(['/', ' '], "_")
            );
            rec.log_static(entity.as_str(), &transform(&v.body_from_visual))?;
            let color = colour(v.visual.rgba);
            match v.visual.shape {
                Shape::Box { size_m } => rec.log_static(
                    entity.as_str(),
                    &rerun::Boxes3D::from_half_sizes([size_m.map(|s| (0.5 * s) as f32)])
                        .with_colors([color])
                        .with_fill_mode(rerun::FillMode::Solid),
                )?,
                Shape::Cylinder { radius_m, length_m } => rec.log_static(
                    entity.as_str(),
                    &rerun::Cylinders3D::from_lengths_and_radii([length_m as f32], [radius_m as f32])
                        .with_colors([color])
                        .with_fill_mode(rerun::FillMode::Solid),
                )?,
                Shape::Sphere { radius_m } => rec.log_static(
                    entity.as_str(),
                    &rerun::Ellipsoids3D::from_radii([radius_m as f32])
                        .with_colors([color])
                        .with_fill_mode(rerun::FillMode::Solid),
                )?,
            }
        }
        let mesh = sim.environment.surface.mesh(2000.0);
        rec.log_static(
            "world/surface",
            &rerun::Mesh3D::new(mesh.positions.iter().map(|p| f32s(*p)))
                .with_vertex_normals(mesh.normals.iter().map(|n| f32s(*n)))
                .with_triangle_indices(mesh.triangles.iter().map(|t| rerun::datatypes::UVec3D::from(*t)))
                .with_albedo_factor(rerun::datatypes::Rgba32::from_unmultiplied_rgba(150, 170, 190, 255)),
        )?;
        Ok(Self {
            rec,
            visual_period_s: 1.0 / visual_rate_hz,
            next_visual_s: 0.0,
            frame_times: Vec::new(),
            body_poses: vec![Vec::new(); dof],
            tip_path: Vec::new(),
            contacts: Vec::new(),
        })
    }

    /// Keeps the arm's pose, the tip and the contact if a visual frame is due at the current
    /// time (cheap: no logging happens here).
    pub fn frame(&mut self, sim: &Simulation) {
        let t = sim.state.time_s;
        if t + 1e-12 < self.next_visual_s {
            return;
        }
        self.next_visual_s += self.visual_period_s;
        self.push_frame(&sim.scene_frame());
    }

    /// Keeps one frame (the GUI's export feeds its history through this).
    pub fn push_frame(&mut self, f: &sim_core::scene::SceneFrame) {
        self.frame_times.push(f.time_s);
        for (poses, pose) in self.body_poses.iter_mut().zip(&f.world_from_body) {
            poses.push(*pose);
        }
        self.tip_path.push(f32s(f.tip_world_m));
        self.contacts.push(f.contact.map(|c| {
            (
                f32s(c.point_world_m),
                f32s(c.force_measured_world_n * ARROW_M_PER_N),
                f32s(c.force_desired_world_n * ARROW_M_PER_N),
            )
        }));
    }

    /// Logs one offscreen-rendered frame (PNG bytes) at sim time `time_s`.
    pub fn log_image(&self, time_s: f64, png: Vec<u8>) -> anyhow::Result<()> {
        self.rec.set_duration_secs("sim_time", time_s);
        self.rec.log(
            RENDER_ENTITY,
            &rerun::EncodedImage::from_file_contents(png).with_media_type(rerun::MediaType::PNG),
        )?;
        self.rec.reset_time();
        Ok(())
    }

    /// Sends the whole trace as time series (columnar) and closes the file.
    pub fn finish(self, sim: &Simulation) -> anyhow::Result<()> {
        let frames = || {
            [rerun::TimeColumn::new_duration_secs(
                "sim_time",
                self.frame_times.iter().copied(),
            )]
        };
        for (b, poses) in self.body_poses.iter().enumerate() {
            let translations: Vec<[f32; 3]> = poses.iter().map(|x| f32s(x.translation)).collect();
            let mats: Vec<[[f32; 3]; 3]> = poses
                .iter()
                .map(|x| {
                    let r = x.rotation.as_mat3();
                    [r.x_axis.to_array(), r.y_axis.to_array(), r.z_axis.to_array()]
                })
                .collect();
            self.rec.send_columns(
                body_path(sim, Some(b)).as_str(),
                frames(),
                rerun::Transform3D::update_fields()
                    .with_many_translation(translations)
                    .with_many_mat3x3(mats)
                    .columns_of_unit_batches()?,
            )?;
        }
        let n = self.frame_times.len();
        self.rec.send_columns(
            "world/tip",
            frames(),
            rerun::Points3D::update_fields()
                .with_positions(self.tip_path.clone())
                .with_radii(vec![sim.environment.tool_radius_m as f32; n])
                .columns_of_unit_batches()?,
        )?;
        self.rec.log_static(
            "world/tip_path",
            &rerun::LineStrips3D::new([self.tip_path.clone()]).with_colors([rerun::Color::from_rgb(31, 119, 180)]),
        )?;
        // Contact point and arrows: one instance on frames in contact, none otherwise.
        let lengths: Vec<usize> = self.contacts.iter().map(|c| usize::from(c.is_some())).collect();
        let touching: Vec<&ContactFrame> = self.contacts.iter().flatten().collect();
        self.rec.send_columns(
            "world/contact/point",
            frames(),
            rerun::Points3D::update_fields()
                .with_positions(touching.iter().map(|c| c.0))
                .columns(lengths.iter().copied())?,
        )?;
        let arrows: [(&str, ArrowOf, rerun::Color); 2] = [
            (
                "world/contact/measured_force",
                |c| c.1,
                rerun::Color::from_rgb(31, 119, 180),
            ),
            (
                "world/contact/desired_force",
                |c| c.2,
                rerun::Color::from_rgb(214, 39, 40),
            ),
        ];
        for (path, vector, colour) in arrows {
            self.rec.send_columns(
                path,
                frames(),
                rerun::Arrows3D::update_fields()
                    .with_vectors(touching.iter().map(|c| vector(c)))
                    .with_origins(touching.iter().map(|c| c.0))
                    .columns(lengths.iter().copied())?,
            )?;
            self.rec
                .log_static(path, &rerun::Arrows3D::update_fields().with_colors([colour]))?;
        }
        self.rec.log_static(
            "world/contact/point",
            &rerun::Points3D::update_fields()
                .with_radii([0.004])
                .with_colors([rerun::Color::from_rgb(255, 200, 0)]),
        )?;

        let rows = &sim.trace.rows;
        let times: Vec<f64> = rows.iter().map(|r| r.time_s).collect();
        // One entity per plot with one scalar per signal in each row: one time column per
        // group instead of one per signal (the encoding cost is per chunk and per column).
        let dof = sim.trace.dof;
        let send = |path: &str, names: Vec<String>, row: &dyn Fn(&sim_core::trace::TraceRow, &mut Vec<f64>)| {
            let k = names.len();
            let mut values = Vec::with_capacity(rows.len() * k);
            for r in rows {
                row(r, &mut values);
            }
            self.rec.send_columns(
                path,
                [rerun::TimeColumn::new_duration_secs("sim_time", times.iter().copied())],
                rerun::Scalars::update_fields()
                    .with_scalars(values)
                    .columns(std::iter::repeat_n(k, rows.len()))?,
            )?;
            self.rec
                .log_static(path, &rerun::SeriesLines::new().with_names(names))?;
            anyhow::Ok(())
        };
        let names = |list: &[&str]| list.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        send("plots/force", names(&["desired", "measured", "true"]), &|r, v| {
            v.extend([r.force_desired_n, r.force_n, r.force_true_n])
        })?;
        send("plots/force_error", names(&["error", "integral_term"]), &|r, v| {
            v.extend([r.force_desired_n - r.force_n, r.integral_n])
        })?;
        send(
            "plots/position",
            names(&["tip", "real_wall", "estimated_wall"]),
            &|r, v| v.extend([r.tip_force_axis_m, r.wall_depth_m, r.wall_estimate_m]),
        )?;
        send("plots/contact", names(&["in_contact", "stiffness_n_per_m"]), &|r, v| {
            v.extend([f64::from(u8::from(r.in_contact)), r.stiffness_n_per_m])
        })?;
        send(
            "plots/torque",
            (0..dof).map(|j| format!("joint{j}")).collect(),
            &|r, v| v.extend_from_slice(&r.tau_n_m[..dof]),
        )?;
        let tde_names = (0..dof)
            .map(|j| format!("w_hat_{j}"))
            .chain((0..dof).map(|j| format!("w_true_{j}")))
            .collect();
        send("plots/tde", tde_names, &|r, v| {
            v.extend_from_slice(&r.w_hat_n_m[..dof]);
            v.extend_from_slice(&r.w_true_n_m[..dof]);
        })?;
        // The gains are constant in a headless run: their value at the start and at the end.
        let g = &sim.controller.config().gains;
        let ends = [
            times.first().copied().unwrap_or(0.0),
            times.last().copied().unwrap_or(0.0),
        ];
        for (axis, gains) in [("force", &g.force), ("lateral", &g.lateral), ("path", &g.path)] {
            for (name, v) in [("m", gains.m), ("b", gains.b), ("k", gains.k)] {
                self.rec.send_columns(
                    format!("plots/gains/{axis}_{name}").as_str(),
                    [rerun::TimeColumn::new_duration_secs("sim_time", ends)],
                    rerun::Scalars::update_fields()
                        .with_scalars([v, v])
                        .columns_of_unit_batches()?,
                )?;
            }
        }
        self.rec.flush_blocking().context("cannot flush the recording")?;
        Ok(())
    }
}
