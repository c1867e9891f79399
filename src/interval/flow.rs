//! Validated integration of `x' = f(x)` with a terminal event and an impact reset.
//!
//! The method (proofs in `proofs/validated-numerics.md` §3–§5):
//!
//! * **Sets** are carried in Lohner's form [`LohnerSet`]: `{x̂ + B r : r ∈ [r]}` with a
//!   float centre `x̂`, a float matrix `B` and an interval vector `[r]`. After each step the
//!   set `Y + C [r]` (narrow interval vector `Y`, interval matrix `C`) is re-wrapped with
//!   `B' = Q` from a QR factorisation of `mid(C)` (columns sorted by `‖C_j‖·rad(r_j)`, as in
//!   Lohner's QR method), `r' = (Q⁻¹C) r + Q⁻¹(Y − x̂')`, with `Q⁻¹` enclosed by the verified
//!   inverse; if that fails, `B' = I` (box wrapping).
//! * **A-priori enclosure** ([`apriori`]): a box `E` with `X + [0,h]·f(E) ⊆ E`, found by
//!   Picard iteration on an inflated box; then `φ([0,h], X) ⊆ X + [0,h]·f(E)`.
//! * **Lohner step** (first order with a second-order remainder):
//!   `φ(h, x̂) ∈ x̂ + h f(x̂) + h²/2 · Df(Ê) f(Ê)` (Ê: a-priori box of the centre), and for
//!   `x ∈ X`, `φ(h, x) − φ(h, x̂) ∈ J (x − x̂)` with `J = I + h·Df(E)·W ∋ Dφ(h, y)`, where `W`
//!   is an a-priori enclosure of the variational solution on `[0, h]`
//!   (`I + [0,h]·Df(E)·W ⊆ W`).
//! * **Event** `g(x) = 0` crossed upwards (`g < 0` before): once a step's a-priori box
//!   may meet the surface, transversality `D = ∇g(E)·f(E) > 0` is required and the crossing
//!   time of every trajectory from `X` lies in `T = (−g(X)/D) ∩ [0, H]`; if `T.hi ≤ H`,
//!   every trajectory crosses exactly once. The centre's crossing time `T̂` is narrowed by
//!   interval Newton steps on the time, and the state on the surface is enclosed in
//!   mean-value form: `P(X) ⊆ φ(T̂, x̂) + (I − f(E)∇g(E)ᵀ/D)·(I + T·Df(E)·W)·B [r]`.
//! * **Reset** `Δ` in mean-value form: `Δ(X) ⊆ Δ(x̂) + DΔ(hull X)·B [r]`.
//!
//! The top-level [`stride`] returns an enclosure of the stride map `P = Δ ∘ (flow to the
//! event)` over a box `Z`, and an interval Jacobian containing `DP(z)` for all `z ∈ Z`
//! (for mean-value residual bounds).

use super::linalg::{
    self, IMatrix, IVec, vadd, vdot, vhull, vmid, vpoint, vscale, vsub, vsubset, vwidth,
};
use super::{Interval, IntervalError};
use nalgebra::DMatrix;

/// A vector field evaluated on boxes (`Sync`: a step evaluates its parts in parallel).
pub trait IntervalField: Sync {
    /// The state dimension.
    fn dim(&self) -> usize;
    /// An interval vector containing `f(y)` for every `y ∈ x`.
    fn eval(&self, x: &[Interval]) -> Result<IVec, IntervalError>;
    /// An interval matrix containing `Df(y)` for every `y ∈ x`.
    fn jacobian(&self, x: &[Interval]) -> Result<IMatrix, IntervalError>;
    /// Optionally, an interval vector containing the second derivative
    /// `D²f(y)[u, v] = Σⱼₖ ∂²f/∂yⱼ∂yₖ uⱼ vₖ` for every `y ∈ x`, `u ∈ u`, `v ∈ v`. When given,
    /// the centre is propagated by a Taylor polynomial of order 2 with an order-3
    /// remainder (global width O(h³) instead of O(h²)); `None` (the default) keeps the
    /// order-1 polynomial with an order-2 remainder.
    fn second_derivative(
        &self,
        _x: &[Interval],
        _u: &[Interval],
        _v: &[Interval],
    ) -> Option<Result<IVec, IntervalError>> {
        None
    }
    /// The order `K ≥ 2` of the Taylor method when [`IntervalField::taylor`] is available
    /// (0: not available).
    fn taylor_order(&self) -> usize {
        0
    }
    /// Optionally, enclosures of the Taylor coefficients `x_0 … x_order` of the solution
    /// through every point of the box `x` (`x_k = φ⁽ᵏ⁾(0, y)/k!`). When given (with a
    /// non-zero [`IntervalField::taylor_order`] `K`), the centre is propagated by the Taylor
    /// polynomial of order `K − 1` with the remainder `x_K(Ê) h^K` over the centre's a-priori
    /// box `Ê` (Lagrange form, componentwise).
    fn taylor(&self, _x: &[Interval], _order: usize) -> Option<Result<Vec<IVec>, IntervalError>> {
        None
    }
    /// Optionally, `J ∋ Dφ(h, y)` for every `y ∈ hull` by the high-order Taylor form
    /// `Σ_{k<K} V_k(hull) h^k + DX_K(E) W h^K` (`V_k = ∂x_k/∂x₀`, `E ⊇ φ([0,h], hull)`,
    /// `W ⊇ Dφ([0,h], hull)`).
    fn taylor_jacobian(
        &self,
        _hull: &[Interval],
        _e: &[Interval],
        _w: &IMatrix,
        _h: f64,
    ) -> Option<Result<IMatrix, IntervalError>> {
        None
    }
    /// `dt/ds` over the box `x` when the field is a reparametrisation `dx/ds = f/(ds/dt)` of a
    /// time flow: the integrator then also encloses the elapsed time. `None`: `s` is time.
    fn clock_rate(&self, _x: &[Interval]) -> Option<Result<Interval, IntervalError>> {
        None
    }
    /// Optionally, a bounded input: a box containing `w` for every value `w ∈ W(y)` the
    /// input may add to the field at every `y ∈ x`. The flow is then that of the differential
    /// inclusion `x' ∈ f(x) + W(x)` — every solution `x' = f(x) + w(t)` with a measurable
    /// `w(t) ∈ W(x(t))`, whatever the input's history or its dependence on the state — and the
    /// Taylor-model integrator ([`super::tm_flow`]) encloses all of them. `None` (the
    /// default): no input.
    fn input_term(&self, _x: &[Interval]) -> Option<Result<IVec, IntervalError>> {
        None
    }
}

/// The time elapsed over `tau` (of either sign) of the independent variable along trajectories
/// in `e`: `∫₀^τ dt/ds ds ∈ τ·(dt/ds)(e)` (mean value), or `tau` itself when `s` is time.
pub(crate) fn elapsed_over<F: IntervalField>(
    field: &F,
    e: &[Interval],
    tau: Interval,
) -> R<Interval> {
    match field.clock_rate(e) {
        Some(rate) => Ok(tau * rate?),
        None => Ok(tau),
    }
}

