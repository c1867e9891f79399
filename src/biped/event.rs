//! Event-based (stride-to-stride) control of a gait.
//!
//! Once per stride, at the impact that starts it, a few interior Bézier coefficients of the
//! stride's two steps are moved by `a_k = K (z_k − z*)`, `z_k` the measured pre-impact
//! `(q̇1, q̇2)` (Chevallereau, Grizzle & Shih, IEEE T-RO 2009). Only the interior coefficients
//! `α₂ … α₄` move: the start posture and slope (`α₀`, `α₁`) are absorbed by the post-impact
//! correction anyway, and the end posture and slope (`α₅`, `α₆`) stay common to every gait, so
//! the zero dynamics stay hybrid-invariant and `S ∩ Z` is the same set for every primitive. At
//! `z*` the update vanishes: the closed loop has the open loop's periodic orbit, and its
//! Jacobian is `J + B K` with `B = ∂ρ/∂a`. The gain places the eigenvalues of `J + B K`
//! (`biped design`), and `ρ_p` *is* the closed-loop map everywhere: in the zero dynamics and
//! the full-order loop alike.

use super::constraints::{DEGREE, NA, StepConstraints};
use serde::{Deserialize, Serialize};

/// How an update parameter moves the interior coefficients (zero at both ends and at the
/// coefficients that fix the start slope and the common end slope).
pub const CONTROL_BUMP: [f64; DEGREE + 1] = [0.0, 0.0, 0.5, 1.0, 0.5, 0.0, 0.0];

/// A shape entry the event controller moves, as stored in the gait file: the
/// [`StepShape`](super::gait::StepShape)
/// field (`torso_pitch`, `swing_hip_roll`, …) and its multiplier on the stride's first and
/// second step (`[1, 1]` moves both alike, `[1, -1]` antisymmetrically).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlKnob {
    pub field: String,
    pub steps: [f64; 2],
}

/// The event controller as stored in the gait file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlEntry {
    pub knobs: Vec<ControlKnob>,
    /// One row per knob: `a_i = gain[i] · (z − z*)`.
    pub gain: Vec<[f64; 2]>,
    /// Smooth saturation of each update: `a_i = L tanh((K (z − z*))_i / L)` (rad). The
    /// linearisation at z* is the linear law's; far from z* no parameter moves by more than
    /// L, so the closed loop stays a gait of the robot on the whole sampled region. Absent:
    /// the linear law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<f64>,
    /// The eigenvalues the gain was designed to place (for the record; `biped gaits` reports
    /// the measured ones).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub placed: Vec<f64>,
}

/// The names of the [`StepShape`](super::gait::StepShape) fields a knob may move.
pub const FIELDS: [&str; 7] = [
    "ankle_roll",
    "stance_knee",
    "torso_pitch",
    "stance_hip_roll",
    "swing_hip_roll",
    "swing_hip_pitch",
    "swing_knee",
];

/// The per-joint amplitudes of a unit change of a shape field.
pub fn field_direction(field: &str) -> Option<[f64; NA]> {
    let i = FIELDS.iter().position(|f| *f == field)?;
    let mut v = [0.0; 7];
    v[i] = 1.0;
    let shape = super::design::vec_to_shape(&v);
    Some(shape.joint_bumps())
}

/// The event controller ready to run.
#[derive(Clone, Debug, PartialEq)]
pub struct EventLaw {
    pub z_star: [f64; 2],
    /// Per parameter and step, the per-joint amplitude of the [`CONTROL_BUMP`].
    pub directions: Vec<[[f64; NA]; 2]>,
    pub gain: Vec<[f64; 2]>,
    pub limit: Option<f64>,
}

impl EventLaw {
    pub fn from_entry(entry: &ControlEntry, z_star: [f64; 2]) -> Result<Self, String> {
        if entry.knobs.len() != entry.gain.len() {
            return Err(format!(
                "event control: {} knobs but {} gain rows",
                entry.knobs.len(),
                entry.gain.len()
            ));
        }
        let mut directions = Vec::with_capacity(entry.knobs.len());
        for k in &entry.knobs {
            let d = field_direction(&k.field).ok_or_else(|| {
                format!(
                    "event control: unknown knob `{}` (one of {})",
                    k.field,
                    FIELDS.join(", ")
                )
            })?;
            if !k.steps.iter().all(|x| x.is_finite()) {
                return Err(format!("event control: knob `{}` is not finite", k.field));
            }
            directions.push([d.map(|x| x * k.steps[0]), d.map(|x| x * k.steps[1])]);
        }
        if !entry.gain.iter().flatten().all(|x| x.is_finite()) {
            return Err("event control: the gain is not finite".into());
        }
        if let Some(l) = entry.limit
            && !(l.is_finite() && l > 0.0)
        {
            return Err(format!(
                "event control: limit {l} must be a positive number"
            ));
        }
        Ok(EventLaw {
            z_star,
            directions,
            gain: entry.gain.clone(),
            limit: entry.limit,
        })
    }

