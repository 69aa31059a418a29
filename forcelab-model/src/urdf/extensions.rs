//! ForceLab's own URDF extension elements (`<forcelab:drive>` in the namespace
//! [`super::EXTENSION_NAMESPACE`]): the drives' rotor and friction data, and the triangle-inequality
//! exemptions, each value checked for range.

use std::collections::HashMap;

use super::{Ctx, EXTENSION_NAMESPACE, Extensions};
use crate::description::{Drive, JointDesc, JointKind};
use crate::error::ModelError;

/// A `forcelab:drive` element's data (`what` names it in errors), each value in its range.
fn read_drive(ctx: &Ctx<'_>, ext: roxmltree::Node<'_, '_>, what: &str) -> Result<Drive, ModelError> {
    let drive = Drive {
        motor_inertia_kg_m2: ctx.attr_f64(ext, "motor_inertia", what)?,
        gear_ratio: ctx.attr_f64(ext, "gear_ratio", what)?,
        motor_viscous_n_m_s_per_rad: ctx.attr_f64(ext, "motor_viscous", what)?,
        motor_coulomb_pos_n_m: ctx.attr_f64(ext, "motor_coulomb_pos", what)?,
        motor_coulomb_neg_n_m: ctx.attr_f64(ext, "motor_coulomb_neg", what)?,
    };
    let checks = [
        (
            (0.0..=1.0).contains(&drive.motor_inertia_kg_m2),
            "motor_inertia must be from 0 to 1 kg m^2 (a motor's rotor, not the arm)",
        ),
        (
            drive.gear_ratio != 0.0 && drive.gear_ratio.abs() <= 1e4,
            "gear_ratio must be non-zero and at most 10000 in size",
        ),
        (
            (0.0..=1e3).contains(&drive.motor_viscous_n_m_s_per_rad),
            "motor_viscous must be from 0 to 1000 N m s/rad",
        ),
        (
            (0.0..=1e4).contains(&drive.motor_coulomb_pos_n_m),
            "motor_coulomb_pos must be from 0 to 10000 N m",
        ),
        (
            (-1e4..=0.0).contains(&drive.motor_coulomb_neg_n_m),
            "motor_coulomb_neg must be from -10000 to 0 N m",
        ),
    ];
    if let Some((_, msg)) = checks.iter().find(|(ok, _)| !ok) {
        return Err(ctx.invalid(ctx.line(ext), format!("{what}: {msg}")));
    }
    Ok(drive)
}

/// The ForceLab extension elements: drive data per joint, and inertia exemptions (with their
/// reasons).
pub(super) fn read_extensions(
    ctx: &Ctx<'_>,
    root: roxmltree::Node<'_, '_>,
    joints: &[JointDesc],
    link_index: &HashMap<&str, usize>,
) -> Result<Extensions, ModelError> {
    let mut drives: Vec<Option<Drive>> = vec![None; joints.len()];
    let mut triangle_exemptions = Vec::new();
    for ext in root
        .children()
        .filter(|n| n.is_element() && n.tag_name().namespace() == Some(EXTENSION_NAMESPACE))
    {
        let line = ctx.line(ext);
        match ext.tag_name().name() {
            "drive" => {
                let joint_name = ext.attribute("joint").unwrap_or("");
                let Some(j) = joints.iter().position(|j| j.name == joint_name) else {
                    return Err(ctx.invalid(
                        line,
                        format!("forcelab:drive names joint '{joint_name}', which does not exist"),
                    ));
                };
                if joints[j].kind == JointKind::Fixed {
                    return Err(ctx.invalid(
                        line,
                        format!("forcelab:drive for joint '{joint_name}': the joint is fixed"),
                    ));
                }
                let what = format!("forcelab:drive for joint '{joint_name}'");
                let drive = read_drive(ctx, ext, &what)?;
                if drives[j].replace(drive).is_some() {
                    return Err(ctx.invalid(line, format!("{what}: a second forcelab:drive for the same joint")));
                }
            }
            "inertia_exemption" => {
                let link_name = ext.attribute("link").unwrap_or("");
                if !link_index.contains_key(link_name) {
                    return Err(ctx.invalid(
                        line,
                        format!("forcelab:inertia_exemption names link '{link_name}', which does not exist"),
                    ));
                }
                if ext.attribute("check") != Some("triangle_inequality") {
                    return Err(ctx.invalid(
                        line,
                        "forcelab:inertia_exemption: check must be \"triangle_inequality\"",
                    ));
                }
                let reason = ext.attribute("reason").unwrap_or("").trim();
                if reason.is_empty() {
                    return Err(ctx.invalid(
                        line,
                        format!("forcelab:inertia_exemption for link '{link_name}' needs a reason"),
                    ));
                }
                triangle_exemptions.push((link_name.to_string(), reason.to_string()));
            }
            other => {
                return Err(ctx.invalid(
                    line,
                    format!(
                        "unknown ForceLab extension element <forcelab:{other}>; expected drive or inertia_exemption"
                    ),
                ));
            }
        }
    }
    Ok((drives, triangle_exemptions))
}
