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

use crate::poly::{Monomial, Polynomial, graded_basis};
use crate::rational::{simplest_within, to_f64};
use crate::sos::program::Entry;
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
    /// An ellipse `{x : xᵀRx ≤ 1}` (`x = z − z*`, `R` symmetric positive definite) the basin
    /// must stay inside (an elliptic sampled region); caps the level at `1/λmax(RP⁻¹)`.
    pub within_ellipse: Option<Vec<Vec<f64>>>,
    /// Whether the shape `P` is searched too (V–s alternation), or only the level; a given
    /// `lyapunov` is always kept fixed.
    pub shape: ShapeSearch,
}

/// The shape search of a quadratic `V`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShapeSearch {
    /// `P` as given or from the Lyapunov equation; only the level is searched.
    Fixed,
    /// Alternate: with the last multiplier fixed, a new `P` (see
    /// [`LevelProgram::shape_step`]); then the level for it. Stops after `max_iterations`, when
    /// the volume grows by less than `min_gain` (relative), or when a step does not help.
    Alternate {
        max_iterations: usize,
        min_gain: f64,
    },
}

impl Default for ShapeSearch {
    fn default() -> Self {
        ShapeSearch::Alternate {
            max_iterations: 12,
            min_gain: 0.01,
        }
    }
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
            within_ellipse: None,
            shape: ShapeSearch::default(),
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
    /// Every accepted iterate of the shape search, first (the initial `P`) to last (=
    /// `certificate`), each accepted by the kernel, with strictly growing volume.
    pub iterates: Vec<kernel::BasinCertificate>,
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
    DMatrix::from_fn(n, n, |i, j| to_f64(&rho[i].coeff(&Monomial::var(n, j))))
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

/// The SoS program of one basin at a fixed Lyapunov matrix and decay: everything that stays
/// fixed while the level `c` is searched, in exact and float form.
pub struct LevelProgram {
    n: usize,
    lyapunov: Vec<Vec<BigRational>>,
    decay: BigRational,
    /// `V` and `λV − V∘ρ̃`, exactly.
    v: Polynomial<BigRational>,
    base: Polynomial<BigRational>,
    v_f: Polynomial<f64>,
    base_f: Polynomial<f64>,
    /// `ρ̃` in floats (for the shape step, where `P` is a decision variable).
    rho_f: Vec<Polynomial<f64>>,
    s_basis: Vec<Monomial>,
    q_basis: Vec<Monomial>,
    map: Vec<Polynomial<BigRational>>,
    fixed_point: Vec<BigRational>,
    /// Feasibility threshold on the margin τ.
    tau_min: f64,
}

/// The float solution of one level SDP (never trusted: only a hint for rounding).
#[derive(Clone, Debug)]
pub struct LevelSolution {
    /// The margin: `Q − τI ⪰ 0` and `S − τI ⪰ 0`.
    pub tau: f64,
    pub s: Option<Vec<Vec<f64>>>,
    pub q: Vec<Vec<f64>>,
}

/// `mᵀGm` in floats.
fn gram_polynomial_f64(basis: &[Monomial], g: &[Vec<f64>], n: usize) -> Polynomial<f64> {
    let mut p = Polynomial::zero(n);
    for (i, row) in g.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            p.add_term(basis[i].mul(&basis[j]), *x);
        }
    }
    p
}

/// `xᵀPx` evaluated on the vector of polynomials `xs`.
fn quadratic_form(
    p: &[Vec<BigRational>],
    xs: &[Polynomial<BigRational>],
) -> Polynomial<BigRational> {
    let n = xs.len();
    let mut acc = Polynomial::zero(xs.first().map_or(0, Polynomial::nvars));
    for i in 0..n {
        for j in 0..n {
            if !p[i][j].is_zero() {
                acc = acc.add(&xs[i].mul(&xs[j]).scale(&p[i][j]));
            }
        }
    }
    acc
}

