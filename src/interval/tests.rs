//! Tests of the interval type: exact rational checks of the error-free rounding,
//! known results, and property tests of the enclosure property.

use super::*;
use num_bigint::BigInt;
use num_rational::BigRational;
use proptest::prelude::*;

fn q(x: f64) -> BigRational {
    BigRational::from_float(x).expect("finite")
}

/// `[lo, hi]` contains the exact rational `v`, and is either the point `v` (when `v` is a
/// float) or two adjacent floats (the tightest float enclosure).
fn assert_tight(r: Interval, v: &BigRational, what: &str) {
    assert!(
        q(r.lo()) <= *v && *v <= q(r.hi()),
        "{what}: {r:?} does not contain the exact value"
    );
    let as_float = num_traits::ToPrimitive::to_f64(v).unwrap();
    if q(as_float) == *v {
        assert!(r.is_point(), "{what}: exact result {as_float} but {r:?}");
    } else {
        assert_eq!(r.lo().next_up(), r.hi(), "{what}: {r:?} is not 1 ulp wide");
    }
}

#[test]
fn pi_enclosure_is_the_float_pair_around_pi() {
    assert_eq!(Interval::PI.hi(), std::f64::consts::PI.next_up());
    // π = 3.14159265358979323846264338…; compare with a 30-digit rational.
    let pi = BigRational::new(
        "314159265358979323846264338327".parse::<BigInt>().unwrap(),
        "100000000000000000000000000000".parse::<BigInt>().unwrap(),
    );
    assert!(q(Interval::PI.lo()) < pi && pi < q(Interval::PI.hi()));
}

#[test]
fn known_rational_results() {
    let a = Interval::new(1.0, 2.0);
    let b = Interval::new(-3.0, 4.0);
    assert_eq!(a + b, Interval::new(-2.0, 6.0));
    assert_eq!(a - b, Interval::new(-3.0, 5.0));
    assert_eq!(a * b, Interval::new(-6.0, 8.0));
    assert_eq!(
        a.checked_div(Interval::new(4.0, 8.0)).unwrap(),
        Interval::new(0.125, 0.5)
    );
    assert_eq!(b.sqr(), Interval::new(0.0, 16.0));
    assert_eq!(Interval::new(-2.0, 1.0).sqr(), Interval::new(0.0, 4.0));
    assert_eq!(
        Interval::new(-2.0, 1.0).powi(2).unwrap(),
        Interval::new(0.0, 4.0)
    );
    assert_eq!(
        Interval::new(-2.0, 1.0).powi(3).unwrap(),
        Interval::new(-8.0, 1.0)
    );
    assert_eq!(
        Interval::new(-2.0, -1.0).powi(4).unwrap(),
        Interval::new(1.0, 16.0)
    );
    assert_eq!(
        Interval::new(2.0, 4.0).powi(-2).unwrap(),
        Interval::new(0.0625, 0.25)
    );
    assert_eq!(
        Interval::new(4.0, 9.0).sqrt().unwrap(),
        Interval::new(2.0, 3.0)
    );
    assert_eq!(Interval::new(-3.0, 2.0).abs(), Interval::new(0.0, 3.0));
    // 1/3, 1/10, √2: the tightest float enclosures of non-floats.
    assert_tight(
        Interval::ONE.checked_div(Interval::point(3.0)).unwrap(),
        &BigRational::new(1.into(), 3.into()),
        "1/3",
    );
    let s2 = Interval::point(2.0).sqrt().unwrap();
    assert_eq!(s2.lo().next_up(), s2.hi());
    assert!(q(s2.lo()) * q(s2.lo()) < q(2.0) && q(2.0) < q(s2.hi()) * q(s2.hi()));
    // 0.1 + 0.2 is not 0.3 in floats; the enclosure holds the exact sum of the two floats.
    assert_tight(
        Interval::point(0.1) + Interval::point(0.2),
        &(q(0.1) + q(0.2)),
        "0.1+0.2",
    );
    // Mathematically exact elementary values are points.
    assert_eq!(Interval::ZERO.exp(), Interval::ONE);
    assert_eq!(Interval::ONE.ln().unwrap(), Interval::ZERO);
    assert_eq!(Interval::ZERO.sin(), Interval::ZERO);
    assert_eq!(Interval::ZERO.cos(), Interval::ONE);
}

#[test]
fn division_by_zero_is_explicit() {
    let z = Interval::new(-1.0, 2.0);
    assert_eq!(
        Interval::ONE.checked_div(z),
        Err(IntervalError::DivisionByZero(z))
    );
    assert_eq!(Interval::ONE / z, Interval::ENTIRE);
    assert!(Interval::new(0.0, 1.0).recip().is_err());
    assert!(Interval::new(0.0, 1.0).powi(-1).is_err());
    assert!(Interval::new(-1.0, 1.0).sqrt().is_err());
    assert!(Interval::new(0.0, 1.0).ln().is_err());
}

