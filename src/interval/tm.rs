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
use super::{Interval, IntervalError, add_bounds};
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
    ///
    /// `c·range` is `c` for the constant, `hull(c, 0)` for even monomials and `±|c|`
    /// otherwise; the lower and upper ends are summed in floats and widened by
    /// `2(n + 2)u Σ|ends|` (recursive summation of `n` terms) and rounded outward.
    pub fn poly_bound(&self) -> Interval {
        let (mut lo, mut hi, mut mag, mut n) = (0.0f64, 0.0f64, 0.0f64, 0u32);
        for m in 0..terms(K) {
            let c = self.c[m];
            if c == Interval::ZERO {
                continue;
            }
            let (i, j) = EXPONENTS[m];
            let (l, h) = if m == 0 {
                (c.lo, c.hi)
            } else if i.is_multiple_of(2) && j.is_multiple_of(2) {
                (c.lo.min(0.0), c.hi.max(0.0))
            } else {
                (-c.mag(), c.mag())
            };
            lo += l;
            hi += h;
            mag += l.abs().max(h.abs());
            n += 1;
        }
        if n <= 1 {
            return if n == 0 {
                Interval::ZERO
            } else {
                Interval { lo, hi }
            };
        }
        let e = mag * (2.0 * (f64::from(n) + 2.0) * U) + UNDERFLOW_SLACK;
        let (l, h) = ((lo - e).next_down(), (hi + e).next_up());
        if l.is_finite() && h.is_finite() {
            Interval { lo: l, hi: h }
        } else {
            let mut b = Interval::ZERO;
            for m in 0..terms(K) {
                if self.c[m] != Interval::ZERO {
                    let (i, j) = EXPONENTS[m];
                    b += self.c[m] * monomial_range(i, j);
                }
            }
            b
        }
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
        let mut t = if self.is_bounded() && o.is_bounded() {
            let mut acc = BallSum::default();
            acc.add_product(&self, &o);
            acc.finish::<K>()
        } else {
            None
        }
        .map(|c| Tm {
            c,
            rem: Interval::ZERO,
        })
        .unwrap_or_else(|| self.poly_product_intervals(&o));
        t.rem = self.product_remainder(&o);
        t
    }
}

/// Sums of products of polynomial parts in ball arithmetic (see [`BallSum::finish`]).
struct BallSum {
    s: [f64; TM_TERMS],
    abs: [f64; TM_TERMS],
    rad: [f64; TM_TERMS],
    count: [u32; TM_TERMS],
}

impl Default for BallSum {
    fn default() -> Self {
        BallSum {
            s: [0.0; TM_TERMS],
            abs: [0.0; TM_TERMS],
            rad: [0.0; TM_TERMS],
            count: [0; TM_TERMS],
        }
    }
}

impl BallSum {
    /// Accumulate the products of degree `≤ K` of `x`'s and `y`'s coefficients (bounded
    /// operands; exact zeros contribute nothing and are not counted).
    fn add_product<const K: usize>(&mut self, x: &Tm<K>, y: &Tm<K>) {
        let n = terms(K);
        let (mut mb, mut rb) = ([0.0f64; TM_TERMS], [0.0f64; TM_TERMS]);
        for m in 0..n {
            (mb[m], rb[m]) = ball(y.c[m]);
        }
        for a in 0..n {
            if x.c[a] == Interval::ZERO {
                continue;
            }
            let (i1, j1) = EXPONENTS[a];
            let (m1, r1) = ball(x.c[a]);
            let a1 = m1.abs();
            // the graded order: the monomials of degree ≤ K − |α| are the first terms(K − |α|)
            for b in 0..terms(K - i1 - j1) {
                if y.c[b] == Interval::ZERO {
                    continue;
                }
                let (i2, j2) = EXPONENTS[b];
                let k = index(i1 + i2, j1 + j2);
                let p = m1 * mb[b];
                let sk = self.s[k] + p;
                self.s[k] = sk;
                // running error bound: each rounding is ≤ u of its computed result
                self.abs[k] += p.abs() + sk.abs();
                self.rad[k] += r1 * (mb[b].abs() + rb[b]) + a1 * rb[b];
                self.count[k] += 1;
            }
        }
    }

