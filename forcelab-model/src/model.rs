//! The constant robot model the dynamics algorithms read: a kinematic tree of moving joints
//! (revolute, continuous, prismatic), one rigid body per moving joint, fixed links merged into
//! their moving parent, and locked joints turned into fixed ones (the paper's three-link arm is
//! the PUMA with its wrist locked).
//!
//! Frames: each body's frame is its moving joint's frame (URDF convention: the link frame
//! moves with the joint; the axis passes through the frame origin). Bodies are numbered in
//! depth-first order from the root, so a body's parent ([`TreeJoint::parent`], Featherstone's
//! parent array) always has a smaller index; `None` is the fixed base, whose frame is the
//! world frame.
//!
//! Coordinates: `q` has one entry per [`Joint`] (the independent moving joints, in body order).
//! A URDF `<mimic>` joint gets a body but no coordinate of its own: its value is
//! `multiplier * q[leader] + offset`, and the algorithms apply the coupling (`q_body = G q + o`,
//! `M = G^T M_body G`, `tau = G^T tau_body`), so a gripper's two fingers move as one.

use std::collections::BTreeMap;

use glam::DVec3;

use crate::description::{Drive, JointKind, JointType, LinkDesc, RobotDescription, Visual};
use crate::error::ModelError;
use crate::linalg::{JointArray, MAX_DOF};
use crate::spatial::{Iso, RigidInertia, rotation_about_axis};

/// Standard gravity, m/s^2 (the toolbox reference values use 9.81).
pub const STANDARD_GRAVITY_M_PER_S2: f64 = 9.81;

/// How to build a [`RobotModel`] from a description.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelOptions {
    /// Joints held rigidly at the given value (rad or m); their child bodies merge into the
    /// parent. Joints that mimic a locked joint are locked with it.
    pub locked_joints: Vec<(String, f64)>,
    /// Add each drive's link-side rotor inertia G^2 Jm to the joint (the toolbox does).
    pub rotor_inertia: bool,
    /// Gravity in the world frame, m/s^2.
    pub gravity_world: DVec3,
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self {
            locked_joints: Vec::new(),
            rotor_inertia: true,
            gravity_world: DVec3::new(0.0, 0.0, -STANDARD_GRAVITY_M_PER_S2),
        }
    }
}

/// An independent coordinate: a moving joint that no other joint drives.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub joint_type: JointType,
    /// Lower limit, rad or m (`-inf` for a continuous joint).
    pub lower: f64,
    /// Upper limit, rad or m (`inf` for a continuous joint).
    pub upper: f64,
    /// Drive data from the URDF extension, if any.
    pub drive: Option<Drive>,
    /// The body its own joint moves.
    pub body: usize,
    /// Joints that mimic it: (name, multiplier, offset).
    pub followers: Vec<(String, f64, f64)>,
}

/// The moving joint in front of one body.
#[derive(Clone, Debug, PartialEq)]
pub struct TreeJoint {
    /// URDF joint name.
    pub name: String,
    /// Parent body (`None`: the fixed base).
    pub parent: Option<usize>,
    /// `parent_body_from_joint` at zero (fixed links between are folded in).
    pub parent_from_joint: Iso,
    /// Unit axis in the joint (= body) frame.
    pub axis: DVec3,
    /// Translation along the axis (prismatic) instead of rotation about it.
    pub prismatic: bool,
    /// The coordinate that drives it.
    pub coord: usize,
    /// `q_body = multiplier * q[coord] + offset` (1 and 0 unless the joint mimics another).
    pub multiplier: f64,
    /// See `multiplier`, rad or m.
    pub offset: f64,
    /// `R0 [axis]x` and `R0 [axis]x^2` (R0 = `parent_from_joint.rotation`), so that
    /// `R0 Rot(axis, q) = R0 + sin q * rot_sin + (1 - cos q) * rot_versine` (Rodrigues, pre-multiplied).
    pub(crate) rot_sin: glam::DMat3,
    pub(crate) rot_versine: glam::DMat3,
    /// `R0 axis`, the translation direction of a prismatic joint in the parent frame.
    pub(crate) axis_in_parent: DVec3,
}

