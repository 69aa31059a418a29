//! Where a URDF's mesh URIs point: `package://NAME/...` resolved the way ROS tools do, plus
//! `file://`, absolute and relative paths.
//!
//! Order for `package://NAME/REST` (the first existing file wins):
//! 1. `--package-path NAME=DIR` given by the user: `DIR/REST`;
//! 2. `ROS_PACKAGE_PATH` (ROS 1): each entry `D` as `D/NAME/REST`, or `D/REST` when `D` is
//!    itself the package folder (its last component is NAME);
//! 3. `AMENT_PREFIX_PATH` (ROS 2): each prefix `P` as `P/share/NAME/REST`;
//! 4. upward from the URDF's folder: each ancestor `A` as `A/NAME/REST`, or `A/REST` when `A`
//!    is named NAME (a description package checked out on its own).
//!
//! A URI that resolves nowhere is an error listing every path tried.

use std::path::{Path, PathBuf};

/// How to resolve mesh URIs for one URDF.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ResolveOptions {
    /// The URDF's folder (relative paths and the upward search start here); `None` for a URDF
    /// held in memory.
    pub base_dir: Option<PathBuf>,
    /// `NAME=DIR` pairs given by the user, tried first.
    pub package_paths: Vec<(String, PathBuf)>,
    /// The value of `ROS_PACKAGE_PATH` (`:`-separated), if set.
    pub ros_package_path: Option<String>,
    /// The value of `AMENT_PREFIX_PATH` (`:`-separated), if set.
    pub ament_prefix_path: Option<String>,
}

impl ResolveOptions {
    /// Options for a URDF file: its folder as the base, the ROS variables from the environment.
    pub fn for_file(urdf_path: &Path, package_paths: Vec<(String, PathBuf)>) -> Self {
        Self {
            base_dir: urdf_path.parent().map(|p| {
                if p.as_os_str().is_empty() {
                    PathBuf::from(".")
                } else {
                    p.to_path_buf()
                }
            }),
            package_paths,
            ros_package_path: std::env::var("ROS_PACKAGE_PATH").ok(),
            ament_prefix_path: std::env::var("AMENT_PREFIX_PATH").ok(),
        }
    }

    /// Parses a `NAME=DIR` argument (the CLI's `--package-path`).
    pub fn parse_package_path(arg: &str) -> Result<(String, PathBuf), String> {
        match arg.split_once('=') {
            Some((name, dir)) if !name.trim().is_empty() && !dir.trim().is_empty() => {
                Ok((name.trim().to_string(), PathBuf::from(dir.trim())))
            }
            _ => Err(format!("'{arg}': expected NAME=DIR (a package name and its folder)")),
        }
    }

    /// Every path `uri` may name, in the order they are tried.
    pub fn candidates(&self, uri: &str) -> Vec<PathBuf> {
        if let Some(rest) = uri.strip_prefix("package://") {
            let (name, rel) = rest.split_once('/').unwrap_or((rest, ""));
            return self.package_candidates(name, rel);
        }
        let plain = uri.strip_prefix("file://").unwrap_or(uri);
        let path = Path::new(plain);
        if path.is_absolute() {
            vec![path.to_path_buf()]
        } else {
            vec![self.base_dir.clone().unwrap_or_else(|| PathBuf::from(".")).join(path)]
        }
    }

    fn package_candidates(&self, name: &str, rel: &str) -> Vec<PathBuf> {
        let mut out = Vec::new();
        for (n, dir) in &self.package_paths {
            if n == name {
                out.push(dir.join(rel));
            }
        }
        let is_named = |d: &Path| d.file_name().is_some_and(|f| f == name);
        for entry in split_path_list(self.ros_package_path.as_deref()) {
            if is_named(&entry) {
                out.push(entry.join(rel));
            }
            out.push(entry.join(name).join(rel));
        }
        for prefix in split_path_list(self.ament_prefix_path.as_deref()) {
            out.push(prefix.join("share").join(name).join(rel));
        }
        if let Some(base) = &self.base_dir {
            // Canonical, so that `..` and a relative base climb the real folders.
            let start = base.canonicalize().unwrap_or_else(|_| base.clone());
            for ancestor in start.ancestors() {
                if is_named(ancestor) {
                    out.push(ancestor.join(rel));
                }
                out.push(ancestor.join(name).join(rel));
            }
        }
        out
    }

