//! URDF loading: a valid file, and one test per kind of bad input (each names the file, the
//! line and what was expected).

use super::*;
use crate::description::JointKind;
use crate::description::JointType;

/// A valid two-joint arm with a fixed tool frame; each bad-input test breaks one thing.
const GOOD: &str = r#"<?xml version="1.0"?>
<robot name="two" xmlns:forcelab="urn:forcelab:urdf-extensions:1">
  <link name="base"/>
  <link name="upper">
<inertial><origin xyz="0.2 0 0" rpy="0 0 0"/><mass value="2"/>
  <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
  <link name="lower">
<inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="1"/>
  <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute">
<parent link="base"/><child link="upper"/><origin xyz="0 0 0.5" rpy="0 0 0"/>
<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="0" velocity="0"/>
  </joint>
  <joint name="elbow" type="revolute">
<parent link="upper"/><child link="lower"/><origin xyz="0.4 0 0" rpy="0 0 0"/>
<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="0" velocity="0"/>
  </joint>
  <joint name="tool_mount" type="fixed">
<parent link="lower"/><child link="tool"/><origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <forcelab:drive joint="elbow" motor_inertia="1e-4" gear_ratio="50" motor_viscous="1e-3" motor_coulomb_pos="0.1" motor_coulomb_neg="-0.1"/>
</robot>
"#;

fn err_of(text: &str) -> String {
    match load_urdf_str(text, "bad.urdf") {
        Ok(_) => panic!("accepted a bad URDF"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} should mention {p:?}");
    }
}

#[test]
fn good_file_loads_with_drive_and_tree() {
    let d = load_urdf_str(GOOD, "good.urdf").unwrap();
    assert_eq!(d.links.len(), 4);
    assert_eq!(d.links[d.root].name, "base");
    let elbow = d.joint_index("elbow").unwrap();
    assert_eq!(d.drives[elbow].unwrap().gear_ratio, 50.0);
    assert!(d.drives[d.joint_index("shoulder").unwrap()].is_none());
}

