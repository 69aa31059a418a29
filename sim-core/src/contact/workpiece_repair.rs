//! Checks and repairs of a workpiece's triangle soup before it becomes a contact mesh: what is
//! refused (empty, non-finite, huge, absurd units) and what is fixed with a warning (coincident
//! vertices welded, degenerate and duplicate triangles dropped, inconsistently wound triangles
//! flipped so that every connected piece faces one way, open edges and non-manifold edges
//! reported). Each step counts what it did in a [`RepairReport`].

use std::collections::HashMap;

use glam::DVec3;

/// The most triangles a workpiece may have (a 5-million-triangle BVH is about 1 GB).
pub const MAX_TRIANGLES: usize = 5_000_000;
/// The largest extent a workpiece may have after scaling, m (larger ones are almost always a
/// file in millimetres read as metres).
pub const MAX_EXTENT_M: f64 = 20.0;
/// The smallest extent, m (smaller ones are a file in metres scaled as if in millimetres).
pub const MIN_EXTENT_M: f64 = 1e-3;

/// What the checks found and repaired.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RepairReport {
    /// Triangles in the file.
    pub triangles_in: usize,
    /// Vertices merged into another at the same place (within 1e-9 of the extent).
    pub vertices_welded: usize,
    /// Triangles with (near) zero area, dropped.
    pub degenerate_removed: usize,
    /// Triangles repeating another's three vertices, dropped.
    pub duplicates_removed: usize,
    /// Triangles turned over to agree with their neighbours' winding (or, for an open piece,
    /// so that the piece faces local +z; for a closed one, outwards).
    pub flipped: usize,
    /// Edges used by one triangle only: the mesh is an open sheet, not a closed solid.
    pub open_edges: usize,
    /// Edges shared by more than two triangles.
    pub non_manifold_edges: usize,
    /// Connected pieces.
    pub components: usize,
}

impl RepairReport {
    /// One line per repair or finding worth telling the user about.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.degenerate_removed > 0 {
            w.push(format!(
                "dropped {} degenerate (zero-area) triangles",
                self.degenerate_removed
            ));
        }
        if self.duplicates_removed > 0 {
            w.push(format!("dropped {} duplicate triangles", self.duplicates_removed));
        }
        if self.flipped > 0 {
            w.push(format!(
                "turned over {} triangles whose winding disagreed with their neighbours' (flipped normals)",
                self.flipped
            ));
        }
        if self.open_edges > 0 {
            w.push(format!(
                "not watertight: {} open edges; treated as a sheet, touched from the side its normals face",
                self.open_edges
            ));
        }
        if self.non_manifold_edges > 0 {
            w.push(format!(
                "{} edges are shared by more than two triangles (non-manifold); their normals are averaged",
                self.non_manifold_edges
            ));
        }
        w
    }
}

/// A refused mesh: what is wrong, for the caller to prefix with the file.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct MeshRejected(pub String);

/// The repaired mesh: positions (m), triangles wound consistently, and the report.
pub(crate) struct Repaired {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub report: RepairReport,
}

/// Refuses a soup that is empty, too large, not finite, indexed out of range, or of a size
/// no workpiece has; else its lowest corner and its extent (the largest side of its box), m.
fn check_soup(positions: &[DVec3], triangles: &[[u32; 3]]) -> Result<(DVec3, f64), MeshRejected> {
    if triangles.is_empty() || positions.is_empty() {
        return Err(MeshRejected("the mesh holds no triangles".into()));
    }
    if triangles.len() > MAX_TRIANGLES {
        return Err(MeshRejected(format!(
            "{} triangles: more than the {MAX_TRIANGLES} a workpiece may have; decimate it",
            triangles.len()
        )));
    }
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(MeshRejected(format!("vertex {i} is not finite ({:?})", positions[i])));
    }
    if let Some(t) = triangles
        .iter()
        .position(|t| t.iter().any(|&i| i as usize >= positions.len()))
    {
        return Err(MeshRejected(format!(
            "triangle {t} indexes vertex {:?}, but there are {} vertices",
            triangles[t],
            positions.len()
        )));
    }
    let (lo, hi) = positions
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let extent = (hi - lo).max_element();
    if extent > MAX_EXTENT_M {
        return Err(MeshRejected(format!(
            "the part is {extent:.3} m across after scaling, more than {MAX_EXTENT_M} m: is the file in millimetres? set scale = 0.001"
        )));
    }
    if extent < MIN_EXTENT_M {
        return Err(MeshRejected(format!(
            "the part is {extent:.2e} m across after scaling, less than {MIN_EXTENT_M} m: is the scale right?"
        )));
    }
    Ok((lo, extent))
}

