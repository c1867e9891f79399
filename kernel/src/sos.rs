//! Exact checking of sum-of-squares identities and of the basin-of-attraction certificate.
//!
//! Justification: `proofs/sos-identity.md` (an identity `p = mᵀQm` with `Q ⪰ 0` proves
//! `p ≥ 0` everywhere) and `proofs/basin-s-procedure.md` (the S-procedure identity proves
//! decay on the sublevel set).

use crate::limits::Limits;
use crate::poly::{Exponents, Poly};
use crate::psd::{PsdError, check_pd, check_psd, check_symmetric};
use num_rational::BigRational;
use num_traits::{One, Signed};
use std::fmt;

/// A Gram certificate `mᵀ Q m`: a list of monomials and a symmetric matrix indexed by them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Gram {
    pub basis: Vec<Exponents>,
    pub matrix: Vec<Vec<BigRational>>,
}

impl Gram {
    /// The polynomial `Σᵢⱼ Qᵢⱼ mᵢ mⱼ` (shape already validated).
    fn polynomial(&self, nvars: usize) -> Poly {
        let mut p = Poly::zero(nvars);
        for (i, row) in self.matrix.iter().enumerate() {
            for (j, qij) in row.iter().enumerate() {
                let e: Exponents = self.basis[i]
                    .iter()
                    .zip(&self.basis[j])
                    .map(|(a, b)| a + b)
                    .collect();
                p.add_term(e, qij.clone());
            }
        }
        p
    }
}

/// A failed obligation. `context` names the object ("Q", "primitive G1 / S", …) so that a
/// user can find it in the certificate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum KernelError {
    /// An input exceeds the kernel's size limits (guards against hostile input).
    Limit { context: String, what: String },
    /// Inconsistent dimensions.
    Shape { context: String, what: String },
    /// A matrix is not symmetric, not PSD, or not PD.
    Matrix { context: String, error: PsdError },
    /// `ρ(z*) ≠ z*` in component `component`.
    NotFixedPoint {
        context: String,
        component: usize,
        value: String,
        expected: String,
    },
    /// A scalar outside its admissible range.
    Range { context: String, what: String },
    /// The two sides of a claimed identity differ at `monomial`.
    IdentityMismatch {
        context: String,
        monomial: Exponents,
        lhs: String,
        rhs: String,
    },
}

impl fmt::Display for KernelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KernelError::Limit { context, what } => {
                write!(f, "{context}: size limit exceeded: {what}")
            }
            KernelError::Shape { context, what } => write!(f, "{context}: wrong shape: {what}"),
            KernelError::Matrix { context, error } => write!(f, "matrix {context}: {error}"),
            KernelError::NotFixedPoint {
                context,
                component,
                value,
                expected,
            } => write!(
                f,
                "{context}: claimed fixed point is not one: component {component} of the map there is {value}, not {expected}"
            ),
            KernelError::Range { context, what } => write!(f, "{context}: {what}"),
            KernelError::IdentityMismatch {
                context,
                monomial,
                lhs,
                rhs,
            } => write!(
                f,
                "{context}: identity fails at monomial with exponents {monomial:?}: left side {lhs}, right side {rhs}"
            ),
        }
    }
}

impl std::error::Error for KernelError {}

impl KernelError {
    /// The same error with `outer` prefixed to its context (e.g. the primitive's name).
    pub fn within(self, outer: &str) -> KernelError {
        let wrap = |c: String| format!("{outer} / {c}");
        match self {
            KernelError::Limit { context, what } => KernelError::Limit {
                context: wrap(context),
                what,
            },
            KernelError::Shape { context, what } => KernelError::Shape {
                context: wrap(context),
                what,
            },
            KernelError::Matrix { context, error } => KernelError::Matrix {
                context: wrap(context),
                error,
            },
            KernelError::Range { context, what } => KernelError::Range {
                context: wrap(context),
                what,
            },
            KernelError::IdentityMismatch {
                context,
                monomial,
                lhs,
                rhs,
            } => KernelError::IdentityMismatch {
                context: wrap(context),
                monomial,
                lhs,
                rhs,
            },
            KernelError::NotFixedPoint {
                context,
                component,
                value,
                expected,
            } => KernelError::NotFixedPoint {
                context: wrap(context),
                component,
                value,
                expected,
            },
        }
    }
}

