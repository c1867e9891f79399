//! Interval rigid-body dynamics, first piece: the joint-space inertia matrix `D([q])` over a
//! box of configurations (composite-rigid-body algorithm in world coordinates, the same
//! maths as [`crate::rbd::mass_matrix`], Featherstone ch. 6), evaluated in outward-rounded
//! interval arithmetic — naively ([`mass_matrix`]) and in the centred (mean-value) form
//! ([`mass_matrix_centred`]) with the derivatives `∂D/∂qⱼ([q])` from interval forward-mode
//! duals ([`IDual`]).
//!
//! This is the "dedicated interval path" of `proofs/validated-numerics.md` §8, item 1, kept
//! self-contained (small fixed 3-vectors and 3×3 matrices over the [`IScalar`] trait) until
//! an `RbdScalar` trait replaces the `RealField` bounds of `src/rbd`. The model's float
//! constants (joint frames, masses, inertias) are taken as exact.

use super::linalg::IMatrix;
use super::{Interval, IntervalError};
use crate::rbd::Model;
use nalgebra::{Matrix3, Vector3};
use std::ops::{Add, Mul, Sub};

/// The operations the interval CRBA needs: a ring with float constants, `sin`, `cos`.
/// Every implementation must be an enclosure: the result contains the exact operation
/// applied to every point of the operands.
pub trait IScalar: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    fn cst(x: f64) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
}

impl IScalar for Interval {
    fn cst(x: f64) -> Self {
        Interval::point(x)
    }
    fn sin(self) -> Self {
        Interval::sin(self)
    }
    fn cos(self) -> Self {
        Interval::cos(self)
    }
}

/// A first-order forward-mode dual number over intervals: `v` encloses the value and `d[j]`
/// the partial derivative `∂/∂xⱼ`, both over a box (the chain rule in interval arithmetic
/// gives an enclosure of the gradient at every point of the box).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IDual<const N: usize> {
    pub v: Interval,
    pub d: [Interval; N],
}

impl<const N: usize> IDual<N> {
    /// The variable `xⱼ ∈ v` (seed `∂xⱼ/∂xⱼ = 1`).
    pub fn var(v: Interval, j: usize) -> Self {
        let mut d = [Interval::ZERO; N];
        d[j] = Interval::ONE;
        IDual { v, d }
    }
}

impl<const N: usize> Add for IDual<N> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        IDual {
            v: self.v + o.v,
            d: std::array::from_fn(|j| self.d[j] + o.d[j]),
        }
    }
}

impl<const N: usize> Sub for IDual<N> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        IDual {
            v: self.v - o.v,
            d: std::array::from_fn(|j| self.d[j] - o.d[j]),
        }
    }
}

impl<const N: usize> Mul for IDual<N> {
    type Output = Self;
    // The product rule (u v)' = u' v + u v' has a `+` by design.
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Self) -> Self {
        IDual {
            v: self.v * o.v,
            d: std::array::from_fn(|j| self.d[j] * o.v + self.v * o.d[j]),
        }
    }
}

impl<const N: usize> IScalar for IDual<N> {
    fn cst(x: f64) -> Self {
        IDual {
            v: Interval::point(x),
            d: [Interval::ZERO; N],
        }
    }
    fn sin(self) -> Self {
        let c = self.v.cos();
        IDual {
            v: self.v.sin(),
            d: std::array::from_fn(|j| self.d[j] * c),
        }
    }
    fn cos(self) -> Self {
        let s = -self.v.sin();
        IDual {
            v: self.v.cos(),
            d: std::array::from_fn(|j| self.d[j] * s),
        }
    }
}

/// [`IScalar`] plus what the closed-loop biped needs beyond the rigid-body algorithms:
/// checked division, `tanh` (the event controller's saturation), `atan` and `sqrt` (the
/// Euler angles of the relabelling), and the enclosure of the value.
pub trait IReal: IScalar + 'static {
    fn div(self, o: Self) -> Result<Self, IntervalError>;
    fn tanh(self) -> Self;
    fn atan(self) -> Self;
    fn sqrt(self) -> Result<Self, IntervalError>;
    fn value(self) -> Interval;
    /// The constant `x` (an interval, e.g. an enclosed model quantity).
    fn from_interval(x: Interval) -> Self;
    /// `x²` (the interval square is tighter than `x · x` where `x` holds 0).
    fn sqr(self) -> Self {
        self * self
    }
    /// The Cauchy sum `Σ_{j=0}^{k} a_j b_{k−j}` (`k + 1` the common length; `0` for empty
    /// slices): the tape's products of series. Types with a fused form override it.
    fn cauchy(a: &[Self], b: &[Self]) -> Self {
        debug_assert_eq!(a.len(), b.len());
        let k = a.len();
        (0..k).fold(Self::cst(0.0), |acc, j| acc + a[j] * b[k - 1 - j])
    }
}

impl IReal for Interval {
    fn div(self, o: Self) -> Result<Self, IntervalError> {
        self.checked_div(o)
    }
    fn tanh(self) -> Self {
        Interval::tanh(self)
    }
    fn atan(self) -> Self {
        Interval::atan(self)
    }
    fn sqrt(self) -> Result<Self, IntervalError> {
        Interval::sqrt(self)
    }
    fn value(self) -> Interval {
        self
    }
    fn from_interval(x: Interval) -> Self {
        x
    }
    fn sqr(self) -> Self {
        Interval::sqr(self)
    }
}

