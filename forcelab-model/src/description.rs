//! A validated robot description: the URDF's links and joints as a tree, with ForceLab's drive
//! data, before any joint is locked or any fixed link merged. [`crate::urdf`] produces it;
//! [`crate::RobotModel::from_description`] turns it into the constant model the algorithms use.

use crate::error::ModelError;
use crate::spatial::{Iso, RigidInertia};

/// A visual primitive from a URDF `<visual>`.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A box with full side lengths, m.
    Box {
        /// Side lengths along x, y, z, m.
        size_m: [f64; 3],
    },
    /// A cylinder along the local z axis, centred on the origin.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
        /// Length, m.
        length_m: f64,
    },
    /// A sphere centred on the origin.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
    /// A triangle mesh from a file (STL, COLLADA, OBJ), see [`crate::mesh_file`].
    Mesh {
        /// The URI as the URDF wrote it (`package://...`, `file://...`, a path).
        uri: String,
        /// The file it resolved to.
        path: std::path::PathBuf,
        /// Scale per axis (URDF `scale`, default 1).
        scale: [f64; 3],
        /// The file's triangles (shared through the process-wide cache).
        mesh: std::sync::Arc<crate::mesh_file::MeshFile>,
    },
}

/// A visual attached to a link.
#[derive(Clone, Debug, PartialEq)]
pub struct Visual {
    /// The `<visual name>` (or `linkname/visual_i`).
    pub name: String,
    /// Pose of the shape in its link frame.
    pub link_from_visual: Iso,
    /// The primitive.
    pub shape: Shape,
    /// Linear RGBA colour, 0..1 (for a mesh: the URDF material's, else the mesh's own, else grey).
    pub rgba: [f32; 4],
    /// Whether the URDF gave the colour (a `<material>`); a mesh's own colours win otherwise.
    pub rgba_from_urdf: bool,
}

/// One URDF link.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkDesc {
    /// Link name.
    pub name: String,
    /// Inertia in the link frame; `None` when the URDF has no `<inertial>`.
    pub inertia: Option<RigidInertia>,
    /// Visual shapes.
    pub visuals: Vec<Visual>,
    /// 1-based line of the `<link>` element.
    pub line: u32,
}

/// How a moving joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JointType {
    /// Rotation within limits; q in rad.
    Revolute,
    /// Rotation without limits; q is the angle in rad (not wrapped).
    Continuous,
    /// Translation along the axis within limits; q in m.
    Prismatic,
}

impl JointType {
    /// The URDF name of the type.
    pub fn as_str(self) -> &'static str {
        match self {
            JointType::Revolute => "revolute",
            JointType::Continuous => "continuous",
            JointType::Prismatic => "prismatic",
        }
    }

    /// The unit of q ("rad" or "m").
    pub fn unit(self) -> &'static str {
        match self {
            JointType::Prismatic => "m",
            _ => "rad",
        }
    }
}

/// What a joint does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Rigid.
    Fixed,
    /// A moving joint: rotation about or translation along `axis` (unit, joint frame), q within
    /// [lower, upper] (rad or m; infinite for a continuous joint).
    Moving {
        /// Revolute, continuous or prismatic.
        joint_type: JointType,
        /// Unit axis in the joint frame.
        axis: glam::DVec3,
        /// Lower limit, rad or m.
        lower: f64,
        /// Upper limit, rad or m.
        upper: f64,
    },
}

impl JointKind {
    /// Whether the joint moves.
    pub fn is_moving(&self) -> bool {
        matches!(self, JointKind::Moving { .. })
    }
}

/// A URDF `<mimic>`: this joint's q is `multiplier * q_leader + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// Index of the leading joint in [`RobotDescription::joints`].
    pub leader: usize,
    /// Multiplier (URDF default 1).
    pub multiplier: f64,
    /// Offset, rad or m (URDF default 0).
    pub offset: f64,
}