    /// The coefficients (proofs/validated-numerics.md §12): for output `γ` with `n`
    /// contributing products, `ŝ = fl Σ m_α m_β` with partial sums `ŝ_i`,
    /// `Ê = fl Σ (|fl(m_α m_β)| + |ŝ_i|)` (a running error bound),
    /// `T̂ = fl Σ (ρ_α (|m_β| + ρ_β) + |m_α| ρ_β)`, and the coefficient is
    /// `ŝ ± (T̂ (1 + c) + u (1 + c + 8u) Ê + 2⁻¹⁰⁰⁰)` with `c = 2(n + 4)u`, rounded outward.
    /// `None` when a float overflows (the caller then takes interval products).
    fn finish<const K: usize>(&self) -> Option<[Interval; TM_TERMS]> {
        let mut c = [Interval::ZERO; TM_TERMS];
        for k in 0..terms(K) {
            if self.count[k] == 0 {
                continue;
            }
            let cf = 2.0 * (f64::from(self.count[k]) + 4.0) * U;
            let (rad, abs, s) = (self.rad[k], self.abs[k], self.s[k]);
            let r = (rad + abs * (U * (1.0 + cf + 8.0 * U)) + rad * cf + UNDERFLOW_SLACK).next_up();
            let (lo, hi) = (add_bounds(s, -r).0, add_bounds(s, r).1);
            if !(lo.is_finite() && hi.is_finite() && r.is_finite()) {
                return None;
            }
            c[k] = Interval { lo, hi };
        }
        Some(c)
    }
}

/// `[lo, hi] ⊆ [m − ρ, m + ρ]` for a bounded interval (`ρ = 0` for a point).
#[inline]
fn ball(x: Interval) -> (f64, f64) {
    if x.lo == x.hi {
        return (x.lo, 0.0);
    }
    let m = 0.5 * x.lo + 0.5 * x.hi;
    // next_up(fl(d)) ≥ d for the exact difference d (round to nearest)
    (m, (x.hi - m).max(m - x.lo).next_up())
}

/// Unit roundoff of `f64` (round to nearest).
const U: f64 = f64::EPSILON / 2.0;
/// Absolute slack for underflow: `2⁻¹⁰⁰⁰`, above `(3n + 3) η` for any count `n` here
/// (`η = 2⁻¹⁰⁷⁴`, the smallest subnormal).
const UNDERFLOW_SLACK: f64 = 9.332_636_185_032_189e-302;

impl<const K: usize> Tm<K> {
    /// `self · o` with the coefficients in plain interval arithmetic: the reference the ball
    /// product of `*` is tested and benchmarked against (`--bench interval`).
    pub fn mul_intervals(self, o: Self) -> Self {
        let mut t = self.poly_product_intervals(&o);
        t.rem = self.product_remainder(&o);
        t
    }

    /// Every coefficient bounded (the ball products apply).
    fn is_bounded(&self) -> bool {
        self.c[..terms(K)].iter().all(|c| c.is_bounded())
    }

    /// The remainder of `self · o`: `[−H, H] + B(P) S + B(Q) R + R S` (see `mul`).
    fn product_remainder(&self, o: &Self) -> Interval {
        let high = self.high_product_bound(o);
        let mut rem = Interval::new(-high, high);
        if o.rem != Interval::ZERO {
            rem += self.poly_bound() * o.rem;
        }
        if self.rem != Interval::ZERO {
            rem += o.poly_bound() * self.rem;
            rem += self.rem * o.rem;
        }
        rem
    }

    /// The same coefficients in interval arithmetic (any operands).
    fn poly_product_intervals(&self, o: &Self) -> Self {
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
        Tm {
            c,
            rem: Interval::ZERO,
        }
    }

