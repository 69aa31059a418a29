//! Triangle meshes with normals for the URDF primitives (boxes, cylinders, spheres), the force
//! arrows and the floor grid. Plain CPU data: the pipelines upload it.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// One vertex of a lit mesh.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct MeshVertex {
    /// Position in the mesh frame, m.
    pub position: [f32; 3],
    /// Unit normal in the mesh frame.
    pub normal: [f32; 3],
}

/// One vertex of a line.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct LineVertex {
    /// Position, world frame, m.
    pub position: [f32; 3],
    /// Linear RGBA.
    pub colour: [f32; 4],
}

/// An indexed triangle list.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertices.
    pub vertices: Vec<MeshVertex>,
    /// Counter-clockwise triangles.
    pub indices: Vec<u32>,
}

impl MeshData {
    fn vertex(&mut self, p: Vec3, n: Vec3) -> u32 {
        self.vertices.push(MeshVertex {
            position: p.to_array(),
            normal: n.normalize_or_zero().to_array(),
        });
        // Meshes here have at most tens of thousands of vertices.
        (self.vertices.len() - 1) as u32
    }

    /// A mesh file's part, scaled per axis (normals transformed by the inverse scale;
    /// `mirrored` flips the winding of a mesh scaled by a negative factor).
    pub fn from_part(part: &sim_core::mesh_file::MeshPart, scale: Vec3, mirrored: bool) -> Self {
        let inv = Vec3::ONE / scale;
        let vertices = part
            .positions
            .iter()
            .zip(&part.normals)
            .map(|(p, n)| MeshVertex {
                position: (Vec3::from(*p) * scale).to_array(),
                normal: (Vec3::from(*n) * inv).normalize_or_zero().to_array(),
            })
            .collect();
        let indices = part
            .triangles
            .iter()
            .flat_map(|t| if mirrored { [t[0], t[2], t[1]] } else { *t })
            .collect();
        Self { vertices, indices }
    }

    /// Appends `other` (its indices shifted).
    pub fn append(&mut self, other: &MeshData) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// An axis-aligned box with full side lengths `size`, centred on the origin (flat normals).
    pub fn cuboid(size: Vec3) -> Self {
        let h = size * 0.5;
        let mut m = Self::default();
        // Each face: normal, and two tangents u, v with u x v = n.
        for (n, u, v) in [
            (Vec3::X, Vec3::Y, Vec3::Z),
            (-Vec3::X, Vec3::Z, Vec3::Y),
            (Vec3::Y, Vec3::Z, Vec3::X),
            (-Vec3::Y, Vec3::X, Vec3::Z),
            (Vec3::Z, Vec3::X, Vec3::Y),
            (-Vec3::Z, Vec3::Y, Vec3::X),
        ] {
            let c = n * h;
            let (du, dv) = (u * h, v * h);
            let a = m.vertex(c - du - dv, n);
            let b = m.vertex(c + du - dv, n);
            let cc = m.vertex(c + du + dv, n);
            let d = m.vertex(c - du + dv, n);
            m.indices.extend_from_slice(&[a, b, cc, a, cc, d]);
        }
        m
    }

    /// A capped cylinder along z from `z0` to `z1` (smooth sides, flat caps).
    pub fn cylinder_between(radius: f32, z0: f32, z1: f32, segments: u32) -> Self {
        let mut m = Self::default();
        let ring = |k: u32| {
            let a = std::f32::consts::TAU * k as f32 / segments as f32;
            Vec3::new(a.cos(), a.sin(), 0.0)
        };
        for k in 0..segments {
            let (r0, r1) = (ring(k), ring(k + 1));
            let a = m.vertex(r0 * radius + Vec3::Z * z0, r0);
            let b = m.vertex(r1 * radius + Vec3::Z * z0, r1);
            let c = m.vertex(r1 * radius + Vec3::Z * z1, r1);
            let d = m.vertex(r0 * radius + Vec3::Z * z1, r0);
            m.indices.extend_from_slice(&[a, b, c, a, c, d]);
        }
        for (z, n) in [(z1, Vec3::Z), (z0, -Vec3::Z)] {
            let centre = m.vertex(Vec3::Z * z, n);
            for k in 0..segments {
                let p0 = m.vertex(ring(k) * radius + Vec3::Z * z, n);
                let p1 = m.vertex(ring(k + 1) * radius + Vec3::Z * z, n);
                if n.z > 0.0 {
                    m.indices.extend_from_slice(&[centre, p0, p1]);
                } else {
                    m.indices.extend_from_slice(&[centre, p1, p0]);
                }
            }
        }
        m
    }

    /// A URDF cylinder: along z, centred on the origin.
    pub fn cylinder(radius: f32, length: f32) -> Self {
        Self::cylinder_between(radius, -0.5 * length, 0.5 * length, 32)
    }

    /// A cone along z with its base (radius `radius`) at `z0` and its apex at `z1`.
    pub fn cone(radius: f32, z0: f32, z1: f32, segments: u32) -> Self {
        let mut m = Self::default();
        let h = z1 - z0;
        for k in 0..segments {
            let a0 = std::f32::consts::TAU * k as f32 / segments as f32;
            let a1 = std::f32::consts::TAU * (k + 1) as f32 / segments as f32;
            let side = |a: f32| Vec3::new(a.cos() * h, a.sin() * h, radius);
            let p0 = Vec3::new(a0.cos() * radius, a0.sin() * radius, z0);
            let p1 = Vec3::new(a1.cos() * radius, a1.sin() * radius, z0);
            let amid = 0.5 * (a0 + a1);
            let i0 = m.vertex(p0, side(a0));
            let i1 = m.vertex(p1, side(a1));
            let apex = m.vertex(Vec3::Z * z1, side(amid));
            m.indices.extend_from_slice(&[i0, i1, apex]);
            let c = m.vertex(Vec3::Z * z0, -Vec3::Z);
            let b0 = m.vertex(p0, -Vec3::Z);
            let b1 = m.vertex(p1, -Vec3::Z);
            m.indices.extend_from_slice(&[c, b1, b0]);
        }
        m
    }

