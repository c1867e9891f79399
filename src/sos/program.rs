//! Sum-of-squares programs in Gram form, solved as SDPs by clarabel.
//!
//! A program has scalar decision variables `t₁…t_k` and Gram blocks `Q₁…Q_g` (each indexed
//! by a monomial basis `m_g`, so that `σ_g = m_gᵀ Q_g m_g` is SOS when `Q_g ⪰ 0`), and a list
//! of polynomial identities, each affine in the decision variables:
//!
//! ```text
//!     p₀(x) + Σᵢ tᵢ · pᵢ(x) + Σ_g h_g(x) · m_g(x)ᵀ Q_g m_g(x)  ≡  0.
//! ```
//!
//! Matching coefficients monomial by monomial turns every identity into linear equality rows
//! (clarabel's zero cone). Gram blocks enter clarabel as `svec(Q_g)` (see [`super::svec`]);
//! since `Q_ij + Q_ji = 2 Q_ij = √2 · svec_ij`, an off-diagonal entry contributes √2 times its
//! svec variable to each monomial `m_i m_j`. The objective is linear in the scalars. An optional
//! *margin* scalar `τ` replaces every `Q_g ⪰ 0` by `Q_g − τ I ⪰ 0`; maximising it pushes the
//! solution into the interior of the cone, which is what exact rounding needs.

use super::svec::{svec_index, svec_len, svec_scale, unpack};
use crate::poly::{Monomial, Polynomial};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use std::collections::BTreeMap;

/// Handle of a scalar decision variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScalarVar(pub usize);

/// Handle of a Gram block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GramVar(pub usize);

/// One polynomial identity `constant + Σ t·p + Σ h·(mᵀQm) + Σ h·(uᵀQu) ≡ 0`.
#[derive(Clone, Debug)]
pub struct Identity {
    pub constant: Polynomial<f64>,
    pub scalar_terms: Vec<(ScalarVar, Polynomial<f64>)>,
    pub gram_terms: Vec<(GramVar, Polynomial<f64>)>,
    /// `h(x)·u(x)ᵀ Q u(x)` with the block's basis monomials replaced by the polynomials `u`
    /// (one per basis element), e.g. `V∘ρ = ρᵀPρ` when `P` is a decision variable.
    pub composed_terms: Vec<(GramVar, Polynomial<f64>, Vec<Polynomial<f64>>)>,
}

/// A decision variable's entry, for linear equalities and objectives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Entry {
    Scalar(ScalarVar),
    /// Entry `(i, j)` of a Gram block (either order: the block is symmetric).
    Gram(GramVar, usize, usize),
}

/// A sum-of-squares program (see the module documentation).
#[derive(Clone, Debug)]
pub struct SosProgram {
    nvars: usize,
    scalar_bounds: Vec<(Option<f64>, Option<f64>)>,
    grams: Vec<Vec<Monomial>>,
    identities: Vec<Identity>,
    objective: Vec<f64>,
    /// Linear objective terms on Gram entries.
    gram_objective: Vec<(Entry, f64)>,
    /// Linear equalities `Σ a·entry = b`.
    linear: Vec<(Vec<(Entry, f64)>, f64)>,
    margin: Option<ScalarVar>,
}

/// Errors of the floating-point search. These are never certificates of anything: they say
/// that the solver did not produce a usable answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error("the SDP solver stopped with status {status} (expected Solved)")]
    Status { status: String },
    #[error("the SDP could not be set up: {0}")]
    Setup(String),
    #[error("the SDP has non-finite data in {0}")]
    NonFinite(String),
}

/// A floating-point solution. Nothing here is trusted.
#[derive(Clone, Debug)]
pub struct SosSolution {
    pub scalars: Vec<f64>,
    pub grams: Vec<Vec<Vec<f64>>>,
    pub objective: f64,
    pub iterations: u32,
}

impl SosSolution {
    pub fn scalar(&self, v: ScalarVar) -> f64 {
        self.scalars[v.0]
    }
    pub fn gram(&self, g: GramVar) -> &[Vec<f64>] {
        &self.grams[g.0]
    }
}

impl SosProgram {
    /// A program whose polynomials live in `nvars` variables.
    pub fn new(nvars: usize) -> Self {
        SosProgram {
            nvars,
            scalar_bounds: Vec::new(),
            grams: Vec::new(),
            identities: Vec::new(),
            objective: Vec::new(),
            gram_objective: Vec::new(),
            linear: Vec::new(),
            margin: None,
        }
    }

    pub fn nvars(&self) -> usize {
        self.nvars
    }

    /// A new scalar with optional bounds `lower ≤ t ≤ upper`.
    pub fn scalar(&mut self, lower: Option<f64>, upper: Option<f64>) -> ScalarVar {
        self.scalar_bounds.push((lower, upper));
        self.objective.push(0.0);
        ScalarVar(self.scalar_bounds.len() - 1)
    }

