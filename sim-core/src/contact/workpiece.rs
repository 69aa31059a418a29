//! A workpiece from a triangle mesh (the user's part: STL, OBJ, COLLADA or PLY): checked and
//! repaired once ([`super::workpiece_repair`]), held as a parry `TriMesh` with its BVH in the
//! surface's own frame, and queried for the tool ball's contact.
//!
//! The contact normal. A faceted mesh's face normal jumps at every edge, which a force
//! controller turns into chatter, so by default the normal is smoothed: the area-weighted
//! vertex normals (per corner, so that a rim sharper than 45 degrees stays sharp) interpolated
//! with the closest point's barycentric coordinates (Phong normals). The depth stays the exact distance to the facets. docs/workpieces.md has the
//! tessellation study that chose this over a signed-distance grid (same ripple at 1 and 5 mm,
//! none of the grid's memory or its resolution limit) and the face-normal numbers beside it.

use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

use glam::DVec3;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::{CompositeShapeRef, TriMesh};
use serde::{Deserialize, Serialize};

use super::mesh_patch::{MeshPatch, leaves_within};
use super::workpiece_repair::{MeshRejected, RepairReport, corner_normals, repair};

/// Which normal the contact force follows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalMode {
    /// Vertex normals interpolated over each triangle (continuous across edges).
    #[default]
    Smooth,
    /// Each triangle's own normal (jumps at every edge; for comparison).
    Faceted,
}

/// A checked, repaired triangle mesh in the surface frame (m), with its BVH.
#[derive(Clone, Debug)]
pub struct Workpiece {
    /// Unique per built mesh (a clone keeps it: same triangles), so that a run's
    /// [`MeshPatch`] knows which mesh it was gathered on.
    id: u64,
    mesh: TriMesh,
    corner_normals: Vec<[DVec3; 3]>,
    face_normals: Vec<DVec3>,
    /// Which normal the contact uses.
    pub normals: NormalMode,
    /// What loading found and repaired.
    pub report: RepairReport,
    /// Axis-aligned bounds in the surface frame (min, max), m.
    pub bounds_m: (DVec3, DVec3),
}

/// Where a ray meets the workpiece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// The point, surface frame, m.
    pub point: DVec3,
    /// The smooth (interpolated) normal there, unit, facing the side the part's normals face.
    pub normal: DVec3,
}

