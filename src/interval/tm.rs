//! Bivariate Taylor models on the unit box `ζ ∈ [−1, 1]²` (`proofs/validated-numerics.md`
//! §10): a polynomial of total degree `≤ K` with interval coefficients and an interval
//! remainder.
//!
//! A [`Tm`] `T = (c, R)` *encloses* a function `g : [−1, 1]² → ℝ` when for every `ζ` in the
//! box `g(ζ) ∈ Σ_α c_α ζ^α + R`, the sum taken in interval arithmetic at the point `ζ` (so each
//! coefficient may stand for a different real at each `ζ`). Every operation returns a model
//! that encloses the exact result whenever its operands enclose theirs: products keep the terms
//! of degree `≤ K` as coefficients and bound the others over the box into the remainder;
//! `tanh`, `atan`, `sqrt`, `sin`, `cos` and `1/x` are their Taylor polynomials of degree `K`
//! about the midpoint of the constant coefficient, composed with the model, plus the Lagrange
//! term over the model's range (the univariate coefficients from [`ITaylor`]).
//!
//! With the initial offset `z = ẑ + r ζ` of a stride box as the two variables, a model of a
//! smooth function of `z` has a remainder of order `r^{K+1}` (against `r²` for the affine sets
//! of the Lohner step): the measurement of §10 is what this is for.

#![allow(clippy::needless_range_loop)] // coefficients of two models are indexed together

use super::rbd::{IReal, IScalar};
use super::taylor::ITaylor;
use super::{Interval, IntervalError};
use std::ops::{Add, Mul, Neg, Sub};

/// Most coefficients a model holds: total degree `≤ 8` in two variables.
pub const TM_TERMS: usize = 45;
/// Highest supported degree.
pub const TM_MAX_DEGREE: usize = 8;

/// Number of monomials of total degree `≤ k` in two variables.
pub const fn terms(k: usize) -> usize {
    (k + 1) * (k + 2) / 2
}

/// Position of `ζ₀^i ζ₁^j` (graded order: degree `d = i + j` starts at `d(d+1)/2`).
pub const fn index(i: usize, j: usize) -> usize {
    let d = i + j;
    d * (d + 1) / 2 + j
}

/// `EXPONENTS[index(i, j)] = (i, j)`.
const EXPONENTS: [(usize, usize); TM_TERMS] = {
    let mut e = [(0, 0); TM_TERMS];
    let mut d = 0;
    while d <= TM_MAX_DEGREE {
        let mut j = 0;
        while j <= d {
            e[index(d - j, j)] = (d - j, j);
            j += 1;
        }
        d += 1;
    }
    e
};

/// Exponents of the monomial at position `m`.
pub fn exponents(m: usize) -> (usize, usize) {
    EXPONENTS[m]
}

/// Range of `ζ₀^i ζ₁^j` over the unit box.
fn monomial_range(i: usize, j: usize) -> Interval {
    if i == 0 && j == 0 {
        Interval::ONE
    } else if i.is_multiple_of(2) && j.is_multiple_of(2) {
        Interval::new(0.0, 1.0)
    } else {
        Interval::new(-1.0, 1.0)
    }
}

/// A Taylor model of degree `K ≤ 8` in two variables (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tm<const K: usize> {
    /// `c[index(i, j)]`: coefficient of `ζ₀^i ζ₁^j`; entries past `terms(K)` are zero.
    pub c: [Interval; TM_TERMS],
    pub rem: Interval,
}

impl<const K: usize> Tm<K> {
    const DEGREE_OK: () = assert!(K <= TM_MAX_DEGREE, "Taylor-model degree above 8");

    /// The constant `x` (an interval: every real in it, at every `ζ`).
    pub fn constant(x: Interval) -> Self {
        let () = Self::DEGREE_OK;
        let mut c = [Interval::ZERO; TM_TERMS];
        c[0] = x;
        Tm {
            c,
            rem: Interval::ZERO,
        }
    }

