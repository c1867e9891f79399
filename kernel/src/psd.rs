//! Exact positive-semidefiniteness of rational symmetric matrices.
//!
//! Justification: `proofs/psd-bareiss.md`.
//!
//! The matrix is scaled by the (positive) least common multiple of its denominators, which
//! preserves semidefiniteness, and then reduced by fraction-free Gaussian elimination
//! (Bareiss) in the natural order, without pivoting. At step k the pivot equals
//! `det(M[K∪{k}, K∪{k}])`, where K is the set of earlier accepted pivots, so its sign is the
//! sign of the k-th pivot of the LDLᵀ factorisation. The rules are those of LDLᵀ for
//! semidefinite matrices:
//!
//! * a negative pivot ⇒ not PSD;
//! * a zero pivot ⇒ the rest of its column (in the current Schur complement) must be zero,
//!   and then the index is dropped — the Schur complement with a zero row and column is PSD iff
//!   it is PSD without them, and Bareiss values of the other entries do not depend on the
//!   dropped index, so every later division stays exact;
//! * otherwise the pivot is positive and is accepted.

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use std::fmt;

/// Why a matrix is not (semi)definite, or not a valid symmetric matrix. Indices are 0-based.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PsdError {
    /// Rows of different lengths, or not square.
    NotSquare {
        rows: usize,
        bad_row: usize,
        len: usize,
    },
    /// `M[row][col] != M[col][row]`.
    NotSymmetric { row: usize, col: usize },
    /// The Bareiss pivot at `pivot` is negative: the leading minor on the accepted pivots plus
    /// `pivot` has the wrong sign.
    NegativePivot { pivot: usize },
    /// The pivot at `pivot` is zero but the entry in row `row` of its column is not.
    ZeroPivotNonzeroColumn { pivot: usize, row: usize },
    /// A definite matrix was required and the pivot at `pivot` is zero.
    ZeroPivot { pivot: usize },
    /// The integer-scaled matrix is too large for exact elimination within bounded time
    /// (`bits` is the common denominator's size, or the matrix order times the largest scaled
    /// entry's size).
    TooLarge {
        what: &'static str,
        bits: u64,
        limit: u64,
    },
}

/// Largest common denominator (in bits) accepted for elimination. Genuine certificates have
/// dyadic denominators (≤ 2⁴⁸) times small integers.
pub const MAX_LCM_BITS: u64 = 4_096;
/// Largest `n · max_bits(scaled entry)`: Bareiss entries are minors, bounded by about this many
/// bits, which bounds the cost of each of the ~n³/3 steps.
pub const MAX_ELIMINATION_BITS: u64 = 16_384;

impl fmt::Display for PsdError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PsdError::NotSquare { rows, bad_row, len } => write!(
                f,
                "not square: {rows} rows but row {bad_row} has {len} entries"
            ),
            PsdError::NotSymmetric { row, col } => {
                write!(
                    f,
                    "not symmetric: entry ({row},{col}) differs from ({col},{row})"
                )
            }
            PsdError::NegativePivot { pivot } => write!(f, "negative pivot at index {pivot}"),
            PsdError::ZeroPivotNonzeroColumn { pivot, row } => write!(
                f,
                "zero pivot at index {pivot} with nonzero entry in row {row} of its column"
            ),
            PsdError::ZeroPivot { pivot } => {
                write!(f, "zero pivot at index {pivot} (definiteness required)")
            }
            PsdError::TooLarge { what, bits, limit } => {
                write!(
                    f,
                    "too large for exact elimination: {what} has {bits} bits (limit {limit})"
                )
            }
        }
    }
}

impl std::error::Error for PsdError {}

/// Checks that `m` is square and exactly symmetric.
#[allow(clippy::needless_range_loop)] // (i, j) against (j, i) reads best with indices
pub fn check_symmetric(m: &[Vec<BigRational>]) -> Result<(), PsdError> {
    let n = m.len();
    for (i, row) in m.iter().enumerate() {
        if row.len() != n {
            return Err(PsdError::NotSquare {
                rows: n,
                bad_row: i,
                len: row.len(),
            });
        }
    }
    for i in 0..n {
        for j in (i + 1)..n {
            if m[i][j] != m[j][i] {
                return Err(PsdError::NotSymmetric { row: i, col: j });
            }
        }
    }
    Ok(())
}

/// `m ⪰ 0` exactly (see the module documentation).
pub fn check_psd(m: &[Vec<BigRational>]) -> Result<(), PsdError> {
    bareiss(m, false)
}

/// `m ≻ 0` exactly: every pivot strictly positive.
pub fn check_pd(m: &[Vec<BigRational>]) -> Result<(), PsdError> {
    bareiss(m, true)
}

/// Integer matrix `L·m` with `L` the lcm of all denominators (symmetry has been checked).
/// Refuses matrices whose scaling or elimination would be unboundedly expensive.
fn integer_scaled(m: &[Vec<BigRational>]) -> Result<Vec<Vec<BigInt>>, PsdError> {
    let mut lcm = BigInt::one();
    for row in m {
        for x in row {
            // BigRational keeps denominators positive; the absolute value guards raw values.
            lcm = lcm.lcm(&x.denom().abs());
            if lcm.bits() > MAX_LCM_BITS {
                return Err(PsdError::TooLarge {
                    what: "the common denominator",
                    bits: lcm.bits(),
                    limit: MAX_LCM_BITS,
                });
            }
        }
    }
    let scaled: Vec<Vec<BigInt>> = m
        .iter()
        .map(|row| {
            row.iter()
                .map(|x| {
                    let q = x.numer() * (&lcm / x.denom().abs());
                    if x.denom().is_negative() { -q } else { q }
                })
                .collect()
        })
        .collect();
    let widest = scaled.iter().flatten().map(BigInt::bits).max().unwrap_or(0);
    let work = widest.saturating_mul(m.len() as u64);
    if work > MAX_ELIMINATION_BITS {
        return Err(PsdError::TooLarge {
            what: "order × widest scaled entry",
            bits: work,
            limit: MAX_ELIMINATION_BITS,
        });
    }
    Ok(scaled)
}

