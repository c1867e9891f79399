//! Outward-rounded interval arithmetic on `f64` (validated numerics, issue 15).
//!
//! An [`Interval`] `[lo, hi]` stands for the set of reals `{x : lo ≤ x ≤ hi}`. Every
//! operation returns an interval that contains the exact real result of the operation
//! applied to every point of its inputs (*the enclosure property*). Rounding is outward
//! without touching the FPU rounding mode and without `unsafe`:
//!
//! * `+ − × ÷ sqrt` use the round-to-nearest result and an **error-free transformation**
//!   (TwoSum for `+`, an exact `fma` residual for `× ÷ sqrt`) to learn on which side of
//!   the rounded value the exact result lies, and step one float outward
//!   (`f64::next_up` / `next_down`) only when the result was inexact. So exactly
//!   representable results stay points (`[1,1] + [2,2] = [3,3]`). Near the underflow range
//!   (|values| < 1e-280) the residual may not be exact, and the operations instead widen
//!   by one float unconditionally.
//! * `exp ln sin cos` call the platform libm. **Assumption (not proved here):** the libm
//!   `exp`, `ln`, `sin`, `cos` are accurate to within 1 ulp of the exact result on this
//!   platform (glibc's are documented to be, and `sin`/`cos` do exact argument
//!   reduction). Under that assumption, stepping **2 floats outward** from the libm value
//!   encloses the exact value (2, not 1, so that a result next to a power of two, where
//!   the ulp changes, is still covered). Results that are exact by mathematics
//!   (`exp 0 = 1`, `ln 1 = 0`, `sin 0 = 0`, `cos 0 = 1`) are returned as points, and the
//!   ranges are clamped to the true range (`exp > 0`, `|sin| ≤ 1`).
//! * `sin`/`cos` include the extrema ±1 whenever a critical point `(k + ½)π` / `kπ` may
//!   lie in the interval; `π` is enclosed by `[PI, next_up(PI)]` (`f64::consts::PI` is
//!   below π), so the test is conservative.
//!
//! Division by an interval containing 0 is explicit: [`Interval::checked_div`] returns
//! [`IntervalError::DivisionByZero`]; the `/` operator returns the whole line
//! [`Interval::ENTIRE`] in that case (so use `checked_div` where that matters).
//! Endpoints may be infinite (`ENTIRE`, overflow); `0 × ∞` is taken as 0 in endpoint
//! products (the limit convention of interval arithmetic). `lo = +∞` or `hi = −∞`
//! (empty sets) are never constructed.
//!
//! See `proofs/validated-numerics.md` for what is proved and what is assumed.

pub mod biped;
pub mod cover;
pub mod flow;
pub mod linalg;
pub mod rbd;
pub mod tape;
pub mod taylor;
pub mod tm;
pub mod tm_flow;

use std::fmt;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

pub use flow::{
    Closures, ClosuresD2, EventClosures, EventFunction, FlowError, FlowOptions, IntervalField,
    IntervalMap, LohnerSet, StrideEnclosure, integrate, mean_value_residual, stride, stride_set,
};
pub use linalg::{IMatrix, IVec};

/// A closed interval `[lo, hi]` of reals with `lo ≤ hi`, `lo < +∞`, `hi > −∞`; endpoints are
/// never NaN (constructors refuse it, and no operation produces it).
#[derive(Clone, Copy, PartialEq)]
pub struct Interval {
    lo: f64,
    hi: f64,
}

/// Errors of interval operations.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IntervalError {
    /// Division by an interval that contains 0.
    #[error("division by an interval containing zero: {0}")]
    DivisionByZero(Interval),
    /// A function evaluated (partly) outside its domain.
    #[error("{op} is undefined on part of {arg}")]
    Domain { op: &'static str, arg: Interval },
    /// An interval matrix may contain a singular matrix (or is too ill-conditioned for
    /// the verification to succeed).
    #[error("interval matrix may be singular: {0}")]
    Singular(String),
    /// Dimensions do not match.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
}

