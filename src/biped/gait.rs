//! Gaits: the common end-of-step posture, Bézier constraints from a few shape parameters,
//! the gait file (`models/biped3d-gaits.toml`), fixed points by Newton and the Jacobian of
//! the restricted Poincaré map.

use super::constraints::{DEGREE, NA, StepConstraints};
use super::dynamics::ConstantForce;
use super::event::{ControlEntry, EventLaw};
use super::model::Biped;
use super::stride::{Fell, GaitSteps, StepOptions, StrideOutcome, stride};
use crate::rbd::Workspace;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The parameters of the common pre-impact posture (rolls and yaw zero).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PostureParams {
    /// Stance tibia pitch at touchdown, θ⁻ (rad, positive = leaning forward).
    pub theta_minus: f64,
    /// Stance (rear) knee flexion at touchdown (rad).
    pub knee_stance: f64,
    /// Swing (front) knee flexion at touchdown (rad).
    pub knee_swing: f64,
    /// Torso pitch (rad, positive = leaning forward), held along the step.
    pub torso_pitch: f64,
    /// Swing-foot velocity at touchdown per unit of phase, forward and vertical (m/rad):
    /// fixes the common end slope of the swing hip and knee constraints, so that the foot
    /// comes down onto the ground rather than grazing it.
    pub landing_velocity: [f64; 2],
}

impl Default for PostureParams {
    fn default() -> Self {
        PostureParams {
            theta_minus: 0.30,
            knee_stance: 0.15,
            knee_swing: 0.10,
            torso_pitch: 0.25,
            landing_velocity: [0.0, -0.3],
        }
    }
}

/// The common end-of-step posture and its relabelled image, the start posture.
#[derive(Clone, Debug, PartialEq)]
pub struct Posture {
    pub params: PostureParams,
    pub q_end: [f64; 9],
    pub q_start: [f64; 9],
    /// Common end slope `dq_a/dθ` at touchdown.
    pub v_end: [f64; NA],
}

impl Posture {
    pub fn theta_plus(&self) -> f64 {
        self.q_start[1]
    }
    pub fn theta_minus(&self) -> f64 {
        self.q_end[1]
    }
}