#[test]
fn overflow_goes_to_infinity_outward() {
    let big = Interval::point(f64::MAX);
    let s = big + big;
    assert_eq!(s.lo(), f64::MAX);
    assert_eq!(s.hi(), f64::INFINITY);
    let p = big * Interval::point(-2.0);
    assert_eq!((p.lo(), p.hi()), (f64::NEG_INFINITY, -f64::MAX));
    // 0 · ∞ = 0 at endpoints.
    assert_eq!(Interval::ZERO * Interval::ENTIRE, Interval::ZERO);
    assert_eq!(Interval::new(1.0, 2.0) * Interval::ENTIRE, Interval::ENTIRE);
    // Underflow: the result is widened, never wrong.
    let t = Interval::point(1e-200) * Interval::point(1e-200);
    assert!(t.lo() <= 0.0 && t.hi() > 0.0);
}

#[test]
fn trig_extrema_inside_the_interval() {
    // π/2 ∈ [1, 2]: sin reaches 1; sin(1), sin(2) are both < 1.
    let s = Interval::new(1.0, 2.0).sin();
    assert_eq!(s.hi(), 1.0);
    assert!(s.contains(2f64.sin()) && s.lo() <= 1f64.sin().min(2f64.sin()));
    assert!(s.lo() > 0.84 && s.lo() <= 1f64.sin());
    // π ∈ [3, 3.5]: cos reaches −1.
    let c = Interval::new(3.0, 3.5).cos();
    assert_eq!(c.lo(), -1.0);
    assert!(c.hi() < -0.93 && c.hi() >= 3f64.cos());
    // A monotone piece is tight: within 4 ulps (2 outward at each end).
    let s = Interval::new(0.1, 0.2).sin();
    assert!(s.lo() < 0.1f64.sin() && 0.2f64.sin() < s.hi());
    assert!(s.width() - (0.2f64.sin() - 0.1f64.sin()) < 1e-16);
    // Wide intervals and the critical point 3π/2 ∈ [4, 5].
    assert_eq!(Interval::new(0.0, 7.0).sin(), Interval::new(-1.0, 1.0));
    assert_eq!(Interval::new(4.0, 5.0).sin().lo(), -1.0);
    assert!(Interval::new(4.0, 5.0).sin().hi() < -0.75);
    // Near the floating-point π: sin(PI) > 0 (PI < π), and [PI, PI] encloses it.
    let sp = Interval::PI.sin();
    assert!(sp.contains(std::f64::consts::PI.sin()) && sp.lo() <= 0.0 + 1.3e-16);
    // cos over [−0.5, 0.5] contains its maximum 1 at 0.
    assert_eq!(Interval::new(-0.5, 0.5).cos().hi(), 1.0);
}

#[test]
fn set_operations() {
    let a = Interval::new(0.0, 2.0);
    let b = Interval::new(1.0, 3.0);
    assert_eq!(a.hull(b), Interval::new(0.0, 3.0));
    assert_eq!(a.intersect(b), Some(Interval::new(1.0, 2.0)));
    assert_eq!(a.intersect(Interval::new(2.5, 3.0)), None);
    assert!(Interval::new(0.5, 1.0).subset(a));
    assert!(!b.subset(a));
    assert!(Interval::new(0.5, 1.0).interior_subset(a));
    assert!(!Interval::new(0.0, 1.0).interior_subset(a));
    assert_eq!(a.width(), 2.0);
    assert_eq!(a.mid(), 1.0);
    assert!(a.contains(0.0) && a.contains(2.0) && !a.contains(2.000_000_1));
    assert_eq!(Interval::new(-3.0, -1.0).mig(), 1.0);
    assert_eq!(Interval::new(-3.0, -1.0).mag(), 3.0);
    // Width of a non-float difference is rounded up.
    let w = Interval::new(0.1, 0.3).width();
    assert!(q(w) >= q(0.3) - q(0.1));
}

/// A finite float spanning many binades, including negative values and zero.
fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6f64..1e6,
        -2.0f64..2.0,
        (-300i32..300, -1.0f64..1.0).prop_map(|(e, m)| m * 2f64.powi(e / 2)),
        Just(0.0),
        (-8i32..8).prop_map(|k| k as f64 * 0.5),
    ]
}

fn interval() -> impl Strategy<Value = Interval> {
    (float(), float()).prop_map(|(a, b)| Interval::hull_of(a, b))
}

