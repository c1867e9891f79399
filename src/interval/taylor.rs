//! Truncated Taylor series in time with interval coefficients, `x(t) = Σ_{k ≤ n} x_k t^k`,
//! for the high-order Taylor method (`proofs/validated-numerics.md` §4a).
//!
//! Every operation computes the coefficients `0..=n` of the result's series from those of its
//! operands by the standard recurrences (Moore; Griewank–Walther ch. 13), in outward-rounded
//! interval arithmetic, so each coefficient encloses the exact one for every choice of the
//! operands' coefficients in their intervals. `n` is the truncation order of the value:
//! constants carry `n = L − 1` (their higher coefficients are exactly zero), and the result of
//! an operation has the smaller order of its operands.
//!
//! [`solution_coefficients`] runs the recurrence `x_{k+1} = f(x)_k / (k + 1)` of an
//! autonomous ODE `x' = f(x)`: the field evaluated on the series truncated at order `k`
//! determines its `k`-th coefficient exactly, hence `x_{k+1}`.

#![allow(clippy::needless_range_loop)] // series coefficients are indexed by order in several arrays at once

use super::rbd::{IReal, IScalar};
use super::{Interval, IntervalError};
use std::ops::{Add, Mul, Sub};

/// A truncated series with at most `L` coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ITaylor<const L: usize> {
    pub c: [Interval; L],
    pub n: usize,
}

impl<const L: usize> ITaylor<L> {
    /// The series `x₀ + x₁ t + … + x_n tⁿ`.
    pub fn from_coefficients(coeffs: &[Interval]) -> Self {
        assert!(!coeffs.is_empty() && coeffs.len() <= L, "series length");
        let mut c = [Interval::ZERO; L];
        c[..coeffs.len()].copy_from_slice(coeffs);
        ITaylor {
            c,
            n: coeffs.len() - 1,
        }
    }

    fn empty(n: usize) -> Self {
        ITaylor {
            c: [Interval::ZERO; L],
            n,
        }
    }
}

fn k_inv(k: usize) -> Interval {
    Interval::ONE / Interval::point(k as f64)
}

impl<const L: usize> Add for ITaylor<L> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        let mut r = Self::empty(self.n.min(o.n));
        for k in 0..=r.n {
            r.c[k] = self.c[k] + o.c[k];
        }
        r
    }
}

impl<const L: usize> Sub for ITaylor<L> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        let mut r = Self::empty(self.n.min(o.n));
        for k in 0..=r.n {
            r.c[k] = self.c[k] - o.c[k];
        }
        r
    }
}

impl<const L: usize> Mul for ITaylor<L> {
    type Output = Self;
    /// The Cauchy product.
    fn mul(self, o: Self) -> Self {
        let n = self.n.min(o.n);
        let mut r = Self::empty(n);
        // constants (a point series of order 0 content) are common: skip their zero tail
        let la = last_nonzero(&self.c, n);
        let lb = last_nonzero(&o.c, n);
        for k in 0..=n {
            let mut acc = Interval::ZERO;
            let lo = k.saturating_sub(lb);
            for j in lo..=k.min(la) {
                acc += self.c[j] * o.c[k - j];
            }
            r.c[k] = acc;
        }
        r
    }
}

fn last_nonzero(c: &[Interval], n: usize) -> usize {
    (0..=n).rev().find(|&k| c[k] != Interval::ZERO).unwrap_or(0)
}

impl<const L: usize> ITaylor<L> {
    /// `(sin x, cos x)`: `s_k = (1/k) Σ_{j=1}^{k} j x_j c_{k−j}`, `c_k = −(1/k) Σ j x_j s_{k−j}`.
    fn sin_cos(self) -> (Self, Self) {
        let n = self.n;
        let mut s = Self::empty(n);
        let mut c = Self::empty(n);
        s.c[0] = self.c[0].sin();
        c.c[0] = self.c[0].cos();
        let lx = last_nonzero(&self.c, n);
        for k in 1..=n {
            let (mut a, mut b) = (Interval::ZERO, Interval::ZERO);
            for j in 1..=k.min(lx) {
                let jx = Interval::point(j as f64) * self.c[j];
                a += jx * c.c[k - j];
                b += jx * s.c[k - j];
            }
            let ki = k_inv(k);
            s.c[k] = a * ki;
            c.c[k] = -(b * ki);
        }
        (s, c)
    }

    /// `q = a / b`: `q_k = (a_k − Σ_{j=1}^{k} b_j q_{k−j}) / b₀`.
    fn divide(self, o: Self) -> Result<Self, IntervalError> {
        let n = self.n.min(o.n);
        let mut q = Self::empty(n);
        let lb = last_nonzero(&o.c, n);
        for k in 0..=n {
            let mut acc = self.c[k];
            for j in 1..=k.min(lb) {
                acc -= o.c[j] * q.c[k - j];
            }
            q.c[k] = acc.checked_div(o.c[0])?;
        }
        Ok(q)
    }
}