impl TreeJoint {
    /// A joint from its zero placement and unit axis.
    pub fn new(
        name: String,
        parent: Option<usize>,
        parent_from_joint: Iso,
        axis: DVec3,
        prismatic: bool,
        coord: usize,
    ) -> Self {
        let k = crate::spatial::skew(axis);
        let r0 = parent_from_joint.rotation;
        Self {
            name,
            parent,
            parent_from_joint,
            axis,
            prismatic,
            coord,
            multiplier: 1.0,
            offset: 0.0,
            rot_sin: r0 * k,
            rot_versine: r0 * k * k,
            axis_in_parent: r0 * axis,
        }
    }
}

/// Where a URDF link sits in the built model.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkFrame {
    /// URDF link name.
    pub name: String,
    /// The body it is rigidly attached to (`None`: the fixed base).
    pub body: Option<usize>,
    /// `body_from_link`.
    pub body_from_link: Iso,
}

/// A visual shape attached to a body (or the base).
#[derive(Clone, Debug, PartialEq)]
pub struct BodyVisual {
    /// The body it moves with (`None`: the fixed base).
    pub body: Option<usize>,
    /// `body_from_visual`.
    pub body_from_visual: Iso,
    /// The shape and colour.
    pub visual: Visual,
}

/// The constant model: see the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    /// Robot name.
    pub name: String,
    /// Where the description came from.
    pub source_name: String,
    /// The independent coordinates, in the order of q.
    pub joints: Vec<Joint>,
    /// The moving joint in front of each body, in body (depth-first) order.
    pub tree: Vec<TreeJoint>,
    /// Each body's inertia in its own frame (merged fixed/locked links and payloads included).
    /// The constructors and [`RobotModel::with_payload`] derive the axis-aligned chain's CRBA data
    /// from it (as `TreeJoint`'s rotation terms from its placement): change a body through
    /// them, not by editing this field of a built model.
    pub bodies: Vec<RigidInertia>,
    /// Name of each body's URDF link.
    pub body_names: Vec<String>,
    /// Every URDF link, located on a body.
    pub links: Vec<LinkFrame>,
    /// Every visual, located on a body.
    pub visuals: Vec<BodyVisual>,
    /// Gravity in the world frame, m/s^2.
    pub gravity_world: DVec3,
    /// Link-side rotor inertia applied by the algorithms (zero where disabled), kg m^2, per coordinate.
    pub armature: JointArray,
    /// Link-side rotor inertia from the drive data, whether applied or not, kg m^2.
    pub rotor_inertia_data: JointArray,
    /// Joints locked when building, with their values (mimic followers of locked joints included).
    pub locked_joints: Vec<(String, f64)>,
    /// What the URDF loader changed or left out (its description's warnings, as text with the
    /// file's line): `model inspect` lists them, `forcelab run` prints them.
    pub load_warnings: Vec<String>,
    /// Whether every body is a serial chain's next link driven 1:1 by its own coordinate
    /// (`tree[b].parent == b - 1`, `coord == b`): the algorithms take their chain fast path.
    pub(crate) serial: bool,
    /// The z-frame structure of a serial chain of revolute joints on coordinate axes, for the
    /// fast CRBA (`None`: every other model, which takes the general pass).
    pub(crate) z_chain: Option<z_chain::ZChain>,
}

impl RobotModel {
    /// Number of independent coordinates (the length of q).
    #[inline]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Number of moving bodies (more than [`Self::dof`] when joints mimic others).
    #[inline]
    pub fn body_count(&self) -> usize {
        self.tree.len()
    }

    /// Whether the model is a serial chain without couplings.
    pub fn is_serial_chain(&self) -> bool {
        self.serial
    }

    /// Whether the mass matrix takes the axis-aligned chain pass (`dynamics/crba_z.rs`): a
    /// serial chain of revolute joints, each axis and fixed joint rotation mapping coordinate
    /// axes onto coordinate axes (to 1e-12). Every other model takes the general CRBA.
    pub fn has_axis_aligned_chain(&self) -> bool {
        self.z_chain.is_some()
    }