/// A scalar event function `g` (the event is `g = 0` reached from `g < 0`).
pub trait EventFunction {
    /// An interval containing `g(y)` for every `y ∈ x`.
    fn eval(&self, x: &[Interval]) -> Result<Interval, IntervalError>;
    /// An interval vector containing `∇g(y)` for every `y ∈ x`.
    fn gradient(&self, x: &[Interval]) -> Result<IVec, IntervalError>;
}

/// A map `Rⁿ → Rⁿ` (the reset / impact map) on boxes.
pub trait IntervalMap {
    fn eval(&self, x: &[Interval]) -> Result<IVec, IntervalError>;
    fn jacobian(&self, x: &[Interval]) -> Result<IMatrix, IntervalError>;
    /// `(y, A)` with `R(x) ∈ y + A (x − x̂)` for every `x ∈ hull` (`x̂ = center`, a point box).
    /// The default is the mean-value form `(R(x̂), DR(hull))`; a map may instead absorb the
    /// dependence on some coordinates into `y` (evaluated over the hull) and zero their columns.
    fn affine(
        &self,
        center: &[Interval],
        hull: &[Interval],
    ) -> Result<(IVec, IMatrix), IntervalError> {
        Ok((self.eval(center)?, self.jacobian(hull)?))
    }
}

type R<T> = Result<T, IntervalError>;

/// Closures as an [`IntervalField`] / [`IntervalMap`]: `Closures { dim, f, df }`.
pub struct Closures<F, J> {
    pub dim: usize,
    pub f: F,
    pub df: J,
}

impl<F: Fn(&[Interval]) -> R<IVec> + Sync, J: Fn(&[Interval]) -> R<IMatrix> + Sync> IntervalField
    for Closures<F, J>
{
    fn dim(&self) -> usize {
        self.dim
    }
    fn eval(&self, x: &[Interval]) -> R<IVec> {
        (self.f)(x)
    }
    fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
        (self.df)(x)
    }
}

impl<F: Fn(&[Interval]) -> R<IVec>, J: Fn(&[Interval]) -> R<IMatrix>> IntervalMap
    for Closures<F, J>
{
    fn eval(&self, x: &[Interval]) -> R<IVec> {
        (self.f)(x)
    }
    fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
        (self.df)(x)
    }
}

/// Closures with a second derivative: `ClosuresD2 { dim, f, df, d2f }`, where
/// `d2f(x, u, v) ∋ D²f(y)[u, v]` (see [`IntervalField::second_derivative`]).
pub struct ClosuresD2<F, J, H> {
    pub dim: usize,
    pub f: F,
    pub df: J,
    pub d2f: H,
}

impl<F, J, H> IntervalField for ClosuresD2<F, J, H>
where
    F: Fn(&[Interval]) -> R<IVec> + Sync,
    J: Fn(&[Interval]) -> R<IMatrix> + Sync,
    H: Fn(&[Interval], &[Interval], &[Interval]) -> R<IVec> + Sync,
{
    fn dim(&self) -> usize {
        self.dim
    }
    fn eval(&self, x: &[Interval]) -> R<IVec> {
        (self.f)(x)
    }
    fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
        (self.df)(x)
    }
    fn second_derivative(&self, x: &[Interval], u: &[Interval], v: &[Interval]) -> Option<R<IVec>> {
        Some((self.d2f)(x, u, v))
    }
}

/// Closures as an [`EventFunction`]: `EventClosures { g, grad }`.
pub struct EventClosures<G, D> {
    pub g: G,
    pub grad: D,
}

impl<G: Fn(&[Interval]) -> R<Interval>, D: Fn(&[Interval]) -> R<IVec>> EventFunction
    for EventClosures<G, D>
{
    fn eval(&self, x: &[Interval]) -> R<Interval> {
        (self.g)(x)
    }
    fn gradient(&self, x: &[Interval]) -> R<IVec> {
        (self.grad)(x)
    }
}

/// Failures of the validated integrator. None of them is a wrong answer: each means no
/// enclosure was produced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlowError {
    #[error(transparent)]
    Interval(#[from] IntervalError),
    /// No a-priori enclosure was found even at the smallest step.
    #[error("no a-priori enclosure at t ≈ {t:e} with h ≥ h_min = {h_min:e}")]
    StepTooSmall { t: f64, h_min: f64 },
    /// [`FlowError::StepTooSmall`] where the field cannot be evaluated on the set's hull
    /// inflated as the a-priori iteration inflates it (the cause of the failure).
    #[error(
        "no a-priori enclosure at t ≈ {t:e} with h ≥ h_min = {h_min:e}: the field fails on \
         the set's hull inflated by 10 %: {cause}"
    )]
    FieldFailsNearHull {
        t: f64,
        h_min: f64,
        cause: IntervalError,
    },
    /// More than `max_steps` steps.
    #[error("{steps} steps reached at t ≈ {t:e}")]
    TooManySteps { t: f64, steps: usize },
    /// The initial box is not strictly before the event surface (`g(Z) < 0` fails).
    #[error("the initial box is not strictly before the event surface: g(Z) = {g}")]
    NotBeforeSurface { g: Interval },
    /// `dg/dt = ∇g·f` over the crossing enclosure is not bounded away from 0.
    #[error("transversality not verified near the surface: dg/dt ∈ {dgdt} at t ≈ {t:e}")]
    NotTransversal { t: f64, dgdt: Interval },
    /// The set could not be brought to the surface so that all of it crosses in one step.
    #[error("the crossing could not be resolved at t ≈ {t:e}: crossing times {times}")]
    EventUnresolved { t: f64, times: Interval },
    /// No event before `t_max`.
    #[error("no event before t_max = {t_max:e}")]
    NoEvent { t_max: f64 },
    /// A float quantity became non-finite.
    #[error("non-finite enclosure at t ≈ {t:e}")]
    NonFinite { t: f64 },
}

/// Step-size control of the validated integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowOptions {
    /// First step size tried.
    pub h_init: f64,
    /// Largest step size (the accuracy knob: the enclosure of a point grows like h² T).
    pub h_max: f64,
    /// Smallest step size before [`FlowError::StepTooSmall`].
    pub h_min: f64,
    /// Step limit.
    pub max_steps: usize,
    /// Give up looking for the event after this time.
    pub t_max: f64,
    /// Reject a step (and halve `h`) when the centre's enclosure after it is wider than this
    /// (the Taylor remainder's share; ∞: accept any step with an a-priori enclosure).
    pub centre_tol: f64,
}

impl Default for FlowOptions {
    fn default() -> Self {
        FlowOptions {
            h_init: 1e-3,
            h_max: 1e-3,
            h_min: 1e-9,
            max_steps: 1_000_000,
            t_max: 100.0,
            centre_tol: f64::INFINITY,
        }
    }
}