/// Magnitude below which the error-free transformations are not trusted.
const TINY: f64 = 1e-280;

#[inline]
fn overflow_bounds(s: f64) -> (f64, f64) {
    if s > 0.0 {
        (f64::MAX, f64::INFINITY)
    } else {
        (f64::NEG_INFINITY, -f64::MAX)
    }
}

#[inline]
fn bounds_from_residual(v: f64, residual_sign: f64) -> (f64, f64) {
    if residual_sign > 0.0 {
        (v, v.next_up())
    } else if residual_sign < 0.0 {
        (v.next_down(), v)
    } else {
        (v, v)
    }
}

/// Lower and upper bound of the exact `a + b` (endpoints, not both opposite infinities).
pub(crate) fn add_bounds(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    if s.is_nan() {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    if s.is_infinite() {
        if a.is_infinite() || b.is_infinite() {
            return (s, s);
        }
        return overflow_bounds(s);
    }
    // TwoSum (Knuth): err = (a + b) − s exactly.
    let bb = s - a;
    let err = (a - (s - bb)) + (b - bb);
    bounds_from_residual(s, err)
}

/// Lower and upper bound of the exact `a · b`, with `0 · ∞ = 0`.
pub(crate) fn mul_bounds(a: f64, b: f64) -> (f64, f64) {
    if a == 0.0 || b == 0.0 {
        return (0.0, 0.0);
    }
    let p = a * b;
    if a.is_infinite() || b.is_infinite() {
        return (p, p);
    }
    if p.is_infinite() {
        return overflow_bounds(p);
    }
    if p.abs() < TINY {
        return (p.next_down(), p.next_up());
    }
    // e = a·b − p exactly (fma rounds once; the residual is representable).
    let e = a.mul_add(b, -p);
    bounds_from_residual(p, e)
}

/// Lower and upper bound of the exact `a / b` for `b ≠ 0`.
pub(crate) fn div_bounds(a: f64, b: f64) -> (f64, f64) {
    debug_assert!(b != 0.0);
    if a == 0.0 {
        return (0.0, 0.0);
    }
    if a.is_infinite() && b.is_infinite() {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    let q = a / b;
    if a.is_infinite() || b.is_infinite() {
        return (q, q); // ±∞ / finite = ±∞, finite / ±∞ → 0 (limit)
    }
    if q.is_infinite() {
        return overflow_bounds(q);
    }
    if q.abs() < TINY || a.abs() < TINY || b.abs() < TINY {
        return (q.next_down(), q.next_up());
    }
    // r = a − q·b exactly; a/b = q + r/b.
    let r = (-q).mul_add(b, a);
    bounds_from_residual(q, if b > 0.0 { r } else { -r })
}

/// Lower and upper bound of the exact `√x` for `x ≥ 0`.
pub(crate) fn sqrt_bounds(x: f64) -> (f64, f64) {
    debug_assert!(x >= 0.0);
    if x == 0.0 || x.is_infinite() {
        return (x.sqrt(), x.sqrt());
    }
    let s = x.sqrt();
    if x < TINY {
        return (s.next_down().max(0.0), s.next_up());
    }
    // r = x − s² exactly; √x > s iff r > 0.
    let r = (-s).mul_add(s, x);
    bounds_from_residual(s, r)
}

/// Two floats below a libm value (see the module doc for the 1-ulp assumption).
#[inline]
fn libm_dn(y: f64) -> f64 {
    y.next_down().next_down()
}

/// Two floats above a libm value.
#[inline]
fn libm_up(y: f64) -> f64 {
    y.next_up().next_up()
}

impl Interval {
    /// The whole real line `[−∞, +∞]`.
    pub const ENTIRE: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };
    /// `[0, 0]`.
    pub const ZERO: Interval = Interval { lo: 0.0, hi: 0.0 };
    /// `[1, 1]`.
    pub const ONE: Interval = Interval { lo: 1.0, hi: 1.0 };
    /// An enclosure of π: `[PI, next_up(PI)]`.
    pub const PI: Interval = Interval {
        lo: std::f64::consts::PI,
        hi: 3.141_592_653_589_793_6,
    };

    /// `[lo, hi]`; panics unless `lo ≤ hi`, neither is NaN, `lo < +∞` and `hi > −∞`.
    pub fn new(lo: f64, hi: f64) -> Interval {
        Self::try_new(lo, hi).unwrap_or_else(|| panic!("invalid interval [{lo}, {hi}]"))
    }

    /// `[lo, hi]` if it is a valid non-empty interval.
    pub fn try_new(lo: f64, hi: f64) -> Option<Interval> {
        (lo <= hi && lo < f64::INFINITY && hi > f64::NEG_INFINITY).then_some(Interval { lo, hi })
    }

    /// The point interval `[x, x]`; panics if `x` is not finite.
    pub fn point(x: f64) -> Interval {
        assert!(x.is_finite(), "point interval of non-finite {x}");
        Interval { lo: x, hi: x }
    }

    /// `[c − r, c + r]`, rounded outward (`r ≥ 0`).
    pub fn centered(c: f64, r: f64) -> Interval {
        assert!(r >= 0.0);
        Interval::point(c) + Interval::new(-r, r)
    }

    /// The smallest interval containing both `a` and `b` (in either order).
    pub fn hull_of(a: f64, b: f64) -> Interval {
        Interval::new(a.min(b), a.max(b))
    }

    pub fn lo(self) -> f64 {
        self.lo
    }
    pub fn hi(self) -> f64 {
        self.hi
    }

    /// `hi − lo` rounded up (an upper bound of the exact width).
    pub fn width(self) -> f64 {
        add_bounds(self.hi, -self.lo).1
    }

    /// Upper bound of the radius `(hi − lo)/2`.
    pub fn rad(self) -> f64 {
        self.width() * 0.5
    }

    /// A float inside the interval, near its centre (`0` for `ENTIRE`, a finite endpoint
    /// ± `f64::MAX` for half-unbounded intervals).
    pub fn mid(self) -> f64 {
        match (self.lo.is_finite(), self.hi.is_finite()) {
            (true, true) => {
                let m = 0.5 * self.lo + 0.5 * self.hi;
                m.clamp(self.lo, self.hi)
            }
            (false, false) => 0.0,
            (true, false) => self.lo.max(f64::MAX.min(self.lo.abs() * 2.0 + 1.0)),
            (false, true) => self.hi.min(-f64::MAX.min(self.hi.abs() * 2.0 + 1.0)),
        }
    }

    /// `max |x|` over the interval (the magnitude).
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }

    /// `min |x|` over the interval (the mignitude).
    pub fn mig(self) -> f64 {
        if self.contains(0.0) {
            0.0
        } else {
            self.lo.abs().min(self.hi.abs())
        }
    }

    pub fn is_point(self) -> bool {
        self.lo == self.hi
    }

    pub fn is_bounded(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// `x ∈ self`.
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// `self ⊆ other`.
    pub fn subset(self, other: Interval) -> bool {
        other.lo <= self.lo && self.hi <= other.hi
    }

    /// `self` lies in the interior of `other` (strict at finite endpoints).
    pub fn interior_subset(self, other: Interval) -> bool {
        (other.lo < self.lo || other.lo == f64::NEG_INFINITY)
            && (self.hi < other.hi || other.hi == f64::INFINITY)
    }

    /// The smallest interval containing `self ∪ other`.
    pub fn hull(self, other: Interval) -> Interval {
        Interval {
            lo: self.lo.min(other.lo),
            hi: self.hi.max(other.hi),
        }
    }

    /// `self ∩ other`, or `None` when they are disjoint.
    pub fn intersect(self, other: Interval) -> Option<Interval> {
        Interval::try_new(self.lo.max(other.lo), self.hi.min(other.hi))
    }

    /// `[lo − d, hi + d]` rounded outward (`d ≥ 0`).
    pub fn inflate(self, d: f64) -> Interval {
        assert!(d >= 0.0);
        self + Interval::new(-d, d)
    }

    /// `|x|` over the interval.
    pub fn abs(self) -> Interval {
        Interval {
            lo: self.mig(),
            hi: self.mag(),
        }
    }

    /// `1 / self`; an error if `0 ∈ self`.
    pub fn recip(self) -> Result<Interval, IntervalError> {
        Interval::ONE.checked_div(self)
    }

    /// `self / d`; [`IntervalError::DivisionByZero`] if `0 ∈ d`.
    pub fn checked_div(self, d: Interval) -> Result<Interval, IntervalError> {
        if d.contains(0.0) {
            return Err(IntervalError::DivisionByZero(d));
        }
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for a in [self.lo, self.hi] {
            for b in [d.lo, d.hi] {
                let (l, h) = div_bounds(a, b);
                lo = lo.min(l);
                hi = hi.max(h);
            }
        }
        Ok(Interval { lo, hi })
    }

    /// `x²` (tight: `[0, …]` when `0 ∈ self`).
    pub fn sqr(self) -> Interval {
        let lo = mul_bounds(self.mig(), self.mig()).0;
        let hi = mul_bounds(self.mag(), self.mag()).1;
        Interval { lo, hi }
    }

    /// `xⁿ` for an integer `n` (negative `n`: an error if `0 ∈ self`; `x⁰ = 1`).
    pub fn powi(self, n: i32) -> Result<Interval, IntervalError> {
        if n < 0 {
            return self.powi(-n)?.recip();
        }
        let n = n as u32;
        if n == 0 {
            return Ok(Interval::ONE);
        }
        // xⁿ is monotone on [0, ∞); odd n is monotone everywhere.
        let pow_pt = |x: f64| -> Interval {
            let p = pow_nonneg(Interval::point_or_inf(x.abs()), n);
            if x < 0.0 && n % 2 == 1 { -p } else { p }
        };
        Ok(if n % 2 == 1 {
            Interval {
                lo: pow_pt(self.lo).lo,
                hi: pow_pt(self.hi).hi,
            }
        } else {
            Interval {
                lo: pow_pt(self.mig()).lo,
                hi: pow_pt(self.mag()).hi,
            }
        })
    }

    fn point_or_inf(x: f64) -> Interval {
        if x == f64::INFINITY {
            Interval {
                lo: f64::MAX,
                hi: f64::INFINITY,
            }
        } else {
            Interval { lo: x, hi: x }
        }
    }

    /// `√x`; an error if `lo < 0`.
    pub fn sqrt(self) -> Result<Interval, IntervalError> {
        if self.lo < 0.0 {
            return Err(IntervalError::Domain {
                op: "sqrt",
                arg: self,
            });
        }
        Ok(Interval {
            lo: sqrt_bounds(self.lo).0,
            hi: sqrt_bounds(self.hi).1,
        })
    }

    /// `eˣ` (libm, widened by 2 ulps; see the module doc).
    pub fn exp(self) -> Interval {
        let lo = if self.lo == 0.0 {
            1.0
        } else {
            libm_dn(self.lo.exp()).max(0.0)
        };
        let hi = if self.hi == 0.0 {
            1.0
        } else {
            libm_up(self.hi.exp())
        };
        Interval { lo, hi }
    }

    /// `ln x`; an error if `lo ≤ 0`.
    pub fn ln(self) -> Result<Interval, IntervalError> {
        if self.lo <= 0.0 {
            return Err(IntervalError::Domain {
                op: "ln",
                arg: self,
            });
        }
        let lo = if self.lo == 1.0 {
            0.0
        } else {
            libm_dn(self.lo.ln())
        };
        let hi = if self.hi == 1.0 {
            0.0
        } else if self.hi.is_infinite() {
            f64::INFINITY
        } else {
            libm_up(self.hi.ln())
        };
        Ok(Interval { lo, hi })
    }

    /// `tanh x` (monotone; libm widened by 4 ulps — assumption A1′ of
    /// `proofs/validated-numerics.md`: libm's `tanh` and `atan` are within 2 ulps), clamped
    /// to `[−1, 1]`; `tanh 0 = 0` exactly.
    pub fn tanh(self) -> Interval {
        self.monotone(f64::tanh, 1.0)
    }

    /// `atan x` (monotone; libm widened by 4 ulps, see [`Interval::tanh`]), clamped to
    /// `[−π/2, π/2]` (outward); `atan 0 = 0` exactly.
    pub fn atan(self) -> Interval {
        self.monotone(f64::atan, Interval::PI.hi * 0.5)
    }

    /// An odd increasing function with `f(0) = 0` and `|f| ≤ bound`, from a libm value
    /// within 2 ulps (stepped 4 floats outward).
    fn monotone(self, f: fn(f64) -> f64, bound: f64) -> Interval {
        let end = |x: f64, up: bool| -> f64 {
            if x == 0.0 {
                return 0.0;
            }
            if x.is_infinite() {
                return if x > 0.0 { bound } else { -bound };
            }
            let y = f(x);
            if up {
                libm_up(libm_up(y))
            } else {
                libm_dn(libm_dn(y))
            }
        };
        Interval {
            lo: end(self.lo, false).max(-bound),
            hi: end(self.hi, true).min(bound),
        }
    }

    /// `sin x` over the interval.
    pub fn sin(self) -> Interval {
        self.trig(0.5, f64::sin, true)
    }

    /// `cos x` over the interval.
    pub fn cos(self) -> Interval {
        self.trig(0.0, f64::cos, false)
    }

    /// `sin` (`shift = ½`, critical points `(k + ½)π`) or `cos` (`shift = 0`, critical
    /// points `kπ`); at the critical point with index `k` the value is `(−1)ᵏ`.
    fn trig(self, shift: f64, f: fn(f64) -> f64, odd_at_zero: bool) -> Interval {
        const FULL: Interval = Interval { lo: -1.0, hi: 1.0 };
        if !self.is_bounded() {
            return FULL;
        }
        // Candidate k with lo ≤ (k + shift)π ≤ hi: k ∈ [lo/π − shift, hi/π − shift].
        let s = Interval::point(shift);
        let (Ok(a), Ok(b)) = (
            Interval::point(self.lo).checked_div(Interval::PI),
            Interval::point(self.hi).checked_div(Interval::PI),
        ) else {
            return FULL;
        };
        let kmin = (a - s).lo.ceil();
        let kmax = (b - s).hi.floor();
        if !(kmin.abs() < 4.0e15 && kmax.abs() < 4.0e15) || kmax - kmin >= 1.0 {
            return FULL;
        }
        let end = |x: f64| -> (f64, f64) {
            if x == 0.0 {
                let v = if odd_at_zero { 0.0 } else { 1.0 };
                (v, v)
            } else {
                let y = f(x);
                (libm_dn(y), libm_up(y))
            }
        };
        let (l1, h1) = end(self.lo);
        let (l2, h2) = end(self.hi);
        let mut lo = l1.min(l2);
        let mut hi = h1.max(h2);
        if kmin == kmax {
            if kmin.rem_euclid(2.0) == 0.0 {
                hi = 1.0;
            } else {
                lo = -1.0;
            }
        }
        Interval {
            lo: lo.max(-1.0),
            hi: hi.min(1.0),
        }
    }
}

/// `xⁿ` for `x ≥ 0` by repeated squaring in interval arithmetic (`n ≥ 1`).
fn pow_nonneg(x: Interval, mut n: u32) -> Interval {
    let mut base = x;
    let mut acc = Interval::ONE;
    while n > 0 {
        if n & 1 == 1 {
            acc *= base;
        }
        n >>= 1;
        if n > 0 {
            base *= base;
        }
    }
    acc
}

impl fmt::Debug for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{:e}, {:e}]", self.lo, self.hi)
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{:e}, {:e}]", self.lo, self.hi)
    }
}