    /// The variable `z_j` of the box `Z_j`: `z_j = m + ρ ζ_j` with `m` the midpoint and `ρ` an
    /// upper bound of the radius, so `ζ_j ∈ [−1, 1]` covers all of `Z_j`.
    pub fn var(z: Interval, j: usize) -> Self {
        assert!(j < 2, "a bivariate model");
        let mut t = Self::constant(Interval::point(z.mid()));
        if K >= 1 {
            let m = Interval::point(z.mid());
            let r = (Interval::point(z.hi()) - m)
                .hi()
                .max((m - Interval::point(z.lo())).hi());
            t.c[index(usize::from(j == 0), usize::from(j == 1))] = Interval::point(r);
        }
        t
    }

    /// Range of the polynomial part over the unit box (interval arithmetic on the monomials'
    /// ranges).
    pub fn poly_bound(&self) -> Interval {
        let mut b = Interval::ZERO;
        for m in 0..terms(K) {
            if self.c[m] != Interval::ZERO {
                let (i, j) = EXPONENTS[m];
                b += self.c[m] * monomial_range(i, j);
            }
        }
        b
    }

    /// Range of the model over the unit box.
    pub fn bound(&self) -> Interval {
        self.poly_bound() + self.rem
    }

    /// The enclosure at one point `ζ` of the box.
    pub fn eval(&self, zeta: [f64; 2]) -> Interval {
        self.eval_interval(zeta.map(Interval::point))
    }

    /// The enclosure over a sub-box `ζ` of `[−1, 1]²` (e.g. a rounded point).
    pub fn eval_interval(&self, zeta: [Interval; 2]) -> Interval {
        let (z0, z1) = (zeta[0], zeta[1]);
        let mut v = self.rem;
        for m in 0..terms(K) {
            if self.c[m] != Interval::ZERO {
                let (i, j) = EXPONENTS[m];
                // non-negative powers: `powi` cannot fail
                let zi = z0.powi(i as i32).unwrap_or(Interval::ENTIRE);
                let zj = z1.powi(j as i32).unwrap_or(Interval::ENTIRE);
                v += self.c[m] * zi * zj;
            }
        }
        v
    }

    /// The model with every coefficient of degree `≥ 1` replaced by its midpoint and the
    /// difference moved into the remainder (so the linear algebra on the polynomial part can
    /// be done in floats).
    pub fn sweep(&self) -> Self {
        let mut t = *self;
        for m in 1..terms(K) {
            let c = t.c[m];
            if !c.is_point() {
                let mid = Interval::point(c.mid());
                let (i, j) = EXPONENTS[m];
                t.rem += (c - mid) * monomial_range(i, j);
                t.c[m] = mid;
            }
        }
        t
    }

    /// `s · T` for an interval `s`.
    pub fn scale_by(self, s: Interval) -> Self {
        let mut t = self;
        for m in 0..terms(K) {
            t.c[m] *= s;
        }
        t.rem *= s;
        t
    }

    /// `f(T)` for the univariate function whose Taylor series at any point (or over any
    /// interval) of its domain `series` computes: `Σ_{k ≤ K} a_k(m) (T − m)^k` by Horner in
    /// model arithmetic, `m` the midpoint of `T`'s constant coefficient, plus
    /// `a_{K+1}(m + B) · B^{K+1}` with `B` the range of `T − m` (Taylor's theorem with the
    /// Lagrange remainder: `f` is `C^{K+1}` on `m + B` wherever `series` succeeds on it).
    fn compose(
        self,
        series: impl Fn(ITaylor<10>) -> Result<ITaylor<10>, IntervalError>,
    ) -> Result<Self, IntervalError> {
        let m = Interval::point(self.c[0].mid());
        let mut u = self;
        u.c[0] = self.c[0] - m;
        // m + θ s for θ ∈ [0, 1] and s ∈ b: the hull of b with 0 (b need not contain 0 when
        // the remainder does not)
        let b = u.bound().hull(Interval::ZERO);
        let seed = |x: Interval| {
            let mut s = [Interval::ZERO; 10];
            s[0] = x;
            s[1] = Interval::ONE;
            ITaylor::<10>::from_coefficients(&s[..K + 2])
        };
        let at_m = series(seed(m))?;
        let over = series(seed(m + b))?;
        let mut r = Self::constant(at_m.c[K]);
        for k in (0..K).rev() {
            r = r * u;
            r.c[0] += at_m.c[k];
        }
        r.rem += over.c[K + 1] * b.powi((K + 1) as i32)?;
        if !r.rem.is_bounded() {
            return Err(IntervalError::Domain {
                op: "Taylor-model composition",
                arg: self.bound(),
            });
        }
        Ok(r)
    }