    /// A UV sphere of the given radius centred on the origin.
    pub fn sphere(radius: f32, stacks: u32, slices: u32) -> Self {
        let mut m = Self::default();
        for i in 0..=stacks {
            let polar = std::f32::consts::PI * i as f32 / stacks as f32;
            for j in 0..=slices {
                let az = std::f32::consts::TAU * j as f32 / slices as f32;
                let n = Vec3::new(polar.sin() * az.cos(), polar.sin() * az.sin(), polar.cos());
                m.vertex(n * radius, n);
            }
        }
        let row = slices + 1;
        for i in 0..stacks {
            for j in 0..slices {
                let a = i * row + j;
                let b = a + row;
                m.indices.extend_from_slice(&[a, b, a + 1, a + 1, b, b + 1]);
            }
        }
        m
    }

    /// An arrow from `from` along `vector` (world frame): a shaft and a cone head whose size
    /// follows the shaft radius. Empty for a vector shorter than a millimetre.
    pub fn arrow(from: Vec3, vector: Vec3, shaft_radius: f32) -> Self {
        let length = vector.length();
        if length < 1e-3 {
            return Self::default();
        }
        let head = (6.0 * shaft_radius).min(0.5 * length);
        let mut m = Self::cylinder_between(shaft_radius, 0.0, length - head, 16);
        m.append(&Self::cone(2.5 * shaft_radius, length - head, length, 16));
        let rotation = glam::Quat::from_rotation_arc(Vec3::Z, vector / length);
        for v in &mut m.vertices {
            v.position = (rotation * Vec3::from(v.position) + from).to_array();
            v.normal = (rotation * Vec3::from(v.normal)).to_array();
        }
        m
    }
}

/// A square grid of lines on the plane z = `z`, centred on (cx, cy), `half_extent` wide each
/// way, a line every `spacing` metres; the axes through the centre drawn darker.
pub fn floor_grid(cx: f32, cy: f32, z: f32, half_extent: f32, spacing: f32) -> Vec<LineVertex> {
    let n = (half_extent / spacing).round() as i32;
    let mut lines = Vec::new();
    for k in -n..=n {
        let colour = if k == 0 {
            [0.25, 0.25, 0.28, 1.0]
        } else {
            [0.55, 0.56, 0.6, 1.0]
        };
        let o = k as f32 * spacing;
        for (a, b) in [
            ([cx + o, cy - half_extent], [cx + o, cy + half_extent]),
            ([cx - half_extent, cy + o], [cx + half_extent, cy + o]),
        ] {
            lines.push(LineVertex {
                position: [a[0], a[1], z],
                colour,
            });
            lines.push(LineVertex {
                position: [b[0], b[1], z],
                colour,
            });
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Axis-aligned bounds of the vertices (None when empty).
    fn bounds(m: &MeshData) -> Option<(Vec3, Vec3)> {
        let mut it = m.vertices.iter().map(|v| Vec3::from(v.position));
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// Sum over triangles of (centroid . area normal) / 3 = enclosed volume for a closed,
    /// outward-wound mesh; and every vertex normal points away from the centre for convex shapes.
    fn volume(m: &MeshData) -> f32 {
        m.indices
            .chunks(3)
            .map(|t| {
                let [a, b, c] = [t[0], t[1], t[2]].map(|i| Vec3::from(m.vertices[i as usize].position));
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn primitives_are_closed_outward_and_have_the_right_volume() {
        let b = MeshData::cuboid(Vec3::new(0.1, 0.2, 0.3));
        assert!((volume(&b) - 0.006).abs() < 1e-7);
        let c = MeshData::cylinder(0.05, 0.4);
        let exact = std::f32::consts::PI * 0.05 * 0.05 * 0.4;
        assert!((volume(&c) - exact).abs() / exact < 0.01, "{}", volume(&c));
        let s = MeshData::sphere(0.1, 24, 48);
        let exact = 4.0 / 3.0 * std::f32::consts::PI * 1e-3;
        assert!((volume(&s) - exact).abs() / exact < 0.01);
        for m in [&b, &c, &s] {
            for v in &m.vertices {
                let (p, n) = (Vec3::from(v.position), Vec3::from(v.normal));
                assert!((n.length() - 1.0).abs() < 1e-5);
                assert!(p.dot(n) > -1e-6, "normal points inwards at {p}");
            }
        }
    }

    #[test]
    fn arrow_spans_its_vector() {
        let from = Vec3::new(0.1, 0.2, 0.3);
        let v = Vec3::new(0.0, -0.2, 0.1);
        let m = MeshData::arrow(from, v, 0.003);
        let (lo, hi) = bounds(&m).unwrap();
        let tip = from + v;
        assert!(lo.y <= tip.y + 1e-6 && hi.y >= from.y - 1e-6);
        // The apex is the farthest vertex along the arrow and sits at from + v.
        let far = m
            .vertices
            .iter()
            .map(|x| (Vec3::from(x.position) - from).dot(v.normalize()))
            .fold(f32::MIN, f32::max);
        assert!((far - v.length()).abs() < 1e-5);
        assert!(MeshData::arrow(from, Vec3::ZERO, 0.003).vertices.is_empty());
    }

    #[test]
    fn grid_has_two_lines_per_step() {
        let g = floor_grid(0.0, 0.0, 0.0, 1.0, 0.25);
        assert_eq!(g.len(), 9 * 2 * 2);
    }
}
