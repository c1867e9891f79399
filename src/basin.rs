//! Certified basins of attraction of a polynomial discrete-time map (a fitted restricted
//! Poincaré map) around an exact rational fixed point.
//!
//! With `x = z − z*`, `ρ̃(x) = ρ(x + z*) − z*` and `V(x) = xᵀPx`, the basin is
//! `B = {V ≤ c}` and the claim is `V(ρ̃(x)) ≤ λ V(x)` on `B`. The S-procedure certificate
//!
//! ```text
//!     λV − V∘ρ̃ − s·(c − V) = m(x)ᵀ Q m(x),   s = n(x)ᵀ S n(x),   Q ⪰ 0, S ⪰ 0
//! ```
//!
//! implies it: on `B`, `s ≥ 0` and `c − V ≥ 0`, so `λV − V∘ρ̃ ≥ 0`. Both sides vanish to second
//! order at `x = 0`, so `m` and `n` contain no constant monomial.
//!
//! The search: `P` from the discrete Lyapunov equation of the linearisation (or given), `λ`
//! between the linear decay rate and 1 (or given), then bisection on `c`, each step an SDP that
//! maximises the margin `τ` in `Q − τI ⪰ 0, S − τI ⪰ 0`; a level counts as feasible when
//! `τ > 0` by a clear amount. The final level is rounded down to a short rational, the SDP is
//! solved there, and its Gram matrices are rounded and projected (see [`crate::sos::round`])
//! until the exact kernel accepts the certificate; if none does, the level is lowered a little
//! and the rounding retried.

use crate::poly::{Polynomial, graded_basis};
use crate::rational::{simplest_within, to_f64};
use crate::sos::round::{
    gram_polynomial, kernel_basis, kernel_poly, project_onto_identity, round_symmetric,
};
use crate::sos::{Identity, Rounding, SolveError, SosProgram, rounding_schedule};
use nalgebra::DMatrix;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use safeswitch_kernel as kernel;

/// Options of the basin search; `Default` gives the automatic choices.
#[derive(Clone, Debug)]
pub struct BasinOptions {
    /// Decay factor λ ∈ (0, 1); default: halfway between the linear rate of `V` and 1.
    pub decay: Option<BigRational>,
    /// Lyapunov matrix `P`; default: the discrete Lyapunov solution `AᵀPA − P = −I`, scaled to
    /// largest eigenvalue 1.
    pub lyapunov: Option<Vec<Vec<BigRational>>>,
    /// Half-degree of the multiplier `s` (its basis has degrees `1..=k`); default `d − 1` for a
    /// map of degree `d`, which makes `s·V` as high in degree as `V∘ρ̃`.
    pub multiplier_half_degree: Option<u32>,
    /// Relative tolerance of the bisection on `c`.
    pub rel_tol: f64,
    /// Upper limit on bisection and bracketing steps together.
    pub max_steps: usize,
    /// Largest level to consider (e.g. the largest `{V ≤ c}` inside the region where a fitted
    /// map was sampled); `None`: no limit.
    pub max_level: Option<f64>,
    /// Half-widths of a box around the fixed point the basin must stay inside (the region
    /// where a fitted map was sampled): caps the level at `min_i w_i² / (P⁻¹)_ii`.
    pub within_box: Option<Vec<f64>>,
}

impl Default for BasinOptions {
    fn default() -> Self {
        BasinOptions {
            decay: None,
            lyapunov: None,
            multiplier_half_degree: None,
            rel_tol: 1e-5,
            max_steps: 80,
            max_level: None,
            within_box: None,
        }
    }
}

/// A certified basin and how the search went.
#[derive(Clone, Debug)]
pub struct Basin {
    /// The certificate, already accepted by [`kernel::check_basin`].
    pub certificate: kernel::BasinCertificate,
    /// Smallest level the search found infeasible (floating point; a hint, not a proof).
    pub float_upper_level: Option<f64>,
    /// Spectral radius of the Jacobian at the fixed point.
    pub spectral_radius: f64,
    /// `max V(Ax)/V(x)`, the decay rate of `V` under the linearisation.
    pub linear_decay: f64,
    /// SDPs solved.
    pub sdp_solves: usize,
}

