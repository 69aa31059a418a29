//! Loads a URDF into a validated [`RobotDescription`].
//!
//! urdf-rs parses the document; roxmltree reads it a second time for what urdf-rs cannot say:
//! line numbers, whether an element was present at all (urdf-rs silently fills in a missing
//! `<limit>` or `<inertial>` with zeros), and ForceLab's extension elements in the
//! `urn:forcelab:urdf-extensions:1` namespace:
//!
//! ```xml
//! <forcelab:drive joint="joint1" motor_inertia="200e-6" gear_ratio="-62.6111"
//!     motor_viscous="1.48e-3" motor_coulomb_pos="0.395" motor_coulomb_neg="-0.435"/>
//! <forcelab:inertia_exemption link="link3" check="triangle_inequality" reason="..."/>
//! ```
//!
//! Every rejection names the file, the line, the link or joint, and what was expected.

use std::collections::HashMap;
use std::path::Path;

use glam::{DMat3, DVec3};

use crate::description::{Drive, JointDesc, LinkDesc, RobotDescription, Shape, Visual};
use crate::error::ModelError;
use crate::spatial::{Iso, RigidInertia};

/// The XML namespace of ForceLab's URDF extension elements.
pub const EXTENSION_NAMESPACE: &str = "urn:forcelab:urdf-extensions:1";

mod extensions;
mod inertia;
mod joints;
mod namespaces;
mod resolve;
mod xacro;

use extensions::read_extensions;
use inertia::check_inertials;
use joints::{read_joint_kind, resolve_mimics};
use namespaces::declare_undeclared_prefixes;

pub use resolve::ResolveOptions;
pub use xacro::{expand_xacro, is_xacro, parse_xacro_arg};

/// Reads and validates a URDF file; mesh URIs resolve from its folder and the ROS variables.
pub fn load_urdf_file(path: &Path) -> Result<RobotDescription, ModelError> {
    load_urdf_file_with(path, Vec::new())
}

/// [`load_urdf_file`] with the user's `NAME=DIR` package folders tried first.
pub fn load_urdf_file_with(
    path: &Path,
    package_paths: Vec<(String, std::path::PathBuf)>,
) -> Result<RobotDescription, ModelError> {
    load_description_file(path, package_paths, &[])
}

/// [`load_urdf_file_with`] for a URDF or a xacro file (`.xacro`: expanded first by the `xacro`
/// program with `xacro_args`, `NAME:=VALUE`; [`expand_xacro`]). Messages about the expanded
/// text name the file "FILE (expanded by xacro)" with the expanded text's line numbers.
pub fn load_description_file(
    path: &Path,
    package_paths: Vec<(String, std::path::PathBuf)>,
    xacro_args: &[(String, String)],
) -> Result<RobotDescription, ModelError> {
    let (text, source_name) = if is_xacro(path) {
        (
            expand_xacro(path, xacro_args, &package_paths)?,
            format!("{} (expanded by xacro)", path.display()),
        )
    } else {
        if let Some((name, _)) = xacro_args.first() {
            return Err(ModelError::Request(format!(
                "{}: xacro argument '{name}' given, but the file is not a .xacro file",
                path.display()
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        (text, path.display().to_string())
    };
    load_urdf_str_with(&text, &source_name, &ResolveOptions::for_file(path, package_paths))
}
/// The largest offset an `<origin>` may have, m (no arm is a kilometre long: a larger one is a
/// unit error or garbage).
pub const MAX_OFFSET_M: f64 = 1e3;
/// The largest angle an `<origin>`'s rpy may have, rad.
pub const MAX_ANGLE_RAD: f64 = 1e3;
/// The heaviest link, kg.
pub const MAX_MASS_KG: f64 = 1e6;
/// The largest inertia tensor entry, kg m^2.
pub const MAX_INERTIA_KG_M2: f64 = 1e6;

struct Ctx<'a> {
    source_name: &'a str,
    text: &'a str,
    doc: &'a roxmltree::Document<'a>,
    resolve: &'a ResolveOptions,
}

impl Ctx<'_> {
    fn line(&self, node: roxmltree::Node<'_, '_>) -> u32 {
        self.doc.text_pos_at(node.range().start).row
    }

    /// A pose from an `<origin>`, refused when a number in it is not finite or absurdly large.
    fn origin(&self, line: u32, what: &str, o: &urdf_rs::Pose) -> Result<Iso, ModelError> {
        let (xyz, rpy) = (*o.xyz, *o.rpy);
        if xyz.iter().chain(rpy.iter()).any(|v| !v.is_finite()) {
            return Err(self.invalid(
                line,
                format!("{what}: origin xyz {xyz:?} rpy {rpy:?} has a non-finite number"),
            ));
        }
        if xyz.iter().any(|v| v.abs() > MAX_OFFSET_M) || rpy.iter().any(|v| v.abs() > MAX_ANGLE_RAD) {
            return Err(self.invalid(
                line,
                format!(
                    "{what}: origin xyz {xyz:?} rpy {rpy:?}: expected offsets within {MAX_OFFSET_M} m and angles within {MAX_ANGLE_RAD} rad (is a unit wrong?)"
                ),
            ));
        }
        Ok(Iso::from_xyz_rpy(xyz, rpy))
    }

    fn invalid(&self, line: u32, what: impl Into<String>) -> ModelError {
        ModelError::Invalid {
            source_name: self.source_name.to_string(),
            line,
            what: what.into(),
        }
    }

    fn attr_f64(&self, node: roxmltree::Node<'_, '_>, name: &str, what: &str) -> Result<f64, ModelError> {
        let Some(raw) = node.attribute(name) else {
            return Err(self.invalid(self.line(node), format!("{what}: missing attribute '{name}'")));
        };
        match raw.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.invalid(
                self.line(node),
                format!("{what}: attribute '{name}' = '{raw}' is not a finite number"),
            )),
        }
    }
}