/// Checks and repairs a triangle soup already in metres; `up` is the direction an open piece
/// should face (local +z).
pub(crate) fn repair(positions: &[DVec3], triangles: &[[u32; 3]], up: DVec3) -> Result<Repaired, MeshRejected> {
    let mut report = RepairReport {
        triangles_in: triangles.len(),
        ..RepairReport::default()
    };
    let (lo, extent) = check_soup(positions, triangles)?;

    // Weld: vertices that round to the same cell of 1e-9 of the extent are one.
    let cell = extent * 1e-9;
    let mut index_of: HashMap<[i64; 3], u32> = HashMap::with_capacity(positions.len());
    let mut remap = Vec::with_capacity(positions.len());
    let mut welded = Vec::with_capacity(positions.len());
    for p in positions {
        let key = ((*p - lo) / cell).round().to_array().map(|v| v as i64);
        let next = welded.len() as u32;
        let id = *index_of.entry(key).or_insert(next);
        if id == next {
            welded.push(*p);
        }
        remap.push(id);
    }
    report.vertices_welded = positions.len() - welded.len();

    // Degenerate and duplicate triangles.
    let area_floor = (extent * 1e-7).powi(2);
    let mut seen = std::collections::HashSet::with_capacity(triangles.len());
    let mut tris = Vec::with_capacity(triangles.len());
    for t in triangles {
        let t = t.map(|i| remap[i as usize]);
        let [a, b, c] = t.map(|i| welded[i as usize]);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || (b - a).cross(c - a).length() * 0.5 <= area_floor {
            report.degenerate_removed += 1;
            continue;
        }
        let mut key = t;
        key.sort_unstable();
        if !seen.insert(key) {
            report.duplicates_removed += 1;
            continue;
        }
        tris.push(t);
    }
    if tris.is_empty() {
        return Err(MeshRejected(
            "every triangle is degenerate (zero area): nothing to touch".into(),
        ));
    }
    orient(&welded, &mut tris, up, &mut report);
    Ok(Repaired {
        positions: welded,
        triangles: tris,
        report,
    })
}

/// Makes each connected piece's winding consistent (breadth-first over shared edges), then
/// turns each piece to face `up` (open) or outwards (closed, positive signed volume).
fn orient(positions: &[DVec3], tris: &mut [[u32; 3]], up: DVec3, report: &mut RepairReport) {
    let edge = |a: u32, b: u32| if a < b { (a, b) } else { (b, a) };
    let mut users: HashMap<(u32, u32), Vec<u32>> = HashMap::with_capacity(tris.len() * 2);
    for (k, t) in tris.iter().enumerate() {
        for e in 0..3 {
            users.entry(edge(t[e], t[(e + 1) % 3])).or_default().push(k as u32);
        }
    }
    report.open_edges = users.values().filter(|u| u.len() == 1).count();
    let before = tris.to_vec();
    report.non_manifold_edges = users.values().filter(|u| u.len() > 2).count();
    // Whether triangle t runs along a -> b.
    let runs = |t: &[u32; 3], a: u32, b: u32| (0..3).any(|e| t[e] == a && t[(e + 1) % 3] == b);
    let mut piece = vec![u32::MAX; tris.len()];
    let mut pieces = 0;
    for seed in 0..tris.len() {
        if piece[seed] != u32::MAX {
            continue;
        }
        let id = pieces;
        pieces += 1;
        piece[seed] = id;
        let mut members = vec![seed];
        let mut queue = std::collections::VecDeque::from([seed]);
        while let Some(k) = queue.pop_front() {
            let t = tris[k];
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                let Some(neighbours) = users.get(&edge(a, b)) else {
                    continue;
                };
                // Non-manifold edges do not propagate winding (no single right answer).
                if neighbours.len() != 2 {
                    continue;
                }
                for &m in neighbours {
                    let m = m as usize;
                    if piece[m] != u32::MAX {
                        continue;
                    }
                    // Consistent neighbours run the shared edge the other way.
                    if runs(&tris[m], a, b) {
                        tris[m].swap(1, 2);
                    }
                    piece[m] = id;
                    members.push(m);
                    queue.push_back(m);
                }
            }
        }
        // Which way the piece faces: outwards for a closed piece, towards `up` for a sheet.
        let closed = members.iter().all(|&k| {
            let t = tris[k];
            (0..3).all(|e| users.get(&edge(t[e], t[(e + 1) % 3])).is_some_and(|u| u.len() == 2))
        });
        let (mut volume, mut facing) = (0.0, 0.0);
        for &k in &members {
            let [a, b, c] = tris[k].map(|i| positions[i as usize]);
            volume += a.dot(b.cross(c));
            facing += (b - a).cross(c - a).dot(up);
        }
        let turn = if closed { volume < 0.0 } else { facing < 0.0 };
        if turn {
            for &k in &members {
                tris[k].swap(1, 2);
            }
        }
    }
    report.components = pieces as usize;
    report.flipped = tris.iter().zip(&before).filter(|(a, b)| a != b).count();
}

/// Faces meeting at more than this angle keep their own normals at a shared vertex (a part's
/// rim stays sharp while its curved top is smoothed), rad.
pub const CREASE_ANGLE_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// Per-corner unit normals: at each corner of each triangle, the area-weighted normals of the
/// triangles around that vertex that lie within [`CREASE_ANGLE_RAD`] of this one.
pub(crate) fn corner_normals(positions: &[DVec3], tris: &[[u32; 3]]) -> Vec<[DVec3; 3]> {
    let weighted: Vec<DVec3> = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            (b - a).cross(c - a)
        })
        .collect();
    let unit: Vec<DVec3> = weighted.iter().map(|n| n.normalize_or_zero()).collect();
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); positions.len()];
    for (k, t) in tris.iter().enumerate() {
        for &v in t {
            around[v as usize].push(k as u32);
        }
    }
    let cos_crease = CREASE_ANGLE_RAD.cos();
    tris.iter()
        .enumerate()
        .map(|(k, t)| {
            t.map(|v| {
                let n: DVec3 = around[v as usize]
                    .iter()
                    .filter(|&&f| unit[f as usize].dot(unit[k]) >= cos_crease)
                    .map(|&f| weighted[f as usize])
                    .sum();
                n.try_normalize().unwrap_or(unit[k])
            })
        })
        .collect()
}
