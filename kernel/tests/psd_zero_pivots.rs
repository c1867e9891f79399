//! The exact PSD check on rank-deficient matrices — zero rows and columns, repeated rows,
//! low-rank Gram matrices, congruences `Cᵀ D C` of diagonals with zeros — where its zero-pivot
//! rule decides the answer. The reference is independent of the kernel's elimination:
//! determinants by rational Gaussian elimination with row exchanges, then
//!
//! * `M ⪰ 0` ⇔ every principal minor is ≥ 0, and `M ≻ 0` ⇔ every leading minor is > 0
//!   (Sylvester), and
//! * the exact error the kernel must return, predicted from minors: with `K` the earlier
//!   accepted pivots, the pivot at `k` has the sign of `det M[K∪k, K∪k]`, and the entry `(k, i)`
//!   of the Schur complement is `det M[K∪k, K∪i] / det M[K, K]`.
//!
//! Sizes stay ≤ 6 so that all 2ⁿ − 1 principal minors are cheap.

#![allow(clippy::needless_range_loop)] // matrix code reads best with indices

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;
use safeswitch_kernel::{PsdError, check_pd, check_psd};

type Q = BigRational;
type Matrix = Vec<Vec<Q>>;

fn q(n: i64) -> Q {
    Q::from_integer(BigInt::from(n))
}

fn from_ints(rows: &[&[i64]]) -> Matrix {
    rows.iter()
        .map(|r| r.iter().map(|&x| q(x)).collect())
        .collect()
}

/// `det M[rows, cols]` by Gaussian elimination over the rationals, exchanging rows to find a
/// non-zero pivot.
fn det(m: &Matrix, rows: &[usize], cols: &[usize]) -> Q {
    let k = rows.len();
    assert_eq!(k, cols.len());
    let mut a: Matrix = rows
        .iter()
        .map(|&r| cols.iter().map(|&c| m[r][c].clone()).collect())
        .collect();
    let mut d = Q::one();
    for c in 0..k {
        let Some(p) = (c..k).find(|&r| !a[r][c].is_zero()) else {
            return Q::zero();
        };
        if p != c {
            a.swap(p, c);
            d = -d;
        }
        d *= &a[c][c];
        for r in (c + 1)..k {
            let f = &a[r][c] / &a[c][c];
            for j in c..k {
                let t = &f * &a[c][j];
                a[r][j] -= t;
            }
        }
    }
    d
}

/// Every principal minor ≥ 0.
fn psd_by_minors(m: &Matrix) -> bool {
    let n = m.len();
    (1u32..(1 << n)).all(|mask| {
        let idx: Vec<usize> = (0..n).filter(|&i| mask & (1 << i) != 0).collect();
        !det(m, &idx, &idx).is_negative()
    })
}

/// Every leading minor > 0.
fn pd_by_leading_minors(m: &Matrix) -> bool {
    (1..=m.len()).all(|k| {
        let idx: Vec<usize> = (0..k).collect();
        det(m, &idx, &idx).is_positive()
    })
}

/// What elimination in the natural order with the zero-pivot rule must return, from minors
/// alone; also the number of zero pivots met on the way.
fn predicted(m: &Matrix, strict: bool) -> (Result<(), PsdError>, usize) {
    let n = m.len();
    let mut kept: Vec<usize> = Vec::new();
    let mut zero_pivots = 0;
    for k in 0..n {
        let mut idx = kept.clone();
        idx.push(k);
        let d = det(m, &idx, &idx);
        if d.is_negative() {
            return (Err(PsdError::NegativePivot { pivot: k }), zero_pivots);
        }
        if d.is_zero() {
            zero_pivots += 1;
            if strict {
                return (Err(PsdError::ZeroPivot { pivot: k }), zero_pivots);
            }
            for i in (k + 1)..n {
                let mut cols = kept.clone();
                cols.push(i);
                if !det(m, &idx, &cols).is_zero() {
                    return (
                        Err(PsdError::ZeroPivotNonzeroColumn { pivot: k, row: i }),
                        zero_pivots,
                    );
                }
            }
            continue;
        }
        kept.push(k);
    }
    (Ok(()), zero_pivots)
}

