//! The biped as a rigid-body tree, with what the gait code adds to a generic URDF model:
//! which bodies are the feet, knees and pelvis, the leg swap (relabelling) and the sagittal
//! mirror, and the rigid impact in extended coordinates.
//!
//! **Canonical coordinates.** Every step is simulated in the canonical model (left leg in
//! stance, `models/biped3d.urdf`). A right-stance step is the mirror image (`y ↦ −y`) of a
//! left-stance one, so after each impact the state is relabelled (legs swapped) and mirrored.
//! Under the mirror `S = diag(1, −1, 1)`, `S·R_x(c)·S = R_x(−c)`, `S·R_y(b)·S = R_y(b)`,
//! `S·R_z(a)·S = R_z(−a)`: joints about ±x or ±z change sign, joints about ±y do not.
//!
//! **Relabelling.** With the URDF's axes (stance knee and hip about −y and −x, swing joints
//! about +x and +y, all link frames with z pointing up the leg), the chain read from the other
//! foot has the same joint angles in swapped order: new (q4 … q9) = old (q9, q8, q7, q6, q5,
//! q4). The new stance ankle angles are the Z–Y–X Euler angles of the old swing tibia,
//! `R = R_z(q1) R_y(q2) R_x(q3)`. Velocities are the directional derivative of this map
//! (computed with dual numbers).

use crate::rbd::{self, Model, ModelError, Workspace};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix3xX, RealField, SMatrix, SVector, Vector3};
use num_dual::Dual64;
use std::path::Path;

/// The joint order the gait code relies on (the canonical URDF's order).
pub const JOINTS: [&str; 9] = [
    "stance_ankle_yaw",
    "stance_ankle_pitch",
    "stance_ankle_roll",
    "stance_knee",
    "stance_hip_pitch",
    "stance_hip_roll",
    "swing_hip_roll",
    "swing_hip_pitch",
    "swing_knee",
];

/// Joints whose axis is ±x or ±z: their angles change sign under the sagittal mirror.
pub const MIRRORED: [usize; 4] = [0, 2, 5, 6];

/// The canonical robot description shipped with safeswitch.
pub const BUILTIN_URDF: &str = include_str!("../../models/biped3d.urdf");

#[derive(Debug, thiserror::Error)]
pub enum BipedError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("the URDF is not the canonical 9-DOF biped: {0}")]
    Structure(String),
}

/// The robot and the bodies the gait code needs.
#[derive(Clone, Debug)]
pub struct Biped {
    pub model: Model,
    pub stance_tibia: usize,
    pub stance_femur: usize,
    pub torso: usize,
    pub swing_tibia: usize,
    /// The swing foot in the swing tibia's frame.
    pub foot: Vector3<f64>,
    /// The pelvis centre E (where the external force acts) in the torso frame.
    pub pelvis: Vector3<f64>,
    pub mass: f64,
}

impl Biped {
    /// The canonical biped (`models/biped3d.urdf`, compiled in).
    pub fn builtin() -> Self {
        Self::from_urdf_str(BUILTIN_URDF).expect("the built-in URDF is valid")
    }

    pub fn load(path: &Path) -> Result<Self, BipedError> {
        let text = crate::io::read_bounded_text(path, crate::io::MAX_MODEL_BYTES)
            .map_err(|e| BipedError::Structure(format!("cannot read {}: {e}", path.display())))?;
        Self::from_urdf_str(&text)
    }

    pub fn from_urdf_str(text: &str) -> Result<Self, BipedError> {
        let model = Model::from_urdf_str(text)?;
        if model.dof() != 9 {
            return Err(BipedError::Structure(format!(
                "{} joints, expected 9",
                model.dof()
            )));
        }
        for (i, want) in JOINTS.iter().enumerate() {
            if model.joint_names()[i] != *want {
                return Err(BipedError::Structure(format!(
                    "joint {} is `{}`, expected `{want}`",
                    i + 1,
                    model.joint_names()[i]
                )));
            }
        }
        let body = |name: &str| {
            model
                .body_index(name)
                .ok_or_else(|| BipedError::Structure(format!("no link `{name}`")))
        };
        let biped = Biped {
            stance_tibia: body("stance_tibia")?,
            stance_femur: body("stance_femur")?,
            torso: body("torso")?,
            swing_tibia: body("swing_tibia")?,
            foot: Vector3::new(0.0, 0.0, -0.40),
            pelvis: Vector3::new(0.0, -0.10, 0.0),
            mass: model.total_mass(),
            model,
        };
        biped.check_symmetry()?;
        Ok(biped)
    }