/// Validates a URDF held in memory; `source_name` names it in messages. Relative mesh paths
/// resolve from the current folder.
pub fn load_urdf_str(text: &str, source_name: &str) -> Result<RobotDescription, ModelError> {
    let resolve = ResolveOptions {
        ros_package_path: std::env::var("ROS_PACKAGE_PATH").ok(),
        ament_prefix_path: std::env::var("AMENT_PREFIX_PATH").ok(),
        ..ResolveOptions::default()
    };
    load_urdf_str_with(text, source_name, &resolve)
}

/// Validates a URDF held in memory, resolving mesh URIs with `resolve`.
pub fn load_urdf_str_with(
    text: &str,
    source_name: &str,
    resolve: &ResolveOptions,
) -> Result<RobotDescription, ModelError> {
    // Parsed once; only a file with an undeclared prefix is parsed again, declared.
    let declared: String;
    let mut warnings = Vec::new();
    let (text, doc) = match roxmltree::Document::parse(text) {
        Err(roxmltree::Error::UnknownNamespace(..)) => {
            (declared, warnings) = declare_undeclared_prefixes(text);
            (declared.as_str(), roxmltree::Document::parse(&declared))
        }
        parsed => (text, parsed),
    };
    let doc = doc.map_err(|e| ModelError::Xml {
        source_name: source_name.to_string(),
        message: e.to_string(),
    })?;
    let ctx = Ctx {
        source_name,
        text,
        doc: &doc,
        resolve,
    };
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(ctx.invalid(
            ctx.line(root),
            format!("the root element is <{}>, expected <robot>", root.tag_name().name()),
        ));
    }
    let robot = urdf_rs::read_from_string(ctx.text).map_err(|e| ModelError::Urdf {
        source_name: source_name.to_string(),
        message: e.to_string(),
    })?;

    let (link_nodes, joint_nodes) = element_nodes(&ctx, root)?;
    let (mut links, link_index) = read_links(&ctx, &robot, &link_nodes)?;
    let (mut joints, parent_of) = read_joints(&ctx, &robot, &joint_nodes, &link_index, links.len())?;
    resolve_mimics(&ctx, &robot, &mut joints, &mut warnings)?;

    let root_link = find_root(&ctx, root, &links, &joints, &parent_of)?;

    let (drives, triangle_exemptions) = read_extensions(&ctx, root, &joints, &link_index)?;

    check_inertials(
        &ctx,
        &mut links,
        &joints,
        &parent_of,
        &triangle_exemptions,
        &mut warnings,
    )?;

    Ok(RobotDescription {
        name: robot.name.clone(),
        source_name: source_name.to_string(),
        links,
        joints,
        root: root_link,
        drives,
        triangle_exemptions,
        warnings,
    })
}

/// Elements by their `name` attribute.
type Nodes<'a, 'input> = HashMap<&'a str, roxmltree::Node<'a, 'input>>;