/// One URDF joint.
#[derive(Clone, Debug, PartialEq)]
pub struct JointDesc {
    /// Joint name.
    pub name: String,
    /// Fixed or moving, with its axis and limits.
    pub kind: JointKind,
    /// The joint it follows, if it has a `<mimic>`.
    pub mimic: Option<Mimic>,
    /// Index of the parent link in [`RobotDescription::links`].
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// `parent_link_from_joint` at zero angle (URDF `<origin>`).
    pub parent_from_joint: Iso,
    /// 1-based line of the `<joint>` element.
    pub line: u32,
}

/// Drive data of one joint (ForceLab's `<forcelab:drive>` extension), motor side.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Drive {
    /// Motor rotor inertia Jm, kg m^2.
    pub motor_inertia_kg_m2: f64,
    /// Gear ratio G (motor angle = G * joint angle; the sign is the toolbox's).
    pub gear_ratio: f64,
    /// Motor viscous friction B, N m s / rad (motor side).
    pub motor_viscous_n_m_s_per_rad: f64,
    /// Motor Coulomb friction for positive motor velocity, N m (>= 0).
    pub motor_coulomb_pos_n_m: f64,
    /// Motor Coulomb friction for negative motor velocity, N m (<= 0).
    pub motor_coulomb_neg_n_m: f64,
}

impl Drive {
    /// Link-side rotor inertia G^2 Jm, kg m^2.
    pub fn link_side_rotor_inertia(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.motor_inertia_kg_m2
    }
}

/// A validated URDF: a tree of links joined by fixed, revolute, continuous and prismatic joints,
/// rooted at one link.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotDescription {
    /// `<robot name>`.
    pub name: String,
    /// Where it came from (file path or `<string>`), for messages.
    pub source_name: String,
    /// All links.
    pub links: Vec<LinkDesc>,
    /// All joints.
    pub joints: Vec<JointDesc>,
    /// The root link's index.
    pub root: usize,
    /// Drive data by joint index (same order as `joints`).
    pub drives: Vec<Option<Drive>>,
    /// Links whose inertia may break the triangle inequality, with the file's reason.
    pub triangle_exemptions: Vec<(String, String)>,
    /// What the loader changed or left out to load the file as Pinocchio, PyBullet and the
    /// Rerun viewer do, each with the file's line (`model inspect` lists them; a strict load
    /// refuses an inertia repair: [`Self::strict_inertia`]).
    pub warnings: Vec<LoadWarning>,
}

/// One thing the loader changed or left out.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadWarning {
    /// What kind of change.
    pub kind: WarningKind,
    /// The file's line of the element.
    pub line: u32,
    /// What was changed and why, naming the link or joint.
    pub message: String,
}

/// The kinds of [`LoadWarning`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WarningKind {
    /// An inertia that breaks the triangle inequality, moved to the nearest physical one (its
    /// principal moments changed by the least, its axes kept), as MuJoCo's `balanceinertia`
    /// makes it physical.
    InertiaRepaired,
    /// A `<mimic>` on a fixed joint (nothing to mimic), left out.
    MimicIgnored,
    /// A namespace prefix used without its `xmlns:` declaration, declared on `<robot>`
    /// (`forcelab:` as ForceLab's extensions, any other as a namespace of its own).
    UndeclaredPrefix,
}

impl RobotDescription {
    /// Refuses a description whose inertia the loader had to repair (`--strict-inertia`),
    /// naming each link; the other warnings pass.
    pub fn strict_inertia(&self) -> Result<(), ModelError> {
        match self.warnings.iter().find(|w| w.kind == WarningKind::InertiaRepaired) {
            None => Ok(()),
            Some(w) => Err(ModelError::Invalid {
                source_name: self.source_name.clone(),
                line: w.line,
                what: format!(
                    "{} (refused: --strict-inertia; add <forcelab:inertia_exemption link=... check=\"triangle_inequality\" reason=...> to load it unchanged)",
                    w.message
                ),
            }),
        }
    }

    /// Index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Joints whose parent is link `link`.
    pub fn child_joints(&self, link: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.parent == link)
            .map(|(i, _)| i)
    }
}
