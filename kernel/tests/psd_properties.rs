//! Property tests of the exact PSD check against matrices whose definiteness is known by
//! construction.

#![allow(clippy::needless_range_loop)] // matrix code reads best with indices

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{Signed, Zero};
use proptest::prelude::*;
use safeswitch_kernel::{PsdError, check_pd, check_psd};

fn q(n: i64) -> BigRational {
    BigRational::from_integer(BigInt::from(n))
}

/// `L Lᵀ` for an integer lower-triangular `L` (rank ≤ n).
fn gram_of(l: &[Vec<i64>]) -> Vec<Vec<BigRational>> {
    let n = l.len();
    let mut m = vec![vec![BigRational::zero(); n]; n];
    for i in 0..n {
        for j in 0..n {
            let mut s = BigRational::zero();
            for (a, b) in l[i].iter().zip(&l[j]) {
                s += q(a * b);
            }
            m[i][j] = s;
        }
    }
    m
}

fn quad(m: &[Vec<BigRational>], v: &[i64]) -> BigRational {
    let mut s = BigRational::zero();
    for i in 0..m.len() {
        for j in 0..m.len() {
            s += &m[i][j] * q(v[i] * v[j]);
        }
    }
    s
}

fn factor_strategy() -> impl Strategy<Value = (Vec<Vec<i64>>, Vec<i64>)> {
    (1usize..9).prop_flat_map(|n| {
        (
            prop::collection::vec(prop::collection::vec(-6i64..=6, n), n),
            prop::collection::vec(-4i64..=4, n),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// `L Lᵀ + εI` is positive definite for every ε > 0 (and `L Lᵀ` itself is PSD, even when
    /// singular).
    #[test]
    fn llt_plus_eps_accepted((l, _v) in factor_strategy(), eps_den in 1i64..1_000_000) {
        let mut m = gram_of(&l);
        prop_assert!(check_psd(&m).is_ok());
        for (i, row) in m.iter_mut().enumerate() {
            row[i] += BigRational::new(BigInt::from(1), BigInt::from(eps_den));
        }
        prop_assert!(check_pd(&m).is_ok());
    }

    /// Subtracting `t vvᵀ` with `t` just past `vᵀMv / |v|⁴` makes `vᵀ M' v < 0`: rejected.
    #[test]
    fn planted_negative_direction_rejected((l, v) in factor_strategy()) {
        prop_assume!(v.iter().any(|&x| x != 0));
        let m = gram_of(&l);
        let vv: i64 = v.iter().map(|x| x * x).sum();
        let t = quad(&m, &v) / q(vv * vv) + BigRational::new(1.into(), 1000.into());
        let n = m.len();
        let mut m2 = m.clone();
        for i in 0..n {
            for j in 0..n {
                m2[i][j] -= &t * q(v[i] * v[j]);
            }
        }
        prop_assert!(quad(&m2, &v).is_negative());
        let r = check_psd(&m2);
        prop_assert!(
            matches!(r, Err(PsdError::NegativePivot { .. }) | Err(PsdError::ZeroPivotNonzeroColumn { .. })),
            "accepted an indefinite matrix: {:?}", r
        );
    }
}
