//! Algebraic properties of `safeswitch::poly` and the exact helpers in
//! `safeswitch::rational`.

use std::collections::HashSet;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use proptest::prelude::*;
use safeswitch::poly::{Monomial, NonFiniteCoefficient, Polynomial, graded_basis};
use safeswitch::rational::{
    exact_from_f64, parse_rational, round_to_denominator, simplest_within, to_f64,
};

type Q = BigRational;
type P = Polynomial<Q>;

fn q(n: i64, d: i64) -> Q {
    Q::new(n.into(), d.into())
}

fn qi(n: i64) -> Q {
    Q::from_integer(n.into())
}

// ---------------------------------------------------------------- strategies

fn coeff() -> impl Strategy<Value = Q> {
    (-6i64..=6, 1i64..=4).prop_map(|(n, d)| q(n, d))
}

/// Random polynomial in `n` variables, degree <= `deg`, up to `max_terms` terms.
fn poly(n: usize, deg: u32, max_terms: usize) -> impl Strategy<Value = P> {
    let basis = graded_basis(n, 0, deg);
    prop::collection::vec((prop::sample::select(basis), coeff()), 0..=max_terms)
        .prop_map(move |terms| Polynomial::from_terms(n, terms))
}

fn point(n: usize) -> impl Strategy<Value = Vec<Q>> {
    prop::collection::vec((-7i64..=7, 1i64..=5).prop_map(|(a, b)| q(a, b)), n)
}

/// (p, q, r, x) all in the same number of variables (2 or 3).
fn three_polys_and_point() -> impl Strategy<Value = (P, P, P, Vec<Q>)> {
    (2usize..=3).prop_flat_map(|n| (poly(n, 3, 6), poly(n, 3, 6), poly(n, 3, 6), point(n)))
}

fn binom(n: u64, k: u64) -> u64 {
    (0..k).fold(1u64, |acc, i| acc * (n - i) / (i + 1))
}

fn no_stored_zeros(p: &P) -> bool {
    p.terms().all(|(_, c)| !c.is_zero())
}