impl Basin {
    pub fn level(&self) -> &BigRational {
        &self.certificate.level
    }
    pub fn decay(&self) -> &BigRational {
        &self.certificate.decay
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BasinError {
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    #[error(
        "the claimed fixed point is not one: component {component} of ρ(z*) − z* is {residual}"
    )]
    NotAFixedPoint { component: usize, residual: String },
    #[error(
        "the linearisation at the fixed point has spectral radius {spectral_radius:.6} ≥ 1: the primitive is not exponentially stable"
    )]
    Unstable { spectral_radius: f64 },
    #[error("the Lyapunov matrix P is not symmetric positive definite: {0}")]
    LyapunovNotPd(String),
    #[error("V is not a Lyapunov function of the linearisation: V(Ax)/V(x) reaches {0:.6} ≥ 1")]
    NotLyapunov(f64),
    #[error(
        "the decay λ = {decay} must satisfy {linear:.6} < λ < 1 (the linear rate of V is {linear:.6})"
    )]
    InvalidDecay { decay: String, linear: f64 },
    #[error(
        "no level c > {0:e} is certifiable: the SoS program is infeasible near the fixed point"
    )]
    NoBasin(f64),
    #[error("the SoS search failed: {0}")]
    Solve(#[from] SolveError),
    #[error("no rounded certificate passed the exact kernel (last failure: {0})")]
    RoundingFailed(String),
}

/// Checks dimensions and the exact fixed point; returns the shifted map `ρ̃`.
fn shifted_map(
    map: &[Polynomial<BigRational>],
    fixed_point: &[BigRational],
) -> Result<Vec<Polynomial<BigRational>>, BasinError> {
    let n = fixed_point.len();
    if n == 0 || map.len() != n {
        return Err(BasinError::Dimension(format!(
            "{} map components for a fixed point of dimension {n}",
            map.len()
        )));
    }
    if let Some((i, f)) = map.iter().enumerate().find(|(_, f)| f.nvars() != n) {
        return Err(BasinError::Dimension(format!(
            "map component {i} has {} variables, expected {n}",
            f.nvars()
        )));
    }
    let shift: Vec<Polynomial<BigRational>> = (0..n)
        .map(|i| Polynomial::var(n, i).add(&Polynomial::constant(n, fixed_point[i].clone())))
        .collect();
    let mut out = Vec::with_capacity(n);
    for (i, f) in map.iter().enumerate() {
        let residual = f.eval(fixed_point) - fixed_point[i].clone();
        if !residual.is_zero() {
            return Err(BasinError::NotAFixedPoint {
                component: i,
                residual: residual.to_string(),
            });
        }
        out.push(
            f.compose(&shift)
                .sub(&Polynomial::constant(n, fixed_point[i].clone())),
        );
    }
    Ok(out)
}

/// The Jacobian at 0 of a map with `ρ̃(0) = 0` (its linear coefficients).
fn jacobian(rho: &[Polynomial<BigRational>]) -> DMatrix<f64> {
    let n = rho.len();
    DMatrix::from_fn(n, n, |i, j| {
        to_f64(&rho[i].coeff(&crate::poly::Monomial::var(n, j)))
    })
}

fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    a.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// Solves `AᵀPA − P = −I` by the Kronecker form `(I − Aᵀ⊗Aᵀ) vec P = vec I`.
fn discrete_lyapunov(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let at = a.transpose();
    let k = at.kronecker(&at);
    let m = DMatrix::<f64>::identity(n * n, n * n) - k;
    let rhs =
        DMatrix::<f64>::identity(n, n).reshape_generic(nalgebra::Dyn(n * n), nalgebra::Const::<1>);
    let sol = m.lu().solve(&rhs)?;
    let p = sol.reshape_generic(nalgebra::Dyn(n), nalgebra::Dyn(n));
    Some((&p + p.transpose()) * 0.5)
}

fn to_dmatrix(p: &[Vec<BigRational>]) -> DMatrix<f64> {
    let n = p.len();
    DMatrix::from_fn(n, n, |i, j| to_f64(&p[i][j]))
}