/// The `<link>` and `<joint>` elements by name (their positions for messages); a nameless or
/// twice-defined one is refused with its line.
fn element_nodes<'a, 'input>(
    ctx: &Ctx<'_>,
    root: roxmltree::Node<'a, 'input>,
) -> Result<(Nodes<'a, 'input>, Nodes<'a, 'input>), ModelError> {
    let mut link_nodes: HashMap<&str, roxmltree::Node<'_, '_>> = HashMap::new();
    let mut joint_nodes: HashMap<&str, roxmltree::Node<'_, '_>> = HashMap::new();
    for child in root
        .children()
        .filter(|n| n.is_element() && n.tag_name().namespace().is_none())
    {
        let name = child.attribute("name").unwrap_or("");
        let map = match child.tag_name().name() {
            "link" => &mut link_nodes,
            "joint" => &mut joint_nodes,
            _ => continue,
        };
        if name.is_empty() {
            return Err(ctx.invalid(ctx.line(child), format!("<{}> without a name", child.tag_name().name())));
        }
        if map.insert(name, child).is_some() {
            return Err(ctx.invalid(
                ctx.line(child),
                format!("{} '{name}' is defined twice", child.tag_name().name()),
            ));
        }
    }

    Ok((link_nodes, joint_nodes))
}

