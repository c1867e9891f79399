//! Every size limit at its boundary (the largest accepted object and the smallest refused
//! one), and the polynomial accessors the basin check relies on.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};
use safeswitch_kernel::{KernelError, Limits, Poly};

type Q = BigRational;

fn q(n: i64) -> Q {
    Q::from_integer(BigInt::from(n))
}

/// `2^k` (k + 1 bits).
fn pow2(k: u32) -> Q {
    Q::from_integer(BigInt::one() << k)
}

fn is_limit(r: Result<(), KernelError>, context: &str) -> bool {
    matches!(r, Err(KernelError::Limit { context: c, .. }) if c == context)
}

#[test]
fn rationals_at_the_bit_limit() {
    let l = Limits::default();
    let max = l.max_bits as u32;
    // numerator of exactly max_bits bits: accepted; one bit more: refused
    assert_eq!(l.check_rational("x", &pow2(max - 1)), Ok(()));
    assert!(is_limit(l.check_rational("x", &pow2(max)), "x"));
    // the same on the denominator side and for negative numbers
    assert_eq!(l.check_rational("x", &(Q::one() / pow2(max - 1))), Ok(()));
    assert!(is_limit(
        l.check_rational("x", &(Q::one() / pow2(max))),
        "x"
    ));
    assert!(is_limit(l.check_rational("x", &-pow2(max)), "x"));
    let small = Limits {
        max_bits: 3,
        ..Limits::default()
    };
    assert_eq!(
        small.check_rational("y", &Q::new(7.into(), 5.into())),
        Ok(())
    );
    assert!(is_limit(
        small.check_rational("y", &Q::new(8.into(), 7.into())),
        "y"
    ));
    assert!(is_limit(
        small.check_rational("y", &Q::new(7.into(), 8.into())),
        "y"
    ));
}

#[test]
fn matrices_at_the_row_and_bit_limits() {
    let l = Limits {
        max_matrix: 3,
        ..Limits::default()
    };
    let square = |n: usize, m: usize| vec![vec![Q::zero(); m]; n];
    assert_eq!(l.check_matrix("M", &square(3, 3)), Ok(()));
    assert!(is_limit(l.check_matrix("M", &square(4, 3)), "M"));
    assert!(is_limit(l.check_matrix("M", &square(3, 4)), "M"));
    assert!(is_limit(l.check_matrix("M", &square(4, 4)), "M"));
    // an oversized entry is refused inside a matrix too
    let mut m = square(2, 2);
    m[1][0] = pow2(l.max_bits as u32);
    assert!(is_limit(l.check_matrix("M", &m), "M"));

    // total bits: numerator bits plus denominator bits of every entry
    let l = Limits {
        max_matrix_bits: 10,
        ..Limits::default()
    };
    // 2⁸ has 9 numerator bits, its denominator 1 has 1 bit: 10 in all, at the limit
    assert_eq!(l.check_matrix("M", &[vec![pow2(8)]]), Ok(()));
    assert!(is_limit(l.check_matrix("M", &[vec![pow2(9)]]), "M"));
    // 3/4: 2 + 3 = 5 bits; two of them are 10 (at the limit), three are 15
    let x = Q::new(3.into(), 4.into());
    assert_eq!(l.check_matrix("M", &[vec![x.clone(), x.clone()]]), Ok(()));
    assert!(is_limit(
        l.check_matrix("M", &[vec![x.clone(), x.clone()], vec![x]]),
        "M"
    ));
}