fn shape(context: &str, what: String) -> KernelError {
    KernelError::Shape {
        context: context.to_string(),
        what,
    }
}

/// Validates the shape of a Gram certificate and checks `Q ⪰ 0` exactly; returns `mᵀQm`.
pub fn check_gram(
    context: &str,
    gram: &Gram,
    nvars: usize,
    limits: &Limits,
) -> Result<Poly, KernelError> {
    limits.check_matrix(context, &gram.matrix)?;
    if gram.matrix.len() != gram.basis.len() {
        return Err(shape(
            context,
            format!(
                "{} basis monomials but a {}-row matrix",
                gram.basis.len(),
                gram.matrix.len()
            ),
        ));
    }
    for (i, m) in gram.basis.iter().enumerate() {
        if m.len() != nvars {
            return Err(shape(
                context,
                format!(
                    "basis monomial {i} has {} exponents, expected {nvars}",
                    m.len()
                ),
            ));
        }
        if m.iter().map(|&e| u64::from(e)).sum::<u64>() > u64::from(limits.max_degree) {
            return Err(KernelError::Limit {
                context: context.to_string(),
                what: format!("basis monomial {i} has degree above {}", limits.max_degree),
            });
        }
    }
    check_symmetric(&gram.matrix).map_err(|error| KernelError::Matrix {
        context: context.to_string(),
        error,
    })?;
    check_psd(&gram.matrix).map_err(|error| KernelError::Matrix {
        context: context.to_string(),
        error,
    })?;
    Ok(gram.polynomial(nvars))
}

/// Compares two polynomials coefficient by coefficient, naming the first (in monomial order)
/// disagreement.
pub fn check_equal(context: &str, lhs: &Poly, rhs: &Poly) -> Result<(), KernelError> {
    let diff = lhs.sub(rhs);
    match diff.terms().next() {
        None => Ok(()),
        Some((e, _)) => Err(KernelError::IdentityMismatch {
            context: context.to_string(),
            monomial: e.clone(),
            lhs: lhs.coeff(e).to_string(),
            rhs: rhs.coeff(e).to_string(),
        }),
    }
}

/// `target = mᵀQm` with `Q ⪰ 0`, which proves `target ≥ 0` on all of ℝⁿ.
pub fn check_sos(
    context: &str,
    target: &Poly,
    gram: &Gram,
    limits: &Limits,
) -> Result<(), KernelError> {
    limits.check_poly(context, target)?;
    let sos = check_gram(context, gram, target.nvars(), limits)?;
    check_equal(context, target, &sos)
}

/// A claimed lower bound `γ ≤ p(x)` for all `x`, proved by `p − γ = mᵀQm`, `Q ⪰ 0`.
pub fn check_lower_bound(
    p: &Poly,
    gamma: &BigRational,
    gram: &Gram,
    limits: &Limits,
) -> Result<(), KernelError> {
    limits.check_rational("lower bound", gamma)?;
    let target = p.sub(&Poly::constant(p.nvars(), gamma.clone()));
    check_sos("lower bound", &target, gram, limits)
}

