//! The whole stride on Taylor-model sets (issue 15, `proofs/validated-numerics.md` §11): the
//! events, resets and phase switches that [`super::ValidatedGait::stride`] handles with affine
//! sets, here as functions of the box's normalised coordinate `ζ ∈ [−1, 1]²`
//! (`z = mid z + rad z · ζ`).
//!
//! In the θ-parametrisation every event of a step is a value of the independent variable
//! `θ`: the end of the correction `θ_A = θ⁺_base + Δ_c` (an interval of rounding width), the
//! touchdown `θ_td(u)`, a function of the stride input `u = z` alone (phase B's constraints
//! are the nominal ones with the event controller's update, so the foot height depends on
//! `(θ, u)` only), and the second step's start `θ⁺(u) = q⁺_2`, the relabelled pitch at the
//! first touchdown (a function of `u` too). So the set is integrated with a common `θ` up to
//! just below each event's interval and then advanced by a *model* step length
//! `τ(ζ) = θ_event(ζ) − θ(ζ) ≥ 0` ([`tm_advance`]). The touchdown angle is a model by Newton's
//! method on models plus the mean-value remainder ([`touchdown_models`]); the impact's two
//! 15×15 solves are on models ([`solve_models`]); the second step's correction reads the
//! post-impact configuration and velocity map as models (the tape's post-impact inputs,
//! [`WithPost`]).
//!
//! Under a force (§15) the state stays a set across the events ([`tm_advance_set`]) and the
//! impact ([`after_impact`]), so that the post-impact velocities and the pre-impact ones the
//! second correction reads share one error; force-free each phase restarts from the models.

use super::*;
use crate::interval::linalg::{IMatrix, vdot};
use crate::interval::tm_flow::{TmSet, split, tm_advance, tm_advance_set};

/// The polynomial part with point coefficients (midpoints) and no remainder: an
/// approximation, made rigorous by the caller's own remainder bound.
fn strip<const K: usize>(t: Tm<K>) -> Tm<K> {
    let mut p = t;
    for c in p.c.iter_mut() {
        *c = Interval::point(c.mid());
    }
    p.rem = Interval::ZERO;
    p
}

/// `t` with `e` added to its remainder.
fn widen<const K: usize>(t: Tm<K>, e: Interval) -> Tm<K> {
    let mut t = t;
    t.rem += e;
    t
}

/// `b − A x` on models.
fn residual<const K: usize>(a: &[Vec<Tm<K>>], b: &[Tm<K>], x: &[Tm<K>]) -> Vec<Tm<K>> {
    (0..b.len())
        .map(|i| (0..x.len()).fold(b[i], |acc, j| acc - a[i][j] * x[j]))
        .collect()
}

/// Enclose `x(ζ) = A(ζ)⁻¹ b(ζ)` for model entries: `x̃ = C b` with `C` the float inverse of
/// `A`'s constant terms, refined `K + 2` times (`x̃ ← x̃ + C (b − A x̃)`, polynomial parts only:
/// each pass gains one degree in `ζ`, so `x̃` is then `A⁻¹ b`'s Taylor polynomial), then
/// `x(ζ) − x̃(ζ) = A(ζ)⁻¹ ρ(ζ) = M(ζ)⁻¹ C ρ(ζ)` with the residual model `ρ = b − A x̃` and
/// `M = C A` (models: `M ≈ I`, its range without the interval product's loss of the
/// entries' correlation) is enclosed by the verified interval solve over the hulls,
/// `[M]⁻¹ [C ρ]` ([`linalg::solve`]: it contains `M⁻¹ y` for every `M ∈ [M]`, `y ∈ [C ρ]`,
/// so for every `ζ`).
pub(crate) fn solve_models<const K: usize>(
    a: &[Vec<Tm<K>>],
    rhs: &[Vec<Tm<K>>; 2],
) -> R<[Vec<Tm<K>>; 2]> {
    let n = a.len();
    let c = DMatrix::from_fn(n, n, |i, j| a[i][j].c[0].mid())
        .try_inverse()
        .filter(|c| c.iter().all(|v| v.is_finite()))
        .ok_or_else(|| IntervalError::Singular("the impact matrix at ζ = 0".into()))?;
    let apply = |v: &[Tm<K>]| -> Vec<Tm<K>> {
        (0..n)
            .map(|i| {
                (0..n).fold(Tm::cst(0.0), |acc, j| {
                    acc + v[j].scale_by(Interval::point(c[(i, j)]))
                })
            })
            .collect()
    };
    let columns: Vec<Vec<Tm<K>>> = (0..n)
        .map(|j| apply(&(0..n).map(|i| a[i][j]).collect::<Vec<_>>()))
        .collect();
    let hull = IMatrix::from_fn(n, n, |i, j| columns[j][i].bound());
    let one = |b: &Vec<Tm<K>>| -> R<Vec<Tm<K>>> {
        let mut x: Vec<Tm<K>> = apply(b).into_iter().map(strip).collect();
        for _ in 0..K + 2 {
            let dx = apply(&residual(a, b, &x));
            x = x.iter().zip(dx).map(|(&xi, d)| strip(xi + d)).collect();
        }
        let rho: IVec = apply(&residual(a, b, &x))
            .iter()
            .map(|r| r.bound())
            .collect();
        let delta = linalg::solve(&hull, &rho)?;
        Ok(x.into_iter()
            .zip(delta)
            .map(|(xi, d)| widen(xi, d))
            .collect())
    };
    Ok([one(&rhs[0])?, one(&rhs[1])?])
}

