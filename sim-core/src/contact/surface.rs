//! The surface types, their placement in the world, and the contact query.

use std::path::Path;
use std::sync::Arc;

use glam::{DMat3, DVec3};
use parry3d_f64::math::Pose;
use parry3d_f64::query::contact::contact_halfspace_support_map;
use parry3d_f64::shape::{Ball, HalfSpace};
use serde::{Deserialize, Serialize};

use super::crack::Crack;
use super::curved::CurvedSheet;
use super::mesh_patch::MeshPatch;
use super::sinusoid::Sinusoid;
use super::workpiece::{NormalMode, Workpiece};
use super::{EnvironmentError, require};
use crate::spatial::Iso;

/// What the surface looks like, in its own frame (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SurfaceKind {
    /// A plane: a wall, or a table when the normal points up.
    Flat,
    /// A flat wall with a V-shaped (triangular) crack across the path.
    Crack {
        /// Crack centre along local x, m.
        center_x_m: f64,
        /// Half the crack's width at the surface, m.
        half_width_m: f64,
        /// Depth of the crack's bottom below the surface, m.
        depth_m: f64,
        /// Thickness of the wall, m (must exceed the depth).
        thickness_m: f64,
    },
    /// `z = amplitude * sin(2 pi x / wavelength + phase)`.
    Sinusoid {
        /// Amplitude, m.
        amplitude_m: f64,
        /// Wavelength, m.
        wavelength_m: f64,
        /// Phase at x = 0, rad.
        #[serde(default)]
        phase_rad: f64,
    },
    /// A sheet bent over a cylinder: `z = sqrt(R^2 - (x - xc)^2) - R`, apex at x = xc, z = 0.
    CurvedSheet {
        /// Bend radius, m.
        radius_m: f64,
        /// Apex along local x, m.
        center_x_m: f64,
    },
    /// The user's part: a triangle mesh file (STL, OBJ, COLLADA, PLY) whose own axes are the
    /// surface frame's (its +z faces the tool), placed by the placement.
    Mesh {
        /// The file, relative to the scenario file; `builtin:NAME` for a part the project
        /// generates (door-panel, turbine-blade, weld-plate: the meshes of
        /// `assets/workpieces/NAME.stl`).
        file: String,
        /// File units to metres (0.001 for a part drawn in millimetres).
        #[serde(default = "unit_scale")]
        scale: f64,
        /// Which normal the contact force follows.
        #[serde(default)]
        normals: NormalMode,
    },
}

fn unit_scale() -> f64 {
    1.0
}

/// Marks an extent the scenario left out (a mesh's comes from its bounds).
fn unset_range() -> [f64; 2] {
    [f64::NAN, f64::NAN]
}

fn unset_width() -> f64 {
    f64::NAN
}

/// Where a surface is and how far it extends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfacePlacement {
    /// A point of the nominal surface (local origin), world frame, m.
    pub origin_m: [f64; 3],
    /// Outward normal (local z), world frame; normalised on load.
    pub normal: [f64; 3],
    /// The direction of travel along the surface (local x); made orthogonal to the normal.
    pub path_direction: [f64; 3],
    /// Extent along local x: [min, max], m (a mesh: its bounds unless given).
    #[serde(default = "unset_range")]
    pub x_range_m: [f64; 2],
    /// Half the extent along local y, m (a mesh: its bounds unless given).
    #[serde(default = "unset_width")]
    pub half_width_m: f64,
}

/// One contact of the tool ball with the surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceContact {
    /// Contact point on the surface, world frame, m.
    pub point_world: DVec3,
    /// Unit outward normal of the surface at the contact (pushes the tool away), world frame.
    pub normal_world: DVec3,
    /// Penetration depth, m (> 0).
    pub depth_m: f64,
    /// Local x of the contact point (for per-region stiffness), m.
    pub local_x_m: f64,
}

/// Up to two simultaneous contacts (two faces of a concave corner).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactSet {
    len: usize,
    items: [Option<SurfaceContact>; 2],
}

impl ContactSet {
    /// The contacts.
    pub fn iter(&self) -> impl Iterator<Item = &SurfaceContact> {
        self.items[..self.len].iter().flatten()
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.len
    }