impl LevelProgram {
    /// The program for the map `map` with exact fixed point `fixed_point`, `V = xᵀPx` and decay
    /// λ; the multiplier's half-degree defaults to `d − 1` for a map of degree `d`.
    pub fn new(
        map: &[Polynomial<BigRational>],
        fixed_point: &[BigRational],
        lyapunov: Vec<Vec<BigRational>>,
        decay: BigRational,
        multiplier_half_degree: Option<u32>,
    ) -> Result<Self, BasinError> {
        let rho = shifted_map(map, fixed_point)?;
        Ok(Self::from_shifted(
            &rho,
            map,
            fixed_point,
            lyapunov,
            decay,
            multiplier_half_degree,
        ))
    }

    fn from_shifted(
        rho: &[Polynomial<BigRational>],
        map: &[Polynomial<BigRational>],
        fixed_point: &[BigRational],
        lyapunov: Vec<Vec<BigRational>>,
        decay: BigRational,
        multiplier_half_degree: Option<u32>,
    ) -> Self {
        let n = fixed_point.len();
        let xs: Vec<Polynomial<BigRational>> = (0..n).map(|i| Polynomial::var(n, i)).collect();
        let v = quadratic_form(&lyapunov, &xs);
        let v_rho = quadratic_form(&lyapunov, rho);
        let base = v.scale(&decay).sub(&v_rho);
        let d = rho.iter().map(Polynomial::degree).max().unwrap_or(1).max(1);
        let s_half = multiplier_half_degree.unwrap_or(d - 1);
        let q_half = d.max(s_half + 1);
        let s_basis = if s_half == 0 {
            Vec::new()
        } else {
            graded_basis(n, 1, s_half)
        };
        let q_basis = graded_basis(n, 1, q_half);
        let base_f = base.to_f64();
        let scale = base_f.max_abs_coeff().max(1e-300);
        LevelProgram {
            n,
            v_f: v.to_f64(),
            v,
            base_f,
            base,
            rho_f: rho.iter().map(Polynomial::to_f64).collect(),
            lyapunov,
            decay,
            s_basis,
            q_basis,
            map: map.to_vec(),
            fixed_point: fixed_point.to_vec(),
            tau_min: 1e-9 * scale,
        }
    }

    /// Sizes of the Gram blocks `S` and `Q`.
    pub fn gram_sizes(&self) -> (usize, usize) {
        (self.s_basis.len(), self.q_basis.len())
    }