/// A set `{x̂ + C r₀ + B r : r₀ ∈ [r₀], r ∈ [r]}` (Lohner's method in the "doubleton"
/// form of CAPD's `C0Rect2Set`): `C r₀` carries the linearised image of the initial box
/// (so the hull of a small box's image is tight), `B r` the accumulated truncation and
/// rounding errors, QR-wrapped.
#[derive(Clone, Debug, PartialEq)]
pub struct LohnerSet {
    pub center: Vec<f64>,
    /// Float matrix acting on the initial box offsets.
    pub c: DMatrix<f64>,
    /// The initial box minus its midpoint (fixed).
    pub r0: IVec,
    /// Float (orthogonal, when QR succeeded) matrix of the error part.
    pub basis: DMatrix<f64>,
    pub r: IVec,
}

impl LohnerSet {
    /// The set `{x̂ + C r₀ + r : r₀ ∈ [r₀], r ∈ [err]}` for a float centre `x̂`, a float
    /// `n × m` matrix `C` and an `m`-box `[r₀]` (e.g. the affine image of a box, with the
    /// error of rounding `C` and `x̂` in `err`).
    pub fn affine(center: Vec<f64>, c: DMatrix<f64>, r0: IVec, err: IVec) -> LohnerSet {
        let n = center.len();
        assert!(
            c.nrows() == n && c.ncols() == r0.len() && err.len() == n,
            "affine set shape"
        );
        LohnerSet {
            center,
            c,
            r0,
            basis: DMatrix::identity(n, n),
            r: err,
        }
    }

    /// The box `z` as `mid(z) + I·(z − mid(z))`.
    pub fn from_box(z: &[Interval]) -> LohnerSet {
        let n = z.len();
        let center = vmid(z);
        let r0 = vsub(z, &vpoint(&center));
        LohnerSet {
            c: DMatrix::identity(n, n),
            r0,
            basis: DMatrix::identity(n, n),
            r: vec![Interval::ZERO; n],
            center,
        }
    }

    pub fn dim(&self) -> usize {
        self.center.len()
    }

    /// The interval hull `x̂ + C [r₀] + B [r]`.
    pub fn hull(&self) -> IVec {
        vadd(
            &vadd(
                &vpoint(&self.center),
                &IMatrix::from_f64(&self.c).mul_vec(&self.r0),
            ),
            &IMatrix::from_f64(&self.basis).mul_vec(&self.r),
        )
    }

    /// `{x − x̂}` as `C r₀ + B r`, multiplied by an interval matrix `a` (row vector etc.).
    fn apply(&self, a: &IMatrix) -> IVec {
        vadd(
            &a.mul(&IMatrix::from_f64(&self.c)).mul_vec(&self.r0),
            &a.mul(&IMatrix::from_f64(&self.basis)).mul_vec(&self.r),
        )
    }

    /// The image set `Y + A (C r₀ + B r)` re-wrapped (see the module doc): `Y` encloses
    /// the image of the centre, `A` the derivative of the map over the hull.
    fn push(&self, y: &[Interval], a: &IMatrix) -> R<LohnerSet> {
        let n = y.len();
        let center = vmid(y);
        let ac = a.mul(&IMatrix::from_f64(&self.c));
        let c_new = ac.mid();
        if !c_new.iter().all(|x| x.is_finite()) {
            return Err(IntervalError::Singular(
                "non-finite C in the Lohner set".into(),
            ));
        }
        let dc = ac.sub(&IMatrix::from_f64(&c_new));
        let err = vadd(&vsub(y, &vpoint(&center)), &dc.mul_vec(&self.r0));
        let ab = a.mul(&IMatrix::from_f64(&self.basis));
        if let Some((q, r)) = Self::wrap_qr(&ab, &self.r, &err) {
            return Ok(LohnerSet {
                center,
                c: c_new,
                r0: self.r0.clone(),
                basis: q,
                r,
            });
        }
        // Box wrapping: B = I, r' = A B r + err.
        Ok(LohnerSet {
            center,
            c: c_new,
            r0: self.r0.clone(),
            basis: DMatrix::identity(n, n),
            r: vadd(&ab.mul_vec(&self.r), &err),
        })
    }

    /// `Q` from the QR factorisation of `mid(AB)` (columns sorted by `‖·‖·rad(r_j)`), and
    /// `r' = (Q⁻¹ A B) r + Q⁻¹ err` with `Q⁻¹` enclosed by the verified inverse.
    pub(crate) fn wrap_qr(
        ab: &IMatrix,
        r: &[Interval],
        err: &[Interval],
    ) -> Option<(DMatrix<f64>, IVec)> {
        let n = r.len();
        let m = ab.mid();
        if !m.iter().all(|x| x.is_finite()) {
            return None;
        }
        let mut order: Vec<usize> = (0..n).collect();
        let score = |j: usize| m.column(j).norm() * (r[j].rad() + 1e-300);
        order.sort_by(|&a, &b| score(b).total_cmp(&score(a)));
        let permuted = DMatrix::from_fn(n, n, |i, j| m[(i, order[j])]);
        let q = permuted.qr().q();
        let qinv = linalg::inverse(&IMatrix::from_f64(&q)).ok()?;
        let rr = vadd(&qinv.mul(ab).mul_vec(r), &qinv.mul_vec(err));
        rr.iter().all(|x| x.is_bounded()).then_some((q, rr))
    }
}

/// Hull width below which a set's a-priori box also serves its centre.
const NARROW: f64 = 1e-6;

/// A box `E ⊇ φ([0, h], x)` for every `x ∈ x0` (Picard iteration with inflation), or `None`.
pub fn apriori<F: IntervalField>(field: &F, x0: &[Interval], h: f64) -> R<Option<IVec>> {
    apriori_on(field, x0, Interval::new(0.0, h))
}

/// A box `E ⊇ φ(τ, x)` for every `τ ∈ tt` and `x ∈ x0`, where `tt ∋ 0` may reach back in
/// time (`x0 + tt·f(E) ⊆ E` proves existence and the enclosure on `tt` both ways, the
/// backward flow being the flow of `−f`), or `None`.
pub fn apriori_on<F: IntervalField>(field: &F, x0: &[Interval], tt: Interval) -> R<Option<IVec>> {
    let f0 = field.eval(x0)?;
    apriori_of(|x| field.eval(x), x0, &f0, tt)
}

/// The Picard iteration of [`apriori_on`] for a rate `rate(X) ⊇ {x' : x ∈ X}` (a field, or a
/// field plus an input's box), started from `x0 + tt·f0`.
pub(crate) fn apriori_of(
    rate: impl Fn(&[Interval]) -> R<IVec>,
    x0: &[Interval],
    f0: &[Interval],
    tt: Interval,
) -> R<Option<IVec>> {
    debug_assert!(tt.contains(0.0));
    let mut e = vadd(x0, &vscale(tt, f0));
    for _ in 0..12 {
        let infl: IVec = e
            .iter()
            .map(|x| x.inflate(0.1 * x.width() + 1e-15 * (1.0 + x.mag())))
            .collect();
        // a field that cannot be evaluated on the candidate (a domain error, a singular
        // matrix) only means no enclosure at this h
        let Ok(f) = rate(&infl) else {
            return Ok(None);
        };
        let cand = vadd(x0, &vscale(tt, &f));
        if vsubset(&cand, &infl) {
            return Ok(Some(cand));
        }
        e = vhull(&infl, &cand);
        if !e.iter().all(|x| x.is_bounded()) {
            return Ok(None);
        }
    }
    Ok(None)
}