#[test]
fn rejects_missing_parent_link() {
    let msg = err_of(&GOOD.replace(r#"<parent link="upper"/>"#, r#"<parent link="uper"/>"#));
    assert_mentions(
        &msg,
        &["bad.urdf:17", "joint 'elbow'", "parent link 'uper' does not exist"],
    );
}

#[test]
fn rejects_revolute_without_limits() {
    let msg = err_of(&GOOD.replace(
        r#"<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="0" velocity="0"/>
  </joint>
  <joint name="elbow""#,
        r#"<axis xyz="0 1 0"/>
  </joint>
  <joint name="elbow""#,
    ));
    assert_mentions(&msg, &["bad.urdf:13", "revolute joint 'shoulder' has no <limit>"]);
}

#[test]
fn rejects_limit_without_bounds_or_inverted() {
    let msg = err_of(&GOOD.replacen(r#"<limit lower="-2" upper="2""#, r#"<limit upper="2""#, 1));
    assert_mentions(&msg, &["joint 'shoulder'", "missing attribute 'lower'"]);
    let msg = err_of(&GOOD.replacen(r#"<limit lower="-2" upper="2""#, r#"<limit lower="2" upper="-2""#, 1));
    assert_mentions(&msg, &["lower 2 must be below upper -2"]);
}

#[test]
fn rejects_moving_link_without_inertial() {
    let text = GOOD.replace(
        r#"<inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="1"/>
  <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#,
        "",
    );
    let msg = err_of(&text);
    assert_mentions(
        &msg,
        &[
            "bad.urdf:8",
            "link 'lower' moves with joint 'elbow' but has no <inertial>",
        ],
    );
}

#[test]
fn rejects_non_positive_mass_on_moving_link() {
    let msg = err_of(&GOOD.replace(r#"<mass value="1"/>"#, r#"<mass value="0"/>"#));
    assert_mentions(&msg, &["link 'lower' moves but its mass is 0 kg"]);
    let msg = err_of(&GOOD.replace(r#"<mass value="1"/>"#, r#"<mass value="-3"/>"#));
    assert_mentions(&msg, &["link 'lower'", "mass -3 kg"]);
}

#[test]
fn rejects_indefinite_inertia() {
    let msg = err_of(&GOOD.replace(r#"ixx="0.005" ixy="0""#, r#"ixx="0.005" ixy="0.05""#));
    assert_mentions(&msg, &["link 'lower'", "not positive semi-definite"]);
}

/// The principal moments of a link's inertia in the loaded description, ascending.
fn moments_of(desc: &RobotDescription, link: &str) -> (glam::DMat3, Vec<f64>) {
    let tensor = desc.links[desc.link_index(link).unwrap()]
        .inertia
        .unwrap()
        .inertia_about_com;
    let mut m = crate::linalg::JointMatrix::zeros(3);
    for r in 0..3 {
        for c in 0..3 {
            m.set(r, c, tensor.col(c)[r]);
        }
    }
    (tensor, m.symmetric_eigenvalues())
}

#[test]
fn an_inertia_breaking_the_triangle_inequality_loads_repaired_with_a_warning_unless_strict_or_exempted() {
    // Principal moments 0.001, 0.001, 0.01 about axes turned 30 degrees about z (ixy set):
    // 0.001 + 0.001 < 0.01.
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let r = glam::DMat3::from_cols(
        glam::DVec3::new(c, s, 0.0),
        glam::DVec3::new(-s, c, 0.0),
        glam::DVec3::Z,
    );
    let given = r * glam::DMat3::from_diagonal(glam::DVec3::new(0.001, 0.01, 0.001)) * r.transpose();
    let broken = GOOD.replace(
        r#"ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01""#,
        &format!(
            r#"ixx="{}" ixy="{}" ixz="0" iyy="{}" iyz="0" izz="{}""#,
            given.x_axis.x, given.y_axis.x, given.y_axis.y, given.z_axis.z
        ),
    );
    let desc = load_urdf_str(&broken, "vendor.urdf").unwrap();
    assert_eq!(desc.warnings.len(), 1, "{:?}", desc.warnings);
    let w = &desc.warnings[0];
    assert_eq!(w.kind, crate::description::WarningKind::InertiaRepaired);
    assert_mentions(&w.message, &["link 'lower'", "triangle inequality", "loaded as"]);
    // The nearest physical moments: each moved by a third of the excess 0.008, about the same
    // axes (the repaired tensor commutes with the given one).
    let (repaired, moments) = moments_of(&desc, "lower");
    let third = 0.008 / 3.0;
    for (got, want) in moments.iter().zip([0.001 + third, 0.001 + third, 0.01 - third]) {
        assert!((got - want).abs() < 1e-15, "{moments:?}");
    }
    assert!((moments[0] + moments[1] - moments[2]).abs() < 1e-15);
    let commutator = repaired * given - given * repaired;
    assert!(
        commutator.to_cols_array().iter().all(|v| v.abs() < 1e-17),
        "{commutator:?}"
    );
    // The model carries the warning with the file's line.
    let model = crate::model::RobotModel::from_description(&desc, &crate::model::ModelOptions::default()).unwrap();
    assert_eq!(model.load_warnings.len(), 1);
    assert!(
        model.load_warnings[0].starts_with(&format!("vendor.urdf:{}: link 'lower'", w.line)),
        "{:?}",
        model.load_warnings
    );
    // Strict: refused, naming the link and how to load it unchanged.
    let strict = desc.strict_inertia().unwrap_err().to_string();
    assert_mentions(
        &strict,
        &["vendor.urdf", "link 'lower'", "--strict-inertia", "inertia_exemption"],
    );
    // Exempted: loaded unchanged, no warning.
    let exempt = broken.replace(
        "</robot>",
        r#"<forcelab:inertia_exemption link="lower" check="triangle_inequality" reason="test data"/></robot>"#,
    );
    let desc = load_urdf_str(&exempt, "ok.urdf").unwrap();
    assert!(desc.warnings.is_empty() && desc.strict_inertia().is_ok());
    let unchanged = moments_of(&desc, "lower").0 - given;
    assert!(
        unchanged.to_cols_array().iter().all(|v| v.abs() < 1e-18),
        "{unchanged:?}"
    );
    // A physical inertia is left exactly as given.
    let good = load_urdf_str(GOOD, "good.urdf").unwrap();
    assert!(good.warnings.is_empty());
    assert_eq!(
        moments_of(&good, "lower").0,
        glam::DMat3::from_diagonal(glam::DVec3::new(0.005, 0.01, 0.01))
    );
}

#[test]
fn a_mimic_on_a_fixed_joint_is_left_out_with_a_warning() {
    let text = GOOD.replace(
        r#"<parent link="lower"/><child link="tool"/><origin xyz="0.3 0 0" rpy="0 0 0"/>"#,
        r#"<parent link="lower"/><child link="tool"/><origin xyz="0.3 0 0" rpy="0 0 0"/><mimic joint="elbow" multiplier="1"/>"#,
    );
    assert_ne!(text, GOOD);
    let desc = load_urdf_str(&text, "gripper.urdf").unwrap();
    assert_eq!(desc.warnings.len(), 1, "{:?}", desc.warnings);
    assert_eq!(desc.warnings[0].kind, crate::description::WarningKind::MimicIgnored);
    assert_mentions(&desc.warnings[0].message, &["joint 'tool_mount'", "left out"]);
    // Not an inertia repair: a strict load takes it.
    assert!(desc.strict_inertia().is_ok());
}

#[test]
fn rejects_cycles_and_several_roots() {
    // base -> upper -> lower -> tool, plus tool -> base closes a loop: no root remains.
    let cyc = GOOD.replace(
        "<forcelab:drive",
        r#"<joint name="loop" type="fixed"><parent link="tool"/><child link="base"/></joint>
  <forcelab:drive"#,
    );
    assert_mentions(&err_of(&cyc), &["no root link", "cycle"]);
    // A loop that leaves the root alone: upper <- lower via a second joint is a double parent.
    let two_parents = GOOD.replace(
        "<forcelab:drive",
        r#"<joint name="again" type="fixed"><parent link="base"/><child link="lower"/></joint>
  <forcelab:drive"#,
    );
    assert_mentions(
        &err_of(&two_parents),
        &["joint 'again'", "already has parent joint 'elbow'"],
    );
    let roots = GOOD.replace(r#"<link name="tool"/>"#, r#"<link name="tool"/><link name="stray"/>"#);
    assert_mentions(&err_of(&roots), &["2 root links", "base", "stray"]);
}

#[test]
fn rejects_floating_and_planar_joints_as_not_fixed_base() {
    for kind in ["floating", "planar"] {
        let msg = err_of(&GOOD.replace(
            r#"name="elbow" type="revolute""#,
            &format!(r#"name="elbow" type="{kind}""#),
        ));
        assert_mentions(
            &msg,
            &[
                "bad.urdf:",
                &format!("joint 'elbow' has type {kind}"),
                "fixed-base arms",
            ],
        );
    }
}

#[test]
fn prismatic_and_continuous_joints_load_with_their_limits() {
    let d = load_urdf_str(
        &GOOD
            .replace(r#"name="elbow" type="revolute""#, r#"name="elbow" type="prismatic""#)
            .replace(
                r#"name="shoulder" type="revolute""#,
                r#"name="shoulder" type="continuous""#,
            ),
        "pc.urdf",
    )
    .unwrap();
    let kind = |name: &str| d.joints[d.joint_index(name).unwrap()].kind;
    assert!(
        matches!(kind("shoulder"), JointKind::Moving { joint_type: JointType::Continuous, lower, upper, .. } if lower.is_infinite() && upper.is_infinite())
    );
    assert!(
        matches!(kind("elbow"), JointKind::Moving { joint_type: JointType::Prismatic, lower, upper, .. } if lower == -2.0 && upper == 2.0)
    );
    let model = crate::RobotModel::from_description(&d, &crate::ModelOptions::default()).unwrap();
    assert!(model.tree[1].prismatic && !model.tree[0].prismatic);
    // A prismatic joint without limits says what unit they are in.
    let elbow_limit = r#"<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="0" velocity="0"/>
  </joint>
  <joint name="tool_mount""#;
    assert!(GOOD.contains(elbow_limit));
    let no_limit = GOOD
        .replace(r#"name="elbow" type="revolute""#, r#"name="elbow" type="prismatic""#)
        .replace(
            elbow_limit,
            "<axis xyz=\"0 1 0\"/>\n  </joint>\n  <joint name=\"tool_mount\"",
        );
    assert_mentions(&err_of(&no_limit), &["prismatic joint 'elbow' has no <limit>", "in m"]);
}

#[test]
fn mimic_joints_couple_to_an_existing_leader() {
    let elbow_limit = r#"<limit lower="-2" upper="2" effort="0" velocity="0"/>
  </joint>
  <joint name="tool_mount""#;
    let mimic = GOOD.replace(
        elbow_limit,
        &elbow_limit.replace(
            "/>\n",
            "/><mimic joint=\"shoulder\" multiplier=\"-0.5\" offset=\"0.1\"/>\n",
        ),
    );
    assert_ne!(mimic, GOOD);
    let d = load_urdf_str(&mimic, "mimic.urdf").unwrap();
    let m = d.joints[d.joint_index("elbow").unwrap()].mimic.clone().unwrap();
    assert_eq!(
        (d.joints[m.leader].name.as_str(), m.multiplier, m.offset),
        ("shoulder", -0.5, 0.1)
    );
    let model = crate::RobotModel::from_description(&d, &crate::ModelOptions::default()).unwrap();
    assert_eq!((model.dof(), model.body_count()), (1, 2));
    assert_eq!(model.joints[0].followers, vec![("elbow".to_string(), -0.5, 0.1)]);
    assert_eq!(
        (model.tree[1].coord, model.tree[1].multiplier, model.tree[1].offset),
        (0, -0.5, 0.1)
    );
    // Locking the leader locks the follower at multiplier * value + offset.
    let opts = crate::ModelOptions {
        locked_joints: vec![("shoulder".into(), 0.4)],
        ..Default::default()
    };
    // Nothing moves then: every body is merged into the base.
    let all_locked = crate::RobotModel::from_description(&d, &opts).unwrap();
    assert_eq!(all_locked.dof(), 0);
    assert!(
        all_locked
            .locked_joints
            .contains(&("elbow".to_string(), -0.5 * 0.4 + 0.1))
    );
    let bad = mimic.replace(r#"<mimic joint="shoulder""#, r#"<mimic joint="wrist""#);
    assert_mentions(
        &err_of(&bad),
        &[
            "bad.urdf:",
            "joint 'elbow' <mimic joint=\"wrist\">",
            "no joint of that name",
        ],
    );
    let locked_follower = crate::ModelOptions {
        locked_joints: vec![("elbow".into(), 0.0)],
        ..Default::default()
    };
    let e = crate::RobotModel::from_description(&d, &locked_follower)
        .unwrap_err()
        .to_string();
    assert!(e.contains("it mimics 'shoulder'"), "{e}");
}

#[test]
fn mesh_visuals_resolve_or_name_every_place_tried() {
    let text = GOOD.replace(
        r#"<link name="tool"/>"#,
        r#"<link name="tool"><visual><geometry><mesh filename="package://tool_pkg/meshes/tool.stl" scale="0.001 0.001 0.001"/></geometry></visual></link>"#,
    );
    let dir = std::env::temp_dir().join(format!("forcelab-urdf-mesh-{}", std::process::id()));
    let opts = ResolveOptions {
        base_dir: Some(dir.join("robot/urdf")),
        ..ResolveOptions::default()
    };
    std::fs::create_dir_all(dir.join("robot/urdf")).unwrap();
    let e = load_urdf_str_with(&text, "arm.urdf", &opts).unwrap_err().to_string();
    assert_mentions(
        &e,
        &[
            "arm.urdf:12:",
            "link 'tool'",
            "mesh 'package://tool_pkg/meshes/tool.stl' not found",
            "tried:",
            "tool_pkg/meshes/tool.stl",
            "--package-path",
        ],
    );
    std::fs::create_dir_all(dir.join("tool_pkg/meshes")).unwrap();
    std::fs::write(dir.join("tool_pkg/meshes/tool.stl"), "solid t\nendsolid t\n").unwrap();
    // Found but empty: the error names the line, the URI and the file.
    let e = load_urdf_str_with(&text, "arm.urdf", &opts).unwrap_err().to_string();
    assert_mentions(
        &e,
        &[
            "arm.urdf:12:",
            "mesh 'package://tool_pkg/meshes/tool.stl'",
            "tool.stl: the file holds no triangles",
        ],
    );
    std::fs::write(
        dir.join("tool_pkg/meshes/tool.stl"),
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n",
    )
    .unwrap();
    let d = load_urdf_str_with(&text, "arm.urdf", &opts).unwrap();
    let tool = &d.links[d.link_index("tool").unwrap()];
    match &tool.visuals[0].shape {
        Shape::Mesh { path, scale, uri, mesh } => {
            assert_eq!(mesh.triangle_count(), 1);
            assert!(path.ends_with("tool_pkg/meshes/tool.stl"));
            assert_eq!(*scale, [0.001; 3]);
            assert!(uri.starts_with("package://"));
        }
        other => panic!("{other:?}"),
    }
    assert!(!tool.visuals[0].rgba_from_urdf);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn branching_moving_chains_build_a_tree() {
    let branched = GOOD.replace(
        "<forcelab:drive",
        r#"<link name="side"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="side_joint" type="revolute"><parent link="upper"/><child link="side"/><limit lower="-1" upper="1" effort="0" velocity="0"/></joint>
  <forcelab:drive"#,
    );
    let desc = load_urdf_str(&branched, "branch.urdf").unwrap();
    let model = crate::RobotModel::from_description(&desc, &crate::ModelOptions::default()).unwrap();
    // Depth-first in document order: elbow's branch first, then the side branch.
    let names: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["shoulder", "elbow", "side_joint"]);
    assert_eq!(model.tree[1].parent, Some(0));
    assert_eq!(model.tree[2].parent, Some(0));
    assert!(!model.is_serial_chain());
    // Locking one branch makes it serial again.
    let opts = crate::ModelOptions {
        locked_joints: vec![("side_joint".into(), 0.0)],
        ..Default::default()
    };
    let serial = crate::RobotModel::from_description(&desc, &opts).unwrap();
    assert_eq!(serial.dof(), 2);
    assert!(serial.is_serial_chain());
}

#[test]
fn rejects_malformed_xml_and_bad_extensions() {
    let msg = err_of(&GOOD.replace("</robot>", ""));
    assert_mentions(&msg, &["bad.urdf", "not well-formed XML"]);
    let msg = err_of(&GOOD.replace(r#"gear_ratio="50""#, r#"gear_ratio="fifty""#));
    assert_mentions(
        &msg,
        &["forcelab:drive for joint 'elbow'", "gear_ratio", "not a finite number"],
    );
    let msg = err_of(&GOOD.replace(r#"joint="elbow" motor"#, r#"joint="knee" motor"#));
    assert_mentions(&msg, &["forcelab:drive names joint 'knee'"]);
    let msg = err_of(&GOOD.replace("<forcelab:drive", "<forcelab:motor"));
    assert_mentions(&msg, &["unknown ForceLab extension element <forcelab:motor>"]);
}

/// What vendor files do that other tools load: an upper-case mesh extension (`.STL`), link
/// names with `/`, and the `forcelab:` prefix used without its namespace declared.
#[test]
fn descriptions_as_vendors_write_them_load() {
    let dir = std::env::temp_dir().join(format!("forcelab-urdf-vendor-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("TOOL.STL"),
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n",
    )
    .unwrap();
    let text = GOOD
        .replace(
            r#"<link name="tool"/>"#,
            r#"<link name="gripper/tool"><visual><geometry><mesh filename="TOOL.STL" scale="0.001 0.001 0.001"/></geometry></visual></link>"#,
        )
        .replace(r#"<child link="tool"/>"#, r#"<child link="gripper/tool"/>"#)
        .replace(r#"<link name="lower">"#, r#"<link name="arm/lower">"#)
        .replace(r#"<child link="lower"/>"#, r#"<child link="arm/lower"/>"#)
        .replace(r#"<parent link="lower"/>"#, r#"<parent link="arm/lower"/>"#)
        .replace(r#" xmlns:forcelab="urn:forcelab:urdf-extensions:1""#, "");
    assert!(!text.contains("xmlns:forcelab"));
    let opts = ResolveOptions {
        base_dir: Some(dir.clone()),
        ..ResolveOptions::default()
    };
    let d = load_urdf_str_with(&text, "vendor.urdf", &opts).unwrap();
    let tool = &d.links[d.link_index("gripper/tool").unwrap()];
    match &tool.visuals[0].shape {
        Shape::Mesh { mesh, scale, .. } => assert_eq!((mesh.triangle_count(), *scale), (1, [0.001; 3])),
        other => panic!("{other:?}"),
    }
    assert!(d.link_index("arm/lower").is_some());
    // The undeclared prefix is read as ForceLab's, and said so.
    assert!(d.drives.iter().any(Option::is_some), "the drive was read");
    assert!(
        d.warnings
            .iter()
            .any(|w| w.message.contains("forcelab:") && w.message.contains("not declared")),
        "{:?}",
        d.warnings
    );
    let model = crate::model::RobotModel::from_description(&d, &crate::model::ModelOptions::default()).unwrap();
    assert_eq!(model.dof(), 2);
}