// ------------------------------------------------------------ ring axioms

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn addition_is_a_commutative_group((p, r, s, _x) in three_polys_and_point()) {
        let zero = P::zero(p.nvars());
        prop_assert_eq!(&(&p + &r) + &s, &p + &(&r + &s));
        prop_assert_eq!(&p + &r, &r + &p);
        prop_assert_eq!(&p + &zero, p.clone());
        prop_assert!((&p - &p).is_zero());
        prop_assert_eq!(&p + &(-&p), zero);
        prop_assert_eq!(&p - &r, &p + &r.neg());
    }

    #[test]
    fn multiplication_is_associative_commutative_unital((p, r, s, _x) in three_polys_and_point()) {
        let one = P::constant(p.nvars(), Q::one());
        prop_assert_eq!(&(&p * &r) * &s, &p * &(&r * &s));
        prop_assert_eq!(&p * &r, &r * &p);
        prop_assert_eq!(&p * &one, p.clone());
        prop_assert!((&p * &P::zero(p.nvars())).is_zero());
    }

    #[test]
    fn distributivity((p, r, s, _x) in three_polys_and_point()) {
        prop_assert_eq!(&p * &(&r + &s), &(&p * &r) + &(&p * &s));
        prop_assert_eq!(&(&r + &s) * &p, &(&r * &p) + &(&s * &p));
        prop_assert_eq!(&p * &(&r - &s), &(&p * &r) - &(&p * &s));
    }

    #[test]
    fn scale_matches_constant_mul((p, _r, _s, _x) in three_polys_and_point(), c in coeff()) {
        let cp = P::constant(p.nvars(), c.clone());
        prop_assert_eq!(p.scale(&c), &cp * &p);
        prop_assert!(no_stored_zeros(&p.scale(&c)));
    }

    #[test]
    fn results_never_store_zeros((p, r, s, _x) in three_polys_and_point()) {
        prop_assert!(no_stored_zeros(&(&p + &r)));
        prop_assert!(no_stored_zeros(&(&p - &s)));
        prop_assert!(no_stored_zeros(&(&p * &r)));
        prop_assert!(no_stored_zeros(&p.pow(2)));
    }

    // ------------------------------------------------- eval homomorphism

    #[test]
    fn eval_is_a_ring_homomorphism((p, r, _s, x) in three_polys_and_point()) {
        prop_assert_eq!((&p * &r).eval(&x), p.eval(&x) * r.eval(&x));
        prop_assert_eq!((&p + &r).eval(&x), p.eval(&x) + r.eval(&x));
        prop_assert_eq!((&p - &r).eval(&x), p.eval(&x) - r.eval(&x));
        prop_assert_eq!((-&p).eval(&x), -p.eval(&x));
        let n = p.nvars();
        prop_assert_eq!(P::constant(n, qi(5)).eval(&x), qi(5));
        for (i, xi) in x.iter().enumerate() {
            prop_assert_eq!(&P::var(n, i).eval(&x), xi);
        }
    }

    // ---------------------------------------------------------- compose

    #[test]
    fn compose_agrees_with_eval(
        (p, maps, y) in (2usize..=3, 2usize..=3).prop_flat_map(|(n, m)| (
            poly(n, 3, 6),
            prop::collection::vec(poly(m, 2, 4), n),
            point(m),
        ))
    ) {
        let c = p.compose(&maps);
        prop_assert_eq!(c.nvars(), y.len());
        let rho: Vec<Q> = maps.iter().map(|mp| mp.eval(&y)).collect();
        prop_assert_eq!(c.eval(&y), p.eval(&rho));
        prop_assert!(no_stored_zeros(&c));
        prop_assert!(c.degree() <= p.degree() * 2);
    }

    #[test]
    fn compose_with_identity_is_identity((p, _r, _s, _x) in three_polys_and_point()) {
        let n = p.nvars();
        let ids: Vec<P> = (0..n).map(|i| P::var(n, i)).collect();
        prop_assert_eq!(p.compose(&ids), p);
    }

    #[test]
    fn compose_is_a_homomorphism(
        (p, r, maps) in (2usize..=3, 2usize..=3).prop_flat_map(|(n, m)| (
            poly(n, 3, 5),
            poly(n, 3, 5),
            prop::collection::vec(poly(m, 2, 3), n),
        ))
    ) {
        prop_assert_eq!((&p * &r).compose(&maps), &p.compose(&maps) * &r.compose(&maps));
        prop_assert_eq!((&p + &r).compose(&maps), &p.compose(&maps) + &r.compose(&maps));
    }

    // -------------------------------------------------------- pow/degree

    #[test]
    fn pow_is_repeated_mul((p, _r, _s, _x) in three_polys_and_point(), k in 0u32..=4) {
        let mut expect = P::constant(p.nvars(), Q::one());
        for _ in 0..k {
            expect = &expect * &p;
        }
        prop_assert_eq!(p.pow(k), expect);
    }

    #[test]
    fn degree_of_product_is_sum((p, r, _s, _x) in three_polys_and_point()) {
        prop_assume!(!p.is_zero() && !r.is_zero());
        let pr = &p * &r;
        prop_assert!(!pr.is_zero());
        prop_assert_eq!(pr.degree(), p.degree() + r.degree());
        prop_assert_eq!(pr.min_degree(), p.min_degree() + r.min_degree());
    }

    #[test]
    fn truncate_degrees_splits_the_polynomial((p, _r, _s, _x) in three_polys_and_point(), cut in 0u32..=3) {
        let low = p.truncate_degrees(0, cut);
        let high = p.truncate_degrees(cut + 1, u32::MAX);
        prop_assert_eq!(&low + &high, p.clone());
        prop_assert!(low.terms().all(|(m, _)| m.degree() <= cut));
        prop_assert!(high.terms().all(|(m, _)| m.degree() > cut));
    }

    // --------------------------------------------------------- from_terms

    #[test]
    fn from_terms_sums_duplicates_and_drops_zeros(
        (n, terms) in (2usize..=3).prop_flat_map(|n| (
            Just(n),
            prop::collection::vec(
                (prop::sample::select(graded_basis(n, 0, 2)), (-2i64..=2).prop_map(qi)),
                0..12,
            ),
        ))
    ) {
        // Add every term and then its negation for half of them: those must vanish.
        let mut all = terms.clone();
        all.extend(terms.iter().step_by(2).map(|(m, c)| (m.clone(), -c.clone())));
        let p = Polynomial::from_terms(n, all.clone());
        prop_assert!(no_stored_zeros(&p));
        for m in graded_basis(n, 0, 2) {
            let expect = all
                .iter()
                .filter(|(mm, _)| *mm == m)
                .fold(Q::zero(), |acc, (_, c)| acc + c.clone());
            prop_assert_eq!(p.coeff(&m), expect);
        }
        // graded order of terms()
        let keys: Vec<&Monomial> = p.terms().map(|(m, _)| m).collect();
        prop_assert!(keys.windows(2).all(|w| w[0] < w[1]));
        // add_term that cancels removes the term
        let mut p2 = p.clone();
        for (m, c) in p.terms() {
            p2.add_term(m.clone(), -c.clone());
        }
        prop_assert!(p2.is_zero());
        prop_assert_eq!(p2.len(), 0);
    }

    // --------------------------------------------------------- f64 bridge

    #[test]
    fn to_exact_then_to_f64_roundtrips(
        coeffs in prop::collection::vec(prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL, 0..6)
    ) {
        let basis = graded_basis(2, 0, 2);
        let p = Polynomial::from_terms(2, basis.into_iter().zip(coeffs));
        let e = p.to_exact().unwrap();
        prop_assert_eq!(e.to_f64(), p);
    }

    // --------------------------------------------------------- rationals

    #[test]
    fn exact_from_f64_roundtrips(x in prop::num::f64::ANY) {
        match exact_from_f64(x) {
            None => prop_assert!(!x.is_finite()),
            Some(r) => {
                let back = to_f64(&r);
                prop_assert!(back == x, "{} -> {} -> {}", x, r, back);
                // the denominator is a power of two
                let d = r.denom().clone();
                prop_assert!((&d & (&d - BigInt::one())).is_zero());
            }
        }
    }

    #[test]
    fn to_f64_is_accurate(n in -10_000_000i64..10_000_000, d in 1i64..10_000_000, shift in 0usize..3000) {
        // n*3^k / (d*3^k) kept unreduced, so both parts are huge
        let big = num_traits::pow(BigInt::from(3), shift / 2);
        let r = BigRational::new_raw(BigInt::from(n) * &big, BigInt::from(d) * &big);
        let want = n as f64 / d as f64; // correctly rounded by IEEE division
        prop_assert_eq!(to_f64(&r), want);
        // huge numerator and denominator without a common factor
        let r2 = BigRational::new(
            (BigInt::from(n) << shift) + 1,
            BigInt::from(d) << shift,
        );
        let got = to_f64(&r2);
        prop_assert!(got.is_finite());
        if !r2.is_zero() {
            let rel = ((exact_from_f64(got).unwrap() - &r2) / &r2).abs();
            prop_assert!(rel <= BigRational::new(BigInt::one(), BigInt::one() << 53usize), "{} vs {}", got, r2);
        }
    }

    #[test]
    fn round_to_denominator_is_nearest(x in -1.0e6f64..1.0e6, den in 1i64..10_000) {
        let den_b = BigInt::from(den);
        let r = round_to_denominator(x, &den_b).unwrap();
        let xe = exact_from_f64(x).unwrap();
        // r * den is an integer
        let scaled = &r * Q::from_integer(den_b.clone());
        prop_assert!(scaled.is_integer());
        // |r - x| <= 1/(2 den)
        prop_assert!((&r - &xe).abs() <= q(1, 2 * den));
    }

    #[test]
    fn simplest_within_is_in_range_and_simplest(x in -20.0f64..20.0, tol in 1.0e-4f64..0.2) {
        let r = simplest_within(x, tol).unwrap();
        let xe = exact_from_f64(x).unwrap();
        let te = exact_from_f64(tol).unwrap();
        let lo = &xe - &te;
        let hi = &xe + &te;
        prop_assert!(lo <= r && r <= hi);
        // No rational with a smaller denominator lies in [lo, hi].
        let den: i64 = r.denom().try_into().unwrap();
        for dd in 1..den {
            let ddq = Q::from_integer(dd.into());
            let p = (&lo * &ddq).ceil();
            prop_assert!(p / ddq > hi, "denominator {} also fits", dd);
        }
    }
}

