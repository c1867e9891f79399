//! URDF → [`Model`]: parse with urdf-rs, validate, build the tree depth-first from the root.
//!
//! * Coordinates are revolute/continuous joints in depth-first pre-order from the root,
//!   visiting the joints below a link in document order, so parents precede children.
//! * A fixed joint welds its child link to the parent: the child's inertia is merged into
//!   the parent body (parallel-axis theorem) and the joints below it are re-based onto the
//!   parent body frame. Anything welded to the root link becomes part of the world.
//! * Refused, with the offending joint/link named: prismatic, floating, planar, spherical and
//!   mimic joints; non-root links without `<inertial>`; zero axes; several roots, no root,
//!   loops; unknown or duplicate names; non-finite numbers; negative mass; inertia tensors
//!   that are not positive semidefinite. Non-unit axes are normalised.

use super::model::{Body, Model, ModelError, rpy_to_matrix};
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;
use std::path::Path;

impl Model {
    /// Load a model from URDF text.
    pub fn from_urdf_str(s: &str) -> Result<Model, ModelError> {
        let with_inertial = links_with_inertial(s);
        let robot = urdf_rs::read_from_string(s).map_err(|e| ModelError::Parse(e.to_string()))?;
        build(&robot, &with_inertial)
    }

    /// Load a model from a URDF file.
    pub fn from_urdf_file(p: &Path) -> Result<Model, ModelError> {
        let s = crate::io::read_bounded_text(p, crate::io::MAX_MODEL_BYTES).map_err(|source| {
            ModelError::Io {
                path: p.display().to_string(),
                source,
            }
        })?;
        Model::from_urdf_str(&s)
    }
}

/// A rigid transform `x ↦ rot·x + pos` (child frame → parent frame).
#[derive(Clone, Copy)]
struct Pose {
    rot: Matrix3<f64>,
    pos: Vector3<f64>,
}

impl Pose {
    fn identity() -> Pose {
        Pose {
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
        }
    }
    /// `self ∘ other`: first `other`, then `self`.
    fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rot: self.rot * other.rot,
            pos: self.pos + self.rot * other.pos,
        }
    }
}

fn finite3(v: &[f64; 3], what: impl FnOnce() -> String) -> Result<Vector3<f64>, ModelError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::new(v[0], v[1], v[2]))
    } else {
        Err(ModelError::NonFinite { what: what() })
    }
}

fn pose(p: &urdf_rs::Pose, what: &str) -> Result<Pose, ModelError> {
    let xyz = finite3(&p.xyz.0, || format!("{what} origin xyz"))?;
    let rpy = finite3(&p.rpy.0, || format!("{what} origin rpy"))?;
    Ok(Pose {
        rot: rpy_to_matrix(rpy.x, rpy.y, rpy.z),
        pos: xyz,
    })
}

/// Mass, centre of mass and rotational inertia about the CoM, in the link frame.
#[derive(Clone, Copy)]
struct Inertia {
    mass: f64,
    com: Vector3<f64>,
    icom: Matrix3<f64>,
}

impl Inertia {
    /// Express in the frame where the link frame has pose `x`.
    fn transformed(&self, x: &Pose) -> Inertia {
        Inertia {
            mass: self.mass,
            com: x.rot * self.com + x.pos,
            icom: x.rot * self.icom * x.rot.transpose(),
        }
    }
    /// Combine two rigidly attached inertias (same frame), by the parallel-axis theorem:
    /// `I = Σ I_k + m_k (|d_k|² 1 − d_k d_kᵀ)` with `d_k = c_k − c`.
    fn merged(&self, o: &Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        let com = if mass > 0.0 {
            (self.com * self.mass + o.com * o.mass) / mass
        } else {
            Vector3::zeros()
        };
        let shift = |m: f64, c: &Vector3<f64>| {
            let d = c - com;
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
        };
        Inertia {
            mass,
            com,
            icom: self.icom + o.icom + shift(self.mass, &self.com) + shift(o.mass, &o.com),
        }
    }
}

