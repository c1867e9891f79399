//! The switching bounds of Veer & Poulakakis (Section III) for quadratic Lyapunov functions,
//! computed in floating point and then certified with exact rational hints.
//!
//! * `ω_pq(κ) = max{V_q(z) : V_p(z) ≤ κ}` — a trust-region problem. In coordinates
//!   `y = R(z − z*_p)` (`P_p = RᵀR`) the constraint is `|y|² ≤ κ` and `V_q = yᵀAy + 2bᵀy + c₀`;
//!   the maximiser satisfies `(νI − A)y = b`, `|y|² = κ`, `ν ≥ λ_max(A)`, i.e. the *secular
//!   equation* `Σ βᵢ²/(ν − aᵢ)² = κ` in the eigenbasis of `A`, solved by bisection. The value is
//!   `c₀ + νκ + Σ βᵢ²/(ν − aᵢ)`. The exact certificate is the S-lemma pair `(τ, t)` with `τ` a
//!   rational just above `ν` and `t` the smallest value that makes the kernel's matrix PSD,
//!   computed exactly by a Schur complement and rounded up to a short rational.
//! * `μ = ω/κ`; `r*` the largest level with `M(r*) ⊂ ∩ int B_p`; `N̄0 = ⌊ln(r*/ω)/ln μ⌋`;
//!   `N̄a = ln μ / ln(ε/λ)` rounded up to a rational `a/100`; `δ` from `L_p ≥ λ_max(P_p)`.
//!
//! Nothing here is trusted: every number that matters is re-checked by
//! `safeswitch_kernel::check_switching`.

use crate::rational::{simplest_in_interval, simplest_within, to_f64};
use nalgebra::{DMatrix, DVector};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use safeswitch_kernel as kernel;
use safeswitch_kernel::PairBound;

type Q = BigRational;

/// A primitive's Lyapunov function `V(z) = (z − center)ᵀ P (z − center)`, exact and float.
#[derive(Clone, Debug)]
pub struct Lyapunov {
    pub center: Vec<Q>,
    pub matrix: Vec<Vec<Q>>,
    center_f: DVector<f64>,
    matrix_f: DMatrix<f64>,
}

impl Lyapunov {
    pub fn new(center: Vec<Q>, matrix: Vec<Vec<Q>>) -> Self {
        let n = center.len();
        let center_f = DVector::from_fn(n, |i, _| to_f64(&center[i]));
        let matrix_f = DMatrix::from_fn(n, n, |i, j| to_f64(&matrix[i][j]));
        Lyapunov {
            center,
            matrix,
            center_f,
            matrix_f,
        }
    }

    pub fn eval_f(&self, z: &[f64]) -> f64 {
        let d = DVector::from_fn(z.len(), |i, _| z[i] - self.center_f[i]);
        (d.transpose() * &self.matrix_f * &d)[(0, 0)]
    }

    pub fn center_f(&self) -> &DVector<f64> {
        &self.center_f
    }

    pub fn matrix_f(&self) -> &DMatrix<f64> {
        &self.matrix_f
    }

    pub fn lambda_max_f(&self) -> f64 {
        self.matrix_f
            .symmetric_eigenvalues()
            .iter()
            .copied()
            .fold(f64::MIN, f64::max)
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoundsError {
    #[error("{0}")]
    Numerical(String),
    #[error(
        "no level r > 0 has M(r) inside every basin's interior (the fixed points lie outside some basin)"
    )]
    NoNesting,
    #[error(
        "nesting fails for κ = {kappa}: μ·ω = {reach:.6e} exceeds r* = {r_star:.6e}, so no chatter bound N̄0 ≥ 1 exists; choose a smaller κ"
    )]
    NoChatterBound {
        kappa: String,
        reach: f64,
        r_star: f64,
    },
    #[error(
        "no κ in (0, min c_p] meets the switching target (a chatter bound N̄0 ≥ 1, or for every-stride switching λμ < 1 and ω < r*; r* = {r_star:.6e}): the fixed points are too far apart for these basins"
    )]
    NoKappa { r_star: f64 },
    #[error(
        "every-stride switching fails for κ = {kappa}: it needs λμ < 1 and ω < r*, but λμ = {lambda_mu:.6} and ω = {omega:.6e}, r* = {r_star:.6e}; use a faster decay λ, or switching = \"max-chatter\""
    )]
    NoEveryStride {
        kappa: String,
        lambda_mu: f64,
        omega: f64,
        r_star: f64,
    },
    #[error("κ = {kappa} must satisfy 0 < κ ≤ min c_p = {min_level}")]
    KappaOutOfRange { kappa: String, min_level: String },
    #[error("ε = {epsilon} must satisfy λ = {lambda} < ε < 1")]
    EpsilonOutOfRange { epsilon: String, lambda: String },
    #[error("the exact check of {what} failed: {why}")]
    Certification { what: String, why: String },
}