    fn compose_or_entire(
        self,
        series: impl Fn(ITaylor<10>) -> Result<ITaylor<10>, IntervalError>,
    ) -> Self {
        self.compose(series).unwrap_or_else(|_| {
            let mut t = Self::constant(Interval::ZERO);
            t.rem = Interval::ENTIRE;
            t
        })
    }

    /// `1 / T`.
    pub fn recip(self) -> Result<Self, IntervalError> {
        let b = self.bound();
        if b.contains(0.0) {
            return Err(IntervalError::DivisionByZero(b));
        }
        self.compose(|s| ITaylor::cst(1.0).div(s))
    }
}

impl<const K: usize> Add for Tm<K> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        let mut t = self;
        for m in 0..terms(K) {
            t.c[m] += o.c[m];
        }
        t.rem += o.rem;
        t
    }
}

impl<const K: usize> Sub for Tm<K> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        let mut t = self;
        for m in 0..terms(K) {
            t.c[m] -= o.c[m];
        }
        t.rem -= o.rem;
        t
    }
}

impl<const K: usize> Neg for Tm<K> {
    type Output = Self;
    fn neg(self) -> Self {
        self.scale_by(Interval::point(-1.0))
    }
}

impl<const K: usize> Mul for Tm<K> {
    type Output = Self;
    /// `(P + R)(Q + S) ⊆ PQ|_{≤K} + H + B(P) S + B(Q) R + R S`, where the products of
    /// degree `> K` are bounded by magnitude, `|H| ≤ Σ_α |c_α| Σ_{|β| > K − |α|} |d_β|`
    /// (`|ζ^γ| ≤ 1` on the box): the inner sums are suffix sums over `Q`'s degree blocks, so the
    /// bound costs `O(terms)` instead of a product per pair.
    fn mul(self, o: Self) -> Self {
        let n = terms(K);
        let mut c = [Interval::ZERO; TM_TERMS];
        for a in 0..n {
            if self.c[a] == Interval::ZERO {
                continue;
            }
            let (i1, j1) = EXPONENTS[a];
            // the graded order: the monomials of degree ≤ K − |α| are the first terms(K − |α|)
            for b in 0..terms(K - i1 - j1) {
                if o.c[b] != Interval::ZERO {
                    let (i2, j2) = EXPONENTS[b];
                    c[index(i1 + i2, j1 + j2)] += self.c[a] * o.c[b];
                }
            }
        }
        // tail[d] ≥ Σ_{|β| ≥ d} |d_β| (upward: the upper end of an interval sum of points)
        let mut tail = [0.0f64; TM_MAX_DEGREE + 2];
        for d in (1..=K).rev() {
            let block = (terms(d - 1)..terms(d))
                .fold(Interval::ZERO, |acc, b| acc + Interval::point(o.c[b].mag()));
            tail[d] = (Interval::point(tail[d + 1]) + block).hi();
        }
        let mut high = Interval::ZERO;
        for a in terms(0)..n {
            let (i1, j1) = EXPONENTS[a];
            let t = tail[K + 1 - i1 - j1];
            if t != 0.0 && self.c[a] != Interval::ZERO {
                high += Interval::point(self.c[a].mag()) * Interval::point(t);
            }
        }
        let mut rem = Interval::new(-high.hi(), high.hi());
        if o.rem != Interval::ZERO {
            rem += self.poly_bound() * o.rem;
        }
        if self.rem != Interval::ZERO {
            rem += o.poly_bound() * self.rem;
            rem += self.rem * o.rem;
        }
        Tm { c, rem }
    }
}

impl<const K: usize> IScalar for Tm<K> {
    fn cst(x: f64) -> Self {
        Self::constant(Interval::point(x))
    }
    fn sin(self) -> Self {
        self.compose_or_entire(|s| Ok(s.sin()))
    }
    fn cos(self) -> Self {
        self.compose_or_entire(|s| Ok(s.cos()))
    }
}

