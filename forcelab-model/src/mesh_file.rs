//! Triangle meshes read from files (STL, COLLADA `.dae`, OBJ) through the mesh-loader crate
//! (the loader urdf-viz uses), and PLY through ply-rs-bw (the reader Rerun uses), validated, given vertex normals where the file has none, and
//! cached by path (and length and modification time) for the whole process, so that the GUI, the offscreen renders and the Rerun
//! recordings share one copy of each file.
//!
//! Units are the file's own (COLLADA's `<unit meter>` is applied by the loader); a URDF's
//! `scale` is applied by whoever places the mesh, not here, so one cached file serves every
//! scale.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// One part of a mesh file (a COLLADA geometry, an OBJ group) with its own colour.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshPart {
    /// Vertex positions in the file's frame and units (COLLADA: metres after `<unit>`).
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals (from the file, else area-weighted from the faces).
    pub normals: Vec<[f32; 3]>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// The part's diffuse colour from its material, linear RGBA 0..1, if the file gives one.
    pub rgba: Option<[f32; 4]>,
}

/// A whole mesh file.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshFile {
    /// The file it came from.
    pub path: PathBuf,
    /// Its parts, each non-empty.
    pub parts: Vec<MeshPart>,
    /// Axis-aligned bounds of every vertex (min, max), file units.
    pub bounds: ([f32; 3], [f32; 3]),
}

impl MeshFile {
    /// Total number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.parts.iter().map(|p| p.triangles.len()).sum()
    }
}

/// A mesh file that could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {what}")]
pub struct MeshFileError {
    /// The file.
    pub path: PathBuf,
    /// What was wrong.
    pub what: String,
}

/// Cache key of a file ([`file_key`]).
pub type Key = (PathBuf, u64, Option<std::time::SystemTime>);
type Cache = Mutex<HashMap<Key, Arc<MeshFile>>>;

fn cache() -> &'static Cache {
    static CACHE: OnceLock<Cache> = OnceLock::new();
    CACHE.get_or_init(|| Mutex::new(HashMap::new()))
}

/// A file's identity for a cache: its canonical path, length and modification time, so that an
/// edited file is read again.
pub fn file_key(path: &Path) -> Key {
    let meta = std::fs::metadata(path).ok();
    (
        path.canonicalize().unwrap_or_else(|_| path.to_path_buf()),
        meta.as_ref().map_or(0, |m| m.len()),
        meta.and_then(|m| m.modified().ok()),
    )
}

/// The value under `key` in a process-wide `cache`, made by `make` the first time (a failure is
/// not cached).
pub fn cached<K: std::hash::Hash + Eq, V, E>(
    cache: &Mutex<HashMap<K, Arc<V>>>,
    key: K,
    make: impl FnOnce() -> Result<V, E>,
) -> Result<Arc<V>, E> {
    // A poisoned lock only means another thread panicked mid-insert; the map is still valid.
    if let Some(found) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return Ok(found.clone());
    }
    let made = Arc::new(make()?);
    cache
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(key, made.clone());
    Ok(made)
}

/// Loads `path` (or returns the copy loaded before in this process).
pub fn load_mesh_file(path: &Path) -> Result<Arc<MeshFile>, MeshFileError> {
    cached(cache(), file_key(path), || read_mesh_file(path))
}