/// The state `(θ, 0, 0, 0, 0, u)` at which phase B's foot height is read (it depends on `θ`
/// and `u` only).
fn at_u<T: IReal>(theta: T, u: [T; 2]) -> [T; DIM] {
    let z = T::cst(0.0);
    [theta, z, z, z, z, u[0], u[1]]
}

/// The phase-B touchdown of `b` for the stride inputs `u(ζ)` (models), after `from`:
/// returns `θ_td(ζ)` as a model and an interval `Θ` holding every `θ_td(u)`, `u ∈ [u]`,
/// having proved that `foot_z(θ, u) > 0` on `[from, θ_td(u))` (no earlier touchdown) and
/// `∂θ foot_z < 0` on `Θ` (a transversal crossing, the only root in `Θ`).
///
/// `Θ` by interval Newton over `Θ × [u]`; the model by Newton's method on models (an
/// approximation `θ̃(ζ)`) plus the remainder `−foot_z(θ̃(ζ), u(ζ)) / ∂θ foot_z(H, [u])`, `H ⊇ Θ ∪
/// θ̃([−1, 1]²)` (mean-value theorem between `θ̃(ζ)` and the root).
pub(crate) fn touchdown_models<const K: usize>(
    b: &Step<'_>,
    u: [Tm<K>; 2],
    from: Interval,
) -> R<(Tm<K>, Interval)> {
    let ub = [u[0].bound(), u[1].bound()];
    let um = [Interval::point(ub[0].mid()), Interval::point(ub[1].mid())];
    let height = |th: Interval, u: [Interval; 2]| -> R<Interval> {
        let x = at_u(th, u);
        if x.iter().all(|v| v.is_point()) {
            return b.foot_height(&x);
        }
        let c = vpoint(&vmid(&x));
        let fc = b.foot_height(&c)?;
        let fd = b.foot_height(&duals(&x))?;
        Ok(centred(&[fc], &[fd], &x)[0])
    };
    let slope = |th: Interval, u: [Interval; 2]| -> R<Interval> {
        Ok(b.foot_height(&duals(&at_u(th, u)))?.d[0])
    };
    let not_found = |arg: Interval| IntervalError::Domain {
        op: "a transversal touchdown (interval Newton)",
        arg,
    };
    // float Newton at the box centre, from the nominal touchdown
    let mut tc = b.base.theta_minus;
    for _ in 0..12 {
        let g = height(Interval::point(tc), um)?.mid();
        let d = slope(Interval::point(tc), um)?.mid();
        tc -= g / d;
    }
    if !tc.is_finite() {
        return Err(not_found(Interval::point(tc)));
    }
    let tci = Interval::point(tc);
    let g_c = height(tci, ub)?;
    let mut w = 1e-12 + 2.0 * g_c.mag() / slope(tci, um)?.mig().max(1e-300);
    let mut theta = None;
    for _ in 0..40 {
        let t0 = Interval::new(tc - w, tc + w);
        let d = slope(t0, ub)?;
        if d.hi() < 0.0 {
            let n = tci - g_c.checked_div(d)?;
            if n.lo() > t0.lo() && n.hi() < t0.hi() {
                theta = Some(n);
                break;
            }
        }
        w *= 2.0;
    }
    let big = theta.ok_or_else(|| not_found(Interval::point(tc)))?;
    // no earlier touchdown: ∂θ foot_z < 0 on [θx, Θ.hi] × [u] gives foot_z(θ, u) > 0 on
    // [θx, θ_td(u)); below θx a cover by intervals with foot_z > 0
    let mut theta_x = None;
    let mut s = big.width().max(1e-9);
    for _ in 0..60 {
        let x = (Interval::point(big.lo()) - Interval::point(s)).lo();
        if slope(Interval::new(x.max(from.lo()), big.hi()), ub)?.hi() >= 0.0 {
            break;
        }
        theta_x = Some(x.max(from.lo()));
        if x <= from.lo() {
            break;
        }
        s *= 2.0;
    }
    let theta_x = theta_x.ok_or(IntervalError::Domain {
        op: "a monotone foot height below the touchdown",
        arg: big,
    })?;
    let mut todo = vec![(from.lo(), theta_x)];
    while let Some((lo, hi)) = todo.pop() {
        if lo >= hi {
            continue;
        }
        let i = Interval::new(lo, hi);
        if height(i, ub)?.lo() > 0.0 {
            continue;
        }
        if hi - lo < 1e-9 {
            return Err(IntervalError::Domain {
                op: "the swing foot above the ground before the touchdown",
                arg: i,
            });
        }
        let m = 0.5 * (lo + hi);
        todo.push((lo, m));
        todo.push((m, hi));
    }
    // θ̃(ζ) by Newton on models (approximate), then the rigorous remainder
    let mut tt = Tm::<K>::constant(Interval::point(tc));
    let cu = [Dual2::from_interval(Interval::ZERO); 2];
    for _ in 0..4 {
        let x = at_u(
            Dual2 {
                v: tt,
                d: [Tm::cst(1.0), Tm::cst(0.0)],
            },
            [Dual2 { v: u[0], ..cu[0] }, Dual2 { v: u[1], ..cu[1] }],
        );
        let g = b.foot_height(&x)?;
        tt = strip(tt - g.v.div(g.d[0])?);
    }
    let rho = b.foot_height(&at_u(tt, u))?.bound();
    let hull = big.hull(tt.bound());
    let d = slope(hull, ub)?;
    if d.hi() >= 0.0 {
        return Err(not_found(hull));
    }
    let model = widen(tt, -(rho.checked_div(d)?));
    let range = big.intersect(model.bound()).unwrap_or(big);
    Ok((model, range))
}

