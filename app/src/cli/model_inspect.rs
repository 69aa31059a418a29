//! `forcelab model inspect`: the joints (in the order of q), limits, bodies, masses and rotor
//! data of a model, as text or JSON.

use std::io::Write;

use serde::Serialize;
use sim_core::RobotModel;
use sim_core::description::JointType;
use sim_core::plant::JointFriction;

#[derive(Serialize)]
struct JointInfo<'a> {
    name: &'a str,
    /// revolute, continuous or prismatic.
    #[serde(rename = "type")]
    joint_type: &'static str,
    /// The unit of q and the limits: rad or m.
    unit: &'static str,
    /// Unit axis in the joint frame.
    axis: [f64; 3],
    /// Limits in `unit` (null for a continuous joint).
    lower: Option<f64>,
    upper: Option<f64>,
    /// Limits in degrees (rotational joints with limits only).
    lower_deg: Option<f64>,
    upper_deg: Option<f64>,
    /// Joints that mimic this one: q_follower = multiplier * q + offset. They are not
    /// coordinates of their own.
    followers: Vec<Follower<'a>>,
    rotor_inertia_kg_m2: f64,
    rotor_inertia_applied: bool,
    drive: Option<sim_core::description::Drive>,
    link_side_friction: Option<JointFriction>,
}

#[derive(Serialize)]
struct Follower<'a> {
    name: &'a str,
    multiplier: f64,
    offset: f64,
}

#[derive(Serialize)]
struct BodyInfo<'a> {
    link: &'a str,
    mass_kg: f64,
    com_m: [f64; 3],
    inertia_about_com_kg_m2: [[f64; 3]; 3],
}

#[derive(Serialize)]
struct LinkInfo<'a> {
    name: &'a str,
    body: Option<&'a str>,
}

#[derive(Serialize)]
struct Inspect<'a> {
    robot: &'a str,
    source: &'a str,
    dof: usize,
    moving_mass_kg: f64,
    gravity_m_per_s2: [f64; 3],
    locked_joints: &'a [(String, f64)],
    /// What the loader changed or left out (a repaired inertia, an ignored mimic).
    load_warnings: &'a [String],
    joints: Vec<JointInfo<'a>>,
    bodies: Vec<BodyInfo<'a>>,
    links: Vec<LinkInfo<'a>>,
}

pub(super) fn inspect(model: &RobotModel, json: bool, out: &mut impl Write) -> anyhow::Result<()> {
    let info = Inspect {
        robot: &model.name,
        source: &model.source_name,
        dof: model.dof(),
        moving_mass_kg: model.moving_mass_kg(),
        gravity_m_per_s2: model.gravity_world.to_array(),
        locked_joints: &model.locked_joints,
        load_warnings: &model.load_warnings,
        joints: (0..model.joints.len()).map(|i| joint_info(model, i)).collect(),
        bodies: model
            .bodies
            .iter()
            .zip(&model.body_names)
            .map(|(b, name)| BodyInfo {
                link: name,
                mass_kg: b.mass_kg,
                com_m: b.com.to_array(),
                inertia_about_com_kg_m2: b.inertia_about_com.transpose().to_cols_array_2d(),
            })
            .collect(),
        links: model
            .links
            .iter()
            .map(|l| LinkInfo {
                name: &l.name,
                body: l.body.map(|b| model.body_names[b].as_str()),
            })
            .collect(),
    };
    if json {
        serde_json::to_writer_pretty(&mut *out, &info)?;
        writeln!(out)?;
        return Ok(());
    }
    write_inspect_text(&info, out)
}

/// Joint `i`'s row of `model inspect`.
fn joint_info(model: &RobotModel, i: usize) -> JointInfo<'_> {
    let j = &model.joints[i];
    let finite = |v: f64| v.is_finite().then_some(v);
    let deg = |v: f64| {
        (j.joint_type != JointType::Prismatic)
            .then_some(v.to_degrees())
            .and_then(finite)
    };
    JointInfo {
        name: &j.name,
        joint_type: j.joint_type.as_str(),
        unit: j.joint_type.unit(),
        axis: model.tree[j.body].axis.to_array(),
        lower: finite(j.lower),
        upper: finite(j.upper),
        lower_deg: deg(j.lower),
        upper_deg: deg(j.upper),
        followers: j
            .followers
            .iter()
            .map(|(name, multiplier, offset)| Follower {
                name,
                multiplier: *multiplier,
                offset: *offset,
            })
            .collect(),
        rotor_inertia_kg_m2: model.rotor_inertia_data[i],
        rotor_inertia_applied: model.armature[i] != 0.0,
        drive: j.drive,
        link_side_friction: j.drive.as_ref().map(JointFriction::from_drive),
    }
}

/// `model inspect` as text: the joints' and the bodies' tables, then the links.
fn write_inspect_text(info: &Inspect<'_>, out: &mut impl Write) -> anyhow::Result<()> {
    writeln!(out, "robot {} from {}", info.robot, info.source)?;
    writeln!(
        out,
        "{} moving joints, moving mass {:.3} kg, gravity {:?} m/s^2",
        info.dof, info.moving_mass_kg, info.gravity_m_per_s2
    )?;
    for (name, angle) in info.locked_joints {
        writeln!(out, "locked: {name} at {angle} rad")?;
    }
    for w in info.load_warnings {
        writeln!(out, "warning: {w}")?;
    }
    let width = info.joints.iter().map(|j| j.name.len()).max().unwrap_or(5).max(10);
    writeln!(
        out,
        "\n{:<width$} {:<10} {:>22} {:>18} {:>14} {:>8}",
        "joint", "type", "limits (deg or m)", "axis", "G^2 Jm kg m^2", "applied"
    )?;
    for j in &info.joints {
        let limits = match (j.lower_deg, j.upper_deg, j.lower, j.upper) {
            (Some(lo), Some(hi), _, _) => format!("{lo:.1} .. {hi:.1} deg"),
            (_, _, Some(lo), Some(hi)) => format!("{lo:.3} .. {hi:.3} m"),
            _ => "none".to_string(),
        };
        writeln!(
            out,
            "{:<width$} {:<10} {:>22} {:>18} {:>14.5} {:>8}",
            j.name,
            j.joint_type,
            limits,
            format!("({:.2}, {:.2}, {:.2})", j.axis[0], j.axis[1], j.axis[2]),
            j.rotor_inertia_kg_m2,
            if j.rotor_inertia_applied { "yes" } else { "no" }
        )?;
        for f in &j.followers {
            writeln!(
                out,
                "{:<width$}   mimicked by {} (q = {} * q_{} + {}; not a coordinate of its own)",
                "", f.name, f.multiplier, j.name, f.offset
            )?;
        }
    }
    writeln!(
        out,
        "\n{:<10} {:>9} {:>28}  diagonal of I about COM, body axes (kg m^2)",
        "body", "mass kg", "com (m, body frame)"
    )?;
    for b in &info.bodies {
        let i = b.inertia_about_com_kg_m2;
        writeln!(
            out,
            "{:<10} {:>9.4} {:>28}  {:.5} {:.5} {:.5}",
            b.link,
            b.mass_kg,
            format!("({:.4}, {:.4}, {:.4})", b.com_m[0], b.com_m[1], b.com_m[2]),
            i[0][0],
            i[1][1],
            i[2][2]
        )?;
    }
    writeln!(
        out,
        "\nlinks: {}",
        info.links
            .iter()
            .map(|l| format!("{} -> {}", l.name, l.body.unwrap_or("base")))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    Ok(())
}
