//! Xacro descriptions (`.urdf.xacro`) through the `xacro` program (the PyPI package, no ROS;
//! `scripts/fetch-xacro.sh` installs it and `scripts/test-all.sh` sets FORCELAB_XACRO): a
//! macro arm with an argument and a `$(find PKG)` include, the messages when the program or a
//! package is missing, and `scenario new` from a xacro that includes the UR5e's URDF giving the
//! same scenario and run as the URDF itself.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

use forcelab_tests::{forcelab_bin, repo_root, scratch_dir};

/// `forcelab ARGS` in `dir` with FORCELAB_XACRO set to `xacro`: (success, stdout, stderr).
fn forcelab_in(dir: &Path, xacro: &Path, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(forcelab_bin())
        .current_dir(dir)
        .env("FORCELAB_XACRO", xacro)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const MACRO_ARM: &str = r#"<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="demo">
  <xacro:arg name="prefix" default=""/>
  <xacro:property name="prefix" value="$(arg prefix)"/>
  <xacro:property name="L" value="0.3"/>
  <xacro:include filename="$(find demo_arm)/urdf/inertial.xacro"/>
  <xacro:macro name="seg" params="name parent z axis">
    <joint name="${prefix}${name}_joint" type="revolute">
      <parent link="${prefix}${parent}"/><child link="${prefix}${name}"/>
      <origin xyz="0 0 ${z}" rpy="0 0 0"/><axis xyz="${axis}"/>
      <limit lower="-3" upper="3" effort="100" velocity="2"/>
    </joint>
    <link name="${prefix}${name}"><xacro:seg_inertial l="${L}"/></link>
  </xacro:macro>
  <link name="${prefix}base"/>
  <xacro:seg name="a" parent="base" z="0.1" axis="0 0 1"/>
  <xacro:seg name="b" parent="a" z="${L}" axis="0 1 0"/>
  <xacro:seg name="c" parent="b" z="${L}" axis="0 1 0"/>
</robot>
"#;

const INERTIAL: &str = r#"<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="seg_inertial" params="l">
    <inertial><mass value="2"/><origin xyz="0 0 ${l/2}"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
  </xacro:macro>
</robot>
"#;

#[test]
fn xacro_descriptions_load_with_their_arguments_and_packages() {
    let Some(xacro) = crate::real_arms::fetched("FORCELAB_XACRO", "fetch-xacro.sh") else {
        return;
    };
    let dir = scratch_dir("xacro");
    std::fs::create_dir_all(dir.join("demo_arm/urdf")).unwrap();
    std::fs::write(dir.join("demo_arm/urdf/demo.urdf.xacro"), MACRO_ARM).unwrap();
    std::fs::write(dir.join("demo_arm/urdf/inertial.xacro"), INERTIAL).unwrap();
    let file = "demo_arm/urdf/demo.urdf.xacro";
    let (ok, stdout, stderr) = forcelab_in(
        &dir,
        &xacro,
        &[
            "model",
            "inspect",
            file,
            "--package-path",
            "demo_arm=demo_arm",
            "--xacro-arg",
            "prefix:=left_",
            "--json",
        ],
    );
    assert!(ok, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let joints: Vec<&str> = json["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["name"].as_str().unwrap())
        .collect();
    assert_eq!(joints, ["left_a_joint", "left_b_joint", "left_c_joint"], "{stdout}");
    // Without the package's folder, xacro's `$(find demo_arm)` fails, and the message says how
    // to give it.
    let (ok, _, stderr) = forcelab_in(&dir, &xacro, &["model", "inspect", file]);
    assert!(!ok);
    assert!(
        stderr.contains("demo.urdf.xacro: xacro could not expand it")
            && stderr.contains("package 'demo_arm' not found: give its folder with --package-path demo_arm=DIR"),
        "{stderr}"
    );
    // Without the program: how to get it, and how to expand by hand.
    let (ok, _, stderr) = forcelab_in(&dir, Path::new("/no/such/xacro"), &["model", "inspect", file]);
    assert!(!ok);
    assert!(
        stderr.contains("is a xacro file, and no xacro program was found") && stderr.contains("pip install xacro"),
        "{stderr}"
    );
    // A xacro argument for a plain URDF, or one not in NAME:=VALUE form, is refused by name.
    let urdf = repo_root().join("assets/ur5e.urdf");
    let urdf = urdf.to_str().unwrap();
    let (ok, _, stderr) = forcelab_in(&dir, &xacro, &["model", "inspect", urdf, "--xacro-arg", "a:=1"]);
    assert!(
        !ok && stderr.contains("xacro argument 'a' given, but the file is not a .xacro file"),
        "{stderr}"
    );
    let (ok, _, stderr) = forcelab_in(&dir, &xacro, &["model", "inspect", file, "--xacro-arg", "prefix=x"]);
    assert!(
        !ok && stderr.contains("--xacro-arg \"prefix=x\": expected NAME:=VALUE"),
        "{stderr}"
    );
}

/// `scenario new` from a xacro that includes the UR5e's URDF (through `$(find ur_pkg)`, with an
/// argument) writes `robot.xacro_args`, and the scenario runs exactly as the one generated from
/// the URDF itself: the same metrics, so the expansion changed nothing.
#[test]
fn scenario_new_from_a_xacro_equals_the_urdfs() {
    let Some(xacro) = crate::real_arms::fetched("FORCELAB_XACRO", "fetch-xacro.sh") else {
        return;
    };
    let dir = scratch_dir("xacro-scenario");
    std::fs::create_dir_all(dir.join("ur_pkg/urdf")).unwrap();
    std::fs::create_dir_all(dir.join("out")).unwrap();
    std::fs::copy(repo_root().join("assets/ur5e.urdf"), dir.join("ur_pkg/urdf/ur5e.urdf")).unwrap();
    std::fs::write(
        dir.join("ur_pkg/urdf/ur5e.urdf.xacro"),
        r#"<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="ur5e">
  <xacro:arg name="with_tool" default="true"/>
  <xacro:include filename="$(find ur_pkg)/urdf/ur5e.urdf"/>
</robot>
"#,
    )
    .unwrap();
    let generate = |urdf: &str, out: &str, extra: &[&str]| {
        let args = [
            &["scenario", "new", "--urdf", urdf, "--task", "crack", "--out", out][..],
            extra,
        ]
        .concat();
        let (ok, stdout, stderr) = forcelab_in(&dir, &xacro, &args);
        assert!(ok, "{stdout}{stderr}");
    };
    generate(
        "ur_pkg/urdf/ur5e.urdf.xacro",
        "out/x.toml",
        &["--package-path", "ur_pkg=ur_pkg", "--xacro-arg", "with_tool:=true"],
    );
    generate("ur_pkg/urdf/ur5e.urdf", "out/u.toml", &[]);
    let text = std::fs::read_to_string(dir.join("out/x.toml")).unwrap();
    assert!(
        text.contains("urdf = \"../ur_pkg/urdf/ur5e.urdf.xacro\"")
            && text.contains("package_paths = { \"ur_pkg\" = \"../ur_pkg\" }")
            && text.contains("xacro_args = { \"with_tool\" = \"true\" }"),
        "{text}"
    );
    let metrics = |file: &str| {
        let (ok, stdout, stderr) = forcelab_in(&dir, &xacro, &["run", file, "--json"]);
        assert!(ok, "{stderr}");
        let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        json["metrics"].clone()
    };
    assert_eq!(metrics("out/x.toml"), metrics("out/u.toml"));
}
