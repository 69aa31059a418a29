//! Workpieces the project generates itself (no downloaded models): closed slabs whose top is a
//! height field over the part's local (x, y), written as binary STL. The shipped parts in
//! `assets/workpieces/` come from [`ShippedPart::mesh`] (`forcelab workpiece make`; a test
//! regenerates each and compares it with the committed file byte for byte), and the
//! tessellation study meshes the analytic curved sheet with [`slab_mesh`].

use std::io::Write;
use std::path::Path;

use glam::DVec3;

/// A triangle mesh: vertex positions (m) and counter-clockwise triangles seen from outside.
pub type TriangleMesh = (Vec<DVec3>, Vec<[u32; 3]>);

/// A closed slab: the top `z = height(x, y)` sampled on the grid `xs` x `ys` (ascending), a
/// flat bottom `thickness_m` below the lowest top point, and the four sides. The bottom is a
/// fan over the boundary ring, so it adds few triangles.
pub fn slab_mesh(xs: &[f64], ys: &[f64], thickness_m: f64, height: &dyn Fn(f64, f64) -> f64) -> TriangleMesh {
    let (nx, ny) = (xs.len(), ys.len());
    let mut p = Vec::with_capacity(nx * ny + 2 * (nx + ny) + 1);
    let mut t = Vec::new();
    for &x in xs {
        for &y in ys {
            p.push(DVec3::new(x, y, height(x, y)));
        }
    }
    let top = |i: usize, j: usize| (i * ny + j) as u32;
    for i in 0..nx - 1 {
        for j in 0..ny - 1 {
            let (a, b, c, d) = (top(i, j), top(i + 1, j), top(i + 1, j + 1), top(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    // The boundary ring, counter-clockwise seen from above.
    let mut ring = Vec::new();
    ring.extend((0..nx - 1).map(|i| top(i, 0)));
    ring.extend((0..ny - 1).map(|j| top(nx - 1, j)));
    ring.extend((1..nx).rev().map(|i| top(i, ny - 1)));
    ring.extend((1..ny).rev().map(|j| top(0, j)));
    let bottom_z = p.iter().map(|v| v.z).fold(f64::INFINITY, f64::min) - thickness_m;
    let base = p.len() as u32;
    for &k in &ring {
        let v = p[k as usize];
        p.push(DVec3::new(v.x, v.y, bottom_z));
    }
    let centre = p.len() as u32;
    p.push(DVec3::new(
        0.5 * (xs[0] + xs[nx - 1]),
        0.5 * (ys[0] + ys[ny - 1]),
        bottom_z,
    ));
    let m = ring.len();
    for k in 0..m {
        let (a, b) = (ring[k], ring[(k + 1) % m]);
        let (a_low, b_low) = (base + k as u32, base + ((k + 1) % m) as u32);
        // Sides face outwards: the ring runs counter-clockwise seen from above.
        t.push([a, a_low, b_low]);
        t.push([a, b_low, b]);
        // Bottom faces down.
        t.push([centre, b_low, a_low]);
    }
    (p, t)
}

/// `n + 1` evenly spaced samples over `[from, to]` with spacing at most `spacing_m`.
pub fn samples(from: f64, to: f64, spacing_m: f64) -> Vec<f64> {
    let n = ((to - from) / spacing_m).ceil().max(1.0) as usize;
    (0..=n).map(|i| from + (to - from) * i as f64 / n as f64).collect()
}

/// The parts shipped in `assets/workpieces/`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShippedPart {
    /// A car-door-like panel: a bicubic Bezier patch, 40 x 30 cm, 2.6 cm crown.
    DoorPanel,
    /// A turbine-blade-like surface: 30 x 8 cm, twisted +-20 degrees along its length, cambered.
    TurbineBlade,
    /// A 30 x 20 cm flat plate with a weld bead along x: 1.5 mm high, about 20 mm wide
    /// (a Gaussian profile, sigma 6 mm: flanks up to 12 degrees).
    WeldPlate,
}

impl ShippedPart {
    /// Every shipped part.
    pub const ALL: [Self; 3] = [Self::DoorPanel, Self::TurbineBlade, Self::WeldPlate];

    /// File name in `assets/workpieces/`.
    pub fn file_name(self) -> &'static str {
        match self {
            Self::DoorPanel => "door-panel.stl",
            Self::TurbineBlade => "turbine-blade.stl",
            Self::WeldPlate => "weld-plate.stl",
        }
    }

    /// Name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::DoorPanel => "door-panel",
            Self::TurbineBlade => "turbine-blade",
            Self::WeldPlate => "weld-plate",
        }
    }

    /// By command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The top surface's height at local (x, y), m.
    pub fn height(self, x: f64, y: f64) -> f64 {
        match self {
            Self::DoorPanel => {
                // Control heights of the bicubic Bezier patch over u = x/0.4 + 1/2,
                // v = y/0.3 + 1/2 (rows along u): a crown, higher towards +y like a door's
                // waist line.
                const H: [[f64; 4]; 4] = [
                    [0.000, 0.010, 0.014, 0.006],
                    [0.008, 0.030, 0.036, 0.016],
                    [0.008, 0.030, 0.036, 0.016],
                    [0.000, 0.010, 0.014, 0.006],
                ];
                let bern = |s: f64| {
                    let r = 1.0 - s;
                    [r * r * r, 3.0 * s * r * r, 3.0 * s * s * r, s * s * s]
                };
                let (bu, bv) = (bern(x / 0.4 + 0.5), bern(y / 0.3 + 0.5));
                (0..4)
                    .map(|i| (0..4).map(|j| bu[i] * bv[j] * H[i][j]).sum::<f64>())
                    .sum()
            }
            Self::TurbineBlade => {
                let twist = 20f64.to_radians() * x / 0.15;
                let camber = 0.012 * (1.0 - (y / 0.04).powi(2));
                y * twist.tan() + camber
            }
            Self::WeldPlate => {
                let sigma = 0.006;
                0.0015 * (-(y / sigma).powi(2)).exp()
            }
        }
    }

    /// The generated mesh, m.
    pub fn mesh(self) -> TriangleMesh {
        let h = move |x: f64, y: f64| self.height(x, y);
        match self {
            Self::DoorPanel => slab_mesh(&samples(-0.2, 0.2, 0.005), &samples(-0.15, 0.15, 0.005), 0.002, &h),
            Self::TurbineBlade => slab_mesh(&samples(-0.15, 0.15, 0.003), &samples(-0.04, 0.04, 0.002), 0.004, &h),
            Self::WeldPlate => {
                // Fine across the bead, coarse on the flat plate.
                let mut ys = samples(-0.1, -0.016, 0.007);
                ys.pop();
                ys.extend(samples(-0.016, 0.016, 0.0008));
                ys.extend(samples(0.016, 0.1, 0.007).into_iter().skip(1));
                slab_mesh(&samples(-0.15, 0.15, 0.01), &ys, 0.01, &h)
            }
        }
    }
}

/// Binary STL bytes of a mesh (float32, the format's only precision).
pub fn stl_bytes(mesh: &TriangleMesh, header: &str) -> Vec<u8> {
    let (p, t) = mesh;
    let mut out = Vec::with_capacity(84 + 50 * t.len());
    let mut head = [b' '; 80];
    for (d, s) in head.iter_mut().zip(header.bytes()) {
        *d = s;
    }
    out.extend_from_slice(&head);
    out.extend_from_slice(&(t.len() as u32).to_le_bytes());
    for tri in t {
        let [a, b, c] = tri.map(|i| p[i as usize]);
        let n = (b - a).cross(c - a).try_normalize().unwrap_or(DVec3::Z);
        for v in [n, a, b, c] {
            for x in v.to_array() {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// Writes a mesh as binary STL.
pub fn write_stl(path: &Path, mesh: &TriangleMesh, header: &str) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(&stl_bytes(mesh, header))?;
    f.flush()
}
