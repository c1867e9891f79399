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
fn split<const K: usize>(t: &Tm<K>) -> (Tm<K>, Interval) {
    let s = t.sweep();
    let c0 = s.c[0];
    let m = Interval::point(c0.mid());
    let mut p = s;
    p.c[0] = m;
    p.rem = Interval::ZERO;
    (p, s.rem + (c0 - m))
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
    let n = y.len();
    let (p, err): (Vec<_>, Vec<_>) = y.iter().map(split).unzip();
    let ab = j.mul(&IMatrix::from_f64(&set.basis));
    let (basis, r) = match LohnerSet::wrap_qr(&ab, &set.r, &err) {
        Some(qr) => qr,
        None => (DMatrix::identity(n, n), vadd(&ab.mul_vec(&set.r), &err)),
    };
    if !r.iter().all(|x| x.is_bounded()) {
        return Err(IntervalError::Singular(
            "unbounded error part in the Taylor-model set".into(),
        ));
    }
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

#[cfg(test)]
mod tests {
    use super::*;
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
}
