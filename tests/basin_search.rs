//! Basin search: certified levels against answers computed independently.

use num_rational::BigRational;
use safeswitch::basin::{BasinError, BasinOptions, certify_basin};
use safeswitch::poly::{Monomial, Polynomial};
use safeswitch::rational::{parse_rational, to_f64};
use safeswitch_kernel as kernel;

fn r(s: &str) -> BigRational {
    parse_rational(s).unwrap()
}

fn poly(nvars: usize, terms: &[(&[u32], &str)]) -> Polynomial<BigRational> {
    Polynomial::from_terms(
        nvars,
        terms.iter().map(|(e, c)| (Monomial::new(e.to_vec()), r(c))),
    )
}

/// x⁺ = x/2 + x², V = x²: decay V(ρ(x)) ≤ λV(x) on |x| ≤ √c iff 1/2 + √c ≤ √λ, so the exact
/// level is c* = (√λ − 1/2)², which tends to 1/4 as λ → 1.
#[test]
fn scalar_quadratic_map_reaches_one_quarter() {
    let map = vec![poly(1, &[(&[1], "1/2"), (&[2], "1")])];
    let zstar = vec![r("0")];
    let lambda = r("99999/100000");
    let options = BasinOptions {
        decay: Some(lambda.clone()),
        lyapunov: Some(vec![vec![r("1")]]),
        ..BasinOptions::default()
    };
    let basin = certify_basin(&map, &zstar, &options).expect("basin");
    let c = to_f64(basin.level());
    let exact = (to_f64(&lambda).sqrt() - 0.5).powi(2);
    assert!(c >= 0.999 * 0.25, "level {c} below 0.999/4");
    assert!(basin.level() <= &r("1/4"), "level {c} above 1/4");
    assert!(
        c <= exact * (1.0 + 1e-12),
        "level {c} above the exact {exact}"
    );
    assert!(
        c >= exact * (1.0 - 1e-4),
        "level {c} not within 1e-4 of {exact}"
    );
    kernel::check_basin(&basin.certificate, &kernel::Limits::default()).expect("kernel accepts");
}

/// The 2-D map of the test below, in floats.
fn map2(x: f64, y: f64) -> (f64, f64) {
    (
        0.5 * x + 0.2 * y + 0.6 * x * x - 0.3 * x * y,
        -0.1 * x + 0.4 * y + 0.5 * y * y + 0.4 * x * y,
    )
}

/// c* = inf{ V(x) : V(ρ(x)) > λ V(x) } for V = |x|², by a fine search over directions and a
/// bisection for the first crossing along each ray, then a golden-section refinement in angle.
fn exact_level_2d(lambda: f64) -> f64 {
    let crossing = |theta: f64| -> f64 {
        let (u, v) = (theta.cos(), theta.sin());
        let g = |t: f64| {
            let (a, b) = map2(t * u, t * v);
            a * a + b * b - lambda * t * t
        };
        let (mut lo, mut hi) = (1e-9, f64::NAN);
        let dt = 1e-3;
        let mut t = dt;
        while t < 50.0 {
            if g(t) > 0.0 {
                hi = t;
                break;
            }
            lo = t;
            t += dt;
        }
        if hi.is_nan() {
            return f64::INFINITY;
        }
        for _ in 0..100 {
            let m = 0.5 * (lo + hi);
            if g(m) > 0.0 { hi = m } else { lo = m }
        }
        hi * hi
    };
    let n = 20_000;
    let (mut best, mut best_theta) = (f64::INFINITY, 0.0);
    for k in 0..n {
        let th = std::f64::consts::TAU * k as f64 / n as f64;
        let c = crossing(th);
        if c < best {
            best = c;
            best_theta = th;
        }
    }
    let h = std::f64::consts::TAU / n as f64;
    let (mut a, mut b) = (best_theta - h, best_theta + h);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let c1 = b - phi * (b - a);
        let c2 = a + phi * (b - a);
        if crossing(c1) < crossing(c2) {
            b = c2
        } else {
            a = c1
        }
    }
    best.min(crossing(0.5 * (a + b)))
}

