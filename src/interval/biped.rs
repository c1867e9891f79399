//! Validated enclosure of the biped's restricted Poincaré map `ρ_p` over a box of `z`
//! (issue 15): the closed loop of `src/biped` — impact, relabelling, the event controller's
//! update, the post-impact correction and the zero dynamics to the next touchdown, twice —
//! evaluated in outward-rounded interval arithmetic and integrated by the Lohner method of
//! [`super::flow`].
//!
//! **State.** `x = (θ, q̇1, q̇2, w1, w2, u1, u2)`: the phase `θ = q2`, the two zero-dynamics
//! velocities, the pre-impact `z = w` of the current step (it fixes the post-impact
//! correction) and the stride's input `z = u` (it fixes the event controller's update of the
//! constraints for both steps). `w` and `u` are constant along a step. The stance yaw `q1` is
//! left out: joint 1 turns about the world vertical, gravity is vertical, so `D`, the bias,
//! the foot height and the impact are invariant under `q1` (checked on the model in
//! [`ValidatedGait::new`]) and `ρ_p` does not depend on it (`src/biped/stride.rs`).
//!
//! **One step** = phase A (corrected constraints, `σ < 1`) up to the surface `σ = 1`
//! (`s = CORRECTION_SPAN`, where the correction spline ends; it is C² there, and each phase
//! uses a polynomial field), then phase B (nominal constraints) up to the touchdown
//! `foot_z = 0`, then the impact. The touchdown is armed from `s ≥ IMPACT_ARMED = σ = 1`, so
//! phase B's first crossing is the float code's event. Before the touchdown no early crossing
//! is missed: the event machinery verifies `g < 0` on every step's a-priori box, or, where a
//! wide set is crossed from a straddling position, that `g` increases along every trajectory
//! on every step that may reach it (`proofs/validated-numerics.md` §5). Integrated in the
//! phase `θ` by default (`ValidatedGait::theta_param`).
//!
//! What is *not* validated here (only sampled, as before): the scuff, knee and normal-force
//! conditions of phase A (the robot falls there in no sample of the fitted region). See
//! `proofs/validated-numerics.md` §9.

#![allow(clippy::needless_range_loop)] // joint, row and column indices run over several parallel arrays

use super::flow::{
    self, EventFunction, FlowError, FlowOptions, IntervalField, IntervalMap, LohnerSet,
};
use super::linalg::{self, IMatrix, IVec, vmid, vpoint};
use super::rbd::{
    Dual2, IDual, IHyper, IJet2, IReal, IScalar, crba_from, kinematics, mass_weighted_com_jacobian,
    point_jacobian, point_position, rnea_from,
};
use super::tape::{Rec, Tape, record};
use super::tm::{Tm, index};
use super::tm_flow::{TmField, TmSet, tm_integrate};
use super::{Interval, IntervalError};
use crate::biped::Biped;
use crate::biped::constraints::{CORRECTION_SPAN, DEGREE, NA, StepConstraints};
use crate::biped::dynamics::{IMPACT_ARMED, PHASE_MAX, THETA_DOT_MIN};
use crate::biped::event::{CONTROL_BUMP, EventLaw};
use crate::biped::model::MIRRORED;
use crate::biped::stride::GaitSteps;
use nalgebra::DMatrix;
use num_rational::BigRational;

/// Dimension of the validated state `(θ, q̇1, q̇2, w1, w2, u1, u2)`.
pub mod stride_cache;
mod tm_stride;
pub use tm_stride::ModelStride;

pub const DIM: usize = 7;
/// Order `K` of the Taylor method of the centre (`proofs/validated-numerics.md` §4a).
pub const TAYLOR_ORDER: usize = 10;
type R<T> = Result<T, IntervalError>;

/// A gait prepared for validated strides.
pub struct ValidatedGait<'a> {
    pub biped: &'a Biped,
    pub gait: &'a GaitSteps,
    /// Order of the Taylor centre (default [`TAYLOR_ORDER`]; ≥ 2).
    pub taylor_order: usize,
    /// Enclose each step's flow Jacobian by the high-order Taylor form over the set's hull
    /// (`proofs/validated-numerics.md` §4b) instead of the order-2 form over the a-priori box:
    /// ~4.7× the cost per step, but boxes up to 1e-6 (and wider, see the README) close. Off by
    /// default.
    pub taylor_jacobian: bool,
    /// With `taylor_jacobian`: enclose the Jacobian's Taylor coefficients of orders
    /// `1..=centred_orders` in the centred form `V_m(x̂) + ∂V_m(X)(X − x̂)` (second-order jets,
    /// [`IJet2`], over the set's hull) instead of `V_m(X)` (`proofs/validated-numerics.md`
    /// §4c), and every Jacobian of the field over a box likewise. The naive form over a hull
    /// of width 5·10⁻⁵ is ~40× wider than the linearised range (the dependency effect of
    /// interval products in the rigid-body algorithms); the centred one is not. 0 (default):
    /// off; 3 is what the README's rows use.
    pub centred_orders: usize,
    /// Integrate in the phase `θ` instead of time (`dx/dθ = f(x)/θ̇`, on by default): every
    /// point of a set then reaches `σ = 1` at the same `θ`, the touchdown's spread is only that
    /// of `θ_td(u)`, and the strong `θ`-dependence of the post-impact field is no longer a
    /// coupling between states (`proofs/validated-numerics.md` §9). Off: time, as the float
    /// code integrates.
    pub theta_param: bool,
    /// A bound `F̄ ≥ 0` (N) on a horizontal force at the pelvis, `|F(t)| ≤ F̄` with any history
    /// or state dependence: the enclosures are then of the differential inclusion, every such
    /// force at once ([`IntervalField::input_term`], `proofs/validated-numerics.md` §14).
    /// 0 (default): the force-free map.
    pub force_bound: f64,
}

/// Which part of a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// `σ < 1`: nominal plus correction.
    Corrected,
    /// `σ ≥ 1`: nominal only.
    Nominal,
}

/// What the step's field needs besides the state.
struct Step<'a> {
    biped: &'a Biped,
    base: &'a StepConstraints,
    law: Option<&'a EventLaw>,
    /// 0 for the first step of the stride, 1 for the second (selects the law's direction).
    index: usize,
    /// Post-impact configuration (relabelled), `q1` ignored.
    q_plus: [Interval; 9],
    /// Post-impact (relabelled) velocity = `K w`.
    k: [[Interval; 2]; 9],
    phase: Phase,
    /// Order `K` of the Taylor method for the centre (0: off).
    taylor: usize,
    /// Use the high-order Taylor Jacobian (`IntervalField::taylor_jacobian`).
    taylor_jacobian: bool,
    /// Its coefficients of orders `1..=centred` in the centred form (0: none).
    centred: usize,
    /// Parametrise by the phase `θ` instead of time: the field divided by `θ̇`.
    theta_param: bool,
    /// Record the tape with the post-impact quantities the correction reads (`θ⁺`,
    /// `q⁺_3…q⁺_9`, rows 2–9 of `K`: [`NP`] inputs after the state, constant in time) as
    /// inputs instead of constants, so that Taylor models of them can be passed in
    /// (`tm_stride`, the second step's phase A). Interval and dual evaluations append the
    /// enclosures `q_plus`, `k`.
    post_inputs: bool,
    /// The field recorded for the Taylor method (on first use).
    tape: std::sync::OnceLock<Tape>,
    /// `F̄` of [`ValidatedGait::force_bound`] (0: no input).
    force: f64,
}

/// Number of post-impact inputs of a tape with `post_inputs`: `q⁺_2…q⁺_9` and rows 2–9 of `K`.
const NP: usize = 8 + 16;

fn lift<T: IReal>(x: Interval) -> T {
    T::from_interval(x)
}

/// The constraint values `h, h', h''` (per θ) at `θ`, for the stride input `u`.
struct Cv<T> {
    h: [T; NA],
    dh: [T; NA],
    ddh: [T; NA],
}

/// Bézier value and first two `s`-derivatives (de Casteljau, as `src/biped/bezier.rs`; the
/// coefficient differences are enclosed exactly, not rounded).
fn bezier<T: IReal>(alpha: &[f64; DEGREE + 1], s: T) -> (T, T, T) {
    let one = T::cst(1.0);
    let cast = |c: &[Interval]| -> T {
        let mut b: Vec<T> = c.iter().map(|&x| lift(x)).collect();
        let m = b.len();
        for r in 1..m {
            for k in 0..m - r {
                b[k] = (one - s) * b[k] + s * b[k + 1];
            }
        }
        b[0]
    };
    let m = DEGREE as f64;
    let a: Vec<Interval> = alpha.iter().map(|&x| Interval::point(x)).collect();
    let d1: Vec<Interval> = (0..DEGREE).map(|k| a[k + 1] - a[k]).collect();
    let d2: Vec<Interval> = (0..DEGREE - 1).map(|k| d1[k + 1] - d1[k]).collect();
    (
        cast(&a),
        T::cst(m) * cast(&d1),
        T::cst(m * (m - 1.0)) * cast(&d2),
    )
}

