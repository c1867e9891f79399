//! Virtual constraints `y = q_a − h(θ)` for the seven actuated joints, with the post-impact
//! correction that makes the two-DOF zero dynamics hybrid-invariant.
//!
//! The phase is the stance tibia's pitch, `θ = q2`, normalised to `s = (θ − θ⁺)/(θ⁻ − θ⁺)`.
//! Every step (left or right, of any gait) starts at the common post-impact posture
//! (`s = 0`) and ends at the common pre-impact posture (`s = 1`) with the common end slope
//! `dq_a/dθ`, so the switching surface restricted to the zero dynamics, `S ∩ Z`, is the same
//! set for every primitive (property (ii) of the paper).
//!
//! **Post-impact correction.** The impact map sends `S ∩ Z` to a state whose velocity is in
//! general not tangent to `Z`: with two passive joints `ẏ⁺ ≠ 0`. The step's constraint is
//! therefore `h = h_d + h_c`, where
//! `h_c(θ) = y⁺·f₀(σ) + (ẏ⁺/θ̇⁺)·Δ_c·f₁(σ)`, `σ = (θ − θ⁺)/Δ_c`, `Δ_c = s_c(θ⁻ − θ⁺)`,
//! `f₀ = (1−σ)³(1+3σ)`, `f₁ = σ(1−σ)³`, and `h_c = 0` for `σ ≥ 1`. Then `y(θ⁺) = ẏ(θ⁺) = 0` for
//! the actual post-impact state, `h_c` is C² at `σ = 1` (triple root), and it has vanished by
//! `s_c` (mid-step): the pre-impact state is again on `S ∩ Z`.

use super::bezier::bezier;

/// Number of actuated joints (q3 … q9).
pub const NA: usize = 7;
/// Degree of the Bézier virtual constraints.
pub const DEGREE: usize = 6;
/// Fraction of the step over which the post-impact correction decays to zero.
pub const CORRECTION_SPAN: f64 = 0.5;

/// The nominal constraints of one step: `alpha[j]` are the Bézier coefficients of joint
/// `q_{3+j}`, over `θ ∈ [θ⁺, θ⁻]`.
#[derive(Clone, Debug, PartialEq)]
pub struct StepConstraints {
    pub alpha: [[f64; DEGREE + 1]; NA],
    pub theta_plus: f64,
    pub theta_minus: f64,
}

/// The correction of one step, fixed at the impact that starts it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Correction {
    /// `y⁺ = q_a⁺ − h_d(θ⁺)`.
    pub y0: [f64; NA],
    /// `dy/dθ` at the start: `ẏ⁺/θ̇⁺`.
    pub v0: [f64; NA],
}

/// `h(θ)`, `h'(θ)`, `h''(θ)` (derivatives with respect to θ) for all actuated joints.
#[derive(Clone, Copy, Debug, Default)]
pub struct ConstraintValue {
    pub h: [f64; NA],
    pub dh: [f64; NA],
    pub ddh: [f64; NA],
    /// Normalised phase s.
    pub s: f64,
}

impl StepConstraints {
    pub fn span(&self) -> f64 {
        self.theta_minus - self.theta_plus
    }

    pub fn phase(&self, theta: f64) -> f64 {
        (theta - self.theta_plus) / self.span()
    }

    /// The nominal `h_d` and its θ-derivatives.
    pub fn nominal(&self, theta: f64) -> ConstraintValue {
        let span = self.span();
        let s = self.phase(theta);
        let mut out = ConstraintValue {
            s,
            ..Default::default()
        };
        for j in 0..NA {
            let (v, d, dd) = bezier(&self.alpha[j], s);
            out.h[j] = v;
            out.dh[j] = d / span;
            out.ddh[j] = dd / (span * span);
        }
        out
    }