// ------------------------------------------------------------ graded basis

#[test]
fn graded_basis_counts_order_and_degrees() {
    for n in 0usize..=4 {
        for lo in 0u32..=5 {
            for hi in lo..=5 {
                let b = graded_basis(n, lo, hi);
                let upto = |d: i64| -> u64 {
                    if d < 0 {
                        0
                    } else {
                        binom(n as u64 + d as u64, d as u64)
                    }
                };
                let expect = upto(hi as i64) - upto(lo as i64 - 1);
                assert_eq!(b.len() as u64, expect, "n={n} lo={lo} hi={hi}");
                assert!(b.windows(2).all(|w| w[0] < w[1]), "strictly increasing");
                let set: HashSet<&Monomial> = b.iter().collect();
                assert_eq!(set.len(), b.len(), "no duplicates");
                for m in &b {
                    assert_eq!(m.nvars(), n);
                    assert!((lo..=hi).contains(&m.degree()));
                }
            }
        }
    }
    assert!(graded_basis(3, 4, 2).is_empty());
    assert_eq!(
        graded_basis(2, 0, 2),
        vec![
            Monomial::new(vec![0, 0]),
            Monomial::new(vec![0, 1]),
            Monomial::new(vec![1, 0]),
            Monomial::new(vec![0, 2]),
            Monomial::new(vec![1, 1]),
            Monomial::new(vec![2, 0]),
        ]
    );
}

