//! From a floating-point SoS solution to exact rational hints the kernel can check
//! (Peyrl & Parrilo, "Computing sum of squares decompositions with rational coefficients",
//! Theor. Comput. Sci. 2008).
//!
//! 1. Round every Gram entry to a rational (nearest multiple of `1/D`, or the simplest
//!    rational within a tolerance when the true answer is expected to have small
//!    denominators).
//! 2. Project the *remainder* Gram matrix `Q` (the one whose multiplier is 1) orthogonally onto
//!    the affine space `{Q : mᵀQm = T}` for the exact target `T`. The constraint of a monomial
//!    `α` reads `Σ_{(i,j) ∈ E_α} Q_ij = T_α` with `E_α = {(i,j) : m_i m_j = α}`; the sets `E_α`
//!    are disjoint and every coefficient is 1, so the projection adds `(T_α − Σ_{E_α} Q)/|E_α|`
//!    to each entry of `E_α` — exact, symmetric, and the smallest change in Frobenius norm.
//! 3. The kernel then decides `Q ⪰ 0` exactly. If the float solution was strictly inside the
//!    cone by more than the rounding and projection error, it succeeds.
//!
//! Soundness does not depend on anything here: the kernel re-checks the identity and the PSD
//! conditions from scratch (`proofs/rounding-projection.md`).

use crate::poly::{Monomial, Polynomial};
use crate::rational::{round_to_denominator, simplest_within};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::Zero;
use std::collections::BTreeMap;

/// How floats become rationals.
#[derive(Clone, Debug, PartialEq)]
pub enum Rounding {
    /// Nearest multiple of `1/D`.
    Denominator(BigInt),
    /// The simplest rational within the absolute tolerance.
    Simplest(f64),
}

impl Rounding {
    /// `2^bits` as a denominator.
    pub fn dyadic(bits: u32) -> Self {
        Rounding::Denominator(BigInt::from(1u8) << bits)
    }

    pub fn round(&self, x: f64) -> Option<BigRational> {
        match self {
            Rounding::Denominator(d) => round_to_denominator(x, d),
            Rounding::Simplest(tol) => simplest_within(x, *tol),
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoundError {
    #[error("non-finite value in the floating-point solution ({0})")]
    NonFinite(String),
    #[error(
        "the target has the monomial {0} which no product of two basis monomials produces; enlarge the basis"
    )]
    UncoveredMonomial(String),
}

/// Rounds a (numerically) symmetric float matrix to an exactly symmetric rational one, using
/// the average of `(i,j)` and `(j,i)`.
pub fn round_symmetric(
    m: &[Vec<f64>],
    rounding: &Rounding,
) -> Result<Vec<Vec<BigRational>>, RoundError> {
    let n = m.len();
    let mut r = vec![vec![BigRational::zero(); n]; n];
    for i in 0..n {
        for j in i..n {
            let x = 0.5 * (m[i][j] + m[j][i]);
            let q = rounding
                .round(x)
                .ok_or_else(|| RoundError::NonFinite(format!("entry ({i},{j})")))?;
            r[i][j] = q.clone();
            r[j][i] = q;
        }
    }
    Ok(r)
}

/// The polynomial `mᵀQm`.
pub fn gram_polynomial(
    basis: &[Monomial],
    q: &[Vec<BigRational>],
    nvars: usize,
) -> Polynomial<BigRational> {
    let mut p = Polynomial::zero(nvars);
    for (i, row) in q.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            p.add_term(basis[i].mul(&basis[j]), x.clone());
        }
    }
    p
}

/// Orthogonal projection of `q` onto `{Q : mᵀQm = target}` (see the module documentation).
pub fn project_onto_identity(
    basis: &[Monomial],
    q: &[Vec<BigRational>],
    target: &Polynomial<BigRational>,
) -> Result<Vec<Vec<BigRational>>, RoundError> {
    let n = basis.len();
    let mut classes: BTreeMap<Monomial, Vec<(usize, usize)>> = BTreeMap::new();
    for i in 0..n {
        for j in 0..n {
            classes
                .entry(basis[i].mul(&basis[j]))
                .or_default()
                .push((i, j));
        }
    }
    for (m, _) in target.terms() {
        if !classes.contains_key(m) {
            return Err(RoundError::UncoveredMonomial(m.to_string()));
        }
    }
    let mut out: Vec<Vec<BigRational>> = q.to_vec();
    for (alpha, entries) in &classes {
        let current: BigRational = entries
            .iter()
            .fold(BigRational::zero(), |s, &(i, j)| s + &q[i][j]);
        let gap = target.coeff(alpha) - current;
        if gap.is_zero() {
            continue;
        }
        let share = gap / BigRational::from_integer(BigInt::from(entries.len()));
        for &(i, j) in entries {
            out[i][j] = &out[i][j] + &share;
        }
    }
    Ok(out)
}

/// Conversion of a basis to the kernel's exponent vectors.
pub fn kernel_basis(basis: &[Monomial]) -> Vec<Vec<u32>> {
    basis.iter().map(|m| m.exponents().to_vec()).collect()
}

/// Conversion of a rational polynomial to the kernel's type.
pub fn kernel_poly(p: &Polynomial<BigRational>) -> safeswitch_kernel::Poly {
    safeswitch_kernel::Poly::from_terms(
        p.nvars(),
        p.terms().map(|(m, c)| (m.exponents().to_vec(), c.clone())),
    )
}