/// `W ⊇ {V(s) : s ∈ [0, h]}` for every solution of `V' = M(s) V`, `V(0) = I`, `M(s) ∈ m`.
pub(crate) fn apriori_variational(m: &IMatrix, h: f64) -> Option<IMatrix> {
    apriori_variational_on(m, Interval::new(0.0, h))
}

/// [`apriori_variational`] over a time range `tt ∋ 0` (possibly reaching back).
pub(crate) fn apriori_variational_on(m: &IMatrix, tt: Interval) -> Option<IMatrix> {
    let n = m.rows();
    let id = IMatrix::identity(n);
    let tm = m.scale(tt);
    let mut w = id.add(&tm);
    for _ in 0..12 {
        let infl = IMatrix::from_fn(n, n, |i, j| {
            let x = w[(i, j)];
            x.inflate(0.1 * x.width() + 1e-15 * (1.0 + x.mag()))
        });
        let cand = id.add(&tm.mul(&infl));
        let ok = (0..n).all(|i| (0..n).all(|j| cand[(i, j)].subset(infl[(i, j)])));
        if ok {
            return Some(cand);
        }
        w = IMatrix::from_fn(n, n, |i, j| infl[(i, j)].hull(cand[(i, j)]));
        if !(0..n).all(|i| (0..n).all(|j| w[(i, j)].is_bounded())) {
            return None;
        }
    }
    None
}

/// `φ(τ, x)`, with `e` an a-priori box of the trajectory from `x` over the times between 0 and
/// every `τ ∈ tau` (τ of either sign: the Lagrange remainders hold with `ξ` between 0 and τ):
/// with `D²f` available,
/// `x + τ f(x) + τ²/2 · Df(x) f(x) + τ³/6 · (D²f(e)[f(e), f(e)] + Df(e) Df(e) f(e))`
/// (the third derivative is `D²f[f, f] + Df Df f`), else `x + τ f(x) + τ²/2 · Df(e) f(e)`.
fn taylor_point<F: IntervalField>(
    field: &F,
    x: &[Interval],
    tau: Interval,
    e: &[Interval],
) -> R<IVec> {
    Ok(taylor_point_rem(field, x, tau, e)?.0)
}

/// [`taylor_point`] and the width of its remainder term (the part of the error a smaller
/// step reduces).
fn taylor_point_rem<F: IntervalField>(
    field: &F,
    x: &[Interval],
    tau: Interval,
    e: &[Interval],
) -> R<(IVec, f64)> {
    let order = field.taylor_order();
    if order >= 2
        && let (Some(cx), Some(ce)) =
            rayon::join(|| field.taylor(x, order - 1), || field.taylor(e, order))
    {
        // Σ_{k<K} x_k(x) τ^k + x_K(e) τ^K, by Horner
        let (cx, ce) = (cx?, ce?);
        let rem = vwidth(&vscale(tau.powi(order as i32)?, &ce[order]));
        let mut acc = ce[order].clone();
        for k in (0..order).rev() {
            acc = vadd(&cx[k], &vscale(tau, &acc));
        }
        return Ok((acc, rem));
    }
    let fx = field.eval(x)?;
    let fe = field.eval(e)?;
    let dfe = field.jacobian(e)?;
    let half_t2 = tau.sqr() * 0.5;
    let base = vadd(x, &vscale(tau, &fx));
    match field.second_derivative(e, &fe, &fe) {
        Some(d2) => {
            let d2 = d2?;
            let ddx = field.jacobian(x)?.mul_vec(&fx);
            let dddx = vadd(&d2, &dfe.mul_vec(&dfe.mul_vec(&fe)));
            let t3_6 = tau.powi(3)?.checked_div(Interval::point(6.0))?;
            let rem = vscale(t3_6, &dddx);
            Ok((
                vadd(&vadd(&base, &vscale(half_t2, &ddx)), &rem),
                vwidth(&rem),
            ))
        }
        None => {
            let rem = vscale(half_t2, &dfe.mul_vec(&fe));
            Ok((vadd(&base, &rem), vwidth(&rem)))
        }
    }
}

/// An interval matrix containing `Dφ(τ, y)` for all `τ ∈ tau ⊆ tt`, `y ∈ hull`, where
/// `e ⊇ φ(tt, hull)` and `w ⊇ Dφ(tt, hull)` for a time range `tt ∋ 0` (`[0, h]`, or a window
/// `[−Δ, Δ]`: the Taylor remainders hold for either sign of τ). With `D²f` available (order 2):
/// `I + τ Df(hull) + τ²/2 · (D²f(e)[f(e), W] + Df(e) Df(e) W)` (`V'' = D²f[f, V] + Df Df V`),
/// else `I + τ · Df(e) W` (`V' = Df V`).
pub(crate) fn flow_jacobian<F: IntervalField>(
    field: &F,
    hull: &[Interval],
    e: &[Interval],
    m_e: &IMatrix,
    w: &IMatrix,
    tau: Interval,
) -> R<IMatrix> {
    let n = hull.len();
    let id = IMatrix::identity(n);
    let fe = field.eval(e)?;
    let mut d2 = IMatrix::zeros(n, n);
    for k in 0..n {
        match field.second_derivative(e, &fe, &w.col(k)) {
            Some(col) => {
                let col = col?;
                for i in 0..n {
                    d2[(i, k)] = col[i];
                }
            }
            None => return Ok(id.add(&m_e.mul(w).scale(tau))),
        }
    }
    let vdd = d2.add(&m_e.mul(&m_e.mul(w)));
    let m_hull = field.jacobian(hull)?;
    Ok(id.add(&m_hull.scale(tau)).add(&vdd.scale(tau.sqr() * 0.5)))
}

/// `J ∋ Dφ(h, y)` for every `y ∈ hull`, given `e ⊇ φ([0, h], hull)`: the Taylor Jacobian of
/// §4b/§4c when the field has one, else [`flow_jacobian`]; `None` when the variational
/// equation has no a-priori enclosure at this `h`.
pub(crate) fn step_jacobian<F: IntervalField>(
    field: &F,
    hull: &[Interval],
    e: &[Interval],
    h: f64,
) -> R<Option<IMatrix>> {
    let m = field.jacobian(e)?;
    let Some(w) = apriori_variational(&m, h) else {
        return Ok(None);
    };
    if let Some(j) = field.taylor_jacobian(hull, e, &w, h) {
        return j.map(Some);
    }
    flow_jacobian(field, hull, e, &m, &w, Interval::point(h)).map(Some)
}

