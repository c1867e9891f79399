//! Lohner's method with a Taylor-model centre (`proofs/validated-numerics.md` §10): the set
//! `{P(ζ) + B r : ζ ∈ [−1, 1]², r ∈ [r]}`, `P` a vector of degree-`K` bivariate Taylor models
//! ([`Tm`]) with point coefficients, `B r` the accumulated errors, QR-wrapped as in
//! [`LohnerSet`](super::flow::LohnerSet). The affine set `x̂ + C r₀ + B r` is the case `K = 1`;
//! a larger `K` keeps the image's curvature in `P` instead of folding an `O(r²)` term into
//! `B r` at every step.
//!
//! One step of size `h`: the a-priori box `E ⊇ φ([0, h], X)` of the hull `X`; the polynomial
//! part by the Taylor series in time run on the models, `Σ_{k<K_t} x_k(P(ζ)) h^k`, plus the
//! Lagrange term `x_{K_t}(E) h^{K_t}`; the error part by `J B r` with `J ∋ Dφ(h, y)` over the
//! hull (the same Jacobian enclosure as the affine step); every interval width (the models'
//! remainders, their coefficients' widths, the Lagrange term) moves into `B r`.
//!
//! A field with an input ([`IntervalField::input_term`]: `x' ∈ f(x) + W(x)`) adds, at every
//! step, a box `[−b, b]` on the components the input reaches ([`input_deviation`]): the
//! distance after `h` between any solution of the inclusion and the input-free solution from
//! the same point (`proofs/validated-numerics.md` §14).

use super::flow::{
    FlowError, FlowOptions, IntervalField, LohnerSet, apriori, elapsed_over, halve, step_jacobian,
};
use super::linalg::{IMatrix, IVec, vadd};
use super::tm::Tm;
use super::{Interval, IntervalError};
use nalgebra::DMatrix;

type R<T> = Result<T, IntervalError>;

/// A set in Taylor-model Lohner form (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct TmSet<const K: usize> {
    /// The polynomial part: point coefficients, zero remainders.
    pub p: Vec<Tm<K>>,
    /// Float (orthogonal, when QR succeeded) matrix of the error part.
    pub basis: DMatrix<f64>,
    pub r: IVec,
}

impl<const K: usize> TmSet<K> {
    /// The set `{x : x_i ∈ p_i(ζ)}` of models with interval coefficients or remainders: their
    /// widths move into the error part (`B = I`).
    pub fn from_models(p: &[Tm<K>]) -> Self {
        let n = p.len();
        let (p, r): (Vec<_>, Vec<_>) = p.iter().map(split).unzip();
        TmSet {
            p,
            basis: DMatrix::identity(n, n),
            r,
        }
    }

    pub fn dim(&self) -> usize {
        self.p.len()
    }

    /// The error part `B [r]`, hulled with 0.
    fn error_box(&self) -> IVec {
        IMatrix::from_f64(&self.basis)
            .mul_vec(&self.r)
            .iter()
            .map(|e| e.hull(Interval::ZERO))
            .collect()
    }

    /// An interval box containing the set.
    pub fn hull(&self) -> IVec {
        let b: IVec = self.p.iter().map(|t| t.bound()).collect();
        vadd(&b, &self.error_box())
    }

    /// The enclosure of the image of the initial point `ζ`.
    /// The set as models alone: `P_i` with the error part's enclosure `(B r)_i` as remainder
    /// (the correlation between the coordinates' errors is dropped).
    pub fn models(&self) -> Vec<Tm<K>> {
        self.p
            .iter()
            .zip(self.error_box())
            .map(|(p, e)| {
                let mut t = *p;
                t.rem += e;
                t
            })
            .collect()
    }

    pub fn at(&self, zeta: [f64; 2]) -> IVec {
        let b: IVec = self.p.iter().map(|t| t.eval(zeta)).collect();
        vadd(&b, &self.error_box())
    }
}

/// `T = P + w` with `P` of point coefficients and `w` an interval holding the widths of `T`'s
/// coefficients over the box (each `(c − mid c)·range(ζ^α)`) and its remainder.
pub(crate) fn split<const K: usize>(t: &Tm<K>) -> (Tm<K>, Interval) {
    let s = t.sweep();
    let c0 = s.c[0];
    let m = Interval::point(c0.mid());
    let mut p = s;
    p.c[0] = m;
    p.rem = Interval::ZERO;
    (p, s.rem + (c0 - m))
}

/// A box `V ⊇ x(s)` for every `s ∈ [0, h]` and every solution of the inclusion
/// `x' ∈ f(x) + W(x)` from `x(0) ∈ x0` (Picard: `x0 + [0, h]·(f(V) + W(V)) ⊆ V`), or `None`.
fn apriori_with_input<F: IntervalField>(
    field: &F,
    x0: &[Interval],
    w0: &[Interval],
    h: f64,
) -> R<Option<IVec>> {
    let rate = |x: &[Interval]| -> R<IVec> {
        let w = field
            .input_term(x)
            .unwrap_or_else(|| Ok(vec![Interval::ZERO; x.len()]))?;
        Ok(vadd(&field.eval(x)?, &w))
    };
    let Ok(f0) = field.eval(x0) else {
        return Ok(None);
    };
    super::flow::apriori_of(rate, x0, &vadd(&f0, w0), Interval::new(0.0, h))
}