    /// None at all.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub(crate) fn clear(&mut self) {
        self.len = 0;
    }

    pub(crate) fn push(&mut self, c: SurfaceContact) {
        if self.len < 2 {
            self.items[self.len] = Some(c);
            self.len += 1;
        }
    }
}

// A surface is built once per run and queried in place: the crack's inline pieces (no pointer
// to chase in the 10 kHz loop) are worth the larger enum.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
enum Geometry {
    Flat(HalfSpace),
    Crack(Crack),
    Sinusoid(Sinusoid),
    Curved(CurvedSheet),
    Mesh(Arc<Workpiece>),
}

/// A validated, placed surface.
#[derive(Clone, Debug)]
pub struct Surface {
    /// What it is.
    pub kind: SurfaceKind,
    /// Where it is.
    pub placement: SurfacePlacement,
    /// `world_from_surface`.
    pub world_from_surface: Iso,
    geometry: Geometry,
}

impl Surface {
    /// Validates the parameters for a tool ball of `tool_radius_m`; `prefix` names the fields
    /// in errors (e.g. `environment.surface`).
    pub fn new(
        kind: SurfaceKind,
        placement: SurfacePlacement,
        tool_radius_m: f64,
        prefix: &str,
    ) -> Result<Self, EnvironmentError> {
        Self::new_in(kind, placement, tool_radius_m, prefix, Path::new("."))
    }

    /// [`Self::new`] with a mesh file's path resolved against `base_dir` (the scenario's folder).
    pub fn new_in(
        kind: SurfaceKind,
        placement: SurfacePlacement,
        tool_radius_m: f64,
        prefix: &str,
        base_dir: &Path,
    ) -> Result<Self, EnvironmentError> {
        let workpiece = match &kind {
            SurfaceKind::Mesh { file, scale, normals } => {
                let field = format!("{prefix}.surface.scale");
                require(
                    scale.is_finite() && *scale > 0.0,
                    &field,
                    *scale,
                    "a positive scale (file units to m)",
                )?;
                let file_field = format!("{prefix}.surface.file");
                let w = if let Some(name) = file.strip_prefix("builtin:") {
                    Workpiece::builtin(name, *scale, *normals).ok_or_else(|| {
                        EnvironmentError::new(
                            &file_field,
                            file,
                            format!(
                                "a mesh file, or builtin:NAME with NAME one of {}",
                                crate::workpieces::ShippedPart::ALL.map(|p| p.name()).join(", ")
                            ),
                        )
                    })?
                } else {
                    Workpiece::cached(&base_dir.join(file), *scale, *normals)
                }
                .map_err(|e| {
                    EnvironmentError::new(
                        &file_field,
                        base_dir.join(file).display(),
                        format!("a usable triangle mesh: {e}"),
                    )
                })?;
                Some(w)
            }
            _ => None,
        };
        Self::placed(kind, placement, tool_radius_m, prefix, workpiece)
    }

    /// A mesh surface from an already built workpiece (generated parts, tests).
    pub fn from_workpiece(
        workpiece: Arc<Workpiece>,
        placement: SurfacePlacement,
        tool_radius_m: f64,
        prefix: &str,
    ) -> Result<Self, EnvironmentError> {
        let kind = SurfaceKind::Mesh {
            file: "(generated)".into(),
            scale: 1.0,
            normals: workpiece.normals,
        };
        Self::placed(kind, placement, tool_radius_m, prefix, Some(workpiece))
    }

    fn placed(
        kind: SurfaceKind,
        mut placement: SurfacePlacement,
        tool_radius_m: f64,
        prefix: &str,
        workpiece: Option<Arc<Workpiece>>,
    ) -> Result<Self, EnvironmentError> {
        complete_extent(&mut placement, workpiece.as_deref(), prefix)?;
        let field = |f: &str| format!("{prefix}.placement.{f}");
        let world_from_surface = world_from_placement(&placement, &field)?;
        let p = &placement;
        let [x_min, x_max] = p.x_range_m;
        if !(x_min.is_finite() && x_max.is_finite() && x_min < x_max) {
            return Err(EnvironmentError::new(
                field("x_range_m"),
                format!("{:?}", p.x_range_m),
                "[min, max] with min < max",
            ));
        }
        require(
            p.half_width_m.is_finite() && p.half_width_m > 0.0,
            &field("half_width_m"),
            p.half_width_m,
            "a positive width",
        )?;
        require(
            tool_radius_m.is_finite() && tool_radius_m > 0.0,
            "robot.tool_radius_m",
            tool_radius_m,
            "a positive radius",
        )?;
        let geometry = geometry(&kind, p, tool_radius_m, &format!("{prefix}.surface"), workpiece)?;
        Ok(Self {
            kind,
            placement,
            world_from_surface,
            geometry,
        })
    }