fn link_inertia(l: &urdf_rs::Link) -> Result<Inertia, ModelError> {
    let i = &l.inertial;
    let what = format!("link `{}` inertial", l.name);
    let x = pose(&i.origin, &what)?;
    let m = i.mass.value;
    let t = &i.inertia;
    let vals = [m, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if vals.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::NonFinite {
            what: format!("{what} mass/inertia"),
        });
    }
    if m < 0.0 {
        return Err(ModelError::NegativeMass {
            link: l.name.clone(),
            mass: m,
        });
    }
    let icom = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let eig = icom.symmetric_eigenvalues();
    let min = eig.min();
    let scale = eig.amax().max(f64::MIN_POSITIVE);
    if min < -1e-12 * scale {
        return Err(ModelError::InertiaNotPsd {
            link: l.name.clone(),
            eigenvalue: min,
        });
    }
    // The inertial origin places the CoM and rotates the principal frame of `inertia`.
    Ok(Inertia {
        mass: m,
        com: Vector3::zeros(),
        icom,
    }
    .transformed(&x))
}

fn build(
    robot: &urdf_rs::Robot,
    with_inertial: &HashMap<String, bool>,
) -> Result<Model, ModelError> {
    // Links and joints by name.
    let mut link_of: HashMap<&str, usize> = HashMap::new();
    for (k, l) in robot.links.iter().enumerate() {
        if link_of.insert(&l.name, k).is_some() {
            return Err(ModelError::DuplicateName {
                name: l.name.clone(),
            });
        }
    }
    let mut joint_names: HashMap<&str, ()> = HashMap::new();
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut below: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (k, j) in robot.joints.iter().enumerate() {
        if joint_names.insert(&j.name, ()).is_some() {
            return Err(ModelError::DuplicateName {
                name: j.name.clone(),
            });
        }
        use urdf_rs::JointType as J;
        match j.joint_type {
            J::Revolute | J::Continuous | J::Fixed => {}
            ref other => {
                return Err(ModelError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                });
            }
        }
        if j.mimic.is_some() {
            return Err(ModelError::Mimic {
                joint: j.name.clone(),
            });
        }
        let find = |name: &str| {
            link_of
                .get(name)
                .copied()
                .ok_or_else(|| ModelError::UnknownLink {
                    joint: j.name.clone(),
                    link: name.to_string(),
                })
        };
        let p = find(&j.parent.link)?;
        let c = find(&j.child.link)?;
        if let Some(prev) = parent_joint[c] {
            return Err(ModelError::SeveralParents {
                link: j.child.link.clone(),
                first: robot.joints[prev].name.clone(),
                second: j.name.clone(),
            });
        }
        parent_joint[c] = Some(k);
        below[p].push(k);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&k| parent_joint[k].is_none())
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(ModelError::NoRoot {
                link: robot
                    .links
                    .first()
                    .map(|l| l.name.clone())
                    .unwrap_or_default(),
            });
        }
        _ => {
            return Err(ModelError::SeveralRoots {
                roots: roots.iter().map(|&k| robot.links[k].name.clone()).collect(),
            });
        }
    };

    // Depth-first pre-order walk, joints below a link in document order.
    let mut walk = Walk {
        robot,
        link_of: &link_of,
        below: &below,
        with_inertial,
        visited: vec![false; robot.links.len()],
        bodies: Vec::new(),
    };
    walk.visit(root, None, Pose::identity())?;
    if let Some(k) = (0..robot.links.len()).find(|&k| !walk.visited[k]) {
        return Err(ModelError::Cycle {
            link: robot.links[k].name.clone(),
        });
    }
    Ok(Model::from_bodies(
        robot.name.clone(),
        robot.links[root].name.clone(),
        walk.bodies,
    ))
}

struct Walk<'a> {
    robot: &'a urdf_rs::Robot,
    link_of: &'a HashMap<&'a str, usize>,
    below: &'a [Vec<usize>],
    with_inertial: &'a HashMap<String, bool>,
    visited: Vec<bool>,
    bodies: Vec<Body>,
}

