//! Tests of the polynomial surrogate module: designs, parallel sampling, the cache, fitting,
//! degree selection and the empirical residual bound.

use proptest::prelude::*;
use safeswitch::fit::{
    Cache, Design, FitError, PolyFit, Region, Sample, design_points, fit, fit_select, monomials,
    sample, sample_cached,
};
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A polynomial map in deviation coordinates x = z − center: Σ (c0, c1) x0^i x1^j.
fn poly_map(terms: &[(u32, u32, f64, f64)], center: [f64; 2]) -> impl Fn([f64; 2]) -> [f64; 2] {
    let terms = terms.to_vec();
    move |z| {
        let x = [z[0] - center[0], z[1] - center[1]];
        let mut out = [0.0; 2];
        for &(i, j, c0, c1) in &terms {
            let m = x[0].powi(i as i32) * x[1].powi(j as i32);
            out[0] += c0 * m;
            out[1] += c1 * m;
        }
        out
    }
}

fn ok_samples(f: impl Fn([f64; 2]) -> [f64; 2], pts: &[[f64; 2]]) -> Vec<Sample> {
    pts.iter().map(|&z| Sample { z, value: Ok(f(z)) }).collect()
}

fn norm(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("safeswitch-fit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const CUBIC: &[(u32, u32, f64, f64)] = &[
    (0, 0, 1.25, -0.5),
    (1, 0, 0.8, 0.1),
    (0, 1, -0.3, 0.9),
    (2, 0, 0.5, -1.5),
    (1, 1, -2.0, 0.25),
    (0, 2, 0.75, 3.0),
    (3, 0, -1.0, 0.4),
    (2, 1, 0.6, -0.7),
    (1, 2, 1.1, 2.2),
    (0, 3, -0.9, -1.3),
];

#[test]
fn cubic_map_recovered_exactly_and_selected() {
    let region = Region::new([0.7, -1.2], [0.3, 0.5]);
    let f = poly_map(CUBIC, region.center);
    let pts = design_points(&region, &Design::Chebyshev { per_axis: 8 });
    let samples = ok_samples(&f, &pts);

    let p = fit(&samples, region.center, region.half_width, 3).unwrap();
    assert_eq!(p.degree, 3);
    assert_eq!(p.center, region.center);
    assert_eq!(p.monomials, monomials(3));
    assert_eq!(p.monomials.len(), 10);
    for &(i, j, c0, c1) in CUBIC {
        assert!(
            (p.coeff(0, i, j) - c0).abs() < 1e-10,
            "x0^{i} x1^{j}: {} vs {c0}",
            p.coeff(0, i, j)
        );
        assert!(
            (p.coeff(1, i, j) - c1).abs() < 1e-10,
            "x0^{i} x1^{j}: {} vs {c1}",
            p.coeff(1, i, j)
        );
    }
    // A degree-5 fit of the same map has (numerically) zero coefficients above degree 3.
    let p5 = fit(&samples, region.center, region.half_width, 5).unwrap();
    for (k, &(i, j)) in p5.monomials.iter().enumerate() {
        if i + j > 3 {
            assert!(p5.coeffs[0][k].abs() < 1e-8 && p5.coeffs[1][k].abs() < 1e-8);
        }
    }

    let (sel, rep) = fit_select(&samples, &region, 1..=6).unwrap();
    assert!(rep.degree >= 3, "{rep:?}");
    assert_eq!(
        rep.degree, 3,
        "rounding-level ties go to the lowest degree: {rep:?}"
    );
    assert_eq!(sel.degree, rep.degree);
    assert!(rep.heldout_max_residual < 1e-11, "{rep:?}");
    assert!(rep.heldout_rms <= rep.heldout_max_residual);
    assert!(
        rep.max_residual < 1e-11 && rep.residual_bound < 1e-9,
        "{rep:?}"
    );
    // Degrees 1 and 2 cannot represent the cubic: their held-out error is large.
    for &(d, e) in &rep.candidates {
        if d < 3 {
            assert!(e > 1e-3, "degree {d}: {e}");
        }
    }
    assert_eq!(rep.train_samples + rep.heldout_samples, 64);
    assert_eq!(rep.heldout_samples, 16);
    assert_eq!(rep.fell, 0);
    assert!(rep.method.contains("EMPIRICAL"));
    // Off the design points too.
    let z = [0.85, -0.9];
    assert!(norm(sel.eval(z), f(z)) < 1e-12);
}

fn smooth(z: [f64; 2]) -> [f64; 2] {
    [
        (1.3 * z[0]).sin() * (0.4 * z[1]).exp() + 0.2 * z[1],
        (z[0] - 0.7 * z[1]).cos() + 0.1 * z[0] * z[1],
    ]
}

/// The true max |ρ − ρ̂| over a dense 301×301 grid of the region (independent of the design).
fn dense_max_error(p: &PolyFit, region: &Region, f: impl Fn([f64; 2]) -> [f64; 2]) -> f64 {
    let n = 301;
    let (lo, hi) = (region.lo(), region.hi());
    let mut worst: f64 = 0.0;
    for a in 0..n {
        for b in 0..n {
            let z = [
                lo[0] + (hi[0] - lo[0]) * a as f64 / (n - 1) as f64,
                lo[1] + (hi[1] - lo[1]) * b as f64 / (n - 1) as f64,
            ];
            worst = worst.max(norm(f(z), p.eval(z)));
        }
    }
    worst
}

fn smooth2(z: [f64; 2]) -> [f64; 2] {
    [
        (0.5 * z[0]).exp() * z[1].cos(),
        1.0 / (1.5 + z[0] * z[0] + 0.3 * z[1]),
    ]
}

fn report_line(what: &str, rep: &safeswitch::fit::FitReport, truth: f64) {
    eprintln!(
        "{what}: degree {}, held-out {:.2e}, max sample residual {:.2e}, L {:.2e}, h {:.3}, \
         bound {:.2e}, true max on dense grid {truth:.2e}",
        rep.degree,
        rep.heldout_max_residual,
        rep.max_residual,
        rep.residual_lipschitz,
        rep.covering_radius,
        rep.residual_bound
    );
}

#[test]
fn smooth_map_error_decreases_with_degree() {
    let region = Region::new([0.2, -0.1], [0.6, 0.5]);
    for design in [
        Design::Chebyshev { per_axis: 14 },
        Design::LatinHypercube { n: 200, seed: 11 },
    ] {
        let pts = design_points(&region, &design);
        let samples = ok_samples(smooth, &pts);
        let (p, rep) = fit_select(&samples, &region, 1..=6).unwrap();
        let errs: Vec<f64> = rep.candidates.iter().map(|c| c.1).collect();
        assert_eq!(rep.candidates.len(), 6, "{design:?}: {rep:?}");
        for w in errs.windows(2) {
            assert!(
                w[1] < w[0],
                "{design:?}: held-out error not decreasing: {errs:?}"
            );
        }
        assert_eq!(rep.degree, 6, "{design:?}: {rep:?}");
        assert_eq!(p.degree, 6);
        assert!(rep.heldout_max_residual < 1e-4, "{design:?}: {rep:?}");
        assert!(rep.heldout_rms <= rep.heldout_max_residual);
        assert!(rep.residual_bound > rep.max_residual);
        assert!(rep.residual_lipschitz > 0.0 && rep.covering_radius > 0.0);
        // The covering radius of ~200 points in a 1.2 × 1.0 box is small.
        assert!(rep.covering_radius < 0.5);
    }
}

/// On Chebyshev designs (the ones meant for certificates) the inflated bound e_p covers the
/// true error measured on a dense independent grid.
#[test]
fn residual_bound_covers_dense_grid_error_on_chebyshev_designs() {
    type Map = fn([f64; 2]) -> [f64; 2];
    let cases: [(&str, Map, Region, usize, std::ops::RangeInclusive<usize>); 3] = [
        (
            "sin·exp",
            smooth,
            Region::new([0.2, -0.1], [0.6, 0.5]),
            14,
            1..=6,
        ),
        (
            "exp·cos, 1/(…)",
            smooth2,
            Region::new([0.5, 0.3], [0.4, 0.7]),
            10,
            1..=5,
        ),
        (
            "sin·exp, coarse",
            smooth,
            Region::new([0.2, -0.1], [0.6, 0.5]),
            7,
            1..=3,
        ),
    ];
    for (name, f, region, m, degrees) in cases {
        let pts = design_points(&region, &Design::Chebyshev { per_axis: m });
        let (p, rep) = fit_select(&ok_samples(f, &pts), &region, degrees).unwrap();
        let truth = dense_max_error(&p, &region, f);
        report_line(name, &rep, truth);
        assert!(
            rep.residual_bound >= truth,
            "{name}: bound {} < truth {truth}",
            rep.residual_bound
        );
        // …and is not vacuous.
        assert!(rep.residual_bound < 100.0 * truth, "{name}: {rep:?}");
    }
}

/// The bound is EMPIRICAL: a Latin hypercube leaves the corners unsampled, the fit extrapolates
/// there, and the nearest-neighbour Lipschitz estimate (which only sees the residual between
/// samples) misses the growth. This example documents that e_p can then be exceeded; if it
/// starts to pass, the method became more conservative and the docs should say so.
#[test]
fn residual_bound_is_empirical_latin_hypercube_corners_escape() {
    let region = Region::new([0.2, -0.1], [0.6, 0.5]);
    let pts = design_points(&region, &Design::LatinHypercube { n: 200, seed: 11 });
    let (p, rep) = fit_select(&ok_samples(smooth, &pts), &region, 1..=6).unwrap();
    let truth = dense_max_error(&p, &region, smooth);
    report_line("LHS", &rep, truth);
    assert!(rep.residual_bound < truth, "{rep:?} vs {truth}");
    // The excess is where the design is thin: near a corner.
    let (lo, hi) = (region.lo(), region.hi());
    let corners = [
        [lo[0], lo[1]],
        [lo[0], hi[1]],
        [hi[0], lo[1]],
        [hi[0], hi[1]],
    ];
    let worst_corner = corners
        .iter()
        .map(|&c| norm(smooth(c), p.eval(c)))
        .fold(0.0, f64::max);
    assert!(
        worst_corner > rep.residual_bound,
        "{worst_corner} vs {rep:?}"
    );
}

#[test]
fn falls_are_recorded_and_excluded() {
    let region = Region::new([0.0, 0.0], [1.0, 1.0]);
    let pmap = poly_map(CUBIC, region.center);
    // The robot "falls" in a corner; NaN would appear if the fall were evaluated.
    let f = |z: [f64; 2]| {
        if z[0] + z[1] > 1.2 {
            Err(format!("fell at {z:?}"))
        } else {
            Ok(pmap(z))
        }
    };
    let pts = design_points(&region, &Design::Chebyshev { per_axis: 9 });
    let samples = sample(&f, &pts, "falls");
    let n_fell = samples.iter().filter(|s| s.fell()).count();
    assert!(n_fell > 0 && n_fell < pts.len());
    assert!(samples.iter().all(|s| s.fell() == (s.z[0] + s.z[1] > 1.2)));
    let (p, rep) = fit_select(&samples, &region, 1..=4).unwrap();
    assert_eq!(rep.fell, n_fell);
    assert_eq!(rep.train_samples + rep.heldout_samples, pts.len() - n_fell);
    assert!(rep.method.contains("fell"));
    assert_eq!(rep.degree, 3);
    for &(i, j, c0, c1) in CUBIC {
        assert!((p.coeff(0, i, j) - c0).abs() < 1e-9 && (p.coeff(1, i, j) - c1).abs() < 1e-9);
    }
    // The hole left by the falls enlarges the covering radius beyond that of the full grid.
    let full = ok_samples(&pmap, &pts);
    let (_, rep_full) = fit_select(&full, &region, 3..=3).unwrap();
    assert!(rep.covering_radius > rep_full.covering_radius);
}

#[test]
fn fit_errors_are_readable() {
    let region = Region::new([0.0, 0.0], [1.0, 1.0]);
    let f = poly_map(CUBIC, region.center);
    let four = ok_samples(&f, &[[0.1, 0.2], [0.3, -0.4], [-0.5, 0.6], [0.7, 0.8]]);
    let e = fit(&four, region.center, region.half_width, 3).unwrap_err();
    assert!(matches!(
        e,
        FitError::TooFewSamples {
            usable: 4,
            degree: 3,
            coeffs: 10,
            ..
        }
    ));
    assert_eq!(
        e.to_string(),
        "only 4 usable samples for degree 3 (10 coefficients)"
    );

    // Falls do not count as usable samples.
    let mut with_falls = ok_samples(
        &f,
        &design_points(&region, &Design::Chebyshev { per_axis: 3 }),
    );
    for s in with_falls.iter_mut().skip(4) {
        s.value = Err("fell".into());
    }
    let e = fit(&with_falls, region.center, region.half_width, 2).unwrap_err();
    assert_eq!(
        e.to_string(),
        "only 4 usable samples for degree 2 (6 coefficients); 5 samples fell"
    );

    let all_fell: Vec<Sample> = (0..5)
        .map(|k| Sample {
            z: [k as f64 * 0.1, 0.0],
            value: Err("fell".into()),
        })
        .collect();
    let e = fit(&all_fell, region.center, region.half_width, 1).unwrap_err();
    assert!(matches!(e, FitError::AllFell(5)));
    assert_eq!(e.to_string(), "all 5 samples fell");
    assert!(matches!(
        fit_select(&all_fell, &region, 1..=2),
        Err(FitError::AllFell(5))
    ));
    assert!(matches!(
        fit(&[], region.center, region.half_width, 1),
        Err(FitError::NoSamples)
    ));

    // NaN in a value is an error, not silently dropped or fitted.
    let mut nan = ok_samples(
        &f,
        &design_points(&region, &Design::Chebyshev { per_axis: 6 }),
    );
    nan[7].value = Ok([0.5, f64::NAN]);
    let e = fit(&nan, region.center, region.half_width, 2).unwrap_err();
    assert!(
        matches!(e, FitError::NonFiniteValue { index: 7, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("non-finite value"), "{e}");
    assert!(matches!(
        fit_select(&nan, &region, 1..=3),
        Err(FitError::NonFiniteValue { index: 7, .. })
    ));
    nan[7].value = Ok([f64::INFINITY, 0.0]);
    assert!(matches!(
        fit(&nan, region.center, region.half_width, 2),
        Err(FitError::NonFiniteValue { .. })
    ));

    // Points on a line cannot determine a 2-D quadratic.
    let line: Vec<[f64; 2]> = (0..20)
        .map(|k| [k as f64 / 20.0, 0.5 * k as f64 / 20.0])
        .collect();
    let e = fit(&ok_samples(&f, &line), region.center, region.half_width, 2).unwrap_err();
    assert!(
        matches!(e, FitError::RankDeficient { degree: 2, .. }),
        "{e}"
    );

    // fit_select: every candidate skipped → NoCandidate listing the reasons; bad inputs.
    let e = fit_select(&ok_samples(&f, &line), &region, 2..=3).unwrap_err();
    assert!(
        matches!(e, FitError::NoCandidate(ref r) if r.len() == 2),
        "{e}"
    );
    let many = ok_samples(
        &f,
        &design_points(&region, &Design::Chebyshev { per_axis: 5 }),
    );
    #[allow(clippy::reversed_empty_ranges)]
    let empty = 3..=2;
    assert!(matches!(
        fit_select(&many, &region, empty),
        Err(FitError::EmptyDegreeRange { .. })
    ));
    assert!(matches!(
        fit(&many, region.center, [0.0, 1.0], 1),
        Err(FitError::BadScale(_))
    ));
    assert!(matches!(
        fit_select(&many, &Region::new([0.0, 0.0], [1.0, -1.0]), 1..=2),
        Err(FitError::BadRegion { .. })
    ));
}

#[test]
fn chebyshev_design() {
    let region = Region::new([1.5, -0.25], [0.4, 0.1]);
    let m = 7;
    let pts = design_points(&region, &Design::Chebyshev { per_axis: m });
    assert_eq!(pts.len(), m * m);
    assert_eq!(
        pts,
        design_points(&region, &Design::Chebyshev { per_axis: m })
    );
    let tol = 1e-14;
    for p in &pts {
        for i in 0..2 {
            assert!(
                (p[i] - region.center[i]).abs() <= region.half_width[i] + tol,
                "{p:?}"
            );
        }
    }
    let (lo, hi) = (region.lo(), region.hi());
    for corner in [
        [lo[0], lo[1]],
        [lo[0], hi[1]],
        [hi[0], lo[1]],
        [hi[0], hi[1]],
    ] {
        assert!(
            pts.iter().any(|p| norm(*p, corner) < tol),
            "corner {corner:?} missing"
        );
    }
    // Odd count: the centre is a node.
    assert!(pts.iter().any(|p| norm(*p, region.center) < tol));
    // Nodes are the Chebyshev–Lobatto points cos(πk/(m−1)) on each axis.
    let mut axis0: Vec<f64> = pts
        .iter()
        .map(|p| (p[0] - region.center[0]) / region.half_width[0])
        .collect();
    axis0.sort_by(f64::total_cmp);
    axis0.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    assert_eq!(axis0.len(), m);
    for (k, x) in axis0.iter().enumerate() {
        let expect = -(std::f64::consts::PI * k as f64 / (m - 1) as f64).cos();
        assert!((x - expect).abs() < 1e-12, "{x} vs {expect}");
    }
    let distinct: HashSet<_> = pts
        .iter()
        .map(|p| (p[0].to_bits(), p[1].to_bits()))
        .collect();
    assert_eq!(distinct.len(), m * m);
    assert_eq!(
        design_points(&region, &Design::Chebyshev { per_axis: 1 }),
        vec![region.center]
    );
    assert!(design_points(&region, &Design::Chebyshev { per_axis: 0 }).is_empty());
}

#[test]
fn latin_hypercube_design() {
    let region = Region::new([-0.3, 2.0], [0.7, 1.3]);
    let n = 37;
    let design = Design::LatinHypercube { n, seed: 5 };
    let pts = design_points(&region, &design);
    assert_eq!(pts.len(), n);
    assert_eq!(pts, design_points(&region, &design));
    assert_ne!(
        pts,
        design_points(&region, &Design::LatinHypercube { n, seed: 6 })
    );
    let lo = region.lo();
    for axis in 0..2 {
        let mut strata: Vec<usize> = pts
            .iter()
            .map(|p| {
                ((p[axis] - lo[axis]) / (2.0 * region.half_width[axis]) * n as f64).floor() as usize
            })
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..n).collect::<Vec<_>>(), "axis {axis}");
    }
    assert!(pts.iter().all(|&p| region.contains(p)));
    // The two axes are not the same permutation (the design is not the diagonal).
    let diag = pts.iter().all(|p| {
        let a = (p[0] - lo[0]) / (2.0 * region.half_width[0]);
        let b = (p[1] - lo[1]) / (2.0 * region.half_width[1]);
        (a * n as f64).floor() == (b * n as f64).floor()
    });
    assert!(!diag);
    assert!(design_points(&region, &Design::LatinHypercube { n: 0, seed: 1 }).is_empty());
}

fn test_map(z: [f64; 2]) -> Result<[f64; 2], String> {
    if z[0] > 0.8 {
        Err(format!("fell at {:.3}", z[0]))
    } else {
        Ok([2.0 * z[0] + z[1].sin(), z[1] * z[0] + 1.0])
    }
}

#[test]
fn sample_is_ordered_deterministic_and_parallel() {
    let region = Region::new([0.0, 0.0], [1.0, 1.0]);
    let pts = design_points(&region, &Design::LatinHypercube { n: 64, seed: 3 });
    let a = sample(&test_map, &pts, "order");
    assert_eq!(a.len(), pts.len());
    for (s, p) in a.iter().zip(&pts) {
        assert_eq!(s.z, *p);
        assert_eq!(s.value, test_map(*p));
    }
    assert_eq!(a, sample(&test_map, &pts, "order"));

    let ids = Mutex::new(HashSet::new());
    let slow = |z: [f64; 2]| {
        ids.lock().unwrap().insert(std::thread::current().id());
        std::thread::sleep(std::time::Duration::from_millis(2));
        test_map(z)
    };
    let pool4 = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap();
    let pool1 = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = pool4.install(|| sample(&slow, &pts, "four threads"));
    let threads = ids.lock().unwrap().len();
    assert!(threads > 1, "ran on {threads} thread(s)");
    let c = pool1.install(|| sample(&slow, &pts, "one thread"));
    assert_eq!(a, b);
    assert_eq!(a, c);
    assert!(sample(&test_map, &[], "empty").is_empty());
}

#[test]
fn cache_roundtrip_and_rejections() {
    let dir = temp_dir("cache");
    let cache = Cache::new(dir.clone());
    let mut pts = design_points(
        &Region::new([0.3, 0.3], [0.6, 0.6]),
        &Design::Chebyshev { per_axis: 5 },
    );
    // Awkward floats must survive the JSON round trip exactly.
    pts.push([0.1 + 0.2, 1e-300]);
    pts.push([-0.0, std::f64::consts::PI]);
    let samples = sample(&test_map, &pts, "cache");
    assert!(samples.iter().any(|s| s.fell()));

    let key = Cache::key(&[b"model", b"gait A", b"settings"]);
    assert_eq!(key.len(), 64);
    assert!(key.bytes().all(|b| b.is_ascii_hexdigit()));
    assert_eq!(key, Cache::key(&[b"model", b"gait A", b"settings"]));
    assert_ne!(Cache::key(&[b"ab", b"c"]), Cache::key(&[b"a", b"bc"]));
    assert_ne!(key, Cache::key(&[b"model", b"gait B", b"settings"]));

    assert!(cache.load(&key, &pts).is_none(), "nothing stored yet");
    cache.store(&key, &samples).unwrap();
    assert_eq!(cache.load(&key, &pts), Some(samples.clone()));
    // Atomic write: exactly the entry, no temporary file left behind.
    let files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files, vec![format!("{key}.json")]);

    // Different point set: perturbed by one ulp, reordered, or shorter.
    let mut moved = pts.clone();
    moved[3][1] = f64::from_bits(moved[3][1].to_bits() + 1);
    assert!(cache.load(&key, &moved).is_none());
    let mut swapped = pts.clone();
    swapped.swap(0, 1);
    assert!(cache.load(&key, &swapped).is_none());
    assert!(cache.load(&key, &pts[..pts.len() - 1]).is_none());

    // A file copied under another key is not trusted.
    let other = Cache::key(&[b"something else"]);
    let path = cache.path(&key).unwrap();
    std::fs::copy(&path, cache.path(&other).unwrap()).unwrap();
    assert!(cache.load(&other, &pts).is_none());
    // Not a key at all: never turned into a path.
    assert!(cache.load("../../etc/passwd", &pts).is_none());
    assert!(cache.store("not-a-key", &samples).is_err());

    // Corrupted entry (truncated, or garbage) → None.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    assert!(cache.load(&key, &pts).is_none());
    std::fs::write(&path, b"\x00\xffnot json").unwrap();
    assert!(cache.load(&key, &pts).is_none());

    // Non-finite values are refused rather than written as JSON null.
    let bad = vec![Sample {
        z: [0.0, 0.0],
        value: Ok([f64::NAN, 0.0]),
    }];
    assert!(cache.store(&Cache::key(&[b"nan"]), &bad).is_err());

    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sample_cached_hits_after_miss() {
    let dir = temp_dir("sample-cached");
    let cache = Cache::new(dir.join("nested"));
    let pts = design_points(
        &Region::new([0.0, 0.0], [1.0, 1.0]),
        &Design::LatinHypercube { n: 30, seed: 9 },
    );
    let calls = AtomicUsize::new(0);
    let f = |z: [f64; 2]| {
        calls.fetch_add(1, Ordering::Relaxed);
        test_map(z)
    };
    let key = Cache::key(&[b"sample_cached"]);
    let (a, hit) = sample_cached(&f, &pts, Some(&cache), &key, "miss");
    assert!(!hit);
    assert_eq!(calls.load(Ordering::Relaxed), 30);
    let (b, hit) = sample_cached(&f, &pts, Some(&cache), &key, "hit");
    assert!(hit);
    assert_eq!(calls.load(Ordering::Relaxed), 30, "a hit evaluates nothing");
    assert_eq!(a, b);
    // Another point set under the same key is recomputed (and replaces the entry).
    let (c, hit) = sample_cached(&f, &pts[..10], Some(&cache), &key, "other points");
    assert!(!hit);
    assert_eq!(c, a[..10].to_vec());
    // No cache: always evaluates.
    let (d, hit) = sample_cached(&f, &pts, None, &key, "no cache");
    assert!(!hit);
    assert_eq!(d, a);
    assert_eq!(calls.load(Ordering::Relaxed), 70);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn default_cache_dir_is_named() {
    let d = Cache::default_dir();
    match std::env::var_os("SAFESWITCH_CACHE") {
        Some(v) if !v.is_empty() => assert_eq!(d, PathBuf::from(v)),
        _ => assert!(d.ends_with(".safeswitch-cache")),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn quadratic_coefficients_are_reproduced(
        c in proptest::collection::vec(-5.0f64..5.0, 12),
        center in proptest::array::uniform2(-2.0f64..2.0),
        hw in proptest::array::uniform2(0.05f64..2.0),
        lhs in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let mons = monomials(2);
        let terms: Vec<(u32, u32, f64, f64)> =
            mons.iter().enumerate().map(|(k, &(i, j))| (i, j, c[2 * k], c[2 * k + 1])).collect();
        let region = Region::new(center, hw);
        let design = if lhs {
            Design::LatinHypercube { n: 20, seed }
        } else {
            Design::Chebyshev { per_axis: 4 }
        };
        let pts = design_points(&region, &design);
        let samples = ok_samples(poly_map(&terms, center), &pts);
        let p = fit(&samples, center, hw, 2).unwrap();
        for &(i, j, c0, c1) in &terms {
            prop_assert!((p.coeff(0, i, j) - c0).abs() < 1e-8, "x0^{} x1^{}: {} vs {}", i, j, p.coeff(0, i, j), c0);
            prop_assert!((p.coeff(1, i, j) - c1).abs() < 1e-8, "x0^{} x1^{}: {} vs {}", i, j, p.coeff(1, i, j), c1);
        }
    }
}

/// The disk design on an elliptic region: every point inside the ellipse, the boundary
/// reached, and the covering radius well below the ellipse's size.
#[test]
fn chebyshev_disk_points_fill_the_ellipse() {
    use safeswitch::fit::{Design, Region, covering_radius, design_points};
    let r = [[40.0, -12.0], [-12.0, 30.0]];
    let region = Region::ellipse([0.3, -0.2], r).unwrap();
    let pts = design_points(&region, &Design::ChebyshevDisk { per_axis: 11 });
    assert_eq!(pts.len(), 121);
    let q = |z: [f64; 2]| {
        let x = [z[0] - 0.3, z[1] + 0.2];
        r[0][0] * x[0] * x[0] + 2.0 * r[0][1] * x[0] * x[1] + r[1][1] * x[1] * x[1]
    };
    let mut on_boundary = 0;
    for &z in &pts {
        assert!(q(z) <= 1.0 + 1e-12, "{z:?} outside the ellipse");
        assert!(region.contains(z));
        if (q(z) - 1.0).abs() < 1e-9 {
            on_boundary += 1;
        }
    }
    assert_eq!(
        on_boundary, 40,
        "the square's 40 edge nodes land on the ellipse"
    );
    let h = covering_radius(&region, &pts, 201);
    let minor = (1.0 / 50.0f64).sqrt(); // semi-axis ≥ 1/√λmax(R); λmax < 50
    assert!(
        h.is_finite() && h < 0.35 * minor,
        "covering radius {h} vs semi-axis {minor}"
    );
    // a non-positive-definite R is refused
    assert!(Region::ellipse([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]]).is_none());
}