/// `max_x xᵀAᵀPAx / xᵀPx`, the generalised eigenvalue of `(AᵀPA, P)`.
fn linear_decay_rate(a: &DMatrix<f64>, p: &DMatrix<f64>) -> Option<f64> {
    let l = p.clone().cholesky()?.l();
    let linv = l.clone().try_inverse()?;
    let m = &linv * a.transpose() * p * a * linv.transpose();
    let m = (&m + m.transpose()) * 0.5;
    Some(
        m.symmetric_eigenvalues()
            .iter()
            .copied()
            .fold(f64::MIN, f64::max),
    )
}

/// Everything that stays fixed across the bisection: exact and float forms of the target.
struct Problem {
    n: usize,
    lyapunov: Vec<Vec<BigRational>>,
    decay: BigRational,
    /// `V` and `λV − V∘ρ̃`, exactly.
    v: Polynomial<BigRational>,
    base: Polynomial<BigRational>,
    v_f: Polynomial<f64>,
    base_f: Polynomial<f64>,
    s_basis: Vec<crate::poly::Monomial>,
    q_basis: Vec<crate::poly::Monomial>,
    map: Vec<Polynomial<BigRational>>,
    fixed_point: Vec<BigRational>,
    /// Feasibility threshold on the margin τ.
    tau_min: f64,
}

struct LevelSolution {
    tau: f64,
    s: Option<Vec<Vec<f64>>>,
    q: Vec<Vec<f64>>,
}

impl Problem {
    /// Maximises the margin τ at level `c`.
    fn solve_level(&self, c: f64) -> Result<LevelSolution, SolveError> {
        let n = self.n;
        let mut prog = SosProgram::new(n);
        let tau = prog.scalar(None, Some(1.0));
        prog.set_margin(tau);
        prog.minimize(tau, -1.0);
        let mut gram_terms = Vec::new();
        let s = if self.s_basis.is_empty() {
            None
        } else {
            let s = prog.gram(self.s_basis.clone());
            // −s·(c − V) = s·(V − c)
            gram_terms.push((s, self.v_f.sub(&Polynomial::constant(n, c))));
            Some(s)
        };
        let q = prog.gram(self.q_basis.clone());
        gram_terms.push((q, Polynomial::constant(n, -1.0)));
        prog.add_identity(Identity {
            constant: self.base_f.clone(),
            scalar_terms: vec![],
            gram_terms,
        });
        let sol = prog.solve()?;
        Ok(LevelSolution {
            tau: sol.scalar(tau),
            s: s.map(|g| sol.gram(g).to_vec()),
            q: sol.gram(q).to_vec(),
        })
    }

