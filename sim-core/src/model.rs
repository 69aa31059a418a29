//! The constant robot model the dynamics algorithms read: a serial chain of revolute joints,
//! one rigid body per moving joint, fixed links merged into their moving parent, and locked
//! joints turned into fixed ones (the paper's three-link arm is the PUMA with its wrist locked).
//!
//! Frames: each body's frame is its moving joint's frame (URDF convention: the link frame
//! turns with the joint; the axis passes through the frame origin). Body `i`'s parent is body
//! `i - 1`, and body 0's parent is the fixed base, whose frame is the world frame.

use std::collections::BTreeMap;

use glam::DVec3;

use crate::description::{Drive, JointKind, RobotDescription, Visual};
use crate::error::ModelError;
use crate::linalg::{JointArray, MAX_DOF};
use crate::spatial::{Iso, RigidInertia, rotation_about_axis};

/// Standard gravity, m/s^2 (the toolbox reference values use 9.81).
pub const STANDARD_GRAVITY_M_PER_S2: f64 = 9.81;

/// How to build a [`Model`] from a description.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelOptions {
    /// Joints held rigidly at the given angle (rad); their child bodies merge into the parent.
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

/// A moving (revolute) joint of the chain.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// `parent_body_from_joint` at zero angle (fixed links between are folded in).
    pub parent_from_joint: Iso,
    /// Unit rotation axis in the joint (= body) frame.
    pub axis: DVec3,
    /// Lower limit, rad.
    pub lower_rad: f64,
    /// Upper limit, rad.
    pub upper_rad: f64,
    /// Drive data from the URDF extension, if any.
    pub drive: Option<Drive>,
    /// `R0 [axis]x` and `R0 [axis]x^2` (R0 = `parent_from_joint.rotation`), so that
    /// `R0 Rot(axis, q) = R0 + sin q * rot_sin + (1 - cos q) * rot_versine` (Rodrigues, pre-multiplied).
    pub(crate) rot_sin: glam::DMat3,
    pub(crate) rot_versine: glam::DMat3,
}