/// One step of size `h`: the new set, the Jacobian enclosure `J ∋ Dφ(h, y)` (y ∈ hull X) and
/// the a-priori box `E ⊇ φ([0, h], hull X)`, or `None` if no a-priori enclosure exists at this
/// `h`.
fn lohner_step<F: IntervalField>(
    field: &F,
    set: &LohnerSet,
    h: f64,
    known_e: Option<IVec>,
    tol: f64,
) -> R<Option<(LohnerSet, IMatrix, IVec)>> {
    let hull = set.hull();
    let e = match known_e {
        Some(e) => e,
        None => match apriori(field, &hull, h)? {
            Some(e) => e,
            None => return Ok(None),
        },
    };
    let xc = vpoint(&set.center);
    // x̂ ∈ hull X, so E ⊇ φ([0, h], x̂) too: for a narrow set, skip the centre's own a-priori
    // box (it would be nearly the same)
    let ec = if vwidth(&hull) <= NARROW {
        e.clone()
    } else {
        match apriori(field, &xc, h)? {
            Some(ec) => ec,
            None => return Ok(None),
        }
    };
    let hi = Interval::point(h);
    // the centre's image and the Jacobian enclosure are independent: evaluate them in parallel
    // (pure functions, so the result does not depend on the schedule)
    let (centre, jac) = rayon::join(
        || taylor_point_rem(field, &xc, hi, &ec),
        || step_jacobian(field, &hull, &e, h),
    );
    let (y, rem) = centre?;
    if rem > tol {
        return Ok(None);
    }
    let Some(j) = jac? else {
        return Ok(None);
    };
    Ok(Some((set.push(&y, &j)?, j, e)))
}

/// Enclosure of the flow of a box over `[0, t_end]` (no events), with the accumulated
/// Jacobian enclosure. Steps are `min(h_max, remaining)`; dyadic `h_max` and `t_end` keep
/// the step times exact.
pub fn integrate<F: IntervalField>(
    field: &F,
    z: &[Interval],
    t_end: f64,
    opts: &FlowOptions,
) -> Result<(LohnerSet, IMatrix, Interval), FlowError> {
    integrate_set(field, LohnerSet::from_box(z), t_end, opts)
}

/// [`integrate`] from a given set (the Jacobian is that of the flow, from the identity).
pub fn integrate_set<F: IntervalField>(
    field: &F,
    set: LohnerSet,
    t_end: f64,
    opts: &FlowOptions,
) -> Result<(LohnerSet, IMatrix, Interval), FlowError> {
    let mut jac = IMatrix::identity(set.dim());
    let mut set = set;
    let mut t = Interval::ZERO;
    let mut h = opts.h_init.min(opts.h_max);
    let mut steps = 0;
    while t.lo() < t_end {
        steps += 1;
        if steps > opts.max_steps {
            return Err(FlowError::TooManySteps { t: t.mid(), steps });
        }
        let hh = h.min(t_end - t.mid());
        match lohner_step(field, &set, hh, None, opts.centre_tol)? {
            Some((s, j, _)) => {
                set = s;
                jac = j.mul(&jac);
                t += Interval::point(hh);
                h = (2.0 * h).min(opts.h_max);
                if t.mid() >= t_end {
                    break;
                }
            }
            None => {
                halve(&mut h, t, opts)?;
            }
        }
    }
    Ok((set, jac, t))
}

/// Halve a rejected step size, failing below `h_min`.
pub(crate) fn halve(h: &mut f64, t: Interval, opts: &FlowOptions) -> Result<(), FlowError> {
    *h *= 0.5;
    if *h < opts.h_min {
        return Err(FlowError::StepTooSmall {
            t: t.mid(),
            h_min: opts.h_min,
        });
    }
    Ok(())
}

/// The enclosure of a stride `P(Z)`.
#[derive(Clone, Debug)]
pub struct StrideEnclosure {
    /// `P(Z)` in Lohner form (after the reset).
    pub set: LohnerSet,
    /// Its interval hull.
    pub hull: IVec,
    /// The hull of the states on the event surface, before the reset.
    pub pre_reset: IVec,
    /// Contains `DP(z)` for every `z ∈ Z`.
    pub jacobian: IMatrix,
    /// Contains the event time of every trajectory from `Z` (in the field's independent
    /// variable).
    pub time: Interval,
    /// Contains the elapsed time to the event of every trajectory from `Z`: `time` itself, or,
    /// for a reparametrised field ([`IntervalField::clock_rate`]), `∫ dt/ds`.
    pub elapsed: Interval,
    /// Contains `dg/dt` at the crossing of every trajectory.
    pub dgdt: Interval,
    /// Validated steps taken (including the event step).
    pub steps: usize,
    /// The crossing was made from a set straddling the surface ([`try_straddling`]), not in
    /// one event step from a set wholly before it.
    pub straddled: bool,
}

/// What [`try_event`] found.
enum EventTry {
    /// All of the set crosses within the step: post-event set, `DP` factor, times.
    Done(Box<(LohnerSet, IMatrix, Interval, Interval, IVec)>),
    /// Not transversal on the a-priori box of this step.
    NotTransversal(Interval),
    /// Transversal, but the crossing times `T` are not all `≤ H`.
    NotAll(Interval),
    /// No a-priori enclosure for this `H`.
    NoApriori,
    /// The hull of the set is not strictly before the surface (`g(hull) = …`).
    Straddles(Interval),
}

fn try_event<F: IntervalField, G: EventFunction>(
    field: &F,
    event: &G,
    set: &LohnerSet,
    big_h: f64,
) -> R<EventTry> {
    let hull = set.hull();
    let gx = event.eval(&hull)?;
    if gx.hi() >= 0.0 {
        return Ok(EventTry::Straddles(gx));
    }
    let Some(mut e) = apriori(field, &hull, big_h)? else {
        return Ok(EventTry::NoApriori);
    };
    let mut dgdt = vdot(&event.gradient(&e)?, &field.eval(&e)?);
    if dgdt.lo() <= 0.0 {
        return Ok(EventTry::NotTransversal(dgdt));
    }
    let t_all = (-gx).checked_div(dgdt)?;
    if t_all.hi() > big_h {
        return Ok(EventTry::NotAll(t_all));
    }
    // Every trajectory crosses once in T ⊆ [0, T.hi]: tighten on [0, T.hi].
    let mut h_eff = t_all.hi();
    let mut t_cross = t_all
        .intersect(Interval::new(0.0, big_h))
        .expect("T ⊆ [0, H]");
    if let Some(e2) = apriori(field, &hull, h_eff)? {
        let d2 = vdot(&event.gradient(&e2)?, &field.eval(&e2)?);
        if d2.lo() > 0.0 {
            let d2 = d2.intersect(dgdt).unwrap_or(d2);
            e = e2;
            dgdt = d2;
            t_cross = (-gx)
                .checked_div(dgdt)?
                .intersect(t_cross)
                .expect("both contain the crossing times");
        }
    }
    h_eff = h_eff.max(t_cross.hi());
    cross_in_window(
        field,
        event,
        set,
        &hull,
        e,
        dgdt,
        t_cross,
        Interval::new(0.0, h_eff),
    )
}

