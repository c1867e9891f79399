//! Sum-of-squares programming: the floating-point search ([`program`]), exact rounding
//! ([`round`]), and the smallest complete use of both, a certified global lower bound.

pub mod program;
pub mod round;
pub mod svec;

pub use program::{GramVar, Identity, ScalarVar, SolveError, SosProgram, SosSolution};
pub use round::{RoundError, Rounding};

use crate::poly::{Polynomial, graded_basis};
use crate::rational::{round_to_denominator, simplest_within, to_f64};
use num_bigint::BigInt;
use num_rational::BigRational;
use safeswitch_kernel as kernel;

/// Everything that can stop an SoS computation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SosError {
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error(transparent)]
    Round(#[from] RoundError),
    #[error("invalid problem: {0}")]
    Invalid(String),
    #[error(
        "no rounding of the floating-point solution passed the exact kernel (last failure: {0})"
    )]
    RoundingFailed(String),
}

/// The rounding schedules tried, in order: small denominators first (they recover exact
/// answers such as 9/16 when the optimum is rational), then dyadic ones of growing precision
/// (Peyrl–Parrilo for strictly feasible solutions).
pub fn rounding_schedule() -> Vec<Rounding> {
    vec![
        Rounding::Simplest(1e-7),
        Rounding::Simplest(1e-5),
        Rounding::dyadic(24),
        Rounding::dyadic(36),
        Rounding::dyadic(48),
    ]
}

/// A certified lower bound `γ ≤ p(x)` for all `x ∈ ℝⁿ`, accepted by the kernel.
#[derive(Clone, Debug)]
pub struct LowerBound {
    pub gamma: BigRational,
    pub gram: kernel::Gram,
    /// The floating-point optimum of the SDP (not a proof of anything).
    pub float_gamma: f64,
}

/// Largest `γ` with `p − γ` a sum of squares, rounded to an exact certificate.
pub fn sos_lower_bound(p: &Polynomial<BigRational>) -> Result<LowerBound, SosError> {
    let n = p.nvars();
    let deg = p.degree();
    if deg % 2 == 1 {
        return Err(SosError::Invalid(format!(
            "a polynomial of odd degree {deg} has no global lower bound"
        )));
    }
    let pf = p.to_f64();
    let basis = graded_basis(n, 0, deg / 2);
    let one = Polynomial::constant(n, 1.0);
    let minus_one = Polynomial::constant(n, -1.0);

    let mut prog = SosProgram::new(n);
    let gamma = prog.scalar(None, None);
    let q = prog.gram(basis.clone());
    prog.add_identity(Identity {
        constant: pf.clone(),
        scalar_terms: vec![(gamma, minus_one.clone())],
        gram_terms: vec![(q, minus_one.clone())],
        composed_terms: vec![],
    });
    prog.minimize(gamma, -1.0);
    let sol = prog.solve()?;
    let gf = sol.scalar(gamma);

    // Candidates for γ: the simplest nearby rational (exact optimum), then slightly lower
    // values with a strictly feasible Gram matrix.
    let scale = gf.abs().max(1.0);
    let mut candidates: Vec<BigRational> = Vec::new();
    candidates.extend(simplest_within(gf, 1e-7 * scale));
    for back in [1e-7, 1e-5, 1e-3] {
        candidates.extend(round_to_denominator(
            gf - back * scale,
            &(BigInt::from(1u8) << 40u32),
        ));
    }
    let limits = kernel::Limits::default();
    let kp = round::kernel_poly(p);
    let mut last = String::from("no candidate");
    for g in candidates {
        // Re-solve with γ fixed, maximising the margin, so the Gram matrix is as central as
        // the face allows.
        let mut prog = SosProgram::new(n);
        let tau = prog.scalar(None, Some(1.0));
        let q = prog.gram(basis.clone());
        prog.set_margin(tau);
        prog.minimize(tau, -1.0);
        prog.add_identity(Identity {
            constant: pf.sub(&one.scale(&to_f64(&g))),
            scalar_terms: vec![],
            gram_terms: vec![(q, minus_one.clone())],
            composed_terms: vec![],
        });
        let Ok(sol) = prog.solve() else { continue };
        let target = p.sub(&Polynomial::constant(n, g.clone()));
        for rounding in rounding_schedule() {
            let rounded = round::round_symmetric(sol.gram(q), &rounding)?;
            let projected = round::project_onto_identity(&basis, &rounded, &target)?;
            let gram = kernel::Gram {
                basis: round::kernel_basis(&basis),
                matrix: projected,
            };
            match kernel::check_lower_bound(&kp, &g, &gram, &limits) {
                Ok(()) => {
                    return Ok(LowerBound {
                        gamma: g,
                        gram,
                        float_gamma: gf,
                    });
                }
                Err(e) => last = e.to_string(),
            }
        }
    }
    Err(SosError::RoundingFailed(last))
}