    /// The first candidate that is a file, or every path tried.
    pub fn resolve(&self, uri: &str) -> Result<PathBuf, Vec<PathBuf>> {
        let candidates = self.candidates(uri);
        match candidates.iter().find(|p| p.is_file()) {
            Some(found) => Ok(found.clone()),
            None => Err(candidates),
        }
    }
}

fn split_path_list(value: Option<&str>) -> Vec<PathBuf> {
    value
        .unwrap_or("")
        .split(':')
        .filter(|s| !s.trim().is_empty())
        .map(PathBuf::from)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> PathBuf {
        let root = std::env::temp_dir().join(format!("forcelab-resolve-{}", std::process::id()));
        for dir in [
            "ros1/my_robot/meshes",
            "ament/share/my_robot/meshes",
            "ws/src/my_robot/meshes",
            "ws/src/my_robot/urdf",
            "user/meshes",
        ] {
            std::fs::create_dir_all(root.join(dir)).unwrap();
        }
        for f in [
            "ros1/my_robot/meshes/a.stl",
            "ament/share/my_robot/meshes/a.stl",
            "ws/src/my_robot/meshes/a.stl",
            "user/meshes/a.stl",
            "ws/src/my_robot/urdf/rel.obj",
        ] {
            std::fs::write(root.join(f), "solid x\nendsolid x\n").unwrap();
        }
        root
    }

    #[test]
    fn package_uris_resolve_in_the_documented_order() {
        let root = tree();
        let base = root.join("ws/src/my_robot/urdf");
        let mut o = ResolveOptions {
            base_dir: Some(base.clone()),
            package_paths: vec![("my_robot".into(), root.join("user"))],
            ros_package_path: Some(format!("/nonexistent:{}", root.join("ros1").display())),
            ament_prefix_path: Some(root.join("ament").display().to_string()),
        };
        let uri = "package://my_robot/meshes/a.stl";
        assert_eq!(o.resolve(uri).unwrap(), root.join("user/meshes/a.stl"));
        o.package_paths.clear();
        assert_eq!(o.resolve(uri).unwrap(), root.join("ros1/my_robot/meshes/a.stl"));
        o.ros_package_path = None;
        assert_eq!(o.resolve(uri).unwrap(), root.join("ament/share/my_robot/meshes/a.stl"));
        o.ament_prefix_path = None;
        let found = o.resolve(uri).unwrap();
        assert_eq!(found, root.join("ws/src/my_robot/meshes/a.stl").canonicalize().unwrap());
        // Relative, file:// and absolute paths.
        assert_eq!(o.resolve("rel.obj").unwrap(), base.join("rel.obj"));
        let abs = root.join("user/meshes/a.stl");
        assert_eq!(o.resolve(&format!("file://{}", abs.display())).unwrap(), abs);
        assert_eq!(o.resolve(&abs.display().to_string()).unwrap(), abs);
        // Not found: every place tried is listed.
        let tried = o.resolve("package://other_pkg/meshes/a.stl").unwrap_err();
        assert!(tried.len() > 3, "{tried:?}");
        assert!(
            tried
                .iter()
                .all(|p| p.ends_with("other_pkg/meshes/a.stl") || p.ends_with("meshes/a.stl"))
        );
        std::fs::remove_dir_all(root).ok();
    }

    #[test]
    fn package_path_arguments_parse_or_say_what_was_expected() {
        assert_eq!(
            ResolveOptions::parse_package_path("ur_description=/opt/ur").unwrap(),
            ("ur_description".to_string(), PathBuf::from("/opt/ur"))
        );
        for bad in ["ur_description", "=/opt", "name="] {
            assert!(
                ResolveOptions::parse_package_path(bad)
                    .unwrap_err()
                    .contains("NAME=DIR")
            );
        }
    }
}