impl<const N: usize> IReal for IDual<N> {
    /// `(u/v)' = (u' − (u/v) v') / v`.
    fn div(self, o: Self) -> Result<Self, IntervalError> {
        let q = self.v.checked_div(o.v)?;
        let mut d = [Interval::ZERO; N];
        for (j, dj) in d.iter_mut().enumerate() {
            *dj = (self.d[j] - q * o.d[j]).checked_div(o.v)?;
        }
        Ok(IDual { v: q, d })
    }
    /// `tanh' = 1 − tanh²`.
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        let s = Interval::ONE - t.sqr();
        IDual {
            v: t,
            d: std::array::from_fn(|j| self.d[j] * s),
        }
    }
    /// `atan' = 1 / (1 + x²)`.
    fn atan(self) -> Self {
        let s = Interval::ONE / (Interval::ONE + self.v.sqr());
        IDual {
            v: self.v.atan(),
            d: std::array::from_fn(|j| self.d[j] * s),
        }
    }
    /// `√' = 1 / (2√x)`.
    fn sqrt(self) -> Result<Self, IntervalError> {
        let r = self.v.sqrt()?;
        let s = Interval::ONE.checked_div(r * Interval::point(2.0))?;
        Ok(IDual {
            v: r,
            d: std::array::from_fn(|j| self.d[j] * s),
        })
    }
    fn value(self) -> Interval {
        self.v
    }
    fn from_interval(x: Interval) -> Self {
        IDual {
            v: x,
            d: [Interval::ZERO; N],
        }
    }
}

/// A first-order forward-mode dual number in two directions over any [`IReal`] `T` (e.g.
/// Taylor models: derivatives of model-valued quantities, `interval::biped`'s relabelling
/// velocity map): `v` encloses the value, `d[j]` the partial derivative in direction `j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual2<T> {
    pub v: T,
    pub d: [T; 2],
}

impl<T: IScalar> Add for Dual2<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Dual2 {
            v: self.v + o.v,
            d: [self.d[0] + o.d[0], self.d[1] + o.d[1]],
        }
    }
}

impl<T: IScalar> Sub for Dual2<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Dual2 {
            v: self.v - o.v,
            d: [self.d[0] - o.d[0], self.d[1] - o.d[1]],
        }
    }
}

impl<T: IScalar> Mul for Dual2<T> {
    type Output = Self;
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Self) -> Self {
        Dual2 {
            v: self.v * o.v,
            d: [
                self.d[0] * o.v + self.v * o.d[0],
                self.d[1] * o.v + self.v * o.d[1],
            ],
        }
    }
}

impl<T: IScalar> Dual2<T> {
    fn chain(self, v: T, s: T) -> Self {
        Dual2 {
            v,
            d: [self.d[0] * s, self.d[1] * s],
        }
    }
}

impl<T: IScalar> IScalar for Dual2<T> {
    fn cst(x: f64) -> Self {
        Dual2 {
            v: T::cst(x),
            d: [T::cst(0.0), T::cst(0.0)],
        }
    }
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.v.cos(), T::cst(0.0) - self.v.sin())
    }
}

impl<T: IReal> IReal for Dual2<T> {
    /// `(u/v)' = (u' − (u/v) v') / v`.
    fn div(self, o: Self) -> Result<Self, IntervalError> {
        let q = self.v.div(o.v)?;
        Ok(Dual2 {
            v: q,
            d: [
                (self.d[0] - q * o.d[0]).div(o.v)?,
                (self.d[1] - q * o.d[1]).div(o.v)?,
            ],
        })
    }
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        self.chain(t, T::cst(1.0) - t.sqr())
    }
    /// `atan' = 1 / (1 + x²)` (`1 + x² ≥ 1`: the division cannot fail on an enclosure).
    fn atan(self) -> Self {
        let one = T::cst(1.0);
        match one.div(one + self.v.sqr()) {
            Ok(s) => self.chain(self.v.atan(), s),
            // only an unbounded operand gets here; its derivative is then (0, 1]
            Err(_) => self.chain(self.v.atan(), T::from_interval(Interval::new(0.0, 1.0))),
        }
    }
    /// `√' = 1 / (2√x)`.
    fn sqrt(self) -> Result<Self, IntervalError> {
        let r = self.v.sqrt()?;
        let s = T::cst(1.0).div(r * T::cst(2.0))?;
        Ok(self.chain(r, s))
    }
    fn value(self) -> Interval {
        self.v.value()
    }
    fn from_interval(x: Interval) -> Self {
        Dual2 {
            v: T::from_interval(x),
            d: [T::cst(0.0), T::cst(0.0)],
        }
    }
}

/// `tanh`, `tanh'`, `tanh''` over `v` (for the second-order chain rules).
fn tanh012(v: Interval) -> [Interval; 3] {
    let t = v.tanh();
    let d1 = Interval::ONE - t.sqr();
    [t, d1, Interval::point(-2.0) * t * d1]
}

/// `atan` and its first two derivatives over `v`.
fn atan012(v: Interval) -> [Interval; 3] {
    let d1 = Interval::ONE / (Interval::ONE + v.sqr());
    [v.atan(), d1, Interval::point(-2.0) * v * d1.sqr()]
}

/// `√` and its first two derivatives over `v` (an error where `v` reaches 0 or below).
fn sqrt012(v: Interval) -> Result<[Interval; 3], IntervalError> {
    let r = v.sqrt()?;
    let d1 = Interval::ONE.checked_div(r * Interval::point(2.0))?;
    let d2 = -(d1.checked_div(v * Interval::point(2.0))?);
    Ok([r, d1, d2])
}

/// A hyper-dual number over intervals, `v + a ε₁ + b ε₂ + ab ε₁ε₂` (`ε₁² = ε₂² = 0`):
/// seeded with directions `u` (in `a`) and `w` (in `b`) at a box, `ab` encloses the second
/// directional derivative `D²f(y)[u, w]` for every `y` in the box (the chain rule of
/// second order in interval arithmetic).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IHyper {
    pub v: Interval,
    pub a: Interval,
    pub b: Interval,
    pub ab: Interval,
}

impl IHyper {
    /// `f(self)` from `f(v), f'(v), f''(v)`.
    fn chain(self, f0: Interval, f1: Interval, f2: Interval) -> Self {
        IHyper {
            v: f0,
            a: f1 * self.a,
            b: f1 * self.b,
            ab: f1 * self.ab + f2 * self.a * self.b,
        }
    }
}

impl Add for IHyper {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        IHyper {
            v: self.v + o.v,
            a: self.a + o.a,
            b: self.b + o.b,
            ab: self.ab + o.ab,
        }
    }
}

impl Sub for IHyper {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        IHyper {
            v: self.v - o.v,
            a: self.a - o.a,
            b: self.b - o.b,
            ab: self.ab - o.ab,
        }
    }
}