impl Walk<'_> {
    /// Visit `link`, which is welded to `body` (`None`: the world) with pose `offset` in
    /// that body's frame.
    fn visit(&mut self, link: usize, body: Option<usize>, offset: Pose) -> Result<(), ModelError> {
        self.visited[link] = true;
        for &k in &self.below[link] {
            let j = &self.robot.joints[k];
            let child = self.link_of[j.child.link.as_str()];
            let cl = &self.robot.links[child];
            if !self.with_inertial.get(&cl.name).copied().unwrap_or(false) {
                return Err(ModelError::MissingInertial {
                    link: cl.name.clone(),
                });
            }
            let inertia = link_inertia(cl)?;
            let origin = offset.compose(&pose(&j.origin, &format!("joint `{}`", j.name))?);
            if j.joint_type == urdf_rs::JointType::Fixed {
                if let Some(b) = body {
                    merge_into(&mut self.bodies[b], &inertia.transformed(&origin));
                }
                self.visit(child, body, origin)?;
                continue;
            }
            let axis = finite3(&j.axis.xyz.0, || format!("joint `{}` axis", j.name))?;
            let norm = axis.norm();
            if norm < 1e-12 {
                return Err(ModelError::ZeroAxis {
                    joint: j.name.clone(),
                });
            }
            let limits = if j.joint_type == urdf_rs::JointType::Continuous {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (j.limit.lower, j.limit.upper)
            };
            self.bodies.push(Body {
                link: cl.name.clone(),
                joint: j.name.clone(),
                parent: body,
                e_tree: origin.rot,
                r_tree: origin.pos,
                axis: axis / norm,
                mass: inertia.mass,
                com: inertia.com,
                inertia_com: inertia.icom,
                limits,
                effort: j.limit.effort,
                velocity: j.limit.velocity,
                ek: Matrix3::zeros(),
                ek2: Matrix3::zeros(),
            });
            let me = self.bodies.len() - 1;
            self.visit(child, Some(me), Pose::identity())?;
        }
        Ok(())
    }
}

fn merge_into(b: &mut Body, extra: &Inertia) {
    let mine = Inertia {
        mass: b.mass,
        com: b.com,
        icom: b.inertia_com,
    };
    let m = mine.merged(extra);
    b.mass = m.mass;
    b.com = m.com;
    b.inertia_com = m.icom;
}

/// For each `<link>` element, whether it contains an `<inertial>` child. urdf-rs defaults a
/// missing `<inertial>` to zero mass, which would silently turn a forgotten inertia into a
/// massless link, so we look at the text ourselves (comments stripped; URDF links do not
/// nest).
fn links_with_inertial(s: &str) -> HashMap<String, bool> {
    let mut text = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(a) = rest.find("<!--") {
        text.push_str(&rest[..a]);
        match rest[a..].find("-->") {
            Some(b) => rest = &rest[a + b + 3..],
            None => {
                rest = "";
            }
        }
    }
    text.push_str(rest);
    let is_tag = |t: &str, name: &str| {
        t.strip_prefix(name)
            .and_then(|r| r.chars().next())
            .is_some_and(|c| c.is_whitespace() || c == '>' || c == '/')
    };
    let mut out = HashMap::new();
    let mut pos = 0;
    while let Some(off) = text[pos..].find("<link") {
        let start = pos + off;
        pos = start + 5;
        if !is_tag(&text[start..], "<link") {
            continue;
        }
        // End of the start tag, honouring quotes.
        let mut quote = None;
        let mut end = None;
        for (k, c) in text[start..].char_indices() {
            match (quote, c) {
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '>') => {
                    end = Some(start + k);
                    break;
                }
                _ => {}
            }
        }
        let Some(end) = end else { break };
        let tag = &text[start..end];
        let Some(name) = attribute(tag, "name") else {
            continue;
        };
        let has = if tag.ends_with('/') {
            false
        } else {
            let close = text[end..].find("</link").map_or(text.len(), |c| end + c);
            let body = &text[end..close];
            body.match_indices("<inertial")
                .any(|(k, _)| is_tag(&body[k..], "<inertial"))
        };
        out.insert(name, has);
        pos = end;
    }
    out
}

/// The value of attribute `key` in a start tag.
fn attribute(tag: &str, key: &str) -> Option<String> {
    let mut rest = tag;
    while let Some(k) = rest.find(key) {
        let before_ok = rest[..k]
            .chars()
            .next_back()
            .is_some_and(char::is_whitespace);
        let after = rest[k + key.len()..].trim_start();
        if before_ok && let Some(after) = after.strip_prefix('=') {
            let after = after.trim_start();
            let q = after.chars().next()?;
            if q == '"' || q == '\'' {
                let v = &after[1..];
                return v.find(q).map(|e| v[..e].to_string());
            }
        }
        rest = &rest[k + key.len()..];
    }
    None
}