#[test]
fn planar_map_matches_independent_search() {
    let map = vec![
        poly(
            2,
            &[
                (&[1, 0], "0.5"),
                (&[0, 1], "0.2"),
                (&[2, 0], "0.6"),
                (&[1, 1], "-0.3"),
            ],
        ),
        poly(
            2,
            &[
                (&[1, 0], "-0.1"),
                (&[0, 1], "0.4"),
                (&[0, 2], "0.5"),
                (&[1, 1], "0.4"),
            ],
        ),
    ];
    let zstar = vec![r("0"), r("0")];
    let lambda = r("0.9");
    let options = BasinOptions {
        decay: Some(lambda.clone()),
        lyapunov: Some(vec![vec![r("1"), r("0")], vec![r("0"), r("1")]]),
        ..BasinOptions::default()
    };
    let basin = certify_basin(&map, &zstar, &options).expect("basin");
    let c = to_f64(basin.level());
    let exact = exact_level_2d(0.9);
    assert!(
        c <= exact * (1.0 + 1e-9),
        "SoS level {c} exceeds the exact level {exact}"
    );
    assert!(
        c >= exact * (1.0 - 1e-4),
        "SoS level {c} not within 1e-4 of {exact}"
    );
    kernel::check_basin(&basin.certificate, &kernel::Limits::default()).expect("kernel accepts");
}

#[test]
fn translated_fixed_point_and_default_lyapunov() {
    // The same scalar map moved to z* = 3/7: ρ(z) = z* + (z − z*)/2 + (z − z*)².
    let zs = r("3/7");
    let x = Polynomial::var(1, 0).sub(&Polynomial::constant(1, zs.clone()));
    let f = Polynomial::constant(1, zs.clone())
        .add(&x.scale(&r("1/2")))
        .add(&x.mul(&x));
    let basin = certify_basin(&[f], &[zs], &BasinOptions::default()).expect("basin");
    // Default P is scaled to largest eigenvalue 1, i.e. V = (z − z*)², and λ halfway to 1
    // from the linear rate 1/4, so c* = (√λ − 1/2)².
    let lambda = to_f64(basin.decay());
    assert!(lambda > 0.25 && lambda < 1.0);
    let exact = (lambda.sqrt() - 0.5).powi(2);
    let c = to_f64(basin.level());
    assert!(
        c <= exact * (1.0 + 1e-9) && c >= exact * (1.0 - 1e-4),
        "{c} vs {exact}"
    );
}

#[test]
fn unstable_map_is_refused() {
    let map = vec![poly(1, &[(&[1], "1.2"), (&[2], "1")])];
    match certify_basin(&map, &[r("0")], &BasinOptions::default()) {
        Err(BasinError::Unstable { spectral_radius }) => {
            assert!((spectral_radius - 1.2).abs() < 1e-12)
        }
        other => panic!("expected Unstable, got {other:?}"),
    }
}

#[test]
fn false_fixed_point_is_refused() {
    let map = vec![poly(1, &[(&[0], "1/10"), (&[1], "1/2"), (&[2], "1")])];
    match certify_basin(&map, &[r("0")], &BasinOptions::default()) {
        Err(BasinError::NotAFixedPoint {
            component: 0,
            residual,
        }) => assert_eq!(residual, "1/10"),
        other => panic!("expected NotAFixedPoint, got {other:?}"),
    }
}

#[test]
fn decay_below_linear_rate_is_refused() {
    let map = vec![poly(1, &[(&[1], "1/2"), (&[2], "1")])];
    let options = BasinOptions {
        decay: Some(r("1/5")),
        ..BasinOptions::default()
    };
    assert!(matches!(
        certify_basin(&map, &[r("0")], &options),
        Err(BasinError::InvalidDecay { .. })
    ));
}

/// `max_level` caps the search: the certified level is the cap when the cap is feasible, and
/// the usual optimum when the cap is above it.
#[test]
fn max_level_caps_the_basin() {
    let map = vec![poly(1, &[(&[1], "1/2"), (&[2], "1")])];
    let zstar = vec![r("0")];
    let base = BasinOptions {
        decay: Some(r("99999/100000")),
        lyapunov: Some(vec![vec![r("1")]]),
        ..BasinOptions::default()
    };
    let capped = certify_basin(
        &map,
        &zstar,
        &BasinOptions {
            max_level: Some(0.1),
            ..base.clone()
        },
    )
    .expect("capped basin");
    let c = to_f64(capped.level());
    assert!((0.1 * (1.0 - 1e-4)..=0.1).contains(&c), "capped level {c}");
    kernel::check_basin(&capped.certificate, &kernel::Limits::default()).expect("kernel accepts");
    let loose = certify_basin(
        &map,
        &zstar,
        &BasinOptions {
            max_level: Some(10.0),
            ..base
        },
    )
    .expect("basin");
    let c = to_f64(loose.level());
    assert!(
        (0.999 * 0.25..=0.25).contains(&c),
        "level {c} with a cap above the optimum"
    );
}