impl Mul for IHyper {
    type Output = Self;
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Self) -> Self {
        IHyper {
            v: self.v * o.v,
            a: self.a * o.v + self.v * o.a,
            b: self.b * o.v + self.v * o.b,
            ab: self.ab * o.v + self.a * o.b + self.b * o.a + self.v * o.ab,
        }
    }
}

impl IScalar for IHyper {
    fn cst(x: f64) -> Self {
        IHyper::from_interval(Interval::point(x))
    }
    fn sin(self) -> Self {
        let (s, c) = (self.v.sin(), self.v.cos());
        self.chain(s, c, -s)
    }
    fn cos(self) -> Self {
        let (s, c) = (self.v.sin(), self.v.cos());
        self.chain(c, -s, -c)
    }
}

impl IReal for IHyper {
    /// From `x = q y`: `q' = (x' − q y')/y`, `q'' = (x'' − q_a y_b − q_b y_a − q y'')/y`.
    fn div(self, o: Self) -> Result<Self, IntervalError> {
        let q = self.v.checked_div(o.v)?;
        let qa = (self.a - q * o.a).checked_div(o.v)?;
        let qb = (self.b - q * o.b).checked_div(o.v)?;
        let qab = (self.ab - qa * o.b - qb * o.a - q * o.ab).checked_div(o.v)?;
        Ok(IHyper {
            v: q,
            a: qa,
            b: qb,
            ab: qab,
        })
    }
    fn tanh(self) -> Self {
        let [f0, f1, f2] = tanh012(self.v);
        self.chain(f0, f1, f2)
    }
    fn atan(self) -> Self {
        let [f0, f1, f2] = atan012(self.v);
        self.chain(f0, f1, f2)
    }
    fn sqrt(self) -> Result<Self, IntervalError> {
        let [f0, f1, f2] = sqrt012(self.v)?;
        Ok(self.chain(f0, f1, f2))
    }
    fn value(self) -> Interval {
        self.v
    }
    fn from_interval(x: Interval) -> Self {
        IHyper {
            v: x,
            a: Interval::ZERO,
            b: Interval::ZERO,
            ab: Interval::ZERO,
        }
    }
}

/// A second-order forward-mode jet over intervals in `N` variables: `v` encloses the value,
/// `d[j]` the partial `∂/∂xⱼ` and `h[j][k]` the second partial `∂²/∂xⱼ∂xₖ`, all over a box
/// (seeded with point unit vectors, so that the terms of a second derivative cancel as they
/// do at a point and only the box's values are intervals). Its use: the centred Jacobian
/// `Df(X) ⊆ Df(x̂) + Σₖ ∂ₖDf(X) (Xₖ − x̂ₖ)`, whose width is second order in `X − x̂` (the
/// naive `Df(X)` is first order, with the dependency effect of every interval product).
/// `h` is symmetric; only `k ≥ j` is computed, the rest mirrored. Its operations are
/// `#[inline(never)]`: inlined into the whole rigid-body field and the tape they made the
/// release build of the library 3.4× slower (54 s → 183 s; 70 s without inlining).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IJet2<const N: usize> {
    pub v: Interval,
    pub d: [Interval; N],
    pub h: [[Interval; N]; N],
}

impl<const N: usize> IJet2<N> {
    /// The variable `xⱼ ∈ v` (seed `∂xⱼ/∂xⱼ = 1`).
    pub fn var(v: Interval, j: usize) -> Self {
        let mut d = [Interval::ZERO; N];
        d[j] = Interval::ONE;
        IJet2 {
            v,
            d,
            h: [[Interval::ZERO; N]; N],
        }
    }

    #[allow(clippy::needless_range_loop)] // the upper triangle, mirrored
    #[inline(never)]
    fn sym(f: impl Fn(usize, usize) -> Interval) -> [[Interval; N]; N] {
        let mut h = [[Interval::ZERO; N]; N];
        for j in 0..N {
            for k in j..N {
                let x = f(j, k);
                h[j][k] = x;
                h[k][j] = x;
            }
        }
        h
    }

    /// `f(self)` from `f(v), f'(v), f''(v)`.
    #[inline(never)]
    fn chain(self, f0: Interval, f1: Interval, f2: Interval) -> Self {
        let f2d: [Interval; N] = std::array::from_fn(|j| f2 * self.d[j]);
        IJet2 {
            v: f0,
            d: std::array::from_fn(|j| f1 * self.d[j]),
            h: Self::sym(|j, k| f1 * self.h[j][k] + f2d[j] * self.d[k]),
        }
    }
}

impl<const N: usize> Add for IJet2<N> {
    type Output = Self;
    #[inline(never)]
    fn add(self, o: Self) -> Self {
        IJet2 {
            v: self.v + o.v,
            d: std::array::from_fn(|j| self.d[j] + o.d[j]),
            h: Self::sym(|j, k| self.h[j][k] + o.h[j][k]),
        }
    }
}

impl<const N: usize> Sub for IJet2<N> {
    type Output = Self;
    #[inline(never)]
    fn sub(self, o: Self) -> Self {
        IJet2 {
            v: self.v - o.v,
            d: std::array::from_fn(|j| self.d[j] - o.d[j]),
            h: Self::sym(|j, k| self.h[j][k] - o.h[j][k]),
        }
    }
}

impl<const N: usize> Mul for IJet2<N> {
    type Output = Self;
    #[allow(clippy::suspicious_arithmetic_impl)]
    #[inline(never)]
    fn mul(self, o: Self) -> Self {
        IJet2 {
            v: self.v * o.v,
            d: std::array::from_fn(|j| self.d[j] * o.v + self.v * o.d[j]),
            h: Self::sym(|j, k| {
                self.h[j][k] * o.v + self.d[j] * o.d[k] + self.d[k] * o.d[j] + self.v * o.h[j][k]
            }),
        }
    }
}

impl<const N: usize> IScalar for IJet2<N> {
    #[inline(never)]
    fn cst(x: f64) -> Self {
        IJet2::from_interval(Interval::point(x))
    }
    #[inline(never)]
    fn sin(self) -> Self {
        let (s, c) = (self.v.sin(), self.v.cos());
        self.chain(s, c, -s)
    }
    #[inline(never)]
    fn cos(self) -> Self {
        let (s, c) = (self.v.sin(), self.v.cos());
        self.chain(c, -s, -c)
    }
}