/// The input's deviation over one step: `Some((V, d))` with `V` the inclusion's a-priori box
/// over `[0, h]` from `x0` and `d` (per component) such that every solution of the inclusion
/// from a point `y ∈ x0` is, at `h`, within `|·| ≤ dᵢ` of the input-free solution from `y`;
/// `None` when the field has no input. `Err` when the inclusion has no a-priori box.
///
/// The proof (§14): the difference `δ = x − x̃` of the two solutions satisfies
/// `δ' = M(s) δ + w(s)` with `M(s) = ∫₀¹ Df(x̃ + σδ) dσ ∈ Df(V)` (both solutions stay in the
/// box `V`, so does the segment between them) and `w(s) ∈ W(V)`. A component `i` whose row of
/// `Df(V)` and whose input are exactly zero keeps `δᵢ ≡ 0` (inactive: the phase variable, the
/// parameters). On the active components `A`, with `C` the Metzler bound of `Df(V)`
/// (`C_ii = sup ∂ᵢfᵢ(V)`, `C_ij = mag ∂ⱼfᵢ(V)`), `ρᵢ = mag Wᵢ(V)` and `ρ̄ = maxᵢ ρᵢ`:
/// `D⁺|δᵢ| ≤ C_ii|δᵢ| + Σ_{j≠i} C_ij|δⱼ| + ρᵢ`, so by the comparison theorem for
/// quasi-monotone systems `|δ(h)| ≤ ∫₀ʰ e^{C(h−s)} ρ ds = Σ_k Cᵏρ h^{k+1}/(k+1)!`
/// componentwise, and with `h^{k+1}/(k+1)! ≤ (h²/2) h^{k−1}/(k−1)!`:
/// `|δᵢ(h)| ≤ h ρᵢ + (h²/2) (|C| 𝟙)ᵢ ρ̄ e^{‖C‖∞ h}` — a component the input does not reach
/// directly (a position driven by a forced velocity) gets `O(h²)`. Also (the ∞-norm form,
/// `ℓ = maxᵢ (C_ii + Σ_{j≠i} C_ij) ≥ μ∞(M)`): `|δ|∞ ≤ ρ̄ h e^{max(ℓ,0) h}`. Each component takes
/// the smaller.
pub fn input_deviation<F: IntervalField>(
    field: &F,
    x0: &[Interval],
    h: f64,
) -> R<Option<(IVec, Vec<f64>)>> {
    let no_box = || IntervalError::Domain {
        op: "an a-priori box of the inclusion with the input",
        arg: Interval::point(h),
    };
    // the input over the start box also starts the Picard iteration (computed once)
    let w0 = match field.input_term(x0) {
        None => return Ok(None),
        Some(Err(_)) => return Err(no_box()),
        Some(Ok(w0)) => w0,
    };
    let v = apriori_with_input(field, x0, &w0, h)?.ok_or_else(no_box)?;
    let w = field.input_term(&v).ok_or_else(no_box)??;
    let j = field.jacobian(&v)?;
    let n = x0.len();
    let zero = |x: Interval| x == Interval::ZERO;
    let active: Vec<bool> = (0..n)
        .map(|i| !(zero(w[i]) && (0..n).all(|k| zero(j[(i, k)]))))
        .collect();
    let act: Vec<usize> = (0..n).filter(|&i| active[i]).collect();
    let (mut ell, mut norm, mut rho) = (f64::NEG_INFINITY, 0.0f64, 0.0f64);
    // per active row: (Σ_{j≠i} C_ij, Σ_j |C_ij|), rounded up
    let mut abs_row = vec![0.0; n];
    for &i in &act {
        let (mut off, mut abs) = (Interval::ZERO, Interval::point(j[(i, i)].mag()));
        for &k in act.iter().filter(|&&k| k != i) {
            off += Interval::point(j[(i, k)].mag());
            abs += Interval::point(j[(i, k)].mag());
        }
        ell = ell.max((Interval::point(j[(i, i)].hi()) + off).hi());
        norm = norm.max(abs.hi());
        abs_row[i] = abs.hi();
        rho = rho.max(w[i].mag());
    }
    let hi = Interval::point(h);
    let rho_i = Interval::point(rho);
    let by_norm = (rho_i * hi * (Interval::point(ell.max(0.0)) * hi).exp()).hi();
    let second = Interval::point(0.5) * hi.sqr() * rho_i * (Interval::point(norm) * hi).exp();
    let mut d = vec![0.0; n];
    for &i in &act {
        let comp = (hi * Interval::point(w[i].mag()) + second * Interval::point(abs_row[i])).hi();
        d[i] = comp.min(by_norm);
        if !d[i].is_finite() {
            return Err(no_box());
        }
    }
    Ok(Some((v, d)))
}

/// `±d` as intervals.
fn symmetric(d: &[f64]) -> IVec {
    d.iter().map(|&d| Interval::new(-d, d)).collect()
}

/// The error part `J B r + err` re-wrapped (QR; a box when the QR's inverse fails).
fn carry<const K: usize>(j: &IMatrix, set: &TmSet<K>, err: &[Interval]) -> R<(DMatrix<f64>, IVec)> {
    let n = set.dim();
    let ab = j.mul(&IMatrix::from_f64(&set.basis));
    let (basis, r) = match LohnerSet::wrap_qr(&ab, &set.r, err) {
        Some(qr) => qr,
        None => (DMatrix::identity(n, n), vadd(&ab.mul_vec(&set.r), err)),
    };
    if !r.iter().all(|x| x.is_bounded()) {
        return Err(IntervalError::Singular(
            "unbounded error part in the Taylor-model set".into(),
        ));
    }
    Ok((basis, r))
}

/// A field whose Taylor coefficients can be computed on Taylor models (through the tape).
pub trait TmField<const K: usize>: IntervalField {
    /// Enclosures (as models in `ζ`) of the Taylor coefficients `x_0 … x_order` of the solution
    /// through `x(ζ)` for every `ζ`.
    fn taylor_models(&self, x: &[Tm<K>], order: usize) -> R<Vec<Vec<Tm<K>>>>;
}

/// One step of size `h`: the new set, `J ∋ Dφ(h, y)` over the hull, the a-priori box; `None`
/// when there is no a-priori box or the Lagrange term is wider than `tol`. The time
/// coefficients of orders `< model_orders` are computed on the models, the higher ones (up to
/// the field's order) as intervals over the hull `X` (they enclose `x_k(y)` for every `y ∈ X`,
/// so for every `P(ζ)`; their width goes into the error part): fewer model orders cost less,
/// since the tape's work is quadratic in the order. `0` (or at least the field's order): all.
#[allow(clippy::type_complexity)]
pub fn tm_step<const K: usize, F: TmField<K>>(
    field: &F,
    set: &TmSet<K>,
    h: f64,
    tol: f64,
    model_orders: usize,
) -> R<Option<(TmSet<K>, IMatrix, IVec)>> {
    let order = field.taylor_order();
    if order < 2 {
        return Err(IntervalError::Dimension(
            "a Taylor-model step needs the field's Taylor coefficients".into(),
        ));
    }
    let km = if model_orders == 0 {
        order
    } else {
        model_orders.clamp(1, order)
    };
    let hull = set.hull();
    let Some(e) = apriori(field, &hull, h)? else {
        return Ok(None);
    };
    let hi = Interval::point(h);
    let (poly, jac) = rayon::join(
        || -> R<Option<Vec<Tm<K>>>> {
            let (cx, (ce, ci)) = rayon::join(
                || field.taylor_models(&set.p, km - 1),
                || {
                    let over_hull = (km < order).then(|| field.taylor(&hull, order - 1));
                    (field.taylor(&e, order), over_hull.flatten())
                },
            );
            let missing =
                || IntervalError::Dimension("the field has no Taylor coefficients".into());
            let ce = ce.ok_or_else(missing)?;
            let (cx, ce) = (cx?, ce?);
            let ci = match ci {
                Some(c) => c?,
                None if km < order => return Err(missing()),
                None => Vec::new(),
            };
            let h_order = hi.powi(order as i32)?;
            let lagrange: IVec = ce[order].iter().map(|&c| c * h_order).collect();
            // (a NaN width, of an unbounded term, also rejects)
            if !lagrange.iter().all(|l| l.width() <= tol) {
                return Ok(None);
            }
            let mut y: Vec<Tm<K>> = lagrange.iter().map(|&l| Tm::constant(l)).collect();
            for k in (0..order).rev() {
                for (i, yi) in y.iter_mut().enumerate() {
                    let ck = if k < km {
                        cx[k][i]
                    } else {
                        Tm::constant(ci[k][i])
                    };
                    *yi = yi.scale_by(hi) + ck;
                }
            }
            Ok(Some(y))
        },
        || step_jacobian(field, &hull, &e, h),
    );
    let (Some(y), Some(j)) = (poly?, jac?) else {
        return Ok(None);
    };
    let (p, mut err): (Vec<_>, Vec<_>) = y.iter().map(split).unzip();
    // with an input: every solution of the inclusion is within ±d of the input-free image
    let e = match input_deviation(field, &hull, h) {
        Ok(Some((v, d))) => {
            err = vadd(&err, &symmetric(&d));
            v
        }
        Ok(None) => e,
        Err(_) => return Ok(None),
    };
    let (basis, r) = carry(&j, set, &err)?;
    Ok(Some((TmSet { p, basis, r }, j, e)))
}

