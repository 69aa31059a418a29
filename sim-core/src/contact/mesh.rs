//! Triangle meshes of the surfaces, built from the same profile the contact uses: what the
//! renderer draws and what the tests hand to parry as an independent reference.

use glam::DVec3;

use super::surface::Surface;

/// An indexed triangle mesh in the world frame, with per-vertex normals.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceMesh {
    /// Vertex positions, world frame, m.
    pub positions: Vec<DVec3>,
    /// Unit vertex normals, world frame.
    pub normals: Vec<DVec3>,
    /// Counter-clockwise triangles (seen from outside).
    pub triangles: Vec<[u32; 3]>,
}

impl SurfaceMesh {
    fn push_vertex(&mut self, p: DVec3, n: DVec3) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        // Meshes stay far below 4 billion vertices (profiles are capped at 100k samples).
        (self.positions.len() - 1) as u32
    }

    fn quad(&mut self, a: u32, b: u32, c: u32, d: u32) {
        self.triangles.push([a, b, c]);
        self.triangles.push([a, c, d]);
    }
}

impl Surface {
    /// The surface as a closed-looking slab: the true top surface (smooth normals on curved
    /// profiles, sharp at the crack's edges), plus sides and ends down to the part's thickness.
    /// `samples_per_m` sets the resolution of curved profiles.
    pub fn mesh(&self, samples_per_m: f64) -> SurfaceMesh {
        if let Some(w) = self.workpiece() {
            // One vertex per corner, so that the drawing shows the contact's own normals.
            let (positions, triangles) = w.triangles();
            let x = &self.world_from_surface;
            let mut m = SurfaceMesh::default();
            for (t, n) in triangles.iter().zip(w.corner_normals()) {
                let [a, b, c] = [0, 1, 2]
                    .map(|k| m.push_vertex(x.transform_point(positions[t[k] as usize]), x.transform_vector(n[k])));
                m.triangles.push([a, b, c]);
            }
            return m;
        }
        let profile = self.profile(samples_per_m);
        let hw = self.placement.half_width_m;
        let bottom = -self.thickness_m() + profile.iter().map(|p| p.1).fold(0.0, f64::min);
        let w = &self.world_from_surface;
        let to_world = |x: f64, y: f64, z: f64| w.transform_point(DVec3::new(x, y, z));
        let dir = |v: DVec3| w.transform_vector(v).normalize();
        let mut m = SurfaceMesh::default();
        let smooth = !matches!(self.kind, super::SurfaceKind::Flat | super::SurfaceKind::Crack { .. });
        // Top: one strip of quads across y per profile segment.
        for (i, seg) in profile.windows(2).enumerate() {
            let (x0, z0) = seg[0];
            let (x1, z1) = seg[1];
            let face_normal = DVec3::new(-(z1 - z0), 0.0, x1 - x0).normalize();
            let vertex_normal = |k: usize| {
                if !smooth {
                    return face_normal;
                }
                let (a, b) = (profile[k.saturating_sub(1)], profile[(k + 1).min(profile.len() - 1)]);
                DVec3::new(-(b.1 - a.1), 0.0, b.0 - a.0).normalize()
            };
            let (n0, n1) = (dir(vertex_normal(i)), dir(vertex_normal(i + 1)));
            let a = m.push_vertex(to_world(x0, -hw, z0), n0);
            let b = m.push_vertex(to_world(x1, -hw, z1), n1);
            let c = m.push_vertex(to_world(x1, hw, z1), n1);
            let d = m.push_vertex(to_world(x0, hw, z0), n0);
            m.quad(a, b, c, d);
        }
        // Sides at y = -hw and y = +hw: the profile polygon down to the bottom.
        for (y, ny) in [(-hw, -1.0), (hw, 1.0)] {
            let n = dir(DVec3::new(0.0, ny, 0.0));
            for seg in profile.windows(2) {
                let (x0, z0) = seg[0];
                let (x1, z1) = seg[1];
                let a = m.push_vertex(to_world(x0, y, bottom), n);
                let b = m.push_vertex(to_world(x1, y, bottom), n);
                let c = m.push_vertex(to_world(x1, y, z1), n);
                let d = m.push_vertex(to_world(x0, y, z0), n);
                if ny < 0.0 {
                    m.quad(a, b, c, d)
                } else {
                    m.quad(a, d, c, b)
                }
            }
        }
        // Ends at x_min and x_max.
        let (first, last) = (profile[0], profile[profile.len() - 1]);
        for ((x, z), nx) in [(first, -1.0), (last, 1.0)] {
            let n = dir(DVec3::new(nx, 0.0, 0.0));
            let a = m.push_vertex(to_world(x, -hw, bottom), n);
            let b = m.push_vertex(to_world(x, hw, bottom), n);
            let c = m.push_vertex(to_world(x, hw, z), n);
            let d = m.push_vertex(to_world(x, -hw, z), n);
            if nx > 0.0 {
                m.quad(a, b, c, d)
            } else {
                m.quad(a, d, c, b)
            }
        }
        m
    }
}
