//! The kinematic tree: bodies in parents-before-children order, each attached to its parent
//! by one revolute joint, with all data in `f64`.

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

/// Why a URDF was refused. Every variant names the joint or link at fault.
#[derive(Debug, Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("cannot read URDF file {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// urdf-rs could not parse the XML.
    #[error("URDF parse error: {0}")]
    Parse(String),
    /// Only revolute, continuous and fixed joints are modelled.
    #[error("joint `{joint}` has unsupported type {kind} (only revolute, continuous and fixed)")]
    UnsupportedJoint { joint: String, kind: String },
    /// Mimic joints couple coordinates; not modelled.
    #[error("joint `{joint}` is a mimic joint, which is not supported")]
    Mimic { joint: String },
    /// Every link but the root must carry an `<inertial>` element (urdf-rs would silently
    /// default it to zero mass).
    #[error("link `{link}` has no <inertial> element (only the root link may omit it)")]
    MissingInertial { link: String },
    /// The joint axis is (numerically) zero.
    #[error("joint `{joint}` has a zero axis")]
    ZeroAxis { joint: String },
    /// More than one link is not the child of any joint.
    #[error("several root links: {roots:?} (a URDF tree has exactly one)")]
    SeveralRoots { roots: Vec<String> },
    /// Every link is the child of some joint.
    #[error("no root link: every link is the child of a joint (cycle through `{link}`)")]
    NoRoot { link: String },
    /// A link is the child of more than one joint (a closed loop).
    #[error("link `{link}` is the child of several joints (`{first}`, `{second}`): kinematic loop")]
    SeveralParents {
        link: String,
        first: String,
        second: String,
    },
    /// Links unreachable from the root (they form a cycle among themselves).
    #[error("link `{link}` is not reachable from the root: kinematic cycle")]
    Cycle { link: String },
    /// A joint refers to a link that is not declared.
    #[error("joint `{joint}` refers to unknown link `{link}`")]
    UnknownLink { joint: String, link: String },
    /// Two links or two joints share a name.
    #[error("duplicate name `{name}`")]
    DuplicateName { name: String },
    /// NaN or infinity in a number the dynamics uses.
    #[error("non-finite number in {what}")]
    NonFinite { what: String },
    /// Mass below zero.
    #[error("link `{link}` has negative mass {mass}")]
    NegativeMass { link: String, mass: f64 },
    /// Rotational inertia with a negative eigenvalue.
    #[error(
        "link `{link}` has an inertia tensor that is not positive semidefinite (eigenvalue {eigenvalue})"
    )]
    InertiaNotPsd { link: String, eigenvalue: f64 },
}

/// One moving body together with the joint that connects it to its parent.
///
/// Frames: the body frame is the URDF child-link frame. With `q = 0` the body frame is the
/// joint origin frame `(e_tree, r_tree)` given in the parent body frame; the joint rotates
/// the body frame about `axis` (a unit vector, the same in the joint-origin and body frames),
/// so that `p_parent = r_tree + e_tree · Rot(axis, q) · p_body`.
#[derive(Debug, Clone)]
pub struct Body {
    /// Child link name (fixed-joint children merged into this body are not listed).
    pub link: String,
    /// Joint name.
    pub joint: String,
    /// Parent body, `None` when the parent is the root link (= world frame).
    pub parent: Option<usize>,
    /// Rotation of the joint-origin frame in the parent body frame.
    pub e_tree: Matrix3<f64>,
    /// Joint origin in the parent body frame.
    pub r_tree: Vector3<f64>,
    /// Unit joint axis in the body frame.
    pub axis: Vector3<f64>,
    /// Mass (merged over fixed-joint children).
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in body-frame axes.
    pub inertia_com: Matrix3<f64>,
    /// Joint position limits `(lower, upper)`; `±∞` for continuous joints.
    pub limits: (f64, f64),
    /// Effort and velocity limits from `<limit>` (0 when absent).
    pub effort: f64,
    pub velocity: f64,
    /// `e_tree·[axis]×` and `e_tree·[axis]×²`, so that by Rodrigues
    /// `e_tree·Rot(axis, q) = e_tree + sin q · ek + (1 − cos q) · ek2`.
    pub(crate) ek: Matrix3<f64>,
    pub(crate) ek2: Matrix3<f64>,
}

/// A fixed-base kinematic tree of revolute joints. Coordinate `i` is joint `i`; body `i` is
/// the child link of joint `i`; parents come before children.
#[derive(Debug, Clone)]
pub struct Model {
    pub(crate) name: String,
    pub(crate) root: String,
    pub(crate) bodies: Vec<Body>,
    pub(crate) joint_names: Vec<String>,
    pub(crate) gravity: Vector3<f64>,
    pub(crate) total_mass: f64,
    /// For each body, its children (in order).
    pub(crate) children: Vec<Vec<usize>>,
}

impl Model {
    /// Number of degrees of freedom (= number of bodies).
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }
    /// The robot name from the URDF.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The root link name (its frame is the world frame).
    pub fn root_link(&self) -> &str {
        &self.root
    }
    /// Joint names in coordinate order.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }
    /// Coordinate index of a joint.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| n == name)
    }
    /// Body index of a link: body `i` is the child link of joint `i`. Links merged through
    /// fixed joints and the root link have no body index.
    pub fn body_index(&self, link_name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.link == link_name)
    }
    /// Sum of the body masses (the root link's own inertial, if any, is part of the world).
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }
    /// Gravitational acceleration in the world frame, `(0, 0, −9.81)` by default.
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }
    /// Replace the gravity vector.
    pub fn set_gravity(&mut self, g: Vector3<f64>) {
        self.gravity = g;
    }
    /// Parent body of body `i` (`None`: attached to the root link).
    pub fn parent(&self, i: usize) -> Option<usize> {
        self.bodies[i].parent
    }
    /// Children of body `i`.
    pub fn children(&self, i: usize) -> &[usize] {
        &self.children[i]
    }
    /// Body `i` with its joint data.
    pub fn body(&self, i: usize) -> &Body {
        &self.bodies[i]
    }
    /// All bodies in coordinate order.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// Whether body `j` is body `i` or one of its ancestors.
    pub fn is_ancestor_or_self(&self, j: usize, i: usize) -> bool {
        let mut k = Some(i);
        while let Some(b) = k {
            if b == j {
                return true;
            }
            if b < j {
                return false; // parents precede children
            }
            k = self.bodies[b].parent;
        }
        false
    }

    /// Assemble a model from bodies already in parents-before-children order.
    pub(crate) fn from_bodies(name: String, root: String, mut bodies: Vec<Body>) -> Model {
        let n = bodies.len();
        let mut children = vec![Vec::new(); n];
        for (i, b) in bodies.iter_mut().enumerate() {
            let k = skew(&b.axis);
            b.ek = b.e_tree * k;
            b.ek2 = b.e_tree * k * k;
            if let Some(p) = b.parent {
                assert!(p < i, "bodies must be ordered parents before children");
                children[p].push(i);
            }
        }
        let total_mass = bodies.iter().map(|b| b.mass).sum();
        let joint_names = bodies.iter().map(|b| b.joint.clone()).collect();
        Model {
            name,
            root,
            bodies,
            joint_names,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            total_mass,
            children,
        }
    }
}

/// `[a]×`, the matrix with `[a]× b = a × b`.
pub(crate) fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// URDF roll-pitch-yaw: fixed-axis rotations about x (roll), then y (pitch), then z (yaw),
/// i.e. `R = Rz(yaw)·Ry(pitch)·Rx(roll)`.
pub fn rpy_to_matrix(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
    let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
    let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
    rz * ry * rx
}