    /// A new Gram block `Q ⪰ 0` over `basis`.
    pub fn gram(&mut self, basis: Vec<Monomial>) -> GramVar {
        self.grams.push(basis);
        GramVar(self.grams.len() - 1)
    }

    pub fn basis(&self, g: GramVar) -> &[Monomial] {
        &self.grams[g.0]
    }

    pub fn add_identity(&mut self, identity: Identity) {
        self.identities.push(identity);
    }

    /// Minimise `Σ weight·t` (call repeatedly to add terms).
    pub fn minimize(&mut self, v: ScalarVar, weight: f64) {
        self.objective[v.0] += weight;
    }

    /// Adds `weight·entry` to the objective (a Gram entry `(i, j)` with `i ≠ j` counts once:
    /// `tr(WQ)` needs `W_ij` on `(i, j)` and `W_ji` on `(j, i)`).
    pub fn minimize_entry(&mut self, e: Entry, weight: f64) {
        match e {
            Entry::Scalar(v) => self.objective[v.0] += weight,
            Entry::Gram(..) => self.gram_objective.push((e, weight)),
        }
    }

    /// Requires `Σ a·entry = rhs`.
    pub fn add_linear(&mut self, terms: Vec<(Entry, f64)>, rhs: f64) {
        self.linear.push((terms, rhs));
    }

    /// The column of an entry and the factor that turns the entry's value into the column's
    /// (svec stores `√2·Q_ij` off the diagonal).
    fn column(&self, offsets: &[usize], e: Entry) -> (usize, f64) {
        match e {
            Entry::Scalar(v) => (v.0, 1.0),
            Entry::Gram(g, i, j) => (
                offsets[g.0] + svec_index(i, j),
                if i == j {
                    1.0
                } else {
                    std::f64::consts::FRAC_1_SQRT_2
                },
            ),
        }
    }

    /// Require `Q_g − τI ⪰ 0` for every block, with `τ` the given scalar.
    pub fn set_margin(&mut self, tau: ScalarVar) {
        self.margin = Some(tau);
    }

    /// Column of the first svec entry of each block.
    fn gram_offsets(&self) -> Vec<usize> {
        let mut offsets = Vec::with_capacity(self.grams.len());
        let mut col = self.scalar_bounds.len();
        for b in &self.grams {
            offsets.push(col);
            col += svec_len(b.len());
        }
        offsets
    }