    /// Maximises the margin τ at level `c` (one SDP).
    pub fn solve_level(&self, c: f64) -> Result<LevelSolution, SolveError> {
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
            composed_terms: vec![],
        });
        let sol = prog.solve()?;
        Ok(LevelSolution {
            tau: sol.scalar(tau),
            s: s.map(|g| sol.gram(g).to_vec()),
            q: sol.gram(q).to_vec(),
        })
    }

    /// The level's solution when it counts as feasible (margin above the threshold).
    fn feasible(&self, c: f64, solves: &mut usize) -> Result<Option<LevelSolution>, SolveError> {
        *solves += 1;
        match self.solve_level(c) {
            Ok(sol) if sol.tau > self.tau_min => Ok(Some(sol)),
            Ok(_) => Ok(None),
            // A solver that cannot finish at this level is treated as "not certifiable here".
            Err(SolveError::Status { .. }) => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// Tries to produce a kernel-accepted certificate at the exact level `c`; returns it with
    /// the float solution it was rounded from.
    fn certify_level(
        &self,
        c: &BigRational,
        solves: &mut usize,
    ) -> Result<(kernel::BasinCertificate, LevelSolution), String> {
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
                Ok(()) => return Ok((cert, sol)),
                Err(e) => last = e.to_string(),
            }
        }
        Err(last)
    }

    /// One shape step (the `P` half of the V–s iteration): with the multiplier `s` of `sol`
    /// (feasible at level `c` for this program's `P = P_k`) held fixed, find `P` with
    ///
    /// ```text
    ///     λ xᵀPx − ρ̃ᵀPρ̃ − s·(c − xᵀPx) − mᵀ(Q + τ₀I)m ≡ 0,   Q ⪰ 0,
    ///     P ⪰ α·P_k (trust region),   c·ℓᵢᵀP⁻¹ℓᵢ ≤ 1 for every region row ℓᵢ (Schur LMI),
    /// ```
    ///
    /// minimising `tr(P_k⁻¹P)`. That objective majorises `log det P` at `P_k` (concavity), and
    /// `P_k` itself is feasible (with `τ₀` half the margin of `sol`), so `det P ≤ det P_k`: the
    /// ellipsoid `{xᵀPx ≤ c}` is at least as large. Returns the float `P` (not yet certified).
    fn shape_step(
        &self,
        sol: &LevelSolution,
        c: f64,
        confinement: &Confinement,
        trust: f64,
    ) -> Result<DMatrix<f64>, SolveError> {
        let n = self.n;
        let pk = to_dmatrix(&self.lyapunov);
        let w = pk
            .clone()
            .try_inverse()
            .ok_or_else(|| SolveError::Setup("P is singular".into()))?;
        let s_f = match &sol.s {
            Some(g) => gram_polynomial_f64(&self.s_basis, g, n),
            None => Polynomial::zero(n),
        };
        let lin: Vec<Monomial> = (0..n).map(|i| Monomial::var(n, i)).collect();
        let tau0 = 0.5 * sol.tau.max(0.0);
        let mut prog = SosProgram::new(n);
        let p = prog.gram(lin.clone());
        let q = prog.gram(self.q_basis.clone());
        let mut constant = s_f.scale(&(-c));
        for m in &self.q_basis {
            constant.add_term(m.mul(m), -tau0);
        }
        let lambda = to_f64(&self.decay);
        prog.add_identity(Identity {
            constant,
            scalar_terms: vec![],
            gram_terms: vec![
                (p, s_f.add(&Polynomial::constant(n, lambda))),
                (q, Polynomial::constant(n, -1.0)),
            ],
            composed_terms: vec![(p, Polynomial::constant(n, -1.0), self.rho_f.clone())],
        });
        // P − αP_k ⪰ 0
        let t = prog.gram(lin.clone());
        for a in 0..n {
            for b in a..n {
                prog.add_linear(
                    vec![(Entry::Gram(t, a, b), 1.0), (Entry::Gram(p, a, b), -1.0)],
                    -trust * pk[(a, b)],
                );
            }
        }
        // [[P, ℓ], [ℓᵀ, 1/c]] ⪰ 0  ⇔  c·ℓᵀP⁻¹ℓ ≤ 1
        let dummy = graded_basis(n, 0, 1);
        for row in &confinement.rows {
            let m = prog.gram(dummy.clone());
            for (a, &la) in row.iter().enumerate() {
                for b in a..n {
                    prog.add_linear(
                        vec![(Entry::Gram(m, a, b), 1.0), (Entry::Gram(p, a, b), -1.0)],
                        0.0,
                    );
                }
                prog.add_linear(vec![(Entry::Gram(m, a, n), 1.0)], la);
            }
            prog.add_linear(vec![(Entry::Gram(m, n, n), 1.0)], 1.0 / c);
        }
        // {xᵀPx ≤ c} ⊆ {xᵀRx ≤ 1}  ⇔  P − cR ⪰ 0
        if let Some(r) = &confinement.ellipse {
            let e = prog.gram(lin.clone());
            for a in 0..n {
                for b in a..n {
                    prog.add_linear(
                        vec![(Entry::Gram(e, a, b), 1.0), (Entry::Gram(p, a, b), -1.0)],
                        -c * r[(a, b)],
                    );
                }
            }
        }
        for a in 0..n {
            for b in 0..n {
                prog.minimize_entry(Entry::Gram(p, a, b), w[(a, b)]);
            }
        }
        let sol = prog.solve()?;
        let g = sol.gram(p);
        Ok(DMatrix::from_fn(n, n, |i, j| 0.5 * (g[i][j] + g[j][i])))
    }
}