    /// Contacts of a ball (centre in the world, radius) with the surface; clears `out` first.
    pub fn contacts(&self, center_world: DVec3, radius_m: f64, out: &mut ContactSet) {
        self.contacts_with(center_world, radius_m, out, None);
    }

    /// [`Self::contacts`] with a run's local patch of a mesh surface ([`MeshPatch`]: the same
    /// contacts, cheaper from one physics step to the next); analytic surfaces ignore it.
    pub fn contacts_in(&self, center_world: DVec3, radius_m: f64, out: &mut ContactSet, patch: &mut MeshPatch) {
        self.contacts_with(center_world, radius_m, out, Some(patch));
    }

    fn contacts_with(&self, center_world: DVec3, radius_m: f64, out: &mut ContactSet, patch: Option<&mut MeshPatch>) {
        out.clear();
        let w = &self.world_from_surface;
        let c = w.rotation.mul_transpose_vec3(center_world - w.translation);
        let p = &self.placement;
        // Outside the extent (beyond the ball's reach of it): nothing to touch.
        if c.x < p.x_range_m[0] - radius_m || c.x > p.x_range_m[1] + radius_m || c.y.abs() > p.half_width_m + radius_m {
            return;
        }
        let mut push_local = |point: DVec3, normal: DVec3, depth: f64| {
            // Contacts whose surface point lies outside the extent are off the edge of the part.
            if depth > 0.0 && point.x >= p.x_range_m[0] && point.x <= p.x_range_m[1] && point.y.abs() <= p.half_width_m
            {
                out.push(SurfaceContact {
                    point_world: w.transform_point(point),
                    normal_world: w.transform_vector(normal),
                    depth_m: depth,
                    local_x_m: point.x,
                });
            }
        };
        match &self.geometry {
            Geometry::Flat(half_space) => {
                if c.z - radius_m > 0.0 {
                    return;
                }
                let ball = Ball::new(radius_m);
                let pos12 = Pose::from_translation(c);
                if let Some(k) = contact_halfspace_support_map(&pos12, half_space, &ball, 0.0) {
                    push_local(k.point1, k.normal1, -k.dist);
                }
            }
            Geometry::Crack(crack) => crack.contacts(c, radius_m, &mut push_local),
            Geometry::Sinusoid(s) => {
                if let Some((point, normal, depth)) = s.contact(c, radius_m) {
                    push_local(point, normal, depth);
                }
            }
            Geometry::Curved(s) => {
                if let Some((point, normal, depth)) = s.contact(c, radius_m) {
                    push_local(point, normal, depth);
                }
            }
            Geometry::Mesh(w) => {
                let found = match patch {
                    Some(patch) => w.contact_in(c, radius_m, patch),
                    None => w.contact(c, radius_m),
                };
                if let Some((point, normal, depth)) = found {
                    push_local(point, normal, depth);
                }
            }
        }
    }

    /// The workpiece, for a mesh surface.
    pub fn workpiece(&self) -> Option<&Workpiece> {
        match &self.geometry {
            Geometry::Mesh(w) => Some(w),
            _ => None,
        }
    }

    /// Where the line through local point `p` along local direction `dir` first meets the
    /// surface, and the outward normal there, local frame. Analytic surfaces project only
    /// straight down (-z); None otherwise, or where the line misses.
    pub fn project(&self, p: DVec3, dir: DVec3) -> Option<(DVec3, DVec3)> {
        let dir = dir.try_normalize()?;
        match &self.geometry {
            Geometry::Mesh(w) => {
                let (lo, hi) = w.bounds_m;
                let back = (hi - lo).length() + (p - lo).length();
                w.cast(p - dir * back, dir).map(|h| (h.point, h.normal))
            }
            _ if dir.dot(DVec3::NEG_Z) > 1.0 - 1e-12 => self.point_over(p.x, p.y),
            _ => None,
        }
    }