/// The flow of a set over `[0, t_end]` (no events; `model_orders` as in [`tm_step`]): the set,
/// the time reached (an interval: a point when `h_max` and `t_end` are dyadic, as in
/// [`super::flow::integrate`]), the number of steps, and the time elapsed along every
/// trajectory where the independent variable is not time (`IntervalField::clock_rate` over
/// each step's a-priori box; the time reached otherwise).
pub fn tm_integrate<const K: usize, F: TmField<K>>(
    field: &F,
    set: TmSet<K>,
    t_end: f64,
    opts: &FlowOptions,
    model_orders: usize,
) -> Result<(TmSet<K>, Interval, usize, Interval), FlowError> {
    let mut set = set;
    let mut t = Interval::ZERO;
    let mut elapsed = Interval::ZERO;
    let mut h = opts.h_init.min(opts.h_max);
    let mut steps = 0;
    while t.lo() < t_end {
        if steps >= opts.max_steps {
            return Err(FlowError::TooManySteps { t: t.mid(), steps });
        }
        let hh = h.min(t_end - t.mid());
        match tm_step(field, &set, hh, opts.centre_tol, model_orders)? {
            Some((s, _, e)) => {
                elapsed += elapsed_over(field, &e, Interval::point(hh))?;
                set = s;
                steps += 1;
                t += Interval::point(hh);
                h = (2.0 * h).min(opts.h_max);
                if t.mid() >= t_end {
                    break;
                }
            }
            None => halve(&mut h, t, opts).map_err(|e| why_no_step(field, &set, e))?,
        }
    }
    Ok((set, t, steps, elapsed))
}

/// A [`FlowError::StepTooSmall`] with its cause when the field fails on the set's hull
/// inflated by 10 % of its width (the a-priori iteration's first candidate at `h → 0`).
fn why_no_step<const K: usize, F: TmField<K>>(
    field: &F,
    set: &TmSet<K>,
    e: FlowError,
) -> FlowError {
    let FlowError::StepTooSmall { t, h_min } = e else {
        return e;
    };
    let infl: IVec = set
        .hull()
        .iter()
        .map(|x| x.inflate(0.1 * x.width() + 1e-15 * (1.0 + x.mag())))
        .collect();
    match field.eval(&infl) {
        Err(cause) => FlowError::FieldFailsNearHull { t, h_min, cause },
        Ok(_) => e,
    }
}

/// Advance the models `x` (every trajectory's state, remainders included) by the model step
/// length `τ(ζ) ≥ 0` of the independent variable: in `parts` equal parts, each the Taylor
/// polynomial of the flow on the models plus the Lagrange term over the a-priori enclosure of
/// `[0, max τ / parts]`, `x(τ) = Σ_{k<K} x_k(x) τᵏ + x_K(E) τᴷ` (τ a model: for each `ζ` its own
/// length). Returns the models and the time elapsed meanwhile; the number of parts doubles
/// until each part has an a-priori enclosure and a Lagrange term of width ≤ `tol`.
pub fn tm_advance<const K: usize, F: TmField<K>>(
    field: &F,
    x: &[Tm<K>],
    tau: Tm<K>,
    h_try: f64,
    tol: f64,
) -> R<(Vec<Tm<K>>, Interval)> {
    let tb = tau.bound();
    if tb.lo() < 0.0 || !tb.is_bounded() {
        return Err(IntervalError::Domain {
            op: "a non-negative partial step",
            arg: tb,
        });
    }
    let order = field.taylor_order();
    // `None`: a part without an a-priori box or with too wide a Lagrange term
    let in_parts = |parts: usize| -> R<Option<(Vec<Tm<K>>, Interval)>> {
        let frac = tau.scale_by(Interval::ONE / Interval::point(parts as f64));
        let fb = frac.bound();
        let h = fb.hi();
        let lag = fb.powi(order as i32)?;
        let mut y = x.to_vec();
        let mut elapsed = Interval::ZERO;
        for _ in 0..parts {
            let hull: IVec = y.iter().map(|t| t.bound()).collect();
            let Some(e) = apriori(field, &hull, h)? else {
                return Ok(None);
            };
            let missing = || IntervalError::Dimension("no Taylor coefficients".into());
            let ce = field.taylor(&e, order).ok_or_else(missing)??;
            if ce[order].iter().any(|c| (*c * lag).width() > tol) {
                return Ok(None);
            }
            let c = field.taylor_models(&y, order - 1)?;
            let mut next: Vec<Tm<K>> = ce[order].iter().map(|&l| Tm::constant(l)).collect();
            for k in (0..order).rev() {
                for (i, v) in next.iter_mut().enumerate() {
                    *v = *v * frac + c[k][i];
                }
            }
            // with an input: its deviation over a part of length ≤ h (the bound grows with
            // the length, so the longest trajectory's part bounds every one)
            let e = match input_deviation(field, &hull, h) {
                Ok(Some((v, d))) => {
                    for (t, d) in next.iter_mut().zip(symmetric(&d)) {
                        t.rem += d;
                    }
                    v
                }
                Ok(None) => e,
                Err(_) => return Ok(None),
            };
            elapsed += elapsed_over(field, &e, fb)?;
            y = next;
        }
        Ok(Some((y, elapsed)))
    };
    let mut parts = ((tb.hi() / h_try).ceil() as usize).max(1);
    while parts <= 4096 {
        if let Some(done) = in_parts(parts)? {
            return Ok(done);
        }
        parts *= 2;
    }
    Err(IntervalError::Domain {
        op: "a partial step within 4096 parts",
        arg: tb,
    })
}

/// A field with its input removed (`x' = f(x)`): the input-free flow the error part's
/// Jacobian and the polynomial part's image are taken of, the input's effect added apart.
struct InputFree<'f, F>(&'f F);

impl<F: IntervalField> IntervalField for InputFree<'_, F> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn eval(&self, x: &[Interval]) -> R<IVec> {
        self.0.eval(x)
    }
    fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
        self.0.jacobian(x)
    }
    fn second_derivative(&self, x: &[Interval], u: &[Interval], v: &[Interval]) -> Option<R<IVec>> {
        self.0.second_derivative(x, u, v)
    }
    fn taylor_order(&self) -> usize {
        self.0.taylor_order()
    }
    fn taylor(&self, x: &[Interval], order: usize) -> Option<R<Vec<IVec>>> {
        self.0.taylor(x, order)
    }
    fn taylor_jacobian(
        &self,
        hull: &[Interval],
        e: &[Interval],
        w: &IMatrix,
        h: f64,
    ) -> Option<R<IMatrix>> {
        self.0.taylor_jacobian(hull, e, w, h)
    }
    fn clock_rate(&self, x: &[Interval]) -> Option<R<Interval>> {
        self.0.clock_rate(x)
    }
}