impl<const N: usize> IReal for IJet2<N> {
    /// From `x = q y`: `q_j = (x_j − q y_j)/y`,
    /// `q_jk = (x_jk − q_j y_k − q_k y_j − q y_jk)/y`.
    #[allow(clippy::needless_range_loop)] // partials of several operands by index
    #[inline(never)]
    fn div(self, o: Self) -> Result<Self, IntervalError> {
        let q = self.v.checked_div(o.v)?;
        let mut d = [Interval::ZERO; N];
        for j in 0..N {
            d[j] = (self.d[j] - q * o.d[j]).checked_div(o.v)?;
        }
        let mut h = [[Interval::ZERO; N]; N];
        for j in 0..N {
            for k in j..N {
                let x = (self.h[j][k] - d[j] * o.d[k] - d[k] * o.d[j] - q * o.h[j][k])
                    .checked_div(o.v)?;
                h[j][k] = x;
                h[k][j] = x;
            }
        }
        Ok(IJet2 { v: q, d, h })
    }
    #[inline(never)]
    fn tanh(self) -> Self {
        let [f0, f1, f2] = tanh012(self.v);
        self.chain(f0, f1, f2)
    }
    #[inline(never)]
    fn atan(self) -> Self {
        let [f0, f1, f2] = atan012(self.v);
        self.chain(f0, f1, f2)
    }
    #[inline(never)]
    fn sqrt(self) -> Result<Self, IntervalError> {
        let [f0, f1, f2] = sqrt012(self.v)?;
        Ok(self.chain(f0, f1, f2))
    }
    #[inline(never)]
    fn value(self) -> Interval {
        self.v
    }
    #[inline(never)]
    fn from_interval(x: Interval) -> Self {
        IJet2 {
            v: x,
            d: [Interval::ZERO; N],
            h: [[Interval::ZERO; N]; N],
        }
    }
}

pub(crate) type V3<T> = [T; 3];
pub(crate) type M3<T> = [[T; 3]; 3];

fn v3<T: IScalar>(v: &Vector3<f64>) -> V3<T> {
    [T::cst(v.x), T::cst(v.y), T::cst(v.z)]
}

fn m3<T: IScalar>(m: &Matrix3<f64>) -> M3<T> {
    std::array::from_fn(|i| std::array::from_fn(|j| T::cst(m[(i, j)])))
}

fn add<T: IScalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    std::array::from_fn(|i| a[i] + b[i])
}

fn scale<T: IScalar>(a: &V3<T>, s: T) -> V3<T> {
    std::array::from_fn(|i| a[i] * s)
}

fn dot<T: IScalar>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross<T: IScalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn mv<T: IScalar>(m: &M3<T>, v: &V3<T>) -> V3<T> {
    std::array::from_fn(|i| dot(&m[i], v))
}

fn mm<T: IScalar>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

fn mt<T: IScalar>(a: &M3<T>) -> M3<T> {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

fn madd<T: IScalar>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] + b[i][j]))
}

fn mscale<T: IScalar>(a: &M3<T>, s: T) -> M3<T> {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] * s))
}

/// Spatial inertia about the world origin: mass, first moment `h = m c`, `Ī_O`.
#[derive(Clone, Copy)]
struct IInertia<T> {
    m: T,
    h: V3<T>,
    ibar: M3<T>,
}

impl<T: IScalar> IInertia<T> {
    fn zero() -> Self {
        let z = T::cst(0.0);
        IInertia {
            m: z,
            h: [z; 3],
            ibar: [[z; 3]; 3],
        }
    }

    /// Parallel-axis theorem: `Ī_O = I_c + m(|c|² 1 − c cᵀ)`.
    fn from_com(m: T, c: &V3<T>, icom: &M3<T>) -> Self {
        let h = scale(c, m);
        let cc = dot(c, c);
        let ibar = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let v = icom[i][j] - h[i] * c[j];
                if i == j { v + m * cc } else { v }
            })
        });
        IInertia { m, h, ibar }
    }

    fn add_assign(&mut self, o: &Self) {
        self.m = self.m + o.m;
        self.h = add(&self.h, &o.h);
        self.ibar = madd(&self.ibar, &o.ibar);
    }

    /// `I v` for the motion `(ω, v_O)`: `(Ī ω + h × v_O, m v_O − h × ω)`.
    fn mul(&self, w: &V3<T>, v: &V3<T>) -> (V3<T>, V3<T>) {
        let ang = add(&mv(&self.ibar, w), &cross(&self.h, v));
        let hw = cross(&self.h, w);
        let lin = std::array::from_fn(|i| v[i] * self.m - hw[i]);
        (ang, lin)
    }
}

/// World-frame kinematics of every body at `q`: rotation, origin, joint twist `S_i` (axis
/// `z_i` and `p_i × z_i`) and spatial inertia about the world origin (the same maths as
/// [`crate::rbd::forward_kinematics`]).
pub(crate) struct Kinematics<T> {
    pub rot: Vec<M3<T>>,
    pub pos: Vec<V3<T>>,
    s_ang: Vec<V3<T>>,
    s_lin: Vec<V3<T>>,
    inertia: Vec<IInertia<T>>,
}