/// Integrate the set `x` with a common θ ([`tm_integrate`]) to `10⁻¹²` below the range of
/// the event angle `target(ζ)`, then advance every trajectory onto its own `target(ζ)`: with
/// `keep`, the set itself ([`tm_advance_set`]: the components' errors keep their correlation
/// into the next phase, §15); else its models ([`tm_advance`]), from which the next phase
/// restarts. Returns the set, the steps and the time elapsed; an error says whether it came
/// from the partial step (1) or the integration (0).
fn onto<const K: usize, F: TmField<K>>(
    field: &F,
    x: TmSet<K>,
    target: Tm<K>,
    opts: &FlowOptions,
    keep: bool,
) -> Result<(TmSet<K>, usize, Interval), (FlowError, usize)> {
    let len = target.bound().lo() - x.hull()[0].hi() - 1e-12;
    let (set, _, steps, el) = tm_integrate(field, x, len, opts, 0).map_err(|e| (e, 0))?;
    // each trajectory's own θ: the polynomial part with the error part as remainder
    let theta = set.models()[0];
    let (h, tol) = (opts.h_max, opts.centre_tol);
    let advanced = if keep {
        tm_advance_set(field, &set, target - theta, h, tol)
    } else {
        let xs = set.models();
        tm_advance(field, &xs, target - theta, h, tol).map(|(y, el)| (TmSet::from_models(&y), el))
    };
    let (y, el2) = advanced.map_err(|e| (e.into(), 1))?;
    Ok((y, steps, el + el2))
}

/// The set after the impact: the polynomial part `(θ⁺, k P_w, P_w, u)` from the pre-impact
/// velocities' polynomial part `P_w` and the velocity map `k(ζ)` (models), and an error part
/// in which the pre-impact velocities' error `e ∈ [e] ⊇ (B r)₁,₂` appears twice, through the
/// basis columns `(0, k̂ᵀ_{·j}, e_j, 0, 0)`: as `k̂ e` in the post-impact velocities (`k̂ = mid k`,
/// with `(k − k̂) e ∈ ([k] − k̂)[e]` added to their own entries) and as itself in `w`, which the
/// second step's correction reads — the two copies keep their correlation
/// (`proofs/validated-numerics.md` §15). θ⁺ does not depend on the velocities; θ⁺ and `u` take
/// their models' widths (and `u` the pre-impact error part's rows) on unit columns. No QR
/// here: the map `e ↦ (k e, e)` has rank 2, and a QR of it would fill the other columns with
/// rounding noise that later steps mix into θ.
fn after_impact<const K: usize>(x: &TmSet<K>, theta_plus: Tm<K>, k: &[[Tm<K>; 2]; 2]) -> TmSet<K> {
    let xm = x.models();
    let pw = [x.p[1], x.p[2]];
    let kw = |r: usize| k[r][0] * pw[0] + k[r][1] * pw[1];
    let models = [theta_plus, kw(0), kw(1), pw[0], pw[1], xm[5], xm[6]];
    let (p, mut r): (Vec<_>, Vec<_>) = models.iter().map(split).unzip();
    let b = IMatrix::from_f64(&x.basis);
    let e: Vec<Interval> = (1..3).map(|i| vdot(b.row(i), &x.r)).collect();
    let kb: [[Interval; 2]; 2] = std::array::from_fn(|i| std::array::from_fn(|j| k[i][j].bound()));
    let n = models.len();
    let mut basis = nalgebra::DMatrix::identity(n, n);
    for i in 0..2 {
        for j in 0..2 {
            let mid = kb[i][j].mid();
            basis[(1 + i, 3 + j)] = mid;
            r[1 + i] += (kb[i][j] - Interval::point(mid)) * e[j];
        }
        r[3 + i] += e[i];
    }
    TmSet { p, basis, r }
}