/// Every link (its inertia and visuals), and each link's index by name.
fn read_links<'r>(
    ctx: &Ctx<'_>,
    robot: &'r urdf_rs::Robot,
    link_nodes: &HashMap<&str, roxmltree::Node<'_, '_>>,
) -> Result<(Vec<LinkDesc>, HashMap<&'r str, usize>), ModelError> {
    let materials: HashMap<&str, [f32; 4]> = robot
        .materials
        .iter()
        .filter_map(|m| m.color.as_ref().map(|c| (m.name.as_str(), rgba_f32(&c.rgba))))
        .collect();

    let mut links = Vec::with_capacity(robot.links.len());
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for link in &robot.links {
        let Some(&node) = link_nodes.get(link.name.as_str()) else {
            return Err(ctx.invalid(0, format!("link '{}' not found in the document", link.name)));
        };
        let line = ctx.line(node);
        let inertia = read_inertial(ctx, link, node, line)?;
        let visual_lines: Vec<u32> = node
            .children()
            .filter(|c| c.has_tag_name("visual"))
            .map(|c| ctx.line(c))
            .collect();
        let visuals = link
            .visual
            .iter()
            .enumerate()
            .map(|(k, v)| {
                read_visual(
                    ctx,
                    link,
                    k,
                    v,
                    &materials,
                    visual_lines.get(k).copied().unwrap_or(line),
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        link_index.insert(link.name.as_str(), links.len());
        links.push(LinkDesc {
            name: link.name.clone(),
            inertia,
            visuals,
            line,
        });
    }

    Ok((links, link_index))
}

/// Every joint, its parent and child checked (one parent per link), and each link's parent
/// joint.
fn read_joints(
    ctx: &Ctx<'_>,
    robot: &urdf_rs::Robot,
    joint_nodes: &HashMap<&str, roxmltree::Node<'_, '_>>,
    link_index: &HashMap<&str, usize>,
    link_count: usize,
) -> Result<(Vec<JointDesc>, Vec<Option<usize>>), ModelError> {
    let mut joints = Vec::with_capacity(robot.joints.len());
    let mut parent_of: Vec<Option<usize>> = vec![None; link_count];
    for joint in &robot.joints {
        let Some(&node) = joint_nodes.get(joint.name.as_str()) else {
            return Err(ctx.invalid(0, format!("joint '{}' not found in the document", joint.name)));
        };
        let line = ctx.line(node);
        let find = |role: &str, name: &str| -> Result<usize, ModelError> {
            link_index.get(name).copied().ok_or_else(|| {
                ctx.invalid(
                    line,
                    format!("joint '{}': {role} link '{name}' does not exist", joint.name),
                )
            })
        };
        let parent = find("parent", &joint.parent.link)?;
        let child = find("child", &joint.child.link)?;
        if parent == child {
            return Err(ctx.invalid(
                line,
                format!(
                    "joint '{}': parent and child are the same link '{}'",
                    joint.name, joint.parent.link
                ),
            ));
        }
        if let Some(other) = parent_of[child] {
            return Err(ctx.invalid(
                line,
                format!(
                    "joint '{}': link '{}' already has parent joint '{}'; a link may have only one parent",
                    joint.name, joint.child.link, robot.joints[other].name
                ),
            ));
        }
        parent_of[child] = Some(joints.len());
        let kind = read_joint_kind(ctx, joint, node, line)?;
        joints.push(JointDesc {
            name: joint.name.clone(),
            kind,
            parent,
            child,
            parent_from_joint: ctx.origin(line, &format!("joint '{}'", joint.name), &joint.origin)?,
            mimic: None,
            line,
        });
    }
    Ok((joints, parent_of))
}

/// A link's `<inertial>` as a rigid inertia in the link frame (None: the link has none).
fn read_inertial(
    ctx: &Ctx<'_>,
    link: &urdf_rs::Link,
    node: roxmltree::Node<'_, '_>,
    line: u32,
) -> Result<Option<RigidInertia>, ModelError> {
    if !node.children().any(|c| c.has_tag_name("inertial")) {
        return Ok(None);
    }
    let i = &link.inertial;
    let m = i.mass.value;
    let tensor = DMat3::from_cols(
        DVec3::new(i.inertia.ixx, i.inertia.ixy, i.inertia.ixz),
        DVec3::new(i.inertia.ixy, i.inertia.iyy, i.inertia.iyz),
        DVec3::new(i.inertia.ixz, i.inertia.iyz, i.inertia.izz),
    );
    if !m.is_finite() || !(0.0..=MAX_MASS_KG).contains(&m) {
        return Err(ctx.invalid(
            line,
            format!(
                "link '{}': mass {m} kg, expected a finite value from 0 to {MAX_MASS_KG} kg",
                link.name
            ),
        ));
    }
    if tensor
        .to_cols_array()
        .iter()
        .any(|v| !v.is_finite() || v.abs() > MAX_INERTIA_KG_M2)
    {
        return Err(ctx.invalid(
            line,
            format!(
                "link '{}': inertia has an entry that is not finite or exceeds {MAX_INERTIA_KG_M2} kg m^2",
                link.name
            ),
        ));
    }
    let origin = ctx.origin(line, &format!("link '{}', inertial", link.name), &i.origin)?;
    // The URDF inertia is about the COM in the inertial frame; express it in the link frame.
    Ok(Some(
        RigidInertia {
            mass_kg: m,
            com: DVec3::ZERO,
            inertia_about_com: tensor,
        }
        .transformed(&origin),
    ))
}

/// Visual `k` of a link: a box, cylinder or sphere with positive dimensions, or a mesh file
/// whose URI resolves (see [`resolve`]), and its colour (the visual's own material, else the
/// robot's material of that name, else grey; a mesh keeps its own colours unless the URDF
/// gives one).
fn read_visual(
    ctx: &Ctx<'_>,
    link: &urdf_rs::Link,
    k: usize,
    v: &urdf_rs::Visual,
    materials: &HashMap<&str, [f32; 4]>,
    line: u32,
) -> Result<Visual, ModelError> {
    let name = v.name.clone().unwrap_or_else(|| format!("{}/visual_{k}", link.name));
    let shape = match &v.geometry {
        urdf_rs::Geometry::Box { size } => Shape::Box { size_m: **size },
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
            radius_m: *radius,
            length_m: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius_m: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let what = format!("link '{}', visual '{name}'", link.name);
            read_mesh(ctx, &what, filename, scale.map_or([1.0; 3], |s| *s), line)?
        }
        other => {
            return Err(ctx.invalid(
                line,
                format!(
                    "link '{}', visual '{name}': geometry {} is not supported; use box, cylinder, sphere or mesh",
                    link.name,
                    geometry_kind(other)
                ),
            ));
        }
    };
    let dims_ok = match &shape {
        Shape::Box { size_m } => size_m.iter().all(|s| s.is_finite() && *s > 0.0),
        Shape::Cylinder { radius_m, length_m } => *radius_m > 0.0 && *length_m > 0.0,
        Shape::Sphere { radius_m } => *radius_m > 0.0,
        Shape::Mesh { scale, .. } => scale.iter().all(|s| s.is_finite() && *s != 0.0),
    };
    if !dims_ok {
        return Err(ctx.invalid(
            line,
            format!(
                "link '{}', visual '{name}': dimensions must be positive (a mesh's scale finite and non-zero)",
                link.name
            ),
        ));
    }
    let urdf_rgba = v.material.as_ref().and_then(|m| {
        m.color
            .as_ref()
            .map(|c| rgba_f32(&c.rgba))
            .or_else(|| materials.get(m.name.as_str()).copied())
    });
    let link_from_visual = ctx.origin(line, &format!("link '{}', visual '{name}'", link.name), &v.origin)?;
    if let Some(c) = urdf_rgba
        && c.iter().any(|x| !x.is_finite())
    {
        return Err(ctx.invalid(
            line,
            format!(
                "link '{}', visual '{name}': colour {c:?} has a non-finite number",
                link.name
            ),
        ));
    }
    Ok(Visual {
        name,
        link_from_visual,
        shape,
        rgba: urdf_rgba.unwrap_or([0.6, 0.6, 0.6, 1.0]),
        rgba_from_urdf: urdf_rgba.is_some(),
    })
}

/// A mesh visual's shape: the file found through the package paths and loaded (`what` names
/// the link and visual in errors).
fn read_mesh(ctx: &Ctx<'_>, what: &str, filename: &str, scale: [f64; 3], line: u32) -> Result<Shape, ModelError> {
    let path = ctx.resolve.resolve(filename).map_err(|tried| {
        let list: Vec<String> = tried.iter().map(|p| format!("  {}", p.display())).collect();
        ctx.invalid(
            line,
            format!(
                "{what}: mesh '{filename}' not found; tried:\n{}\n(give the package's folder with --package-path NAME=DIR, or set ROS_PACKAGE_PATH / AMENT_PREFIX_PATH)",
                if list.is_empty() { "  (nothing: the URI names no package)".to_string() } else { list.join("\n") }
            ),
        )
    })?;
    let mesh = crate::mesh_file::load_mesh_file(&path)
        .map_err(|e| ctx.invalid(line, format!("{what}: mesh '{filename}': {e}")))?;
    Ok(Shape::Mesh {
        uri: filename.to_string(),
        path,
        scale,
        mesh,
    })
}

/// The tree's shape: exactly one root link, and every link reachable from it (else the joints
/// form a cycle). Returns the root.
fn find_root(
    ctx: &Ctx<'_>,
    root: roxmltree::Node<'_, '_>,
    links: &[LinkDesc],
    joints: &[JointDesc],
    parent_of: &[Option<usize>],
) -> Result<usize, ModelError> {
    let roots: Vec<usize> = (0..links.len()).filter(|&l| parent_of[l].is_none()).collect();
    let root_link = match roots.as_slice() {
        [one] => *one,
        [] => {
            return Err(ctx.invalid(
                ctx.line(root),
                "no root link: every link has a parent joint, so the joints form a cycle",
            ));
        }
        many => {
            let names: Vec<&str> = many.iter().map(|&l| links[l].name.as_str()).collect();
            return Err(ctx.invalid(
                links[many[1]].line,
                format!(
                    "{} root links ({}); a robot needs exactly one link without a parent joint",
                    names.len(),
                    names.join(", ")
                ),
            ));
        }
    };
    let mut reached = vec![false; links.len()];
    let mut stack = vec![root_link];
    while let Some(l) = stack.pop() {
        reached[l] = true;
        stack.extend(joints.iter().filter(|j| j.parent == l).map(|j| j.child));
    }
    if let Some(l) = reached.iter().position(|r| !r) {
        return Err(ctx.invalid(
            links[l].line,
            format!(
                "link '{}' is on a cycle of joints and cannot be reached from the root '{}'",
                links[l].name, links[root_link].name
            ),
        ));
    }
    Ok(root_link)
}

/// Drive data per joint, and (link, reason) per triangle-inequality exemption.
type Extensions = (Vec<Option<Drive>>, Vec<(String, String)>);

fn rgba_f32(v: &urdf_rs::Vec4) -> [f32; 4] {
    // Colours are display data; f32 is what every renderer takes.
    v.map(|c| c as f32)
}

fn geometry_kind(g: &urdf_rs::Geometry) -> &'static str {
    match g {
        urdf_rs::Geometry::Box { .. } => "box",
        urdf_rs::Geometry::Cylinder { .. } => "cylinder",
        urdf_rs::Geometry::Capsule { .. } => "capsule",
        urdf_rs::Geometry::Sphere { .. } => "sphere",
        urdf_rs::Geometry::Mesh { .. } => "mesh",
    }
}

#[cfg(test)]
mod tests;