pub(crate) fn kinematics<T: IScalar>(model: &Model, q: &[T]) -> Kinematics<T> {
    let n = model.dof();
    let mut k = Kinematics {
        rot: Vec::with_capacity(n),
        pos: Vec::with_capacity(n),
        s_ang: Vec::with_capacity(n),
        s_lin: Vec::with_capacity(n),
        inertia: Vec::with_capacity(n),
    };
    // R_i = R_λ(i)·(E + sin q·E[a]× + (1 − cos q)·E[a]×²), p_i = p_λ(i) + R_λ(i) r.
    for (i, b) in model.bodies.iter().enumerate() {
        let (s, c) = (q[i].sin(), q[i].cos());
        let local = madd(
            &madd(&m3(&b.e_tree), &mscale(&m3(&b.ek), s)),
            &mscale(&m3(&b.ek2), T::cst(1.0) - c),
        );
        let (r, p) = match b.parent {
            Some(j) => (
                mm(&k.rot[j], &local),
                add(&k.pos[j], &mv(&k.rot[j], &v3(&b.r_tree))),
            ),
            None => (local, v3(&b.r_tree)),
        };
        let z = mv(&r, &v3(&b.axis));
        k.s_lin.push(cross(&p, &z));
        k.s_ang.push(z);
        let inertia = if b.mass == 0.0 && b.inertia_com == Matrix3::zeros() {
            IInertia::zero()
        } else {
            let cw = add(&p, &mv(&r, &v3(&b.com)));
            let icw = mm(&mm(&r, &m3(&b.inertia_com)), &mt(&r));
            IInertia::from_com(T::cst(b.mass), &cw, &icw)
        };
        k.rot.push(r);
        k.pos.push(p);
        k.inertia.push(inertia);
    }
    k
}

/// The CRBA over any [`IScalar`]: `D(q)` row-major.
fn crba<T: IScalar>(model: &Model, q: &[T]) -> Vec<T> {
    crba_from(model, &kinematics(model, q))
}

pub(crate) fn crba_from<T: IScalar>(model: &Model, k: &Kinematics<T>) -> Vec<T> {
    let n = model.dof();
    let mut comp = k.inertia.clone();
    // Composite inertias, leaves first.
    for i in (0..n).rev() {
        if let Some(p) = model.bodies[i].parent {
            let ci = comp[i];
            comp[p].add_assign(&ci);
        }
    }
    // CRBA: D_ii = S_iᵀ I^c_i S_i, D_ik = D_ki = S_kᵀ I^c_i S_i for ancestors k.
    let mut d = vec![T::cst(0.0); n * n];
    for i in 0..n {
        let (fa, fl) = comp[i].mul(&k.s_ang[i], &k.s_lin[i]);
        d[i * n + i] = dot(&k.s_ang[i], &fa) + dot(&k.s_lin[i], &fl);
        let mut j = model.bodies[i].parent;
        while let Some(a) = j {
            let v = dot(&k.s_ang[a], &fa) + dot(&k.s_lin[a], &fl);
            d[i * n + a] = v;
            d[a * n + i] = v;
            j = model.bodies[a].parent;
        }
    }
    d
}

/// Inverse dynamics by RNEA in world coordinates (the same maths as [`crate::rbd::rnea`]):
/// `τ = D(q) q̈ + C(q, q̇) q̇ + G(q)`, with gravity when `gravity` is true.
pub(crate) fn rnea_from<T: IScalar>(
    model: &Model,
    k: &Kinematics<T>,
    qd: &[T],
    qdd: &[T],
    gravity: bool,
) -> Vec<T> {
    let n = model.dof();
    let zero = T::cst(0.0);
    let a_root_lin: V3<T> = if gravity {
        std::array::from_fn(|i| T::cst(-model.gravity[i]))
    } else {
        [zero; 3]
    };
    let mut v: Vec<(V3<T>, V3<T>)> = Vec::with_capacity(n);
    let mut f: Vec<(V3<T>, V3<T>)> = Vec::with_capacity(n);
    let mut a: Vec<(V3<T>, V3<T>)> = Vec::with_capacity(n);
    for (i, b) in model.bodies.iter().enumerate() {
        let sq = (scale(&k.s_ang[i], qd[i]), scale(&k.s_lin[i], qd[i]));
        let (vp, ap) = match b.parent {
            Some(j) => (v[j], a[j]),
            None => (([zero; 3], [zero; 3]), ([zero; 3], a_root_lin)),
        };
        let vi = (add(&vp.0, &sq.0), add(&vp.1, &sq.1));
        // a_i = a_λ + v_i ×ₘ S q̇ + S q̈; (ω, v) ×ₘ (m_ω, m_v) = (ω × m_ω, ω × m_v + v × m_ω)
        let cm = (
            cross(&vi.0, &sq.0),
            add(&cross(&vi.0, &sq.1), &cross(&vi.1, &sq.0)),
        );
        let ai = (
            add(&add(&ap.0, &cm.0), &scale(&k.s_ang[i], qdd[i])),
            add(&add(&ap.1, &cm.1), &scale(&k.s_lin[i], qdd[i])),
        );
        // f_i = I a + v ×* I v; (ω, v) ×* (n, f) = (ω × n + v × f, ω × f)
        let iv = k.inertia[i].mul(&vi.0, &vi.1);
        let ia = k.inertia[i].mul(&ai.0, &ai.1);
        let cf = (
            add(&cross(&vi.0, &iv.0), &cross(&vi.1, &iv.1)),
            cross(&vi.0, &iv.1),
        );
        f.push((add(&ia.0, &cf.0), add(&ia.1, &cf.1)));
        v.push(vi);
        a.push(ai);
    }
    let mut tau = vec![zero; n];
    for i in (0..n).rev() {
        tau[i] = dot(&k.s_ang[i], &f[i].0) + dot(&k.s_lin[i], &f[i].1);
        if let Some(p) = model.bodies[i].parent {
            let fi = f[i];
            f[p] = (add(&f[p].0, &fi.0), add(&f[p].1, &fi.1));
        }
    }
    tau
}

/// World position of a point fixed in body `i` (local coordinates `local`).
pub(crate) fn point_position<T: IScalar>(
    k: &Kinematics<T>,
    i: usize,
    local: &Vector3<f64>,
) -> V3<T> {
    add(&k.pos[i], &mv(&k.rot[i], &v3(local)))
}

/// The world Jacobian `∂p/∂q` (3 × n, column-major per joint) of a world point `p` moving
/// with body `i`: column `j` is `z_j × p + p_j × z_j` for the joints `j` on the path to the
/// root, zero elsewhere.
pub(crate) fn point_jacobian<T: IScalar>(
    model: &Model,
    k: &Kinematics<T>,
    i: usize,
    p: &V3<T>,
) -> Vec<V3<T>> {
    let zero = T::cst(0.0);
    let mut cols = vec![[zero; 3]; model.dof()];
    let mut j = Some(i);
    while let Some(b) = j {
        cols[b] = add(&k.s_lin[b], &cross(&k.s_ang[b], p));
        j = model.bodies[b].parent;
    }
    cols
}