// --------------------------------------------------------------- unit tests

#[test]
fn hand_computed_composition() {
    // p = x0^2 + x1, maps (y0 + y1, y0*y1)  =>  y0^2 + 3 y0 y1 + y1^2
    let p = Polynomial::from_terms(
        2,
        [
            (Monomial::new(vec![2, 0]), qi(1)),
            (Monomial::new(vec![0, 1]), qi(1)),
        ],
    );
    let y0 = P::var(2, 0);
    let y1 = P::var(2, 1);
    let maps = [&y0 + &y1, &y0 * &y1];
    let c = p.compose(&maps);
    let expect = Polynomial::from_terms(
        2,
        [
            (Monomial::new(vec![2, 0]), qi(1)),
            (Monomial::new(vec![1, 1]), qi(3)),
            (Monomial::new(vec![0, 2]), qi(1)),
        ],
    );
    assert_eq!(c, expect);
    assert_eq!(c.to_string(), "x1^2 + 3*x0*x1 + x0^2");
    assert_eq!(c.degree(), 2);
    assert_eq!(c.min_degree(), 2);
}

#[test]
fn compose_changes_number_of_variables() {
    // p(x0, x1, x2) = x0*x2 - 2*x1^3 + 1/2 with maps in a single variable t
    let p = Polynomial::from_terms(
        3,
        [
            (Monomial::new(vec![1, 0, 1]), qi(1)),
            (Monomial::new(vec![0, 3, 0]), qi(-2)),
            (Monomial::one(3), q(1, 2)),
        ],
    );
    let t = P::var(1, 0);
    let maps = [t.clone(), t.pow(2), &t + &P::constant(1, qi(1))];
    // t*(t+1) - 2 t^6 + 1/2
    let expect = Polynomial::from_terms(
        1,
        [
            (Monomial::new(vec![2]), qi(1)),
            (Monomial::new(vec![1]), qi(1)),
            (Monomial::new(vec![6]), qi(-2)),
            (Monomial::new(vec![0]), q(1, 2)),
        ],
    );
    assert_eq!(p.compose(&maps), expect);
}

#[test]
fn compose_f64_matches_eval() {
    let p = Polynomial::from_terms(
        2,
        [
            (Monomial::new(vec![3, 1]), 0.5),
            (Monomial::new(vec![0, 2]), -1.25),
            (Monomial::one(2), 2.0),
        ],
    );
    let y0 = Polynomial::<f64>::var(2, 0);
    let y1 = Polynomial::<f64>::var(2, 1);
    let maps = [&y0 + &y1.scale(&0.5), &y0 - &y1];
    let c = p.compose(&maps);
    let y = [0.3, -0.7];
    let rho = [maps[0].eval(&y), maps[1].eval(&y)];
    assert!((c.eval(&y) - p.eval(&rho)).abs() < 1e-12);
}