/// Floating-point maximum of `V_q` over `{V_p ≤ level}` and the optimal multiplier ν.
pub fn omega_pair_float(
    vp: &Lyapunov,
    vq: &Lyapunov,
    level: f64,
) -> Result<(f64, f64), BoundsError> {
    let chol = vp
        .matrix_f
        .clone()
        .cholesky()
        .ok_or_else(|| BoundsError::Numerical("P_p is not positive definite".into()))?;
    // P_p = L Lᵀ, so R = Lᵀ and z − z_p = R⁻¹ y = L⁻ᵀ y.
    let l = chol.l();
    let linv = l
        .clone()
        .try_inverse()
        .ok_or_else(|| BoundsError::Numerical("singular Cholesky factor".into()))?;
    let rinv = linv.transpose(); // R⁻¹ = L⁻ᵀ
    let a = rinv.transpose() * &vq.matrix_f * &rinv;
    let a = (&a + a.transpose()) * 0.5;
    let d = &vp.center_f - &vq.center_f;
    let b = rinv.transpose() * &vq.matrix_f * &d;
    let c0 = (d.transpose() * &vq.matrix_f * &d)[(0, 0)];
    let eig = a.symmetric_eigen();
    let beta = eig.eigenvectors.transpose() * &b;
    let avals: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    let amax = avals.iter().copied().fold(f64::MIN, f64::max);
    let bnorm = beta.norm();
    let secular = |nu: f64| -> f64 {
        avals
            .iter()
            .zip(beta.iter())
            .map(|(ai, bi)| bi * bi / ((nu - ai) * (nu - ai)))
            .sum::<f64>()
            - level
    };
    let value = |nu: f64| -> f64 {
        c0 + nu * level
            + avals
                .iter()
                .zip(beta.iter())
                .map(|(ai, bi)| if nu > *ai { bi * bi / (nu - ai) } else { 0.0 })
                .sum::<f64>()
    };
    let scale = amax.abs().max(1e-300);
    // Hard case: the secular function stays below zero down to λ_max(A).
    let nu_floor = amax + 1e-15 * scale;
    if bnorm == 0.0 || secular(nu_floor) <= 0.0 {
        return Ok((value(nu_floor), nu_floor));
    }
    let (mut lo, mut hi) = (nu_floor, amax + bnorm / level.sqrt() + 1e-12 * scale);
    for _ in 0..400 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if secular(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok((value(hi), hi))
}

/// Solves `A x = b` exactly (Gaussian elimination with nonzero pivoting); `None` if singular.
#[allow(clippy::needless_range_loop)] // rows k and i of one matrix are read and written together
fn solve_exact(a: &[Vec<Q>], b: &[Q]) -> Option<Vec<Q>> {
    let n = b.len();
    let mut m: Vec<Vec<Q>> = a
        .iter()
        .zip(b)
        .map(|(row, bi)| {
            let mut r = row.clone();
            r.push(bi.clone());
            r
        })
        .collect();
    for k in 0..n {
        let piv = (k..n).find(|&i| !m[i][k].is_zero())?;
        m.swap(k, piv);
        for i in (k + 1)..n {
            if m[i][k].is_zero() {
                continue;
            }
            let f = &m[i][k] / &m[k][k];
            for j in k..=n {
                let sub = &f * &m[k][j];
                m[i][j] -= sub;
            }
        }
    }
    let mut x = vec![Q::zero(); n];
    for k in (0..n).rev() {
        let mut s = m[k][n].clone();
        for j in (k + 1)..n {
            s -= &m[k][j] * &x[j];
        }
        x[k] = s / &m[k][k];
    }
    Some(x)
}

fn quad_at(m: &[Vec<Q>], u: &[Q]) -> Q {
    let mut s = Q::zero();
    for (i, row) in m.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            s += x * &u[i] * &u[j];
        }
    }
    s
}