/// A point of `x` at fraction `s ∈ [0, 1]`.
fn at(x: Interval, s: f64) -> f64 {
    (x.lo() + s * (x.hi() - x.lo())).clamp(x.lo(), x.hi())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    /// Point operations: the result contains the exact rational result and is the
    /// tightest float interval (a point when the result is a float).
    #[test]
    fn point_arithmetic_is_exact_or_one_ulp(a in float(), b in float()) {
        let (x, y) = (Interval::point(a), Interval::point(b));
        assert_tight(x + y, &(q(a) + q(b)), "add");
        assert_tight(x - y, &(q(a) - q(b)), "sub");
        let p = q(a) * q(b);
        if (a * b).abs() > 1e-280 || a * b == 0.0 && (a == 0.0 || b == 0.0) {
            assert_tight(x * y, &p, "mul");
        }
        if b != 0.0 && (a / b).abs() > 1e-280 && a.abs() > 1e-280 && b.abs() > 1e-280 {
            assert_tight(x.checked_div(y).unwrap(), &(q(a) / q(b)), "div");
        }
        if a > 1e-280 {
            let s = x.sqrt().unwrap();
            prop_assert!(q(s.lo()) * q(s.lo()) <= q(a) && q(a) <= q(s.hi()) * q(s.hi()));
            prop_assert!(s.is_point() || s.lo().next_up() == s.hi());
        }
    }

    /// Interval operations contain the exact result at random points of the inputs.
    #[test]
    fn arithmetic_encloses_exact_results(x in interval(), y in interval(), s in 0.0f64..1.0, t in 0.0f64..1.0) {
        let (a, b) = (at(x, s), at(y, t));
        let inside = |r: Interval, v: BigRational| q(r.lo()) <= v && v <= q(r.hi());
        prop_assert!(inside(x + y, q(a) + q(b)));
        prop_assert!(inside(x - y, q(a) - q(b)));
        prop_assert!(inside(x * y, q(a) * q(b)));
        prop_assert!(inside(x.sqr(), q(a) * q(a)));
        if !y.contains(0.0) {
            prop_assert!(inside(x.checked_div(y).unwrap(), q(a) / q(b)));
        } else {
            prop_assert!(x.checked_div(y).is_err());
        }
        for n in [2, 3, 5] {
            let mut p = q(1.0);
            for _ in 0..n { p *= q(a); }
            prop_assert!(inside(x.powi(n).unwrap(), p), "powi {}", n);
        }
        // Endpoint results are exact-or-1-ulp, so the interval result is no wider than
        // the exact range plus 2 ulps of its endpoints.
        let r = x + y;
        prop_assert!(r.lo() >= (x.lo() + y.lo()).next_down() && r.hi() <= (x.hi() + y.hi()).next_up());
    }

    /// Elementary functions contain the libm value at random inner points, ±1 ulp
    /// (the stated accuracy assumption), and their monotone endpoints.
    #[test]
    fn elementary_functions_enclose_points(x in interval(), s in 0.0f64..1.0) {
        let a = at(x, s);
        if x.hi() < 700.0 {
            let e = x.exp();
            prop_assert!(e.contains(a.exp()), "exp {:?} ∌ {}", e, a.exp());
        }
        let sn = x.sin();
        prop_assert!(sn.contains(a.sin()) && sn.lo() >= -1.0 && sn.hi() <= 1.0);
        let cs = x.cos();
        prop_assert!(cs.contains(a.cos()));
        if x.lo() > 0.0 {
            let l = x.ln().unwrap();
            prop_assert!(l.contains(a.ln()), "ln {:?} ∌ {}", l, a.ln());
            let r = x.sqrt().unwrap();
            prop_assert!(r.contains(a.sqrt()));
        }
        // Extrema: if the interval is wider than 2π·(1+1e-15) both ±1 are attained.
        if x.width() > 6.3 {
            prop_assert_eq!(sn, Interval::new(-1.0, 1.0));
            prop_assert_eq!(cs, Interval::new(-1.0, 1.0));
        }
    }

    /// sin/cos brute force: the range over 200 sample points lies inside the enclosure,
    /// and the enclosure is at most a few ulps wider than the sampled range when the
    /// interval is short and holds no critical point.
    #[test]
    fn trig_range_matches_sampling(c in -50.0f64..50.0, w in 0.0f64..4.0) {
        let x = Interval::new(c, c + w);
        for (r, f) in [(x.sin(), f64::sin as fn(f64) -> f64), (x.cos(), f64::cos)] {
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            for k in 0..=200 {
                let v = f(at(x, k as f64 / 200.0));
                lo = lo.min(v);
                hi = hi.max(v);
            }
            prop_assert!(r.lo() <= lo && hi <= r.hi(), "{:?} vs [{}, {}]", r, lo, hi);
            // Sampling at 200 points misses at most (w/200)²/8 near an extremum.
            let slack = (w / 200.0).powi(2) / 8.0 + 1e-15;
            prop_assert!(r.lo() >= lo - slack && r.hi() <= hi + slack, "{:?} vs [{}, {}]", r, lo, hi);
        }
    }
}