impl Step<'_> {
    fn span(&self) -> Interval {
        Interval::point(self.base.theta_minus) - Interval::point(self.base.theta_plus)
    }

    /// The event controller's parameters `a_i(u)` times the knob directions: the per-joint
    /// amplitude `c_j(u)` of the bump `CONTROL_BUMP` added to the step's coefficients.
    fn bump_amplitudes<T: IReal>(&self, u: [T; 2]) -> R<[T; NA]> {
        let zero = T::cst(0.0);
        let mut c = [zero; NA];
        let Some(law) = self.law else {
            return Ok(c);
        };
        let du = [u[0] - T::cst(law.z_star[0]), u[1] - T::cst(law.z_star[1])];
        for (dir, g) in law.directions.iter().zip(&law.gain) {
            let lin = T::cst(g[0]) * du[0] + T::cst(g[1]) * du[1];
            let a = match law.limit {
                Some(l) => T::cst(l) * lin.div(T::cst(l))?.tanh(),
                None => lin,
            };
            for (cj, &dj) in c.iter_mut().zip(&dir[self.index]) {
                if dj != 0.0 {
                    *cj = *cj + a * T::cst(dj);
                }
            }
        }
        Ok(c)
    }

    /// Nominal constraint values at `θ` (the event controller's update included).
    fn nominal<T: IReal>(&self, theta: T, amp: &[T; NA]) -> R<Cv<T>> {
        let span: T = lift(self.span());
        let s = (theta - T::cst(self.base.theta_plus)).div(span)?;
        let (b, bd, bdd) = bezier(&CONTROL_BUMP, s);
        let zero = T::cst(0.0);
        let mut out = Cv {
            h: [zero; NA],
            dh: [zero; NA],
            ddh: [zero; NA],
        };
        let span2 = span * span;
        for j in 0..NA {
            let (v, d, dd) = bezier(&self.base.alpha[j], s);
            out.h[j] = v + amp[j] * b;
            out.dh[j] = (d + amp[j] * bd).div(span)?;
            out.ddh[j] = (dd + amp[j] * bdd).div(span2)?;
        }
        Ok(out)
    }

    /// The constraint values of the phase at `θ`, for `w` and `u`; `post`: the post-impact
    /// quantities as values (the [`NP`] tape inputs), else `q_plus` and `k`.
    fn constraints<T: IReal>(
        &self,
        theta: T,
        w: [T; 2],
        amp: &[T; NA],
        post: Option<&[T]>,
    ) -> R<Cv<T>> {
        let mut out = self.nominal(theta, amp)?;
        if self.phase == Phase::Nominal {
            return Ok(out);
        }
        // q⁺_i (i ≥ 1) and K_ic (i ≥ 1) from `post` or the enclosures
        let qp = |i: usize| post.map_or_else(|| lift::<T>(self.q_plus[i]), |p| p[i - 1]);
        let kk = |i: usize, c: usize| {
            post.map_or_else(|| lift::<T>(self.k[i][c]), |p| p[8 + 2 * (i - 1) + c])
        };
        // correction_for: y0 = q⁺_a − h(θ⁺), v0 = q̇⁺_a / θ̇⁺ − h'(θ⁺), q̇⁺ = K w
        let tp: T = qp(1);
        let at_plus = self.nominal(tp, amp)?;
        let kw = |i: usize| kk(i, 0) * w[0] + kk(i, 1) * w[1];
        let theta_dot_plus = kw(1);
        let dc: T = lift(self.span() * Interval::point(CORRECTION_SPAN));
        let sigma = (theta - T::cst(self.base.theta_plus)).div(dc)?;
        let one = T::cst(1.0);
        let wgt = one - sigma;
        let w2 = wgt * wgt;
        let w3 = w2 * wgt;
        let f0 = w3 * (one + T::cst(3.0) * sigma);
        let f0d = (T::cst(-12.0) * sigma * w2).div(dc)?;
        let f0dd = (T::cst(-12.0) * wgt * (one - T::cst(3.0) * sigma)).div(dc * dc)?;
        let f1 = sigma * w3 * dc;
        let f1d = w2 * (one - T::cst(4.0) * sigma);
        let f1dd = (T::cst(6.0) * wgt * (T::cst(2.0) * sigma - one)).div(dc)?;
        for j in 0..NA {
            let y0 = qp(2 + j) - at_plus.h[j];
            let v0 = kw(2 + j).div(theta_dot_plus)? - at_plus.dh[j];
            out.h[j] = out.h[j] + y0 * f0 + v0 * f1;
            out.dh[j] = out.dh[j] + y0 * f0d + v0 * f1d;
            out.ddh[j] = out.ddh[j] + y0 * f0dd + v0 * f1dd;
        }
        Ok(out)
    }

    /// The configuration on the constraint surface (`q1 = 0`).
    fn config<T: IReal>(theta: T, cv: &Cv<T>) -> [T; 9] {
        let mut q = [T::cst(0.0); 9];
        q[1] = theta;
        q[2..].copy_from_slice(&cv.h);
        q
    }

    /// The zero-dynamics vector field at `x`.
    fn field<T: IReal>(&self, x: &[T]) -> R<[T; DIM]> {
        let (theta, v1, v2) = (x[0], x[1], x[2]);
        let amp = self.bump_amplitudes([x[5], x[6]])?;
        let post = (x.len() > DIM).then(|| &x[DIM..]);
        let cv = self.constraints(theta, [x[3], x[4]], &amp, post)?;
        let q = Self::config(theta, &cv);
        let mut qd = [T::cst(0.0); 9];
        qd[0] = v1;
        qd[1] = v2;
        let mut qdd = [T::cst(0.0); 9];
        let v22 = v2 * v2;
        for a in 0..NA {
            qd[2 + a] = cv.dh[a] * v2;
            qdd[2 + a] = cv.ddh[a] * v22;
        }
        let m = &self.biped.model;
        let kin = kinematics(m, &q);
        let d = crba_from(m, &kin);
        // RNEA(q, q̇, c) = D c + bias, c = h'' q̇2²
        let tau = rnea_from(m, &kin, &qd, &qdd, true);
        let n = 9;
        let col2 =
            |r: usize| (0..NA).fold(d[r * n + 1], |acc, a| acc + d[r * n + 2 + a] * cv.dh[a]);
        let (a11, a12, a21, a22) = (d[0], col2(0), d[n], col2(1));
        let zero = T::cst(0.0);
        let (r1, r2) = (zero - tau[0], zero - tau[1]);
        let det = a11 * a22 - a12 * a21;
        let qdd1 = (r1 * a22 - a12 * r2).div(det)?;
        let qdd2 = (a11 * r2 - a21 * r1).div(det)?;
        if self.theta_param {
            // d/dθ = (1/θ̇) d/dt, θ̇ = q̇2 > THETA_DOT_MIN (checked on every box)
            return Ok([
                T::cst(1.0),
                qdd1.div(v2)?,
                qdd2.div(v2)?,
                zero,
                zero,
                zero,
                zero,
            ]);
        }
        Ok([v2, qdd1, qdd2, zero, zero, zero, zero])
    }

    /// The float code's stall fall: `θ̇ > THETA_DOT_MIN` on every box the flow is evaluated on
    /// (the a-priori enclosures contain every trajectory, so this proves no stall).
    fn check_stall(x: &[Interval]) -> R<()> {
        if x[2].lo() <= THETA_DOT_MIN {
            return Err(IntervalError::Domain {
                op: "the phase rate above THETA_DOT_MIN (stall)",
                arg: x[2],
            });
        }
        Ok(())
    }

    fn tape(&self) -> R<&Tape> {
        if let Some(t) = self.tape.get() {
            return Ok(t);
        }
        let n = if self.post_inputs { DIM + NP } else { DIM };
        let mut constant = vec![true; n];
        constant[..3].fill(false);
        let t = record(n, &constant, |r| {
            self.field(r).map(|f| {
                let mut out = f.to_vec();
                out.resize(n, Rec::cst(0.0));
                out
            })
        })?;
        Ok(self.tape.get_or_init(|| t))
    }

    /// The enclosures of the [`NP`] post-impact inputs.
    fn post_hull(&self) -> [Interval; NP] {
        std::array::from_fn(|i| {
            if i < 8 {
                self.q_plus[1 + i]
            } else {
                self.k[1 + (i - 8) / 2][(i - 8) % 2]
            }
        })
    }

    /// The tape's solution coefficients at the state `x` (`DIM` entries), with the post-impact
    /// inputs `post` (or their enclosures) appended when the tape has them; the state's
    /// coefficients only.
    fn run_tape<C: IReal>(&self, x: &[C], order: usize, post: Option<&[C]>) -> R<Vec<Vec<C>>> {
        let tape = self.tape()?;
        if !self.post_inputs {
            return tape.solution_coefficients_of(x, order);
        }
        let mut xx = x.to_vec();
        match post {
            Some(p) if p.len() == NP => xx.extend_from_slice(p),
            Some(_) => return Err(IntervalError::Dimension("post-impact inputs".into())),
            None => xx.extend(self.post_hull().map(C::from_interval)),
        }
        let mut c = tape.solution_coefficients_of(&xx, order)?;
        for ck in &mut c {
            ck.truncate(DIM);
        }
        Ok(c)
    }

    /// A box containing the change of the field at every `y ∈ x` by a horizontal pelvis force
    /// `|F| ≤ F̄` (`self.force`). In the zero dynamics (as `biped::dynamics::zd_accel`) the
    /// force adds `τ_j = J_jᵀ F` (J_j = ∂p/∂q_j, p the pelvis point) to the two unactuated
    /// rows, so `(q̈1, q̈2)` change by `M F` with `M = A⁻¹ [J₀ J₁]ᵀ` (A the 2 × 2 reduced mass
    /// matrix of [`Step::field`], horizontal components of J); per row
    /// `|(M F)_i| ≤ F̄ √(mag M_i0² + mag M_i1²)` (Cauchy–Schwarz over the disc, which no
    /// heading or mirror changes), divided by `θ̇` when θ-parametrised. The other components
    /// (θ, the correction's and the stride's parameters) get none.
    fn force_term(&self, x: &[Interval]) -> R<IVec> {
        Self::check_stall(x)?;
        let amp = self.bump_amplitudes([x[5], x[6]])?;
        let cv = self.constraints(x[0], [x[3], x[4]], &amp, None)?;
        let q = Self::config(x[0], &cv);
        let m = &self.biped.model;
        let kin = kinematics(m, &q);
        let d = crba_from(m, &kin);
        let n = 9;
        let col2 =
            |r: usize| (0..NA).fold(d[r * n + 1], |acc, a| acc + d[r * n + 2 + a] * cv.dh[a]);
        let (a11, a12, a21, a22) = (d[0], col2(0), d[n], col2(1));
        let det = a11 * a22 - a12 * a21;
        let p = point_position(&kin, self.biped.torso, &self.biped.pelvis);
        let jac = point_jacobian(m, &kin, self.biped.torso, &p);
        let fbar = Interval::point(self.force);
        let row = |c: [Interval; 2]| -> R<Interval> {
            // F̄ √(mag c₀² + mag c₁²), rounded up
            let s = Interval::point(c[0].mag()).sqr() + Interval::point(c[1].mag()).sqr();
            let b = fbar * s.sqrt()?;
            let b = if self.theta_param {
                b.checked_div(x[2])?
            } else {
                b
            };
            Ok(Interval::new(-b.mag(), b.mag()))
        };
        let m1: [Interval; 2] = std::array::from_fn(|k| jac[0][k] * a22 - a12 * jac[1][k]);
        let m2: [Interval; 2] = std::array::from_fn(|k| a11 * jac[1][k] - a21 * jac[0][k]);
        let m1 = [m1[0].checked_div(det)?, m1[1].checked_div(det)?];
        let m2 = [m2[0].checked_div(det)?, m2[1].checked_div(det)?];
        let mut out = vec![Interval::ZERO; DIM];
        out[1] = row(m1)?;
        out[2] = row(m2)?;
        Ok(out)
    }

    /// Swing-foot height at `x` (phase B only).
    fn foot_height<T: IReal>(&self, x: &[T]) -> R<T> {
        let amp = self.bump_amplitudes([x[5], x[6]])?;
        let cv = self.constraints(x[0], [x[3], x[4]], &amp, None)?;
        let q = Self::config(x[0], &cv);
        let kin = kinematics(&self.biped.model, &q);
        Ok(point_position(&kin, self.biped.swing_tibia, &self.biped.foot)[2])
    }
}

/// `v` as a dual with seed `∂/∂x_j = 1` when `j < N` (no seed otherwise).
fn seed<const N: usize>(v: Interval, j: usize) -> IDual<N> {
    let mut d = [Interval::ZERO; N];
    if j < N {
        d[j] = Interval::ONE;
    }
    IDual { v, d }
}

fn duals(x: &[Interval]) -> [IDual<DIM>; DIM] {
    std::array::from_fn(|j| IDual::var(x[j], j))
}

fn jets(x: &[Interval]) -> [IJet2<DIM>; DIM] {
    std::array::from_fn(|j| IJet2::var(x[j], j))
}