/// Solve for the swing hip pitch that puts the front foot on the ground.
pub fn design_posture(biped: &Biped, p: &PostureParams) -> Result<Posture, String> {
    let mut ws = Workspace::<f64>::new(&biped.model);
    let build = |femur_pitch: f64| {
        [
            0.0,
            p.theta_minus,
            0.0,
            p.knee_stance,
            p.theta_minus - p.knee_stance - p.torso_pitch,
            0.0,
            0.0,
            femur_pitch - p.torso_pitch,
            p.knee_swing,
        ]
    };
    let mut height = |fp: f64| biped.swing_foot_position(&build(fp), &mut ws).z;
    let (mut lo, mut hi) = (-1.2f64, 0.0f64);
    let (hlo, hhi) = (height(lo), height(hi));
    if !(hlo > 0.0 && hhi < 0.0) {
        return Err(format!(
            "no touchdown posture: swing foot height {hlo:.3} m with the leg 1.2 rad forward, \
             {hhi:.3} m with it vertical (θ⁻ = {}, knees {} / {})",
            p.theta_minus, p.knee_stance, p.knee_swing
        ));
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid == lo || mid == hi {
            break;
        }
        if height(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let q_end = build(0.5 * (lo + hi));
    let q_start = biped.relabel(&q_end);
    if q_start[1] >= q_end[1] {
        return Err("the front leg is not ahead of the stance foot at touchdown".into());
    }
    // End slope: straight-line rates for all joints except the swing hip pitch and knee,
    // which are solved so that d(foot)/dθ has the requested forward and vertical parts.
    let span = q_end[1] - q_start[1];
    let mut v_end: [f64; NA] = std::array::from_fn(|j| (q_end[2 + j] - q_start[2 + j]) / span);
    let mut jac = nalgebra::Matrix3xX::<f64>::zeros(9);
    let qv = nalgebra::DVector::from_column_slice(&q_end);
    crate::rbd::point_jacobian(
        &biped.model,
        &qv,
        biped.swing_tibia,
        &biped.foot,
        &mut ws,
        &mut jac,
    );
    let rest = |r: usize, v: &[f64; NA]| {
        jac[(r, 1)] + (0..NA - 2).map(|a| jac[(r, 2 + a)] * v[a]).sum::<f64>()
    };
    let (bx, bz) = (
        p.landing_velocity[0] - rest(0, &v_end),
        p.landing_velocity[1] - rest(2, &v_end),
    );
    let (a11, a12, a21, a22) = (jac[(0, 7)], jac[(0, 8)], jac[(2, 7)], jac[(2, 8)]);
    let det = a11 * a22 - a12 * a21;
    if det.abs() < 1e-9 {
        return Err("the swing leg is singular at touchdown (straight knee?)".into());
    }
    v_end[5] = (bx * a22 - a12 * bz) / det;
    v_end[6] = (a11 * bz - a21 * bx) / det;
    Ok(Posture {
        params: *p,
        q_end,
        q_start,
        v_end,
    })
}

/// The shape of one step: amplitudes of a mid-step bump added to the straight-line
/// interpolation between the start and end postures. Semantic parameters, so that the
/// torso pitch is held unless `torso_pitch` asks otherwise.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepShape {
    pub ankle_roll: f64,
    pub stance_knee: f64,
    pub torso_pitch: f64,
    pub stance_hip_roll: f64,
    pub swing_hip_roll: f64,
    pub swing_hip_pitch: f64,
    pub swing_knee: f64,
    /// `dq_a/dθ` at the start of the step (sets the second Bézier coefficient). The design
    /// matches it to the post-impact velocity at the fixed point, so that the post-impact
    /// correction vanishes on the periodic orbit and is small near it; `None` keeps the
    /// straight-line rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_rate: Option<[f64; NA]>,
    /// Per-joint amplitudes (q3 … q9, joint coordinates) of a late bump that moves the last
    /// free coefficients (`α₃`, `α₄`): shapes the approach to touchdown (clearance, landing
    /// torques) without touching the common end posture or slope.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub late: [f64; NA],
}

fn is_zero(v: &[f64; NA]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

/// The bump profile over the Bézier coefficients: zero at the ends and at the
/// second-to-last coefficient, so that the end posture and end slope stay common.
const BUMP: [f64; DEGREE + 1] = [0.0, 0.5, 1.0, 1.0, 0.5, 0.0, 0.0];
/// The late bump's profile.
const LATE: [f64; DEGREE + 1] = [0.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0];

impl StepShape {
    /// The per-joint amplitudes of the mid-step bump.
    pub fn joint_bumps(&self) -> [f64; NA] {
        [
            self.ankle_roll,
            self.stance_knee,
            // q5: keep θ − q4 − q5 (the torso pitch) unless asked
            -self.stance_knee - self.torso_pitch,
            self.stance_hip_roll,
            self.swing_hip_roll,
            self.swing_hip_pitch,
            self.swing_knee,
        ]
    }
}

pub fn step_constraints(posture: &Posture, shape: &StepShape) -> StepConstraints {
    let mut alpha = [[0.0; DEGREE + 1]; NA];
    let bumps = shape.joint_bumps();
    for j in 0..NA {
        let (a0, am) = (posture.q_start[2 + j], posture.q_end[2 + j]);
        for (k, a) in alpha[j].iter_mut().enumerate() {
            *a = a0
                + (am - a0) * k as f64 / DEGREE as f64
                + bumps[j] * BUMP[k]
                + shape.late[j] * LATE[k];
        }
        if let Some(rate) = shape.start_rate {
            // b'(0) = M (α_1 − α_0) / span
            alpha[j][1] =
                a0 + rate[j] * (posture.theta_minus() - posture.theta_plus()) / DEGREE as f64;
        }
        // b'(1) = M (α_M − α_{M−1}) / span must equal the common end slope
        alpha[j][DEGREE - 1] =
            am - posture.v_end[j] * (posture.theta_minus() - posture.theta_plus()) / DEGREE as f64;
    }
    StepConstraints {
        alpha,
        theta_plus: posture.theta_plus(),
        theta_minus: posture.theta_minus(),
    }
}

/// A gait as stored: name, purpose, shape of each step, fixed point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitEntry {
    pub name: String,
    pub description: String,
    /// The stride's first and second step, each in canonical coordinates (from the unmirrored
    /// start of `stride`, the first is simulated mirrored: a right-stance step in the world).
    pub steps: [StepShape; 2],
    /// Fixed point z* = (q̇1, q̇2) at the pre-impact instant (rad/s).
    pub fixed_point: [f64; 2],
    /// The event-based controller (none: the open-loop HZD gait).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<ControlEntry>,
}

/// The physical limits every gait must respect on the whole stride (besides the URDF's
/// `effort` limits): model constants, stored in the gait file and asserted by the tests.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Half-width b of the stance foot (m): the ground supplies a roll moment only while the
    /// centre of pressure stays under the foot, `|τ_q3| ≤ b · F_N`.
    pub foot_half_width: f64,
    /// Lowest swing-foot height over the middle 60 % of each step (m).
    pub min_mid_clearance: f64,
    /// Largest tangential-to-normal force ratio at the stance foot.
    pub max_friction_ratio: f64,
    /// Smallest normal force as a share of body weight.
    pub min_normal_force_share: f64,
    /// Largest closed-loop spectral radius of the restricted Poincaré map.
    pub max_spectral_radius: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            foot_half_width: 0.05,
            min_mid_clearance: 0.02,
            max_friction_ratio: 0.6,
            min_normal_force_share: 0.2,
            max_spectral_radius: 0.3,
        }
    }
}

