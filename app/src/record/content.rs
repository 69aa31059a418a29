//! What a recording contains: the blueprint (the viewer's layout), the static scene (scenario
//! text, run info, the arm's meshes per body, the surface) and the time series, gains and
//! per-frame poses in columns. The recording thread (`mod.rs`) calls these; nothing here knows
//! about threads or the simulation's timing.

use rerun::blueprint::{Blueprint, ContainerLike, Horizontal, Spatial3DView, TimeSeriesView, Vertical};
use sim_core::trace::{JointValues, TraceRow};

use super::{ContactFrame, FrameLog, RENDER_ENTITY, Setup, colour, f32s};

/// One plot's time series: its entity, the names of its scalars (given the arm's joints), and how a
/// trace row fills them.
struct Series {
    path: &'static str,
    names: fn(&[String]) -> Vec<String>,
    /// Appends the series' values of one row (its joint values: tau, w_hat, w_true, q).
    fill: fn(&TraceRow, &JointValues<'_>, &mut Vec<f64>),
}

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// The joint angles at each row's time, rad (a recording read back as a log: `as_log`).
pub(super) const JOINT_ANGLES: &str = "plots/joint_angles";
/// The force sensor's reading (noise, bias and filter included) in world axes, N.
pub(super) const SENSOR_FORCE: &str = "plots/sensor_force";
/// The commanded joint torques, N m.
pub(super) const TORQUE: &str = "plots/torque";

/// One entity per plot with one scalar per signal in each row: one time column per plot instead
/// of one per signal (the encoding cost is per chunk and per column).
const SERIES: [Series; 8] = [
    Series {
        path: "plots/force",
        names: |_| names(&["desired", "measured", "true"]),
        fill: |r, _, v| v.extend([r.force_desired_n, r.force_n, r.force_true_n]),
    },
    Series {
        path: "plots/force_error",
        names: |_| names(&["error", "integral_term"]),
        fill: |r, _, v| v.extend([r.force_desired_n - r.force_n, r.integral_n]),
    },
    Series {
        path: "plots/position",
        names: |_| names(&["tip", "real_wall", "estimated_wall"]),
        fill: |r, _, v| v.extend([r.tip_force_axis_m, r.wall_depth_m, r.wall_estimate_m]),
    },
    Series {
        path: "plots/contact",
        names: |_| names(&["in_contact", "stiffness_n_per_m"]),
        fill: |r, _, v| v.extend([f64::from(u8::from(r.in_contact)), r.stiffness_n_per_m]),
    },
    Series {
        path: TORQUE,
        names: |joints| (0..joints.len()).map(|j| format!("joint{j}")).collect(),
        fill: |_, j, v| v.extend_from_slice(j.tau_n_m),
    },
    Series {
        path: JOINT_ANGLES,
        // The URDF's joint names: a recording read back as a log is checked against the arm.
        names: |joints| joints.to_vec(),
        fill: |_, j, v| v.extend_from_slice(j.q_rad),
    },
    Series {
        path: SENSOR_FORCE,
        names: |_| names(&["x", "y", "z"]),
        fill: |r, _, v| v.extend(r.force_sensor_world_n),
    },
    Series {
        path: "plots/tde",
        names: |joints| {
            let dof = joints.len();
            (0..dof)
                .map(|j| format!("w_hat_{j}"))
                .chain((0..dof).map(|j| format!("w_true_{j}")))
                .collect()
        },
        fill: |_, j, v| {
            v.extend_from_slice(j.w_hat_n_m);
            v.extend_from_slice(j.w_true_n_m);
        },
    },
];

/// The layout: the 3-D view (and the rendered frames) on the left, one plot per series group on
/// the right.
pub(super) fn blueprint(setup: &Setup) -> Blueprint {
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
    if setup.tde {
        plots.push(
            TimeSeriesView::new("TDE estimate vs true w (N m)")
                .with_origin("plots/tde")
                .into(),
        );
    }
    // The side panels start collapsed: the 3-D view fills the left half, the plots the right.
    let collapsed = rerun::blueprint::components::PanelState::Collapsed;
    let scene_views: ContainerLike = if setup.frames {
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
    Blueprint::new(Horizontal::new([scene_views, Vertical::new(plots).into()]))
        .with_blueprint_panel(rerun::blueprint::BlueprintPanel::from_state(collapsed))
        .with_selection_panel(rerun::blueprint::SelectionPanel::from_state(collapsed))
        .with_time_panel(
            rerun::blueprint::TimePanel::new()
                .with_state(collapsed)
                .with_timeline("sim_time"),
        )
}

/// The arm: per body, its visuals tessellated into one mesh in the body's frame, logged on
/// the body's own entity (which carries its per-frame transform). One entity and one chunk per
/// body rather than per visual primitive: writing a recording costs mostly per chunk and per
/// entity and component (the footer's index), not per byte.
fn log_arm(rec: &rerun::RecordingStream, setup: &Setup, scene: &sim_core::scene::SceneStatic) -> anyhow::Result<()> {
    // Index 0: the fixed base; b + 1: moving body b.
    let mut meshes = vec![(crate::render::geometry::MeshData::default(), Vec::new()); setup.body_paths.len() + 1];
    for visual in &scene.visuals {
        let body_from_mesh = crate::render::mat4(&visual.body_from_visual);
        for (mut part, rgba) in crate::render::visual_parts(&visual.shape, visual.rgba, visual.rgba_from_urdf) {
            for v in &mut part.vertices {
                v.position = body_from_mesh.transform_point3(v.position.into()).to_array();
                v.normal = body_from_mesh.transform_vector3(v.normal.into()).to_array();
            }
            let (mesh, colors) = &mut meshes[visual.body.map_or(0, |b| b + 1)];
            mesh.append(&part);
            colors.resize(mesh.vertices.len(), colour(rgba));
        }
    }
    let paths = std::iter::once(&setup.base_path).chain(&setup.body_paths);
    for (path, (mesh, colors)) in paths.zip(meshes) {
        if mesh.vertices.is_empty() {
            continue;
        }
        rec.log_static(
            path.as_str(),
            &rerun::Mesh3D::new(mesh.vertices.iter().map(|v| v.position))
                .with_vertex_normals(mesh.vertices.iter().map(|v| v.normal))
                .with_vertex_colors(colors)
                .with_triangle_indices(
                    mesh.indices
                        .chunks_exact(3)
                        .map(|t| rerun::datatypes::UVec3D::from([t[0], t[1], t[2]])),
                ),
        )?;
    }
    Ok(())
}

/// Scenario text, run info, axes, the arm's visuals, the series' names, the surface.
pub(super) fn log_static_scene(rec: &rerun::RecordingStream, setup: &Setup) -> anyhow::Result<()> {
    rec.log_static("info/scenario", &rerun::TextDocument::new(setup.scenario_text.as_str()))?;
    rec.log_static("info/run", &rerun::TextDocument::new(setup.run_info.as_str()))?;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let scene = setup.model.scene_static();
    log_arm(rec, setup, &scene)?;
    let joints: Vec<String> = setup.model.plant.model.joints.iter().map(|j| j.name.clone()).collect();
    for series in &SERIES {
        rec.log_static(
            series.path,
            &rerun::SeriesLines::new().with_names((series.names)(&joints)),
        )?;
    }
    rec.log_static(
        "plots/gains",
        &rerun::SeriesLines::new().with_names(setup.gain_names.iter().map(String::as_str)),
    )?;
    rec.log_static(
        "world/contact/point",
        &rerun::Points3D::update_fields()
            .with_radii([sim_core::scene::CONTACT_DOT_RADIUS_M as f32])
            .with_colors([rerun::Color::from_unmultiplied_rgba(
                (crate::render::CONTACT_RGBA[0] * 255.0).round() as u8,
                (crate::render::CONTACT_RGBA[1] * 255.0).round() as u8,
                (crate::render::CONTACT_RGBA[2] * 255.0).round() as u8,
                255,
            )]),
    )?;
    // Both force arrows in one entity (one chunk a frame block): measured first, desired second.
    rec.log_static(
        "world/contact/forces",
        &rerun::Arrows3D::update_fields()
            .with_colors([
                rerun::Color::from_rgb(31, 119, 180),
                rerun::Color::from_rgb(214, 39, 40),
            ])
            .with_labels(["measured", "desired"])
            .with_show_labels(false),
    )?;
    let mesh = &scene.surface;
    rec.log_static(
        "world/surface",
        &rerun::Mesh3D::new(mesh.positions.iter().map(|p| f32s(*p)))
            .with_vertex_normals(mesh.normals.iter().map(|n| f32s(*n)))
            .with_triangle_indices(mesh.triangles.iter().map(|t| rerun::datatypes::UVec3D::from(*t)))
            .with_albedo_factor(rerun::datatypes::Rgba32::from_unmultiplied_rgba(150, 170, 190, 255)),
    )?;
    if scene.planned_path_world.len() >= 2 {
        rec.log_static(
            "world/planned_path",
            &rerun::LineStrips3D::new([scene.planned_path_world.iter().map(|p| f32s(*p)).collect::<Vec<_>>()])
                .with_colors([rerun::Color::from_rgb(240, 240, 240)]),
        )?;
    }
    Ok(())
}

/// Sends `rows` as one chunk per plot.
pub(super) fn send_rows(
    rec: &rerun::RecordingStream,
    rows: &[TraceRow],
    joints: &[f64],
    dof: usize,
) -> anyhow::Result<()> {
    let times: Vec<f64> = rows.iter().map(|r| r.time_s).collect();
    let mut values = Vec::new();
    for series in &SERIES {
        values.clear();
        for (k, r) in rows.iter().enumerate() {
            let v = joints.get(4 * dof * k..4 * dof * (k + 1)).unwrap_or_default();
            let j = JointValues {
                tau_n_m: v.get(..dof).unwrap_or_default(),
                w_hat_n_m: v.get(dof..2 * dof).unwrap_or_default(),
                w_true_n_m: v.get(2 * dof..3 * dof).unwrap_or_default(),
                q_rad: v.get(3 * dof..).unwrap_or_default(),
            };
            (series.fill)(r, &j, &mut values);
        }
        let k = values.len() / rows.len().max(1);
        rec.send_columns(
            series.path,
            [rerun::TimeColumn::new_duration_secs("sim_time", times.iter().copied())],
            rerun::Scalars::update_fields()
                .with_scalars(values.iter().copied())
                .columns(std::iter::repeat_n(k, rows.len()))?,
        )?;
    }
    Ok(())
}

/// The gains, one entity with a scalar per gain (named in the static scene), at the trace's
/// first and last times.
pub(super) fn send_gains(rec: &rerun::RecordingStream, gains: &[f64], ends_s: [f64; 2]) -> anyhow::Result<()> {
    let k = gains.len();
    rec.send_columns(
        "plots/gains",
        [rerun::TimeColumn::new_duration_secs("sim_time", ends_s)],
        rerun::Scalars::update_fields()
            .with_scalars(gains.iter().chain(gains).copied())
            .columns([k, k])?,
    )?;
    Ok(())
}

/// The per-frame poses, the tip, the contact point and the force arrows, in columns; the tip's
/// positions are added to `tip_path`.
pub(super) fn send_frames(
    rec: &rerun::RecordingStream,
    setup: &Setup,
    log: &FrameLog,
    tip_path: &mut Vec<[f32; 3]>,
) -> anyhow::Result<()> {
    if log.times.is_empty() {
        return Ok(());
    }
    tip_path.extend_from_slice(&log.tip_path);
    let frames = || {
        [rerun::TimeColumn::new_duration_secs(
            "sim_time",
            log.times.iter().copied(),
        )]
    };
    for (path, poses) in setup.body_paths.iter().zip(&log.body_poses) {
        let translations: Vec<[f32; 3]> = poses.iter().map(|x| f32s(x.translation)).collect();
        let mats: Vec<[[f32; 3]; 3]> = poses
            .iter()
            .map(|x| {
                let r = x.rotation.as_mat3();
                [r.x_axis.to_array(), r.y_axis.to_array(), r.z_axis.to_array()]
            })
            .collect();
        rec.send_columns(
            path.as_str(),
            frames(),
            rerun::Transform3D::update_fields()
                .with_many_translation(translations)
                .with_many_mat3x3(mats)
                .columns_of_unit_batches()?,
        )?;
    }
    let n = log.times.len();
    rec.send_columns(
        "world/tip",
        frames(),
        rerun::Points3D::update_fields()
            .with_positions(log.tip_path.iter().copied())
            .with_radii(vec![setup.model.environment.tool_radius_m as f32; n])
            .columns_of_unit_batches()?,
    )?;
    // Contact point and arrows: one instance on frames in contact, none otherwise.
    let lengths: Vec<usize> = log.contacts.iter().map(|c| usize::from(c.is_some())).collect();
    let touching: Vec<&ContactFrame> = log.contacts.iter().flatten().collect();
    rec.send_columns(
        "world/contact/point",
        frames(),
        rerun::Points3D::update_fields()
            .with_positions(touching.iter().map(|c| c.0))
            .columns(lengths.iter().copied())?,
    )?;
    rec.send_columns(
        "world/contact/forces",
        frames(),
        rerun::Arrows3D::update_fields()
            .with_vectors(touching.iter().flat_map(|c| [c.1, c.2]))
            .with_origins(touching.iter().flat_map(|c| [c.0, c.0]))
            .columns(lengths.iter().map(|n| 2 * n))?,
    )?;
    Ok(())
}