/// Volume of the ellipsoid `{x : xᵀPx ≤ c}` (area in 2-D): `V_n · c^{n/2} / √det P`, with
/// `V_n` the volume of the unit ball. Floating point, for reporting and for the shape search.
pub fn volume(cert: &kernel::BasinCertificate) -> f64 {
    let p = to_dmatrix(&cert.lyapunov);
    let n = p.nrows() as f64;
    let unit = std::f64::consts::PI.powf(n / 2.0) / gamma_half_integer(n / 2.0 + 1.0);
    unit * to_f64(&cert.level).powf(n / 2.0) / p.determinant().sqrt()
}

/// Γ(x) for x a positive integer or half-integer.
fn gamma_half_integer(x: f64) -> f64 {
    let mut g = if (x - x.floor()).abs() > 0.25 {
        std::f64::consts::PI.sqrt()
    } else {
        1.0
    };
    let mut t = if g == 1.0 { 1.0 } else { 0.5 };
    while t < x - 0.25 {
        g *= t;
        t += 1.0;
    }
    g
}

/// Where the basin must stay: `{x : |ℓᵢᵀx| ≤ 1 ∀i}` (the box, `ℓᵢ = eᵢ/wᵢ`) ∩ `{x : xᵀRx ≤ 1}`.
#[derive(Clone, Debug, Default)]
struct Confinement {
    rows: Vec<Vec<f64>>,
    ellipse: Option<DMatrix<f64>>,
}

impl Confinement {
    fn new(options: &BasinOptions, n: usize) -> Result<Self, BasinError> {
        let mut rows = Vec::new();
        if let Some(w) = &options.within_box {
            if w.len() != n {
                return Err(BasinError::Dimension(format!(
                    "the box needs {n} half-widths"
                )));
            }
            if w.iter().any(|x| !x.is_finite() || *x <= 0.0) {
                return Err(BasinError::Dimension(
                    "the box half-widths must be positive and finite".into(),
                ));
            }
            for (i, wi) in w.iter().enumerate() {
                let mut r = vec![0.0; n];
                r[i] = 1.0 / wi;
                rows.push(r);
            }
        }
        let ellipse = match &options.within_ellipse {
            None => None,
            Some(r) => {
                if r.len() != n || r.iter().any(|row| row.len() != n) {
                    return Err(BasinError::Dimension(format!(
                        "the ellipse R must be {n}×{n}"
                    )));
                }
                let m = DMatrix::from_fn(n, n, |i, j| 0.5 * (r[i][j] + r[j][i]));
                if m.iter().any(|x| !x.is_finite()) || m.clone().cholesky().is_none() {
                    return Err(BasinError::Dimension(
                        "the ellipse R must be finite and positive definite".into(),
                    ));
                }
                Some(m)
            }
        };
        Ok(Confinement { rows, ellipse })
    }

    /// The largest level `c` with `{xᵀPx ≤ c}` inside: `min(min_i 1/(ℓᵢᵀP⁻¹ℓᵢ), 1/λmax(RP⁻¹))`;
    /// `None` when nothing confines the basin.
    fn cap(&self, p: &DMatrix<f64>) -> Result<Option<f64>, BasinError> {
        let mut cap: Option<f64> = None;
        if !self.rows.is_empty() {
            let inv = p
                .clone()
                .try_inverse()
                .ok_or_else(|| BasinError::LyapunovNotPd("P is singular".into()))?;
            cap = Some(
                self.rows
                    .iter()
                    .map(|r| {
                        let l = nalgebra::DVector::from_column_slice(r);
                        1.0 / (l.transpose() * &inv * &l)[(0, 0)]
                    })
                    .fold(f64::INFINITY, f64::min),
            );
        }
        if let Some(r) = &self.ellipse {
            let g = p
                .clone()
                .cholesky()
                .ok_or_else(|| BasinError::LyapunovNotPd("Cholesky factorisation failed".into()))?
                .l();
            let gi = g
                .try_inverse()
                .ok_or_else(|| BasinError::LyapunovNotPd("P is singular".into()))?;
            let m = &gi * r * gi.transpose();
            let m = (&m + m.transpose()) * 0.5;
            let top = m
                .symmetric_eigenvalues()
                .iter()
                .copied()
                .fold(f64::MIN, f64::max);
            let c = 1.0 / top;
            cap = Some(cap.map_or(c, |x| x.min(c)));
        }
        Ok(cap)
    }
}