/// The event map on a set whose every crossing time lies in `t_cross ⊆ window` (`window ∋ 0`,
/// times relative to the set's), with `e ⊇ φ(window, hull)` and `dgdt ⊆ ∇g(e)·f(e)`,
/// `dgdt > 0` (so each trajectory crosses exactly once in the window).
#[allow(clippy::too_many_arguments)]
fn cross_in_window<F: IntervalField, G: EventFunction>(
    field: &F,
    event: &G,
    set: &LohnerSet,
    hull: &[Interval],
    e: IVec,
    dgdt: Interval,
    t_cross: Interval,
    window: Interval,
) -> R<EventTry> {
    // The centre: crossing time T̂ by interval Newton on τ ↦ g(φ(τ, x̂)).
    let xc = vpoint(&set.center);
    let ec = apriori_on(field, &xc, window)?.unwrap_or_else(|| e.clone());
    let dc = vdot(&event.gradient(&ec)?, &field.eval(&ec)?)
        .intersect(dgdt)
        .unwrap_or(dgdt);
    let gc = event.eval(&xc)?;
    let mut tc = (-gc).checked_div(dc)?.intersect(t_cross).unwrap_or(t_cross);
    for _ in 0..4 {
        let tm = Interval::point(tc.mid());
        let phi_m = taylor_point(field, &xc, tm, &ec)?;
        let g_m = event.eval(&phi_m)?;
        let next = tm - g_m.checked_div(dc)?;
        match next.intersect(tc) {
            Some(n) if n != tc => tc = n,
            Some(_) => break,
            None => break, // cannot happen in exact arithmetic; keep tc (still valid)
        }
    }
    let y = taylor_point(field, &xc, tc, &ec)?;
    // Derivative of the event map over the hull: (I − f ∇gᵀ / D)(I + T·Df(E)·W).
    let n = set.dim();
    let m = field.jacobian(&e)?;
    let Some(w) = apriori_variational_on(&m, window) else {
        return Ok(EventTry::NoApriori);
    };
    let j_t = flow_jacobian(field, hull, &e, &m, &w, t_cross)?;
    // The states at the crossing: φ(T, hull) ⊆ hull + T f(hull) + T²/2 · Df(E) f(E), ∩ E.
    let fe_all = field.eval(&e)?;
    let cross = vadd(
        &vadd(hull, &vscale(t_cross, &field.eval(hull)?)),
        &vscale(t_cross.sqr() * 0.5, &m.mul_vec(&fe_all)),
    );
    let cross = linalg::vintersect(&cross, &e).unwrap_or_else(|| e.clone());
    let fe = field.eval(&cross)?;
    let ge = event.gradient(&cross)?;
    let d_cross = vdot(&ge, &fe).intersect(dgdt).unwrap_or(dgdt);
    let mut proj = IMatrix::identity(n);
    for i in 0..n {
        for k in 0..n {
            proj[(i, k)] -= (fe[i] * ge[k]).checked_div(d_cross)?;
        }
    }
    let dp = proj.mul(&j_t);
    let out = set.push(&y, &dp)?;
    // Crossing times in mean-value form: τ(x) ∈ T̂ − (∇g(E)ᵀ J_T / D)(x − x̂).
    let mut dtau = IMatrix::zeros(1, n);
    for k in 0..n {
        let col: IVec = (0..n).map(|i| j_t[(i, k)]).collect();
        dtau[(0, k)] = -vdot(&ge, &col).checked_div(d_cross)?;
    }
    let t_mv = tc + set.apply(&dtau)[0];
    let t_all = t_mv.intersect(t_cross).unwrap_or(t_cross);
    Ok(EventTry::Done(Box::new((out, dp, t_all, d_cross, e))))
}

/// The event map on a set that straddles the surface, at a time `t*` near the centre's
/// crossing: every trajectory crosses once within `[−Δ, Δ]` of `t*` if `g` is increasing
/// along trajectories on `E ⊇ φ([−Δ, Δ], hull)` (`∇g(E)·f(E) > 0`) and
/// `−g(set)/∇g(E)·f(E) ⊆ [−Δ, Δ]`. (That no trajectory crossed before `t* − Δ` is the
/// caller's part: `g` was increasing on every earlier step whose a-priori box met `g ≥ 0`.)
fn try_straddling<F: IntervalField, G: EventFunction>(
    field: &F,
    event: &G,
    set: &LohnerSet,
) -> R<EventTry> {
    let hull = set.hull();
    let xc = vpoint(&set.center);
    // g over the set in mean-value form (tighter than g(hull) for a thin, tilted set)
    let grad = event.gradient(&hull)?;
    let row = IMatrix::from_fn(1, grad.len(), |_, k| grad[k]);
    let g_hull = event.eval(&hull)?;
    let g_set = (event.eval(&xc)? + set.apply(&row)[0])
        .intersect(g_hull)
        .unwrap_or(g_hull);
    let d_est = vdot(&event.gradient(&xc)?, &field.eval(&xc)?).mid();
    if d_est.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Ok(EventTry::NotTransversal(Interval::point(d_est)));
    }
    let mut delta = 1.05 * g_set.mag() / d_est + 1e-12;
    for _ in 0..10 {
        let window = Interval::new(-delta, delta);
        let Some(e) = apriori_on(field, &hull, window)? else {
            return Ok(EventTry::NoApriori);
        };
        let dgdt = vdot(&event.gradient(&e)?, &field.eval(&e)?);
        if dgdt.lo() <= 0.0 {
            return Ok(EventTry::NotTransversal(dgdt));
        }
        let t_cross = (-g_set).checked_div(dgdt)?;
        if t_cross.subset(window) {
            return cross_in_window(field, event, set, &hull, e, dgdt, t_cross, window);
        }
        delta = 1.05 * t_cross.mag();
    }
    Ok(EventTry::NotAll(Interval::new(-delta, delta)))
}

/// A float estimate of the centre's crossing time (relative, up to about `1.5·guess.hi`): the
/// centre's trajectory by Taylor steps of at most `h` (midpoints), then Newton on
/// `s ↦ g(φ(s, x̂))` within the step that crosses. Only the estimate is used: the crossing
/// itself is proved by [`try_straddling`].
fn centre_crossing<F: IntervalField, G: EventFunction>(
    field: &F,
    event: &G,
    set: &LohnerSet,
    guess: Interval,
    h: f64,
) -> R<Option<f64>> {
    let s_max = 1.5 * guess.hi();
    let mut x = set.center.clone();
    let mut s = 0.0;
    let mut hs = h;
    while s <= s_max {
        let xi = vpoint(&x);
        let Some(e) = apriori(field, &xi, hs)? else {
            hs *= 0.5;
            if hs < 1e-12 {
                return Ok(None);
            }
            continue;
        };
        let x1 = taylor_point(field, &xi, Interval::point(hs), &e)?;
        if event.eval(&x1)?.mid() < 0.0 {
            x = vmid(&x1);
            s += hs;
            continue;
        }
        // the crossing is within this step: Newton from the step's start
        let mut l = (-event.eval(&xi)?.mid()
            / vdot(&event.gradient(&xi)?, &field.eval(&xi)?).mid())
        .clamp(0.0, hs);
        for _ in 0..8 {
            let phi = taylor_point(field, &xi, Interval::point(l), &e)?;
            let dl =
                event.eval(&phi)?.mid() / vdot(&event.gradient(&phi)?, &field.eval(&phi)?).mid();
            if !dl.is_finite() {
                return Ok(None);
            }
            l = (l - dl).clamp(0.0, hs);
            if dl.abs() < 1e-15 {
                break;
            }
        }
        return Ok(Some(s + l));
    }
    Ok(None)
}