/// The level-only basin (Lyapunov-equation P) and the shape-searched one of a built-in example,
/// under the same further options.
fn fixed_and_searched(
    map: &str,
    z: &str,
    options: BasinOptions,
) -> (safeswitch::basin::Basin, safeswitch::basin::Basin) {
    use safeswitch::basin::ShapeSearch;
    use safeswitch::expr::{parse_map, parse_vector};
    let map = parse_map(map).unwrap();
    let z = parse_vector(z).unwrap();
    let fixed = certify_basin(
        &map,
        &z,
        &BasinOptions {
            shape: ShapeSearch::Fixed,
            ..options.clone()
        },
    )
    .unwrap();
    let searched = certify_basin(&map, &z, &options).unwrap();
    (fixed, searched)
}

/// The shape search (V–s alternation) on every built-in example: every iterate is accepted by
/// the kernel, volumes grow strictly, the result is the last iterate, and the searched basin is
/// at least as large as the Lyapunov-equation basin with the level alone searched.
#[test]
fn shape_search_is_monotone_and_kernel_checked_on_every_example() {
    use safeswitch::basin::volume;
    for (name, map, z, _) in safeswitch::examples::EXAMPLES {
        let (fixed, searched) = fixed_and_searched(map, z, BasinOptions::default());
        assert_eq!(fixed.iterates.len(), 1, "{name}: Fixed must not iterate");
        assert_eq!(
            searched.iterates.first().unwrap(),
            &fixed.certificate,
            "{name}: the search starts from the Lyapunov-equation basin"
        );
        assert_eq!(searched.iterates.last().unwrap(), &searched.certificate);
        let mut last = 0.0;
        for (k, it) in searched.iterates.iter().enumerate() {
            kernel::check_basin(it, &kernel::Limits::default())
                .unwrap_or_else(|e| panic!("{name}: iterate {k} rejected: {e}"));
            let v = volume(it);
            assert!(v > last, "{name}: iterate {k} volume {v} ≤ previous {last}");
            last = v;
        }
        assert!(
            volume(&searched.certificate) >= volume(&fixed.certificate),
            "{name}: searched basin smaller than the fixed-P one"
        );
    }
}

/// The benchmark cubic: the Lyapunov-equation P certifies area 1.52; the shape search ≥ 3.8.
#[test]
fn shape_search_on_the_planar_cubic_reaches_area_3_8() {
    use safeswitch::basin::volume;
    let (map, z, _) = safeswitch::examples::find("planar-cubic").unwrap();
    let (fixed, searched) = fixed_and_searched(map, z, BasinOptions::default());
    let (a0, a1) = (volume(&fixed.certificate), volume(&searched.certificate));
    assert!((1.50..1.55).contains(&a0), "Lyapunov-equation area {a0}");
    assert!(a1 >= 3.8, "searched area {a1} < 3.8");
    // the area formula against the certificate's own numbers: π c / √det P
    let p = &searched.certificate.lyapunov;
    let det = to_f64(&p[0][0]) * to_f64(&p[1][1]) - to_f64(&p[0][1]).powi(2);
    let direct = std::f64::consts::PI * to_f64(searched.level()) / det.sqrt();
    assert!((direct - a1).abs() < 1e-12 * a1);
}

/// With a box, the searched ellipsoid stays inside it (c·(P⁻¹)ᵢᵢ ≤ wᵢ²) and is no smaller than
/// the level-only basin in the same box.
#[test]
fn shape_search_respects_the_box() {
    use safeswitch::basin::volume;
    let (map, z, _) = safeswitch::examples::find("planar-cubic").unwrap();
    let w = vec![0.5, 0.9];
    let opts = BasinOptions {
        within_box: Some(w.clone()),
        ..BasinOptions::default()
    };
    let (fixed, searched) = fixed_and_searched(map, z, opts);
    assert!(searched.iterates.len() > 1, "the box leaves room to grow");
    assert!(volume(&searched.certificate) > volume(&fixed.certificate));
    for it in &searched.iterates {
        let p = &it.lyapunov;
        let (a, b, c) = (to_f64(&p[0][0]), to_f64(&p[0][1]), to_f64(&p[1][1]));
        let det = a * c - b * b;
        let (inv00, inv11) = (c / det, a / det);
        let level = to_f64(&it.level);
        assert!(
            level * inv00 <= w[0] * w[0] * (1.0 + 1e-9),
            "leaves the box in x0"
        );
        assert!(
            level * inv11 <= w[1] * w[1] * (1.0 + 1e-9),
            "leaves the box in x1"
        );
    }
}