impl Joint {
    /// A joint from its zero-angle placement and unit axis.
    pub fn new(
        name: String,
        parent_from_joint: Iso,
        axis: DVec3,
        lower_rad: f64,
        upper_rad: f64,
        drive: Option<Drive>,
    ) -> Self {
        let k = crate::spatial::skew(axis);
        let r0 = parent_from_joint.rotation;
        Self {
            name,
            parent_from_joint,
            axis,
            lower_rad,
            upper_rad,
            drive,
            rot_sin: r0 * k,
            rot_versine: r0 * k * k,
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
pub struct Model {
    /// Robot name.
    pub name: String,
    /// Where the description came from.
    pub source_name: String,
    /// The moving joints, base to tip.
    pub joints: Vec<Joint>,
    /// Each body's inertia in its own frame (merged fixed/locked links and payloads included).
    pub bodies: Vec<RigidInertia>,
    /// Name of each body's URDF link.
    pub body_names: Vec<String>,
    /// Every URDF link, located on a body.
    pub links: Vec<LinkFrame>,
    /// Every visual, located on a body.
    pub visuals: Vec<BodyVisual>,
    /// Gravity in the world frame, m/s^2.
    pub gravity_world: DVec3,
    /// Link-side rotor inertia applied by the algorithms (zero where disabled), kg m^2.
    pub armature: JointArray,
    /// Link-side rotor inertia from the drive data, whether applied or not, kg m^2.
    pub rotor_inertia_data: JointArray,
    /// Joints locked when building, with their angles.
    pub locked_joints: Vec<(String, f64)>,
}

impl Model {
    /// Number of moving joints.
    #[inline]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Builds the model: walks the chain from the root, merges fixed and locked joints into
    /// the moving body above them, and rejects a tree where more than one branch moves.
    pub fn from_description(desc: &RobotDescription, options: &ModelOptions) -> Result<Self, ModelError> {
        let mut locks: BTreeMap<&str, f64> = BTreeMap::new();
        for (name, angle) in &options.locked_joints {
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
            let JointKind::Revolute {
                lower_rad, upper_rad, ..
            } = desc.joints[j].kind
            else {
                return Err(ModelError::Request(format!(
                    "{}: cannot lock joint '{name}': it is already fixed",
                    desc.source_name
                )));
            };
            if !angle.is_finite() || *angle < lower_rad || *angle > upper_rad {
                return Err(ModelError::Request(format!(
                    "{}: cannot lock joint '{name}' at {angle} rad: outside its limits [{lower_rad}, {upper_rad}]",
                    desc.source_name
                )));
            }
            locks.insert(name.as_str(), *angle);
        }

        let mut model = Model {
            name: desc.name.clone(),
            source_name: desc.source_name.clone(),
            joints: Vec::new(),
            bodies: Vec::new(),
            body_names: Vec::new(),
            links: Vec::new(),
            visuals: Vec::new(),
            gravity_world: options.gravity_world,
            armature: [0.0; MAX_DOF],
            rotor_inertia_data: [0.0; MAX_DOF],
            locked_joints: options.locked_joints.clone(),
        };
        // Walk: (link, body it belongs to, body_from_link).
        let mut stack: Vec<(usize, Option<usize>, Iso)> = vec![(desc.root, None, Iso::IDENTITY)];
        while let Some((link, body, body_from_link)) = stack.pop() {
            let l = &desc.links[link];
            model.links.push(LinkFrame {
                name: l.name.clone(),
                body,
                body_from_link,
            });
            for v in &l.visuals {
                model.visuals.push(BodyVisual {
                    body,
                    body_from_visual: body_from_link.mul(&v.link_from_visual),
                    visual: v.clone(),
                });
            }
            if let (Some(b), Some(inertia)) = (body, l.inertia) {
                let merged = model.bodies[b].combined(&inertia.transformed(&body_from_link));
                model.bodies[b] = merged;
            }
            let moving_children: Vec<usize> = desc
                .child_joints(link)
                .filter(|&j| {
                    let moves = matches!(desc.joints[j].kind, JointKind::Revolute { .. })
                        && !locks.contains_key(desc.joints[j].name.as_str());
                    moves || subtree_moves_unlocked(desc, desc.joints[j].child, &locks)
                })
                .collect();
            if moving_children.len() > 1 {
                let names: Vec<&str> = moving_children.iter().map(|&j| desc.joints[j].name.as_str()).collect();
                return Err(ModelError::Invalid {
                    source_name: desc.source_name.clone(),
                    line: l.line,
                    what: format!(
                        "link '{}' starts {} moving branches (joints {}); ForceLab needs a serial chain",
                        l.name,
                        names.len(),
                        names.join(", ")
                    ),
                });
            }
            for j in desc.child_joints(link) {
                let joint = &desc.joints[j];
                let body_from_joint = body_from_link.mul(&joint.parent_from_joint);
                match (joint.kind, locks.get(joint.name.as_str())) {
                    (JointKind::Fixed, _) => stack.push((joint.child, body, body_from_joint)),
                    (JointKind::Revolute { axis, .. }, Some(&angle)) => {
                        let turned = body_from_joint.mul(&Iso::new(rotation_about_axis(axis, angle), DVec3::ZERO));
                        stack.push((joint.child, body, turned));
                    }
                    (
                        JointKind::Revolute {
                            axis,
                            lower_rad,
                            upper_rad,
                        },
                        None,
                    ) => {
                        let index = model.joints.len();
                        if index >= MAX_DOF {
                            return Err(ModelError::Invalid {
                                source_name: desc.source_name.clone(),
                                line: joint.line,
                                what: format!(
                                    "joint '{}' would be moving joint {} but ForceLab supports at most {MAX_DOF}",
                                    joint.name,
                                    index + 1
                                ),
                            });
                        }
                        let drive = desc.drives[j];
                        let rotor = drive.map_or(0.0, |d| d.link_side_rotor_inertia());
                        model.rotor_inertia_data[index] = rotor;
                        model.armature[index] = if options.rotor_inertia { rotor } else { 0.0 };
                        // The body frame we are in is `body`; the new joint's parent body is it.
                        model.joints.push(Joint::new(
                            joint.name.clone(),
                            body_from_joint,
                            axis,
                            lower_rad,
                            upper_rad,
                            drive,
                        ));
                        model.bodies.push(RigidInertia::ZERO);
                        model.body_names.push(desc.links[joint.child].name.clone());
                        stack.push((joint.child, Some(index), Iso::IDENTITY));
                    }
                }
            }
        }
        for (i, body) in model.bodies.iter().enumerate() {
            if body.mass_kg <= 0.0 {
                return Err(ModelError::Invalid {
                    source_name: desc.source_name.clone(),
                    line: 0,
                    what: format!(
                        "body '{}' (joint '{}') has no mass",
                        model.body_names[i], model.joints[i].name
                    ),
                });
            }
        }
        Ok(model)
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
        Ok(out)
    }

    /// `parent_from_body(i)` at joint angle `q_i`.
    #[inline]
    pub fn parent_from_body(&self, i: usize, q_i: f64) -> Iso {
        let j = &self.joints[i];
        let (s, c) = q_i.sin_cos();
        Iso::new(
            j.parent_from_joint.rotation + j.rot_sin * s + j.rot_versine * (1.0 - c),
            j.parent_from_joint.translation,
        )
    }

    /// Total mass of the moving bodies, kg.
    pub fn moving_mass_kg(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass_kg).sum()
    }
}

fn subtree_moves_unlocked(desc: &RobotDescription, link: usize, locks: &BTreeMap<&str, f64>) -> bool {
    desc.child_joints(link).any(|j| {
        let joint = &desc.joints[j];
        (matches!(joint.kind, JointKind::Revolute { .. }) && !locks.contains_key(joint.name.as_str()))
            || subtree_moves_unlocked(desc, joint.child, locks)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::test_support::{assert_close, puma, random_states};
    use crate::dynamics::{Workspace, crba, forward_kinematics, gravity_torque, link_pose, rnea};
    use crate::puma560;

    fn locked_puma(wrist: [f64; 3]) -> Model {
        let desc = crate::urdf::load_urdf_file(&puma560::urdf_path()).unwrap();
        let locked = vec![
            ("joint4".to_string(), wrist[0]),
            ("joint5".to_string(), wrist[1]),
            ("joint6".to_string(), wrist[2]),
        ];
        Model::from_description(
            &desc,
            &ModelOptions {
                locked_joints: locked,
                ..ModelOptions::default()
            },
        )
        .unwrap()
    }

    /// Locking the wrist and lumping links 4-6 into link 3 reproduces the full arm's dynamics
    /// for the first three joints (full arm with the wrist held still at the same angles).
    #[test]
    fn locked_wrist_model_equals_the_full_arm_with_a_still_wrist() {
        let full = puma(true);
        let mut wf = Workspace::new(&full);
        for s in random_states(&full, 100, 41) {
            let wrist = [s.q[3], s.q[4], s.q[5]];
            let three = locked_puma(wrist);
            assert_eq!(three.dof(), 3);
            let mut w3 = Workspace::new(&three);
            let mut qf = s.q;
            let mut qdf = s.qd;
            let mut qddf = s.qdd;
            for i in 3..6 {
                qdf[i] = 0.0;
                qddf[i] = 0.0;
            }
            qf[3..6].copy_from_slice(&wrist);
            let tf = rnea(&full, &mut wf, &qf, &qdf, &qddf, &[]);
            let t3 = rnea(&three, &mut w3, &s.q[..3], &s.qd[..3], &s.qdd[..3], &[]);
            let mf = crba(&full, &mut wf, &qf);
            let m3 = crba(&three, &mut w3, &s.q[..3]);
            for i in 0..3 {
                assert_close(t3[i], tf[i], 1e-11, "tau");
                for j in 0..3 {
                    assert_close(m3.get(i, j), mf.get(i, j), 1e-12, "M");
                }
            }
            // The flange rides on body 2 now, at the same place.
            forward_kinematics(&full, &mut wf, &qf);
            forward_kinematics(&three, &mut w3, &s.q[..3]);
            let ff = link_pose(
                &full,
                &wf,
                full.links.iter().position(|l| l.name == "tool_flange").unwrap(),
            );
            let f3 = link_pose(
                &three,
                &w3,
                three.links.iter().position(|l| l.name == "tool_flange").unwrap(),
            );
            assert!((ff.translation - f3.translation).length() < 1e-12);
            assert_eq!(three.link("tool_flange").unwrap().body, Some(2));
        }
    }

    /// A point payload adds exactly m * (J_p^T g) to the gravity torque: an independent check
    /// through the point's Jacobian.
    #[test]
    fn payload_adds_its_weight_through_the_jacobian() {
        let three = locked_puma([0.0, 0.0, 0.0]);
        let point = DVec3::new(0.02, 0.3, 0.15);
        let heavy = three.with_payload("link3", &RigidInertia::point(10.0, point)).unwrap();
        let mut ws = Workspace::new(&three);
        for s in random_states(&three, 50, 43) {
            let g0 = gravity_torque(&three, &mut ws, &s.q[..3]);
            let g1 = gravity_torque(&heavy, &mut ws, &s.q[..3]);
            forward_kinematics(&three, &mut ws, &s.q[..3]);
            let j = crate::dynamics::frame_jacobian(&three, &ws, 2, point);
            for i in 0..3 {
                assert_close(
                    g1[i] - g0[i],
                    -j.linear[i].dot(three.gravity_world * 10.0),
                    1e-12,
                    "payload",
                );
            }
        }
        assert!(
            three
                .with_payload("base_link", &RigidInertia::point(1.0, DVec3::ZERO))
                .is_err()
        );
        assert!(
            three
                .with_payload("nope", &RigidInertia::point(1.0, DVec3::ZERO))
                .unwrap_err()
                .to_string()
                .contains("no link 'nope'")
        );
    }

    #[test]
    fn locking_errors_name_the_joint() {
        let desc = crate::urdf::load_urdf_file(&puma560::urdf_path()).unwrap();
        let bad = |name: &str, angle: f64| {
            let o = ModelOptions {
                locked_joints: vec![(name.to_string(), angle)],
                ..ModelOptions::default()
            };
            Model::from_description(&desc, &o).unwrap_err().to_string()
        };
        assert!(bad("joint9", 0.0).contains("cannot lock joint 'joint9': no joint of that name"));
        assert!(bad("flange", 0.0).contains("already fixed"));
        assert!(bad("joint5", 3.0).contains("outside its limits"));
    }
}