    /// The URDF `effort` limits of the actuated joints q3 … q9 (N·m); a joint without a limit
    /// (`effort` 0 or absent) is unlimited.
    pub fn effort_limits(&self) -> [f64; 7] {
        std::array::from_fn(|a| {
            let e = self.model.bodies[2 + a].effort;
            if e > 0.0 { e } else { f64::INFINITY }
        })
    }

    /// The relabelling assumes the leg-swap symmetry of the canonical URDF; check it on a
    /// generic posture: after relabel + mirror, every body must be where the mirror image of
    /// the original says (rigid motion of the whole robot), and the map is an involution.
    fn check_symmetry(&self) -> Result<(), BipedError> {
        let q = [0.3, 0.21, -0.07, 0.33, -0.12, 0.05, 0.09, -0.28, 0.41];
        let new = self.relabel(&q);
        let back = self.relabel(&new);
        let mut ws = Workspace::<f64>::new(&self.model);
        let foot = self.swing_foot_position(&q, &mut ws);
        let mirror = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        // old stance knee, seen from the new stance foot, mirrored
        let knee_old = self.body_point(&q, self.stance_femur, &Vector3::zeros(), &mut ws);
        let knee_new = self.body_point(&new, self.swing_tibia, &Vector3::zeros(), &mut ws);
        let pelvis_old = self.body_point(&q, self.torso, &self.pelvis, &mut ws);
        let pelvis_new = self.body_point(&new, self.torso, &self.pelvis, &mut ws);
        let err_knee = (mirror * (knee_old - foot) - knee_new).norm();
        let err_pelvis = (mirror * (pelvis_old - foot) - pelvis_new).norm();
        let err_back = q
            .iter()
            .zip(back.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if err_knee > 1e-9 || err_pelvis > 1e-9 || err_back > 1e-9 {
            return Err(BipedError::Structure(format!(
                "the legs are not mirror images with the frame convention of models/biped3d.urdf \
                 (knee mismatch {err_knee:.2e} m, pelvis {err_pelvis:.2e} m, relabel∘relabel {err_back:.2e})"
            )));
        }
        Ok(())
    }

    pub fn body_point<T: RealField + Copy>(
        &self,
        q: &[T; 9],
        body: usize,
        local: &Vector3<f64>,
        ws: &mut Workspace<T>,
    ) -> Vector3<T> {
        let qv = DVector::from_column_slice(q);
        rbd::point_position(&self.model, &qv, body, local, ws)
    }

    pub fn swing_foot_position<T: RealField + Copy>(
        &self,
        q: &[T; 9],
        ws: &mut Workspace<T>,
    ) -> Vector3<T> {
        self.body_point(q, self.swing_tibia, &self.foot, ws)
    }

    /// Relabel + mirror of a configuration (generic, so that dual numbers give velocities).
    pub fn relabel_generic<T: RealField + Copy>(
        &self,
        q: &[T; 9],
        ws: &mut Workspace<T>,
    ) -> [T; 9] {
        let qv = DVector::from_column_slice(q);
        rbd::forward_kinematics(&self.model, &qv, ws);
        let r = rbd::body_rotation(ws, self.swing_tibia);
        let yaw = r[(1, 0)].atan2(r[(0, 0)]);
        let pitch = (-r[(2, 0)]).atan2((r[(0, 0)] * r[(0, 0)] + r[(1, 0)] * r[(1, 0)]).sqrt());
        let roll = r[(2, 1)].atan2(r[(2, 2)]);
        let mut new = [yaw, pitch, roll, q[8], q[7], q[6], q[5], q[4], q[3]];
        for &i in &MIRRORED {
            new[i] = -new[i];
        }
        new
    }

    pub fn relabel(&self, q: &[f64; 9]) -> [f64; 9] {
        let mut ws = Workspace::<f64>::new(&self.model);
        self.relabel_generic(q, &mut ws)
    }

    /// Relabel + mirror of a state: positions and velocities.
    pub fn relabel_state(&self, q: &[f64; 9], qd: &[f64; 9]) -> ([f64; 9], [f64; 9]) {
        let mut ws = Workspace::<Dual64>::new(&self.model);
        let qq: [Dual64; 9] = std::array::from_fn(|i| Dual64::new(q[i], qd[i]));
        let new = self.relabel_generic(&qq, &mut ws);
        (
            std::array::from_fn(|i| new[i].re),
            std::array::from_fn(|i| new[i].eps),
        )
    }

    /// The rigid impact of the swing foot (extended coordinates, no slip, no rebound),
    /// followed by the relabelling and mirror.
    pub fn impact(&self, q: &[f64; 9], qd: &[f64; 9]) -> Result<Impact, String> {
        let m = &self.model;
        let mut ws = Workspace::<f64>::new(m);
        let qv = DVector::from_column_slice(q);
        let mut d = DMatrix::<f64>::zeros(9, 9);
        rbd::mass_matrix(m, &qv, &mut ws, &mut d);
        let mut jc = Matrix3xX::<f64>::zeros(9);
        rbd::com_jacobian(m, &qv, &mut ws, &mut jc);
        let mut jf = Matrix3xX::<f64>::zeros(9);
        rbd::point_jacobian(m, &qv, self.swing_tibia, &self.foot, &mut ws, &mut jf);
        let mass = self.mass;
        // [D_e  −E₂ᵀ; E₂  0] [q̇_e⁺; F] = [D_e q̇_e⁻; 0], D_e = [[m I, m J_c], [m J_cᵀ, D]].
        let mut a = SMatrix::<f64, 15, 15>::zeros();
        let mut de = SMatrix::<f64, 12, 12>::zeros();
        for i in 0..3 {
            de[(i, i)] = mass;
            for j in 0..9 {
                de[(i, 3 + j)] = mass * jc[(i, j)];
                de[(3 + j, i)] = mass * jc[(i, j)];
            }
        }
        for i in 0..9 {
            for j in 0..9 {
                de[(3 + i, 3 + j)] = d[(i, j)];
            }
        }
        for i in 0..12 {
            for j in 0..12 {
                a[(i, j)] = de[(i, j)];
            }
        }
        for i in 0..3 {
            // E₂ = [I₃, J_foot]
            a[(12 + i, i)] = 1.0;
            a[(i, 12 + i)] = -1.0;
            for j in 0..9 {
                a[(12 + i, 3 + j)] = jf[(i, j)];
                a[(3 + j, 12 + i)] = -jf[(i, j)];
            }
        }
        let mut qe = SVector::<f64, 12>::zeros();
        for j in 0..9 {
            qe[3 + j] = qd[j];
        }
        let top = de * qe;
        let mut rhs = SVector::<f64, 15>::zeros();
        for i in 0..12 {
            rhs[i] = top[i];
        }
        let sol = a
            .lu()
            .solve(&rhs)
            .ok_or_else(|| "the impact equations are singular".to_string())?;
        let liftoff = Vector3::new(sol[0], sol[1], sol[2]);
        let impulse = Vector3::new(sol[12], sol[13], sol[14]);
        let qd_plus: [f64; 9] = std::array::from_fn(|j| sol[3 + j]);
        let foot = self.swing_foot_position(q, &mut ws);
        let (q_new, qd_new) = self.relabel_state(q, &qd_plus);
        Ok(Impact {
            q: q_new,
            qd: qd_new,
            qd_plus,
            liftoff,
            impulse,
            foot,
        })
    }
}

/// The result of one impact.
#[derive(Clone, Debug)]
pub struct Impact {
    /// Post-impact configuration and velocity in canonical coordinates (relabelled, mirrored).
    pub q: [f64; 9],
    pub qd: [f64; 9],
    /// Post-impact joint velocity before relabelling (old coordinates).
    pub qd_plus: [f64; 9],
    /// Velocity of the old stance foot just after impact (old frame): it must lift off.
    pub liftoff: Vector3<f64>,
    /// Impulse the ground applies at the new stance foot (old frame), N·s.
    pub impulse: Vector3<f64>,
    /// The new stance foot in the old frame.
    pub foot: Vector3<f64>,
}

/// `S = diag(1, −1, 1)`.
pub fn mirror(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.y, v.z)
}