    /// Builds the model: walks the tree from the root, merges fixed and locked joints into the
    /// moving body above them, and numbers the bodies depth-first in document order.
    pub fn from_description(desc: &RobotDescription, options: &ModelOptions) -> Result<Self, ModelError> {
        let locks = resolve_locks(desc, options)?;
        let mut model = RobotModel {
            name: desc.name.clone(),
            source_name: desc.source_name.clone(),
            joints: Vec::new(),
            tree: Vec::new(),
            bodies: Vec::new(),
            body_names: Vec::new(),
            links: Vec::new(),
            visuals: Vec::new(),
            gravity_world: options.gravity_world,
            armature: [0.0; MAX_DOF],
            rotor_inertia_data: [0.0; MAX_DOF],
            locked_joints: locks.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
            load_warnings: (desc.warnings.iter())
                .map(|w| format!("{}:{}: {}", desc.source_name, w.line, w.message))
                .collect(),
            serial: true,
            z_chain: None,
        };
        // The description joint of each body, to assign coordinates after the walk.
        let mut body_desc_joint: Vec<usize> = Vec::new();
        // Depth-first walk, children in document order: (link, the body above it, the pose of
        // the link (or of the moving joint in front of it) in that body, the moving joint in
        // front of it). A moving joint's body is numbered when its link is visited, so the
        // numbering is the preorder and each chain's joints are consecutive.
        let mut stack: Vec<(usize, Option<usize>, Iso, Option<usize>)> = vec![(desc.root, None, Iso::IDENTITY, None)];
        while let Some((link, above, pose_in_above, moving_joint)) = stack.pop() {
            let (body, body_from_link) = match moving_joint {
                Some(j) => {
                    let joint = &desc.joints[j];
                    let JointKind::Moving { joint_type, axis, .. } = joint.kind else {
                        unreachable!("only moving joints are pushed as moving");
                    };
                    let index = model.tree.len();
                    // The coordinate is assigned below, once every body is known.
                    model.tree.push(TreeJoint::new(
                        joint.name.clone(),
                        above,
                        pose_in_above,
                        axis,
                        joint_type == JointType::Prismatic,
                        usize::MAX,
                    ));
                    body_desc_joint.push(j);
                    model.bodies.push(RigidInertia::ZERO);
                    model.body_names.push(desc.links[link].name.clone());
                    (Some(index), Iso::IDENTITY)
                }
                None => (above, pose_in_above),
            };
            model.add_link(&desc.links[link], body, body_from_link);
            // Children in document order: pushed reversed, popped in order.
            let children: Vec<usize> = desc.child_joints(link).collect();
            for &j in children.iter().rev() {
                let joint = &desc.joints[j];
                let body_from_joint = body_from_link.mul(&joint.parent_from_joint);
                match (joint.kind, locks.get(joint.name.as_str())) {
                    (JointKind::Fixed, _) => stack.push((joint.child, body, body_from_joint, None)),
                    (JointKind::Moving { joint_type, axis, .. }, Some(&value)) => {
                        let held = if joint_type == JointType::Prismatic {
                            Iso::new(glam::DMat3::IDENTITY, axis * value)
                        } else {
                            Iso::new(rotation_about_axis(axis, value), DVec3::ZERO)
                        };
                        stack.push((joint.child, body, body_from_joint.mul(&held), None));
                    }
                    (JointKind::Moving { .. }, None) => stack.push((joint.child, body, body_from_joint, Some(j))),
                }
            }
        }
        assign_coordinates(desc, options, &mut model, &body_desc_joint)?;
        check_masses(desc, &model)?;
        Ok(model)
    }

    /// Adds link `l` to `body` (None: the fixed base) at `body_from_link`: its frame, its
    /// visuals, and its inertia merged into the body's.
    fn add_link(&mut self, l: &LinkDesc, body: Option<usize>, body_from_link: Iso) {
        self.links.push(LinkFrame {
            name: l.name.clone(),
            body,
            body_from_link,
        });
        for v in &l.visuals {
            self.visuals.push(BodyVisual {
                body,
                body_from_visual: body_from_link.mul(&v.link_from_visual),
                visual: v.clone(),
            });
        }
        if let (Some(b), Some(inertia)) = (body, l.inertia) {
            let merged = self.bodies[b].combined(&inertia.transformed(&body_from_link));
            self.bodies[b] = merged;
        }
    }

