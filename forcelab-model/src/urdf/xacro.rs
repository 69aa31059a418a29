//! Descriptions written as xacro (`.xacro`, `.urdf.xacro`, as ROS description packages ship
//! them): expanded by the `xacro` program (the PyPI package runs without ROS: `pip install
//! xacro`) into URDF text, which the loader then reads like any file. The program is
//! `$FORCELAB_XACRO` or `xacro` on the PATH; `NAME:=VALUE` arguments go to it as given.
//! `$(find PKG)` resolves through the user's `NAME=DIR` package folders first: without ROS,
//! xacro has no package index, so the expansion runs with a small stand-in for ROS's
//! `ament_index_python` that answers from those folders, then from `AMENT_PREFIX_PATH` and
//! `ROS_PACKAGE_PATH` as ROS would.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::error::ModelError;

/// Whether `path` names a xacro file (by its extension, `.xacro`).
pub fn is_xacro(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("xacro"))
}

/// Parses a `NAME:=VALUE` xacro argument.
pub fn parse_xacro_arg(text: &str) -> Result<(String, String), String> {
    match text.split_once(":=") {
        Some((name, value)) if !name.trim().is_empty() => Ok((name.trim().to_string(), value.to_string())),
        _ => Err(format!("{text:?}: expected NAME:=VALUE (as xacro takes it)")),
    }
}

/// The stand-in for `ament_index_python.packages` that `$(find PKG)` calls.
const AMENT_SHIM: &str = r#"import json
import os


class PackageNotFoundError(KeyError):
    pass


def get_package_share_directory(name):
    given = json.loads(os.environ.get("FORCELAB_XACRO_PACKAGES", "{}"))
    if name in given:
        return given[name]
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        marker = os.path.join(prefix, "share", "ament_index", "resource_index", "packages", name)
        if os.path.exists(marker):
            return os.path.join(prefix, "share", name)
    for root in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        for candidate in (os.path.join(root, name), root):
            if os.path.basename(os.path.normpath(candidate)) == name and os.path.exists(
                os.path.join(candidate, "package.xml")
            ):
                return candidate
    raise PackageNotFoundError(
        "package '%s' not found: give its folder with --package-path %s=DIR "
        "(or robot.package_paths in a scenario)" % (name, name)
    )
"#;

/// A folder of its own under the system's temporary folder, removed when dropped.
struct ShimDir(PathBuf);

impl ShimDir {
    fn new() -> std::io::Result<Self> {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "forcelab-xacro-{}-{}",
            std::process::id(),
            COUNT.fetch_add(1, Ordering::SeqCst)
        ));
        let package = dir.join("ament_index_python");
        std::fs::create_dir_all(&package)?;
        std::fs::write(package.join("__init__.py"), "")?;
        std::fs::write(package.join("packages.py"), AMENT_SHIM)?;
        Ok(Self(dir))
    }
}

impl Drop for ShimDir {
    fn drop(&mut self) {
        // Only a temporary folder: if it cannot be removed, the system's cleaning will.
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Expands the xacro file at `path` with `args` (`NAME:=VALUE`), `$(find PKG)` answered from
/// `package_paths` first; the URDF text, or an error naming the file and what to do. The
/// program is `$FORCELAB_XACRO`, else `xacro` on the PATH.
pub fn expand_xacro(
    path: &Path,
    args: &[(String, String)],
    package_paths: &[(String, PathBuf)],
) -> Result<String, ModelError> {
    let program = std::env::var_os("FORCELAB_XACRO").unwrap_or_else(|| "xacro".into());
    expand_with(&program, path, args, package_paths)
}

/// [`expand_xacro`] with the program given.
fn expand_with(
    program: &std::ffi::OsStr,
    path: &Path,
    args: &[(String, String)],
    package_paths: &[(String, PathBuf)],
) -> Result<String, ModelError> {
    let fail = |message: String| ModelError::Xacro {
        path: path.to_path_buf(),
        message,
    };
    let shim = ShimDir::new().map_err(|e| fail(format!("cannot write xacro's package index stand-in: {e}")))?;
    let python_path = match std::env::var_os("PYTHONPATH") {
        Some(existing) => {
            let mut all = vec![shim.0.clone()];
            all.extend(std::env::split_paths(&existing));
            std::env::join_paths(all).map_err(|e| fail(format!("PYTHONPATH: {e}")))?
        }
        None => shim.0.clone().into_os_string(),
    };
    let packages: std::collections::BTreeMap<&str, String> = package_paths
        .iter()
        .map(|(name, dir)| {
            // xacro runs in this process's folder; a relative folder means the same there, but
            // an absolute one survives a `cd` in the included files' processing.
            let dir = std::path::absolute(dir).unwrap_or_else(|_| dir.clone());
            (name.as_str(), dir.display().to_string())
        })
        .collect();
    let packages_json = packages
        .iter()
        .map(|(k, v)| format!("{}: {}", json_string(k), json_string(v)))
        .collect::<Vec<_>>()
        .join(", ");
    let output = Command::new(program)
        .arg(path)
        .args(args.iter().map(|(k, v)| format!("{k}:={v}")))
        .env("PYTHONPATH", python_path)
        .env("FORCELAB_XACRO_PACKAGES", format!("{{{packages_json}}}"))
        .output()
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                fail(format!(
                    "is a xacro file, and no xacro program was found ({}): install it with `pip install xacro` (it runs without ROS) or point FORCELAB_XACRO at it, or expand the file yourself: `xacro {} NAME:=VALUE > robot.urdf`",
                    Path::new(program).display(),
                    path.display()
                ))
            } else {
                fail(format!("cannot run {}: {e}", Path::new(program).display()))
            }
        })?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        let tail: Vec<&str> = stderr
            .lines()
            .rev()
            .take(6)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        return Err(fail(format!(
            "xacro could not expand it ({}): {}",
            output.status,
            tail.join(" | ")
        )));
    }
    String::from_utf8(output.stdout).map_err(|_| fail("xacro's output is not UTF-8 text".into()))
}

/// `s` as a JSON string literal.
fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments_and_extensions_are_read_as_xacro_has_them() {
        assert!(is_xacro(Path::new("robot.urdf.xacro")));
        assert!(is_xacro(Path::new("arm.XACRO")));
        assert!(!is_xacro(Path::new("robot.urdf")));
        assert_eq!(parse_xacro_arg("prefix:=left_"), Ok(("prefix".into(), "left_".into())));
        assert_eq!(parse_xacro_arg("empty:="), Ok(("empty".into(), String::new())));
        assert!(
            parse_xacro_arg("prefix=left_")
                .unwrap_err()
                .contains("expected NAME:=VALUE")
        );
        assert!(parse_xacro_arg(":=x").is_err());
        assert_eq!(json_string("a\"b\\c"), r#""a\"b\\c""#);
    }

    /// Without the program the message says how to get it and how to expand by hand.
    #[test]
    fn a_missing_xacro_program_is_named_with_the_way_out() {
        let program = std::ffi::OsStr::new("/no/such/xacro");
        let e = expand_with(program, Path::new("arm.urdf.xacro"), &[], &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("arm.urdf.xacro: is a xacro file, and no xacro program was found"),
            "{e}"
        );
        assert!(
            e.contains("pip install xacro") && e.contains("xacro arm.urdf.xacro NAME:=VALUE > robot.urdf"),
            "{e}"
        );
    }
}