impl From<f64> for Interval {
    fn from(x: f64) -> Interval {
        Interval::point(x)
    }
}

impl Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Add for Interval {
    type Output = Interval;
    fn add(self, o: Interval) -> Interval {
        Interval {
            lo: add_bounds(self.lo, o.lo).0,
            hi: add_bounds(self.hi, o.hi).1,
        }
    }
}

impl Sub for Interval {
    type Output = Interval;
    fn sub(self, o: Interval) -> Interval {
        self + (-o)
    }
}

impl Mul for Interval {
    type Output = Interval;
    /// By the signs of the operands (the classic nine cases): only the endpoint products
    /// that can be extreme are formed; both operands straddling 0 takes all four.
    fn mul(self, o: Interval) -> Interval {
        let (a, b) = (self, o);
        let lo = |x: f64, y: f64| mul_bounds(x, y).0;
        let hi = |x: f64, y: f64| mul_bounds(x, y).1;
        if a.lo == a.hi && b.lo == b.hi {
            let (l, h) = mul_bounds(a.lo, b.lo);
            return Interval { lo: l, hi: h };
        }
        let (l, h) = if a.lo >= 0.0 {
            if b.lo >= 0.0 {
                (lo(a.lo, b.lo), hi(a.hi, b.hi))
            } else if b.hi <= 0.0 {
                (lo(a.hi, b.lo), hi(a.lo, b.hi))
            } else {
                (lo(a.hi, b.lo), hi(a.hi, b.hi))
            }
        } else if a.hi <= 0.0 {
            if b.lo >= 0.0 {
                (lo(a.lo, b.hi), hi(a.hi, b.lo))
            } else if b.hi <= 0.0 {
                (lo(a.hi, b.hi), hi(a.lo, b.lo))
            } else {
                (lo(a.lo, b.hi), hi(a.lo, b.lo))
            }
        } else if b.lo >= 0.0 {
            (lo(a.lo, b.hi), hi(a.hi, b.hi))
        } else if b.hi <= 0.0 {
            (lo(a.hi, b.lo), hi(a.lo, b.lo))
        } else {
            (
                lo(a.lo, b.hi).min(lo(a.hi, b.lo)),
                hi(a.lo, b.lo).max(hi(a.hi, b.hi)),
            )
        };
        Interval { lo: l, hi: h }
    }
}

/// `a / b`, or [`Interval::ENTIRE`] when `0 ∈ b` (see [`Interval::checked_div`]).
impl Div for Interval {
    type Output = Interval;
    fn div(self, o: Interval) -> Interval {
        self.checked_div(o).unwrap_or(Interval::ENTIRE)
    }
}

macro_rules! scalar_ops {
    ($($tr:ident $m:ident),*) => {$(
        impl $tr<f64> for Interval {
            type Output = Interval;
            fn $m(self, o: f64) -> Interval {
                $tr::$m(self, Interval::point(o))
            }
        }
        impl $tr<Interval> for f64 {
            type Output = Interval;
            fn $m(self, o: Interval) -> Interval {
                $tr::$m(Interval::point(self), o)
            }
        }
    )*};
}
scalar_ops!(Add add, Sub sub, Mul mul, Div div);

impl AddAssign for Interval {
    fn add_assign(&mut self, o: Interval) {
        *self = *self + o;
    }
}
impl SubAssign for Interval {
    fn sub_assign(&mut self, o: Interval) {
        *self = *self - o;
    }
}
impl MulAssign for Interval {
    fn mul_assign(&mut self, o: Interval) {
        *self = *self * o;
    }
}

#[cfg(test)]
mod tests;