/// The centred enclosure `(A(x̂) + Σₖ ∂ₖA(X)(Xₖ − x̂ₖ)) ∩ A(X)` of a Jacobian-like matrix
/// `A(y)_{ij} = ∂g_i/∂y_j` over the box `X` from `A(x̂)` (`at_c`) and the jets of `g` over `X`
/// (mean-value theorem on each entry along the segment from `x̂`, which stays in `X`).
fn centred_matrix<'j>(
    x: &[Interval],
    c: &[Interval],
    at_c: impl Fn(usize, usize) -> Interval,
    jet: impl Fn(usize) -> (&'j IJet2<DIM>, [Interval; DIM]),
) -> IMatrix {
    let u: Vec<Interval> = (0..DIM).map(|k| x[k] - c[k]).collect();
    IMatrix::from_fn(DIM, DIM, |i, j| {
        // the jet's own gradient and a dual's over the same box both enclose A(X)
        let (g, d) = jet(i);
        let naive = g.d[j].intersect(d[j]).unwrap_or(g.d[j]);
        let cf = (0..DIM).fold(at_c(i, j), |acc, k| acc + g.h[j][k] * u[k]);
        cf.intersect(naive).unwrap_or(cf)
    })
}

/// `f(X) ⊆ f(x̂) ∩ … + Df(X)(X − x̂)` (mean-value form), intersected with the naive value.
fn centred(point: &[Interval], dual: &[IDual<DIM>], x: &[Interval]) -> IVec {
    let c: Vec<f64> = vmid(x);
    (0..point.len())
        .map(|i| {
            let mv = (0..DIM).fold(point[i], |acc, j| {
                acc + dual[i].d[j] * (x[j] - Interval::point(c[j]))
            });
            mv.intersect(dual[i].v).unwrap_or(mv)
        })
        .collect()
}

impl IntervalField for Step<'_> {
    fn dim(&self) -> usize {
        DIM
    }
    fn eval(&self, x: &[Interval]) -> R<IVec> {
        self.eval_inner(x)
    }
    fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
        self.jacobian_inner(x)
    }
    fn taylor_order(&self) -> usize {
        self.taylor
    }
    fn taylor(&self, x: &[Interval], order: usize) -> Option<R<Vec<IVec>>> {
        self.taylor_inner(x, order)
    }
    fn second_derivative(&self, x: &[Interval], u: &[Interval], v: &[Interval]) -> Option<R<IVec>> {
        self.second_inner(x, u, v)
    }
    fn clock_rate(&self, x: &[Interval]) -> Option<R<Interval>> {
        // dt/dθ = 1/θ̇, θ̇ = q̇2 > THETA_DOT_MIN on the box
        self.theta_param
            .then(|| Self::check_stall(x).and_then(|_| Interval::ONE.checked_div(x[2])))
    }
    fn input_term(&self, x: &[Interval]) -> Option<R<IVec>> {
        (self.force > 0.0).then(|| self.force_term(x))
    }
    fn taylor_jacobian(
        &self,
        hull: &[Interval],
        e: &[Interval],
        w: &IMatrix,
        h: f64,
    ) -> Option<R<IMatrix>> {
        if self.taylor == 0 || !self.taylor_jacobian {
            return None;
        }
        Some((|| {
            Self::check_stall(hull)?;
            Self::check_stall(e)?;
            let k = self.taylor;
            let hi = Interval::point(h);
            let at = |c: &Vec<Vec<IDual<DIM>>>, m: usize| {
                IMatrix::from_fn(DIM, DIM, |i, j| c[m][i].d[j])
            };
            let (ch, ce) = if self.centred > 0 && !hull.iter().all(|v| v.is_point()) {
                // orders 1..=mm centred (second-order jets over the hull, duals at its
                // midpoint), the higher ones as they are (duals over the hull)
                let mm = self.centred.min(k - 1);
                let c = vpoint(&vmid(hull));
                let ((jh, cc), (dh, ce)) = rayon::join(
                    || {
                        rayon::join(
                            || self.run_tape(&jets(hull), mm, None),
                            || self.run_tape(&duals(&c), mm, None),
                        )
                    },
                    || {
                        rayon::join(
                            || self.run_tape(&duals(hull), k - 1, None),
                            || self.run_tape(&duals(e), k, None),
                        )
                    },
                );
                let (jh, cc, dh, ce) = (jh?, cc?, dh?, ce?);
                let ch: Vec<IMatrix> = (0..k)
                    .map(|m| {
                        if m <= mm {
                            centred_matrix(
                                hull,
                                &c,
                                |i, j| cc[m][i].d[j],
                                |i| (&jh[m][i], dh[m][i].d),
                            )
                        } else {
                            at(&dh, m)
                        }
                    })
                    .collect();
                (ch, ce)
            } else {
                let (ch, ce) = rayon::join(
                    || self.run_tape(&duals(hull), k - 1, None),
                    || self.run_tape(&duals(e), k, None),
                );
                let (ch, ce) = (ch?, ce?);
                ((0..k).map(|m| at(&ch, m)).collect(), ce)
            };
            let rem = at(&ce, k).mul(w).scale(hi.powi(k as i32)?);
            let mut poly = ch[k - 1].clone();
            for m in (0..k - 1).rev() {
                poly = poly.scale(hi).add(&ch[m]);
            }
            Ok(poly.add(&rem))
        })())
    }
}

impl Step<'_> {
    fn eval_inner(&self, x: &[Interval]) -> R<IVec> {
        Self::check_stall(x)?;
        if x.iter().all(|v| v.is_point()) {
            return Ok(self.field(x)?.to_vec());
        }
        let c = vpoint(&vmid(x));
        let fc = self.field(&c)?;
        let fd = self.field_duals(x)?;
        Ok(centred(&fc, &fd, x))
    }
    fn jacobian_inner(&self, x: &[Interval]) -> R<IMatrix> {
        Self::check_stall(x)?;
        if self.centred > 0 && !x.iter().all(|v| v.is_point()) {
            return self.centred_jacobian(x);
        }
        let fd = self.field_duals(x)?;
        Ok(IMatrix::from_fn(DIM, DIM, |i, j| fd[i].d[j]))
    }

    /// `Df(X) ⊆ (Df(x̂) + Σₖ ∂ₖDf(X)(Xₖ − x̂ₖ)) ∩ Df(X)` (§4c for the field itself: one
    /// [`IJet2`] evaluation over `X`, one dual at the midpoint).
    fn centred_jacobian(&self, x: &[Interval]) -> R<IMatrix> {
        let c = vpoint(&vmid(x));
        let (at_c, jet) = rayon::join(|| self.field_duals(&c), || self.field(&jets(x)));
        let (at_c, jet) = (at_c?, jet?);
        Ok(centred_matrix(
            x,
            &c,
            |i, j| at_c[i].d[j],
            |i| (&jet[i], jet[i].d),
        ))
    }

    /// The field on `IDual<7>` over the box `x`, as two parallel evaluations on the partials
    /// with respect to `(θ, q̇1, q̇2, w1)` and `(w2, u1, u2)` (the same chain rule, split by
    /// columns; the value enclosures are intersected).
    fn field_duals(&self, x: &[Interval]) -> R<[IDual<DIM>; DIM]> {
        let (a, b) = rayon::join(
            || self.field(&std::array::from_fn::<_, DIM, _>(|j| seed::<4>(x[j], j))),
            || {
                self.field(&std::array::from_fn::<_, DIM, _>(|j| {
                    seed::<3>(x[j], j.wrapping_sub(4))
                }))
            },
        );
        let (a, b) = (a?, b?);
        Ok(std::array::from_fn(|i| IDual {
            v: a[i].v.intersect(b[i].v).unwrap_or(a[i].v),
            d: std::array::from_fn(|j| if j < 4 { a[i].d[j] } else { b[i].d[j - 4] }),
        }))
    }
    fn taylor_inner(&self, x: &[Interval], order: usize) -> Option<R<Vec<IVec>>> {
        if self.taylor == 0 {
            return None;
        }
        Some(Self::check_stall(x).and_then(|_| self.run_tape(x, order, None)))
    }
    fn second_inner(&self, x: &[Interval], u: &[Interval], v: &[Interval]) -> Option<R<IVec>> {
        if let Err(e) = Self::check_stall(x) {
            return Some(Err(e));
        }
        let h: Vec<IHyper> = (0..DIM)
            .map(|j| IHyper {
                v: x[j],
                a: u[j],
                b: v[j],
                ab: Interval::ZERO,
            })
            .collect();
        Some(self.field(&h).map(|f| f.iter().map(|y| y.ab).collect()))
    }
}

/// The end of phase A: `σ − 1 = 0`.
struct SigmaEvent<'a>(&'a Step<'a>);

impl<const K: usize> TmField<K> for Step<'_> {
    /// The tape run on Taylor models, after the stall check on their ranges (the division by
    /// `θ̇` of the θ-parametrised field).
    fn taylor_models(&self, x: &[Tm<K>], order: usize) -> R<Vec<Vec<Tm<K>>>> {
        let ranges: IVec = x.iter().map(|t| t.bound()).collect();
        Self::check_stall(&ranges)?;
        self.run_tape(x, order, None)
    }
}

impl EventFunction for SigmaEvent<'_> {
    fn eval(&self, x: &[Interval]) -> R<Interval> {
        let dc = self.0.span() * Interval::point(CORRECTION_SPAN);
        Ok((x[0] - Interval::point(self.0.base.theta_plus)).checked_div(dc)? - Interval::ONE)
    }
    fn gradient(&self, _x: &[Interval]) -> R<IVec> {
        let dc = self.0.span() * Interval::point(CORRECTION_SPAN);
        let mut g = vec![Interval::ZERO; DIM];
        g[0] = Interval::ONE.checked_div(dc)?;
        Ok(g)
    }
}

/// The touchdown: `−foot_z = 0` (crossed upwards).
struct FootEvent<'a>(&'a Step<'a>);

impl EventFunction for FootEvent<'_> {
    fn eval(&self, x: &[Interval]) -> R<Interval> {
        if x.iter().all(|v| v.is_point()) {
            return Ok(-self.0.foot_height(x)?);
        }
        let c = vpoint(&vmid(x));
        let fc = self.0.foot_height(&c)?;
        let fd = self.0.foot_height(&duals(x))?;
        Ok(-centred(&[fc], &[fd], x)[0])
    }
    fn gradient(&self, x: &[Interval]) -> R<IVec> {
        let fd = self.0.foot_height(&duals(x))?;
        Ok(fd.d.iter().map(|&d| -d).collect())
    }
}

/// The float code's overshoot fall: `s < PHASE_MAX` at a touchdown at `θ` (`s` increases).
fn check_phase_limit(step: &Step<'_>, theta: Interval) -> R<()> {
    let phase = (theta - Interval::point(step.base.theta_plus)).checked_div(step.span())?;
    if phase.hi() >= PHASE_MAX {
        return Err(IntervalError::Domain {
            op: "a touchdown before the phase limit",
            arg: phase,
        });
    }
    Ok(())
}

/// The identity map (phase A → phase B).
struct Identity;

impl IntervalMap for Identity {
    fn eval(&self, x: &[Interval]) -> R<IVec> {
        Ok(x.to_vec())
    }
    fn jacobian(&self, x: &[Interval]) -> R<IMatrix> {
        Ok(IMatrix::identity(x.len()))
    }
}

/// The impact at pre-impact configurations `q` with pre-impact velocity `B z` (`B` 9×2):
/// the relabelled post-impact configuration, `K` with relabelled `q̇⁺ = K z`, and the linear
/// maps of the old stance foot's lift-off velocity and of the ground impulse. Over intervals
/// ([`ImpactMap`]: boxes) or Taylor models (`tm_stride`: functions of the box's `ζ`).
#[derive(Clone, Debug)]
pub struct ImpactOf<T> {
    pub q: [T; 9],
    pub k: [[T; 2]; 9],
    pub liftoff: [[T; 2]; 3],
    pub impulse: [[T; 2]; 3],
}

