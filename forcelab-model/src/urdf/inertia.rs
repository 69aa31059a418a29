//! The physical checks on a URDF's inertias: moving links need a positive mass, every given
//! inertia must be positive semi-definite, and one that breaks the triangle inequality (common
//! in vendor and Bullet files, which Pinocchio and PyBullet load) is moved to the nearest
//! physical inertia with a warning naming the link and the change, unless the file exempts it
//! (`forcelab:inertia_exemption`, with a reason). The nearest: the principal moments projected
//! onto `I1 + I2 = I3` (each moved by a third of the excess, the principal axes kept), the
//! smallest change of the moments in the Euclidean sense.

use glam::{DMat3, DVec3};

use super::Ctx;
use crate::description::{JointDesc, LinkDesc, LoadWarning, WarningKind};
use crate::error::ModelError;
use crate::linalg::JointMatrix;

/// Relative tolerance for the inertia checks (positive semi-definite, triangle inequality).
const INERTIA_TOLERANCE: f64 = 1e-9;

/// Inertial checks: moving links need one with positive mass; every given inertia must be
/// positive semi-definite, and one that breaks the triangle inequality (and is not exempted) is
/// repaired, with a warning in `warnings`.
pub(super) fn check_inertials(
    ctx: &Ctx<'_>,
    links: &mut [LinkDesc],
    joints: &[JointDesc],
    parent_of: &[Option<usize>],
    triangle_exemptions: &[(String, String)],
    warnings: &mut Vec<LoadWarning>,
) -> Result<(), ModelError> {
    for (l, link) in links.iter_mut().enumerate() {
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
                if let Some((repaired, warning)) = check_inertia(ctx, link, &inertia.inertia_about_com, exempt)? {
                    if let Some(i) = link.inertia.as_mut() {
                        i.inertia_about_com = repaired;
                    }
                    warnings.push(warning);
                }
            }
        }
    }
    Ok(())
}

/// Refuses an inertia that is not positive semi-definite; for one that breaks the triangle
/// inequality (not exempted), the repaired tensor and the warning that says so.
fn check_inertia(
    ctx: &Ctx<'_>,
    link: &LinkDesc,
    tensor: &DMat3,
    triangle_exempt: bool,
) -> Result<Option<(DMat3, LoadWarning)>, ModelError> {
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
    if triangle_exempt || eig[0] + eig[1] >= eig[2] - INERTIA_TOLERANCE * scale {
        return Ok(None);
    }
    let (moments, axes) = symmetric_eigen3(tensor);
    let excess = moments[2] - moments[0] - moments[1];
    let fixed = [
        moments[0] + excess / 3.0,
        moments[1] + excess / 3.0,
        moments[2] - excess / 3.0,
    ];
    let repaired = axes * DMat3::from_diagonal(DVec3::from_array(fixed)) * axes.transpose();
    let message = format!(
        "link '{}': principal moments {:.6e}, {:.6e}, {:.6e} kg m^2 break the triangle inequality ({:.6e} + {:.6e} < {:.6e}: no rigid body has such an inertia); loaded as {:.6e}, {:.6e}, {:.6e} kg m^2 about the same axes (each moved by a third of the excess {:.3e}, the smallest change that makes it physical)",
        link.name,
        moments[0],
        moments[1],
        moments[2],
        moments[0],
        moments[1],
        moments[2],
        fixed[0],
        fixed[1],
        fixed[2],
        excess
    );
    Ok(Some((
        repaired,
        LoadWarning {
            kind: WarningKind::InertiaRepaired,
            line: link.line,
            message,
        },
    )))
}

/// The eigenvalues of a symmetric 3x3 matrix, ascending, and their unit eigenvectors as the
/// columns of a rotation (cyclic Jacobi rotations until the off-diagonal part is gone).
fn symmetric_eigen3(m: &DMat3) -> ([f64; 3], DMat3) {
    let mut a = m.to_cols_array_2d();
    let mut v = DMat3::IDENTITY.to_cols_array_2d();
    for _ in 0..64 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = 0.5 * (a[q][q] - a[p][p]) / a[p][q];
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let (c, s) = (1.0 / (t * t + 1.0).sqrt(), t / (t * t + 1.0).sqrt());
            // A <- J^T A J, V <- V J with J the rotation in the (p, q) plane (columns-major
            // arrays: a[col][row], symmetric so either reads).
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            let (vp, vq) = (v[p], v[q]);
            for r in 0..3 {
                v[p][r] = c * vp[r] - s * vq[r];
                v[q][r] = s * vp[r] + c * vq[r];
            }
        }
    }
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let values = order.map(|i| a[i][i]);
    let axes = DMat3::from_cols(
        DVec3::from_array(v[order[0]]),
        DVec3::from_array(v[order[1]]),
        DVec3::from_array(v[order[2]]),
    );
    (values, axes)
}