impl<const K: usize, F: TmField<K>> TmField<K> for InputFree<'_, F> {
    fn taylor_models(&self, x: &[Tm<K>], order: usize) -> R<Vec<Vec<Tm<K>>>> {
        self.0.taylor_models(x, order)
    }
}

/// [`tm_advance`] on a set, keeping its error part: every trajectory from a point
/// `P(ζ) + B r` of the set, advanced by its own `τ ∈ τ(ζ)` (`0 ≤ τ ≤ τ̄`), lies in the
/// returned set (`proofs/validated-numerics.md` §15). The polynomial part is the input-free
/// image of `P(ζ)` ([`tm_advance`] on `P`), the error part `J B r` with `J ∋ D_xφ(s, y)` for
/// `s ∈ [0, τ̄]` and `y` in the hull (mean value: the segment from `P(ζ)` to the point lies in
/// the hull, both end at the same `τ`), plus the input's deviation over `[0, τ̄]` from the
/// hull ([`input_deviation`]). Advancing the models instead ([`tm_advance`] on
/// [`TmSet::models`]) puts the error part into per-component remainders, forgetting how the
/// components' errors are correlated — which matters when a later field depends on two
/// components whose errors cancel (the event controller's correction, §15).
pub fn tm_advance_set<const K: usize, F: TmField<K>>(
    field: &F,
    set: &TmSet<K>,
    tau: Tm<K>,
    h_try: f64,
    tol: f64,
) -> R<(TmSet<K>, Interval)> {
    let tb = tau.bound();
    if tb.lo() < 0.0 || !tb.is_bounded() {
        return Err(IntervalError::Domain {
            op: "a non-negative partial step",
            arg: tb,
        });
    }
    let free = InputFree(field);
    let (y, _) = tm_advance(&free, &set.p, tau, h_try, tol)?;
    let hull = set.hull();
    let no_box = || IntervalError::Domain {
        op: "an a-priori box of a partial step from the set's hull",
        arg: tb,
    };
    let h = tb.hi();
    let e = apriori(&free, &hull, h)?.ok_or_else(no_box)?;
    let m = free.jacobian(&e)?;
    let w = super::flow::apriori_variational(&m, h).ok_or_else(no_box)?;
    let j = super::flow::flow_jacobian(&free, &hull, &e, &m, &w, Interval::new(0.0, h))?;
    let (p, mut err): (Vec<_>, Vec<_>) = y.iter().map(split).unzip();
    // the input: its deviation over a part of length ≤ τ̄ bounds every trajectory's
    let e = match input_deviation(field, &hull, h)? {
        Some((v, d)) => {
            err = vadd(&err, &symmetric(&d));
            v
        }
        None => e,
    };
    let (basis, r) = carry(&j, set, &err)?;
    Ok((TmSet { p, basis, r }, elapsed_over(field, &e, tb)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interval::linalg::vdot;
    use crate::interval::rbd::{IDual, IReal};
    use crate::interval::tape::{Tape, record};
    use proptest::prelude::*;

    /// The twist `x' = −ω y, y' = ω x` with `ω = 1 + x² + y²`: every circle turns rigidly at
    /// its own speed, so the exact flow is known and the image of a box is a curved sheared
    /// sector — the case where affine sets fold an `O(r²)` term into their error.
    fn twist<T: IReal>(x: &[T]) -> R<Vec<T>> {
        let w = T::cst(1.0) + x[0] * x[0] + x[1] * x[1];
        Ok(vec![T::cst(0.0) - w * x[1], w * x[0]])
    }

    fn twist_exact(z: [f64; 2], t: f64) -> [f64; 2] {
        let a = (1.0 + z[0] * z[0] + z[1] * z[1]) * t;
        [
            a.cos() * z[0] - a.sin() * z[1],
            a.sin() * z[0] + a.cos() * z[1],
        ]
    }

    struct Twist(Tape);

    impl Twist {
        fn new() -> Self {
            Twist(record(2, &[false, false], twist).unwrap())
        }
    }

    impl IntervalField for Twist {
        fn dim(&self) -> usize {
            2
        }
        fn eval(&self, x: &[Interval]) -> R<IVec> {
            twist(x)
        }
        fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
            let d: Vec<IDual<2>> = (0..2).map(|j| IDual::var(x[j], j)).collect();
            let f = twist(&d)?;
            Ok(IMatrix::from_fn(2, 2, |i, j| f[i].d[j]))
        }
        fn taylor_order(&self) -> usize {
            10
        }
        fn taylor(&self, x: &[Interval], order: usize) -> Option<R<Vec<IVec>>> {
            Some(self.0.solution_coefficients(x, order))
        }
    }

    impl<const K: usize> TmField<K> for Twist {
        fn taylor_models(&self, x: &[Tm<K>], order: usize) -> R<Vec<Vec<Tm<K>>>> {
            self.0.solution_coefficients_of(x, order)
        }
    }

    fn opts() -> FlowOptions {
        FlowOptions {
            h_init: 1.0 / 64.0,
            h_max: 1.0 / 64.0,
            centre_tol: 1e-12,
            ..FlowOptions::default()
        }
    }

    fn boxed(c: [f64; 2], r: f64) -> [Interval; 2] {
        [Interval::centered(c[0], r), Interval::centered(c[1], r)]
    }

    fn tm_twist<const K: usize>(z: [Interval; 2], t: f64) -> TmSet<K> {
        tm_twist_orders(z, t, 0)
    }

    fn tm_twist_orders<const K: usize>(z: [Interval; 2], t: f64, mo: usize) -> TmSet<K> {
        let p = [Tm::var(z[0], 0), Tm::var(z[1], 1)];
        tm_integrate(&Twist::new(), TmSet::from_models(&p), t, &opts(), mo)
            .unwrap()
            .0
    }

    /// The point of the box that `ζ` stands for (as the models' variables define it).
    fn point_of(z: &[Interval; 2], zeta: [f64; 2]) -> [f64; 2] {
        let v = [Tm::<1>::var(z[0], 0), Tm::<1>::var(z[1], 1)];
        [v[0].eval(zeta).mid(), v[1].eval(zeta).mid()]
    }

    fn max_width(v: &[Interval]) -> f64 {
        v.iter().map(|x| x.width()).fold(0.0, f64::max)
    }

    /// Over a box of radius 0.05 turned for two time units, the degree-6 set contains the
    /// exact images of sampled points with a pointwise width below 10⁻⁴ (3.6·10⁻⁵ measured); after half a time unit
    /// it is ≥ 10⁴× narrower than the affine Lohner set's error part (whose width is the
    /// `O(r²)` curvature it cannot carry), which finds no a-priori box before t = 1.
    #[test]
    fn a_taylor_model_set_carries_the_twist_that_an_affine_set_cannot() {
        let z = boxed([1.0, 0.0], 0.05);
        let t = 2.0;
        let set = tm_twist::<6>(z, t);
        let mut widest: f64 = 0.0;
        for a in [-1.0, -0.5, 0.0, 0.3, 1.0] {
            for b in [-1.0, -0.2, 0.0, 0.7, 1.0] {
                let e = set.at([a, b]);
                let x = twist_exact(point_of(&z, [a, b]), t);
                // the exact flow: cos/sin of a float argument, accurate to ~1e-15
                assert!(
                    (0..2).all(|i| e[i].inflate(1e-14).contains(x[i])),
                    "ζ = ({a}, {b}): {e:?} misses {x:?}"
                );
                widest = widest.max(max_width(&e));
            }
        }
        assert!(
            widest < 1e-4,
            "degree-6 pointwise width {widest:e} at t = 2"
        );
        let half = max_width(&tm_twist::<6>(z, 0.5).at([0.3, -0.2]));
        let (affine, _, _) = crate::interval::flow::integrate(&Twist::new(), &z, 0.5, &opts())
            .expect("affine Lohner flow to t = 0.5");
        let affine_err = max_width(&IMatrix::from_f64(&affine.basis).mul_vec(&affine.r));
        assert!(
            affine_err > 1e4 * half,
            "affine error part {affine_err:e} against the model's {half:e}"
        );
        assert!(crate::interval::flow::integrate(&Twist::new(), &z, 1.0, &opts()).is_err());
    }

    /// The pointwise width falls like `r^{K+1}` until the integration floor (degree 3: ×16
    /// per halving of r, here demanded ≥ ×8).
    #[test]
    fn the_pointwise_width_falls_with_the_degree() {
        let widths: Vec<f64> = [0.08, 0.04, 0.02]
            .iter()
            .map(|&r| max_width(&tm_twist::<3>(boxed([0.8, 0.3], r), 1.0).at([0.4, -0.6])))
            .collect();
        assert!(
            widths[0] > 8.0 * widths[1] && widths[1] > 8.0 * widths[2],
            "{widths:?}"
        );
        // and a higher degree is narrower on the same box
        let w6 = max_width(&tm_twist::<6>(boxed([0.8, 0.3], 0.08), 1.0).at([0.4, -0.6]));
        assert!(
            w6 < widths[0] / 100.0,
            "degree 6 {w6:e}, degree 3 {:e}",
            widths[0]
        );
    }

    /// A set with a wide error part (±10⁻³ around each point of the box's models): the
    /// exact images of points at the corners of that error box stay in the enclosure, so the
    /// error part is carried by the flow's Jacobian (sheared and turned), not left in place.
    #[test]
    fn the_error_part_follows_the_flow() {
        let z = boxed([0.9, 0.2], 0.02);
        let d = 1e-3;
        let mut p = [Tm::<4>::var(z[0], 0), Tm::var(z[1], 1)];
        for t in &mut p {
            t.rem = Interval::new(-d, d);
        }
        let t = 0.5;
        let set = tm_integrate(&Twist::new(), TmSet::from_models(&p), t, &opts(), 0)
            .unwrap()
            .0;
        for zeta in [[0.0, 0.0], [1.0, -1.0], [-0.4, 0.6]] {
            let e = set.at(zeta);
            let c = point_of(&z, zeta);
            for (a, b) in [(d, d), (d, -d), (-d, d), (-d, -d)] {
                let x = twist_exact([c[0] + a, c[1] + b], t);
                assert!(
                    (0..2).all(|i| e[i].inflate(1e-14).contains(x[i])),
                    "ζ = {zeta:?}, corner ({a}, {b}): {e:?} misses {x:?}"
                );
            }
        }
    }

    /// A step length that is itself a model, `τ(ζ) = τ₀ + a ζ₀ + b ζ₁` (an event time that
    /// depends on the initial point): the advanced models contain the exact flow of each
    /// point over its own `τ(ζ)`, narrowly, and a `τ` that may be negative is refused.
    fn advanced(z: [Interval; 2], tau: [f64; 3]) -> (Vec<Tm<5>>, Tm<5>) {
        let p = vec![Tm::<5>::var(z[0], 0), Tm::var(z[1], 1)];
        let t = Tm::constant(Interval::point(tau[0]))
            + Tm::var(Interval::centered(0.0, tau[1]), 0)
            + Tm::var(Interval::centered(0.0, tau[2]), 1);
        let (y, el) = tm_advance(&Twist::new(), &p, t, 1.0 / 64.0, 1e-12).unwrap();
        // time is the independent variable: the elapsed time is the step length's range
        assert!(
            el.contains(t.bound().lo()) && el.contains(t.bound().hi()),
            "{el:?}"
        );
        (y, t)
    }

    #[test]
    fn a_model_step_length_advances_each_point_by_its_own_time() {
        let z = boxed([1.0, 0.0], 0.05);
        let (y, t) = advanced(z, [0.2, 0.1, 0.05]);
        let mut widest: f64 = 0.0;
        for a in [-1.0, -0.3, 0.0, 0.5, 1.0] {
            for b in [-1.0, 0.0, 0.8, 1.0] {
                let x = twist_exact(point_of(&z, [a, b]), t.eval([a, b]).mid());
                let e: Vec<Interval> = y.iter().map(|m| m.eval([a, b])).collect();
                assert!(
                    (0..2).all(|i| e[i].inflate(1e-13).contains(x[i])),
                    "ζ = ({a}, {b}): {e:?} misses {x:?}"
                );
                widest = widest.max(max_width(&e));
            }
        }
        // the flow over up to 0.35 at r = 0.05 with degree 5: measured 9.3e-5
        assert!(widest < 2e-4, "pointwise width {widest:e}");
        // a step length reaching below 0 (0.05 − 0.1 − 0.05 < 0) is not a forward step
        let p = vec![Tm::<5>::var(z[0], 0), Tm::var(z[1], 1)];
        let t = Tm::constant(Interval::point(0.05))
            + Tm::var(Interval::centered(0.0, 0.1), 0)
            + Tm::var(Interval::centered(0.0, 0.05), 1);
        assert!(tm_advance(&Twist::new(), &p, t, 1.0 / 64.0, 1e-12).is_err());
    }

    /// `x' = √x` from a set reaching within 10 % of its width of 0: no step exists, and the
    /// error names the cause (the square root's domain on the inflated hull).
    #[test]
    fn a_failed_step_says_why() {
        struct Root(Tape);
        fn root<T: IReal>(x: &[T]) -> R<Vec<T>> {
            Ok(vec![x[0].sqrt()?])
        }
        impl IntervalField for Root {
            fn dim(&self) -> usize {
                1
            }
            fn eval(&self, x: &[Interval]) -> R<IVec> {
                root(x)
            }
            fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
                let f = root(&[IDual::<1>::var(x[0], 0)])?;
                Ok(IMatrix::from_fn(1, 1, |_, _| f[0].d[0]))
            }
            fn taylor_order(&self) -> usize {
                6
            }
            fn taylor(&self, x: &[Interval], order: usize) -> Option<R<Vec<IVec>>> {
                Some(self.0.solution_coefficients(x, order))
            }
        }
        impl TmField<2> for Root {
            fn taylor_models(&self, x: &[Tm<2>], order: usize) -> R<Vec<Vec<Tm<2>>>> {
                self.0.solution_coefficients_of(x, order)
            }
        }
        let field = Root(record(1, &[false], root).unwrap());
        let p = [Tm::<2>::var(Interval::new(0.0005, 0.01), 0)];
        let err = tm_integrate(&field, TmSet::from_models(&p), 0.1, &opts(), 0).unwrap_err();
        assert!(
            matches!(err, FlowError::FieldFailsNearHull { .. }) && err.to_string().contains("sqrt"),
            "{err}"
        );
        // away from 0 the same field integrates
        let p = [Tm::<2>::var(Interval::new(0.5, 0.51), 0)];
        assert!(tm_integrate(&field, TmSet::from_models(&p), 0.1, &opts(), 0).is_ok());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        /// Random boxes and random affine step lengths `τ(ζ) ≥ 0`: the exact flow of random
        /// points over their own lengths lies in the advanced models.
        #[test]
        fn random_model_step_lengths_contain_the_exact_flow(
            c0 in -1.0f64..1.0, c1 in -1.0f64..1.0, r in 1e-4f64..0.1,
            t0 in 0.01f64..0.5, fa in 0.0f64..0.45, fb in 0.0f64..0.45,
            zs in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 8),
        ) {
            let z = boxed([c0, c1], r);
            let (y, t) = advanced(z, [t0, fa * t0, fb * t0]);
            for &(a, b) in &zs {
                let x = twist_exact(point_of(&z, [a, b]), t.eval([a, b]).mid());
                let e: Vec<Interval> = y.iter().map(|m| m.eval([a, b])).collect();
                prop_assert!((0..2).all(|i| e[i].inflate(1e-13).contains(x[i])), "{e:?} vs {x:?}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        /// Random boxes, times and numbers of time orders on the models (0: all; the rest
        /// over the hull in intervals): the exact images of random points lie in the enclosure.
        #[test]
        fn random_boxes_contain_the_exact_flow(
            c0 in -1.0f64..1.0, c1 in -1.0f64..1.0, r in 1e-4f64..0.1, steps in 8u32..80,
            mo in prop_oneof![Just(0usize), 4usize..11],
            zs in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 8),
        ) {
            let z = boxed([c0, c1], r);
            let t = f64::from(steps) / 64.0;
            let set = tm_twist_orders::<4>(z, t, mo);
            for &(a, b) in &zs {
                let e = set.at([a, b]);
                let x = twist_exact(point_of(&z, [a, b]), t);
                prop_assert!((0..2).all(|i| e[i].inflate(1e-14).contains(x[i])), "{e:?} vs {x:?}");
            }
        }
    }

    /// `x₀' = x₁ − x₀, x₁' = 0`: `x₁` is held (as the biped's second step holds the
    /// pre-impact velocities its correction reads) and `x₀` relaxes to it; an error along
    /// `(1, 1)` is an equilibrium direction, so it stays along `(1, 1)` exactly.
    fn relax<T: IReal>(x: &[T]) -> R<Vec<T>> {
        Ok(vec![x[1] - x[0], T::cst(0.0)])
    }

    fn relax_exact(x: [f64; 2], t: f64) -> [f64; 2] {
        [x[1] + (x[0] - x[1]) * (-t).exp(), x[1]]
    }

    struct Relax(Tape);

    impl IntervalField for Relax {
        fn dim(&self) -> usize {
            2
        }
        fn eval(&self, x: &[Interval]) -> R<IVec> {
            relax(x)
        }
        fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
            let d: Vec<IDual<2>> = (0..2).map(|j| IDual::var(x[j], j)).collect();
            let f = relax(&d)?;
            Ok(IMatrix::from_fn(2, 2, |i, j| f[i].d[j]))
        }
        fn taylor_order(&self) -> usize {
            8
        }
        fn taylor(&self, x: &[Interval], order: usize) -> Option<R<Vec<IVec>>> {
            Some(self.0.solution_coefficients(x, order))
        }
    }

    impl<const K: usize> TmField<K> for Relax {
        fn taylor_models(&self, x: &[Tm<K>], order: usize) -> R<Vec<Vec<Tm<K>>>> {
            self.0.solution_coefficients_of(x, order)
        }
    }

    /// The width of `x₀ − x₁` over a set's error part `B r`: `Σⱼ (B₀ⱼ − B₁ⱼ) rⱼ`.
    fn difference_width<const K: usize>(set: &TmSet<K>) -> f64 {
        let b = IMatrix::from_f64(&set.basis);
        let g: Vec<Interval> = (0..2).map(|j| b[(0, j)] - b[(1, j)]).collect();
        vdot(&g, &set.r).width()
    }

    /// [`tm_advance_set`] by a model step length: the points `P(ζ) + B r` (the error part's
    /// extremes along `(1, 1)`) advanced exactly by their own `τ(ζ)` lie in the result, and the
    /// error part stays along `(1, 1)` (`x₀ − x₁` narrow over it), where advancing the models
    /// ([`tm_advance`] on [`TmSet::models`]) makes the two components' errors independent.
    #[test]
    fn advancing_a_set_keeps_its_errors_correlated() {
        let field = Relax(record(2, &[false, false], relax).unwrap());
        let z = boxed([0.4, 0.7], 0.01);
        let d = 1e-3;
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let set = TmSet::<4> {
            p: vec![Tm::var(z[0], 0), Tm::var(z[1], 1)],
            basis: DMatrix::from_row_slice(2, 2, &[s, -s, s, s]),
            r: vec![Interval::new(-d, d), Interval::ZERO],
        };
        let tau = Tm::constant(Interval::point(0.02)) + Tm::var(Interval::centered(0.0, 0.005), 0);
        let (adv, el) = tm_advance_set(&field, &set, tau, 1.0 / 64.0, 1e-12).unwrap();
        assert!(el.contains(0.015) && el.contains(0.025), "{el:?}");
        for zeta in [[0.0, 0.0], [1.0, -1.0], [-1.0, 1.0], [0.3, -0.6]] {
            let c = point_of(&z, zeta);
            let e = adv.at(zeta);
            for a in [-d, 0.0, d] {
                let x = relax_exact([c[0] + s * a, c[1] + s * a], tau.eval(zeta).mid());
                assert!(
                    (0..2).all(|i| e[i].inflate(1e-14).contains(x[i])),
                    "ζ {zeta:?}, r₀ = {a}: {e:?} misses {x:?}"
                );
            }
        }
        let kept = difference_width(&adv);
        let (ym, _) = tm_advance(&field, &set.models(), tau, 1.0 / 64.0, 1e-12).unwrap();
        let lost = (ym[0].rem - ym[1].rem).width();
        // the set: the Jacobian over s ∈ [0, τ̄] (width ~τ̄) is the only loss (measured
        // 0.035 d); the models: 2·(2 d/√2) = 2.83 d (measured 2.90 d)
        assert!(
            kept < 0.05 * d,
            "x₀ − x₁ over the set's error part: {kept:e}"
        );
        assert!(
            lost > 2.5 * d,
            "x₀ − x₁ over the models' remainders: {lost:e}"
        );
        // a step length that may be negative is refused
        let neg = Tm::constant(Interval::point(0.002)) + Tm::var(Interval::centered(0.0, 0.005), 0);
        assert!(tm_advance_set(&field, &set, neg, 1.0 / 64.0, 1e-12).is_err());
    }

    /// Bounded inputs (`IntervalField::input_term`): the inclusion `x' ∈ f(x) + b·[−ū, ū]`.
    mod input {
        use super::*;

        /// The damped oscillator `q' = v, v' = −q − v/2 + u`, `|u| ≤ ū`: linear, so the
        /// reachable set at `T` is `e^{AT}x₀ + {∫ e^{A(T−s)} b u(s) ds}`, whose extent along
        /// `eᵢ` is `ū ∫₀ᵀ |(e^{As} b)ᵢ| ds`, reached by the bang-bang input
        /// `u(s) = ū sign((e^{A(T−s)} b)ᵢ)`.
        fn osc<T: IReal>(x: &[T]) -> R<Vec<T>> {
            Ok(vec![x[1], T::cst(0.0) - x[0] - x[1] * T::cst(0.5)])
        }

        /// The pendulum `θ' = ω, ω' = −sin θ + u`.
        fn pendulum<T: IReal>(x: &[T]) -> R<Vec<T>> {
            Ok(vec![x[1], T::cst(0.0) - x[0].sin()])
        }

        struct Forced {
            f: fn(&[Interval]) -> R<Vec<Interval>>,
            fd: fn(&[IDual<2>]) -> R<Vec<IDual<2>>>,
            tape: Tape,
            ubar: f64,
        }

        impl Forced {
            fn osc(ubar: f64) -> Self {
                Forced {
                    f: osc,
                    fd: osc,
                    tape: record(2, &[false, false], osc).unwrap(),
                    ubar,
                }
            }
            fn pendulum(ubar: f64) -> Self {
                Forced {
                    f: pendulum,
                    fd: pendulum,
                    tape: record(2, &[false, false], pendulum).unwrap(),
                    ubar,
                }
            }
        }

        impl IntervalField for Forced {
            fn dim(&self) -> usize {
                2
            }
            fn eval(&self, x: &[Interval]) -> R<IVec> {
                (self.f)(x)
            }
            fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
                let d: Vec<IDual<2>> = (0..2).map(|j| IDual::var(x[j], j)).collect();
                let f = (self.fd)(&d)?;
                Ok(IMatrix::from_fn(2, 2, |i, j| f[i].d[j]))
            }
            fn taylor_order(&self) -> usize {
                8
            }
            fn taylor(&self, x: &[Interval], order: usize) -> Option<R<Vec<IVec>>> {
                Some(self.tape.solution_coefficients(x, order))
            }
            fn input_term(&self, _x: &[Interval]) -> Option<R<IVec>> {
                Some(Ok(vec![
                    Interval::ZERO,
                    Interval::new(-self.ubar, self.ubar),
                ]))
            }
        }

        impl<const K: usize> TmField<K> for Forced {
            fn taylor_models(&self, x: &[Tm<K>], order: usize) -> R<Vec<Vec<Tm<K>>>> {
                self.tape.solution_coefficients_of(x, order)
            }
        }

        fn flow(field: &Forced, z: [Interval; 2], t: f64) -> TmSet<4> {
            let p = [Tm::var(z[0], 0), Tm::var(z[1], 1)];
            tm_integrate(field, TmSet::from_models(&p), t, &opts(), 0)
                .unwrap()
                .0
        }

        /// A float RK4 solution of `x' = f(x) + (0, u(t))` with `u` piecewise constant on
        /// `pieces` equal parts of `[0, t]` (64 RK4 steps per piece: error ~1e-13 here).
        fn simulate(f: fn(&[f64]) -> [f64; 2], x0: [f64; 2], t: f64, u: &[f64]) -> [f64; 2] {
            let n = 64;
            let h = t / (u.len() * n) as f64;
            let mut x = x0;
            for &ui in u {
                let g = |x: &[f64; 2]| {
                    let d = f(x);
                    [d[0], d[1] + ui]
                };
                for _ in 0..n {
                    let k1 = g(&x);
                    let k2 = g(&[x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]]);
                    let k3 = g(&[x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]]);
                    let k4 = g(&[x[0] + h * k3[0], x[1] + h * k3[1]]);
                    for i in 0..2 {
                        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                    }
                }
            }
            x
        }

        fn osc_f(x: &[f64]) -> [f64; 2] {
            [x[1], -x[0] - 0.5 * x[1]]
        }

        fn pendulum_f(x: &[f64]) -> [f64; 2] {
            [x[1], -x[0].sin()]
        }

        /// `e^{As} b` for the oscillator by RK4 on `y' = A y`, `y(0) = b = (0, 1)`, on a grid
        /// of `n` steps over `[0, t]`.
        fn impulse_response(t: f64, n: usize) -> Vec<[f64; 2]> {
            let h = t / n as f64;
            let mut y = [0.0, 1.0];
            let mut out = vec![y];
            for _ in 0..n {
                let k1 = osc_f(&y);
                let k2 = osc_f(&[y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1]]);
                let k3 = osc_f(&[y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1]]);
                let k4 = osc_f(&[y[0] + h * k3[0], y[1] + h * k3[1]]);
                for i in 0..2 {
                    y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
                out.push(y);
            }
            out
        }

        /// On the oscillator (T = 2, ū = 0.1, a box of radius 10⁻³): the enclosure contains
        /// the two bang-bang extremes of each component from three points of the box, and its
        /// pointwise width is within a factor 2 of the exact reachable extent
        /// `2ū ∫|(e^{As}b)ᵢ|` (measured 1.50 for q, 1.88 for v; the ∞-norm bound alone gave
        /// 2.4 and 3.1), while the bang-bang input of 2.5ū drives the state outside it.
        #[test]
        fn the_inclusion_contains_the_bang_bang_extremes_and_is_close_to_the_reachable_set() {
            let ubar = 0.1;
            let t = 2.0;
            let z = boxed([0.5, -0.2], 1e-3);
            let set = flow(&Forced::osc(ubar), z, t);
            // the input-free part from a point: the reference to measure against
            let n = 4096;
            let g = impulse_response(t, n);
            let ds = t / n as f64;
            // ∫₀ᵀ |(e^{As} b)ᵢ| ds by the trapezoid rule (error ≪ the tolerances below)
            let extent: [f64; 2] = std::array::from_fn(|i| {
                (0..n)
                    .map(|k| 0.5 * ds * (g[k][i].abs() + g[k + 1][i].abs()))
                    .sum::<f64>()
                    * ubar
            });
            let mut worst_factor = 0.0f64;
            for zeta in [[0.0, 0.0], [1.0, -1.0], [-0.4, 0.7]] {
                let x0 = point_of(&z, zeta);
                let e = set.at(zeta);
                for i in 0..2 {
                    // bang-bang: u(s) = ±ū sign((e^{A(T−s)} b)_i) on 256 pieces
                    let pieces = 256;
                    let sign: Vec<f64> = (0..pieces)
                        .map(|k| {
                            let s = (k as f64 + 0.5) / pieces as f64 * t;
                            let idx = ((t - s) / ds).round() as usize;
                            g[idx.min(n)][i].signum()
                        })
                        .collect();
                    for dir in [1.0, -1.0] {
                        let u: Vec<f64> = sign.iter().map(|s| dir * ubar * s).collect();
                        let x = simulate(osc_f, x0, t, &u);
                        assert!(
                            e[i].inflate(1e-12).contains(x[i]),
                            "ζ {zeta:?}, component {i}, u = {dir}·ū·sign: {} outside {:?}",
                            x[i],
                            e[i]
                        );
                        // 2.5ū drives the same extreme outside
                        let u3: Vec<f64> = u.iter().map(|u| 2.5 * u).collect();
                        let x3 = simulate(osc_f, x0, t, &u3);
                        assert!(!e[i].contains(x3[i]), "2.5ū stays inside component {i}");
                    }
                    worst_factor = worst_factor.max(e[i].width() / (2.0 * extent[i]));
                }
            }
            assert!(
                worst_factor > 1.0 - 1e-3 && worst_factor < 2.0,
                "enclosure width / exact reachable extent = {worst_factor}"
            );
        }

        /// [`tm_advance_set`] with an input: from a set with an error part, the oscillator
        /// advanced by `τ(ζ)` under the constant inputs `±ū` (the extremes of a short step)
        /// lies in the result, which is wider than the input-free advance by about `2ū τ̄`
        /// in `v`, while `±2.5ū` leaves it.
        #[test]
        fn advancing_a_set_under_an_input_holds_the_forced_points() {
            let ubar = 0.1;
            let z = boxed([0.5, -0.2], 1e-3);
            let set = flow(&Forced::osc(0.0), z, 0.25);
            let tau =
                Tm::constant(Interval::point(0.1)) + Tm::var(Interval::centered(0.0, 0.02), 1);
            let forced = Forced::osc(ubar);
            let (adv, _) = tm_advance_set(&forced, &set, tau, 1.0 / 64.0, 1e-12).unwrap();
            let (free, _) =
                tm_advance_set(&Forced::osc(0.0), &set, tau, 1.0 / 64.0, 1e-12).unwrap();
            for zeta in [[0.0, 0.0], [1.0, 1.0], [-1.0, 0.4]] {
                let x0 = simulate(osc_f, point_of(&z, zeta), 0.25, &[0.0]);
                let t = tau.eval(zeta).mid();
                let e = adv.at(zeta);
                for dir in [1.0, -1.0] {
                    let x = simulate(osc_f, x0, t, &[dir * ubar]);
                    assert!(
                        (0..2).all(|i| e[i].inflate(1e-12).contains(x[i])),
                        "ζ {zeta:?}, u = {dir}ū: {e:?} misses {x:?}"
                    );
                    let x = simulate(osc_f, x0, t, &[dir * 2.5 * ubar]);
                    assert!(!e[1].contains(x[1]), "2.5ū stays inside: {e:?} vs {x:?}");
                }
                let extra = e[1].width() - free.at(zeta)[1].width();
                let tbar = tau.bound().hi();
                assert!(
                    extra > 2.0 * ubar * tbar && extra < 2.5 * ubar * tbar,
                    "the input widens v by {extra:e} (2ū τ̄ = {:e})",
                    2.0 * ubar * tbar
                );
            }
        }

        /// An input term of zero changes nothing: the same set as the input-free flow.
        #[test]
        fn a_zero_input_is_the_input_free_flow() {
            let z = boxed([0.3, 0.1], 1e-2);
            let with = flow(&Forced::osc(0.0), z, 1.0);
            let p = [Tm::var(z[0], 0), Tm::var(z[1], 1)];
            struct Free(Forced);
            impl IntervalField for Free {
                fn dim(&self) -> usize {
                    2
                }
                fn eval(&self, x: &[Interval]) -> R<IVec> {
                    self.0.eval(x)
                }
                fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
                    self.0.jacobian(x)
                }
                fn taylor_order(&self) -> usize {
                    self.0.taylor_order()
                }
                fn taylor(&self, x: &[Interval], order: usize) -> Option<R<Vec<IVec>>> {
                    self.0.taylor(x, order)
                }
            }
            impl<const K: usize> TmField<K> for Free {
                fn taylor_models(&self, x: &[Tm<K>], order: usize) -> R<Vec<Vec<Tm<K>>>> {
                    self.0.taylor_models(x, order)
                }
            }
            let free = tm_integrate(
                &Free(Forced::osc(0.0)),
                TmSet::from_models(&p),
                1.0,
                &opts(),
                0,
            )
            .unwrap()
            .0;
            assert_eq!(with, free);
            // and a positive one widens it
            let forced = flow(&Forced::osc(1e-3), z, 1.0);
            assert!(forced.at([0.2, 0.2])[1].width() > free.at([0.2, 0.2])[1].width() + 1e-4);
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(16))]
            /// The pendulum with random boxes, input bounds and piecewise-constant inputs
            /// (random values in [−ū, ū] on random numbers of pieces): every simulated state
            /// from a random point of the box lies in the enclosure.
            #[test]
            fn the_forced_pendulum_stays_inside(
                c0 in -1.0f64..1.0, c1 in -1.0f64..1.0, r in 1e-4f64..0.03,
                ubar in 1e-4f64..0.2, steps in 16u32..96,
                pieces in 1usize..40,
                us in proptest::collection::vec(-1.0f64..1.0, 40),
                zs in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 4),
            ) {
                let z = boxed([c0, c1], r);
                let t = f64::from(steps) / 64.0;
                let set = flow(&Forced::pendulum(ubar), z, t);
                let u: Vec<f64> = us[..pieces].iter().map(|v| v * ubar).collect();
                for &(a, b) in &zs {
                    let x = simulate(pendulum_f, point_of(&z, [a, b]), t, &u);
                    let e = set.at([a, b]);
                    prop_assert!((0..2).all(|i| e[i].inflate(1e-11).contains(x[i])), "{e:?} vs {x:?}");
                }
                // the extremes ±ū held throughout
                for dir in [1.0, -1.0] {
                    let x = simulate(pendulum_f, point_of(&z, [0.0, 0.0]), t, &[dir * ubar]);
                    let e = set.at([0.0, 0.0]);
                    prop_assert!((0..2).all(|i| e[i].inflate(1e-11).contains(x[i])), "{e:?} vs {x:?}");
                }
            }
        }
    }
}