/// [`ImpactOf`] over interval boxes.
pub type ImpactMap = ImpactOf<Interval>;

/// The rigid impact in extended coordinates (`src/biped/model.rs::Biped::impact`) over a box
/// of configurations, by two verified 15×15 solves, and the relabelling with its velocity
/// map by interval duals in the two directions of `B`.
pub fn impact_map(biped: &Biped, q: &[Interval; 9], b: &[[Interval; 2]; 9]) -> R<ImpactMap> {
    impact_of(biped, q, b, |a, rhs| {
        let am = IMatrix::from_fn(15, 15, |i, j| a[i][j]);
        Ok([linalg::solve(&am, &rhs[0])?, linalg::solve(&am, &rhs[1])?])
    })
}

/// [`impact_map`] over any [`IReal`], with `solve(A, [b₁, b₂])` enclosing `A⁻¹ bₖ` (`A`
/// 15×15, by rows) for every point the operands enclose.
pub(crate) fn impact_of<T: IReal>(
    biped: &Biped,
    q: &[T; 9],
    b: &[[T; 2]; 9],
    solve: impl FnOnce(&[Vec<T>], &[Vec<T>; 2]) -> R<[Vec<T>; 2]>,
) -> R<ImpactOf<T>> {
    let m = &biped.model;
    let kin = kinematics(m, q);
    let d = crba_from(m, &kin);
    let mjc = mass_weighted_com_jacobian(m, &kin);
    let foot = point_position(&kin, biped.swing_tibia, &biped.foot);
    let jf = point_jacobian(m, &kin, biped.swing_tibia, &foot);
    let mass = T::from_interval(
        m.bodies
            .iter()
            .fold(Interval::ZERO, |acc, b| acc + Interval::point(b.mass)),
    );
    let (zero, one) = (T::cst(0.0), T::cst(1.0));
    // [D_e  −E₂ᵀ; E₂  0] [q̇_e⁺; F] = [D_e q̇_e⁻; 0], D_e = [[m I, m J_c], [m J_cᵀ, D]]
    let mut a = vec![vec![zero; 15]; 15];
    for i in 0..3 {
        a[i][i] = mass;
        for j in 0..9 {
            a[i][3 + j] = mjc[j][i];
            a[3 + j][i] = mjc[j][i];
        }
        a[12 + i][i] = one;
        a[i][12 + i] = zero - one;
        for j in 0..9 {
            a[12 + i][3 + j] = jf[j][i];
            a[3 + j][12 + i] = zero - jf[j][i];
        }
    }
    for i in 0..9 {
        for j in 0..9 {
            a[3 + i][3 + j] = d[i * 9 + j];
        }
    }
    let rhs: [Vec<T>; 2] = std::array::from_fn(|k| {
        let mut r = vec![zero; 15];
        for i in 0..3 {
            r[i] = (0..9).fold(zero, |acc, j| acc + mjc[j][i] * b[j][k]);
        }
        for i in 0..9 {
            r[3 + i] = (0..9).fold(zero, |acc, j| acc + d[i * 9 + j] * b[j][k]);
        }
        r
    });
    let sols = solve(&a, &rhs)?;
    // relabel_generic over duals seeded with the two post-impact velocity columns
    let qq: [Dual2<T>; 9] = std::array::from_fn(|i| Dual2 {
        v: q[i],
        d: [sols[0][3 + i], sols[1][3 + i]],
    });
    let kq = kinematics(m, &qq);
    let r = kq.rot[biped.swing_tibia];
    let pos = |x: Dual2<T>, what: &'static str| -> R<Dual2<T>> {
        let v = x.v.value();
        if v.lo() > 0.0 {
            Ok(x)
        } else {
            Err(IntervalError::Domain { op: what, arg: v })
        }
    };
    // yaw = atan2(r10, r00), pitch = atan2(−r20, √(r00² + r10²)), roll = atan2(r21, r22),
    // each with a positive second argument, where atan2(y, x) = atan(y / x)
    let r00 = pos(r[0][0], "relabel: yaw outside (−π/2, π/2)")?;
    let r22 = pos(r[2][2], "relabel: roll outside (−π/2, π/2)")?;
    let yaw = r[1][0].div(r00)?.atan();
    let hyp = (r[0][0] * r[0][0] + r[1][0] * r[1][0]).sqrt()?;
    let pitch = (Dual2::cst(0.0) - r[2][0])
        .div(pos(hyp, "relabel: pitch")?)?
        .atan();
    let roll = r[2][1].div(r22)?.atan();
    let mut new = [yaw, pitch, roll, qq[8], qq[7], qq[6], qq[5], qq[4], qq[3]];
    for &i in &MIRRORED {
        new[i] = Dual2::cst(0.0) - new[i];
    }
    let col = |rows: std::ops::Range<usize>| -> [[T; 2]; 3] {
        std::array::from_fn(|i| [sols[0][rows.start + i], sols[1][rows.start + i]])
    };
    Ok(ImpactOf {
        q: std::array::from_fn(|i| new[i].v),
        k: std::array::from_fn(|i| new[i].d),
        liftoff: col(0..3),
        impulse: col(12..15),
    })
}

/// The reset at a touchdown: impact at the pre-impact configuration of the step that ends,
/// relabelling, and the next step's state `(θ⁺, K z, z, u)`.
struct Touchdown<'a> {
    ended: &'a Step<'a>,
    /// Filled by `affine`: the impact over the set's hull (read back for the next step).
    out: std::cell::RefCell<Option<ImpactMap>>,
}

impl Touchdown<'_> {
    fn impact_over(&self, hull: &[Interval]) -> R<ImpactMap> {
        let s = self.ended;
        let amp = s.bump_amplitudes([hull[5], hull[6]])?;
        let cv = s.constraints(hull[0], [hull[3], hull[4]], &amp, None)?;
        let q = Step::config(hull[0], &cv);
        impact_map(s.biped, &q, &surface_velocity_basis(&cv))
    }
}

impl Touchdown<'_> {
    /// The touchdown states satisfy `foot_z(θ, u) = 0`: narrow `θ` by interval Newton,
    /// `θ ∈ θ̂ − foot_z(θ̂, [u]) / ∂θ foot_z([θ], [u])` (mean-value theorem; every root in the
    /// hull stays). Without this, the impact over the hull's `θ` (width ~1e-6, from the
    /// flow's wrapping) is ~10³× wider than over the true touchdown angles.
    fn contract(&self, hull: &[Interval]) -> R<IVec> {
        let mut x = hull.to_vec();
        for _ in 0..3 {
            let dg = self.ended.foot_height(&duals(&x))?.d[0];
            let mut xc = x.clone();
            xc[0] = Interval::point(x[0].mid());
            let g = self.ended.foot_height(&xc)?;
            let n = xc[0] - g.checked_div(dg)?;
            match n.intersect(x[0]) {
                Some(t) if t != x[0] => x[0] = t,
                Some(_) => break,
                None => {
                    return Err(IntervalError::Domain {
                        op: "a touchdown root in the crossing enclosure",
                        arg: x[0],
                    });
                }
            }
        }
        Ok(x)
    }
}

impl IntervalMap for Touchdown<'_> {
    fn eval(&self, _x: &[Interval]) -> R<IVec> {
        Err(IntervalError::Dimension(
            "Touchdown is used through `affine`".into(),
        ))
    }
    fn jacobian(&self, _x: &[Interval]) -> R<IMatrix> {
        Err(IntervalError::Dimension(
            "Touchdown is used through `affine`".into(),
        ))
    }
    /// For `x ∈ hull`: `R(x) = (θ⁺(θ, u), K(θ, u) z, z, u)` with `z = (x1, x2)`, so
    /// `R(x) ∈ (θ⁺([θ], [u]), K([θ], [u]) ẑ, ẑ, û) + A (x − x̂)` with `A`'s θ column zero and
    /// `A = [0; K; I; I]` on the `z` and `u` columns.
    fn affine(&self, center: &[Interval], hull: &[Interval]) -> R<(IVec, IMatrix)> {
        check_phase_limit(self.ended, hull[0])?;
        let hull = &self.contract(hull)?;
        let imp = self.impact_over(hull)?;
        check_impact(&imp, &[hull[1], hull[2]])?;
        let zc = [center[1], center[2]];
        let mut y = vec![Interval::ZERO; DIM];
        y[0] = imp.q[1];
        y[1] = imp.k[0][0] * zc[0] + imp.k[0][1] * zc[1];
        y[2] = imp.k[1][0] * zc[0] + imp.k[1][1] * zc[1];
        y[3] = zc[0];
        y[4] = zc[1];
        y[5] = center[5];
        y[6] = center[6];
        let mut a = IMatrix::zeros(DIM, DIM);
        for r in 0..2 {
            for c in 0..2 {
                a[(1 + r, 1 + c)] = imp.k[r][c];
            }
        }
        a[(3, 1)] = Interval::ONE;
        a[(4, 2)] = Interval::ONE;
        a[(5, 5)] = Interval::ONE;
        a[(6, 6)] = Interval::ONE;
        *self.out.borrow_mut() = Some(imp);
        Ok((y, a))
    }
}

/// `B` with `q̇ = B (q̇1, q̇2)` on the constraint surface: `b₁ = e₁`, `b₂ = e₂ + Σ_a h'_a e_a`.
fn surface_velocity_basis<T: IReal>(cv: &Cv<T>) -> [[T; 2]; 9] {
    let mut b = [[T::cst(0.0); 2]; 9];
    b[0][0] = T::cst(1.0);
    b[1][1] = T::cst(1.0);
    for a in 0..NA {
        b[2 + a][1] = cv.dh[a];
    }
    b
}

/// The impact's own fall conditions over the velocity box `z`: a positive vertical impulse
/// and a lift-off velocity `≥ 0` (`src/biped/stride.rs::step`).
fn check_impact(imp: &ImpactMap, z: &[Interval; 2]) -> R<()> {
    let lin = |row: &[Interval; 2]| row[0] * z[0] + row[1] * z[1];
    let fz = lin(&imp.impulse[2]);
    if fz.lo() <= 0.0 {
        return Err(IntervalError::Domain {
            op: "a positive vertical impact impulse",
            arg: fz,
        });
    }
    let vz = lin(&imp.liftoff[2]);
    if vz.lo() < 0.0 {
        return Err(IntervalError::Domain {
            op: "lift-off of the old stance foot",
            arg: vz,
        });
    }
    Ok(())
}

/// Why a validated stride failed (no enclosure; the box may be split and tried again).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StrideFailure {
    /// `step` is 0-based (0: the stride's first step); the message counts from 1.
    #[error("step {} of 2, {part}: {err}", .step + 1)]
    Flow {
        step: usize,
        part: &'static str,
        err: FlowError,
    },
    #[error("{0}")]
    Model(String),
}