/// The gait file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitFile {
    /// How the file was produced.
    pub generated_by: String,
    #[serde(default)]
    pub limits: Limits,
    pub posture: PostureParams,
    #[serde(rename = "gait")]
    pub gaits: Vec<GaitEntry>,
    /// The design's turn-angle table: for each target heading change per stride, the best
    /// turning gait found and the limits it breaks (`biped design`).
    #[serde(default, rename = "turn", skip_serializing_if = "Vec::is_empty")]
    pub turn_table: Vec<super::design::TurnRow>,
}

/// A gait ready to simulate.
#[derive(Clone, Debug)]
pub struct Gait {
    pub name: String,
    pub description: String,
    pub shape: [StepShape; 2],
    pub steps: GaitSteps,
    pub fixed_point: [f64; 2],
}

impl Gait {
    /// The same gait without its event controller.
    pub fn open_loop(&self) -> GaitSteps {
        GaitSteps::open_loop(self.steps.steps.clone())
    }
}

/// The built-in gait file.
pub const BUILTIN_GAITS: &str = include_str!("../../models/biped3d-gaits.toml");

#[derive(Debug, thiserror::Error)]
pub enum GaitError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("gait file: {0}")]
    Toml(#[from] toml::de::Error),
    #[error("gait file: {0}")]
    Invalid(String),
}

impl GaitFile {
    pub fn parse(text: &str) -> Result<Self, GaitError> {
        let f: GaitFile = toml::from_str(text)?;
        let finite = |x: f64| x.is_finite();
        let p = &f.posture;
        if ![p.theta_minus, p.knee_stance, p.knee_swing, p.torso_pitch]
            .into_iter()
            .chain(p.landing_velocity)
            .all(finite)
        {
            return Err(GaitError::Invalid("posture has a non-finite number".into()));
        }
        if f.gaits.is_empty() {
            return Err(GaitError::Invalid("no [[gait]]".into()));
        }
        for g in &f.gaits {
            let s = &g.steps;
            let all = s
                .iter()
                .flat_map(|x| {
                    x.joint_bumps()
                        .into_iter()
                        .chain(x.late)
                        .chain(x.start_rate.unwrap_or_default())
                })
                .chain(g.fixed_point);
            if !all.into_iter().all(finite) {
                return Err(GaitError::Invalid(format!(
                    "gait `{}` has a non-finite number",
                    g.name
                )));
            }
        }
        Ok(f)
    }

    pub fn load(path: &Path) -> Result<Self, GaitError> {
        let text =
            crate::io::read_bounded_text(path, crate::io::MAX_MODEL_BYTES).map_err(|source| {
                GaitError::Io {
                    path: path.display().to_string(),
                    source,
                }
            })?;
        Self::parse(&text)
    }