/// The claim that `B = {z : V(z) ≤ c}`, `V(z) = (z − z*)ᵀP(z − z*)`, is a basin on which the
/// polynomial map `ρ` decays: `V(ρ(z)) ≤ λ·V(z)` for every `z ∈ B`, with `0 < λ < 1`.
///
/// Proof object (in the shifted coordinates `x = z − z*`, `ρ̃(x) = ρ(x + z*) − z*`,
/// `V(x) = xᵀPx`): Gram matrices `S ⪰ 0`, `Q ⪰ 0` with
///
/// ```text
///     λ·V − V∘ρ̃ − s·(c − V) = mᵀQm,      s = nᵀSn.
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BasinCertificate {
    /// The map components ρ₁…ρₙ in the original coordinates `z`.
    pub map: Vec<Poly>,
    pub fixed_point: Vec<BigRational>,
    /// The Lyapunov matrix `P` (must be symmetric positive definite).
    pub lyapunov: Vec<Vec<BigRational>>,
    /// λ, the decay factor per step.
    pub decay: BigRational,
    /// c, the level of the basin.
    pub level: BigRational,
    /// `S`, the Gram matrix of the S-procedure multiplier `s`.
    pub multiplier: Gram,
    /// `Q`, the Gram matrix of the remainder.
    pub remainder: Gram,
}

/// The map in shifted coordinates, `ρ̃(x) = ρ(x + z*) − z*`; also checks `ρ(z*) = z*`.
pub fn shifted_map(map: &[Poly], fixed_point: &[BigRational]) -> Result<Vec<Poly>, KernelError> {
    let n = fixed_point.len();
    let shift: Vec<Poly> = (0..n)
        .map(|i| Poly::var(n, i).add(&Poly::constant(n, fixed_point[i].clone())))
        .collect();
    let mut out = Vec::with_capacity(n);
    for (i, f) in map.iter().enumerate() {
        let value = f.eval(fixed_point);
        if value != fixed_point[i] {
            return Err(KernelError::NotFixedPoint {
                context: "map".into(),
                component: i,
                value: value.to_string(),
                expected: fixed_point[i].to_string(),
            });
        }
        let g = f
            .compose(&shift, n)
            .sub(&Poly::constant(n, fixed_point[i].clone()));
        out.push(g);
    }
    Ok(out)
}

/// The size limits on a map and its fixed point that [`check_basin`] enforces before any
/// arithmetic: dimension, shape, terms, degree and bits of every component, and the cost of
/// expanding V∘ρ̃. A producer calls it before solving anything, so that a map the kernel would
/// refuse is refused first, with the same message.
pub fn check_map_limits(
    map: &[Poly],
    fixed_point: &[BigRational],
    limits: &Limits,
) -> Result<(), KernelError> {
    let n = fixed_point.len();
    if n == 0 || n > limits.max_nvars {
        return Err(KernelError::Limit {
            context: "state".into(),
            what: format!("dimension {n} outside 1..={}", limits.max_nvars),
        });
    }
    if map.len() != n {
        return Err(shape(
            "map",
            format!("{} components for a {n}-dimensional state", map.len()),
        ));
    }
    for (i, f) in map.iter().enumerate() {
        if f.nvars() != n {
            return Err(shape(
                "map",
                format!("component {i} has {} variables, expected {n}", f.nvars()),
            ));
        }
        limits.check_poly(&format!("map component {i}"), f)?;
    }
    for (i, x) in fixed_point.iter().enumerate() {
        limits.check_rational(&format!("fixed point component {i}"), x)?;
    }
    let d = map.iter().map(Poly::degree).max().unwrap_or(0);
    let expanded = Limits::monomial_count(n, 2 * d);
    // The products behind V∘ρ̃: about n² · C(n + d, n)² coefficient multiplications.
    let work = Limits::monomial_count(n, d)
        .saturating_mul(Limits::monomial_count(n, d))
        .saturating_mul((n * n) as u64);
    if work > limits.max_expansion_work {
        return Err(KernelError::Limit {
            context: "map".into(),
            what: format!(
                "degree {d} in {n} variables needs about {work} products to expand V∘ρ̃ (limit {})",
                limits.max_expansion_work
            ),
        });
    }
    // Shifting by z* multiplies coefficient sizes by up to d · Σ bits(z*).
    let shift_bits: u64 = fixed_point
        .iter()
        .map(|x| x.numer().bits() + x.denom().bits())
        .sum::<u64>()
        .saturating_mul(u64::from(d));
    if shift_bits > limits.max_bits {
        return Err(KernelError::Limit {
            context: "fixed point".into(),
            what: format!(
                "degree {d} times {shift_bits} / {d} bits of z* exceeds {} bits",
                limits.max_bits
            ),
        });
    }
    if expanded > limits.max_expanded_terms {
        return Err(KernelError::Limit {
            context: "map".into(),
            what: format!(
                "degree {d} in {n} variables expands to {expanded} monomials (limit {})",
                limits.max_expanded_terms
            ),
        });
    }
    Ok(())
}