    /// [`Self::project`] of the point above local (x, y) (over the whole part).
    pub fn project_xy(&self, x: f64, y: f64, dir: DVec3) -> Option<(DVec3, DVec3)> {
        let top = match &self.geometry {
            Geometry::Mesh(w) => w.bounds_m.1.z + 1.0,
            _ => 1.0,
        };
        self.project(DVec3::new(x, y, top), dir)
    }

    /// The surface point over local (x, y), seen from above along local -z, and its unit
    /// outward normal, local frame; None where a mesh has no material there.
    pub fn point_over(&self, x: f64, y: f64) -> Option<(DVec3, DVec3)> {
        match &self.geometry {
            Geometry::Mesh(w) => w.top_at(x, y).map(|h| (h.point, h.normal)),
            _ => {
                let h = 1e-6;
                let slope = (self.height_at(x + h) - self.height_at(x - h)) / (2.0 * h);
                Some((
                    DVec3::new(x, y, self.height_at(x)),
                    DVec3::new(-slope, 0.0, 1.0).normalize(),
                ))
            }
        }
    }

    /// Height of the true surface above the nominal plane at local x, m.
    pub fn height_at(&self, local_x_m: f64) -> f64 {
        match &self.geometry {
            Geometry::Flat(_) => 0.0,
            Geometry::Crack(c) => c.height_at(local_x_m),
            Geometry::Sinusoid(s) => s.height_at(local_x_m),
            Geometry::Curved(s) => s.height_at(local_x_m),
            Geometry::Mesh(w) => w.top_at(local_x_m, 0.0).map_or(0.0, |h| h.point.z),
        }
    }

    /// The true surface point "under" a world point: same local x and y, at the surface height.
    pub fn surface_point_under(&self, p_world: DVec3) -> DVec3 {
        let w = &self.world_from_surface;
        let c = w.rotation.mul_transpose_vec3(p_world - w.translation);
        let z = match &self.geometry {
            Geometry::Mesh(m) => m.top_at(c.x, c.y).map_or(0.0, |h| h.point.z),
            _ => self.height_at(c.x),
        };
        w.transform_point(DVec3::new(c.x, c.y, z))
    }

    /// World point at local (x, y, z).
    pub fn local_to_world(&self, local: DVec3) -> DVec3 {
        self.world_from_surface.transform_point(local)
    }

    /// World point to local (x, y, z).
    pub fn world_to_local(&self, world: DVec3) -> DVec3 {
        let w = &self.world_from_surface;
        w.rotation.mul_transpose_vec3(world - w.translation)
    }

    /// Outward normal of the nominal surface (local z), world frame.
    pub fn nominal_normal_world(&self) -> DVec3 {
        self.world_from_surface.rotation.z_axis
    }

    /// Path direction (local x), world frame.
    pub fn path_direction_world(&self) -> DVec3 {
        self.world_from_surface.rotation.x_axis
    }

    /// The surface's profile points (local x, z) for meshing: exact corners for polygonal
    /// profiles, `samples_per_m` samples for curved ones.
    pub(crate) fn profile(&self, samples_per_m: f64) -> Vec<(f64, f64)> {
        let [x_min, x_max] = self.placement.x_range_m;
        match &self.geometry {
            Geometry::Flat(_) => vec![(x_min, 0.0), (x_max, 0.0)],
            Geometry::Crack(c) => c.profile([x_min, x_max]),
            Geometry::Sinusoid(_) | Geometry::Curved(_) | Geometry::Mesh(_) => {
                let n = (((x_max - x_min) * samples_per_m).ceil() as usize).clamp(2, 100_000);
                (0..=n)
                    .map(|i| {
                        let x = x_min + (x_max - x_min) * i as f64 / n as f64;
                        (x, self.height_at(x))
                    })
                    .collect()
            }
        }
    }

    /// Depth below the nominal plane to which the part's material extends (for meshing), m.
    pub(crate) fn thickness_m(&self) -> f64 {
        match &self.kind {
            SurfaceKind::Crack { thickness_m, .. } => *thickness_m,
            SurfaceKind::Sinusoid { amplitude_m, .. } => 2.0 * amplitude_m.abs() + 0.02,
            SurfaceKind::CurvedSheet { .. } => 0.002,
            SurfaceKind::Flat | SurfaceKind::Mesh { .. } => 0.02,
        }
    }
}

