//! What `safeswitch biped gaits|map|dynamics` print.

use super::gait::{FixedPoint, Gait, eigenvalues, fixed_point};
use super::model::Biped;
use super::stride::StepOptions;
use crate::rbd::{self, Workspace};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The engineer's summary of one gait at its fixed point.
#[derive(Clone, Debug, Serialize)]
pub struct GaitSummary {
    pub name: String,
    pub description: String,
    pub fixed_point: [f64; 2],
    /// ‖ρ(z*) − z*‖ at the refined fixed point.
    pub residual: f64,
    pub jacobian: [[f64; 2]; 2],
    /// Eigenvalues of the Jacobian, (re, im).
    pub eigenvalues: [(f64, f64); 2],
    pub spectral_radius: f64,
    pub heading_change_deg: f64,
    pub speed: f64,
    pub step_length: f64,
    pub stride_time: f64,
    /// Peak |u| per actuated joint over the stride (N·m), in joint order q3 … q9.
    pub peak_torques: [f64; 7],
    pub min_normal_force: f64,
    pub max_friction_ratio: f64,
    /// Highest swing-foot height over the stride (m).
    pub swing_clearance: f64,
    /// Lowest swing-foot height over the middle of each step (m).
    pub min_mid_clearance: f64,
}

impl GaitSummary {
    pub fn from_fixed_point(name: &str, description: &str, fp: &FixedPoint) -> Self {
        let s = &fp.stride;
        let mut peak = [0.0f64; 7];
        for st in &s.steps {
            for (p, t) in peak.iter_mut().zip(&st.peak_torque) {
                *p = p.max(*t);
            }
        }
        let fold = |f: fn(&super::stride::StepReport) -> f64, min: bool| {
            let (a, b) = (f(&s.steps[0]), f(&s.steps[1]));
            if min { a.min(b) } else { a.max(b) }
        };
        let horizontal = s.displacement.x.hypot(s.displacement.y);
        GaitSummary {
            name: name.to_string(),
            description: description.to_string(),
            fixed_point: fp.z,
            residual: fp.residual,
            jacobian: fp.jacobian,
            eigenvalues: eigenvalues(&fp.jacobian),
            spectral_radius: fp.spectral_radius,
            heading_change_deg: s.heading_change.to_degrees(),
            speed: horizontal / s.duration,
            step_length: 0.5 * (s.steps[0].step_length + s.steps[1].step_length),
            stride_time: s.duration,
            peak_torques: peak,
            min_normal_force: fold(|r| r.min_normal_force, true),
            max_friction_ratio: fold(|r| r.max_friction_ratio, false),
            swing_clearance: fold(|r| r.max_swing_height, false),
            min_mid_clearance: fold(|r| r.min_mid_clearance, true),
        }
    }
}

/// Refine the stored fixed point by Newton and summarise the gait.
pub fn summarise(biped: &Biped, gait: &Gait, opts: &StepOptions) -> Result<GaitSummary, String> {
    let fp = fixed_point(biped, &gait.steps, gait.fixed_point, 1e-11, opts)
        .map_err(|e| format!("gait `{}`: {e}", gait.name))?;
    Ok(GaitSummary::from_fixed_point(
        &gait.name,
        &gait.description,
        &fp,
    ))
}

/// `D(q)`, the bias `C(q, q̇) q̇ + G(q)`, `G(q)` and the joint order, for cross-checking the
/// model against another rigid-body library on the same URDF.
pub fn dynamics_json(
    model: &rbd::Model,
    q: &[f64],
    qd: &[f64],
) -> Result<serde_json::Value, String> {
    let n = model.dof();
    if q.len() != n || qd.len() != n {
        return Err(format!(
            "--q and --qd need {n} values each (joint order: {}), got {} and {}",
            model.joint_names().join(", "),
            q.len(),
            qd.len()
        ));
    }
    if !q.iter().chain(qd).all(|x| x.is_finite()) {
        return Err("--q and --qd must be finite numbers".into());
    }
    let mut ws = Workspace::<f64>::new(model);
    let qv = DVector::from_column_slice(q);
    let qdv = DVector::from_column_slice(qd);
    let mut d = DMatrix::zeros(n, n);
    rbd::mass_matrix(model, &qv, &mut ws, &mut d);
    let mut bias = DVector::zeros(n);
    rbd::bias(model, &qv, &qdv, &mut ws, &mut bias);
    let mut g = DVector::zeros(n);
    rbd::gravity_torques(model, &qv, &mut ws, &mut g);
    let bad: Vec<&str> = [
        ("the mass matrix D(q)", d.iter().all(|x| x.is_finite())),
        (
            "the bias C(q, q̇)q̇ + G(q)",
            bias.iter().all(|x| x.is_finite()),
        ),
        ("the gravity torques G(q)", g.iter().all(|x| x.is_finite())),
    ]
    .into_iter()
    .filter(|(_, ok)| !ok)
    .map(|(what, _)| what)
    .collect();
    if !bad.is_empty() {
        return Err(format!(
            "not finite at this --q/--qd: {} (overflow; give joint values of a physical size)",
            bad.join(" and ")
        ));
    }
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| d[(i, j)]).collect())
        .collect();
    Ok(serde_json::json!({
        "joints": model.joint_names(),
        "q": q,
        "qd": qd,
        "gravity": [0.0, 0.0, -9.81],
        "mass_matrix": rows,
        "bias": bias.as_slice(),
        "gravity_torques": g.as_slice(),
        "convention": "D(q) q̈ + bias = τ, bias = C(q, q̇) q̇ + G(q); root = stance foot, world frame X forward, Y left, Z up",
    }))
}
