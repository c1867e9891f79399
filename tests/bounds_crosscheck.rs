//! Cross-checks of the switching bounds against independent computations: dense sampling of
//! the ellipse boundary for ω_pq, the closed-form (Proposition-1-style) bounds, and brute-force
//! sampling of V_q/V_p for μ = ω/κ.

use num_rational::BigRational;
use safeswitch::bounds::{
    Lyapunov, certify_pair, mu_closed_form, omega_pair_closed_form, omega_pair_float,
};
use safeswitch::rational::{parse_rational, to_f64};

fn r(s: &str) -> BigRational {
    parse_rational(s).unwrap()
}

/// Three ellipses of different shapes and nearby centres (exact rationals).
fn lyapunovs() -> Vec<Lyapunov> {
    let m = |a: &str, b: &str, c: &str| vec![vec![r(a), r(b)], vec![r(b), r(c)]];
    vec![
        Lyapunov::new(vec![r("-0.03"), r("1.19")], m("0.9", "0.2", "0.6")),
        Lyapunov::new(vec![r("0"), r("1.2")], m("1", "-0.1", "0.8")),
        Lyapunov::new(vec![r("0.035"), r("1.18")], m("0.5", "0.05", "1.1")),
    ]
}

/// max V_q over {V_p = level} by 200 000 samples of the boundary plus golden-section
/// refinement around the best sample (V_q is convex, so its maximum on the sublevel set is on
/// the boundary).
fn sampled_max(vp: &Lyapunov, vq: &Lyapunov, level: f64) -> f64 {
    let p = vp.matrix_f();
    let chol = p.clone().cholesky().unwrap();
    let linv_t = chol.l().try_inverse().unwrap().transpose();
    let zp = vp.center_f().clone();
    let at = |th: f64| {
        let y = nalgebra::DVector::from_vec(vec![th.cos(), th.sin()]) * level.sqrt();
        let z = &zp + &linv_t * y;
        vq.eval_f(&[z[0], z[1]])
    };
    let n = 200_000;
    let h = std::f64::consts::TAU / n as f64;
    let (mut best, mut arg) = (f64::MIN, 0.0);
    for k in 0..n {
        let v = at(k as f64 * h);
        if v > best {
            best = v;
            arg = k as f64 * h;
        }
    }
    let (mut a, mut b) = (arg - h, arg + h);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let (c1, c2) = (b - g * (b - a), a + g * (b - a));
        if at(c1) > at(c2) { b = c2 } else { a = c1 }
    }
    best.max(at(0.5 * (a + b)))
}

#[test]
fn certified_omega_pairs_match_dense_boundary_sampling() {
    let vs = lyapunovs();
    for level in ["1/1000", "3/100", "1/5"] {
        let lv = r(level);
        for p in 0..3 {
            for q in 0..3 {
                let (bound, value) = certify_pair(p, q, &vs, &lv).unwrap();
                let t = to_f64(&bound.t);
                let sampled = if p == q {
                    to_f64(&lv)
                } else {
                    sampled_max(&vs[p], &vs[q], to_f64(&lv))
                };
                assert!(
                    t >= sampled * (1.0 - 1e-15),
                    "({p},{q}) at {level}: certified {t} below sampled {sampled}"
                );
                assert!(
                    (t - sampled) / sampled <= 1e-9,
                    "({p},{q}) at {level}: {t} vs sampled {sampled}"
                );
                assert!(
                    (value - sampled).abs() / sampled <= 1e-9,
                    "secular value {value} vs {sampled}"
                );
            }
        }
    }
}

#[test]
fn closed_form_bounds_are_never_below_the_exact_values() {
    let vs = lyapunovs();
    for k in 1..=40 {
        let level = 1e-4 * 1.3f64.powi(k);
        let mut omega: f64 = level;
        for p in 0..3 {
            for q in 0..3 {
                if p == q {
                    continue;
                }
                let (exact, _) = omega_pair_float(&vs[p], &vs[q], level).unwrap();
                let cf = omega_pair_closed_form(&vs[p], &vs[q], level).unwrap();
                assert!(
                    cf >= exact * (1.0 - 1e-12),
                    "closed form {cf} < exact {exact} at {level}"
                );
                omega = omega.max(exact);
            }
        }
        let mu_cf = mu_closed_form(&vs, level).unwrap();
        assert!(mu_cf >= omega / level * (1.0 - 1e-12));
    }
}

/// μ(κ) = ω(κ)/κ bounds V_q/V_p on B_p \ int M_p(κ), and is attained on the boundary V_p = κ.
#[test]
fn mu_is_the_sup_of_the_ratio_outside_m_kappa() {
    let vs = lyapunovs();
    let kappa = 0.01;
    let c = 0.3;
    for p in 0..3 {
        for q in 0..3 {
            if p == q {
                continue;
            }
            let (omega_pq, _) = omega_pair_float(&vs[p], &vs[q], kappa).unwrap();
            let mu_pq = omega_pq / kappa;
            let chol = vs[p].matrix_f().clone().cholesky().unwrap();
            let linv_t = chol.l().try_inverse().unwrap().transpose();
            let zp = vs[p].center_f().clone();
            let mut max_ratio: f64 = 0.0;
            for i in 0..400 {
                // levels from κ to c, angles on a fine grid
                let level = kappa + (c - kappa) * (i as f64 / 399.0).powi(3);
                for k in 0..720 {
                    let th = std::f64::consts::TAU * k as f64 / 720.0;
                    let y = nalgebra::DVector::from_vec(vec![th.cos(), th.sin()]) * level.sqrt();
                    let z = &zp + &linv_t * y;
                    let ratio = vs[q].eval_f(&[z[0], z[1]]) / vs[p].eval_f(&[z[0], z[1]]);
                    assert!(
                        ratio <= mu_pq * (1.0 + 1e-12),
                        "ratio {ratio} > μ {mu_pq} at V_p = {level}"
                    );
                    max_ratio = max_ratio.max(ratio);
                }
            }
            assert!(
                max_ratio >= mu_pq * (1.0 - 1e-3),
                "sup {max_ratio} far below μ {mu_pq}"
            );
        }
    }
}