    fn feasible(&self, c: f64, solves: &mut usize) -> Result<bool, SolveError> {
        *solves += 1;
        match self.solve_level(c) {
            Ok(sol) => Ok(sol.tau > self.tau_min),
            // A solver that cannot finish at this level is treated as "not certifiable here".
            Err(SolveError::Status { .. }) => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// Tries to produce a kernel-accepted certificate at the exact level `c`.
    fn certify_level(
        &self,
        c: &BigRational,
        solves: &mut usize,
    ) -> Result<kernel::BasinCertificate, String> {
        *solves += 1;
        let sol = self.solve_level(to_f64(c)).map_err(|e| e.to_string())?;
        let n = self.n;
        let limits = kernel::Limits::default();
        let mut last = String::from("no rounding tried");
        let c_minus_v = Polynomial::constant(n, c.clone()).sub(&self.v);
        for rounding in rounding_schedule()
            .into_iter()
            .filter(|r| matches!(r, Rounding::Denominator(_)))
        {
            let (s_exact, s_poly) = match &sol.s {
                Some(sf) => {
                    let s = round_symmetric(sf, &rounding).map_err(|e| e.to_string())?;
                    let p = gram_polynomial(&self.s_basis, &s, n);
                    (s, p)
                }
                None => (Vec::new(), Polynomial::zero(n)),
            };
            let target = self.base.sub(&s_poly.mul(&c_minus_v));
            let q0 = round_symmetric(&sol.q, &rounding).map_err(|e| e.to_string())?;
            let q =
                project_onto_identity(&self.q_basis, &q0, &target).map_err(|e| e.to_string())?;
            let cert = kernel::BasinCertificate {
                map: self.map.iter().map(kernel_poly).collect(),
                fixed_point: self.fixed_point.clone(),
                lyapunov: self.lyapunov.clone(),
                decay: self.decay.clone(),
                level: c.clone(),
                multiplier: kernel::Gram {
                    basis: kernel_basis(&self.s_basis),
                    matrix: s_exact,
                },
                remainder: kernel::Gram {
                    basis: kernel_basis(&self.q_basis),
                    matrix: q,
                },
            };
            match kernel::check_basin(&cert, &limits) {
                Ok(()) => return Ok(cert),
                Err(e) => last = e.to_string(),
            }
        }
        Err(last)
    }
}

/// Finds and certifies the largest basin `{V ≤ c}` the SoS program can prove (up to the
/// relative tolerance), for the polynomial map `map` with exact fixed point `fixed_point`.
pub fn certify_basin(
    map: &[Polynomial<BigRational>],
    fixed_point: &[BigRational],
    options: &BasinOptions,
) -> Result<Basin, BasinError> {
    let n = fixed_point.len();
    let rho = shifted_map(map, fixed_point)?;
    let a = jacobian(&rho);
    let radius = spectral_radius(&a);
    if radius.is_nan() || radius >= 1.0 {
        return Err(BasinError::Unstable {
            spectral_radius: radius,
        });
    }

    // Lyapunov matrix.
    let lyapunov = match &options.lyapunov {
        Some(p) => {
            if p.len() != n || p.iter().any(|r| r.len() != n) {
                return Err(BasinError::Dimension(format!("P must be {n}×{n}")));
            }
            p.clone()
        }
        None => {
            let p = discrete_lyapunov(&a).ok_or_else(|| {
                BasinError::LyapunovNotPd("the discrete Lyapunov equation is singular".into())
            })?;
            let top = p
                .symmetric_eigenvalues()
                .iter()
                .copied()
                .fold(f64::MIN, f64::max);
            let p = p / top;
            let rounding = Rounding::dyadic(20);
            let rows: Vec<Vec<f64>> = (0..n)
                .map(|i| (0..n).map(|j| p[(i, j)]).collect())
                .collect();
            round_symmetric(&rows, &rounding)
                .map_err(|e| BasinError::LyapunovNotPd(e.to_string()))?
        }
    };
    kernel::check_pd(&lyapunov).map_err(|e| BasinError::LyapunovNotPd(e.to_string()))?;
    let p_f = to_dmatrix(&lyapunov);
    let linear = linear_decay_rate(&a, &p_f)
        .ok_or_else(|| BasinError::LyapunovNotPd("Cholesky factorisation failed".into()))?;
    if linear.is_nan() || linear >= 1.0 {
        return Err(BasinError::NotLyapunov(linear));
    }

    // Decay.
    let decay = match &options.decay {
        Some(l) => l.clone(),
        None => {
            let target = 0.5 * (1.0 + linear.max(0.0));
            let den = if target < 0.999 { 1000.0 } else { 1e6 };
            let up = (target * den).ceil() / den;
            simplest_within(up, 0.25 / den)
                .unwrap_or_else(|| BigRational::new(999.into(), 1000.into()))
        }
    };
    let lambda_f = to_f64(&decay);
    if !decay.is_positive() || decay >= BigRational::one() || lambda_f <= linear {
        return Err(BasinError::InvalidDecay {
            decay: decay.to_string(),
            linear,
        });
    }

    // Exact target pieces.
    let xs: Vec<Polynomial<BigRational>> = (0..n).map(|i| Polynomial::var(n, i)).collect();
    let quad = |vecs: &[Polynomial<BigRational>]| {
        let mut acc = Polynomial::zero(n);
        for i in 0..n {
            for j in 0..n {
                if !lyapunov[i][j].is_zero() {
                    acc = acc.add(&vecs[i].mul(&vecs[j]).scale(&lyapunov[i][j]));
                }
            }
        }
        acc
    };
    let v = quad(&xs);
    let v_rho = quad(&rho);
    let base = v.scale(&decay).sub(&v_rho);
    let d = rho.iter().map(Polynomial::degree).max().unwrap_or(1).max(1);
    let s_half = options.multiplier_half_degree.unwrap_or(d - 1);
    let q_half = d.max(s_half + 1);
    let s_basis = if s_half == 0 {
        Vec::new()
    } else {
        graded_basis(n, 1, s_half)
    };
    let q_basis = graded_basis(n, 1, q_half);
    let base_f = base.to_f64();
    let scale = base_f.max_abs_coeff().max(1e-300);
    let problem = Problem {
        n,
        v_f: v.to_f64(),
        v,
        base_f,
        base,
        lyapunov,
        decay,
        s_basis,
        q_basis,
        map: map.to_vec(),
        fixed_point: fixed_point.to_vec(),
        tau_min: 1e-9 * scale,
    };

    // Bracket the largest feasible level.
    let mut solves = 0usize;
    let mut steps = 0usize;
    let (mut lo, mut hi): (f64, Option<f64>);
    let box_cap = match &options.within_box {
        None => None,
        Some(w) => {
            if w.len() != n {
                return Err(BasinError::Dimension(format!(
                    "the box needs {n} half-widths"
                )));
            }
            let inv = p_f
                .clone()
                .try_inverse()
                .ok_or_else(|| BasinError::LyapunovNotPd("P is singular".into()))?;
            Some(
                (0..n)
                    .map(|i| w[i] * w[i] / inv[(i, i)])
                    .fold(f64::INFINITY, f64::min),
            )
        }
    };
    let cap = match (options.max_level, box_cap) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
    .filter(|c| c.is_finite() && *c > 0.0);
    let start = cap.map_or(1.0, |c| c.min(1.0));
    if let Some(c) = cap
        && problem.feasible(c, &mut solves)?
    {
        // the whole allowed region is certifiable: no search
        lo = c;
        hi = None;
    } else if problem.feasible(start, &mut solves)? {
        lo = start;
        hi = cap.filter(|c| *c > start);
        let mut c = start;
        while hi.is_none() && steps < options.max_steps && c < 1e12 {
            steps += 1;
            c *= 4.0;
            if problem.feasible(c, &mut solves)? {
                lo = c;
            } else {
                hi = Some(c);
                break;
            }
        }
        if let (Some(h), Some(cap)) = (hi, cap)
            && h > cap
        {
            hi = Some(cap);
        }
    } else {
        hi = Some(start);
        let mut c = start;
        loop {
            steps += 1;
            c *= 0.25;
            if c < 1e-14 || steps >= options.max_steps {
                return Err(BasinError::NoBasin(c));
            }
            if problem.feasible(c, &mut solves)? {
                lo = c;
                break;
            }
            hi = Some(c);
        }
    }
    if let Some(mut h) = hi {
        while (h - lo) > options.rel_tol * lo && steps < options.max_steps {
            steps += 1;
            let mid = 0.5 * (lo + h);
            if problem.feasible(mid, &mut solves)? {
                lo = mid;
            } else {
                h = mid;
            }
        }
        hi = Some(h);
    }

    // Exact certificate at a short rational just below `lo`, backing off if rounding fails.
    let mut last = String::from("not attempted");
    for back in [0.0, 0.5, 1.0, 2.0, 4.0, 16.0, 100.0, 1000.0, 10000.0] {
        let target = lo * (1.0 - back * options.rel_tol);
        if target <= 0.0 {
            break;
        }
        let Some(c) = simplest_within(
            target * (1.0 - 0.05 * options.rel_tol),
            0.05 * options.rel_tol * target,
        ) else {
            continue;
        };
        match problem.certify_level(&c, &mut solves) {
            Ok(certificate) => {
                return Ok(Basin {
                    certificate,
                    float_upper_level: hi,
                    spectral_radius: radius,
                    linear_decay: linear,
                    sdp_solves: solves,
                });
            }
            Err(e) => last = e,
        }
    }
    Err(BasinError::RoundingFailed(last))
}