    /// `|H|`'s bound for the products of degree `> K` (see `mul`).
    fn high_product_bound(&self, o: &Self) -> f64 {
        let n = terms(K);
        // tail[d] = Σ_{|β| ≥ d} |d_β| in floats, then `high = Σ_α |c_α| tail[K + 1 − |α|]`:
        // at most 2·45 roundings along any path (each ≤ u relative) and underflow of the
        // products (≤ 2⁻¹⁰⁷⁵ each): `(1 + 256u)` and the slack cover both
        let mut tail = [0.0f64; TM_MAX_DEGREE + 2];
        for d in (1..=K).rev() {
            let block: f64 = (terms(d - 1)..terms(d)).map(|b| o.c[b].mag()).sum();
            tail[d] = tail[d + 1] + block;
        }
        let mut high = 0.0f64;
        for a in terms(0)..n {
            let (i1, j1) = EXPONENTS[a];
            let t = tail[K + 1 - i1 - j1];
            if t != 0.0 && self.c[a] != Interval::ZERO {
                high += self.c[a].mag() * t;
            }
        }
        if high == 0.0 {
            return 0.0;
        }
        let up = (high * (1.0 + 256.0 * U) + UNDERFLOW_SLACK).next_up();
        if up.is_finite() { up } else { f64::INFINITY }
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
    /// Fused: one ball sum over all the products (one rounding bound per coefficient instead
    /// of one per product and per addition), the remainders added as intervals.
    fn cauchy(a: &[Self], b: &[Self]) -> Self {
        let k = a.len();
        if a.iter().chain(b).all(|t| t.is_bounded()) {
            let mut acc = BallSum::default();
            for j in 0..k {
                acc.add_product(&a[j], &b[k - 1 - j]);
            }
            if let Some(c) = acc.finish::<K>() {
                let rem = (0..k).fold(Interval::ZERO, |r, j| {
                    r + a[j].product_remainder(&b[k - 1 - j])
                });
                return Tm { c, rem };
            }
        }
        (0..k).fold(Self::cst(0.0), |acc, j| acc + a[j] * b[k - 1 - j])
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

    /// A random coefficient: a point or an interval, of a magnitude from 1e-160 (products
    /// underflow) to 1e200 (products overflow: the interval product takes over), of either
    /// sign or straddling 0.
    fn coefficient() -> impl Strategy<Value = Interval> {
        (
            -1.0f64..1.0,
            prop_oneof![Just(-160i32), Just(0), Just(3), Just(200), -20i32..20],
            prop_oneof![Just(0.0f64), 1e-17f64..1e-14, 1e-3f64..2.0],
            0u8..8,
        )
            .prop_map(|(m, e, w, zero)| {
                if zero == 0 {
                    return Interval::ZERO;
                }
                let scale = 10f64.powi(e);
                let (a, b) = (m * scale, (m + w) * scale);
                Interval::new(a.min(b), a.max(b))
            })
    }

    /// Deep underflow: every product of two such points is a few subnormal units, so the
    /// rounding of each is up to half a unit of 2⁻¹⁰⁷⁴ and only the absolute slack holds them.
    #[test]
    fn the_ball_product_holds_sums_of_subnormal_products() {
        use num_rational::BigRational;
        let q = |x: f64| BigRational::from_float(x).expect("finite");
        for seed in 0..200u64 {
            let v = |m: u64| {
                let h = (seed * 0x9E37_79B9_7F4A_7C15 + m * 0xBF58_476D_1CE4_E5B9) >> 11;
                Interval::point((1.0 + (h % 1000) as f64 / 997.0) * 1.7e-162)
            };
            let (ta, tb) = (
                model((0..21).map(v).collect()),
                model((21..42).map(v).collect()),
            );
            let prod = ta * tb;
            for k in 0..21 {
                let mut exact = BigRational::from_integer(0.into());
                for i in 0..21 {
                    let (i1, j1) = exponents(i);
                    for j in 0..terms(5 - i1 - j1) {
                        let (i2, j2) = exponents(j);
                        if index(i1 + i2, j1 + j2) == k {
                            exact += q(ta.c[i].lo()) * q(tb.c[j].lo());
                        }
                    }
                }
                let c = prod.c[k];
                assert!(
                    q(c.lo()) <= exact && exact <= q(c.hi()),
                    "seed {seed}, coefficient {k}: {c:?}"
                );
            }
        }
    }

    /// A point or a coefficient a few ulps wide, of magnitude 1e-3 to 1e3 (so that a wrong
    /// pairing of the operands shows in the sum).
    fn narrow_coefficient() -> impl Strategy<Value = Interval> {
        (
            -1.0f64..1.0,
            -3i32..3,
            prop_oneof![Just(0.0f64), 1e-16f64..1e-14],
            0u8..8,
        )
            .prop_map(|(m, e, w, zero)| {
                if zero == 0 {
                    return Interval::ZERO;
                }
                let a = m * 10f64.powi(e);
                Interval::new(a, a + w * a.abs())
            })
    }

    fn model(c: Vec<Interval>) -> Tm<5> {
        let mut t = Tm::<5>::constant(Interval::ZERO);
        t.c[..terms(5)].copy_from_slice(&c);
        t
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        /// The ball product of the polynomial parts holds the exact (rational) convolution of
        /// any choice of reals in the coefficients (endpoints and midpoints: the extremes of a
        /// multilinear form are at vertices), and is at most twice as wide as the interval
        /// product plus a rounding floor of `≈ 2(n + 4)u Σ|a||b|`.
        #[test]
        fn the_ball_product_holds_the_exact_convolution(
            a in proptest::collection::vec(coefficient(), 21),
            b in proptest::collection::vec(coefficient(), 21),
            picks in proptest::collection::vec(0u8..3, 42),
        ) {
            use num_rational::BigRational;
            let (ta, tb) = (model(a), model(b));
            let prod = ta * tb;
            let by_intervals = ta.poly_product_intervals(&tb);
            let pick = |x: Interval, k: u8| match k {
                0 => x.lo(),
                1 => x.hi(),
                _ => x.mid(),
            };
            let q = |x: f64| BigRational::from_float(x).expect("finite");
            let xa: Vec<BigRational> = (0..21).map(|m| q(pick(ta.c[m], picks[m]))).collect();
            let xb: Vec<BigRational> = (0..21).map(|m| q(pick(tb.c[m], picks[21 + m]))).collect();
            let mut exact = vec![BigRational::from_integer(0.into()); 21];
            let mut mag = [0.0f64; 21];
            for i in 0..21 {
                let (i1, j1) = exponents(i);
                for j in 0..terms(5 - i1 - j1) {
                    let (i2, j2) = exponents(j);
                    let k = index(i1 + i2, j1 + j2);
                    exact[k] += &xa[i] * &xb[j];
                    mag[k] += ta.c[i].mag() * tb.c[j].mag();
                }
            }
            // the polynomial's range: the exact sums of the ends of `c·range(ζ^α)`
            let (mut lo, mut hi) = (q(0.0), q(0.0));
            let mut bounded = true;
            for m in 0..21 {
                let c = ta.c[m];
                let (i, j) = exponents(m);
                let r = monomial_range(i, j);
                bounded &= c.is_bounded();
                if c.is_bounded() {
                    let ends = [c.lo() * r.lo(), c.lo() * r.hi(), c.hi() * r.lo(), c.hi() * r.hi()];
                    lo += q(ends.iter().copied().fold(f64::INFINITY, f64::min));
                    hi += q(ends.iter().copied().fold(f64::NEG_INFINITY, f64::max));
                }
            }
            let pb = ta.poly_bound();
            if bounded && pb.is_bounded() {
                prop_assert!(q(pb.lo()) <= lo && hi <= q(pb.hi()), "poly_bound {pb:?}");
            }
            for k in 0..21 {
                let c = prod.c[k];
                if c.is_bounded() {
                    prop_assert!(q(c.lo()) <= exact[k] && exact[k] <= q(c.hi()),
                        "coefficient {k}: {c:?} misses the exact convolution");
                    let floor = 400.0 * U * mag[k] + 1e-300;
                    prop_assert!(c.width() <= 2.0 * by_intervals.c[k].width() + floor,
                        "coefficient {k}: ball {c:?}, intervals {:?}", by_intervals.c[k]);
                } else {
                    // only when a float of the product overflows
                    prop_assert!(mag[k] > 1e300 || !by_intervals.c[k].is_bounded(), "{k}: {c:?}");
                }
                // structural zeros stay exact zeros
                if by_intervals.c[k] == Interval::ZERO {
                    prop_assert_eq!(c, Interval::ZERO);
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(100))]
        /// The fused Cauchy sum `Σ_j a_j b_{k−j}` of models with remainders holds, at a random
        /// point, the exact sum of products of functions the operands enclose (coefficients
        /// and remainders at chosen ends, in rationals), and is no wider than the sum of the
        /// separate products plus a rounding floor.
        #[test]
        fn the_fused_cauchy_sum_holds_the_exact_sum_of_products(
            len in 1usize..5,
            coefs in proptest::collection::vec(narrow_coefficient(), 2 * 4 * 21),
            rems in proptest::collection::vec((-1e-9f64..1e-9, 0.0f64..1e-9), 8),
            picks in proptest::collection::vec(0u8..3, 2 * 4 * 22),
            zeta in (-1.0f64..1.0, -1.0f64..1.0),
        ) {
            use num_rational::BigRational;
            let q = |x: f64| BigRational::from_float(x).expect("finite");
            let models: Vec<Tm<5>> = (0..2 * len)
                .map(|t| {
                    // degree ≤ 2 (products of degree ≤ 4 stay in the coefficients: the
                    // enclosure is then tight enough to show a wrong pairing)
                    let mut m = model(coefs[t * 21..(t + 1) * 21].to_vec());
                    for c in terms(2)..21 {
                        m.c[c] = Interval::ZERO;
                    }
                    m.rem = Interval::new(rems[t].0, rems[t].0 + rems[t].1);
                    m
                })
                .collect();
            let (a, b) = models.split_at(len);
            let fused = Tm::cauchy(a, b);
            let separate = (0..len).fold(Tm::cst(0.0), |acc, j| acc + a[j] * b[len - 1 - j]);
            let pick = |x: Interval, k: u8| match k {
                0 => x.lo(),
                1 => x.hi(),
                _ => x.mid(),
            };
            let z = [q(zeta.0), q(zeta.1)];
            let value = |t: usize| -> Option<BigRational> {
                let m = &models[t];
                let mut v = q(pick(m.rem, picks[t * 22 + 21]));
                for c in 0..21 {
                    if !m.c[c].is_bounded() {
                        return None;
                    }
                    let (i, j) = exponents(c);
                    let mono = num_traits::pow(z[0].clone(), i) * num_traits::pow(z[1].clone(), j);
                    v += q(pick(m.c[c], picks[t * 22 + c])) * mono;
                }
                Some(v)
            };
            let vals: Option<Vec<BigRational>> = (0..2 * len).map(value).collect();
            let e = fused.eval([zeta.0, zeta.1]);
            if let (Some(vals), true) = (vals, e.is_bounded()) {
                let exact = (0..len).fold(q(0.0), |acc, j| acc + &vals[j] * &vals[len + len - 1 - j]);
                prop_assert!(q(e.lo()) <= exact && exact <= q(e.hi()), "fused {e:?} at {zeta:?}");
                let sep = separate.eval([zeta.0, zeta.1]);
                let mag: f64 = (0..len).map(|j| a[j].bound().mag() * b[len - 1 - j].bound().mag()).sum();
                prop_assert!(e.width() <= sep.width() * (1.0 + 1e-9) + 1e-12 * mag + 1e-300,
                    "fused {e:?}, separate {sep:?}");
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
