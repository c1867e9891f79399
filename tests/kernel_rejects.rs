//! The kernel rejects every kind of false basin certificate, naming what failed. Each case
//! starts from a genuine certificate (accepted) and breaks one thing.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::One;
use safeswitch::basin::{BasinOptions, certify_basin};
use safeswitch::expr::{parse_map, parse_vector};
use safeswitch_kernel::{BasinCertificate, KernelError, Limits, PsdError, check_basin};

fn genuine() -> BasinCertificate {
    let (map, z, _) = safeswitch::examples::find("planar-quadratic").unwrap();
    let basin = certify_basin(
        &parse_map(map).unwrap(),
        &parse_vector(z).unwrap(),
        &BasinOptions::default(),
    )
    .expect("basin");
    basin.certificate
}

fn check(c: &BasinCertificate) -> Result<(), KernelError> {
    check_basin(c, &Limits::default())
}

#[test]
fn genuine_certificate_is_accepted() {
    check(&genuine()).expect("accepted");
}

#[test]
fn planted_negative_eigenvalue_in_gram_matrix() {
    let mut c = genuine();
    // Q' = Q − t·vvᵀ with v = e₀ − e₁ and t = vᵀQv/|v|⁴ + 1/1000, so vᵀQ'v < 0 while the
    // diagonal may stay positive.
    let q = &c.remainder.matrix;
    let vqv = &q[0][0] + &q[1][1] - &q[0][1] - &q[1][0];
    let t = vqv / BigRational::from_integer(4.into()) + BigRational::new(1.into(), 1000.into());
    let v = [1i64, -1];
    for (i, vi) in v.iter().enumerate() {
        for (j, vj) in v.iter().enumerate() {
            let x = c.remainder.matrix[i][j].clone();
            c.remainder.matrix[i][j] = x - &t * BigRational::from_integer((vi * vj).into());
        }
    }
    match check(&c) {
        Err(KernelError::Matrix {
            context,
            error: PsdError::NegativePivot { .. } | PsdError::ZeroPivotNonzeroColumn { .. },
        }) => assert_eq!(context, "Q"),
        other => panic!("expected Q rejected as indefinite, got {other:?}"),
    }
}

#[test]
fn identity_off_by_one_unit_in_the_last_digit() {
    let mut c = genuine();
    // Change one Gram entry by one unit of its own denominator (symmetrically, so that only
    // the identity can catch it).
    let (i, j) = (0, 1);
    let x = c.remainder.matrix[i][j].clone();
    let unit = BigRational::new(BigInt::one(), x.denom().clone());
    c.remainder.matrix[i][j] = &x + &unit;
    c.remainder.matrix[j][i] = &x + &unit;
    match check(&c) {
        Err(KernelError::IdentityMismatch { monomial, .. }) => assert_eq!(monomial, vec![1, 1]),
        other => panic!("expected an identity mismatch, got {other:?}"),
    }
    // The same for a coefficient of the map: the fixed point breaks or the identity does.
    let mut c = genuine();
    let e = c.map[1].terms().next().map(|(e, _)| e.clone()).unwrap();
    let old = c.map[1].coeff(&e);
    let unit = BigRational::new(BigInt::one(), old.denom().clone() * BigInt::from(10));
    c.map[1].add_term(e, unit);
    assert!(matches!(
        check(&c),
        Err(KernelError::IdentityMismatch { .. } | KernelError::NotFixedPoint { .. })
    ));
}

#[test]
fn asymmetric_gram_matrix() {
    let mut c = genuine();
    let x = c.multiplier.matrix[0][1].clone();
    c.multiplier.matrix[0][1] = x + BigRational::new(1.into(), 1000.into());
    match check(&c) {
        Err(KernelError::Matrix {
            context,
            error: PsdError::NotSymmetric { row: 0, col: 1 },
        }) => {
            assert_eq!(context, "S")
        }
        other => panic!("expected asymmetric S, got {other:?}"),
    }
}

#[test]
fn zero_pivot_with_nonzero_column() {
    let mut c = genuine();
    // Zero the first diagonal entry of S but keep its off-diagonal entries.
    c.multiplier.matrix[0][0] = BigRational::from_integer(0.into());
    assert!(!c.multiplier.matrix[0][1].eq(&BigRational::from_integer(0.into())));
    match check(&c) {
        Err(KernelError::Matrix {
            context,
            error: PsdError::ZeroPivotNonzeroColumn { pivot: 0, .. },
        }) => {
            assert_eq!(context, "S")
        }
        other => panic!("expected a zero pivot with nonzero column in S, got {other:?}"),
    }
}

#[test]
fn raised_level_is_rejected() {
    let mut c = genuine();
    c.level = &c.level * BigRational::new(11.into(), 10.into());
    assert!(matches!(
        check(&c),
        Err(KernelError::IdentityMismatch { .. })
    ));
}

#[test]
fn decay_and_fixed_point_and_p_are_checked() {
    let mut c = genuine();
    c.decay = BigRational::one();
    assert!(matches!(check(&c), Err(KernelError::Range { .. })));
    let mut c = genuine();
    c.fixed_point[0] = BigRational::new(1.into(), 3.into());
    assert!(matches!(
        check(&c),
        Err(KernelError::NotFixedPoint { component: 0, .. })
    ));
    let mut c = genuine();
    c.lyapunov[1][1] = BigRational::from_integer(0.into()) - BigRational::one();
    assert!(matches!(check(&c), Err(KernelError::Matrix { .. })));
}

#[test]
fn oversized_numbers_are_refused_by_the_limits() {
    let mut c = genuine();
    c.level = BigRational::new(BigInt::one() << 100_000u32, BigInt::one());
    match check(&c) {
        Err(KernelError::Limit { context, .. }) => assert_eq!(context, "level c"),
        other => panic!("expected a limit error, got {other:?}"),
    }
}
