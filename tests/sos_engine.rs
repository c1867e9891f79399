//! The SoS engine: clarabel's svec packing, exact rounding of an optimum, and failures that
//! name the solver status.

#![allow(clippy::needless_range_loop)] // matrix code reads best with indices

use num_rational::BigRational;
use proptest::prelude::*;
use safeswitch::poly::{Monomial, Polynomial, graded_basis};
use safeswitch::rational::parse_rational;
use safeswitch::sos::svec::{pack, svec_index, unpack};
use safeswitch::sos::{Identity, SolveError, SosProgram, sos_lower_bound};

fn r(s: &str) -> BigRational {
    parse_rational(s).unwrap()
}

#[test]
fn svec_order_is_clarabels() {
    // Upper triangle, column by column, off-diagonals times √2.
    let m = vec![
        vec![1.0, 2.0, 4.0],
        vec![2.0, 3.0, 5.0],
        vec![4.0, 5.0, 6.0],
    ];
    let s2 = std::f64::consts::SQRT_2;
    assert_eq!(pack(&m), vec![1.0, 2.0 * s2, 3.0, 4.0 * s2, 5.0 * s2, 6.0]);
    assert_eq!(svec_index(2, 1), 4);
}

proptest! {
    #[test]
    fn svec_round_trip(n in 1usize..=12, seed in prop::collection::vec(-10.0f64..10.0, 78)) {
        let mut m = vec![vec![0.0; n]; n];
        let mut k = 0;
        for i in 0..n {
            for j in i..n {
                m[i][j] = seed[k];
                m[j][i] = seed[k];
                k += 1;
            }
        }
        let back = unpack(&pack(&m));
        for i in 0..n {
            for j in 0..n {
                prop_assert!((back[i][j] - m[i][j]).abs() <= 1e-14 * m[i][j].abs().max(1.0));
            }
        }
        // Packing is an isometry: Frobenius norm equals the Euclidean norm of svec.
        let fro: f64 = m.iter().flatten().map(|x| x * x).sum();
        let sv: f64 = pack(&m).iter().map(|x| x * x).sum();
        prop_assert!((fro - sv).abs() <= 1e-10 * fro.max(1.0));
    }
}

/// (x² + x + 1)² has minimum (3/4)² = 9/16 at x = −1/2; the Gram matrix on that face is
/// unique and rational, so rounding recovers the bound exactly.
#[test]
fn lower_bound_of_square_is_exactly_nine_sixteenths() {
    let x = Polynomial::var(1, 0);
    let base = x.mul(&x).add(&x).add(&Polynomial::constant(1, r("1")));
    let p = base.mul(&base);
    let lb = sos_lower_bound(&p).expect("lower bound");
    assert_eq!(lb.gamma, r("9/16"));
    assert!((lb.float_gamma - 0.5625).abs() < 1e-6);
    let kp = safeswitch::sos::round::kernel_poly(&p);
    safeswitch_kernel::check_lower_bound(&kp, &lb.gamma, &lb.gram, &Default::default())
        .expect("kernel accepts");
}

/// A bivariate quartic with a 6×6 Gram block: (x² − 1)² + (y² − 4)² + (xy − 2)² ≥ 0 with
/// equality at (1, 2), so the certified bound must lie in [−1e-6, 0].
#[test]
fn lower_bound_with_six_by_six_block() {
    let x = Polynomial::var(2, 0);
    let y = Polynomial::var(2, 1);
    let c = |s: &str| Polynomial::constant(2, r(s));
    let a = x.mul(&x).sub(&c("1"));
    let b = y.mul(&y).sub(&c("4"));
    let d = x.mul(&y).sub(&c("2"));
    let p = a.mul(&a).add(&b.mul(&b)).add(&d.mul(&d));
    let lb = sos_lower_bound(&p).expect("lower bound");
    assert!(lb.gamma <= r("0"), "bound {} above the minimum 0", lb.gamma);
    assert!(lb.gamma >= r("-1/1000000"), "bound {} too weak", lb.gamma);
    assert_eq!(lb.gram.matrix.len(), 6);
}

#[test]
fn odd_degree_has_no_lower_bound() {
    let x = Polynomial::var(1, 0);
    let p = x.mul(&x).mul(&x);
    assert!(sos_lower_bound(&p).is_err());
}

/// −1 = mᵀQm with Q ⪰ 0 is infeasible; the error names the solver status.
#[test]
fn infeasible_program_names_the_status() {
    let mut prog = SosProgram::new(1);
    let q = prog.gram(graded_basis(1, 0, 1));
    prog.add_identity(Identity {
        constant: Polynomial::constant(1, 1.0),
        scalar_terms: vec![],
        gram_terms: vec![(q, Polynomial::constant(1, 1.0))],
        composed_terms: vec![],
    });
    match prog.solve() {
        Err(SolveError::Status { status }) => assert!(status.contains("Infeasible"), "{status}"),
        other => panic!("expected an infeasibility status, got {other:?}"),
    }
}

#[test]
fn nonfinite_data_is_refused_before_solving() {
    let mut prog = SosProgram::new(1);
    let q = prog.gram(vec![Monomial::var(1, 0)]);
    prog.add_identity(Identity {
        constant: Polynomial::from_terms(
            1,
            [(Monomial::var(1, 0).mul(&Monomial::var(1, 0)), f64::NAN)],
        ),
        scalar_terms: vec![],
        gram_terms: vec![(q, Polynomial::constant(1, -1.0))],
        composed_terms: vec![],
    });
    assert!(matches!(prog.solve(), Err(SolveError::NonFinite(_))));
}
