//! Environments and contact: the paper's surfaces as real geometry, the contact force they
//! exert on the tool tip, and the wrist force sensor the controller reads.
//!
//! Each surface lives in its own frame (`world_from_surface`): local z is the outward normal of
//! the nominal surface (material below, at z < h(x)), local x runs along the profile (the
//! direction the tool moves), local y along the extrusion. The tool tip is a ball.
//!
//! Shapes and why (see also ARCHITECTURE.md and BENCHMARKS.md):
//! - flat wall / table: a parry `HalfSpace` (exact; one dot product);
//! - crack (V notch): four parry `Cuboid`s, two flat slabs and two slabs turned to the slopes,
//!   queried with parry's ball-vs-convex contact. Pieces joined at a convex edge (the crack's
//!   lips) are one group whose deepest contact counts (exact distance to their union); the two
//!   groups meet at the concave bottom, where both faces push (two contacts, as two elastic
//!   faces would);
//! - sinusoid and curved sheet: no parry shape is exact for them (a height field or mesh is a
//!   chordal approximation and costs 3-4 us per query), so their closest point is computed
//!   analytically (Newton on the sine, a circle for the sheet); tests check them against parry's
//!   ball-vs-TriMesh on a fine mesh of the same surface.

mod crack;
mod curved;
mod force;
mod mesh;
mod mesh_patch;
mod sensor;
mod sinusoid;
mod surface;
mod workpiece;
mod workpiece_repair;

pub use force::{ContactParams, ContactResult, Environment, StiffnessRegion, StiffnessSchedule};
pub use mesh::SurfaceMesh;
pub use mesh_patch::{MeshPatch, PATCH_MARGIN_M};
pub use sensor::{ForceSensor, SensorParams};
pub use surface::{ContactSet, Surface, SurfaceContact, SurfaceKind, SurfacePlacement};
pub use workpiece::{NormalMode, SurfaceHit, Workpiece};
pub use workpiece_repair::{MAX_TRIANGLES, MeshRejected, RepairReport};

/// Something wrong with an environment's parameters; names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {expected}")]
pub struct EnvironmentError {
    /// Dotted path of the offending field, e.g. `environment.surface.wavelength_m`.
    pub field: String,
    /// The value given, as text.
    pub value: String,
    /// What was expected.
    pub expected: String,
}

impl EnvironmentError {
    pub(crate) fn new(field: impl Into<String>, value: impl std::fmt::Display, expected: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

/// `Err` naming `field` unless `ok`.
pub(crate) fn require(ok: bool, field: &str, value: f64, expected: &str) -> Result<(), EnvironmentError> {
    if ok {
        Ok(())
    } else {
        Err(EnvironmentError::new(field, value, expected))
    }
}

/// The paper's wall placement (docs/paper-notes.md section 3 item 4): the plane x = 0.60 m of the base
/// frame, material beyond it (outward normal -x), the tool travelling down along -z.
pub fn paper_wall_placement() -> SurfacePlacement {
    SurfacePlacement {
        origin_m: [0.60, -0.15, 0.75],
        normal: [-1.0, 0.0, 0.0],
        path_direction: [0.0, 0.0, -1.0],
        x_range_m: [-0.20, 0.20],
        half_width_m: 0.10,
    }
}

/// Checks that some point of the surface's extent lies within `reach_m` of `shoulder_world`
/// (the arm's first joint); `prefix` names the field in the error.
pub fn check_reachable(
    surface: &Surface,
    shoulder_world: glam::DVec3,
    reach_m: f64,
    prefix: &str,
) -> Result<(), EnvironmentError> {
    let local = surface.world_to_local(shoulder_world);
    let p = &surface.placement;
    let nearest = glam::DVec3::new(
        local.x.clamp(p.x_range_m[0], p.x_range_m[1]),
        local.y.clamp(-p.half_width_m, p.half_width_m),
        0.0,
    );
    let nearest = glam::DVec3::new(nearest.x, nearest.y, surface.height_at(nearest.x));
    let distance = (surface.local_to_world(nearest) - shoulder_world).length();
    if distance > reach_m {
        return Err(EnvironmentError::new(
            format!("{prefix}.origin_m"),
            format!("{:?}", p.origin_m),
            format!(
                "a surface the arm can reach: its nearest point is {distance:.3} m from the first joint, the arm reaches at most {reach_m:.3} m"
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod workpiece_tests;
