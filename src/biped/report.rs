//! What `safeswitch biped gaits|map|dynamics` print.

use super::gait::{FixedPoint, Gait, Limits, eigenvalues, fixed_point, jacobian, spectral_radius};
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
    /// Lowest swing-foot height over the middle 60 % of each step (m).
    pub min_mid_clearance: f64,
    /// The URDF effort limits of q3 … q9 (N·m).
    pub torque_limits: [f64; 7],
    /// Worst `|τ_q3| / (b · F_N)` over the stride: ≤ 1 while the centre of pressure stays
    /// under the foot of half-width b.
    pub worst_roll_ratio: f64,
    /// Smallest normal force as a share of body weight.
    pub min_normal_force_share: f64,
    /// Positive actuator work per weight and distance (mechanical cost of transport).
    pub cost_of_transport: f64,
    /// Spectral radius of the open-loop map (the gait without its event controller); equal to
    /// `spectral_radius` for a gait without one.
    pub open_loop_spectral_radius: f64,
    pub event_controlled: bool,
}

/// A physical limit a gait breaks, with the measured value and the bound.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Violation {
    pub what: String,
    pub value: f64,
    pub bound: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {:.4} (limit {:.4})",
            self.what, self.value, self.bound
        )
    }
}

impl GaitSummary {
    /// Every limit of `limits` (and the URDF efforts in `torque_limits`) this gait breaks.
    pub fn violations(&self, limits: &Limits) -> Vec<Violation> {
        let mut v = vec![];
        let mut check = |what: String, value: f64, bound: f64, upper: bool| {
            let ok = if upper {
                value <= bound
            } else {
                value >= bound
            };
            let bad = !ok; // NaN breaks every limit
            if bad {
                v.push(Violation { what, value, bound });
            }
        };
        for (j, (t, l)) in self
            .peak_torques
            .iter()
            .zip(&self.torque_limits)
            .enumerate()
        {
            check(format!("peak |τ| of q{} (N·m)", j + 3), *t, *l, true);
        }
        check("|τ_q3| / (b·F_N)".into(), self.worst_roll_ratio, 1.0, true);
        check(
            "normal force / body weight".into(),
            self.min_normal_force_share,
            limits.min_normal_force_share,
            false,
        );
        check(
            "friction ratio".into(),
            self.max_friction_ratio,
            limits.max_friction_ratio,
            true,
        );
        check(
            "mid-step swing-foot clearance (m)".into(),
            self.min_mid_clearance,
            limits.min_mid_clearance,
            false,
        );
        check(
            "closed-loop spectral radius".into(),
            self.spectral_radius,
            limits.max_spectral_radius,
            true,
        );
        v
    }

    pub fn from_fixed_point(
        name: &str,
        description: &str,
        fp: &FixedPoint,
        biped: &Biped,
        limits: &Limits,
    ) -> Self {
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
        let weight = biped.mass * super::dynamics::GRAVITY;
        let min_normal_force = fold(|r| r.min_normal_force, true);
        let work = s.steps[0].positive_work + s.steps[1].positive_work;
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
            min_normal_force,
            max_friction_ratio: fold(|r| r.max_friction_ratio, false),
            swing_clearance: fold(|r| r.max_swing_height, false),
            min_mid_clearance: fold(|r| r.min_mid_clearance, true),
            torque_limits: biped.effort_limits(),
            worst_roll_ratio: fold(|r| r.max_roll_cop, false) / limits.foot_half_width,
            min_normal_force_share: min_normal_force / weight,
            cost_of_transport: work / (weight * horizontal),
            open_loop_spectral_radius: fp.spectral_radius,
            event_controlled: false,
        }
    }
}

/// Refine the stored fixed point by Newton and summarise the gait (closed loop; the open-loop
/// spectral radius from the same gait without its event controller).
pub fn summarise(
    biped: &Biped,
    gait: &Gait,
    limits: &Limits,
    opts: &StepOptions,
) -> Result<GaitSummary, String> {
    let fp = fixed_point(biped, &gait.steps, gait.fixed_point, 1e-11, opts)
        .map_err(|e| format!("gait `{}`: {e}", gait.name))?;
    let mut s = GaitSummary::from_fixed_point(&gait.name, &gait.description, &fp, biped, limits);
    if gait.steps.control.is_some() {
        let open = jacobian(biped, &gait.open_loop(), fp.z, 1e-6, opts)
            .map_err(|e| format!("gait `{}` without its event controller: {e}", gait.name))?;
        s.open_loop_spectral_radius = spectral_radius(&open);
        s.event_controlled = true;
    }
    Ok(s)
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