/// Whether the basin `{xᵀPx ≤ level}` stays inside the region `options` confine it to (a
/// relative 10⁻⁹ of slack for the float cap); true when nothing confines it. For checking a
/// basin that did not come from [`certify_basin`] (the cache).
pub(crate) fn is_confined(
    options: &BasinOptions,
    lyapunov: &[Vec<BigRational>],
    level: &BigRational,
) -> bool {
    let n = lyapunov.len();
    let Ok(conf) = Confinement::new(options, n) else {
        return false;
    };
    let p = DMatrix::from_fn(n, n, |i, j| to_f64(&lyapunov[i][j]));
    match conf.cap(&p) {
        Ok(None) => true,
        Ok(Some(cap)) => to_f64(level) <= cap * (1.0 + 1e-9),
        Err(_) => false,
    }
}

/// The outcome of the float level search.
struct LevelSearch {
    lo: f64,
    hi: Option<f64>,
}

/// Brackets and bisects the largest feasible level, from `hint` (a level expected to be near
/// the answer: brackets grow by 1.25) or from 1 (brackets grow by 4).
fn largest_level(
    problem: &LevelProgram,
    cap: Option<f64>,
    hint: Option<f64>,
    rel_tol: f64,
    max_steps: usize,
    solves: &mut usize,
) -> Result<LevelSearch, BasinError> {
    let mut steps = 0usize;
    let cap = cap.filter(|c| c.is_finite() && *c > 0.0);
    let factor: f64 = if hint.is_some() { 1.25 } else { 4.0 };
    let start = hint.unwrap_or(1.0);
    let start = cap.map_or(start, |c| c.min(start));
    let (lo, mut hi);
    if let Some(c) = cap
        && problem.feasible(c, solves)?.is_some()
    {
        // the whole allowed region is certifiable: no search
        return Ok(LevelSearch { lo: c, hi: None });
    } else if problem.feasible(start, solves)?.is_some() {
        let mut l = start;
        hi = None;
        let mut c = start;
        while hi.is_none() && steps < max_steps && c < 1e12 {
            steps += 1;
            c *= factor;
            if let Some(cap) = cap
                && c >= cap
            {
                hi = Some(cap);
                break;
            }
            if problem.feasible(c, solves)?.is_some() {
                l = c;
            } else {
                hi = Some(c);
            }
        }
        lo = l;
    } else {
        hi = Some(start);
        let mut c = start;
        loop {
            steps += 1;
            c /= factor;
            if c < 1e-14 || steps >= max_steps {
                return Err(BasinError::NoBasin(c));
            }
            if problem.feasible(c, solves)?.is_some() {
                lo = c;
                break;
            }
            hi = Some(c);
        }
    }
    let mut lo = lo;
    if let Some(mut h) = hi {
        while (h - lo) > rel_tol * lo && steps < max_steps {
            steps += 1;
            let mid = 0.5 * (lo + h);
            if problem.feasible(mid, solves)?.is_some() {
                lo = mid;
            } else {
                h = mid;
            }
        }
        hi = Some(h);
    }
    Ok(LevelSearch { lo, hi })
}

/// An exact certificate at a short rational just below `lo`, backing off if rounding fails.
fn certify_below(
    problem: &LevelProgram,
    lo: f64,
    rel_tol: f64,
    solves: &mut usize,
) -> Result<(kernel::BasinCertificate, LevelSolution), BasinError> {
    let mut last = String::from("not attempted");
    for back in [0.0, 0.5, 1.0, 2.0, 4.0, 16.0, 100.0, 1000.0, 10000.0] {
        let target = lo * (1.0 - back * rel_tol);
        if target <= 0.0 {
            break;
        }
        let Some(c) = simplest_within(target * (1.0 - 0.05 * rel_tol), 0.05 * rel_tol * target)
        else {
            continue;
        };
        match problem.certify_level(&c, solves) {
            Ok(found) => return Ok(found),
            Err(e) => last = e,
        }
    }
    Err(BasinError::RoundingFailed(last))
}