/// Enclose the stride map `P = Δ ∘ (flow until g = 0)` over the box `z`.
///
/// `g(z) < 0` is required on all of `z`; the event is the first upward crossing of
/// `g = 0`. Returns the enclosure of `P(z)`, its Jacobian enclosure, and the crossing
/// time enclosure.
pub fn stride<F: IntervalField, G: EventFunction, D: IntervalMap>(
    field: &F,
    event: &G,
    reset: &D,
    z: &[Interval],
    opts: &FlowOptions,
) -> Result<StrideEnclosure, FlowError> {
    stride_set(field, event, reset, LohnerSet::from_box(z), opts)
}

/// [`stride`] from a set in Lohner form (e.g. the output of an earlier stride, so that a
/// composite map keeps the linear dependence on the first box). The returned `jacobian`
/// contains the derivative with respect to the set's state (not its `r₀` coordinates).
pub fn stride_set<F: IntervalField, G: EventFunction, D: IntervalMap>(
    field: &F,
    event: &G,
    reset: &D,
    mut set: LohnerSet,
    opts: &FlowOptions,
) -> Result<StrideEnclosure, FlowError> {
    let n = set.dim();
    if field.dim() != n {
        return Err(
            IntervalError::Dimension(format!("field dim {} vs set {}", field.dim(), n)).into(),
        );
    }
    let g0 = event.eval(&set.hull())?;
    if g0.hi() >= 0.0 {
        return Err(FlowError::NotBeforeSurface { g: g0 });
    }
    let mut jac = IMatrix::identity(n);
    let mut t = Interval::ZERO;
    let mut el = Interval::ZERO;
    let mut h = opts.h_init.min(opts.h_max);
    let mut steps = 0usize;
    loop {
        steps += 1;
        if steps > opts.max_steps {
            return Err(FlowError::TooManySteps { t: t.mid(), steps });
        }
        if t.lo() > opts.t_max {
            return Err(FlowError::NoEvent { t_max: opts.t_max });
        }
        let hull = set.hull();
        if !hull.iter().all(|x| x.is_bounded()) {
            return Err(FlowError::NonFinite { t: t.mid() });
        }
        let Some(e) = apriori(field, &hull, h)? else {
            halve(&mut h, t, opts)?;
            continue;
        };
        let ge = event.eval(&e)?;
        let advance = |s: f64,
                       known: Option<IVec>,
                       set: &mut LohnerSet,
                       jac: &mut IMatrix,
                       t: &mut Interval,
                       el: &mut Interval|
         -> R<bool> {
            match lohner_step(field, set, s, known, opts.centre_tol)? {
                Some((ns, j, e)) => {
                    *set = ns;
                    *jac = j.mul(jac);
                    *t += Interval::point(s);
                    *el += elapsed_over(field, &e, Interval::point(s))?;
                    Ok(true)
                }
                None => Ok(false),
            }
        };
        if ge.hi() < 0.0 {
            // No trajectory reaches the surface during [0, h].
            if !advance(h, Some(e), &mut set, &mut jac, &mut t, &mut el)? {
                h *= 0.5;
                continue;
            }
            h = (2.0 * h).min(opts.h_max);
            continue;
        }
        match try_event(field, event, &set, h)? {
            EventTry::Done(b) => {
                let (ev, dp, tc, dgdt, e) = *b;
                let elapsed = el + elapsed_over(field, &e, tc)?;
                return finish(reset, ev, dp.mul(&jac), t + tc, elapsed, dgdt, steps);
            }
            EventTry::NotTransversal(d) => {
                h *= 0.5;
                if h < opts.h_min {
                    return Err(FlowError::NotTransversal {
                        t: t.mid(),
                        dgdt: d,
                    });
                }
            }
            EventTry::Straddles(g) => {
                return Err(FlowError::EventUnresolved {
                    t: t.mid(),
                    times: g,
                });
            }
            EventTry::NoApriori => {
                halve(&mut h, t, opts)?;
            }
            EventTry::NotAll(times) => {
                // Try one event step long enough for all crossings.
                let big = (times.hi() * 1.01).max(h);
                if let EventTry::Done(b) = try_event(field, event, &set, big)? {
                    let (ev, dp, tc, dgdt, e) = *b;
                    let elapsed = el + elapsed_over(field, &e, tc)?;
                    return finish(reset, ev, dp.mul(&jac), t + tc, elapsed, dgdt, steps);
                }
                // Otherwise move towards the surface, keeping all of the set before it; when the
                // crossing times spread over more than that can reach (a wide box), cross from
                // a straddling set instead.
                let s = (0.5 * times.lo()).min(h);
                let spread = times.hi() - times.lo();
                let mut trial = set.clone();
                let mut tj = jac.clone();
                let mut tt = t;
                let mut tel = el;
                if s < opts.h_min
                    || spread >= times.lo()
                    || !advance(s, None, &mut trial, &mut tj, &mut tt, &mut tel)?
                    || event.eval(&trial.hull())?.hi() >= 0.0
                {
                    let (ev, dp, tc, elapsed, dgdt) =
                        straddle(field, event, set, jac, (t, el), h, times, opts, &mut steps)?;
                    return finish(reset, ev, dp, tc, elapsed, dgdt, steps).map(|enc| {
                        StrideEnclosure {
                            straddled: true,
                            ..enc
                        }
                    });
                }
                set = trial;
                jac = tj;
                t = tt;
                el = tel;
                h = s.max(opts.h_min);
            }
        }
    }
}