/// The enclosure of `ρ_p(Z)`: `ρ_p(z) ∈ x̂ + C (z − ẑ) + E` for every `z ∈ Z`.
#[derive(Clone, Debug)]
pub struct StrideBox {
    pub z: [Interval; 2],
    /// `x̂` (the float centre of the image).
    pub center: [f64; 2],
    /// `C` (2×2, float).
    pub c: [[f64; 2]; 2],
    /// `E`: everything else (truncation, rounding, nonlinearity over the box).
    pub err: [Interval; 2],
    /// The interval hull of the image.
    pub hull: [Interval; 2],
    /// Validated integration steps (both steps, all phases).
    pub steps: usize,
    /// Enclosures of the two steps' lengths in the integration variable: `θ⁻ − θ⁺` in radians
    /// (`theta_param`, the default), or the durations in seconds.
    pub lengths: [Interval; 2],
    /// Enclosures of the two steps' durations in seconds (in θ: `∫ dθ/θ̇`); each is verified
    /// below the float code's step-time limit (`StepOptions::t_max`).
    pub durations: [Interval; 2],
    /// Of the four event crossings (σ = 1 and touchdown, twice), how many were made from a
    /// set straddling the surface (`flow::try_straddling`: boxes whose crossing times spread
    /// over more than one event step).
    pub straddled: usize,
}

impl StrideBox {
    /// Whether the float `p` is inside the hull.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.hull[0].contains(p[0]) && self.hull[1].contains(p[1])
    }

    /// An `n × n` grid of the box `Z`, corners included (`n ≥ 2`), row by row in `z₁`.
    pub fn grid(&self, n: usize) -> Vec<[f64; 2]> {
        let at =
            |k: usize, i: usize| self.z[k].lo() + (i as f64 / (n - 1) as f64) * self.z[k].width();
        (0..n * n).map(|k| [at(0, k % n), at(1, k / n)]).collect()
    }

    /// The enclosure of `ρ_p(z)` for one `z ∈ Z`: `x̂ + C(z − ẑ) + E` (tighter than the hull).
    pub fn at(&self, z: [f64; 2]) -> [Interval; 2] {
        let dz = [0, 1].map(|k| Interval::point(z[k]) - Interval::point(self.z[k].mid()));
        std::array::from_fn(|c| {
            Interval::point(self.center[c])
                + Interval::point(self.c[c][0]) * dz[0]
                + Interval::point(self.c[c][1]) * dz[1]
                + self.err[c]
        })
    }
}

impl<'a> ValidatedGait<'a> {
    /// Checks the model's yaw invariance (joint 1 about the world vertical, gravity vertical).
    pub fn new(biped: &'a Biped, gait: &'a GaitSteps) -> Result<Self, String> {
        let b0 = &biped.model.bodies[0];
        let axis = b0.e_tree * b0.axis;
        let g = biped.model.gravity();
        let vertical = axis.x == 0.0 && axis.y == 0.0 && axis.z.abs() == 1.0;
        if b0.parent.is_some() || !vertical || g.x != 0.0 || g.y != 0.0 {
            return Err(
                "validated strides need the stance yaw joint about the world vertical and \
                 vertical gravity (the map is then independent of q1)"
                    .into(),
            );
        }
        if CORRECTION_SPAN != IMPACT_ARMED {
            return Err(
                "validated strides split each step where the correction ends, which \
                        must be where the touchdown is armed"
                    .into(),
            );
        }
        Ok(ValidatedGait {
            biped,
            gait,
            taylor_order: TAYLOR_ORDER,
            taylor_jacobian: false,
            centred_orders: 0,
            theta_param: true,
            force_bound: 0.0,
        })
    }

    fn step(&self, index: usize, imp: &ImpactMap, phase: Phase) -> Step<'a> {
        Step {
            biped: self.biped,
            base: &self.gait.steps[index],
            law: self.gait.control.as_ref(),
            index,
            q_plus: imp.q,
            k: imp.k,
            phase,
            taylor: self.taylor_order,
            taylor_jacobian: self.taylor_jacobian,
            centred: self.centred_orders,
            theta_param: self.theta_param,
            post_inputs: false,
            tape: std::sync::OnceLock::new(),
            force: self.force_bound,
        }
    }

    /// The impact that starts a stride (`GaitSteps::pre_impact`: the base second step's end
    /// posture at `θ⁻`, velocity `B z`), as linear maps of `z`.
    pub fn first_impact(&self) -> R<ImpactMap> {
        let c = &self.gait.steps[1];
        let last = Step {
            biped: self.biped,
            base: c,
            law: None,
            index: 1,
            q_plus: [Interval::ZERO; 9],
            k: [[Interval::ZERO; 2]; 9],
            phase: Phase::Nominal,
            taylor: TAYLOR_ORDER,
            taylor_jacobian: false,
            centred: 0,
            theta_param: false,
            post_inputs: false,
            tape: std::sync::OnceLock::new(),
            force: 0.0,
        };
        let th = Interval::point(c.theta_minus);
        let zero = [Interval::ZERO; NA];
        let cv = last.nominal(th, &zero)?;
        let q = Step::config(th, &cv);
        impact_map(self.biped, &q, &surface_velocity_basis(&cv))
    }

    /// The stride's initial set over the box `z` (after the first impact: `(θ⁺, K z, z, z)`,
    /// linear in `z`) as degree-`K` Taylor models in `ζ`, `z = mid z + rad z · ζ`.
    pub fn initial_models<const K: usize>(&self, z: [Interval; 2]) -> R<Vec<Tm<K>>> {
        Self::initial_models_of(&self.first_impact()?, z)
    }

    /// [`ValidatedGait::initial_models`] for a computed first impact.
    fn initial_models_of<const K: usize>(imp: &ImpactMap, z: [Interval; 2]) -> R<Vec<Tm<K>>> {
        check_impact(imp, &z)?;
        let v = [Tm::<K>::var(z[0], 0), Tm::<K>::var(z[1], 1)];
        let mut x = vec![Tm::constant(imp.q[1])];
        for r in 0..2 {
            x.push(v[0].scale_by(imp.k[r][0]) + v[1].scale_by(imp.k[r][1]));
        }
        x.extend([v[0], v[1], v[0], v[1]]);
        Ok(x)
    }

    /// Phase A of the first step (the corrected field, no event) over the θ-length `length`
    /// from the initial set of the box `z`, with the degree-`K` Taylor-model set
    /// (`proofs/validated-numerics.md` §10): a partial path of the stride enclosure, for
    /// measuring how the set representation scales with the box (`model_orders`: the time
    /// orders computed on the models, `tm_flow::tm_step`; 0: all). Returns the set and the
    /// number of steps.
    pub fn first_phase_models<const K: usize>(
        &self,
        z: [Interval; 2],
        length: f64,
        opts: &FlowOptions,
        model_orders: usize,
    ) -> Result<(TmSet<K>, usize), FlowError> {
        let imp = self.first_impact()?;
        let x = Self::initial_models_of::<K>(&imp, z)?;
        let a = self.step(0, &imp, Phase::Corrected);
        let (set, _, steps, _) =
            tm_integrate(&a, TmSet::from_models(&x), length, opts, model_orders)?;
        Ok((set, steps))
    }

    /// The same path with the affine Lohner set (`flow::integrate_set`), for comparison with
    /// [`ValidatedGait::first_phase_models`].
    pub fn first_phase_affine(
        &self,
        z: [Interval; 2],
        length: f64,
        opts: &FlowOptions,
    ) -> Result<LohnerSet, FlowError> {
        let imp = self.first_impact()?;
        let x = Self::initial_models_of::<1>(&imp, z)?;
        let a = self.step(0, &imp, Phase::Corrected);
        let set = TmSet::from_models(&x);
        // the degree-1 models as x̂ + C ζ + err (ζ ∈ [−1, 1]²)
        let center: Vec<f64> = set.p.iter().map(|t| t.c[0].mid()).collect();
        let lin = [index(1, 0), index(0, 1)];
        let c = DMatrix::from_fn(DIM, 2, |i, j| set.p[i].c[lin[j]].mid());
        let r0 = vec![Interval::new(-1.0, 1.0); 2];
        let (set, _, _) =
            flow::integrate_set(&a, LohnerSet::affine(center, c, r0, set.r), length, opts)?;
        Ok(set)
    }

    /// Enclose `ρ_p` over the box `z`.
    pub fn stride(&self, z: [Interval; 2], opts: &FlowOptions) -> Result<StrideBox, StrideFailure> {
        let model = |e: IntervalError| StrideFailure::Model(e.to_string());
        let imp = self.first_impact().map_err(model)?;
        check_impact(&imp, &z).map_err(model)?;
        // the initial set (θ⁺, K z, z, z): centre, C = [0; mid K; I; I], the rest in err
        let zc = [z[0].mid(), z[1].mid()];
        let r0: IVec = vec![z[0] - Interval::point(zc[0]), z[1] - Interval::point(zc[1])];
        let mut exact = vec![Interval::ZERO; DIM];
        exact[0] = imp.q[1];
        for r in 0..2 {
            exact[1 + r] =
                imp.k[r][0] * Interval::point(zc[0]) + imp.k[r][1] * Interval::point(zc[1]);
        }
        for (i, &v) in zc.iter().enumerate() {
            exact[3 + i] = Interval::point(v);
            exact[5 + i] = Interval::point(v);
        }
        let center = vmid(&exact);
        let mut cm = DMatrix::zeros(DIM, 2);
        for r in 0..2 {
            for k in 0..2 {
                cm[(1 + r, k)] = imp.k[r][k].mid();
            }
            cm[(3 + r, r)] = 1.0;
            cm[(5 + r, r)] = 1.0;
        }
        let mut err: IVec = (0..DIM)
            .map(|i| exact[i] - Interval::point(center[i]))
            .collect();
        for r in 0..2 {
            for k in 0..2 {
                err[1 + r] += (imp.k[r][k] - Interval::point(cm[(1 + r, k)])) * r0[k];
            }
        }
        let mut set = LohnerSet::affine(center, cm, r0, err);
        let mut imp = imp;
        let mut steps = 0;
        let mut lengths = [Interval::ZERO; 2];
        let mut durations = [Interval::ZERO; 2];
        let t_max = crate::biped::StepOptions::default().t_max;
        let mut straddled = 0;
        for index in 0..2 {
            let fail = |part: &'static str| {
                move |err: FlowError| StrideFailure::Flow {
                    step: index,
                    part,
                    err,
                }
            };
            let a = self.step(index, &imp, Phase::Corrected);
            let ea = flow::stride_set(&a, &SigmaEvent(&a), &Identity, set, opts)
                .map_err(fail("phase A (σ < 1)"))?;
            let b = self.step(index, &imp, Phase::Nominal);
            let td = Touchdown {
                ended: &b,
                out: std::cell::RefCell::new(None),
            };
            let eb = if index == 0 {
                flow::stride_set(&b, &FootEvent(&b), &td, ea.set, opts)
            } else {
                flow::stride_set(&b, &FootEvent(&b), &Identity, ea.set, opts)
            }
            .map_err(fail("phase B (to touchdown)"))?;
            if index == 1 {
                // the first touchdown's limit is checked by its reset (`Touchdown::affine`)
                check_phase_limit(&b, eb.pre_reset[0])
                    .map_err(|e| StrideFailure::Model(e.to_string()))?;
            }
            steps += ea.steps + eb.steps;
            straddled += usize::from(ea.straddled) + usize::from(eb.straddled);
            lengths[index] = ea.time + eb.time;
            durations[index] = ea.elapsed + eb.elapsed;
            if durations[index].hi() >= t_max {
                // the float code's Timeout fall
                return Err(StrideFailure::Model(format!(
                    "step {index} may last {} s, not verified below t_max = {t_max} s",
                    durations[index]
                )));
            }
            set = eb.set;
            if index == 0 {
                imp = td
                    .out
                    .into_inner()
                    .ok_or_else(|| StrideFailure::Model("no impact".into()))?;
            }
        }
        // ρ_p(z) = (q̇1, q̇2) at the second touchdown: rows 1, 2 of the final set
        let rows = [1usize, 2];
        let bmat = IMatrix::from_f64(&set.basis);
        let e: Vec<Interval> = rows
            .iter()
            .map(|&i| (0..DIM).fold(Interval::ZERO, |acc, j| acc + bmat[(i, j)] * set.r[j]))
            .collect();
        let c2: [[f64; 2]; 2] =
            std::array::from_fn(|r| std::array::from_fn(|k| set.c[(rows[r], k)]));
        let hull = set.hull();
        Ok(StrideBox {
            z,
            center: [set.center[1], set.center[2]],
            c: c2,
            err: [e[0], e[1]],
            hull: [hull[1], hull[2]],
            steps,
            lengths,
            durations,
            straddled,
        })
    }
}

