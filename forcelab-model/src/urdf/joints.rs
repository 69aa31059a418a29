//! The joints of a URDF: each joint's kind (fixed, revolute, continuous, prismatic; floating and
//! planar refused) with its axis and limits, and the `<mimic>` couplings.

use glam::DVec3;

use super::Ctx;
use crate::description::{JointDesc, JointKind, JointType, LoadWarning, Mimic, WarningKind};
use crate::error::ModelError;

/// A joint's kind: fixed, or revolute / continuous / prismatic with a unit axis and limits
/// (continuous: infinite ones). Floating and planar joints are refused: ForceLab simulates
/// fixed-base arms.
pub(super) fn read_joint_kind(
    ctx: &Ctx<'_>,
    joint: &urdf_rs::Joint,
    node: roxmltree::Node<'_, '_>,
    line: u32,
) -> Result<JointKind, ModelError> {
    let joint_type = match joint.joint_type {
        urdf_rs::JointType::Fixed => return Ok(JointKind::Fixed),
        urdf_rs::JointType::Revolute => JointType::Revolute,
        urdf_rs::JointType::Continuous => JointType::Continuous,
        urdf_rs::JointType::Prismatic => JointType::Prismatic,
        ref other => {
            return Err(ctx.invalid(
                line,
                format!(
                    "joint '{}' has type {}; ForceLab simulates fixed-base arms, whose joints are revolute, continuous, prismatic or fixed (a mobile or floating base is not supported: make the arm's base link the root)",
                    joint.name,
                    format!("{other:?}").to_lowercase()
                ),
            ));
        }
    };
    // URDF's default axis is (1, 0, 0) when <axis> is absent; urdf-rs fills that in.
    let axis = DVec3::from_array(*joint.axis.xyz);
    if !axis.is_finite() || axis.length() < 1e-9 {
        return Err(ctx.invalid(
            line,
            format!("joint '{}': axis {axis} is not a non-zero finite vector", joint.name),
        ));
    }
    let (lower, upper) = if joint_type == JointType::Continuous {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        let type_name = joint_type.as_str();
        let unit = joint_type.unit();
        let Some(limit) = node.children().find(|c| c.has_tag_name("limit")) else {
            let hint = if joint_type == JointType::Revolute {
                " (or use type=\"continuous\")"
            } else {
                ""
            };
            return Err(ctx.invalid(
                line,
                format!(
                    "{type_name} joint '{}' has no <limit>; give lower and upper in {unit}{hint}",
                    joint.name
                ),
            ));
        };
        let what = format!("{type_name} joint '{}' <limit>", joint.name);
        let lower = ctx.attr_f64(limit, "lower", &what)?;
        let upper = ctx.attr_f64(limit, "upper", &what)?;
        if lower >= upper {
            return Err(ctx.invalid(line, format!("{what}: lower {lower} must be below upper {upper}")));
        }
        (lower, upper)
    };
    Ok(JointKind::Moving {
        joint_type,
        axis: axis.normalize(),
        lower,
        upper,
    })
}

/// The `<mimic>` couplings: each names an existing moving joint that does not itself follow
/// another (chains of mimics are refused: no common description uses them) and is not the
/// joint itself; multiplier and offset are finite. A mimic on a fixed joint is left out, with a
/// warning.
pub(super) fn resolve_mimics(
    ctx: &Ctx<'_>,
    robot: &urdf_rs::Robot,
    joints: &mut [JointDesc],
    warnings: &mut Vec<LoadWarning>,
) -> Result<(), ModelError> {
    for (j, joint) in robot.joints.iter().enumerate() {
        let Some(m) = &joint.mimic else { continue };
        let line = joints[j].line;
        let what = format!("joint '{}' <mimic joint=\"{}\">", joint.name, m.joint);
        if !joints[j].kind.is_moving() {
            // A fixed joint has nothing to mimic (a humanoid's gripper): left out, said.
            warnings.push(LoadWarning {
                kind: WarningKind::MimicIgnored,
                line,
                message: format!("{what}: a fixed joint cannot mimic another; the <mimic> is left out"),
            });
            continue;
        }
        let Some(leader) = joints.iter().position(|o| o.name == m.joint) else {
            return Err(ctx.invalid(line, format!("{what}: no joint of that name")));
        };
        if leader == j || !joints[leader].kind.is_moving() || robot.joints[leader].mimic.is_some() {
            return Err(ctx.invalid(
                line,
                format!("{what}: the leader must be another moving joint that does not mimic one itself"),
            ));
        }
        let multiplier = m.multiplier.unwrap_or(1.0);
        let offset = m.offset.unwrap_or(0.0);
        if !multiplier.is_finite() || !offset.is_finite() {
            return Err(ctx.invalid(line, format!("{what}: multiplier and offset must be finite numbers")));
        }
        joints[j].mimic = Some(Mimic {
            leader,
            multiplier,
            offset,
        });
    }
    Ok(())
}
