//! Size limits: the kernel refuses oversized input before doing any expensive arithmetic, so
//! that a hostile certificate cannot make it run out of time or memory.

use crate::poly::Poly;
use crate::sos::KernelError;
use num_rational::BigRational;

/// Limits on the objects a certificate may contain. The defaults are generous for the
/// problems safeswitch produces (states of dimension ≤ 12, Gram matrices of a few hundred rows)
/// and small enough that every check finishes in seconds.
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
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_bits: 65_536,
            max_matrix: 256,
            max_degree: 16,
            max_nvars: 12,
            max_terms: 20_000,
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