/// A mesh surface's extent from its file where the placement leaves it out; an error where
/// the extent is still missing (only a mesh surface takes it from its file).
fn complete_extent(
    placement: &mut SurfacePlacement,
    workpiece: Option<&Workpiece>,
    prefix: &str,
) -> Result<(), EnvironmentError> {
    if let Some(w) = workpiece {
        let (lo, hi) = w.bounds_m;
        if placement.x_range_m.iter().all(|v| v.is_nan()) {
            placement.x_range_m = [lo.x, hi.x];
        }
        if placement.half_width_m.is_nan() {
            placement.half_width_m = lo.y.abs().max(hi.y.abs());
        }
    }
    for (name, missing) in [
        ("x_range_m", placement.x_range_m.iter().all(|v| v.is_nan())),
        ("half_width_m", placement.half_width_m.is_nan()),
    ] {
        if missing {
            return Err(EnvironmentError::new(
                format!("{prefix}.placement.{name}"),
                "(missing)",
                "the surface's extent (only a mesh surface takes it from its file)",
            ));
        }
    }
    Ok(())
}

/// The surface frame of a placement: origin, the normal as z, the path direction (made
/// perpendicular to the normal) as x; `field` names a placement field for the errors.
fn world_from_placement(p: &SurfacePlacement, field: &dyn Fn(&str) -> String) -> Result<Iso, EnvironmentError> {
    for (name, v) in [
        ("origin_m", p.origin_m),
        ("normal", p.normal),
        ("path_direction", p.path_direction),
    ] {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(EnvironmentError::new(field(name), format!("{v:?}"), "finite numbers"));
        }
    }
    let normal = DVec3::from_array(p.normal);
    require(
        normal.length() > 1e-9,
        &field("normal"),
        normal.length(),
        "a non-zero vector",
    )?;
    let normal = normal.normalize();
    let dir = DVec3::from_array(p.path_direction);
    let dir = dir - normal * dir.dot(normal);
    if dir.length() < 1e-6 {
        return Err(EnvironmentError::new(
            field("path_direction"),
            format!("{:?}", p.path_direction),
            "a direction not parallel to the normal",
        ));
    }
    let x_axis = dir.normalize();
    let y_axis = normal.cross(x_axis);
    Ok(Iso::new(
        DMat3::from_cols(x_axis, y_axis, normal),
        DVec3::from_array(p.origin_m),
    ))
}

/// The shape of a surface kind in its own frame, checked (`prefix` is the surface's section).
fn geometry(
    kind: &SurfaceKind,
    p: &SurfacePlacement,
    tool_radius_m: f64,
    prefix: &str,
    workpiece: Option<Arc<Workpiece>>,
) -> Result<Geometry, EnvironmentError> {
    let [x_min, x_max] = p.x_range_m;
    Ok(match kind {
        SurfaceKind::Flat => Geometry::Flat(HalfSpace::new(DVec3::Z)),
        SurfaceKind::Crack {
            center_x_m,
            half_width_m,
            depth_m,
            thickness_m,
        } => Geometry::Crack(Crack::new(
            *center_x_m,
            *half_width_m,
            *depth_m,
            *thickness_m,
            [x_min, x_max],
            p.half_width_m,
            tool_radius_m,
            prefix,
        )?),
        SurfaceKind::Sinusoid {
            amplitude_m,
            wavelength_m,
            phase_rad,
        } => Geometry::Sinusoid(Sinusoid::new(
            *amplitude_m,
            *wavelength_m,
            *phase_rad,
            tool_radius_m,
            prefix,
        )?),
        SurfaceKind::CurvedSheet { radius_m, center_x_m } => {
            Geometry::Curved(CurvedSheet::new(*radius_m, *center_x_m, [x_min, x_max], prefix)?)
        }
        SurfaceKind::Mesh { .. } => match workpiece {
            Some(w) => Geometry::Mesh(w),
            None => {
                return Err(EnvironmentError::new(
                    format!("{prefix}.file"),
                    "(not loaded)",
                    "a mesh surface built through Surface::new_in or Surface::from_workpiece",
                ));
            }
        },
    })
}