    /// Assembles and solves the SDP.
    pub fn solve(&self) -> Result<SosSolution, SolveError> {
        let offsets = self.gram_offsets();
        let ncols = offsets
            .last()
            .map(|&o| o + svec_len(self.grams.last().map_or(0, Vec::len)))
            .unwrap_or(self.scalar_bounds.len());

        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::new();
        let mut row = 0usize;

        // 1. Coefficient matching: one equality row per (identity, monomial).
        for (k, id) in self.identities.iter().enumerate() {
            let mut index: BTreeMap<Monomial, BTreeMap<usize, f64>> = BTreeMap::new();
            let mut rhs: BTreeMap<Monomial, f64> = BTreeMap::new();
            if !id.constant.is_finite() {
                return Err(SolveError::NonFinite(format!("identity {k}")));
            }
            for (m, c) in id.constant.terms() {
                *rhs.entry(m.clone()).or_insert(0.0) -= *c;
                index.entry(m.clone()).or_default();
            }
            for (v, p) in &id.scalar_terms {
                if !p.is_finite() {
                    return Err(SolveError::NonFinite(format!("identity {k}")));
                }
                for (m, c) in p.terms() {
                    *index
                        .entry(m.clone())
                        .or_default()
                        .entry(v.0)
                        .or_insert(0.0) += *c;
                }
            }
            for (g, h) in &id.gram_terms {
                if !h.is_finite() {
                    return Err(SolveError::NonFinite(format!("identity {k}")));
                }
                let basis = &self.grams[g.0];
                for c in 0..basis.len() {
                    for r in 0..=c {
                        let mm = basis[r].mul(&basis[c]);
                        let col = offsets[g.0] + svec_index(r, c);
                        for (beta, hc) in h.terms() {
                            *index
                                .entry(beta.mul(&mm))
                                .or_default()
                                .entry(col)
                                .or_insert(0.0) += *hc * svec_scale(r, c);
                        }
                    }
                }
            }
            for (g, h, u) in &id.composed_terms {
                let basis = &self.grams[g.0];
                if u.len() != basis.len() {
                    return Err(SolveError::Setup(format!(
                        "identity {k}: {} polynomials for a block of size {}",
                        u.len(),
                        basis.len()
                    )));
                }
                if !h.is_finite() || u.iter().any(|p| !p.is_finite()) {
                    return Err(SolveError::NonFinite(format!("identity {k}")));
                }
                for (c, uc) in u.iter().enumerate() {
                    let hu = h.mul(uc);
                    for (r, ur) in u.iter().enumerate().take(c + 1) {
                        let col = offsets[g.0] + svec_index(r, c);
                        for (beta, v) in hu.mul(ur).terms() {
                            *index
                                .entry(beta.clone())
                                .or_default()
                                .entry(col)
                                .or_insert(0.0) += *v * svec_scale(r, c);
                        }
                    }
                }
            }
            for (m, coeffs) in index {
                for (col, v) in coeffs {
                    if v != 0.0 {
                        rows.push(row);
                        cols.push(col);
                        vals.push(v);
                    }
                }
                b.push(rhs.get(&m).copied().unwrap_or(0.0));
                row += 1;
            }
        }
        for (k, (terms, rhs)) in self.linear.iter().enumerate() {
            let mut coeffs: BTreeMap<usize, f64> = BTreeMap::new();
            for &(e, a) in terms {
                let (col, f) = self.column(&offsets, e);
                *coeffs.entry(col).or_insert(0.0) += a * f;
            }
            if !rhs.is_finite() {
                return Err(SolveError::NonFinite(format!("linear equality {k}")));
            }
            for (col, v) in coeffs {
                if v != 0.0 {
                    rows.push(row);
                    cols.push(col);
                    vals.push(v);
                }
            }
            b.push(*rhs);
            row += 1;
        }
        let n_eq = row;

        // 2. Scalar bounds: s = b − A x ≥ 0.
        for (i, (lo, hi)) in self.scalar_bounds.iter().enumerate() {
            if let Some(l) = lo {
                rows.push(row);
                cols.push(i);
                vals.push(-1.0);
                b.push(-*l);
                row += 1;
            }
            if let Some(u) = hi {
                rows.push(row);
                cols.push(i);
                vals.push(1.0);
                b.push(*u);
                row += 1;
            }
        }
        let n_ineq = row - n_eq;

        // 3. PSD blocks: s = svec(Q) − τ svec(I) ∈ PSD.
        let mut cones = vec![SupportedConeT::ZeroConeT(n_eq)];
        if n_ineq > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_ineq));
        }
        for (g, basis) in self.grams.iter().enumerate() {
            let n = basis.len();
            for k in 0..svec_len(n) {
                rows.push(row + k);
                cols.push(offsets[g] + k);
                vals.push(-1.0);
                b.push(0.0);
            }
            if let Some(tau) = self.margin {
                for i in 0..n {
                    rows.push(row + svec_index(i, i));
                    cols.push(tau.0);
                    vals.push(1.0);
                }
            }
            row += svec_len(n);
            cones.push(SupportedConeT::PSDTriangleConeT(n));
        }

        if b.iter()
            .chain(&vals)
            .chain(&self.objective)
            .any(|x| !x.is_finite())
        {
            return Err(SolveError::NonFinite("the assembled SDP".into()));
        }
        let a = CscMatrix::new_from_triplets(row, ncols, rows, cols, vals);
        let p = CscMatrix::zeros((ncols, ncols));
        let mut q = vec![0.0; ncols];
        q[..self.objective.len()].copy_from_slice(&self.objective);
        for &(e, w) in &self.gram_objective {
            let (col, f) = self.column(&offsets, e);
            // tr(WQ) counts an off-diagonal (i, j) twice: w·Q_ij here is one of them
            q[col] += w * f;
        }

        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(400)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            // faer's supernodal LDLᵀ: the Gram blocks make the KKT matrix dense in blocks of
            // svec size, where qdldl's column-by-column factorisation spent ~65 % of the time;
            // one thread, so that the result does not depend on scheduling
            .direct_solve_method("faer".to_string())
            .max_threads(1)
            .build()
            .map_err(|e| SolveError::Setup(e.to_string()))?;
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| SolveError::Setup(format!("{e:?}")))?;
        solver.solve();
        let sol = &solver.solution;
        if std::env::var("SS_ITER").is_ok() {
            eprintln!("iters {} status {:?}", sol.iterations, sol.status);
        }
        if sol.status != SolverStatus::Solved {
            return Err(SolveError::Status {
                status: format!("{:?}", sol.status),
            });
        }
        let x = &sol.x;
        let grams = self
            .grams
            .iter()
            .zip(&offsets)
            .map(|(basis, &o)| unpack(&x[o..o + svec_len(basis.len())]))
            .collect();
        Ok(SosSolution {
            scalars: x[..self.scalar_bounds.len()].to_vec(),
            grams,
            objective: sol.obj_val,
            iterations: sol.iterations,
        })
    }
}