/// `Σ_i m_i ∂c_i/∂q` (3 × n): the total mass times the CoM Jacobian, without a division.
pub(crate) fn mass_weighted_com_jacobian<T: IScalar>(
    model: &Model,
    k: &Kinematics<T>,
) -> Vec<V3<T>> {
    let zero = T::cst(0.0);
    let mut out = vec![[zero; 3]; model.dof()];
    for (i, b) in model.bodies.iter().enumerate() {
        if b.mass == 0.0 {
            continue;
        }
        let c = point_position(k, i, &b.com);
        let m = T::cst(b.mass);
        for (o, col) in out.iter_mut().zip(point_jacobian(model, k, i, &c)) {
            *o = add(o, &scale(&col, m));
        }
    }
    out
}

fn check_dim(model: &Model, len: usize) -> Result<(), IntervalError> {
    if len == model.dof() {
        Ok(())
    } else {
        Err(IntervalError::Dimension(format!(
            "mass_matrix: {len} coordinates for {} joints",
            model.dof()
        )))
    }
}

/// An interval matrix containing the joint-space inertia `D(q)` of `model` for every
/// `q ∈ [q]` (naive interval evaluation).
pub fn mass_matrix(model: &Model, q: &[Interval]) -> Result<IMatrix, IntervalError> {
    check_dim(model, q.len())?;
    let n = model.dof();
    let d = crba(model, q);
    Ok(IMatrix::from_fn(n, n, |i, j| d[i * n + j]))
}