#[test]
fn polynomials_at_the_variable_term_and_degree_limits() {
    let l = Limits {
        max_nvars: 3,
        max_terms: 4,
        max_degree: 5,
        ..Limits::default()
    };
    let x = |n: usize, i: usize| Poly::var(n, i);
    assert_eq!(l.check_poly("p", &x(3, 0)), Ok(()));
    assert!(is_limit(l.check_poly("p", &x(4, 0)), "p"));

    // four terms accepted, five refused
    let terms = |k: u32| Poly::from_terms(1, (0..k).map(|d| (vec![d], Q::one())));
    assert_eq!(l.check_poly("p", &terms(4)), Ok(()));
    assert!(is_limit(l.check_poly("p", &terms(5)), "p"));

    // total degree 5 accepted, 6 refused (counted over all variables)
    let mono = |e: Vec<u32>| Poly::from_terms(3, [(e, Q::one())]);
    assert_eq!(l.check_poly("p", &mono(vec![2, 2, 1])), Ok(()));
    assert!(is_limit(l.check_poly("p", &mono(vec![2, 2, 2])), "p"));

    // coefficients go through the bit limit; exponent vectors must match the variables
    let big = Poly::from_terms(1, [(vec![0], pow2(l.max_bits as u32))]);
    assert!(is_limit(l.check_poly("p", &big), "p"));
    let bad = Poly::from_terms(2, [(vec![1], Q::one())]);
    assert!(matches!(
        l.check_poly("p", &bad),
        Err(KernelError::Shape { .. })
    ));
}

#[test]
fn monomial_counts_are_binomials() {
    // C(n + k, n)
    assert_eq!(Limits::monomial_count(2, 0), 1);
    assert_eq!(Limits::monomial_count(2, 2), 6);
    assert_eq!(Limits::monomial_count(3, 4), 35);
    assert_eq!(Limits::monomial_count(12, 32), 21_090_682_613);
    assert_eq!(Limits::monomial_count(usize::MAX / 2, 3), u64::MAX);
}

#[test]
fn polynomial_accessors() {
    // p = 3 x0² x1 − 1/2
    let p = Poly::from_terms(
        2,
        [
            (vec![2, 1], q(3)),
            (vec![0, 0], Q::new((-1).into(), 2.into())),
        ],
    );
    assert!(!p.is_zero());
    assert!(Poly::zero(2).is_zero());
    assert_eq!(p.nvars(), 2);
    assert_eq!(p.degree(), 3);
    assert_eq!(p.coeff(&[2, 1]), q(3));
    assert_eq!(p.coeff(&[0, 0]), Q::new((-1).into(), 2.into()));
    assert_eq!(p.coeff(&[1, 1]), Q::zero());
    let terms: Vec<(Vec<u32>, Q)> = p.terms().map(|(e, c)| (e.clone(), c.clone())).collect();
    assert_eq!(
        terms,
        vec![
            (vec![0, 0], Q::new((-1).into(), 2.into())),
            (vec![2, 1], q(3))
        ]
    );
    // p(2, 1) = 12 − 1/2
    assert_eq!(p.eval(&[q(2), q(1)]), Q::new(23.into(), 2.into()));
    // composition with a constant map, exponents 0 included: p(x0, 1) = 3 x0² − 1/2
    let r = p.compose(&[Poly::var(2, 0), Poly::constant(2, q(1))], 2);
    assert_eq!(
        r,
        Poly::from_terms(
            2,
            [
                (vec![2, 0], q(3)),
                (vec![0, 0], Q::new((-1).into(), 2.into()))
            ]
        )
    );
}