fn bareiss(m: &[Vec<BigRational>], strict: bool) -> Result<(), PsdError> {
    check_symmetric(m)?;
    let n = m.len();
    let mut a = integer_scaled(m)?;
    let mut active = vec![true; n];
    let mut prev = BigInt::one();
    for k in 0..n {
        let pivot = a[k][k].clone();
        if pivot.is_negative() {
            return Err(PsdError::NegativePivot { pivot: k });
        }
        if pivot.is_zero() {
            if strict {
                return Err(PsdError::ZeroPivot { pivot: k });
            }
            for i in (k + 1)..n {
                if active[i] && !a[k][i].is_zero() {
                    return Err(PsdError::ZeroPivotNonzeroColumn { pivot: k, row: i });
                }
            }
            active[k] = false;
            continue;
        }
        // Update the upper triangle of the trailing active block.
        for i in (k + 1)..n {
            if !active[i] {
                continue;
            }
            for j in i..n {
                if !active[j] {
                    continue;
                }
                let num = &pivot * &a[i][j] - &a[k][i] * &a[k][j];
                // Exact by Sylvester's identity (Bareiss); `prev` > 0.
                a[i][j] = num / &prev;
            }
        }
        prev = pivot;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(n: i64, d: i64) -> BigRational {
        BigRational::new(n.into(), d.into())
    }
    fn mat(rows: &[&[i64]]) -> Vec<Vec<BigRational>> {
        rows.iter()
            .map(|r| r.iter().map(|&x| q(x, 1)).collect())
            .collect()
    }

    #[test]
    fn identity_and_singular_psd() {
        assert!(check_pd(&mat(&[&[1, 0], &[0, 1]])).is_ok());
        // rank one, PSD not PD
        let m = mat(&[&[1, 2], &[2, 4]]);
        assert!(check_psd(&m).is_ok());
        assert_eq!(check_pd(&m), Err(PsdError::ZeroPivot { pivot: 1 }));
    }

    #[test]
    fn zero_pivot_rule() {
        // [[0,1],[1,5]] has determinant -1: indefinite.
        let m = mat(&[&[0, 1], &[1, 5]]);
        assert_eq!(
            check_psd(&m),
            Err(PsdError::ZeroPivotNonzeroColumn { pivot: 0, row: 1 })
        );
        // zero row/column in the middle is skipped and the rest is still checked exactly
        let m = mat(&[&[4, 0, 2], &[0, 0, 0], &[2, 0, 1]]);
        assert!(check_psd(&m).is_ok());
        let m = mat(&[&[4, 0, 2], &[0, 0, 0], &[2, 0, 0]]);
        assert_eq!(check_psd(&m), Err(PsdError::NegativePivot { pivot: 2 }));
    }

    #[test]
    fn asymmetric_rejected() {
        let mut m = mat(&[&[2, 1], &[1, 2]]);
        m[0][1] = q(3, 2);
        assert_eq!(
            check_psd(&m),
            Err(PsdError::NotSymmetric { row: 0, col: 1 })
        );
        let ragged = vec![vec![q(1, 1)], vec![q(1, 1), q(1, 1)]];
        assert!(matches!(
            check_psd(&ragged),
            Err(PsdError::NotSquare { .. })
        ));
    }

    /// Distinct prime denominators make the common denominator huge; the check refuses before
    /// eliminating (this used to take minutes for 48×48).
    #[test]
    #[allow(clippy::needless_range_loop)] // symmetric fill by (i, j)
    fn huge_common_denominator_is_refused_quickly() {
        let n = 40;
        let mut sieve = vec![true; 200_000];
        let primes: Vec<i64> = (2..sieve.len())
            .filter(|&i| {
                if !sieve[i] {
                    return false;
                }
                let mut j = i * i;
                while j < sieve.len() {
                    sieve[j] = false;
                    j += i;
                }
                true
            })
            .map(|p| p as i64)
            .skip(10_000)
            .collect();
        let mut m = vec![vec![q(0, 1); n]; n];
        let mut k = 0;
        for i in 0..n {
            for j in i..n {
                let x = if i == j {
                    q(n as i64, 1)
                } else {
                    q(1, primes[k])
                };
                k += 1;
                m[i][j] = x.clone();
                m[j][i] = x;
            }
        }
        assert!(matches!(check_psd(&m), Err(PsdError::TooLarge { .. })));
    }

    #[test]
    fn rational_entries() {
        // [[1/3, 1/2],[1/2, 3/4]]: det = 1/4 - 1/4 = 0 → PSD, singular.
        let m = vec![vec![q(1, 3), q(1, 2)], vec![q(1, 2), q(3, 4)]];
        assert!(check_psd(&m).is_ok());
        let m = vec![vec![q(1, 3), q(1, 2)], vec![q(1, 2), q(3, 4) - q(1, 1000)]];
        assert_eq!(check_psd(&m), Err(PsdError::NegativePivot { pivot: 1 }));
    }
}