#[test]
fn round_to_denominator_reports_nan_monomial() {
    let p = Polynomial::from_terms(
        2,
        [
            (Monomial::one(2), 1.0),
            (Monomial::new(vec![1, 2]), f64::NAN),
            (Monomial::new(vec![3, 3]), f64::INFINITY),
        ],
    );
    assert!(!p.is_finite());
    let err: NonFiniteCoefficient = p.round_to_denominator(&BigInt::from(1024)).unwrap_err();
    assert_eq!(err.monomial, "x0*x1^2");
    assert!(err.value.is_nan());
    assert!(err.to_string().contains("x0*x1^2"), "{err}");
    let err2 = p.to_exact().unwrap_err();
    assert_eq!(err2.monomial, "x0*x1^2");

    let inf = Polynomial::from_terms(1, [(Monomial::var(1, 0), f64::NEG_INFINITY)]);
    let e = inf.round_to_denominator(&BigInt::from(2)).unwrap_err();
    assert_eq!(e.monomial, "x0");
    assert_eq!(e.value, f64::NEG_INFINITY);
}

#[test]
fn round_to_denominator_on_finite_polynomial() {
    let p = Polynomial::from_terms(
        2,
        [
            (Monomial::one(2), 0.3),
            (Monomial::var(2, 0), -0.125),
            (Monomial::var(2, 1), 1e-9),
        ],
    );
    assert!(p.is_finite());
    assert_eq!(p.max_abs_coeff(), 0.3);
    let r = p.round_to_denominator(&BigInt::from(8)).unwrap();
    // 0.3 -> 2/8, -0.125 -> -1/8, 1e-9 -> 0 (dropped)
    let expect = Polynomial::from_terms(
        2,
        [(Monomial::one(2), q(1, 4)), (Monomial::var(2, 0), q(-1, 8))],
    );
    assert_eq!(r, expect);
    assert_eq!(r.len(), 2);
    assert_eq!(Polynomial::<f64>::zero(3).max_abs_coeff(), 0.0);
}

#[test]
fn round_to_denominator_ties_away_from_zero() {
    let four = BigInt::from(4);
    assert_eq!(round_to_denominator(0.375, &four), Some(q(1, 2)));
    assert_eq!(round_to_denominator(-0.375, &four), Some(q(-1, 2)));
    assert_eq!(round_to_denominator(0.125, &four), Some(q(1, 4)));
    assert_eq!(round_to_denominator(0.374, &four), Some(q(1, 4)));
    assert_eq!(round_to_denominator(-0.1, &four), Some(qi(0)));
    assert_eq!(round_to_denominator(2.5, &BigInt::one()), Some(qi(3)));
    assert_eq!(round_to_denominator(f64::INFINITY, &four), None);
}

#[test]
fn to_exact_is_exact() {
    let p = Polynomial::from_terms(1, [(Monomial::var(1, 0), 0.1)]);
    let e = p.to_exact().unwrap();
    let c = e.coeff(&Monomial::var(1, 0));
    assert_eq!(*c.denom(), BigInt::one() << 55usize);
    assert_eq!(*c.numer(), BigInt::from(3602879701896397u64));
    assert_ne!(c, q(1, 10));
}

#[test]
fn simplest_within_examples() {
    assert_eq!(simplest_within(0.5625 - 1e-12, 1e-9), Some(q(9, 16)));
    // Smallest denominator in [pi - 1e-3, pi + 1e-3]: 22/7 = 3.142857 is just
    // outside (pi + 1e-3 = 3.142593), and a search over denominators finds 201/64.
    let pi = std::f64::consts::PI;
    let got = simplest_within(pi, 1e-3).unwrap();
    let lo = exact_from_f64(pi).unwrap() - exact_from_f64(1e-3).unwrap();
    let hi = exact_from_f64(pi).unwrap() + exact_from_f64(1e-3).unwrap();
    let brute = (1i64..)
        .find_map(|d| {
            let dq = qi(d);
            let p = (&lo * &dq).ceil();
            let cand = p / dq;
            (cand <= hi).then_some(cand)
        })
        .unwrap();
    assert_eq!(got, brute);
    assert_eq!(got, q(201, 64));
    // Intervals containing integers / zero / negative side.
    assert_eq!(simplest_within(2.9, 0.2), Some(qi(3)));
    assert_eq!(simplest_within(0.01, 0.1), Some(qi(0)));
    assert_eq!(simplest_within(-0.3333, 0.001), Some(q(-1, 3)));
    assert_eq!(simplest_within(0.75, 0.0), Some(q(3, 4)));
    assert_eq!(simplest_within(1.5, 0.5), Some(qi(1)));
    // the exact f64 is returned when tol = 0
    assert_eq!(simplest_within(0.1, 0.0), exact_from_f64(0.1));
    assert_eq!(simplest_within(f64::NAN, 1e-3), None);
    assert_eq!(simplest_within(1.0, -1e-3), None);
    assert_eq!(simplest_within(1.0, f64::NAN), None);
    assert_eq!(simplest_within(f64::INFINITY, 1.0), None);
    assert_eq!(simplest_within(1.0, f64::INFINITY), None);
}