/// A polynomial map `ℝ² → ℝ²` with exact rational coefficients, `p_c(z) = Σ c z₀ⁱ z₁ʲ`
/// (a certificate's map, in absolute coordinates).
#[derive(Clone, Debug)]
pub struct RationalMap {
    pub terms: [Vec<(BigRational, [u32; 2])>; 2],
}

/// Both components' terms `(c, [i, j])` of a polynomial map.
type MapTerms = [Vec<(BigRational, [u32; 2])>; 2];

/// The tightest float interval around a rational.
pub fn enclose(q: &BigRational) -> Interval {
    let mut lo = crate::rational::to_f64(q);
    let mut hi = lo;
    let below = |x: f64| BigRational::from_float(x).is_some_and(|r| &r <= q);
    let above = |x: f64| BigRational::from_float(x).is_some_and(|r| &r >= q);
    while !below(lo) {
        lo = lo.next_down();
    }
    while !above(hi) {
        hi = hi.next_up();
    }
    Interval::new(lo, hi)
}

/// A proven bound on the fit residual `|ρ_p(z) − p(z)|` (Euclidean) over a stride box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResidualBound {
    /// `max_{z ∈ Z} |ρ_p(z) − p(z)| ≤ upper`.
    pub upper: f64,
    /// `|ρ_p(ẑ) − p(ẑ)| ≥ lower` at the box centre `ẑ` (0 when the enclosure contains 0).
    pub lower: f64,
}

impl RationalMap {
    /// `p(z)` exactly (rational arithmetic), then enclosed in the tightest float intervals.
    pub fn at_point(&self, z: [f64; 2]) -> Result<[Interval; 2], IntervalError> {
        let bad = |x: f64| IntervalError::Domain {
            op: "the fitted map at a finite point",
            arg: Interval::point_or_inf(x),
        };
        let zq = [
            BigRational::from_float(z[0]).ok_or_else(|| bad(z[0]))?,
            BigRational::from_float(z[1]).ok_or_else(|| bad(z[1]))?,
        ];
        Ok(std::array::from_fn(|c| {
            let mut acc = BigRational::from_integer(0.into());
            for (coef, e) in &self.terms[c] {
                acc += coef
                    * num_traits::pow(zq[0].clone(), e[0] as usize)
                    * num_traits::pow(zq[1].clone(), e[1] as usize);
            }
            enclose(&acc)
        }))
    }

    /// The coefficients of `p` re-expanded about `zc` exactly: `p_c(zc + δ) = Σ a δ₀ⁱ δ₁ʲ`,
    /// as `(a, [i, j])` (binomial expansion of every term, in rational arithmetic).
    fn shifted(&self, zc: [f64; 2]) -> Result<MapTerms, IntervalError> {
        let bad = |x: f64| IntervalError::Domain {
            op: "the fitted map's expansion point",
            arg: Interval::point_or_inf(x),
        };
        let zq = [
            BigRational::from_float(zc[0]).ok_or_else(|| bad(zc[0]))?,
            BigRational::from_float(zc[1]).ok_or_else(|| bad(zc[1]))?,
        ];
        let binom = |n: u32, k: u32| -> BigRational {
            let mut b = num_bigint::BigInt::from(1);
            for m in 0..k {
                b = b * (n - m) / (m + 1);
            }
            BigRational::from_integer(b)
        };
        Ok(std::array::from_fn(|c| {
            let mut acc: std::collections::BTreeMap<[u32; 2], BigRational> = Default::default();
            for (coef, e) in &self.terms[c] {
                for i in 0..=e[0] {
                    for j in 0..=e[1] {
                        let t = coef
                            * binom(e[0], i)
                            * binom(e[1], j)
                            * num_traits::pow(zq[0].clone(), (e[0] - i) as usize)
                            * num_traits::pow(zq[1].clone(), (e[1] - j) as usize);
                        *acc.entry([i, j])
                            .or_insert_with(|| BigRational::from_integer(0.into())) += t;
                    }
                }
            }
            acc.into_iter().map(|(e, a)| (a, e)).collect()
        }))
    }

    /// The residual bound over the stride box `b`: with `ρ_p(z) ∈ x̂ + C(z − ẑ) + E` and `p`
    /// re-expanded exactly about the box centre, `p(ẑ + δ) = p(ẑ) + ∇p(ẑ)δ + q(δ)` (`q` of
    /// order ≥ 2), `ρ_p(z) − p(z) ∈ (x̂ − p(ẑ)) + (C − ∇p(ẑ))(Z − ẑ) − q(Z − ẑ) + E`: the
    /// linear parts cancel before any interval is formed, so the bound is the enclosure's
    /// error, the Jacobians' mismatch times the box and `p`'s curvature times its square.
    pub fn residual(&self, b: &StrideBox) -> Result<ResidualBound, IntervalError> {
        let zc = [b.z[0].mid(), b.z[1].mid()];
        let shifted = self.shifted(zc)?;
        let dz = [
            b.z[0] - Interval::point(zc[0]),
            b.z[1] - Interval::point(zc[1]),
        ];
        let mut res = [Interval::ZERO; 2];
        let mut at_c = [Interval::ZERO; 2];
        for c in 0..2 {
            let (mut p0, mut grad, mut rest) =
                (Interval::ZERO, [Interval::ZERO; 2], Interval::ZERO);
            for (a, e) in &shifted[c] {
                let ai = enclose(a);
                match e {
                    [0, 0] => p0 = ai,
                    [1, 0] => grad[0] = ai,
                    [0, 1] => grad[1] = ai,
                    _ => rest += ai * dz[0].powi(e[0] as i32)? * dz[1].powi(e[1] as i32)?,
                }
            }
            let lin = (0..2).fold(Interval::ZERO, |acc, k| {
                acc + (Interval::point(b.c[c][k]) - grad[k]) * dz[k]
            });
            at_c[c] = Interval::point(b.center[c]) - p0 + b.err[c];
            res[c] = at_c[c] + lin - rest;
        }
        let norm = |v: &[Interval; 2], f: fn(Interval) -> f64| {
            (Interval::point(f(v[0])).sqr() + Interval::point(f(v[1])).sqr()).sqrt()
        };
        Ok(ResidualBound {
            upper: norm(&res, Interval::mag)?.hi(),
            lower: norm(&at_c, Interval::mig)?.lo(),
        })
    }

    /// The residual bound over a Taylor-model stride (`ModelStride`): `p` re-expanded exactly
    /// about the box centre and evaluated on the box's own models `z − ẑ = rad z · ζ`, so
    /// `ρ_p(z) − p(z) ∈ out(ζ) − p(ẑ + rad z · ζ)` is one model per component; its range is the
    /// bound (the models share `ζ`: nothing cancels by luck, everything common is subtracted
    /// coefficient by coefficient).
    pub fn residual_models<const K: usize>(
        &self,
        s: &ModelStride<K>,
    ) -> Result<ResidualBound, IntervalError> {
        let zc = [s.z[0].mid(), s.z[1].mid()];
        let shifted = self.shifted(zc)?;
        let dz = [0, 1].map(|k| Tm::<K>::var(s.z[k], k) - Tm::constant(Interval::point(zc[k])));
        let mut res = [Interval::ZERO; 2];
        let mut at_c = [Interval::ZERO; 2];
        for c in 0..2 {
            let mut p = Tm::<K>::cst(0.0);
            for (a, e) in &shifted[c] {
                let mut t = Tm::constant(enclose(a));
                for _ in 0..e[0] {
                    t = t * dz[0];
                }
                for _ in 0..e[1] {
                    t = t * dz[1];
                }
                p = p + t;
            }
            let d = s.out[c] - p;
            res[c] = d.bound();
            at_c[c] = d.eval([0.0, 0.0]);
        }
        let norm = |v: &[Interval; 2], f: fn(Interval) -> f64| {
            (Interval::point(f(v[0])).sqr() + Interval::point(f(v[1])).sqr()).sqrt()
        };
        Ok(ResidualBound {
            upper: norm(&res, Interval::mag)?.hi(),
            lower: norm(&at_c, Interval::mig)?.lo(),
        })
    }