    pub fn builtin() -> Self {
        Self::parse(BUILTIN_GAITS).expect("the built-in gait file is valid")
    }

    /// Build the gaits (constraints) on a robot.
    pub fn gaits(&self, biped: &Biped) -> Result<(Posture, Vec<Gait>), GaitError> {
        let posture = design_posture(biped, &self.posture).map_err(GaitError::Invalid)?;
        let gaits = self
            .gaits
            .iter()
            .map(|g| {
                let control = g
                    .control
                    .as_ref()
                    .map(|c| EventLaw::from_entry(c, g.fixed_point))
                    .transpose()
                    .map_err(|e| GaitError::Invalid(format!("gait `{}`: {e}", g.name)))?;
                Ok(Gait {
                    name: g.name.clone(),
                    description: g.description.clone(),
                    shape: g.steps,
                    steps: GaitSteps {
                        steps: [
                            step_constraints(&posture, &g.steps[0]),
                            step_constraints(&posture, &g.steps[1]),
                        ],
                        control,
                    },
                    fixed_point: g.fixed_point,
                })
            })
            .collect::<Result<Vec<_>, GaitError>>()?;
        Ok((posture, gaits))
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("gait files serialise")
    }
}

/// A 2×2 matrix, row-major.
pub type Mat2 = [[f64; 2]; 2];

/// Eigenvalues of a 2×2 matrix as (re, im) pairs.
pub fn eigenvalues(j: &Mat2) -> [(f64, f64); 2] {
    let tr = j[0][0] + j[1][1];
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let disc = tr * tr / 4.0 - det;
    if disc >= 0.0 {
        let r = disc.sqrt();
        [(tr / 2.0 + r, 0.0), (tr / 2.0 - r, 0.0)]
    } else {
        let r = (-disc).sqrt();
        [(tr / 2.0, r), (tr / 2.0, -r)]
    }
}

pub fn spectral_radius(j: &Mat2) -> f64 {
    eigenvalues(j)
        .iter()
        .map(|(re, im)| re.hypot(*im))
        .fold(0.0, f64::max)
}

/// The map without force, as a plain function (fails on a fall).
pub fn rho(
    biped: &Biped,
    gait: &GaitSteps,
    z: [f64; 2],
    opts: &StepOptions,
) -> Result<[f64; 2], Fell> {
    stride(biped, gait, z, &ConstantForce::default(), opts).map(|o| o.z)
}

/// Central-difference Jacobian of ρ at z (step `h` relative to |z|, at least `h`).
pub fn jacobian(
    biped: &Biped,
    gait: &GaitSteps,
    z: [f64; 2],
    h: f64,
    opts: &StepOptions,
) -> Result<Mat2, Fell> {
    crate::sampled::central_jacobian_of(|z| rho(biped, gait, z, opts), z, h)
}

/// A fixed point of ρ and what it says about the gait.
#[derive(Clone, Debug)]
pub struct FixedPoint {
    pub z: [f64; 2],
    pub residual: f64,
    pub jacobian: Mat2,
    pub spectral_radius: f64,
    pub iterations: usize,
    pub stride: StrideOutcome,
}

/// Newton on `ρ(z) − z = 0` from `z0` (finite-difference Jacobian), to `‖ρ(z) − z‖ < tol`.
pub fn fixed_point(
    biped: &Biped,
    gait: &GaitSteps,
    z0: [f64; 2],
    tol: f64,
    opts: &StepOptions,
) -> Result<FixedPoint, String> {
    // the shared Newton of every sampled library (the same arithmetic as `jacobian` here)
    let map = |z: [f64; 2]| rho(biped, gait, z, opts).map_err(|e| e.to_string());
    let n = crate::sampled::newton_fixed_point(&map, z0, tol, 1e-6)?;
    let mut detail = opts.clone();
    detail.detail = true;
    let stride =
        stride(biped, gait, n.z, &ConstantForce::default(), &detail).map_err(|e| e.to_string())?;
    Ok(FixedPoint {
        z: n.z,
        residual: n.residual,
        spectral_radius: spectral_radius(&n.jacobian),
        jacobian: n.jacobian,
        iterations: n.iterations,
        stride,
    })
}