impl Workpiece {
    /// From triangles already in the surface frame and in metres.
    pub fn from_triangles(
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        normals: NormalMode,
    ) -> Result<Self, MeshRejected> {
        let r = repair(positions, triangles, DVec3::Z)?;
        let face_normals = r
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| r.positions[i as usize]);
                // Repair dropped zero-area triangles, so every face has a direction.
                (b - a).cross(c - a).normalize()
            })
            .collect();
        let corner_normals = corner_normals(&r.positions, &r.triangles);
        let bounds_m = r
            .positions
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        let mesh = TriMesh::new(r.positions, r.triangles)
            .map_err(|e| MeshRejected(format!("parry cannot build the mesh: {e:?}")))?;
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        Ok(Self {
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            mesh,
            corner_normals,
            face_normals,
            normals,
            report: r.report,
            bounds_m,
        })
    }

    /// From a mesh file (every part of it), scaled by `scale` into metres.
    pub fn from_file(path: &Path, scale: f64, normals: NormalMode) -> Result<Self, MeshRejected> {
        let file = crate::mesh_file::load_mesh_file(path).map_err(|e| MeshRejected(e.what))?;
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for part in &file.parts {
            let base = positions.len() as u32;
            positions.extend(
                part.positions
                    .iter()
                    .map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) * scale),
            );
            triangles.extend(part.triangles.iter().map(|t| t.map(|i| i + base)));
        }
        Self::from_triangles(&positions, &triangles, normals)
    }

    /// Loads through a process-wide cache keyed by file, scale and normal mode, so that the
    /// runs of a sweep share one BVH.
    pub fn cached(path: &Path, scale: f64, normals: NormalMode) -> Result<Arc<Self>, MeshRejected> {
        type Key = (crate::mesh_file::Key, u64, NormalMode);
        static CACHE: OnceLock<Mutex<HashMap<Key, Arc<Workpiece>>>> = OnceLock::new();
        let key = (crate::mesh_file::file_key(path), scale.to_bits(), normals);
        let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
        crate::mesh_file::cached(cache, key, || Self::from_file(path, scale, normals))
    }

    /// A part the project generates (`builtin:NAME`, [`crate::workpieces::ShippedPart`]),
    /// scaled, through a process-wide cache; None when no part has that name.
    pub fn builtin(name: &str, scale: f64, normals: NormalMode) -> Option<Result<Arc<Self>, MeshRejected>> {
        type Key = (crate::workpieces::ShippedPart, u64, NormalMode);
        static CACHE: OnceLock<Mutex<HashMap<Key, Arc<Workpiece>>>> = OnceLock::new();
        let part = crate::workpieces::ShippedPart::from_name(name)?;
        let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
        Some(crate::mesh_file::cached(
            cache,
            (part, scale.to_bits(), normals),
            || {
                let (p, t) = part.mesh();
                let p: Vec<DVec3> = p.iter().map(|v| *v * scale).collect();
                Self::from_triangles(&p, &t, normals)
            },
        ))
    }

    /// Number of triangles after repair.
    pub fn triangle_count(&self) -> usize {
        self.mesh.num_triangles()
    }

    /// Vertices (surface frame, m) and triangles after repair.
    pub fn triangles(&self) -> (&[DVec3], &[[u32; 3]]) {
        (self.mesh.vertices(), self.mesh.indices())
    }

    /// The smooth normals at each triangle's corners (shared by triangles within the crease
    /// angle of each other), one triple per triangle of [`Self::triangles`].
    pub fn corner_normals(&self) -> &[[DVec3; 3]] {
        &self.corner_normals
    }

    /// The normal at barycentric coordinates `bary` of triangle `tri`.
    fn normal_at(&self, tri: u32, bary: [f64; 3]) -> DVec3 {
        match self.normals {
            NormalMode::Faceted => self.face_normals[tri as usize],
            NormalMode::Smooth => self.smooth_normal(tri, bary),
        }
    }

    /// The interpolated corner normal at barycentric coordinates `bary` of triangle `tri`.
    fn smooth_normal(&self, tri: u32, bary: [f64; 3]) -> DVec3 {
        let n = &self.corner_normals[tri as usize];
        (n[0] * bary[0] + n[1] * bary[1] + n[2] * bary[2])
            .try_normalize()
            .unwrap_or(self.face_normals[tri as usize])
    }

    /// The contact of a ball (centre in the surface frame, radius): surface point, unit normal
    /// pushing the ball out, and depth (> 0). A centre more than the radius below the facets
    /// has sunk through: no contact (a thin sheet's other side).
    /// Each call walks the BVH from its root (parry's closest point); a run's physics steps
    /// use [`Self::contact_in`].
    pub fn contact(&self, centre: DVec3, radius_m: f64) -> Option<(DVec3, DVec3, f64)> {
        self.contact_with(centre, radius_m, None)
    }

    /// [`Self::contact`] through a run's local patch of the mesh (same answer; see
    /// [`MeshPatch`]).
    pub fn contact_in(&self, centre: DVec3, radius_m: f64, patch: &mut MeshPatch) -> Option<(DVec3, DVec3, f64)> {
        self.contact_with(centre, radius_m, Some(patch))
    }

    #[inline]
    fn contact_with(&self, centre: DVec3, radius_m: f64, patch: Option<&mut MeshPatch>) -> Option<(DVec3, DVec3, f64)> {
        // Free space: farther than the radius from the bounding box needs no tree walk.
        let (lo, hi) = self.bounds_m;
        let outside = (lo - centre).max(centre - hi).max(DVec3::ZERO);
        if outside.length_squared() > radius_m * radius_m {
            return None;
        }
        let (tri, proj, location) = match patch {
            None => CompositeShapeRef(&self.mesh).project_local_point_and_get_location(centre, radius_m, false)?,
            Some(patch) => patch.closest(
                self.id,
                centre,
                radius_m,
                |at, reach_m, found| leaves_within(self.mesh.bvh(), at, reach_m, found),
                |i| self.mesh.triangle(i),
            )?,
        };
        let bary = location.barycentric_coordinates()?;
        let normal = self.normal_at(tri, bary);
        let offset = centre - proj.point;
        let distance = offset.length();
        // Which side: the smooth normal is the pseudo-normal (it is the face normal on a face
        // and the neighbours' average on an edge or vertex).
        let side = match self.normals {
            NormalMode::Smooth => normal,
            NormalMode::Faceted => self.smooth_normal(tri, bary),
        };
        let depth = if offset.dot(side) >= 0.0 {
            radius_m - distance
        } else {
            radius_m + distance
        };
        (depth > 0.0).then_some((proj.point, normal, depth))
    }

    /// The first point where the ray from `origin` along `direction` (surface frame) meets the
    /// part, from either side, with the normal there; None when it misses.
    pub fn cast(&self, origin: DVec3, direction: DVec3) -> Option<SurfaceHit> {
        let dir = direction.try_normalize()?;
        let ray = Ray::new(origin, dir);
        let reach = (self.bounds_m.1 - self.bounds_m.0).length() + (origin - self.bounds_m.0).length();
        let hit = self.mesh.cast_local_ray_and_get_normal(&ray, reach, false)?;
        let point = ray.point_at(hit.time_of_impact);
        // Locate the hit on its triangle for the interpolated normal.
        let (tri, _, location) =
            CompositeShapeRef(&self.mesh).project_local_point_and_get_location(point, 1e-6, false)?;
        let bary = location.barycentric_coordinates()?;
        Some(SurfaceHit {
            point,
            normal: self.smooth_normal(tri, bary),
        })
    }

    /// The highest point of the part over local (x, y) (a ray down from above the bounds).
    pub fn top_at(&self, x: f64, y: f64) -> Option<SurfaceHit> {
        let above = self.bounds_m.1.z + 1.0;
        self.cast(DVec3::new(x, y, above), -DVec3::Z)
    }
}
