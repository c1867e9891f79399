//! Size limits: the kernel refuses oversized input before doing any expensive arithmetic, so
//! that a hostile certificate cannot make it run out of time or memory.

use crate::poly::Poly;
use crate::sos::KernelError;
use num_rational::BigRational;

/// Limits on the objects a certificate may contain. The defaults are generous for the
/// problems safeswitch produces (states of dimension ≤ 12, Gram matrices of a few hundred rows)
/// and small enough that the cost of every check is bounded before it starts (see also
/// `psd::MAX_LCM_BITS` and `psd::MAX_ELIMINATION_BITS`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Bits of a numerator or denominator.
    pub max_bits: u64,
    /// Rows of any matrix.
    pub max_matrix: usize,
    /// Total degree of any polynomial or monomial.
    pub max_degree: u32,
    /// Number of state variables.
    pub max_nvars: usize,
    /// Terms of any polynomial.
    pub max_terms: usize,
    /// Total bits (numerators and denominators) of one matrix: bounds the cost of exact
    /// elimination, whose intermediate entries are minors.
    pub max_matrix_bits: u64,
    /// Monomials of degree ≤ 2·deg(ρ) in n variables, `C(n + 2d, n)`: bounds the size of the
    /// polynomials the basin check expands (V∘ρ̃), whatever the certificate's sparsity.
    pub max_expanded_terms: u64,
    /// Estimated coefficient products of the basin check, `n² · C(n + d, n)²`.
    pub max_expansion_work: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_bits: 4_096,
            max_matrix: 128,
            max_degree: 16,
            max_nvars: 12,
            max_terms: 20_000,
            max_matrix_bits: 1 << 18,
            max_expanded_terms: 100_000,
            max_expansion_work: 1_000_000,
        }
    }
}

impl Limits {
    pub fn check_rational(&self, context: &str, x: &BigRational) -> Result<(), KernelError> {
        let bits = x.numer().bits().max(x.denom().bits());
        if bits > self.max_bits {
            return Err(KernelError::Limit {
                context: context.to_string(),
                what: format!("a number with {bits} bits (limit {})", self.max_bits),
            });
        }
        Ok(())
    }

    /// `C(n + k, n)`, saturating.
    pub fn monomial_count(n: usize, k: u32) -> u64 {
        let mut c: u64 = 1;
        for i in 1..=u64::from(k) {
            // c = C(n + i, i) from C(n + i − 1, i − 1); exact at every step.
            c = match c.checked_mul(n as u64 + i) {
                Some(x) => x / i,
                None => return u64::MAX,
            };
        }
        c
    }

    pub fn check_matrix(&self, context: &str, m: &[Vec<BigRational>]) -> Result<(), KernelError> {
        if m.len() > self.max_matrix {
            return Err(KernelError::Limit {
                context: context.to_string(),
                what: format!("{} rows (limit {})", m.len(), self.max_matrix),
            });
        }
        for row in m {
            if row.len() > self.max_matrix {
                return Err(KernelError::Limit {
                    context: context.to_string(),
                    what: format!("a row of {} entries (limit {})", row.len(), self.max_matrix),
                });
            }
            for x in row {
                self.check_rational(context, x)?;
            }
        }
        let total: u64 = m
            .iter()
            .flatten()
            .map(|x| x.numer().bits() + x.denom().bits())
            .sum();
        if total > self.max_matrix_bits {
            return Err(KernelError::Limit {
                context: context.to_string(),
                what: format!(
                    "a matrix of {total} bits in all (limit {})",
                    self.max_matrix_bits
                ),
            });
        }
        Ok(())
    }

    pub fn check_poly(&self, context: &str, p: &Poly) -> Result<(), KernelError> {
        if p.nvars() > self.max_nvars {
            return Err(KernelError::Limit {
                context: context.to_string(),
                what: format!("{} variables (limit {})", p.nvars(), self.max_nvars),
            });
        }
        let terms = p.terms().count();
        if terms > self.max_terms {
            return Err(KernelError::Limit {
                context: context.to_string(),
                what: format!("{terms} terms (limit {})", self.max_terms),
            });
        }
        for (e, c) in p.terms() {
            if e.len() != p.nvars() {
                return Err(KernelError::Shape {
                    context: context.to_string(),
                    what: format!(
                        "a monomial with {} exponents in {} variables",
                        e.len(),
                        p.nvars()
                    ),
                });
            }
            let d: u64 = e.iter().map(|&k| u64::from(k)).sum();
            if d > u64::from(self.max_degree) {
                return Err(KernelError::Limit {
                    context: context.to_string(),
                    what: format!("degree {d} (limit {})", self.max_degree),
                });
            }
            self.check_rational(context, c)?;
        }
        Ok(())
    }
}