#[test]
fn map_limits_at_their_boundaries() {
    use safeswitch_kernel::check_map_limits;
    // n = 3, degree d = 3: ρ_i = x_i³ + x_{i+1}; z* = (3/4, 5/2, 7)
    let n = 3;
    let map: Vec<Poly> = (0..n)
        .map(|i| {
            let mut cube = vec![0; n];
            cube[i] = 3;
            let mut lin = vec![0; n];
            lin[(i + 1) % n] = 1;
            Poly::from_terms(n, [(cube, Q::one()), (lin, Q::one())])
        })
        .collect();
    let z = vec![
        Q::new(BigInt::from(3), BigInt::from(4)),
        Q::new(BigInt::from(5), BigInt::from(2)),
        q(7),
    ];
    let base = Limits::default();
    assert_eq!(check_map_limits(&map, &z, &base), Ok(()));
    let with = |f: &dyn Fn(&mut Limits)| {
        let mut l = base.clone();
        f(&mut l);
        check_map_limits(&map, &z, &l)
    };
    // work n²·C(n + d, n)² = 9·20² = 3600 products
    assert_eq!(with(&|l| l.max_expansion_work = 3600), Ok(()));
    assert!(is_limit(with(&|l| l.max_expansion_work = 3599), "map"));
    // shift bits d·Σ(bits(num) + bits(den)) = 3·((2 + 3) + (3 + 2) + (3 + 1)) = 42
    assert_eq!(with(&|l| l.max_bits = 42), Ok(()));
    assert!(is_limit(with(&|l| l.max_bits = 41), "fixed point"));
    // V∘ρ̃ expands to C(n + 2d, n) = C(9, 3) = 84 monomials
    assert_eq!(with(&|l| l.max_expanded_terms = 84), Ok(()));
    assert!(is_limit(with(&|l| l.max_expanded_terms = 83), "map"));
    // dimension 1..=max_nvars
    assert_eq!(with(&|l| l.max_nvars = 3), Ok(()));
    assert!(is_limit(with(&|l| l.max_nvars = 2), "state"));
    assert!(is_limit(check_map_limits(&[], &[], &base), "state"));
    // shapes: a component missing, a component over the wrong number of variables
    assert!(matches!(
        check_map_limits(&map[..2], &z, &base),
        Err(KernelError::Shape { context, .. }) if context == "map"
    ));
    let mut wrong = map.clone();
    wrong[1] = Poly::var(2, 0);
    assert!(matches!(
        check_map_limits(&wrong, &z, &base),
        Err(KernelError::Shape { context, .. }) if context == "map"
    ));
    // a fixed-point component over the bit limit
    let mut big = z.clone();
    big[2] = pow2(base.max_bits as u32);
    assert!(is_limit(
        check_map_limits(&map, &big, &base),
        "fixed point component 2"
    ));
}

#[test]
fn gram_basis_degree_limit_and_lower_bounds() {
    use safeswitch_kernel::{Gram, check_gram, check_lower_bound};
    let l = Limits::default();
    let d = l.max_degree;
    // a basis monomial of degree exactly max_degree is allowed, one above is refused
    let gram = |e: u32| Gram {
        basis: vec![vec![e, 0]],
        matrix: vec![vec![Q::one()]],
    };
    let mut x2d = vec![0; 2];
    x2d[0] = 2 * d;
    assert_eq!(
        check_gram("g", &gram(d), 2, &l),
        Ok(Poly::from_terms(2, [(x2d, Q::one())]))
    );
    assert!(matches!(
        check_gram("g", &gram(d + 1), 2, &l),
        Err(KernelError::Limit { context, .. }) if context == "g"
    ));
    // γ ≤ x² + 1 for γ = 1 (x² + 1 − 1 = x·1·x); γ = 2 leaves −1 unexplained, γ = 0 leaves 1
    let p = Poly::from_terms(1, [(vec![2], Q::one()), (vec![0], Q::one())]);
    let x = Gram {
        basis: vec![vec![1]],
        matrix: vec![vec![Q::one()]],
    };
    assert_eq!(check_lower_bound(&p, &Q::one(), &x, &l), Ok(()));
    for gamma in [q(2), Q::zero()] {
        assert!(matches!(
            check_lower_bound(&p, &gamma, &x, &l),
            Err(KernelError::IdentityMismatch { context, monomial, .. })
                if context == "lower bound" && monomial == vec![0]
        ));
    }
    // γ over the bit limit is refused before anything is expanded
    assert!(matches!(
        check_lower_bound(&p, &pow2(l.max_bits as u32), &x, &l),
        Err(KernelError::Limit { context, .. }) if context == "lower bound"
    ));
}