    /// From a certificate primitive's `map` (JSON: per component, terms `{c: "p/q", e: [i, j]}`).
    pub fn from_json(map: &serde_json::Value) -> Result<Self, String> {
        let comp = |c: usize| -> Result<Vec<(BigRational, [u32; 2])>, String> {
            map.get(c)
                .and_then(|v| v.as_array())
                .ok_or("map component missing")?
                .iter()
                .map(|t| {
                    let c: BigRational = t["c"]
                        .as_str()
                        .ok_or("coefficient missing")?
                        .parse()
                        .map_err(|e| format!("coefficient: {e}"))?;
                    let e = t["e"].as_array().ok_or("exponents missing")?;
                    let ex = |i: usize| e.get(i).and_then(|x| x.as_u64()).map(|x| x as u32);
                    Ok((c, [ex(0).ok_or("exponent")?, ex(1).ok_or("exponent")?]))
                })
                .collect()
        };
        Ok(RationalMap {
            terms: [comp(0)?, comp(1)?],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::biped::dynamics::{Buffers, ConstantForce, Frame, StepContext};
    use crate::biped::{Biped, GaitFile};
    use nalgebra::Vector3;

    fn close(i: Interval, x: f64, tol: f64) -> bool {
        i.inflate(tol * (1.0 + x.abs())).contains(x)
    }

    /// The residual over a box against a known map: `ρ` affine (the box's own `x̂ + C(z − ẑ)`,
    /// `E = 0`) and `p` a cubic with rational coefficients whose tangent at the box centre is
    /// `C` up to float rounding, offset by `δ`. The bound must hold at every grid point (exact
    /// rational residuals) and be within 1.5× the largest of them — the linear parts cancel
    /// exactly, so a box of radius 10⁻² costs only `p`'s curvature, `O(r²)`.
    #[test]
    fn residual_over_a_box_cancels_the_linear_parts() {
        let q = |n: i64, d: i64| BigRational::new(n.into(), d.into());
        let map = RationalMap {
            terms: [
                vec![
                    (q(1, 3), [0, 0]),
                    (q(2, 1), [1, 0]),
                    (q(-1, 1), [1, 1]),
                    (q(5, 7), [3, 0]),
                ],
                vec![(q(-1, 1), [0, 1]), (q(3, 11), [2, 2]), (q(1, 5), [0, 3])],
            ],
        };
        let (zc, r, delta): ([f64; 2], f64, f64) = ([0.9, 1.3], 1e-2, 3e-4);
        let p = |z: [f64; 2]| {
            [
                1.0 / 3.0 + 2.0 * z[0] - z[0] * z[1] + 5.0 / 7.0 * z[0].powi(3),
                -z[1] + 3.0 / 11.0 * z[0].powi(2) * z[1].powi(2) + 0.2 * z[1].powi(3),
            ]
        };
        let grad = [
            [2.0 - zc[1] + 15.0 / 7.0 * zc[0].powi(2), -zc[0]],
            [
                6.0 / 11.0 * zc[0] * zc[1].powi(2),
                -1.0 + 6.0 / 11.0 * zc[0].powi(2) * zc[1] + 0.6 * zc[1].powi(2),
            ],
        ];
        let pc = p(zc);
        let b = StrideBox {
            z: zc.map(|v| Interval::centered(v, r)),
            center: [pc[0] + delta, pc[1]],
            c: grad,
            err: [Interval::ZERO; 2],
            hull: [Interval::ZERO; 2],
            steps: 0,
            lengths: [Interval::ZERO; 2],
            durations: [Interval::ZERO; 2],
            straddled: 0,
        };
        let bound = map.residual(&b).unwrap();
        let fq = |x: f64| BigRational::from_float(x).unwrap();
        let mut worst = 0.0f64;
        for i in 0..=10 {
            for j in 0..=10 {
                let z = [
                    b.z[0].lo() + 0.2 * r * i as f64,
                    b.z[1].lo() + 0.2 * r * j as f64,
                ];
                let zq = z.map(fq);
                let dz = [zq[0].clone() - fq(zc[0]), zq[1].clone() - fq(zc[1])];
                let mut n2 = 0.0;
                for c in 0..2 {
                    let rho = fq(b.center[c]) + fq(b.c[c][0]) * &dz[0] + fq(b.c[c][1]) * &dz[1];
                    let mut pz = BigRational::from_integer(0.into());
                    for (a, e) in &map.terms[c] {
                        pz += a
                            * num_traits::pow(zq[0].clone(), e[0] as usize)
                            * num_traits::pow(zq[1].clone(), e[1] as usize);
                    }
                    n2 += crate::rational::to_f64(&(rho - pz)).powi(2);
                }
                worst = worst.max(n2.sqrt());
            }
        }
        assert!(
            bound.upper >= worst,
            "bound {} below a sampled residual {worst}",
            bound.upper
        );
        assert!(bound.lower <= delta * (1.0 + 1e-9) && bound.lower >= delta * (1.0 - 1e-6));
        // tight: the enclosure of p's second-order part over the box is its range up to the
        // signs a corner can align
        assert!(
            bound.upper < 1.5 * worst,
            "bound {} vs sampled {worst}",
            bound.upper
        );
    }

    /// The residual over a Taylor-model stride: `out` is the map itself on the box's models
    /// plus `δ` and a quadratic wiggle `ε ζ₀²` in the first component, so the true residual is
    /// `δ + ε ζ₀²`: the bound holds it (≥ δ + ε) and is tight (the models share `ζ`, so `p`
    /// cancels coefficient by coefficient, including its curvature), and the lower bound at
    /// the centre is `δ`.
    #[test]
    fn residual_over_models_cancels_the_whole_map() {
        let q = |n: i64, d: i64| BigRational::new(n.into(), d.into());
        let map = RationalMap {
            terms: [
                vec![(q(1, 3), [0, 0]), (q(2, 1), [1, 0]), (q(-1, 1), [1, 1])],
                vec![(q(-1, 1), [0, 1]), (q(3, 11), [2, 2]), (q(1, 5), [0, 3])],
            ],
        };
        let (zc, r, delta, eps) = ([0.9, 1.3], 2e-2, 3e-4, 1e-5);
        let z = zc.map(|v| Interval::centered(v, r));
        let v = [Tm::<4>::var(z[0], 0), Tm::var(z[1], 1)];
        let c = |x: f64| Tm::<4>::cst(x);
        let zeta0 = Tm::<4>::var(Interval::centered(0.0, 1.0), 0);
        let p0 = c(1.0 / 3.0) + c(2.0) * v[0] - v[0] * v[1];
        let p1 = c(0.0) - v[1]
            + Tm::constant(Interval::point(3.0) / Interval::point(11.0))
                * v[0]
                * v[0]
                * v[1]
                * v[1]
            + c(0.2) * v[1] * v[1] * v[1];
        let s = ModelStride {
            z,
            out: [p0 + c(delta) + c(eps) * zeta0 * zeta0, p1],
            steps: 0,
            touchdowns: [Interval::ZERO; 2],
            durations: [Interval::ZERO; 2],
        };
        let bound = map.residual_models(&s).unwrap();
        let truth = delta + eps;
        assert!(
            bound.upper >= truth && bound.upper < truth * (1.0 + 1e-6),
            "bound {} vs the residual's maximum {truth}",
            bound.upper
        );
        assert!(
            bound.lower <= delta && bound.lower > delta * (1.0 - 1e-6),
            "{bound:?}"
        );
        // a model that is not the map: the bound grows with the mismatch
        let mut off = s.clone();
        off.out[1] = p1 + c(1e-3) * v[0];
        let worse = map.residual_models(&off).unwrap();
        assert!(worse.upper > 1e-3 * zc[0], "{worse:?}");
    }

    /// The first correction phase over a box of 10⁻³ on degree-3 Taylor models and on the
    /// affine set: both enclose the same states, so at every sampled point of the box their
    /// enclosures meet in all seven coordinates; the models' is narrower in (q̇1, q̇2).
    #[test]
    fn the_taylor_model_phase_agrees_with_the_affine_set_and_is_narrower() {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
        let g = &gaits[0];
        let vg = ValidatedGait::new(&biped, &g.steps).unwrap();
        let z = [
            Interval::centered(g.fixed_point[0], 1e-3),
            Interval::centered(g.fixed_point[1], 1e-3),
        ];
        let opts = FlowOptions {
            h_init: 1.0 / 256.0,
            h_max: 1.0 / 256.0,
            centre_tol: 1e-10,
            ..FlowOptions::default()
        };
        let len = 1.0 / 128.0;
        let (tm, _) = vg.first_phase_models::<3>(z, len, &opts, 0).unwrap();
        let affine = vg.first_phase_affine(z, len, &opts).unwrap();
        let err = IMatrix::from_f64(&affine.basis).mul_vec(&affine.r);
        let mut tm_w: f64 = 0.0;
        for a in [-1.0, 0.0, 1.0] {
            for b in [-1.0, 0.3, 1.0] {
                let e = tm.at([a, b]);
                for i in 0..DIM {
                    let c = (0..2).fold(Interval::point(affine.center[i]), |acc, j| {
                        acc + Interval::point(affine.c[(i, j)]) * Interval::point([a, b][j])
                    });
                    let v = c + err[i];
                    assert!(
                        e[i].intersect(v).is_some(),
                        "x{i} at ζ = ({a}, {b}): {:?} vs {v:?}",
                        e[i]
                    );
                }
                tm_w = tm_w.max(e[1].width()).max(e[2].width());
            }
        }
        let affine_w = err[1].width().max(err[2].width());
        assert!(
            tm_w < 0.5 * affine_w,
            "models {tm_w:e}, affine {affine_w:e}"
        );
    }

    /// The interval impact (two verified 15×15 solves, relabelling by interval duals) and the
    /// interval zero-dynamics field contain the float model's values at the gaits' fixed points
    /// (up to the float code's own rounding, 1e-9 relative), and are narrow there.
    #[test]
    fn impact_and_field_contain_the_float_closed_loop() {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
        for g in &gaits {
            let vg = ValidatedGait::new(&biped, &g.steps).unwrap();
            let imp = vg.first_impact().unwrap();
            let z = g.fixed_point;
            let pre = g.steps.pre_impact(z, 0.0);
            let fl = biped.impact(&pre.q, &pre.qd).unwrap();
            // configuration (q1 is the yaw, left out), velocities K z, impulse, lift-off
            for i in 1..9 {
                assert!(
                    close(imp.q[i], fl.q[i], 1e-12),
                    "{} q{}: {:?} vs {}",
                    g.name,
                    i + 1,
                    imp.q[i],
                    fl.q[i]
                );
                assert!(imp.q[i].width() < 1e-10, "{} q{} too wide", g.name, i + 1);
            }
            for i in 0..9 {
                let kz = imp.k[i][0] * Interval::point(z[0]) + imp.k[i][1] * Interval::point(z[1]);
                assert!(
                    close(kz, fl.qd[i], 1e-9),
                    "{} q̇{}: {kz:?} vs {}",
                    g.name,
                    i + 1,
                    fl.qd[i]
                );
                assert!(kz.width() < 1e-8, "{} q̇{} too wide: {kz:?}", g.name, i + 1);
            }
            for i in 0..3 {
                let f = imp.impulse[i][0] * Interval::point(z[0])
                    + imp.impulse[i][1] * Interval::point(z[1]);
                let v = imp.liftoff[i][0] * Interval::point(z[0])
                    + imp.liftoff[i][1] * Interval::point(z[1]);
                assert!(
                    close(f, fl.impulse[i], 1e-9),
                    "{} impulse {i}: {f:?} vs {}",
                    g.name,
                    fl.impulse[i]
                );
                assert!(
                    close(v, fl.liftoff[i], 1e-9),
                    "{} lift-off {i}: {v:?} vs {}",
                    g.name,
                    fl.liftoff[i]
                );
            }
            // the corrected field right after impact and the nominal one later in the step
            let steps = g.steps.constraints_at(z);
            let corr = steps[0].correction_for(&fl.q, &fl.qd).unwrap();
            let ctx = StepContext {
                biped: &biped,
                constraints: &steps[0],
                correction: corr,
                force: &ConstantForce::default(),
                frame: Frame {
                    mirrored: true,
                    foot: Vector3::zeros(),
                    t0: 0.0,
                },
            };
            let mut buf = Buffers::new(&biped);
            for (phase, dtheta, tp) in [
                (Phase::Corrected, 0.0, false),
                (Phase::Corrected, 0.05, false),
                (Phase::Nominal, 0.3, false),
                (Phase::Corrected, 0.05, true),
                (Phase::Nominal, 0.3, true),
            ] {
                let x4 = [fl.q[0], fl.q[1] + dtheta, fl.qd[0], fl.qd[1]];
                let p = ctx.zd_accel(&mut buf, 0.0, &x4, false).unwrap();
                let mut vg = ValidatedGait::new(&biped, &g.steps).unwrap();
                // θ-parametrised: d/dθ = (1/θ̇) d/dt
                vg.theta_param = tp;
                let per = if tp { x4[3] } else { 1.0 };
                let step = vg.step(0, &imp, phase);
                let zi = z.map(Interval::point);
                let x = [
                    Interval::point(x4[1]),
                    Interval::point(x4[2]),
                    Interval::point(x4[3]),
                    zi[0],
                    zi[1],
                    zi[0],
                    zi[1],
                ];
                let f = step.field(&x).unwrap();
                let dtheta_dt = if tp { 1.0 } else { x4[3] };
                assert!(close(f[0], dtheta_dt, 1e-12), "θ' {:?}", f[0]);
                for (k, i) in [(1, 0), (2, 1)] {
                    let want = p.qdd[i] / per;
                    assert!(
                        close(f[k], want, 1e-9),
                        "{} {phase:?} Δθ {dtheta} θ-param {tp}: q̈{} {:?} vs {}",
                        g.name,
                        i + 1,
                        f[k],
                        want
                    );
                    assert!(
                        f[k].width() < 1e-6 * (1.0 + want.abs()),
                        "{} q̈ too wide: {:?}",
                        g.name,
                        f[k]
                    );
                }
                // the Taylor tape's first coefficient is the field itself
                let c = step.tape().unwrap().solution_coefficients(&x, 1).unwrap();
                for k in 0..DIM {
                    assert!(c[1][k].intersect(f[k]).is_some(), "tape coefficient {k}");
                }
            }
        }
    }

    /// The force's input term against the float model's zero dynamics: at the states of the
    /// test above, for horizontal forces of magnitude F̄ in 16 directions, in a mirrored and an
    /// unmirrored frame, the change of `(q̈1, q̈2)` (`zd_accel` with the force minus without,
    /// per `θ̇` when θ-parametrised) lies in the term's box, and the box is tight at a point
    /// (the largest change over the directions ≥ 95 % of its half-width: Cauchy–Schwarz is
    /// attained in one direction); θ and the parameters get exactly none.
    #[test]
    fn the_force_input_term_holds_the_float_models_force_response() {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
        let fbar = 2.5;
        for g in &gaits {
            let vg0 = ValidatedGait::new(&biped, &g.steps).unwrap();
            let imp = vg0.first_impact().unwrap();
            let z = g.fixed_point;
            let pre = g.steps.pre_impact(z, 0.0);
            let fl = biped.impact(&pre.q, &pre.qd).unwrap();
            let steps = g.steps.constraints_at(z);
            let corr = steps[0].correction_for(&fl.q, &fl.qd).unwrap();
            for (phase, dtheta, tp) in [
                (Phase::Corrected, 0.05, false),
                (Phase::Nominal, 0.3, false),
                (Phase::Corrected, 0.05, true),
                (Phase::Nominal, 0.3, true),
            ] {
                let x4 = [fl.q[0], fl.q[1] + dtheta, fl.qd[0], fl.qd[1]];
                let mut vg = ValidatedGait::new(&biped, &g.steps).unwrap();
                vg.theta_param = tp;
                vg.force_bound = fbar;
                let per = if tp { x4[3] } else { 1.0 };
                let step = vg.step(0, &imp, phase);
                let zi = z.map(Interval::point);
                let x = [
                    Interval::point(x4[1]),
                    Interval::point(x4[2]),
                    Interval::point(x4[3]),
                    zi[0],
                    zi[1],
                    zi[0],
                    zi[1],
                ];
                let w = step.input_term(&x).expect("a force bound").unwrap();
                for k in [0, 3, 4, 5, 6] {
                    assert_eq!(w[k], Interval::ZERO, "component {k}");
                }
                let mut largest = [0.0f64; 2];
                for mirrored in [false, true] {
                    let at = |force: [f64; 2]| {
                        let ctx = StepContext {
                            biped: &biped,
                            constraints: &steps[0],
                            correction: corr,
                            force: &ConstantForce(force),
                            frame: Frame {
                                mirrored,
                                foot: Vector3::new(0.3, -0.1, 0.0),
                                t0: 0.0,
                            },
                        };
                        let mut buf = Buffers::new(&biped);
                        ctx.zd_accel(&mut buf, 0.0, &x4, false).unwrap().qdd
                    };
                    let free = at([0.0, 0.0]);
                    for d in 0..16 {
                        let a = std::f64::consts::TAU * d as f64 / 16.0;
                        let forced = at([fbar * a.cos(), fbar * a.sin()]);
                        for (k, i) in [(1, 0), (2, 1)] {
                            let change = (forced[i] - free[i]) / per;
                            assert!(
                                w[k].inflate(1e-9 * w[k].mag()).contains(change),
                                "{} {phase:?} θ-param {tp} mirrored {mirrored}: Δq̈{} = {change} outside {:?}",
                                g.name,
                                i + 1,
                                w[k]
                            );
                            largest[k - 1] = largest[k - 1].max(change.abs());
                        }
                    }
                }
                for k in 0..2 {
                    assert!(
                        largest[k] >= 0.95 * w[k + 1].mag(),
                        "{} {phase:?}: the bound {:?} is loose against {}",
                        g.name,
                        w[k + 1],
                        largest[k]
                    );
                }
            }
        }
    }

    /// The touchdown contraction keeps the float touchdown angle and narrows a wide box.
    #[test]
    fn touchdown_newton_keeps_the_root() {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
        let g = &gaits[0];
        let vg = ValidatedGait::new(&biped, &g.steps).unwrap();
        let imp = vg.first_impact().unwrap();
        let step = vg.step(0, &imp, Phase::Nominal);
        let td = Touchdown {
            ended: &step,
            out: std::cell::RefCell::new(None),
        };
        let c = &g.steps.steps[0];
        let z = g.fixed_point.map(Interval::point);
        let hull = vec![
            Interval::centered(c.theta_minus, 1e-4),
            Interval::point(-0.3),
            Interval::point(1.4),
            z[0],
            z[1],
            z[0],
            z[1],
        ];
        let x = td.contract(&hull).unwrap();
        assert!(x[0].width() < 1e-12, "{:?}", x[0]);
        // the float foot height is ~0 at θ⁻ (the designed touchdown) within the enclosure
        assert!(
            close(x[0], c.theta_minus, 1e-9),
            "{:?} vs θ⁻ = {}",
            x[0],
            c.theta_minus
        );
        // a box without a root is refused, not narrowed to a wrong angle
        let mut off = hull.clone();
        off[0] = Interval::centered(c.theta_minus - 0.05, 1e-4);
        assert!(td.contract(&off).is_err());
    }

    /// The first step after the impact from the box of radius `r` about `z`: the post-impact
    /// hull (`θ⁺`, `K z`, `z`, `z`), the step the integrator would take (the largest `2⁻ᵏ` with
    /// an a-priori box), that box and the variational box over it.
    fn first_step_boxes(
        step: &Step,
        imp: &ImpactMap,
        z: [f64; 2],
        r: f64,
    ) -> (IVec, f64, IVec, IMatrix) {
        let zi = z.map(|v| Interval::centered(v, r));
        let kz = |i: usize| imp.k[i][0] * zi[0] + imp.k[i][1] * zi[1];
        let hull = vec![imp.q[1], kz(0), kz(1), zi[0], zi[1], zi[0], zi[1]];
        let (h, e) = (10..20)
            .find_map(|k| {
                let h = 0.5f64.powi(k);
                flow::apriori(step, &hull, h).unwrap().map(|e| (h, e))
            })
            .expect("an a-priori box");
        let m = IntervalField::jacobian(step, &e).unwrap();
        let w = flow::apriori_variational(&m, h).expect("a variational box");
        (hull, h, e, w)
    }

    /// The high-order Taylor Jacobian and the order-2 form both enclose `Dφ(h, y)` over the
    /// hull of a small box after the impact (so they intersect entry by entry), and the Taylor
    /// form is the narrower one (its width follows the hull, not the a-priori box).
    #[test]
    fn taylor_jacobian_encloses_and_is_narrower() {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
        let g = &gaits[0];
        let vg = ValidatedGait::new(&biped, &g.steps).unwrap();
        let imp = vg.first_impact().unwrap();
        let mut step = vg.step(0, &imp, Phase::Corrected);
        let (hull, h, e, w) = first_step_boxes(&step, &imp, g.fixed_point, 1e-6);
        let m = IntervalField::jacobian(&step, &e).unwrap();
        let order2 = flow::flow_jacobian(&step, &hull, &e, &m, &w, Interval::point(h)).unwrap();
        assert!(
            IntervalField::taylor_jacobian(&step, &hull, &e, &w, h).is_none(),
            "off by default"
        );
        step.taylor_jacobian = true;
        let taylor = IntervalField::taylor_jacobian(&step, &hull, &e, &w, h)
            .unwrap()
            .unwrap();
        let (mut wt, mut w2) = (0.0f64, 0.0f64);
        for i in 0..DIM {
            for j in 0..DIM {
                assert!(
                    taylor[(i, j)].intersect(order2[(i, j)]).is_some(),
                    "J[{i}][{j}]: {:?} vs {:?}",
                    taylor[(i, j)],
                    order2[(i, j)]
                );
                wt = wt.max(taylor[(i, j)].width());
                w2 = w2.max(order2[(i, j)].width());
            }
        }
        assert!(wt < 0.1 * w2, "Taylor width {wt:e} vs order-2 width {w2:e}");
    }

    /// §4c: the centred Taylor Jacobian over a hull contains the (point-narrow) Taylor
    /// Jacobians of the hull's corners and centre, and is much narrower than §4b's form.
    #[test]
    fn centred_taylor_jacobian_encloses_the_flow_jacobians() {
        let biped = Biped::builtin();
        let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
        let g = &gaits[0];
        let vg = ValidatedGait::new(&biped, &g.steps).unwrap();
        let imp = vg.first_impact().unwrap();
        let mut step = vg.step(0, &imp, Phase::Corrected);
        step.taylor_jacobian = true;
        let (hull, h, e, w) = first_step_boxes(&step, &imp, g.fixed_point, 5e-5);
        let tj = |step: &Step, x: &[Interval]| {
            IntervalField::taylor_jacobian(step, x, &e, &w, h)
                .unwrap()
                .unwrap()
        };
        let naive = tj(&step, &hull);
        step.centred = 3;
        let centred = tj(&step, &hull);
        let (mut wn, mut wc) = (0.0f64, 0.0f64);
        for i in 0..DIM {
            for j in 0..DIM {
                wn = wn.max(naive[(i, j)].width());
                wc = wc.max(centred[(i, j)].width());
            }
        }
        assert!(wc < 0.2 * wn, "centred width {wc:e} vs naive {wn:e}");
        // points of the hull: its 2⁶ corners (θ is a point) and its centre; their Jacobians
        // are point-narrow and must meet the centred enclosure (a corner where every term of
        // the mean-value sum has the sign of its coefficient reaches the edge of the enclosure,
        // so a form narrower than the true range misses it)
        for s in 0..=64usize {
            let y: Vec<Interval> = (0..DIM)
                .map(|k| {
                    let x = hull[k];
                    match (s, k) {
                        (64, _) | (_, 0) => Interval::point(x.mid()),
                        _ if s >> (k - 1) & 1 == 0 => Interval::point(x.lo()),
                        _ => Interval::point(x.hi()),
                    }
                })
                .collect();
            let jp = tj(&step, &y);
            for i in 0..DIM {
                for j in 0..DIM {
                    assert!(
                        jp[(i, j)].intersect(centred[(i, j)]).is_some(),
                        "point {s} J[{i}][{j}]: {:?} not in {:?}",
                        jp[(i, j)],
                        centred[(i, j)]
                    );
                }
            }
        }
    }
}