/// Checks a [`BasinCertificate`] exactly.
pub fn check_basin(cert: &BasinCertificate, limits: &Limits) -> Result<(), KernelError> {
    check_map_limits(&cert.map, &cert.fixed_point, limits)?;
    let n = cert.fixed_point.len();
    limits.check_rational("decay λ", &cert.decay)?;
    limits.check_rational("level c", &cert.level)?;
    limits.check_matrix("P", &cert.lyapunov)?;
    if cert.lyapunov.len() != n {
        return Err(shape(
            "P",
            format!("{} rows, expected {n}", cert.lyapunov.len()),
        ));
    }
    check_pd(&cert.lyapunov).map_err(|error| KernelError::Matrix {
        context: "P".into(),
        error,
    })?;
    if !cert.decay.is_positive() || cert.decay >= BigRational::one() {
        return Err(KernelError::Range {
            context: "decay λ".into(),
            what: format!("λ = {} is not in (0, 1)", cert.decay),
        });
    }
    if !cert.level.is_positive() {
        return Err(KernelError::Range {
            context: "level c".into(),
            what: format!("c = {} is not positive", cert.level),
        });
    }
    let rho = shifted_map(&cert.map, &cert.fixed_point)?;
    let xs: Vec<Poly> = (0..n).map(|i| Poly::var(n, i)).collect();
    let v = Poly::quadratic_form(&cert.lyapunov, &xs, n);
    let v_rho = Poly::quadratic_form(&cert.lyapunov, &rho, n);
    let s = check_gram("S", &cert.multiplier, n, limits)?;
    let c_minus_v = Poly::constant(n, cert.level.clone()).sub(&v);
    let lhs = v.scale(&cert.decay).sub(&v_rho).sub(&s.mul(&c_minus_v));
    let rhs = check_gram("Q", &cert.remainder, n, limits)?;
    check_equal("basin identity λV − V∘ρ̃ − s(c − V) = mᵀQm", &lhs, &rhs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_traits::Zero;

    fn q(n: i64) -> BigRational {
        BigRational::from_integer(n.into())
    }

    /// A dense high-degree map in many variables would expand to astronomically many terms; the
    /// kernel refuses it before expanding anything.
    #[test]
    fn expansion_size_is_bounded_before_any_work() {
        let n = 12;
        let mut e = vec![0; n];
        e[0] = 16;
        let comp = Poly::from_terms(n, [(e, q(1))]);
        let cert = BasinCertificate {
            map: vec![comp; n],
            fixed_point: vec![BigRational::zero(); n],
            lyapunov: (0..n)
                .map(|i| (0..n).map(|j| q(i64::from(i == j))).collect())
                .collect(),
            decay: BigRational::new(1.into(), 2.into()),
            level: q(1),
            multiplier: Gram {
                basis: vec![],
                matrix: vec![],
            },
            remainder: Gram {
                basis: vec![],
                matrix: vec![],
            },
        };
        match check_basin(&cert, &Limits::default()) {
            Err(KernelError::Limit { context, what }) => {
                assert_eq!(context, "map");
                assert!(
                    what.contains("products") || what.contains("monomials"),
                    "{what}"
                );
            }
            other => panic!("expected a limit error, got {other:?}"),
        }
        assert_eq!(Limits::monomial_count(2, 4), 15);
        assert_eq!(Limits::monomial_count(12, 32), 21_090_682_613);
    }
}