/// The kernel against the reference on one matrix.
fn agrees(m: &Matrix) -> Result<(), String> {
    let psd = check_psd(m);
    let pd = check_pd(m);
    let (want_psd, _) = predicted(m, false);
    let (want_pd, _) = predicted(m, true);
    if psd.is_ok() != psd_by_minors(m) {
        return Err(format!(
            "check_psd = {psd:?} but the principal minors say PSD = {}",
            psd_by_minors(m)
        ));
    }
    if pd.is_ok() != pd_by_leading_minors(m) {
        return Err(format!(
            "check_pd = {pd:?} but the leading minors say PD = {}",
            pd_by_leading_minors(m)
        ));
    }
    if psd != want_psd {
        return Err(format!("check_psd = {psd:?}, expected {want_psd:?}"));
    }
    if pd != want_pd {
        return Err(format!("check_pd = {pd:?}, expected {want_pd:?}"));
    }
    Ok(())
}

fn gram(l: &[Vec<i64>]) -> Matrix {
    let n = l.len();
    let mut m = vec![vec![Q::zero(); n]; n];
    for i in 0..n {
        for j in 0..n {
            m[i][j] = q(l[i].iter().zip(&l[j]).map(|(a, b)| a * b).sum());
        }
    }
    m
}

/// `L Lᵀ` with `L` of size n × r, r < n, some rows zeroed (zero rows and columns of `M`) and
/// some copied from an earlier row (repeated rows of `M`), scaled by a positive rational.
fn rank_deficient() -> impl Strategy<Value = Matrix> {
    (2usize..=6).prop_flat_map(|n| {
        (0..n).prop_flat_map(move |r| {
            (
                prop::collection::vec(prop::collection::vec(-3i64..=3, r), n),
                prop::collection::vec(0u8..6, n),
                prop::collection::vec(0usize..n, n),
                1i64..=7,
                1i64..=5,
            )
                .prop_map(|(mut l, kinds, sources, num, den)| {
                    for i in 0..l.len() {
                        match kinds[i] {
                            0 => l[i].iter_mut().for_each(|x| *x = 0),
                            1 if sources[i] < i => l[i] = l[sources[i]].clone(),
                            _ => {}
                        }
                    }
                    let s = Q::new(BigInt::from(num), BigInt::from(den));
                    gram(&l)
                        .into_iter()
                        .map(|row| row.into_iter().map(|x| x * &s).collect())
                        .collect()
                })
        })
    })
}

/// A rank-deficient PSD matrix with one symmetric change (`M[i][j] += t`, `M[j][i] += t`,
/// possibly on the diagonal): mostly indefinite, often through a zero pivot whose column is not
/// zero.
fn perturbed() -> impl Strategy<Value = Matrix> {
    (rank_deficient(), 0usize..6, 0usize..6, -2i64..=2).prop_map(|(mut m, i, j, t)| {
        let n = m.len();
        let (i, j) = (i % n, j % n);
        m[i][j] += q(t);
        if i != j {
            m[j][i] += q(t);
        }
        m
    })
}