    /// `a = K (z − z*)`, smoothly saturated at the limit if there is one.
    pub fn parameters(&self, z: [f64; 2]) -> Vec<f64> {
        let dz = [z[0] - self.z_star[0], z[1] - self.z_star[1]];
        self.gain
            .iter()
            .map(|g| {
                let a = g[0] * dz[0] + g[1] * dz[1];
                match self.limit {
                    Some(l) => l * (a / l).tanh(),
                    None => a,
                }
            })
            .collect()
    }

    /// The stride's two steps with the parameters `a` applied.
    pub fn apply(&self, steps: &[StepConstraints; 2], a: &[f64]) -> [StepConstraints; 2] {
        let mut out = steps.clone();
        for (dir, &ai) in self.directions.iter().zip(a) {
            for (st, d) in out.iter_mut().zip(dir) {
                for (row, dj) in st.alpha.iter_mut().zip(d) {
                    for (c, b) in row.iter_mut().zip(CONTROL_BUMP) {
                        *c += ai * dj * b;
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_update_keeps_the_end_posture_and_slopes_and_vanishes_at_the_fixed_point() {
        let mut alpha = [[0.0; DEGREE + 1]; NA];
        for (j, row) in alpha.iter_mut().enumerate() {
            for (k, a) in row.iter_mut().enumerate() {
                *a = 0.1 * j as f64 - 0.03 * k as f64;
            }
        }
        let c = StepConstraints {
            alpha,
            theta_plus: -0.2,
            theta_minus: 0.3,
        };
        let law = EventLaw::from_entry(
            &ControlEntry {
                knobs: vec![
                    ControlKnob {
                        field: "torso_pitch".into(),
                        steps: [1.0, 1.0],
                    },
                    ControlKnob {
                        field: "swing_hip_roll".into(),
                        steps: [1.0, -1.0],
                    },
                ],
                gain: vec![[0.5, -1.0], [2.0, 0.25]],
                limit: None,
                placed: vec![],
            },
            [0.1, 1.2],
        )
        .unwrap();
        let steps = [c.clone(), c.clone()];
        assert_eq!(law.parameters([0.1, 1.2]), vec![0.0, 0.0]);
        let a = law.parameters([0.2, 1.0]);
        assert!((a[0] - (0.05 + 0.2)).abs() < 1e-15 && (a[1] - (0.2 - 0.05)).abs() < 1e-15);
        let moved = law.apply(&steps, &a);
        let mut changed = false;
        for (m, o) in moved.iter().zip(&steps) {
            for (rm, ro) in m.alpha.iter().zip(&o.alpha) {
                for k in [0, 1, DEGREE - 1, DEGREE] {
                    assert_eq!(rm[k], ro[k], "coefficient {k} must not move");
                }
                changed |= rm[3] != ro[3];
            }
        }
        assert!(changed);
        // the saturated law has the same slope at z* and never exceeds its limit
        let sat = EventLaw {
            limit: Some(0.1),
            ..law.clone()
        };
        let small = sat.parameters([0.1 + 1e-7, 1.2]);
        assert!((small[0] - 0.5e-7).abs() < 1e-15 && (small[1] - 2e-7).abs() < 1e-15);
        let far = sat.parameters([5.0, -3.0]);
        assert!(far.iter().all(|a| a.abs() <= 0.1) && far[0].abs() > 0.099);
        // antisymmetric knob: opposite on the two steps (joint q7 = swing hip roll, index 4)
        let d0 = moved[0].alpha[4][3] - c.alpha[4][3];
        let d1 = moved[1].alpha[4][3] - c.alpha[4][3];
        assert!((d0 + d1).abs() < 1e-15 && (d0 - a[1]).abs() < 1e-15);
        assert!(
            EventLaw::from_entry(
                &ControlEntry {
                    knobs: vec![ControlKnob {
                        field: "elbow".into(),
                        steps: [1.0, 1.0]
                    }],
                    gain: vec![[0.0, 0.0]],
                    limit: None,
                    placed: vec![]
                },
                [0.0, 0.0]
            )
            .unwrap_err()
            .contains("unknown knob `elbow`")
        );
    }
}
