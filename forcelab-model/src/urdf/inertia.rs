//! The physical checks on a URDF's inertias: moving links need a positive mass, every given
//! inertia must be positive semi-definite and (unless exempted, with a reason) satisfy the
//! triangle inequality.

use glam::DMat3;

use super::Ctx;
use crate::description::{JointDesc, LinkDesc};
use crate::error::ModelError;
use crate::linalg::JointMatrix;

/// Relative tolerance for the inertia checks (positive semi-definite, triangle inequality).
const INERTIA_TOLERANCE: f64 = 1e-9;

/// Inertial checks: moving links need one with positive mass; every given inertia must be
/// physical (unless exempted from the triangle inequality).
pub(super) fn check_inertials(
    ctx: &Ctx<'_>,
    links: &[LinkDesc],
    joints: &[JointDesc],
    parent_of: &[Option<usize>],
    triangle_exemptions: &[(String, String)],
) -> Result<(), ModelError> {
    for (l, link) in links.iter().enumerate() {
        let moving = parent_of[l].is_some_and(|j| joints[j].kind.is_moving());
        match link.inertia {
            None if moving => {
                let jname = parent_of[l].map_or("", |j| joints[j].name.as_str());
                return Err(ctx.invalid(
                    link.line,
                    format!(
                        "link '{}' moves with joint '{jname}' but has no <inertial>; give its mass, origin and inertia",
                        link.name
                    ),
                ));
            }
            None => {}
            Some(inertia) => {
                if moving && inertia.mass_kg <= 0.0 {
                    return Err(ctx.invalid(
                        link.line,
                        format!(
                            "link '{}' moves but its mass is {} kg; expected a positive mass",
                            link.name, inertia.mass_kg
                        ),
                    ));
                }
                let exempt = triangle_exemptions.iter().any(|(n, _)| n == &link.name);
                check_inertia(ctx, link, &inertia.inertia_about_com, exempt)?;
            }
        }
    }
    Ok(())
}

fn check_inertia(ctx: &Ctx<'_>, link: &LinkDesc, tensor: &DMat3, triangle_exempt: bool) -> Result<(), ModelError> {
    let mut m = JointMatrix::zeros(3);
    for r in 0..3 {
        for c in 0..3 {
            m.set(r, c, tensor.col(c)[r]);
        }
    }
    let eig = m.symmetric_eigenvalues();
    let scale = eig.iter().fold(0.0_f64, |a, e| a.max(e.abs())).max(1e-12);
    if eig[0] < -INERTIA_TOLERANCE * scale {
        return Err(ctx.invalid(
            link.line,
            format!(
                "link '{}': inertia is not positive semi-definite (principal moments {:.6e}, {:.6e}, {:.6e} kg m^2)",
                link.name, eig[0], eig[1], eig[2]
            ),
        ));
    }
    // Sorted ascending, the only inequality that can fail is eig0 + eig1 >= eig2.
    if !triangle_exempt && eig[0] + eig[1] < eig[2] - INERTIA_TOLERANCE * scale {
        return Err(ctx.invalid(
            link.line,
            format!(
                "link '{}': principal moments {:.6e}, {:.6e}, {:.6e} kg m^2 break the triangle inequality ({:.6e} + {:.6e} < {:.6e}); no rigid body has such an inertia",
                link.name, eig[0], eig[1], eig[2], eig[0], eig[1], eig[2]
            ),
        ));
    }
    Ok(())
}