#[test]
fn to_f64_handles_huge_parts() {
    let two2000 = BigInt::one() << 2000usize;
    // unreduced on purpose, so the huge-parts code path is exercised
    let r = BigRational::new_raw(BigInt::from(3) * &two2000, two2000.clone());
    assert_eq!(to_f64(&r), 3.0);
    let r = BigRational::new(BigInt::from(3) * &two2000, two2000.clone());
    assert_eq!(to_f64(&r), 3.0);
    // (10^700) / (3*10^700 + 1) ~ 1/3
    let t700 = num_traits::pow(BigInt::from(10), 700);
    let r = BigRational::new(t700.clone(), BigInt::from(3) * &t700 + 1);
    assert_eq!(to_f64(&r), 1.0 / 3.0);
    assert_eq!(to_f64(&-r), -1.0 / 3.0);
    // out of range
    assert_eq!(
        to_f64(&BigRational::from_integer(two2000.clone())),
        f64::INFINITY
    );
    assert_eq!(to_f64(&BigRational::new(BigInt::one(), two2000)), 0.0);
    assert_eq!(to_f64(&Q::zero()), 0.0);
    // smallest subnormal
    assert_eq!(
        to_f64(&BigRational::new(BigInt::one(), BigInt::one() << 1074usize)),
        f64::from_bits(1)
    );
    // ties to even at the 53-bit boundary: 2^53 + 1 -> 2^53
    let t = BigRational::from_integer((BigInt::one() << 53usize) + 1);
    assert_eq!(to_f64(&t), 9007199254740992.0);
    // 2^53 + 1 + tiny -> rounds up to 2^53 + 2
    let t = BigRational::new(
        ((BigInt::one() << 53usize) + 1) * (BigInt::one() << 200usize) + 1,
        BigInt::one() << 200usize,
    );
    assert_eq!(to_f64(&t), 9007199254740994.0);
}

#[test]
fn parse_rational_accepts() {
    assert_eq!(parse_rational("1/3").unwrap(), q(1, 3));
    assert_eq!(parse_rational("-2").unwrap(), qi(-2));
    assert_eq!(parse_rational("0.125").unwrap(), q(1, 8));
    assert_eq!(parse_rational("1e-2").unwrap(), q(1, 100));
    assert_eq!(parse_rational("-1.25e-3").unwrap(), q(-1, 800));
    assert_eq!(parse_rational("6/4").unwrap(), q(3, 2));
    assert_eq!(parse_rational("-6/4").unwrap(), q(-3, 2));
    assert_eq!(parse_rational("+7").unwrap(), qi(7));
    assert_eq!(parse_rational(" 2.5E+2 ").unwrap(), qi(250));
    assert_eq!(parse_rational(".5").unwrap(), q(1, 2));
    assert_eq!(parse_rational("5.").unwrap(), qi(5));
    assert_eq!(parse_rational("0/5").unwrap(), qi(0));
    assert_eq!(parse_rational("-0.0e10").unwrap(), qi(0));
    assert_eq!(
        parse_rational("123456789012345678901234567890").unwrap(),
        Q::from_integer("123456789012345678901234567890".parse::<BigInt>().unwrap())
    );
}

#[test]
fn parse_rational_rejects() {
    for bad in [
        "1/0",
        "abc",
        "1/",
        "",
        "/3",
        "1/-3",
        "1.5/2",
        "-",
        "1e",
        "e5",
        ".",
        "1..2",
        "1e2.5",
        "--1",
        "0x10",
        "1 2",
        "1e999999999999",
    ] {
        let err = parse_rational(bad).expect_err(bad);
        assert_eq!(err.text, bad);
        assert!(
            err.to_string().contains(&format!("{bad:?}")),
            "error must name the text: {err}"
        );
    }
}