/// The smallest `t` for which the S-lemma matrix with multiplier `τ` is PSD, when
/// `τP_p − P_q ≻ 0` (exact): `t = hᵀ(τP_p − P_q)⁻¹h + τ·level − τ z_pᵀP_pz_p + z_qᵀP_qz_q`.
fn s_lemma_t(vp: &Lyapunov, vq: &Lyapunov, level: &Q, tau: &Q) -> Option<Q> {
    let n = vp.center.len();
    let a: Vec<Vec<Q>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| tau * &vp.matrix[i][j] - &vq.matrix[i][j])
                .collect()
        })
        .collect();
    kernel::check_pd(&a).ok()?;
    let h: Vec<Q> = (0..n)
        .map(|i| {
            (0..n).fold(Q::zero(), |s, j| {
                s + &vq.matrix[i][j] * &vq.center[j] - tau * &vp.matrix[i][j] * &vp.center[j]
            })
        })
        .collect();
    let x = solve_exact(&a, &h)?;
    let hax = h.iter().zip(&x).fold(Q::zero(), |s, (hi, xi)| s + hi * xi);
    Some(
        hax + tau * level - tau * quad_at(&vp.matrix, &vp.center) + quad_at(&vq.matrix, &vq.center),
    )
}

/// A certified upper bound `t ≥ ω_pq(level)` with its multiplier, and the float value of
/// `ω_pq(level)` (the exact maximum up to floating-point error).
pub fn certify_pair(
    p: usize,
    q: usize,
    vs: &[Lyapunov],
    level: &Q,
) -> Result<(PairBound, f64), BoundsError> {
    let (vp, vq) = (&vs[p], &vs[q]);
    if p == q || (vp.center == vq.center && vp.matrix == vq.matrix) {
        // ω_pp(level) = level, certified by τ = 1, t = level.
        return Ok((
            PairBound {
                p,
                q,
                t: level.clone(),
                tau: Q::one(),
            },
            to_f64(level),
        ));
    }
    let (value, nu) = omega_pair_float(vp, vq, to_f64(level))?;
    for widen in [1e-13, 1e-11, 1e-9, 1e-7, 1e-5, 1e-3] {
        let target = nu * (1.0 + widen) + widen * 1e-12;
        let Some(tau) = simplest_within(target * (1.0 + 0.5 * widen), 0.25 * widen * target.abs())
        else {
            continue;
        };
        let Some(t_min) = s_lemma_t(vp, vq, level, &tau) else {
            continue;
        };
        // Round up to a short rational within a relative 1e-13.
        let slack = t_min.abs() * Q::new(BigInt::one(), BigInt::from(10u64.pow(13)));
        let t = simplest_in_interval(&t_min, &(&t_min + slack));
        let bound = PairBound { p, q, t, tau };
        let quads = (
            kernel::switching::Quadratic {
                center: &vp.center,
                matrix: &vp.matrix,
            },
            kernel::switching::Quadratic {
                center: &vq.center,
                matrix: &vq.matrix,
            },
        );
        if kernel::switching::check_pair_bound(
            "pair",
            &quads.0,
            &quads.1,
            level,
            &bound,
            &Default::default(),
        )
        .is_ok()
        {
            return Ok((bound, value));
        }
    }
    Err(BoundsError::Certification {
        what: format!("the S-lemma bound for pair ({p}, {q})"),
        why: "no multiplier τ near the optimal ν made τP_p − P_q positive definite".into(),
    })
}

/// ω(level) = max over all ordered pairs, in floating point.
pub fn omega_float(vs: &[Lyapunov], level: f64) -> Result<f64, BoundsError> {
    let mut w = level;
    for p in 0..vs.len() {
        for q in 0..vs.len() {
            if p != q {
                w = w.max(omega_pair_float(&vs[p], &vs[q], level)?.0);
            }
        }
    }
    Ok(w)
}