    /// `q` of body `b`'s joint from the coordinates.
    #[inline]
    pub fn body_q(&self, b: usize, q: &[f64]) -> f64 {
        let t = &self.tree[b];
        t.multiplier * q[t.coord] + t.offset
    }

    /// Where URDF link `name` sits: its body and `body_from_link`.
    pub fn link(&self, name: &str) -> Option<&LinkFrame> {
        self.links.iter().find(|l| l.name == name)
    }

    /// Index of the moving joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// A copy with a payload rigidly attached to URDF link `link_name` (its inertia given in
    /// that link's frame), as the true plant's unknown tool.
    pub fn with_payload(&self, link_name: &str, payload: &RigidInertia) -> Result<Self, ModelError> {
        let Some(link) = self.link(link_name) else {
            return Err(ModelError::Request(format!(
                "{}: no link '{link_name}' to carry the payload (links: {})",
                self.source_name,
                self.links
                    .iter()
                    .map(|l| l.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        };
        let Some(body) = link.body else {
            return Err(ModelError::Request(format!(
                "{}: link '{link_name}' is fixed to the base; a payload there has no effect",
                self.source_name
            )));
        };
        let mut out = self.clone();
        out.bodies[body] = out.bodies[body].combined(&payload.transformed(&link.body_from_link));
        out.z_chain = z_chain::ZChain::of(&out);
        Ok(out)
    }

    /// `parent_from_body(b)` at body `b`'s joint value `q_b` (rad or m).
    #[inline(always)]
    pub fn parent_from_body(&self, b: usize, q_b: f64) -> Iso {
        let j = &self.tree[b];
        if j.prismatic {
            return Iso::new(
                j.parent_from_joint.rotation,
                j.parent_from_joint.translation + j.axis_in_parent * q_b,
            );
        }
        let (s, c) = crate::trig::sin_cos(q_b);
        self.revolute_parent_from_body(b, s, c)
    }

    /// [`Self::parent_from_body`] of a revolute body `b` from its joint angle's sine and cosine.
    #[inline(always)]
    pub(crate) fn revolute_parent_from_body(&self, b: usize, sin: f64, cos: f64) -> Iso {
        let j = &self.tree[b];
        Iso::new(
            j.parent_from_joint.rotation + j.rot_sin * sin + j.rot_versine * (1.0 - cos),
            j.parent_from_joint.translation,
        )
    }

    /// Whether body `a` is body `b` or one of its ancestors.
    pub fn is_ancestor_or_self(&self, a: usize, b: usize) -> bool {
        let mut k = Some(b);
        while let Some(i) = k {
            if i == a {
                return true;
            }
            if i < a {
                return false;
            }
            k = self.tree[i].parent;
        }
        false
    }

    /// Total mass of the moving bodies, kg.
    pub fn moving_mass_kg(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass_kg).sum()
    }
}

/// The joints to lock with their values: the user's, checked against the limits, plus every
/// joint that mimics a locked one (at `multiplier * value + offset`).
fn resolve_locks<'a>(desc: &'a RobotDescription, options: &ModelOptions) -> Result<BTreeMap<&'a str, f64>, ModelError> {
    let mut locks: BTreeMap<&str, f64> = BTreeMap::new();
    for (name, value) in &options.locked_joints {
        let Some(j) = desc.joint_index(name) else {
            return Err(ModelError::Request(format!(
                "{}: cannot lock joint '{name}': no joint of that name (joints: {})",
                desc.source_name,
                desc.joints
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        };
        let joint = &desc.joints[j];
        let JointKind::Moving {
            lower,
            upper,
            joint_type,
            ..
        } = joint.kind
        else {
            return Err(ModelError::Request(format!(
                "{}: cannot lock joint '{name}': it is already fixed",
                desc.source_name
            )));
        };
        if let Some(m) = &joint.mimic {
            return Err(ModelError::Request(format!(
                "{}: cannot lock joint '{name}': it mimics '{}'; lock that joint and '{name}' follows",
                desc.source_name, desc.joints[m.leader].name
            )));
        }
        if !value.is_finite() || *value < lower || *value > upper {
            return Err(ModelError::Request(format!(
                "{}: cannot lock joint '{name}' at {value} {}: outside its limits [{lower}, {upper}]",
                desc.source_name,
                joint_type.unit()
            )));
        }
        locks.insert(desc.joints[j].name.as_str(), *value);
    }
    for joint in &desc.joints {
        if let Some(m) = &joint.mimic
            && let Some(&v) = locks.get(desc.joints[m.leader].name.as_str())
        {
            locks.insert(joint.name.as_str(), m.multiplier * v + m.offset);
        }
    }
    Ok(locks)
}

/// Gives each body its coordinate: bodies whose joint mimics none get the next coordinate in
/// body order; a follower takes its leader's, with the multiplier and offset.
fn assign_coordinates(
    desc: &RobotDescription,
    options: &ModelOptions,
    model: &mut RobotModel,
    body_desc_joint: &[usize],
) -> Result<(), ModelError> {
    let mut coord_of_desc_joint: BTreeMap<usize, usize> = BTreeMap::new();
    for (b, &j) in body_desc_joint.iter().enumerate() {
        let joint = &desc.joints[j];
        if joint.mimic.is_some() {
            continue;
        }
        let c = model.joints.len();
        if c >= MAX_DOF {
            return Err(ModelError::Invalid {
                source_name: desc.source_name.clone(),
                line: joint.line,
                what: format!(
                    "joint '{}' would be coordinate {} but ForceLab supports at most {MAX_DOF}; lock the joints you do not need (scenario robot.locked_joints)",
                    joint.name,
                    c + 1
                ),
            });
        }
        let JointKind::Moving {
            joint_type,
            lower,
            upper,
            ..
        } = joint.kind
        else {
            unreachable!("only moving joints get bodies");
        };
        let drive = desc.drives[j];
        let rotor = drive.map_or(0.0, |d| d.link_side_rotor_inertia());
        model.rotor_inertia_data[c] = rotor;
        model.armature[c] = if options.rotor_inertia { rotor } else { 0.0 };
        model.joints.push(Joint {
            name: joint.name.clone(),
            joint_type,
            lower,
            upper,
            drive,
            body: b,
            followers: Vec::new(),
        });
        model.tree[b].coord = c;
        coord_of_desc_joint.insert(j, c);
    }
    for (b, &j) in body_desc_joint.iter().enumerate() {
        let Some(m) = &desc.joints[j].mimic else { continue };
        let Some(&c) = coord_of_desc_joint.get(&m.leader) else {
            unreachable!("a locked leader locks its followers, so a moving follower has a moving leader");
        };
        model.tree[b].coord = c;
        model.tree[b].multiplier = m.multiplier;
        model.tree[b].offset = m.offset;
        model.joints[c]
            .followers
            .push((desc.joints[j].name.clone(), m.multiplier, m.offset));
    }
    model.serial = model
        .tree
        .iter()
        .enumerate()
        .all(|(b, t)| t.coord == b && t.multiplier == 1.0 && t.offset == 0.0 && t.parent == b.checked_sub(1));
    model.z_chain = z_chain::ZChain::of(model);
    Ok(())
}

/// Every body must carry mass, itself or through the bodies beyond it (else its row of the
/// mass matrix is zero).
fn check_masses(desc: &RobotDescription, model: &RobotModel) -> Result<(), ModelError> {
    let mut subtree = model.bodies.iter().map(|b| b.mass_kg).collect::<Vec<_>>();
    for b in (0..model.body_count()).rev() {
        if let Some(p) = model.tree[b].parent {
            subtree[p] += subtree[b];
        }
    }
    for (b, m) in subtree.iter().enumerate() {
        if *m <= 0.0 {
            return Err(ModelError::Invalid {
                source_name: desc.source_name.clone(),
                line: 0,
                what: format!(
                    "body '{}' (joint '{}') has no mass, nor has anything it carries",
                    model.body_names[b], model.tree[b].name
                ),
            });
        }
    }
    Ok(())
}

pub(crate) mod z_chain;

#[cfg(test)]
mod tests;