/// `Cᵀ D C` for a diagonal `D` with zeros (and sometimes a negative entry) and an integer `C`
/// (sometimes singular).
fn congruence() -> impl Strategy<Value = Matrix> {
    (1usize..=6).prop_flat_map(|n| {
        (
            prop::collection::vec(prop::sample::select(vec![-1i64, -1, 0, 0, 0, 1, 2]), n),
            prop::collection::vec(prop::collection::vec(-1i64..=1, n), n),
        )
            .prop_map(|(d, c)| {
                let n = d.len();
                let mut m = vec![vec![Q::zero(); n]; n];
                for i in 0..n {
                    for j in 0..n {
                        m[i][j] = q((0..n).map(|k| c[k][i] * d[k] * c[k][j]).sum());
                    }
                }
                m
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// Rank-deficient Gram matrices are PSD (never PD), and the kernel says exactly what the
    /// reference says.
    #[test]
    fn rank_deficient_gram_matrices_are_accepted(m in rank_deficient()) {
        prop_assert!(psd_by_minors(&m));
        prop_assert!(!pd_by_leading_minors(&m));
        prop_assert_eq!(check_psd(&m), Ok(()));
        prop_assert!(check_pd(&m).is_err());
        if let Err(e) = agrees(&m) {
            prop_assert!(false, "{}: {:?}", e, m);
        }
    }

    /// One symmetric change of a singular PSD matrix: the verdict and the error (kind and
    /// indices) are the reference's.
    #[test]
    fn perturbed_singular_matrices_match_the_reference(m in perturbed()) {
        if let Err(e) = agrees(&m) {
            prop_assert!(false, "{}: {:?}", e, m);
        }
    }

    /// Congruences of diagonals with zeros: the verdict and the error are the reference's.
    #[test]
    fn congruences_of_singular_diagonals_match_the_reference(m in congruence()) {
        if let Err(e) = agrees(&m) {
            prop_assert!(false, "{}: {:?}", e, m);
        }
    }
}

/// The generators do reach the zero-pivot rule, and both of its outcomes (dropped index,
/// refused column), in a large share of cases — counted by the reference, not the kernel.
#[test]
fn the_generators_reach_the_zero_pivot_rule_often() {
    let mut runner = TestRunner::deterministic();
    let mut count = |s: &dyn Fn(&mut TestRunner) -> Matrix| {
        let (mut with_zero_pivot, mut refused_column) = (0, 0);
        for _ in 0..300 {
            let m = s(&mut runner);
            let (r, z) = predicted(&m, false);
            if z > 0 {
                with_zero_pivot += 1;
            }
            if matches!(r, Err(PsdError::ZeroPivotNonzeroColumn { .. })) {
                refused_column += 1;
            }
        }
        (with_zero_pivot, refused_column)
    };
    let sample = |st: &dyn Fn() -> BoxedStrategy<Matrix>| {
        let st = st();
        move |r: &mut TestRunner| st.new_tree(r).expect("value").current()
    };
    let gram = sample(&|| rank_deficient().boxed());
    let pert = sample(&|| perturbed().boxed());
    let cong = sample(&|| congruence().boxed());
    let (gz, gr) = count(&gram);
    let (pz, pr) = count(&pert);
    let (cz, cr) = count(&cong);
    // a rank-deficient PSD matrix always has a zero pivot and never a refused column
    assert_eq!((gz, gr), (300, 0));
    assert!(
        pz >= 150 && pr >= 60,
        "perturbed: {pz} zero pivots, {pr} refused"
    );
    assert!(
        cz >= 100 && cr >= 15,
        "congruence: {cz} zero pivots, {cr} refused"
    );
}

/// The matrix of issue 16: a zero pivot at index 1 whose column in the current Schur
/// complement is (−1) while the original entry there is 0. Determinant −1, so not PSD; a rule
/// that looked at the stale entry `a[i][k]` instead of `a[k][i]` would accept it.
#[test]
fn a_zero_pivot_is_judged_on_the_current_schur_complement() {
    let m = from_ints(&[&[1, 1, 1], &[1, 1, 0], &[1, 0, 2]]);
    assert_eq!(det(&m, &[0, 1, 2], &[0, 1, 2]), q(-1));
    assert!(!psd_by_minors(&m));
    assert_eq!(
        check_psd(&m),
        Err(PsdError::ZeroPivotNonzeroColumn { pivot: 1, row: 2 })
    );
    assert_eq!(check_pd(&m), Err(PsdError::ZeroPivot { pivot: 1 }));
    // the same with the zero pivot later and a rational scale
    let m: Matrix = from_ints(&[&[2, 0, 0, 0], &[0, 1, 1, 1], &[0, 1, 1, 0], &[0, 1, 0, 2]])
        .into_iter()
        .map(|r| {
            r.into_iter()
                .map(|x| x * Q::new(3.into(), 7.into()))
                .collect()
        })
        .collect();
    assert_eq!(
        check_psd(&m),
        Err(PsdError::ZeroPivotNonzeroColumn { pivot: 2, row: 3 })
    );
    agrees(&m).unwrap();
}

/// The reference itself on matrices whose answer is known by hand.
#[test]
fn the_reference_is_right_on_known_matrices() {
    let m = from_ints(&[&[0, 1], &[1, 5]]);
    assert!(!psd_by_minors(&m));
    let m = from_ints(&[&[4, 0, 2], &[0, 0, 0], &[2, 0, 1]]);
    assert!(psd_by_minors(&m) && !pd_by_leading_minors(&m));
    let m = from_ints(&[&[2, -1, 0], &[-1, 2, -1], &[0, -1, 2]]);
    assert!(psd_by_minors(&m) && pd_by_leading_minors(&m));
    assert_eq!(det(&m, &[0, 1, 2], &[0, 1, 2]), q(4));
    // a row exchange in the reference's elimination flips the sign
    let m = from_ints(&[&[0, 1], &[1, 0]]);
    assert_eq!(det(&m, &[0, 1], &[0, 1]), q(-1));
    assert_eq!(
        predicted(&m, false).0,
        Err(PsdError::ZeroPivotNonzeroColumn { pivot: 0, row: 1 })
    );
}