/// `D(q)` over `[q]` in the centred form `D(q̂) + Σⱼ ∂D/∂qⱼ([q]) ([q]ⱼ − q̂ⱼ)`, `q̂ = mid [q]`
/// (mean-value theorem per entry; the derivatives from [`IDual`]), intersected with the
/// naive enclosure. `N` must be the model's number of joints.
pub fn mass_matrix_centred<const N: usize>(
    model: &Model,
    q: &[Interval; N],
) -> Result<IMatrix, IntervalError> {
    check_dim(model, N)?;
    let qc: Vec<Interval> = q.iter().map(|x| Interval::point(x.mid())).collect();
    let dc = crba(model, &qc);
    let duals: Vec<IDual<N>> = (0..N).map(|j| IDual::var(q[j], j)).collect();
    let dd = crba(model, &duals);
    let offs: Vec<Interval> = (0..N).map(|j| q[j] - qc[j]).collect();
    Ok(IMatrix::from_fn(N, N, |i, k| {
        let e = &dd[i * N + k];
        let centred = (0..N).fold(dc[i * N + k], |acc, j| acc + e.d[j] * offs[j]);
        centred.intersect(e.v).unwrap_or(centred)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rbd::{Workspace, biped3d};
    use nalgebra::{DMatrix, DVector};

    fn float_d(model: &Model, q: &[f64]) -> DMatrix<f64> {
        let mut ws = Workspace::<f64>::new(model);
        let mut d = DMatrix::zeros(model.dof(), model.dof());
        crate::rbd::mass_matrix(model, &DVector::from_column_slice(q), &mut ws, &mut d);
        d
    }

    /// `D([q])` for boxes around configurations of the biped contains the float `D(q)` at
    /// sampled points (allowing the float CRBA's own rounding, ≤ 1e-13 here), its width
    /// grows linearly with the radius, and a point box is within 1e-12 of the float D
    /// (measured 5e-13).
    #[test]
    fn biped_mass_matrix_box_contains_sampled_float_matrices() {
        let model = biped3d();
        let n = model.dof();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..3 {
            let q0: Vec<f64> = (0..n).map(|_| 0.6 * (rnd() - 0.5)).collect();
            let mut widths = Vec::new();
            let mut widths_c = Vec::new();
            for r in [0.0, 1e-4, 1e-3] {
                let qb: Vec<Interval> = q0.iter().map(|&c| Interval::centered(c, r)).collect();
                let d = mass_matrix(&model, &qb).unwrap();
                let qa: [Interval; 9] = std::array::from_fn(|i| qb[i]);
                let dcen = mass_matrix_centred(&model, &qa).unwrap();
                for _ in 0..if r == 0.0 { 1 } else { 20 } {
                    let q: Vec<f64> = qb
                        .iter()
                        .map(|x| (x.lo() + rnd() * (x.hi() - x.lo())).clamp(x.lo(), x.hi()))
                        .collect();
                    let df = float_d(&model, &q);
                    for i in 0..n {
                        for j in 0..n {
                            assert!(
                                d[(i, j)].inflate(1e-13).contains(df[(i, j)]),
                                "case {case} r {r}: D[{i}{j}] {:?} ∌ {}",
                                d[(i, j)],
                                df[(i, j)]
                            );
                            assert!(
                                dcen[(i, j)].inflate(1e-13).contains(df[(i, j)]),
                                "case {case} r {r}: centred D[{i}{j}] {:?} ∌ {}",
                                dcen[(i, j)],
                                df[(i, j)]
                            );
                        }
                    }
                }
                widths.push(d.width());
                widths_c.push(dcen.width());
            }
            assert!(widths[0] < 1e-12, "point box width {:e}", widths[0]);
            // Linear in r: the 1e-3 box is ≈ 10× the 1e-4 box (not r-independent slack).
            let ratio = widths[2] / widths[1];
            assert!(
                (8.0..12.0).contains(&ratio),
                "width ratio {ratio}: {widths:?}"
            );
            // Naive (not centred) evaluation: measured width ≈ 3–5 % of max|D| ≈ 21 at
            // r = 1e-3 over all 9 coordinates, 8–15× (see the eprintln) the first-order spread
            // maxᵢₖ Σⱼ|∂D_ik/∂qⱼ|·2r (central differences); the mean-value form is the planned
            // tightening.
            let dmax = float_d(&model, &q0).amax();
            let mut spread = DMatrix::<f64>::zeros(n, n);
            for jq in 0..n {
                let (mut qa, mut qb) = (q0.clone(), q0.clone());
                qa[jq] += 1e-6;
                qb[jq] -= 1e-6;
                let dd = (float_d(&model, &qa) - float_d(&model, &qb)) / 2e-6;
                spread += dd.abs() * 2e-3;
            }
            let first_order = spread.amax();
            let factor = widths[2] / first_order;
            let factor_c = widths_c[2] / first_order;
            eprintln!(
                "case {case}: max|D| {dmax:.3}, widths {widths:?}, first-order spread {first_order:.4}, factor {factor:.2}; centred widths {widths_c:?}, factor {factor_c:.3}"
            );
            // The centred form removes the dependency to first order: within 10 % of the
            // first-order spread at r = 1e-3 (the O(r²) term and the derivatives' own
            // overestimation are the rest), and never below it.
            assert!(
                factor_c > 0.9 && factor_c < 1.1,
                "centred width / first-order spread {factor_c}"
            );
            // Dependency (R·I·Rᵀ, the rotation chain) costs 8–15×: too wide for the biped's
            // integration, hence the planned mean-value form D(q̂) + Σⱼ ∂D/∂qⱼ([q])(qⱼ − q̂ⱼ).
            assert!(
                factor > 0.9 && factor < 25.0,
                "width / first-order spread {factor}"
            );
            assert!(
                widths[2] < 0.1 * dmax,
                "D width at r = 1e-3: {:e}",
                widths[2]
            );
        }
    }

    /// The interval duals give the derivatives: at a point configuration, `∂D/∂qⱼ` encloses
    /// the central difference of the float CRBA (step 1e-6, error ≲ 1e-8 here).
    #[test]
    fn dual_derivatives_of_d_match_central_differences() {
        let model = biped3d();
        let q0: [f64; 9] = [0.1, -0.2, 0.3, 0.05, -0.4, 0.2, 0.15, -0.1, 0.25];
        let duals: Vec<IDual<9>> = (0..9)
            .map(|j| IDual::var(Interval::point(q0[j]), j))
            .collect();
        let dd = crba(&model, &duals);
        let mut worst: f64 = 0.0;
        for j in 0..9 {
            let (mut qa, mut qb) = (q0, q0);
            qa[j] += 1e-6;
            qb[j] -= 1e-6;
            let fd = (float_d(&model, &qa) - float_d(&model, &qb)) / 2e-6;
            for i in 0..9 {
                for k in 0..9 {
                    let e = dd[i * 9 + k].d[j];
                    assert!(e.width() < 1e-11, "point derivative width {:e}", e.width());
                    worst = worst.max((e.mid() - fd[(i, k)]).abs());
                    assert!(
                        e.inflate(1e-7).contains(fd[(i, k)]),
                        "∂D[{i}{k}]/∂q{j}: {e:?} vs {}",
                        fd[(i, k)]
                    );
                }
            }
        }
        // And it is not trivially satisfied: the derivatives are O(1) and mostly non-zero.
        let nonzero = dd
            .iter()
            .flat_map(|e| e.d.iter())
            .filter(|x| x.mag() > 1e-3)
            .count();
        assert!(nonzero > 100, "only {nonzero} non-negligible partials");
        assert!(worst < 1e-7, "worst |dual − central difference| {worst:e}");
    }

    /// Interval RNEA, the point Jacobian of the swing foot and the mass-weighted CoM Jacobian
    /// contain the float algorithms' values on points and small boxes of the biped.
    #[test]
    fn rnea_and_jacobians_contain_the_float_algorithms() {
        let model = biped3d();
        let n = model.dof();
        let foot = Vector3::new(0.0, 0.0, -0.40);
        let tibia = model.body_index("swing_tibia").unwrap();
        for case in 0..3 {
            let f = |i: usize, s: f64| ((i as f64 + 1.0) * (case as f64 * 0.7 + s)).sin();
            let q: Vec<f64> = (0..n).map(|i| 0.4 * f(i, 0.3)).collect();
            let qd: Vec<f64> = (0..n).map(|i| 1.5 * f(i, 1.1)).collect();
            let qdd: Vec<f64> = (0..n).map(|i| 20.0 * f(i, 2.3)).collect();
            let mut ws = Workspace::<f64>::new(&model);
            let dv = |v: &[f64]| DVector::from_column_slice(v);
            let mut tau = DVector::zeros(n);
            crate::rbd::rnea(&model, &dv(&q), &dv(&qd), &dv(&qdd), &mut ws, &mut tau);
            let mut jf = nalgebra::Matrix3xX::zeros(n);
            crate::rbd::point_jacobian(&model, &dv(&q), tibia, &foot, &mut ws, &mut jf);
            let mut jc = nalgebra::Matrix3xX::zeros(n);
            crate::rbd::com_jacobian(&model, &dv(&q), &mut ws, &mut jc);
            let mass = model.total_mass();
            for r in [0.0, 1e-6] {
                let b = |v: &[f64]| -> Vec<Interval> {
                    v.iter().map(|&x| Interval::centered(x, r)).collect()
                };
                let k = kinematics(&model, &b(&q));
                let it = rnea_from(&model, &k, &b(&qd), &b(&qdd), true);
                let p = point_position(&k, tibia, &foot);
                let ij = point_jacobian(&model, &k, tibia, &p);
                let ic = mass_weighted_com_jacobian(&model, &k);
                let tol = |x: f64| 1e-10 * (1.0 + x.abs());
                for i in 0..n {
                    assert!(
                        it[i].inflate(tol(tau[i])).contains(tau[i]),
                        "τ{i}: {:?} vs {}",
                        it[i],
                        tau[i]
                    );
                    for a in 0..3 {
                        assert!(
                            ij[i][a].inflate(tol(jf[(a, i)])).contains(jf[(a, i)]),
                            "J_foot"
                        );
                        let m = mass * jc[(a, i)];
                        assert!(ic[i][a].inflate(tol(m)).contains(m), "m J_c");
                    }
                }
                if r == 0.0 {
                    assert!(
                        it.iter().all(|x| x.width() < 1e-9 * (1.0 + x.mag())),
                        "point RNEA too wide"
                    );
                }
            }
        }
    }

    /// `IDual` and `IHyper` through every [`IReal`] operation agree with central differences
    /// of the float function (first and second directional derivatives).
    #[test]
    fn dual_and_hyper_dual_derivatives_match_differences() {
        fn f<T: IReal>(x: T, y: T) -> T {
            let a = x.sin() * y;
            let b = (T::cst(1.0) + x * x).div(T::cst(2.0) + y.cos()).unwrap();
            a + b.tanh() + (x * y).atan() + (T::cst(2.0) + x).sqrt().unwrap()
        }
        let ff = |x: f64, y: f64| -> f64 { f(Interval::point(x), Interval::point(y)).mid() };
        let (x0, y0) = (0.37, -0.81);
        let (u, w) = ([1.0, 0.5], [-0.3, 1.0]);
        let e = 1e-4;
        let g = |t: f64, s: f64| ff(x0 + t * u[0] + s * w[0], y0 + t * u[1] + s * w[1]);
        let d1 = (g(e, 0.0) - g(-e, 0.0)) / (2.0 * e);
        let d2 = (g(e, e) - g(e, -e) - g(-e, e) + g(-e, -e)) / (4.0 * e * e);
        let dx = IDual::<1> {
            v: Interval::point(x0),
            d: [Interval::point(u[0])],
        };
        let dy = IDual::<1> {
            v: Interval::point(y0),
            d: [Interval::point(u[1])],
        };
        let dd = f(dx, dy).d[0];
        assert!((dd.mid() - d1).abs() < 1e-7, "dual {dd:?} vs {d1}");
        let hx = IHyper {
            v: Interval::point(x0),
            a: Interval::point(u[0]),
            b: Interval::point(w[0]),
            ab: Interval::ZERO,
        };
        let hy = IHyper {
            v: Interval::point(y0),
            a: Interval::point(u[1]),
            b: Interval::point(w[1]),
            ab: Interval::ZERO,
        };
        let h = f(hx, hy);
        assert!(
            (h.a.mid() - d1).abs() < 1e-7,
            "hyper first {:?} vs {d1}",
            h.a
        );
        assert!(
            (h.ab.mid() - d2).abs() < 1e-5,
            "hyper second {:?} vs {d2}",
            h.ab
        );
        assert!(h.ab.width() < 1e-12, "{:?}", h.ab);
    }

    /// `IJet2` agrees with `IHyper` at a point entry by entry (every `IReal` operation), and
    /// over a box its gradient and Hessian enclose the point values at sampled points, and the
    /// centred Jacobian built from it (`∇f(x̂) + H(X)(X − x̂)`) encloses them too while being far
    /// narrower than the naive gradient over the box.
    #[test]
    #[allow(clippy::needless_range_loop)] // partials and Hessian entries by index
    fn second_order_jet_matches_hyper_duals_and_encloses() {
        fn f<T: IReal>(x: &[T; 3]) -> T {
            let a = x[0].sin() * x[1] - x[2].cos() * x[0];
            let b = (T::cst(1.0) + x[0] * x[0])
                .div(T::cst(2.0) + x[1].cos())
                .unwrap();
            // zero, written so that interval arithmetic does not see it cancel (the dependency
            // effect that the centred form removes)
            let s = x[0] + x[1];
            let zero = s * s - x[0] * x[0] - T::cst(2.0) * x[0] * x[1] - x[1] * x[1];
            a + (b * x[2]).tanh()
                + (x[0] * x[1]).atan()
                + (T::cst(2.0) + x[2]).sqrt().unwrap()
                + T::cst(100.0) * zero
        }
        let unit = |j: usize| -> [f64; 3] { std::array::from_fn(|i| f64::from(i == j)) };
        let hyper_at = |p: [f64; 3], j: usize, k: usize| -> IHyper {
            let (a, b) = (unit(j), unit(k));
            f(&std::array::from_fn(|i| IHyper {
                v: Interval::point(p[i]),
                a: Interval::point(a[i]),
                b: Interval::point(b[i]),
                ab: Interval::ZERO,
            }))
        };
        let jet_on = |x: [Interval; 3]| f(&std::array::from_fn(|i| IJet2::<3>::var(x[i], i)));
        let c = [0.37, -0.81, 0.55];
        let at_c = jet_on(c.map(Interval::point));
        for j in 0..3 {
            for k in 0..3 {
                let h = hyper_at(c, j, k);
                assert!(
                    at_c.d[j].intersect(h.a).is_some(),
                    "∂{j}: {:?} vs {:?}",
                    at_c.d[j],
                    h.a
                );
                assert!(
                    at_c.h[j][k].intersect(h.ab).is_some() && at_c.h[j][k].width() < 1e-12,
                    "∂{j}∂{k}: {:?} vs {:?}",
                    at_c.h[j][k],
                    h.ab
                );
                assert_eq!(at_c.h[j][k], at_c.h[k][j]);
            }
        }
        let r = 1e-3;
        let xb = c.map(|v| Interval::centered(v, r));
        let jet = jet_on(xb);
        let u: [Interval; 3] = std::array::from_fn(|i| xb[i] - Interval::point(c[i]));
        let centred: [Interval; 3] =
            std::array::from_fn(|j| (0..3).fold(at_c.d[j], |acc, k| acc + jet.h[j][k] * u[k]));
        for s in 0..27 {
            let p: [f64; 3] =
                std::array::from_fn(|i| c[i] + r * ((s / 3usize.pow(i as u32)) % 3) as f64 - r);
            for j in 0..3 {
                let g = hyper_at(p, j, j).a.mid();
                assert!(
                    jet.d[j].contains(g) && centred[j].contains(g),
                    "∂{j} at {p:?}"
                );
                for k in 0..3 {
                    assert!(
                        jet.h[j][k].contains(hyper_at(p, j, k).ab.mid()),
                        "∂{j}∂{k} at {p:?}"
                    );
                }
            }
        }
        let (wn, wc) = (0..3).fold((0.0f64, 0.0f64), |(a, b), j| {
            (a.max(jet.d[j].width()), b.max(centred[j].width()))
        });
        assert!(wc < 0.5 * wn, "centred {wc:e} vs naive {wn:e}");
    }
}