/// A symmetric float matrix scaled to largest eigenvalue 1 and rounded to multiples of 2⁻²⁰,
/// with the scale factor (`P = factor · P̂`).
fn normalised_rational(p: &DMatrix<f64>) -> Result<(Vec<Vec<BigRational>>, f64), BasinError> {
    let n = p.nrows();
    let top = p
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(f64::MIN, f64::max);
    if !(top.is_finite() && top > 0.0) {
        return Err(BasinError::LyapunovNotPd(format!(
            "largest eigenvalue {top}"
        )));
    }
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| p[(i, j)] / top).collect())
        .collect();
    let q = round_symmetric(&rows, &Rounding::dyadic(20))
        .map_err(|e| BasinError::LyapunovNotPd(e.to_string()))?;
    Ok((q, top))
}

/// Finds and certifies the largest basin `{V ≤ c}` the SoS program can prove (up to the
/// relative tolerance), for the polynomial map `map` with exact fixed point `fixed_point`;
/// with [`ShapeSearch::Alternate`] (the default) also the shape `P` of `V` (see
/// [`LevelProgram::shape_step`]), keeping the largest kernel-accepted basin.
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
    let confinement = Confinement::new(options, n)?;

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
            normalised_rational(&p)?.0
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

    let mut solves = 0usize;
    let mut problem = LevelProgram::from_shifted(
        &rho,
        map,
        fixed_point,
        lyapunov,
        decay.clone(),
        options.multiplier_half_degree,
    );
    let cap = confinement.cap(&p_f)?;
    let cap = match (options.max_level, cap) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    let search = largest_level(
        &problem,
        cap,
        None,
        options.rel_tol,
        options.max_steps,
        &mut solves,
    )?;
    let mut hi = search.hi;
    let (mut certificate, mut solution) =
        certify_below(&problem, search.lo, options.rel_tol, &mut solves)?;
    let mut best = volume(&certificate);
    let mut iterates = vec![certificate.clone()];

    // A P the user gave is kept as given.
    let shape = if options.lyapunov.is_some() {
        ShapeSearch::Fixed
    } else {
        options.shape
    };
    if let ShapeSearch::Alternate {
        max_iterations,
        min_gain,
    } = shape
    {
        for _ in 0..max_iterations {
            let c = to_f64(&certificate.level);
            let Ok(p_next) = problem.shape_step(&solution, c, &confinement, 0.25) else {
                break;
            };
            let Ok((lyap, scale)) = normalised_rational(&p_next) else {
                break;
            };
            if kernel::check_pd(&lyap).is_err() {
                break;
            }
            let p_next = to_dmatrix(&lyap);
            match linear_decay_rate(&a, &p_next) {
                Some(r) if r < lambda_f => {}
                _ => break,
            }
            let next = LevelProgram::from_shifted(
                &rho,
                map,
                fixed_point,
                lyap,
                decay.clone(),
                options.multiplier_half_degree,
            );
            let cap = confinement.cap(&p_next)?.map(|x| x * (1.0 - 1e-9));
            let cap = match (options.max_level.map(|m| m / scale), cap) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            // the same ellipsoid at the new scale: level c / scale
            let Ok(search) = largest_level(
                &next,
                cap,
                Some(c / scale),
                options.rel_tol,
                options.max_steps,
                &mut solves,
            ) else {
                break;
            };
            let Ok((cert, sol)) = certify_below(&next, search.lo, options.rel_tol, &mut solves)
            else {
                break;
            };
            let vol = volume(&cert);
            if vol <= best {
                break;
            }
            let gain = vol / best - 1.0;
            best = vol;
            iterates.push(cert.clone());
            certificate = cert;
            solution = sol;
            problem = next;
            hi = search.hi;
            if gain < min_gain {
                break;
            }
        }
    }
    let linear = linear_decay_rate(&a, &to_dmatrix(&certificate.lyapunov)).unwrap_or(linear);
    Ok(Basin {
        certificate,
        float_upper_level: hi,
        spectral_radius: radius,
        linear_decay: linear,
        sdp_solves: solves,
        iterates,
    })
}