/// Bring a set whose crossing times `times` (relative) spread widely to the centre's crossing
/// time `t*` with ordinary steps, past the surface for the early part of the set (assumption
/// A3: the field extends smoothly there), then cross by [`try_straddling`]. Every step whose
/// a-priori box meets `g ≥ 0` must have `∇g·f > 0` on it, so that no trajectory touches the
/// surface before its one crossing near `t*`. Returns the event set, the accumulated
/// Jacobian, the crossing times, the elapsed times and `dg/dt` at the crossing.
#[allow(clippy::too_many_arguments)]
fn straddle<F: IntervalField, G: EventFunction>(
    field: &F,
    event: &G,
    mut set: LohnerSet,
    mut jac: IMatrix,
    (mut t, mut el): (Interval, Interval),
    h0: f64,
    times: Interval,
    opts: &FlowOptions,
    steps: &mut usize,
) -> Result<(LohnerSet, IMatrix, Interval, Interval, Interval), FlowError> {
    let unresolved = |t: Interval| FlowError::EventUnresolved { t: t.mid(), times };
    let Some(s_c) = centre_crossing(field, event, &set, times, h0.max(opts.h_min))? else {
        return Err(unresolved(t));
    };
    let mut remaining = s_c;
    let mut h = h0.max(opts.h_min);
    while remaining > 0.0 {
        *steps += 1;
        if *steps > opts.max_steps {
            return Err(FlowError::TooManySteps {
                t: t.mid(),
                steps: *steps,
            });
        }
        let s = h.min(remaining);
        let hull = set.hull();
        let stepped = match apriori(field, &hull, s)? {
            Some(e) => {
                let ge = event.eval(&e)?;
                let monotone =
                    ge.hi() < 0.0 || vdot(&event.gradient(&e)?, &field.eval(&e)?).lo() > 0.0;
                if monotone {
                    lohner_step(field, &set, s, Some(e), opts.centre_tol)?
                } else {
                    None
                }
            }
            None => None,
        };
        match stepped {
            Some((ns, j, e)) => {
                set = ns;
                jac = j.mul(&jac);
                t += Interval::point(s);
                el += elapsed_over(field, &e, Interval::point(s))?;
                remaining -= s;
                h = (2.0 * h).min(opts.h_max);
            }
            None => {
                halve(&mut h, t, opts)?;
            }
        }
    }
    *steps += 1;
    match try_straddling(field, event, &set)? {
        EventTry::Done(b) => {
            let (ev, dp, tc, dgdt, e) = *b;
            let elapsed = el + elapsed_over(field, &e, tc)?;
            Ok((ev, dp.mul(&jac), t + tc, elapsed, dgdt))
        }
        EventTry::NotTransversal(d) => Err(FlowError::NotTransversal {
            t: t.mid(),
            dgdt: d,
        }),
        EventTry::NotAll(w) => Err(FlowError::EventUnresolved {
            t: t.mid(),
            times: w,
        }),
        EventTry::NoApriori | EventTry::Straddles(_) => Err(unresolved(t)),
    }
}

/// Mean-value bound of a fit residual over a box `z` with centre `zc`:
/// for every `z ∈ Z`, `P(z) − p(z) ∈ (P(zc) − p(zc)) + (DP(Z) − Dp(Z))·(Z − zc)`, where
/// `p_true_c ∋ P(zc)` (e.g. [`stride`] of the point box), `p_fit_c ∋ p(zc)`, `jac_true ∋ DP(z)`
/// and `jac_fit ∋ Dp(z)` for all `z ∈ Z`.
pub fn mean_value_residual(
    p_true_c: &[Interval],
    p_fit_c: &[Interval],
    jac_true: &IMatrix,
    jac_fit: &IMatrix,
    z: &[Interval],
    zc: &[f64],
) -> IVec {
    let d = jac_true.sub(jac_fit);
    vadd(&vsub(p_true_c, p_fit_c), &d.mul_vec(&vsub(z, &vpoint(zc))))
}

fn finish<D: IntervalMap>(
    reset: &D,
    ev: LohnerSet,
    jac: IMatrix,
    time: Interval,
    elapsed: Interval,
    dgdt: Interval,
    steps: usize,
) -> Result<StrideEnclosure, FlowError> {
    let pre = ev.hull();
    let xc = vpoint(&ev.center);
    let (y, dr) = reset.affine(&xc, &pre)?;
    let set = ev.push(&y, &dr)?;
    let hull = set.hull();
    if !hull.iter().all(|x| x.is_bounded()) || vwidth(&hull).is_nan() {
        return Err(FlowError::NonFinite { t: time.mid() });
    }
    Ok(StrideEnclosure {
        set,
        hull,
        pre_reset: pre,
        jacobian: dr.mul(&jac),
        time,
        elapsed,
        dgdt,
        steps,
        straddled: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic oscillator x' = v, v' = −x: φ(t) is a rotation.
    fn oscillator() -> impl IntervalField {
        Closures {
            dim: 2,
            f: |x: &[Interval]| Ok(vec![x[1], -x[0]]),
            df: |_x: &[Interval]| {
                let mut m = IMatrix::zeros(2, 2);
                m[(0, 1)] = Interval::ONE;
                m[(1, 0)] = -Interval::ONE;
                Ok(m)
            },
        }
    }

    #[test]
    fn apriori_box_contains_the_flow() {
        let f = oscillator();
        let x0 = vec![Interval::new(0.9, 1.1), Interval::new(-0.1, 0.1)];
        let e = apriori(&f, &x0, 0.1).unwrap().expect("small step");
        for k in 0..=10 {
            let t = 0.01 * k as f64;
            for (a, b) in [(0.9, -0.1), (1.1, 0.1), (0.9, 0.1), (1.1, -0.1)] {
                let x = a * t.cos() + b * t.sin();
                let v = -a * t.sin() + b * t.cos();
                assert!(linalg::vcontains(&e, &[x, v]), "{e:?} ∌ ({x}, {v}) at {t}");
            }
        }
        // A step far beyond the radius of convergence of Picard iteration fails.
        assert!(apriori(&f, &x0, 5.0).unwrap().is_none());
    }

    #[test]
    fn rotation_over_one_unit_contains_exact_and_is_tight() {
        let f = oscillator();
        let w = 1e-3;
        let z = vec![Interval::centered(1.0, w), Interval::centered(0.0, w)];
        let opts = FlowOptions {
            h_init: 1.0 / 512.0,
            h_max: 1.0 / 512.0,
            ..FlowOptions::default()
        };
        let (set, jac, t) = integrate(&f, &z, 1.0, &opts).unwrap();
        assert_eq!(t, Interval::ONE, "dyadic steps sum exactly");
        let hull = set.hull();
        let (c, s) = (1f64.cos(), 1f64.sin());
        for (a, b) in [
            (1.0 - w, -w),
            (1.0 + w, w),
            (1.0 - w, w),
            (1.0 + w, -w),
            (1.0, 0.0),
        ] {
            assert!(linalg::vcontains(&hull, &[a * c + b * s, -a * s + b * c]));
        }
        // Exact image of the square: a rotated square, hull width 2w(|c| + |s|) = 2.764e-3.
        // Measured: 2.7705e-3, ratio 1.0025 (the first-order Jacobian enclosure costs
        // O(h) relative width over a unit time).
        let exact = 2.0 * w * (c.abs() + s.abs());
        let width = vwidth(&hull);
        assert!(width <= exact * 1.005, "width {width} vs exact {exact}");
        let rot = DMatrix::from_row_slice(2, 2, &[c, s, -s, c]);
        assert!(jac.contains(&rot));
        assert!(jac.width() < 1e-2);
    }
}