/// The second step's phase A with the post-impact quantities as models (the tape's
/// [`NP`] inputs, `Step::post_inputs`); the interval paths use the step's enclosures.
pub(crate) struct WithPost<'s, 'a, const K: usize> {
    pub step: &'s Step<'a>,
    pub post: Vec<Tm<K>>,
}

impl<const K: usize> IntervalField for WithPost<'_, '_, K> {
    fn dim(&self) -> usize {
        DIM
    }
    fn eval(&self, x: &[Interval]) -> R<IVec> {
        self.step.eval(x)
    }
    fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
        self.step.jacobian(x)
    }
    fn second_derivative(&self, x: &[Interval], u: &[Interval], v: &[Interval]) -> Option<R<IVec>> {
        self.step.second_derivative(x, u, v)
    }
    fn taylor_order(&self) -> usize {
        self.step.taylor_order()
    }
    fn taylor(&self, x: &[Interval], order: usize) -> Option<R<Vec<IVec>>> {
        self.step.taylor(x, order)
    }
    fn taylor_jacobian(
        &self,
        hull: &[Interval],
        e: &[Interval],
        w: &IMatrix,
        h: f64,
    ) -> Option<R<IMatrix>> {
        self.step.taylor_jacobian(hull, e, w, h)
    }
    fn clock_rate(&self, x: &[Interval]) -> Option<R<Interval>> {
        self.step.clock_rate(x)
    }
    fn input_term(&self, x: &[Interval]) -> Option<R<IVec>> {
        self.step.input_term(x)
    }
}

impl<const K: usize> TmField<K> for WithPost<'_, '_, K> {
    fn taylor_models(&self, x: &[Tm<K>], order: usize) -> R<Vec<Vec<Tm<K>>>> {
        let ranges: IVec = x.iter().map(|t| t.bound()).collect();
        Step::check_stall(&ranges)?;
        self.step.run_tape(x, order, Some(&self.post))
    }
}

/// The enclosure of `ρ_p` over a box `Z` as Taylor models in `ζ`:
/// `ρ_p(mid Z + rad Z · ζ) ∈ out(ζ)` for every `ζ ∈ [−1, 1]²`.
#[derive(Clone, Debug)]
pub struct ModelStride<const K: usize> {
    pub z: [Interval; 2],
    /// `(q̇1, q̇2)` at the second touchdown (models; the remainders hold the error parts).
    pub out: [Tm<K>; 2],
    /// Validated integration steps (both steps, all phases; partial steps not counted).
    pub steps: usize,
    /// The two touchdown angles' ranges `Θ`.
    pub touchdowns: [Interval; 2],
    /// Enclosures of the two steps' durations in seconds (each verified below `t_max`).
    pub durations: [Interval; 2],
}

impl<const K: usize> ModelStride<K> {
    /// `ζ` of a point `z` of the box (as an interval: the division is rounded).
    pub fn zeta(&self, z: [f64; 2]) -> [Interval; 2] {
        std::array::from_fn(|k| {
            (Interval::point(z[k]) - Interval::point(self.z[k].mid()))
                .checked_div(Interval::point(self.z[k].rad()))
                .unwrap_or(Interval::ENTIRE)
        })
    }

    /// The enclosure of `ρ_p(z)` at a point `z` of the box.
    pub fn at(&self, z: [f64; 2]) -> [Interval; 2] {
        let zeta = self.zeta(z);
        std::array::from_fn(|c| self.out[c].eval_interval(zeta))
    }

    /// The interval hull of the image.
    pub fn hull(&self) -> [Interval; 2] {
        [self.out[0].bound(), self.out[1].bound()]
    }
}