impl<const L: usize> IScalar for ITaylor<L> {
    fn cst(x: f64) -> Self {
        Self::from_interval(Interval::point(x))
    }
    fn sin(self) -> Self {
        self.sin_cos().0
    }
    fn cos(self) -> Self {
        self.sin_cos().1
    }
}

impl<const L: usize> IReal for ITaylor<L> {
    fn div(self, o: Self) -> Result<Self, IntervalError> {
        self.divide(o)
    }
    /// `t' = (1 − t²) x'`: `t_k = (1/k) Σ_{j=1}^{k} j x_j p_{k−j}`, `p = 1 − t²`.
    fn tanh(self) -> Self {
        let n = self.n;
        let mut t = Self::empty(n);
        let mut p = Self::empty(n);
        t.c[0] = self.c[0].tanh();
        p.c[0] = Interval::ONE - t.c[0].sqr();
        for k in 1..=n {
            let mut a = Interval::ZERO;
            for j in 1..=k {
                a += Interval::point(j as f64) * self.c[j] * p.c[k - j];
            }
            t.c[k] = a * k_inv(k);
            let mut sq = Interval::ZERO;
            for j in 0..=k {
                sq += t.c[j] * t.c[k - j];
            }
            p.c[k] = -sq;
        }
        t
    }
    /// `r' = x' / (1 + x²)`.
    fn atan(self) -> Self {
        let n = self.n;
        let mut r = Self::empty(n);
        r.c[0] = self.c[0].atan();
        if n == 0 {
            return r;
        }
        let d = Self::cst(1.0) + self * self;
        let mut dx = Self::empty(n - 1);
        for k in 0..n {
            dx.c[k] = Interval::point((k + 1) as f64) * self.c[k + 1];
        }
        let mut d1 = d;
        d1.n = n - 1;
        match dx.divide(d1) {
            Ok(q) => {
                for k in 1..=n {
                    r.c[k] = q.c[k - 1] * k_inv(k);
                }
            }
            Err(_) => {
                for k in 1..=n {
                    r.c[k] = Interval::ENTIRE;
                }
            }
        }
        r
    }
    /// `r_k = (x_k − Σ_{j=1}^{k−1} r_j r_{k−j}) / (2 r₀)`.
    fn sqrt(self) -> Result<Self, IntervalError> {
        let n = self.n;
        let mut r = Self::empty(n);
        r.c[0] = self.c[0].sqrt()?;
        let two_r0 = r.c[0] * Interval::point(2.0);
        for k in 1..=n {
            let mut acc = self.c[k];
            for j in 1..k {
                acc -= r.c[j] * r.c[k - j];
            }
            r.c[k] = acc.checked_div(two_r0)?;
        }
        Ok(r)
    }
    fn value(self) -> Interval {
        self.c[0]
    }
    fn from_interval(x: Interval) -> Self {
        let mut c = [Interval::ZERO; L];
        c[0] = x;
        ITaylor { c, n: L - 1 }
    }
}