/// Reads and validates a mesh file without the cache.
pub fn read_mesh_file(path: &Path) -> Result<MeshFile, MeshFileError> {
    let fail = |what: String| MeshFileError {
        path: path.to_path_buf(),
        what,
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !matches!(ext.as_str(), "stl" | "dae" | "obj" | "ply") {
        return Err(fail(format!(
            "unsupported mesh format '.{ext}'; ForceLab reads STL, COLLADA (.dae), OBJ and PLY"
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read the file: {e}")))?;
    if ext == "ply" {
        let (positions, triangles) = read_ply(&bytes).map_err(|e| fail(format!("not a valid PLY file: {e}")))?;
        return assemble(path, vec![(positions, Vec::new(), triangles, None)]);
    }
    // mesh-loader detects the format from the extension and the bytes; STL colour parsing on.
    let loader = mesh_loader::Loader::default().stl_parse_color(true);
    let scene = loader
        .load_from_slice(&bytes, path)
        .map_err(|e| fail(format!("not a valid {} file: {e}", ext.to_uppercase())))?;
    let raw = scene
        .meshes
        .iter()
        .enumerate()
        .map(|(k, mesh)| {
            let rgba = scene
                .materials
                .get(k)
                .and_then(|m| m.color.diffuse)
                .or_else(|| mesh.colors[0].first().copied())
                .filter(|c| c.iter().all(|v| v.is_finite()));
            (mesh.vertices.clone(), mesh.normals.clone(), mesh.faces.clone(), rgba)
        })
        .collect();
    assemble(path, raw)
}

/// One part as read: positions, normals (may be empty), triangles, colour.
type RawPart = (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<[u32; 3]>, Option<[f32; 4]>);

/// Validates the parts read from `path` and gives them normals where they have none.
fn assemble(path: &Path, raw: Vec<RawPart>) -> Result<MeshFile, MeshFileError> {
    let fail = |what: String| MeshFileError {
        path: path.to_path_buf(),
        what,
    };
    let mut parts = Vec::new();
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for (k, (vertices, file_normals, faces, rgba)) in raw.into_iter().enumerate() {
        if faces.is_empty() {
            continue;
        }
        let n = vertices.len();
        if let Some(v) = vertices.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
            return Err(fail(format!("part {k}: vertex {v} is not finite ({:?})", vertices[v])));
        }
        if let Some(f) = faces.iter().position(|f| f.iter().any(|&i| i as usize >= n)) {
            return Err(fail(format!(
                "part {k}: triangle {f} indexes vertex {:?}, but the part has {n} vertices",
                faces[f]
            )));
        }
        for v in &vertices {
            for a in 0..3 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
        let normals = if file_normals.len() == n && file_normals.iter().all(|v| v.iter().all(|c| c.is_finite())) {
            file_normals.iter().map(|v| unit_or_z(*v)).collect()
        } else {
            vertex_normals(&vertices, &faces)
        };
        parts.push(MeshPart {
            positions: vertices,
            normals,
            triangles: faces,
            rgba,
        });
    }
    if parts.is_empty() {
        return Err(fail("the file holds no triangles".to_string()));
    }
    Ok(MeshFile {
        path: path.to_path_buf(),
        parts,
        bounds: (lo, hi),
    })
}

/// A PLY file's `vertex` positions (x, y, z) and its `face` polygons (`vertex_indices` or
/// `vertex_index`) as a triangle fan each.
/// Positions and triangles, as read.
type Triangles = (Vec<[f32; 3]>, Vec<[u32; 3]>);

fn read_ply(bytes: &[u8]) -> Result<Triangles, String> {
    use ply_rs_bw::ply::Property;
    let parser = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new();
    let ply = parser
        .read_ply(&mut std::io::Cursor::new(bytes))
        .map_err(|e| e.to_string())?;
    let scalar = |p: Option<&Property>| -> Option<f32> {
        match p? {
            Property::Float(v) => Some(*v),
            Property::Double(v) => Some(*v as f32),
            Property::Int(v) => Some(*v as f32),
            Property::UInt(v) => Some(*v as f32),
            Property::Short(v) => Some(f32::from(*v)),
            Property::UShort(v) => Some(f32::from(*v)),
            Property::Char(v) => Some(f32::from(*v)),
            Property::UChar(v) => Some(f32::from(*v)),
            _ => None,
        }
    };
    let vertices = ply.payload.get("vertex").ok_or("no 'vertex' element")?;
    let mut positions = Vec::with_capacity(vertices.len());
    for (i, v) in vertices.iter().enumerate() {
        let get = |k: &str| scalar(v.get(k)).ok_or_else(|| format!("vertex {i} has no numeric '{k}'"));
        positions.push([get("x")?, get("y")?, get("z")?]);
    }
    let faces = ply
        .payload
        .get("face")
        .ok_or("no 'face' element (a point cloud is not a workpiece)")?;
    let mut triangles = Vec::with_capacity(faces.len());
    for (i, f) in faces.iter().enumerate() {
        let list = f.get("vertex_indices").or_else(|| f.get("vertex_index"));
        let indices: Vec<i64> = match list {
            Some(Property::ListInt(v)) => v.iter().map(|&x| i64::from(x)).collect(),
            Some(Property::ListUInt(v)) => v.iter().map(|&x| i64::from(x)).collect(),
            Some(Property::ListShort(v)) => v.iter().map(|&x| i64::from(x)).collect(),
            Some(Property::ListUShort(v)) => v.iter().map(|&x| i64::from(x)).collect(),
            Some(Property::ListChar(v)) => v.iter().map(|&x| i64::from(x)).collect(),
            Some(Property::ListUChar(v)) => v.iter().map(|&x| i64::from(x)).collect(),
            _ => return Err(format!("face {i} has no integer list 'vertex_indices'")),
        };
        if indices.len() < 3 || indices.iter().any(|&k| k < 0 || k > i64::from(u32::MAX)) {
            return Err(format!(
                "face {i} has indices {indices:?}: expected 3 or more vertex numbers"
            ));
        }
        for k in 1..indices.len() - 1 {
            triangles.push([indices[0] as u32, indices[k] as u32, indices[k + 1] as u32]);
        }
    }
    Ok((positions, triangles))
}

/// Area-weighted vertex normals (the cross product's length is twice the face area).
fn vertex_normals(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut acc = vec![[0.0_f32; 3]; vertices.len()];
    for f in faces {
        let [a, b, c] = f.map(|i| vertices[i as usize]);
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        for &i in f {
            for a in 0..3 {
                acc[i as usize][a] += n[a];
            }
        }
    }
    acc.into_iter().map(unit_or_z).collect()
}

fn unit_or_z(v: [f32; 3]) -> [f32; 3] {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if len > 1e-20 && len.is_finite() {
        [v[0] / len, v[1] / len, v[2] / len]
    } else {
        // A vertex only on degenerate faces: any unit normal shades it acceptably.
        [0.0, 0.0, 1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("forcelab-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    const TETRA_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

    #[test]
    fn an_obj_loads_with_computed_unit_normals_and_bounds() {
        let p = write("tetra.obj", TETRA_OBJ);
        let m = read_mesh_file(&p).unwrap();
        assert_eq!(m.triangle_count(), 4);
        assert_eq!(m.bounds, ([0.0; 3], [1.0; 3]));
        for n in &m.parts[0].normals {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-6);
        }
        // Every copy of the origin vertex has a normal pointing away from the solid.
        let part = &m.parts[0];
        let mut seen = 0;
        for (v, n) in part.positions.iter().zip(&part.normals) {
            if *v == [0.0; 3] {
                seen += 1;
                assert!(n[0] + n[1] + n[2] < -0.5, "{n:?}");
            }
        }
        assert!(seen >= 1);
    }

    #[test]
    fn an_ascii_stl_loads_and_the_cache_shares_one_copy() {
        let stl = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let p = write("tri.stl", stl);
        let a = load_mesh_file(&p).unwrap();
        let b = load_mesh_file(&p).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(a.triangle_count(), 1);
    }

    #[test]
    fn an_ascii_ply_quad_loads_as_two_triangles() {
        let ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
        let m = read_mesh_file(&write("quad.ply", ply)).unwrap();
        assert_eq!(m.parts[0].triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.bounds, ([0.0; 3], [1.0, 1.0, 0.0]));
        assert!(m.parts[0].normals.iter().all(|n| n[2] > 0.99));
    }

    #[test]
    fn bad_files_are_errors_naming_the_file() {
        let empty = write("empty.obj", "# nothing\n");
        assert!(read_mesh_file(&empty).unwrap_err().to_string().contains("no triangles"));
        let nan = write("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
        let e = read_mesh_file(&nan).unwrap_err().to_string();
        assert!(e.contains("nan.obj"), "{e}");
        let cloud = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n";
        for (name, text, want) in [
            ("part.ply", "ply\n", "not a valid PLY"),
            ("cloud.ply", cloud, "no 'face' element"),
            ("part.step", "ISO-10303-21;", "unsupported mesh format '.step'"),
        ] {
            let e = read_mesh_file(&write(name, text)).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains(name), "{e}");
        }
        let missing = std::env::temp_dir().join("forcelab-no-such-mesh.stl");
        assert!(
            read_mesh_file(&missing)
                .unwrap_err()
                .to_string()
                .contains("cannot read")
        );
    }
}