impl<const K: usize> IReal for Tm<K> {
    fn div(self, o: Self) -> Result<Self, IntervalError> {
        Ok(self * o.recip()?)
    }
    fn tanh(self) -> Self {
        self.compose_or_entire(|s| Ok(s.tanh()))
    }
    fn atan(self) -> Self {
        self.compose_or_entire(|s| {
            let a = s.atan();
            if a.c.iter().all(|c| c.is_bounded()) {
                Ok(a)
            } else {
                Err(IntervalError::Domain {
                    op: "atan series",
                    arg: s.c[0],
                })
            }
        })
    }
    fn sqrt(self) -> Result<Self, IntervalError> {
        let b = self.bound();
        if b.lo() <= 0.0 {
            return Err(IntervalError::Domain { op: "sqrt", arg: b });
        }
        self.compose(|s| s.sqrt())
    }
    fn value(self) -> Interval {
        self.bound()
    }
    fn from_interval(x: Interval) -> Self {
        Self::constant(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interval::tape::record;
    use proptest::prelude::*;

    /// A function with every operation of the rigid-body field.
    fn f<T: IReal>(x: T, y: T) -> Result<T, IntervalError> {
        let a = (x * y + T::cst(0.3)).tanh() * (x - y).atan();
        let b = a.div(T::cst(2.0) + x.sin())?;
        Ok(b + (T::cst(1.5) + y.cos() * x).sqrt()?)
    }

    fn box_vars<const K: usize>(c: [f64; 2], r: f64) -> [Tm<K>; 2] {
        [
            Tm::var(Interval::centered(c[0], r), 0),
            Tm::var(Interval::centered(c[1], r), 1),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// At every sampled point of a random box, the model's enclosure meets the interval
        /// evaluation at that point (both contain the exact value), and is narrow.
        #[test]
        fn a_model_encloses_the_function_at_every_sampled_point(
            c0 in -0.8f64..0.8, c1 in -0.8f64..0.8, lr in -4.0f64..-1.0,
            zs in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 12),
        ) {
            let r = 10f64.powf(lr);
            let [x, y] = box_vars::<5>([c0, c1], r);
            let t = f(x, y).unwrap();
            for &(a, b) in &zs {
                let zeta = [a, b];
                let e = t.eval(zeta);
                let p = f(x.eval(zeta), y.eval(zeta)).unwrap();
                prop_assert!(e.intersect(p).is_some(), "ζ = {zeta:?}: model {e:?}, point {p:?}");
                prop_assert!(e.subset(t.bound()));
                // the remainder of a degree-5 model is O(r⁶) (measured 2–50 r⁶ over the
                // centres, at r = 0.01 and 0.1), above the rounding floor
                prop_assert!(e.width() < 1e-13 + 100.0 * r.powi(6), "width {} at r = {r}", e.width());
            }
        }
    }

    /// The remainder falls like `r^{K+1}`; the range is tight where naive intervals are not.
    #[test]
    fn the_remainder_is_of_order_k_plus_one_and_the_range_is_tight() {
        let mut prev = None;
        for r in [0.2, 0.1, 0.05, 0.025] {
            let [x, y] = box_vars::<4>([0.3, -0.4], r);
            let t = f(x, y).unwrap();
            let w = t.rem.width();
            if let Some(p) = prev {
                // 2⁵ = 32 for an exact fifth-order remainder
                assert!(p / w > 20.0, "r = {r}: remainder {w:e} after {p:e}");
            }
            prev = Some(w);
        }
        // tanh x − x + x³/3 = 2x⁵/15 − …: dependency makes the naive range O(r), the model's is
        // the true one to O(r⁵)
        let g = |x: Tm<6>| x.tanh() - x + x * x * x * Tm::cst(1.0 / 3.0);
        let xb = Interval::centered(0.5, 0.1);
        let naive = xb.tanh() - xb + xb * xb * xb * Interval::point(1.0 / 3.0);
        let t = g(Tm::var(xb, 0)).bound();
        let exact = |v: f64| v.tanh() - v + v * v * v / 3.0;
        let (lo, hi) = (exact(0.4), exact(0.6)); // increasing on [0.4, 0.6]
        assert!(t.lo() <= lo && t.hi() >= hi, "{t:?} misses [{lo}, {hi}]");
        assert!(
            t.width() < 1.3 * (hi - lo),
            "model range {t:?}, exact [{lo}, {hi}]"
        );
        assert!(
            naive.width() > 20.0 * t.width(),
            "naive {naive:?}, model {t:?}"
        );
    }

    /// Each intrinsic on its own, over a wide box: the degree-3 model holds the exact values
    /// at 21 points (so the Lagrange term is there: without it the model is a polynomial that
    /// misses the function by its Taylor error).
    #[test]
    fn every_intrinsic_holds_the_function_across_a_wide_box() {
        let xb = Interval::new(0.5, 1.1);
        let x = Tm::<3>::var(xb, 0);
        type Op = fn(Tm<3>) -> Tm<3>;
        type Ex = fn(Interval) -> Interval;
        let cases: [(&str, Op, Ex); 6] = [
            ("tanh", |t| t.tanh(), |v| v.tanh()),
            ("atan", |t| t.atan(), |v| v.atan()),
            ("sin", |t| t.sin(), |v| v.sin()),
            ("cos", |t| t.cos(), |v| v.cos()),
            ("sqrt", |t| t.sqrt().unwrap(), |v| v.sqrt().unwrap()),
            ("recip", |t| t.recip().unwrap(), |v| v.recip().unwrap()),
        ];
        for (name, op, exact) in cases {
            let t = op(x);
            for k in 0..=20 {
                let zeta = -1.0 + 0.1 * f64::from(k);
                let e = t.eval([zeta, 0.0]);
                let v = exact(x.eval([zeta, 0.0]));
                assert!(
                    e.intersect(v).is_some(),
                    "{name} at ζ = {zeta}: {e:?} vs {v:?}"
                );
            }
        }
    }

    /// Division by a model whose range holds 0 and `sqrt` of one that may be negative are
    /// refused, not enclosed by nonsense.
    #[test]
    fn domain_errors_are_reported() {
        let [x, _] = box_vars::<3>([0.0, 0.0], 0.1);
        assert!(matches!(x.recip(), Err(IntervalError::DivisionByZero(_))));
        assert!(matches!(x.sqrt(), Err(IntervalError::Domain { .. })));
        assert!((x + Tm::cst(1.0)).sqrt().is_ok());
    }

    /// Through the Taylor tape: the solution's time coefficients as models in the initial
    /// offset contain the coefficients computed from each sampled initial point.
    #[test]
    fn the_tape_runs_on_models() {
        // a pendulum with a tanh-saturated damping and a constant input
        type Rec = crate::interval::tape::Rec;
        let field = |x: &[Rec]| -> Result<Vec<Rec>, IntervalError> {
            let g = x[0].sin() * Rec::cst(9.81);
            let d = (x[1] * x[2]).tanh();
            Ok(vec![x[1], Rec::cst(0.0) - g - d, Rec::cst(0.0)])
        };
        let tape = record(3, &[false, false, true], field).unwrap();
        let [q, v] = box_vars::<5>([0.4, -0.3], 0.05);
        let k = Tm::<5>::cst(0.7);
        let coef = tape.solution_coefficients_of(&[q, v, k], 8).unwrap();
        for zeta in [[0.0, 0.0], [1.0, -1.0], [-0.3, 0.8], [0.9, 0.9]] {
            let p = [q.eval(zeta), v.eval(zeta), Interval::point(0.7)];
            let pc = tape.solution_coefficients(&p, 8).unwrap();
            for o in 0..=8 {
                for j in 0..2 {
                    let e = coef[o][j].eval(zeta);
                    assert!(
                        e.intersect(pc[o][j]).is_some(),
                        "order {o}, x{j}, ζ = {zeta:?}: {e:?} vs {:?}",
                        pc[o][j]
                    );
                    // pointwise far narrower than the model's range over the box
                    let range = coef[o][j].bound().width();
                    assert!(
                        e.width() < 1e-2 * range,
                        "order {o}, x{j}: {e:?} over {range:e}"
                    );
                }
            }
        }
    }
}