impl ValidatedGait<'_> {
    /// Enclose `ρ_p` over the box `z` with degree-`K` Taylor-model sets
    /// (`proofs/validated-numerics.md` §11): the same closed loop as
    /// [`ValidatedGait::stride`] (θ-parametrised, the Taylor Jacobian for the error parts as
    /// this gait's settings say), events and resets as functions of `ζ`.
    pub fn stride_models<const K: usize>(
        &self,
        z: [Interval; 2],
        opts: &FlowOptions,
    ) -> Result<ModelStride<K>, StrideFailure> {
        self.stride_models_traced(z, opts, &mut |_, _| {})
    }

    /// [`ValidatedGait::stride_models`], calling `trace(where, models)` with the state's
    /// models at the end of each phase and after the impact (for diagnostics: how the
    /// remainders and ranges grow along the stride).
    pub fn stride_models_traced<const K: usize>(
        &self,
        z: [Interval; 2],
        opts: &FlowOptions,
        trace: &mut dyn FnMut(&'static str, &[Tm<K>]),
    ) -> Result<ModelStride<K>, StrideFailure> {
        let model = |e: IntervalError| StrideFailure::Model(e.to_string());
        if !self.theta_param {
            return Err(StrideFailure::Model(
                "Taylor-model strides are θ-parametrised".into(),
            ));
        }
        let imp = self.first_impact().map_err(model)?;
        let x0 = Self::initial_models_of::<K>(&imp, z).map_err(model)?;
        let u = [x0[5], x0[6]];
        let mut x = TmSet::from_models(&x0);
        // under a force, the error part stays a set across the events and the impact (§15);
        // force-free, each phase restarts from the models, as before §15 (measured slightly
        // tighter there: the error part is then truncation, not a correlated deviation)
        let keep = self.force_bound > 0.0;
        let mut imp = imp;
        let mut post: Vec<Tm<K>> = Vec::new();
        let mut steps = 0;
        let mut touchdowns = [Interval::ZERO; 2];
        let mut durations = [Interval::ZERO; 2];
        let t_max = crate::biped::StepOptions::default().t_max;
        for index in 0..2 {
            let fail = |part: &'static str| {
                move |err: FlowError| StrideFailure::Flow {
                    step: index,
                    part,
                    err,
                }
            };
            let flow_err = |part: &'static str| move |e: IntervalError| fail(part)(e.into());
            let mut a = self.step(index, &imp, Phase::Corrected);
            a.post_inputs = index == 1;
            let fa = WithPost {
                step: &a,
                post: post.clone(),
            };
            let mut elapsed = Interval::ZERO;
            if index == 1 {
                // from θ⁺(ζ) to the top of its range, then a common θ
                let theta = x.models()[0];
                let top = theta.bound().hi();
                let tau = Tm::constant(Interval::point(top)) - theta;
                let (y, el) = if keep {
                    tm_advance_set(&fa, &x, tau, opts.h_max, opts.centre_tol)
                } else {
                    tm_advance(&fa, &x.models(), tau, opts.h_max, opts.centre_tol).map(
                        |(mut y, el)| {
                            // every trajectory is at `top` (τ holds θ⁺'s remainder)
                            y[0] = Tm::constant(Interval::point(top));
                            (TmSet::from_models(&y), el)
                        },
                    )
                }
                .map_err(flow_err("phase A (start at θ⁺)"))?;
                x = y;
                elapsed += el;
            }
            // phase A to σ = 1, phase B to the touchdown θ_td(ζ)
            let theta_a =
                Interval::point(a.base.theta_plus) + a.span() * Interval::point(CORRECTION_SPAN);
            let (y, n, el) =
                onto(&fa, x, Tm::constant(theta_a), opts, keep).map_err(|(e, last)| {
                    fail(["phase A (σ < 1)", "phase A (onto σ = 1)"][last])(e)
                })?;
            (x, steps, elapsed) = (y, steps + n, elapsed + el);
            trace(["step 1, σ = 1", "step 2, σ = 1"][index], &x.models());
            if keep && index == 1 {
                // the correction, which reads w, is over: phase B restarts from the models
                // (measured: G0's forced box ends 1.3× tighter so, §15)
                x = TmSet::from_models(&x.models());
            }
            let b = self.step(index, &imp, Phase::Nominal);
            let (td, range) =
                touchdown_models(&b, u, theta_a).map_err(flow_err("phase B (touchdown)"))?;
            check_phase_limit(&b, range).map_err(model)?;
            touchdowns[index] = range;
            let (y, n, el) = onto(&b, x, td, opts, keep).map_err(|(e, last)| {
                fail(["phase B (to touchdown)", "phase B (onto the touchdown)"][last])(e)
            })?;
            (x, steps, elapsed) = (y, steps + n, elapsed + el);
            trace(
                ["step 1, touchdown", "step 2, touchdown"][index],
                &x.models(),
            );
            durations[index] = elapsed;
            if elapsed.hi() >= t_max {
                return Err(StrideFailure::Model(format!(
                    "step {index} may last {elapsed} s, not verified below t_max = {t_max} s"
                )));
            }
            if index == 1 {
                break;
            }
            // the impact at (θ_td(ζ), u(ζ)) with the pre-impact velocity w(ζ) = (q̇1, q̇2)
            let amp = b.bump_amplitudes(u).map_err(model)?;
            let cv = b.nominal(td, &amp).map_err(model)?;
            let q = Step::config(td, &cv);
            let im = impact_of(self.biped, &q, &surface_velocity_basis(&cv), solve_models)
                .map_err(model)?;
            let xm = x.models();
            let w = [xm[1], xm[2]];
            let lin = |row: &[Tm<K>; 2]| (row[0] * w[0] + row[1] * w[1]).bound();
            let fz = lin(&im.impulse[2]);
            if fz.lo() <= 0.0 {
                return Err(model(IntervalError::Domain {
                    op: "a positive vertical impact impulse",
                    arg: fz,
                }));
            }
            let vz = lin(&im.liftoff[2]);
            if vz.lo() < 0.0 {
                return Err(model(IntervalError::Domain {
                    op: "lift-off of the old stance foot",
                    arg: vz,
                }));
            }
            x = if keep {
                after_impact(&x, im.q[1], &[im.k[0], im.k[1]])
            } else {
                let kw = |r: usize| im.k[r][0] * w[0] + im.k[r][1] * w[1];
                TmSet::from_models(&[im.q[1], kw(0), kw(1), w[0], w[1], u[0], u[1]])
            };
            trace("after the impact", &x.models());
            post = (1..9)
                .map(|i| im.q[i])
                .chain((1..9).flat_map(|i| im.k[i]))
                .collect();
            imp = ImpactMap {
                q: im.q.map(|t| t.bound()),
                k: im.k.map(|r| r.map(|t| t.bound())),
                liftoff: im.liftoff.map(|r| r.map(|t| t.bound())),
                impulse: im.impulse.map(|r| r.map(|t| t.bound())),
            };
        }
        let xm = x.models();
        Ok(ModelStride {
            z,
            out: [xm[1], xm[2]],
            steps,
            touchdowns,
            durations,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::biped::GaitFile;

    /// `x(ζ) = A(ζ)⁻¹ b(ζ)` for a 2×2 system with entries affine in `ζ` (Cramer's rule by
    /// hand): the models contain the exact solution at grid points, narrowly, and a system
    /// singular at the centre is refused.
    /// [`after_impact`] on a pre-impact set whose velocity error is correlated (a rotated
    /// box): the true post-impact states `(θ⁺, k w, w, u)` — `w` at the error's corners, `k`
    /// at its interval's ends — lie in the new set, and `q̇⁺ − k̂ w` is narrow over the new
    /// error part (only `([k] − k̂)[e]` is left), where the models' route (independent
    /// remainders on `q̇⁺` and `w`) makes it `(|k̂| + 1)`-times the error wide.
    #[test]
    fn the_impact_keeps_one_error_for_both_copies_of_the_velocities() {
        let pt = Interval::point;
        let z = [
            Interval::centered(-0.3, 0.01),
            Interval::centered(1.38, 0.01),
        ];
        let v = |i: usize| Tm::<6>::var(z[i], i);
        let c = |x: f64| Tm::<6>::constant(pt(x));
        let (d, cs, sn) = (1e-4, 0.8, 0.6);
        let mut basis = nalgebra::DMatrix::identity(DIM, DIM);
        basis[(1, 1)] = cs;
        basis[(1, 2)] = -sn;
        basis[(2, 1)] = sn;
        basis[(2, 2)] = cs;
        let mut r = vec![Interval::ZERO; DIM];
        r[1] = Interval::new(-d, d);
        r[2] = Interval::new(-d / 2.0, d / 2.0);
        let pre = TmSet {
            p: vec![c(0.34), v(0), v(1), c(-0.3), c(1.38), v(0), v(1)],
            basis,
            r,
        };
        let k = [
            [
                Tm::constant(Interval::new(0.9, 0.9 + 1e-7))
                    + Tm::var(Interval::centered(0.0, 0.01), 0),
                c(0.2),
            ],
            [c(-0.1), Tm::constant(Interval::new(1.1, 1.1 + 1e-7))],
        ];
        let theta_plus = c(-0.3) + Tm::var(Interval::centered(0.0, 1e-3), 1);
        let post = after_impact(&pre, theta_plus, &k);
        for zeta in [[0.0, 0.0], [1.0, -1.0], [-1.0, 1.0], [0.4, 0.7]] {
            let e = post.at(zeta);
            let w0 = [pre.p[1].eval(zeta).mid(), pre.p[2].eval(zeta).mid()];
            for (a, b) in [(d, d / 2.0), (d, -d / 2.0), (-d, d / 2.0), (-d, -d / 2.0)] {
                let w = [w0[0] + cs * a - sn * b, w0[1] + sn * a + cs * b];
                for end in [0, 1] {
                    let kk = |i: usize, j: usize| {
                        let x = k[i][j].eval(zeta);
                        if end == 0 { x.lo() } else { x.hi() }
                    };
                    let x = [
                        theta_plus.eval(zeta).mid(),
                        kk(0, 0) * w[0] + kk(0, 1) * w[1],
                        kk(1, 0) * w[0] + kk(1, 1) * w[1],
                        w[0],
                        w[1],
                        pre.p[5].eval(zeta).mid(),
                        pre.p[6].eval(zeta).mid(),
                    ];
                    assert!(
                        (0..DIM).all(|i| e[i].inflate(1e-12).contains(x[i])),
                        "ζ {zeta:?}, corner ({a}, {b}), k end {end}: {e:?} misses {x:?}"
                    );
                }
            }
        }
        // q̇⁺₁ − k̂₀₀ w₀ − k̂₀₁ w₁ over the error part: Σⱼ (B₁ⱼ − k̂₀₀ B₃ⱼ − k̂₀₁ B₄ⱼ) rⱼ
        let kh = [k[0][0].bound().mid(), k[0][1].bound().mid()];
        let bi = IMatrix::from_f64(&post.basis);
        let g: Vec<Interval> = (0..DIM)
            .map(|j| bi[(1, j)] - pt(kh[0]) * bi[(3, j)] - pt(kh[1]) * bi[(4, j)])
            .collect();
        let kept = vdot(&g, &post.r).width();
        let boxed = TmSet::from_models(&post.models());
        let bb = IMatrix::from_f64(&boxed.basis);
        let g: Vec<Interval> = (0..DIM)
            .map(|j| bb[(1, j)] - pt(kh[0]) * bb[(3, j)] - pt(kh[1]) * bb[(4, j)])
            .collect();
        let lost = vdot(&g, &boxed.r).width();
        // ([k] − k̂)[e] (0.01 · 1.1e-4 each way) and k's own widths times P_w are all that is
        // left: measured 0.022 d, against 4.8 d for the models' route
        assert!(
            kept < 0.03 * d,
            "q̇⁺ − k̂ w over the new error part: {kept:e}"
        );
        assert!(
            lost > 3.0 * d,
            "the same over the models' remainders: {lost:e}"
        );
    }

    #[test]
    fn model_solve_contains_cramer() {
        let v = |j: usize, r: f64| Tm::<4>::var(Interval::centered(0.0, r), j);
        let c = |x: f64| Tm::<4>::cst(x);
        let a = vec![
            vec![c(2.0) + v(0, 0.3), v(1, 0.2)],
            vec![c(0.5), c(3.0) - v(0, 0.1)],
        ];
        let rhs = [vec![c(1.0), v(1, 0.5)], vec![c(0.0) + v(0, 1.0), c(-2.0)]];
        let x = solve_models(&a, &rhs).unwrap();
        let mut widest: f64 = 0.0;
        for z0 in [-1.0, -0.5, 0.0, 0.7, 1.0] {
            for z1 in [-1.0, 0.0, 0.3, 1.0] {
                let (a00, a01, a10, a11) = (2.0 + 0.3 * z0, 0.2 * z1, 0.5, 3.0 - 0.1 * z0);
                let det = a00 * a11 - a01 * a10;
                for (k, b) in [[1.0, 0.5 * z1], [z0, -2.0]].iter().enumerate() {
                    let exact = [
                        (b[0] * a11 - a01 * b[1]) / det,
                        (a00 * b[1] - a10 * b[0]) / det,
                    ];
                    for i in 0..2 {
                        let e = x[k][i].eval([z0, z1]);
                        assert!(
                            e.inflate(1e-14).contains(exact[i]),
                            "column {k} row {i} at ({z0}, {z1}): {e} misses {}",
                            exact[i]
                        );
                        widest = widest.max(e.width());
                    }
                }
            }
        }
        // degree 4 over entries varying by ±15 %: the truncation is a few 1e-4 at most
        assert!(widest < 1e-3, "widest {widest:e}");
        let singular = vec![vec![c(1.0), c(2.0)], vec![c(2.0), c(4.0)]];
        assert!(solve_models(&singular, &rhs).is_err());
    }

    /// The tape with the post-impact quantities as inputs (`Step::post_inputs`, the second
    /// step's phase A) computes what the tape with them as constants does: equal at a point
    /// with the enclosures appended, and, with models that move each of the 24 inputs by its
    /// own amount `10⁻⁴ (i + 1) ζ₀`, at sampled `ζ` it meets the constant tape of a step whose
    /// `q⁺`, `K` are moved by the same amounts (so the inputs' order is the one `constraints`
    /// reads).
    #[test]
    fn post_impact_inputs_on_the_tape_match_the_constants() {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
        let g = &gaits[0];
        let vg = ValidatedGait::new(&biped, &g.steps).unwrap();
        let imp = vg.first_impact().unwrap();
        let plain = vg.step(1, &imp, Phase::Corrected);
        let mut with = vg.step(1, &imp, Phase::Corrected);
        with.post_inputs = true;
        let zs = g.fixed_point.map(Interval::point);
        let kz = |i: usize| imp.k[i][0] * zs[0] + imp.k[i][1] * zs[1];
        let x = vec![
            imp.q[1] + Interval::point(0.01),
            kz(0),
            kz(1),
            zs[0],
            zs[1],
            zs[0],
            zs[1],
        ];
        let order = 6;
        assert_eq!(
            plain.run_tape(&x, order, None).unwrap(),
            with.run_tape(&x, order, None).unwrap()
        );
        let shift = |i: usize| 1e-4 * (i + 1) as f64;
        let post: Vec<Tm<3>> = with
            .post_hull()
            .iter()
            .enumerate()
            .map(|(i, &h)| Tm::constant(h) + Tm::var(Interval::centered(0.0, shift(i)), 0))
            .collect();
        let xm: Vec<Tm<3>> = x.iter().map(|&v| Tm::constant(v)).collect();
        let cm = with.run_tape(&xm, order, Some(&post)).unwrap();
        for z0 in [-1.0, 0.5, 1.0] {
            let mut moved = imp.clone();
            for i in 0..NP {
                let d = Interval::point(shift(i) * z0);
                if i < 8 {
                    moved.q[1 + i] += d;
                } else {
                    moved.k[1 + (i - 8) / 2][(i - 8) % 2] += d;
                }
            }
            let c = vg
                .step(1, &moved, Phase::Corrected)
                .run_tape(&x, order, None)
                .unwrap();
            for k in 0..=order {
                for i in 0..DIM {
                    let m = cm[k][i].eval([z0, 0.0]);
                    assert!(
                        m.intersect(c[k][i]).is_some(),
                        "order {k}, component {i}, ζ₀ = {z0}: {m} vs {}",
                        c[k][i]
                    );
                }
            }
            // and the shift is seen: the first order of q̇2 differs from the unmoved one
            if z0 == 1.0 {
                let c0 = plain.run_tape(&x, order, None).unwrap();
                assert!(c0[1][2].intersect(c[1][2]).is_none());
            }
        }
    }

    /// The first step's touchdown over a box of `u` (r = 10⁻³ at G0's fixed point): at
    /// points of the box the foot height changes sign across the model's enclosure of
    /// `θ_td` (a true root bracket, by the interval foot height at the bracket's two ends),
    /// and the impact on models at configurations that vary with `ζ` (the touchdown posture
    /// with `θ = θ_td + 2·10⁻³ ζ₀`: on the built-in gaits the event controller's bump vanishes
    /// at the touchdown, so `θ_td` and the touchdown posture do not depend on `u`) holds the
    /// interval impact at the points, narrowly.
    #[test]
    fn touchdown_and_impact_on_models_hold_the_pointwise_ones() {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
        let g = &gaits[0];
        let vg = ValidatedGait::new(&biped, &g.steps).unwrap();
        let zs = g.fixed_point;
        let r = 1e-3;
        let z = [Interval::centered(zs[0], r), Interval::centered(zs[1], r)];
        let imp = vg.first_impact().unwrap();
        let x = ValidatedGait::initial_models_of::<4>(&imp, z).unwrap();
        let u = [x[5], x[6]];
        let b = vg.step(0, &imp, Phase::Nominal);
        let from =
            Interval::point(b.base.theta_plus + 0.3 * (b.base.theta_minus - b.base.theta_plus));
        let (td, range) = touchdown_models(&b, u, from).unwrap();
        assert!(range.contains(b.base.theta_minus), "{range}");
        let amp = b.bump_amplitudes(u).unwrap();
        let dt = 2e-3;
        let th = td + Tm::var(Interval::centered(0.0, dt), 0);
        let cv = b.nominal(th, &amp).unwrap();
        let q = Step::config(th, &cv);
        let im = impact_of(&biped, &q, &surface_velocity_basis(&cv), solve_models).unwrap();
        for zeta in [[0.0, 0.0], [1.0, 1.0], [-1.0, 0.4], [0.6, -1.0]] {
            let up = [0, 1].map(|k| Interval::point(z[k].mid() + z[k].rad() * zeta[k]));
            let e = td.eval(zeta);
            assert!(e.width() < 1e-9, "pointwise θ_td width {}", e.width());
            let h = |t: f64| b.foot_height(&at_u(Interval::point(t), up)).unwrap();
            let (lo, hi) = (e.lo() - 1e-12, e.hi() + 1e-12);
            assert!(
                h(lo).lo() > 0.0 && h(hi).hi() < 0.0,
                "ζ = {zeta:?}: foot heights {} / {} around {e}",
                h(lo),
                h(hi)
            );
            // the interval impact at this point's θ (a narrow box)
            let th = Interval::new(lo, hi) + Interval::point(dt * zeta[0]);
            let ampi = b.bump_amplitudes(up).unwrap();
            let cvi = b.nominal(th, &ampi).unwrap();
            let pi = impact_map(
                &biped,
                &Step::config(th, &cvi),
                &surface_velocity_basis(&cvi),
            )
            .unwrap();
            for i in 0..9 {
                let m = im.q[i].eval(zeta);
                assert!(
                    m.intersect(pi.q[i]).is_some(),
                    "q⁺[{i}]: {m} vs {}",
                    pi.q[i]
                );
                for c in 0..2 {
                    let m = im.k[i][c].eval(zeta);
                    assert!(
                        m.intersect(pi.k[i][c]).is_some(),
                        "K[{i}][{c}]: {m} vs {}",
                        pi.k[i][c]
                    );
                    // pointwise narrow against the spread over the box (measured: the widest
                    // 2.2e-6 where K[1][1] spreads over 8.9e-2)
                    let spread = im.k[i][c].bound().width();
                    assert!(
                        m.width() < 1e-9 + 1e-3 * spread,
                        "K[{i}][{c}] pointwise width {} against a spread {spread}",
                        m.width()
                    );
                }
            }
        }
    }
}
