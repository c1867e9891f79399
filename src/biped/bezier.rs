//! Bézier polynomials in the phase variable, with their first two derivatives.
//!
//! A virtual constraint of degree `M` is `b(s) = Σ_{k=0}^{M} α_k · C(M,k) s^k (1−s)^{M−k}`,
//! `s ∈ [0, 1]` the normalised phase. The derivatives are Bézier polynomials of the forward
//! differences: `b'(s) = M Σ (α_{k+1} − α_k) B_{k,M−1}(s)` and
//! `b''(s) = M(M−1) Σ (α_{k+2} − 2α_{k+1} + α_k) B_{k,M−2}(s)`. Consequently
//! `b(0) = α_0`, `b(1) = α_M`, `b'(0) = M(α_1 − α_0)` and `b'(1) = M(α_M − α_{M−1})`: the
//! first and last two coefficients fix the posture and velocity direction at the ends of a
//! step, which is how every gait is made to share one end-of-step state.

/// Largest supported degree (coefficients are held in fixed arrays: no allocation).
pub const MAX_DEGREE: usize = 10;

/// Σ c_k B_{k,m}(s) by de Casteljau (stable for s slightly outside [0, 1] too).
fn casteljau(coeffs: &[f64], s: f64) -> f64 {
    let m = coeffs.len();
    if m == 0 {
        return 0.0;
    }
    let mut b = [0.0f64; MAX_DEGREE + 1];
    b[..m].copy_from_slice(coeffs);
    for r in 1..m {
        for k in 0..m - r {
            b[k] = (1.0 - s) * b[k] + s * b[k + 1];
        }
    }
    b[0]
}

/// `(b(s), b'(s), b''(s))` for the coefficients `alpha` (degree `alpha.len() − 1 ≤ MAX_DEGREE`).
pub fn bezier(alpha: &[f64], s: f64) -> (f64, f64, f64) {
    let n = alpha.len();
    assert!(
        (1..=MAX_DEGREE + 1).contains(&n),
        "Bézier degree out of range"
    );
    let m = (n - 1) as f64;
    let value = casteljau(alpha, s);
    if n < 2 {
        return (value, 0.0, 0.0);
    }
    let mut d1 = [0.0f64; MAX_DEGREE];
    for k in 0..n - 1 {
        d1[k] = alpha[k + 1] - alpha[k];
    }
    let first = m * casteljau(&d1[..n - 1], s);
    if n < 3 {
        return (value, first, 0.0);
    }
    let mut d2 = [0.0f64; MAX_DEGREE];
    for k in 0..n - 2 {
        d2[k] = d1[k + 1] - d1[k];
    }
    let second = m * (m - 1.0) * casteljau(&d2[..n - 2], s);
    (value, first, second)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_derivatives_match_finite_differences() {
        let a = [0.3, -0.2, 0.9, 0.1, 0.4, -0.5, 0.25];
        let (v0, d0, _) = bezier(&a, 0.0);
        let (v1, d1, _) = bezier(&a, 1.0);
        assert!((v0 - a[0]).abs() < 1e-15 && (v1 - a[6]).abs() < 1e-15);
        assert!((d0 - 6.0 * (a[1] - a[0])).abs() < 1e-12);
        assert!((d1 - 6.0 * (a[6] - a[5])).abs() < 1e-12);
        for &s in &[0.1, 0.37, 0.5, 0.81] {
            let h = 1e-5;
            let (_, d, dd) = bezier(&a, s);
            let (p, dp, _) = bezier(&a, s + h);
            let (m, dm, _) = bezier(&a, s - h);
            assert!(
                (d - (p - m) / (2.0 * h)).abs() < 1e-8,
                "first derivative at {s}"
            );
            assert!(
                (dd - (dp - dm) / (2.0 * h)).abs() < 1e-6,
                "second derivative at {s}"
            );
        }
    }

    #[test]
    fn equally_spaced_coefficients_give_a_line() {
        let a: Vec<f64> = (0..7).map(|k| 1.0 + 0.5 * k as f64 / 6.0).collect();
        for &s in &[0.0, 0.2, 0.6, 1.0] {
            let (v, d, dd) = bezier(&a, s);
            assert!((v - (1.0 + 0.5 * s)).abs() < 1e-14);
            assert!((d - 0.5).abs() < 1e-13 && dd.abs() < 1e-12);
        }
    }
}