/// The Taylor coefficients `x_0 … x_order` of the solution of `x' = f(x)` through every point
/// of the box `x0` (`order < L`): `f` is evaluated on the series truncated at order `k` for
/// `k = 0 … order − 1`.
pub fn solution_coefficients<const L: usize, F>(
    f: F,
    x0: &[Interval],
    order: usize,
) -> Result<Vec<Vec<Interval>>, IntervalError>
where
    F: Fn(&[ITaylor<L>]) -> Result<Vec<ITaylor<L>>, IntervalError>,
{
    assert!(order < L, "order {order} needs L > order");
    let dim = x0.len();
    let mut coeffs: Vec<Vec<Interval>> = x0.iter().map(|&v| vec![v]).collect();
    for k in 0..order {
        let x: Vec<ITaylor<L>> = coeffs
            .iter()
            .map(|c| ITaylor::from_coefficients(c))
            .collect();
        let fx = f(&x)?;
        if fx.len() != dim {
            return Err(IntervalError::Dimension("field output".into()));
        }
        for (c, fi) in coeffs.iter_mut().zip(&fx) {
            if fi.n < k {
                return Err(IntervalError::Dimension("series order lost".into()));
            }
            c.push(fi.c[k] * k_inv(k + 1));
        }
    }
    Ok((0..=order)
        .map(|k| coeffs.iter().map(|c| c[k]).collect())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    type T = ITaylor<12>;

    #[test]
    fn exponential_and_rotation_have_their_known_series() {
        // x' = x: x_k = 1/k!
        let c =
            solution_coefficients::<12, _>(|x: &[T]| Ok(vec![x[0]]), &[Interval::ONE], 10).unwrap();
        let mut fact = 1.0f64;
        let exact: Vec<Vec<f64>> = (0..=10)
            .map(|k| {
                if k > 0 {
                    fact *= k as f64;
                }
                vec![1.0 / fact]
            })
            .collect();
        // 1/k! is not a float for k ≥ 3: compare to the float value within an ulp-ish
        for (k, (e, x)) in c.iter().zip(&exact).enumerate() {
            assert!(
                e[0].inflate(4.0 * f64::EPSILON * x[0]).contains(x[0]),
                "1/{k}!: {:?}",
                e[0]
            );
            assert!(
                e[0].width() <= 8.0 * f64::EPSILON * x[0],
                "1/{k}! too wide: {:?}",
                e[0]
            );
        }
        // x' = y, y' = −x from (0, 1): sin t, cos t
        let c = solution_coefficients::<12, _>(
            |x: &[T]| Ok(vec![x[1], T::cst(0.0) - x[0]]),
            &[Interval::ZERO, Interval::ONE],
            6,
        )
        .unwrap();
        let exact = vec![
            vec![0.0, 1.0],
            vec![1.0, 0.0],
            vec![0.0, -0.5],
            vec![-1.0 / 6.0, 0.0],
            vec![0.0, 1.0 / 24.0],
            vec![1.0 / 120.0, 0.0],
            vec![0.0, -1.0 / 720.0],
        ];
        for (e, x) in c.iter().zip(&exact) {
            for (ei, xi) in e.iter().zip(x) {
                assert!(ei.inflate(1e-17).contains(*xi), "{ei:?} vs {xi}");
            }
        }
    }

    #[test]
    fn elementary_series_match_their_expansions() {
        // t ↦ x(t) = 0.3 + t: sin, cos, tanh, atan, sqrt, 1/x against the derivatives of the
        // closed forms at 0.3 (finite Taylor coefficients computed analytically)
        let x = T::from_coefficients(&[Interval::point(0.3), Interval::ONE]);
        let mut xs = x;
        xs.n = 4;
        let a = 0.3f64;
        let (s, c) = (xs.sin(), xs.cos());
        let sin_c = [
            a.sin(),
            a.cos(),
            -a.sin() / 2.0,
            -a.cos() / 6.0,
            a.sin() / 24.0,
        ];
        let cos_c = [
            a.cos(),
            -a.sin(),
            -a.cos() / 2.0,
            a.sin() / 6.0,
            a.cos() / 24.0,
        ];
        for k in 0..5 {
            assert!(s.c[k].inflate(1e-15).contains(sin_c[k]), "sin {k}");
            assert!(c.c[k].inflate(1e-15).contains(cos_c[k]), "cos {k}");
        }
        let th = xs.tanh();
        let t0 = a.tanh();
        let d1 = 1.0 - t0 * t0;
        let tanh_c = [t0, d1, -t0 * d1, (3.0 * t0 * t0 - 1.0) * d1 / 3.0];
        for k in 0..4 {
            assert!(
                th.c[k].inflate(1e-15).contains(tanh_c[k]),
                "tanh {k}: {:?} vs {}",
                th.c[k],
                tanh_c[k]
            );
        }
        let at = xs.atan();
        let w = 1.0 + a * a;
        let atan_c = [
            a.atan(),
            1.0 / w,
            -a / (w * w),
            (3.0 * a * a - 1.0) / (3.0 * w * w * w),
        ];
        for k in 0..4 {
            assert!(
                at.c[k].inflate(1e-15).contains(atan_c[k]),
                "atan {k}: {:?} vs {}",
                at.c[k],
                atan_c[k]
            );
        }
        let sq = xs.sqrt().unwrap();
        let r = a.sqrt();
        let sqrt_c = [r, 0.5 / r, -0.125 / (r * a), 0.0625 / (r * a * a)];
        for k in 0..4 {
            assert!(
                sq.c[k].inflate(1e-14).contains(sqrt_c[k]),
                "sqrt {k}: {:?} vs {}",
                sq.c[k],
                sqrt_c[k]
            );
        }
        let inv = T::cst(1.0).div(xs).unwrap();
        for k in 0..5 {
            let e = (-1.0f64).powi(k as i32) / a.powi(k as i32 + 1);
            assert!(inv.c[k].inflate(1e-12 * e.abs()).contains(e), "1/x {k}");
        }
        // orders: a constant keeps the other operand's order
        assert_eq!((T::cst(2.0) * xs).n, 4);
        assert_eq!((xs + T::cst(2.0)).n, 4);
    }
}