/// The largest `r` with `max_p,q ω_pq(r) < c_q` (floating point, bisection).
pub fn r_star_float(vs: &[Lyapunov], levels: &[f64]) -> Result<f64, BoundsError> {
    let inside = |r: f64| -> Result<bool, BoundsError> {
        for p in 0..vs.len() {
            for (q, &cq) in levels.iter().enumerate() {
                let w = if p == q {
                    r
                } else {
                    omega_pair_float(&vs[p], &vs[q], r)?.0
                };
                if w >= cq {
                    return Ok(false);
                }
            }
        }
        Ok(true)
    };
    let cmin = levels.iter().copied().fold(f64::INFINITY, f64::min);
    let tiny = cmin * 1e-12;
    if !inside(tiny)? {
        return Err(BoundsError::NoNesting);
    }
    let (mut lo, mut hi) = (tiny, cmin);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if hi - lo <= 1e-13 * hi {
            break;
        }
        if inside(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// Rational upper bound `L ≥ λ_max(P)` (checked: `L·I − P ⪰ 0`).
pub fn lambda_max_bound(v: &Lyapunov) -> Result<Q, BoundsError> {
    let lm = v.lambda_max_f();
    for rel in [1e-12, 1e-9, 1e-6, 1e-3] {
        let target = lm * (1.0 + rel);
        let Some(l) = simplest_within(target * (1.0 + rel), rel * target) else {
            continue;
        };
        let n = v.matrix.len();
        let m: Vec<Vec<Q>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        if i == j {
                            &l - &v.matrix[i][j]
                        } else {
                            -v.matrix[i][j].clone()
                        }
                    })
                    .collect()
            })
            .collect();
        if kernel::check_psd(&m).is_ok() {
            return Ok(l);
        }
    }
    Err(BoundsError::Certification {
        what: "an upper bound on λ_max(P)".into(),
        why: "no rational bound near the float eigenvalue passed L·I − P ⪰ 0".into(),
    })
}

/// Rational `s ≥ √x` for `x ≥ 0` (checked by squaring), within a relative 1e-12.
pub fn sqrt_upper(x: &Q) -> Q {
    if !x.is_positive() {
        return Q::zero();
    }
    let f = to_f64(x).sqrt();
    for rel in [1e-13, 1e-10, 1e-6, 1e-2] {
        let target = f * (1.0 + rel);
        if let Some(s) = simplest_within(target * (1.0 + rel), rel * target)
            && &(&s * &s) >= x
        {
            return s;
        }
    }
    // Newton's iteration from above stays above √x (AM–GM) and converges quadratically.
    let two = Q::from_integer(BigInt::from(2));
    let mut s = (x + Q::one()) / &two;
    for _ in 0..6 {
        s = (&s + x / &s) / &two;
    }
    s
}

/// Proposition-1-style closed-form upper bound on `ω_pq(level)` (a cross-check, never
/// certified): for `V_p(z) ≤ level`, the triangle inequality in the `P_q` norm gives
/// `√V_q(z) ≤ ‖z − z_p‖_{P_q} + ‖z_p − z_q‖_{P_q} ≤ √(γ·level) + √V_q(z_p)` with
/// `γ = λ_max(P_p⁻¹P_q)`, the largest generalised eigenvalue.
pub fn omega_pair_closed_form(vp: &Lyapunov, vq: &Lyapunov, level: f64) -> Option<f64> {
    let l = vp.matrix_f.clone().cholesky()?.l();
    let linv = l.try_inverse()?;
    let m = &linv * &vq.matrix_f * linv.transpose();
    let m = (&m + m.transpose()) * 0.5;
    let gamma = m
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(f64::MIN, f64::max);
    let zp: Vec<f64> = vp.center_f.iter().copied().collect();
    Some(((gamma * level).sqrt() + vq.eval_f(&zp).sqrt()).powi(2))
}

/// The closed-form bound on μ(κ) = max_pq ω_pq(κ)/κ (cross-check).
pub fn mu_closed_form(vs: &[Lyapunov], kappa: f64) -> Option<f64> {
    let mut w = kappa;
    for p in 0..vs.len() {
        for q in 0..vs.len() {
            if p != q {
                w = w.max(omega_pair_closed_form(&vs[p], &vs[q], kappa)?);
            }
        }
    }
    Some(w / kappa)
}