    /// `h = h_d + h_c` and its θ-derivatives.
    pub fn eval(&self, theta: f64, corr: &Correction) -> ConstraintValue {
        let mut out = self.nominal(theta);
        let dc = CORRECTION_SPAN * self.span();
        let sigma = (theta - self.theta_plus) / dc;
        if sigma < 1.0 {
            let w = 1.0 - sigma;
            let f0 = w * w * w * (1.0 + 3.0 * sigma);
            let f0d = -12.0 * sigma * w * w / dc;
            let f0dd = -12.0 * w * (1.0 - 3.0 * sigma) / (dc * dc);
            let f1 = sigma * w * w * w * dc;
            let f1d = w * w * (1.0 - 4.0 * sigma);
            let f1dd = 6.0 * w * (2.0 * sigma - 1.0) / dc;
            for j in 0..NA {
                out.h[j] += corr.y0[j] * f0 + corr.v0[j] * f1;
                out.dh[j] += corr.y0[j] * f0d + corr.v0[j] * f1d;
                out.ddh[j] += corr.y0[j] * f0dd + corr.v0[j] * f1dd;
            }
        }
        out
    }

    /// The correction that puts the actual post-impact state `(q⁺, q̇⁺)` on this step's
    /// constraint surface, or `None` when the phase is not advancing (`θ̇⁺ ≤ 0`).
    pub fn correction_for(&self, q: &[f64; 9], qd: &[f64; 9]) -> Option<Correction> {
        let theta = q[1];
        let theta_dot = qd[1];
        if theta_dot.is_nan() || theta_dot <= 0.0 {
            return None;
        }
        let nom = self.nominal(theta);
        let mut c = Correction::default();
        for j in 0..NA {
            c.y0[j] = q[2 + j] - nom.h[j];
            c.v0[j] = qd[2 + j] / theta_dot - nom.dh[j];
        }
        Some(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> StepConstraints {
        let mut alpha = [[0.0; DEGREE + 1]; NA];
        for (j, row) in alpha.iter_mut().enumerate() {
            for (k, a) in row.iter_mut().enumerate() {
                *a = 0.1 * j as f64 + 0.05 * (k as f64).sin();
            }
        }
        StepConstraints {
            alpha,
            theta_plus: -0.2,
            theta_minus: 0.3,
        }
    }

    #[test]
    fn correction_matches_the_post_impact_state_and_vanishes_by_mid_step() {
        let c = sample();
        let mut q = [0.0; 9];
        let mut qd = [0.0; 9];
        q[1] = c.theta_plus;
        qd[1] = 1.3;
        for j in 0..NA {
            q[2 + j] = c.alpha[j][0] + 0.01 * (j as f64 - 3.0);
            qd[2 + j] = 0.4 - 0.1 * j as f64;
        }
        let corr = c.correction_for(&q, &qd).expect("phase advances");
        let v = c.eval(c.theta_plus, &corr);
        for j in 0..NA {
            assert!((v.h[j] - q[2 + j]).abs() < 1e-14);
            assert!((v.dh[j] * qd[1] - qd[2 + j]).abs() < 1e-13);
        }
        let mid = c.theta_plus + CORRECTION_SPAN * c.span();
        let (a, b) = (c.eval(mid, &corr), c.nominal(mid));
        for j in 0..NA {
            assert!((a.h[j] - b.h[j]).abs() < 1e-14);
            assert!((a.dh[j] - b.dh[j]).abs() < 1e-12);
            assert!((a.ddh[j] - b.ddh[j]).abs() < 1e-9);
        }
        // the analytic θ-derivatives of the corrected constraint match finite differences
        for &th in &[-0.15, -0.1, 0.0] {
            let e = 1e-6;
            let (p, m, x) = (
                c.eval(th + e, &corr),
                c.eval(th - e, &corr),
                c.eval(th, &corr),
            );
            for j in 0..NA {
                assert!((x.dh[j] - (p.h[j] - m.h[j]) / (2.0 * e)).abs() < 1e-7);
                assert!((x.ddh[j] - (p.dh[j] - m.dh[j]) / (2.0 * e)).abs() < 1e-5);
            }
        }
        qd[1] = 0.0;
        assert!(c.correction_for(&q, &qd).is_none());
    }
}
