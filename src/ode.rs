//! Dormand–Prince 5(4) integrator with dense output and bracketed location of
//! terminal events, for fixed-size states `[f64; N]` (no heap allocation per
//! step).
//!
//! # Method
//!
//! The explicit Runge–Kutta pair of Dormand & Prince (1980), as in `DOPRI5` of
//! Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*,
//! 2nd ed., §II.4–II.6. Butcher tableau (`c | A`, then the 5th-order weights
//! `b`, which equal the last row of `A`, so the pair is FSAL):
//!
//! ```text
//!   0    |
//!   1/5  | 1/5
//!   3/10 | 3/40        9/40
//!   4/5  | 44/45      −56/15      32/9
//!   8/9  | 19372/6561 −25360/2187 64448/6561 −212/729
//!   1    | 9017/3168  −355/33     46732/5247  49/176  −5103/18656
//!   1    | 35/384      0          500/1113   125/192  −2187/6784   11/84
//!   -----+------------------------------------------------------------------
//!   b    | 35/384      0          500/1113   125/192  −2187/6784   11/84   0
//!   b−b̂  | 71/57600    0         −71/16695    71/1920 −17253/339200 22/525 −1/40
//! ```
//!
//! A step from `(t, y)` with size `h` computes `k₁ … k₆`, the 5th-order
//! solution `y₁ = y + h Σ bᵢ kᵢ` (local extrapolation), and `k₇ = f(t + h, y₁)`,
//! which is `k₁` of the next step (FSAL: six right-hand-side evaluations per
//! step).
//!
//! # Error norm
//!
//! With `Δᵢ = h Σⱼ (bⱼ − b̂ⱼ) kⱼ,ᵢ` (difference of the embedded 5th- and
//! 4th-order solutions) and `scᵢ = atol + rtol · max(|yᵢ|, |y₁,ᵢ|)`,
//!
//! ```text
//!   err = sqrt( (1/N) Σᵢ (Δᵢ / scᵢ)² ),
//! ```
//!
//! and the step is accepted iff `err ≤ 1`.
//!
//! # Step-size control
//!
//! The PI ("Lund-stabilised") controller of `DOPRI5` (HNW §IV.2) with
//! `β = 0.04`, safety factor `0.9`, and the factor bounded to `[0.2, 10]`:
//!
//! ```text
//!   h_new = h · clamp( 0.9 · err^(−α) · err_old^(β), 0.2, 10 ),  α = 0.2 − 0.75 β,
//! ```
//!
//! where `err_old = max(err of the previous accepted step, 10⁻⁴)`. After a
//! rejection, `h_new = h · max(0.2, 0.9 · err^(−α))` and the next accepted
//! step may not increase the step size. `|h| ≤ h_max` always. A trial step
//! whose stages produce non-finite values is rejected with `h ← h/5`.
//! The step size fails (`StepTooSmall`) when `|h| < h_min` or
//! `0.1 |h| ≤ ε |t|`; if that collapse was caused by non-finite stage values,
//! `NonFinite` is reported instead. The number of step *attempts* (accepted +
//! rejected) is bounded by `max_steps`.
//!
//! The initial step, unless given, is Hairer's `HINIT` estimate: `h₀ =
//! 0.01·‖y₀‖/‖f₀‖` (or `10⁻⁶`), one explicit Euler step to estimate `‖y''‖`,
//! and `h = min(100 h₀, (0.01 / max(‖f₀‖, ‖y''‖))^(1/5))`.
//!
//! # Dense output
//!
//! The continuous extension of `DOPRI5` (HNW §II.6, order 4): with
//! `θ = (t − t₀)/h`, `θ' = 1 − θ`,
//!
//! ```text
//!   y(t₀ + θh) ≈ y₀ + θ (r₁ + θ' (r₂ + θ (r₃ + θ' r₄))),
//!   r₁ = y₁ − y₀,   r₂ = h k₁ − r₁,   r₃ = r₁ − h k₇ − r₂,
//!   r₄ = h (d₁k₁ + d₃k₃ + d₄k₄ + d₅k₅ + d₆k₆ + d₇k₇),
//!   d₁ = −12715105075/11282082432,  d₃ = 87487479700/32700410799,
//!   d₄ = −10690763975/1880347072,   d₅ = 701980252875/199316789632,
//!   d₆ = −1453857185/822651844,     d₇ = 69997945/29380423.
//! ```
//!
//! It interpolates `y₀, y₁` and the derivatives `k₁, k₇` at both ends.
//! [`Step::eval`] returns `y₀` / `y₁` bit-exactly at `t₀` / `t₁`.
//!
//! # Events
//!
//! Event functions `g_j(t, y)` are terminal. After every accepted step
//! `[t₀, t₁]` they are evaluated at `(t₁, y₁)`. For each `j` the solver keeps
//! `s_j`, the sign of the most recent *nonzero* value of `g_j` seen along the
//! integration (`0` until one is seen, so a value exactly zero at the start of
//! the integration never triggers). Event `j` fires in the step if
//!
//! * `Falling`: `s_j > 0` and `g_j(t₁) ≤ 0`,
//! * `Rising`:  `s_j < 0` and `g_j(t₁) ≥ 0`,
//! * `Either`:  one of the two,
//!
//! "rising/falling" being meant along the direction of integration. The
//! crossing is then located on `φ(t) = s_j · g_j(t, dense(t))`, with `φ(t₀) >
//! 0 ≥ φ(t₁)`, by the Anderson–Björck variant of regula falsi (when the new
//! iterate replaces the newest endpoint, the older endpoint's value is scaled
//! by `m = 1 − φ(c)/φ(newest)`, or `1/2` if `m ≤ 0`; superlinear for simple
//! roots), safeguarded by a bisection after three consecutive iterations that
//! fail to halve the bracket.
//! Every iterate stays strictly inside the current bracket, which is kept
//! (`φ(a) > 0 ≥ φ(b)`), and the iteration stops when
//! `|b − a| ≤ 4 ε max(|a|, |b|, 1)` (or when `φ` is exactly zero, or when `a`
//! and `b` are adjacent floats). The event time is `t* = b`, the end of the
//! final bracket on the post-event side of the dense solution. (So `t*` is
//! the crossing of the *interpolant* to machine precision; its distance to
//! the true crossing is the dense-output error divided by `|dg/dt|`.) If
//! several events fire in one step, the earliest `t*` wins (ties: the lowest
//! index). The returned state is then produced by one genuine Dormand–Prince
//! step from `(t₀, y₀)` with size `t* − t₀` (more accurate than the
//! interpolant), and `g_j` is re-evaluated there and reported.
//!
//! Everything is deterministic: no randomness, no threads, and a fixed order
//! of floating-point operations.

#![allow(clippy::needless_range_loop)]

/// Integration options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Initial step size (its sign is ignored); `None` = automatic estimate.
    pub h_init: Option<f64>,
    /// Largest allowed `|h|`.
    pub h_max: f64,
    /// Smallest allowed `|h|` before `StepTooSmall` is reported.
    pub h_min: f64,
    /// Largest number of step attempts (accepted + rejected).
    pub max_steps: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rtol: 1e-10,
            atol: 1e-12,
            h_init: None,
            h_max: f64::INFINITY,
            h_min: 1e-14,
            max_steps: 100_000,
        }
    }
}

/// Which sign changes of an event function trigger it (along the direction of
/// integration).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// `g` goes from `< 0` to `≥ 0`.
    Rising,
    /// `g` goes from `> 0` to `≤ 0`.
    Falling,
    /// Either of the two.
    Either,
}

/// A right-hand side `y' = f(t, y)` with optional terminal event functions.
pub trait System<const N: usize> {
    type Error: std::fmt::Debug;
    fn rhs(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) -> Result<(), Self::Error>;
    /// Number of event functions (terminal events).
    fn n_events(&self) -> usize {
        0
    }
    /// g[j](t, y) for j < n_events(); the slice has length n_events(). May fail.
    fn events(&mut self, _t: f64, _y: &[f64; N], _g: &mut [f64]) -> Result<(), Self::Error> {
        Ok(())
    }
    /// Direction filter of event `j`.
    fn direction(&self, _j: usize) -> Direction {
        Direction::Either
    }
    /// Where the right-hand side is next discontinuous in time (forward integration only):
    /// the *last* time `b > t` of the smooth piece that holds the times just after `t`, so that
    /// `rhs` at `b` is still on that piece and at every time after `b` on the next one. A step
    /// never crosses `b`: it ends there, and the next step starts from the next piece's slope
    /// (`rhs` at the float after `b`). `None` (the default): smooth in time.
    fn next_breakpoint(&self, _t: f64) -> Option<f64> {
        None
    }
}

/// How an integration ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome<const N: usize> {
    /// `t_end` was reached (`t == t_end` exactly).
    Reached { t: f64, y: [f64; N] },
    /// Event `index` fired at time `t`; `y` is the state there (one genuine
    /// DOPRI step from the last accepted point) and `g = g_index(t, y)`.
    Event {
        index: usize,
        t: f64,
        y: [f64; N],
        g: f64,
    },
}

/// Failure of [`solve`].
#[derive(Debug, thiserror::Error)]
pub enum OdeError<E> {
    /// The right-hand side or an event function returned an error.
    #[error("system function failed: {0:?}")]
    System(E),
    /// The step size fell below `h_min` (or below the resolution of `t`).
    #[error("step size {h:e} too small at t = {t}")]
    StepTooSmall { t: f64, h: f64 },
    /// More than `max_steps` step attempts.
    #[error("{steps} step attempts reached at t = {t}")]
    TooManySteps { t: f64, steps: usize },
    /// The state, its derivative or an event function became non-finite.
    #[error("non-finite state, derivative or event value at t = {t}")]
    NonFinite { t: f64 },
}

/// Counters of one call to [`solve`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps (the final re-step to an event is not counted).
    pub steps: usize,
    /// Rejected step attempts (error too large or non-finite stages).
    pub rejected: usize,
    /// Calls of `System::rhs`.
    pub rhs_evals: usize,
    /// Calls of `System::events`.
    pub event_evals: usize,
}

/// An accepted step with its dense output: `eval(t, &mut y)` for t in [t0, t1].
#[derive(Clone, Copy, Debug)]
pub struct Step<'a, const N: usize> {
    pub t0: f64,
    pub t1: f64,
    y0: &'a [f64; N],
    y1: &'a [f64; N],
    /// `r₁ … r₄` of the continuous extension.
    cont: &'a [[f64; N]; 4],
}

impl<const N: usize> Step<'_, N> {
    /// Dense output at `t` (4th order; `t` outside `[t0, t1]` extrapolates).
    /// Exactly `y0` at `t0` and exactly `y1` at `t1`.
    pub fn eval(&self, t: f64, y: &mut [f64; N]) {
        if t == self.t1 {
            *y = *self.y1;
            return;
        }
        if t == self.t0 {
            *y = *self.y0;
            return;
        }
        let th = (t - self.t0) / (self.t1 - self.t0);
        let th1 = 1.0 - th;
        let c = self.cont;
        for i in 0..N {
            y[i] = self.y0[i] + th * (c[0][i] + th1 * (c[1][i] + th * (c[2][i] + th1 * c[3][i])));
        }
    }
    pub fn y0(&self) -> &[f64; N] {
        self.y0
    }
    pub fn y1(&self) -> &[f64; N] {
        self.y1
    }
}

// ---------------------------------------------------------------- tableau

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// ------------------------------------------------------- controller constants

const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;
const SAFE: f64 = 0.9;
/// 1 / smallest step-size factor.
const FACC1: f64 = 1.0 / 0.2;
/// 1 / largest step-size factor.
const FACC2: f64 = 1.0 / 10.0;
/// Step-size factor after a trial with non-finite stage values.
const NONFINITE_SHRINK: f64 = 0.2;
/// Bracketing iterations are capped (bisection alone needs far fewer).
const MAX_ROOT_ITERS: usize = 400;
/// Event buffers up to this many events live on the stack.
const STACK_EVENTS: usize = 16;

fn all_finite<const N: usize>(v: &[f64; N]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// One Dormand–Prince step: given `k[0] = f(t, y)`, fills `k[1..7]` and the
/// 5th-order solution `y1` at `t1` (`t1` is `t + h` up to rounding; it is
/// passed so the last stage sits exactly at the step's end).
#[allow(clippy::too_many_arguments)]
fn dopri_stages<const N: usize, S: System<N>>(
    sys: &mut S,
    t: f64,
    y: &[f64; N],
    h: f64,
    t1: f64,
    k: &mut [[f64; N]; 7],
    y1: &mut [f64; N],
    stats: &mut Stats,
) -> Result<(), S::Error> {
    let mut ys = [0.0; N];
    for i in 0..N {
        ys[i] = y[i] + h * (A21 * k[0][i]);
    }
    stats.rhs_evals += 1;
    sys.rhs(t + C2 * h, &ys, &mut k[1])?;
    for i in 0..N {
        ys[i] = y[i] + h * (A31 * k[0][i] + A32 * k[1][i]);
    }
    stats.rhs_evals += 1;
    sys.rhs(t + C3 * h, &ys, &mut k[2])?;
    for i in 0..N {
        ys[i] = y[i] + h * (A41 * k[0][i] + A42 * k[1][i] + A43 * k[2][i]);
    }
    stats.rhs_evals += 1;
    sys.rhs(t + C4 * h, &ys, &mut k[3])?;
    for i in 0..N {
        ys[i] = y[i] + h * (A51 * k[0][i] + A52 * k[1][i] + A53 * k[2][i] + A54 * k[3][i]);
    }
    stats.rhs_evals += 1;
    sys.rhs(t + C5 * h, &ys, &mut k[4])?;
    for i in 0..N {
        ys[i] = y[i]
            + h * (A61 * k[0][i] + A62 * k[1][i] + A63 * k[2][i] + A64 * k[3][i] + A65 * k[4][i]);
    }
    stats.rhs_evals += 1;
    sys.rhs(t1, &ys, &mut k[5])?;
    for i in 0..N {
        y1[i] = y[i]
            + h * (A71 * k[0][i] + A73 * k[2][i] + A74 * k[3][i] + A75 * k[4][i] + A76 * k[5][i]);
    }
    stats.rhs_evals += 1;
    sys.rhs(t1, y1, &mut k[6])?;
    Ok(())
}

/// The error norm of a completed trial step (NaN/∞ if anything is non-finite).
fn error_norm<const N: usize>(
    y: &[f64; N],
    y1: &[f64; N],
    k: &[[f64; N]; 7],
    h: f64,
    opts: &Options,
) -> f64 {
    if N == 0 {
        return 0.0;
    }
    let mut sum = 0.0;
    for i in 0..N {
        let sc = opts.atol + opts.rtol * y[i].abs().max(y1[i].abs());
        let d = h
            * (E1 * k[0][i]
                + E3 * k[2][i]
                + E4 * k[3][i]
                + E5 * k[4][i]
                + E6 * k[5][i]
                + E7 * k[6][i]);
        let r = d / sc;
        sum += r * r;
    }
    if !all_finite(y1) || !all_finite(&k[6]) {
        return f64::NAN;
    }
    (sum / N as f64).sqrt()
}

/// Coefficients `r₁ … r₄` of the continuous extension.
fn dense_coeffs<const N: usize>(
    y: &[f64; N],
    y1: &[f64; N],
    k: &[[f64; N]; 7],
    h: f64,
    cont: &mut [[f64; N]; 4],
) {
    for i in 0..N {
        let ydiff = y1[i] - y[i];
        let bspl = h * k[0][i] - ydiff;
        cont[0][i] = ydiff;
        cont[1][i] = bspl;
        cont[2][i] = ydiff - h * k[6][i] - bspl;
        cont[3][i] = h
            * (D1 * k[0][i]
                + D3 * k[2][i]
                + D4 * k[3][i]
                + D5 * k[4][i]
                + D6 * k[5][i]
                + D7 * k[6][i]);
    }
}

/// Hairer's `HINIT` initial step estimate (one extra rhs evaluation).
#[allow(clippy::too_many_arguments)]
fn initial_step<const N: usize, S: System<N>>(
    sys: &mut S,
    t0: f64,
    y0: &[f64; N],
    f0: &[f64; N],
    dir: f64,
    span: f64,
    opts: &Options,
    stats: &mut Stats,
) -> Result<f64, S::Error> {
    let hmax = opts.h_max.min(span);
    let mut dnf = 0.0;
    let mut dny = 0.0;
    for i in 0..N {
        let sk = opts.atol + opts.rtol * y0[i].abs();
        dnf += (f0[i] / sk).powi(2);
        dny += (y0[i] / sk).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(hmax);
    let mut y1 = [0.0; N];
    for i in 0..N {
        y1[i] = y0[i] + dir * h * f0[i];
    }
    let mut f1 = [0.0; N];
    stats.rhs_evals += 1;
    sys.rhs(t0 + dir * h, &y1, &mut f1)?;
    let mut der2 = 0.0;
    for i in 0..N {
        let sk = opts.atol + opts.rtol * y0[i].abs();
        der2 += ((f1[i] - f0[i]) / sk).powi(2);
    }
    let der2 = der2.sqrt() / h;
    if !der2.is_finite() {
        // The trial point is already out of range: stay with the cautious guess.
        return Ok(h);
    }
    let der12 = der2.max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        1e-6_f64.max(h * 1e-3)
    } else {
        (0.01 / der12).powf(0.2)
    };
    Ok((100.0 * h).min(h1).min(hmax))
}

/// Why the step size collapsed (selects `StepTooSmall` vs `NonFinite`).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Shrink {
    None,
    Accuracy,
    NonFinite,
}

/// Integrate from (t0, y0) until t_end or the first terminal event, whichever first.
///
/// `observer` is called after every accepted step (for recording
/// trajectories), in order. When an event fires within a step, that step is
/// not reported in full; instead the final step to the event, `[t0, t*]`
/// (with its own dense output from the genuine re-step), is reported, and it
/// is the last call. `t_end` may be `±∞` (integrate until an event, bounded
/// by `max_steps`); `t_end < t0` integrates backwards.
pub fn solve<const N: usize, S: System<N>>(
    sys: &mut S,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    opts: &Options,
    mut observer: impl FnMut(&Step<'_, N>),
) -> Result<(Outcome<N>, Stats), OdeError<S::Error>> {
    let mut stats = Stats::default();
    if !t0.is_finite() || t_end.is_nan() || !all_finite(&y0) {
        return Err(OdeError::NonFinite { t: t0 });
    }
    if t_end == t0 {
        return Ok((Outcome::Reached { t: t0, y: y0 }, stats));
    }
    let dir = if t_end > t0 { 1.0 } else { -1.0 };

    // Event buffers: previous g, current g, last nonzero sign, scratch.
    let ne = sys.n_events();
    let mut stack_buf = [0.0; 4 * STACK_EVENTS];
    let mut heap_buf = Vec::new();
    let buf: &mut [f64] = if ne <= STACK_EVENTS {
        &mut stack_buf[..4 * ne]
    } else {
        heap_buf.resize(4 * ne, 0.0);
        &mut heap_buf
    };
    let (g_prev, rest) = buf.split_at_mut(ne);
    let (g_new, rest) = rest.split_at_mut(ne);
    let (sign, g_tmp) = rest.split_at_mut(ne);

    let mut k = [[0.0; N]; 7];
    stats.rhs_evals += 1;
    sys.rhs(t0, &y0, &mut k[0]).map_err(OdeError::System)?;
    if !all_finite(&k[0]) {
        return Err(OdeError::NonFinite { t: t0 });
    }
    if ne > 0 {
        stats.event_evals += 1;
        sys.events(t0, &y0, g_prev).map_err(OdeError::System)?;
        for j in 0..ne {
            if !g_prev[j].is_finite() {
                return Err(OdeError::NonFinite { t: t0 });
            }
            sign[j] = if g_prev[j] > 0.0 {
                1.0
            } else if g_prev[j] < 0.0 {
                -1.0
            } else {
                0.0
            };
        }
    }

    let span = (t_end - t0).abs();
    let mut h = match opts.h_init {
        Some(h) => h.abs().min(opts.h_max).min(span),
        None => {
            let f0 = k[0];
            initial_step(sys, t0, &y0, &f0, dir, span, opts, &mut stats)
                .map_err(OdeError::System)?
        }
    } * dir;

    let mut t = t0;
    let mut y = y0;
    let mut y1 = [0.0; N];
    let mut cont = [[0.0; N]; 4];
    let mut facold: f64 = 1e-4;
    let mut reject = false;
    let mut shrink = Shrink::None;

    loop {
        let attempts = stats.steps + stats.rejected;
        if attempts >= opts.max_steps {
            return Err(OdeError::TooManySteps { t, steps: attempts });
        }
        if h.abs() < opts.h_min || h.is_nan() || 0.1 * h.abs() <= f64::EPSILON * t.abs() {
            return Err(if shrink == Shrink::NonFinite {
                OdeError::NonFinite { t }
            } else {
                OdeError::StepTooSmall { t, h }
            });
        }
        let mut last = (t + 1.01 * h - t_end) * dir >= 0.0;
        let (mut hs, mut t1) = if last { (t_end - t, t_end) } else { (h, t + h) };
        // a breakpoint inside the step (or just past it) ends the step there
        let mut at_break = false;
        if dir > 0.0
            && let Some(b) = sys.next_breakpoint(t)
            && b > t
            && b < t_end
            && t + 1.01 * hs >= b
        {
            (hs, t1, last, at_break) = (b - t, b, false, true);
        }

        dopri_stages(sys, t, &y, hs, t1, &mut k, &mut y1, &mut stats).map_err(OdeError::System)?;
        let err = error_norm(&y, &y1, &k, hs, opts);

        if !err.is_finite() {
            stats.rejected += 1;
            reject = true;
            shrink = Shrink::NonFinite;
            h = hs * NONFINITE_SHRINK;
            continue;
        }
        let fac11 = err.powf(EXPO1);
        let fac = (fac11 / facold.powf(BETA) / SAFE).clamp(FACC2, FACC1);
        if err > 1.0 {
            stats.rejected += 1;
            reject = true;
            shrink = Shrink::Accuracy;
            h = hs / FACC1.min(fac11 / SAFE);
            continue;
        }

        // ---- accepted step [t, t1]
        stats.steps += 1;
        facold = err.max(1e-4);
        let mut hnew = hs / fac;
        if at_break {
            // the step was cut short by the breakpoint, not by its error
            hnew = dir * hnew.abs().max(h.abs());
        }
        if hnew.abs() > opts.h_max {
            hnew = dir * opts.h_max;
        }
        if reject {
            hnew = dir * hnew.abs().min(hs.abs());
        }
        reject = false;
        dense_coeffs(&y, &y1, &k, hs, &mut cont);

        if ne > 0 {
            stats.event_evals += 1;
            sys.events(t1, &y1, g_new).map_err(OdeError::System)?;
            if g_new.iter().any(|g| !g.is_finite()) {
                return Err(OdeError::NonFinite { t: t1 });
            }
            let step = Step {
                t0: t,
                t1,
                y0: &y,
                y1: &y1,
                cont: &cont,
            };
            // Earliest firing event: (t*, index).
            let mut best: Option<(f64, usize)> = None;
            for j in 0..ne {
                let s = sign[j];
                let g1 = g_new[j];
                let fires = match sys.direction(j) {
                    Direction::Falling => s > 0.0 && g1 <= 0.0,
                    Direction::Rising => s < 0.0 && g1 >= 0.0,
                    Direction::Either => (s > 0.0 && g1 <= 0.0) || (s < 0.0 && g1 >= 0.0),
                };
                if !fires {
                    continue;
                }
                let tj = locate(sys, &step, j, s, g_prev[j], g1, g_tmp, &mut stats)?;
                if best.is_none_or(|(tb, _)| (tj - tb) * dir < 0.0) {
                    best = Some((tj, j));
                }
            }
            if let Some((ts, index)) = best {
                return finish_at_event(sys, &step, &k, ts, index, g_tmp, &mut stats, observer);
            }
        }

        observer(&Step {
            t0: t,
            t1,
            y0: &y,
            y1: &y1,
            cont: &cont,
        });
        if last {
            return Ok((Outcome::Reached { t: t_end, y: y1 }, stats));
        }
        t = t1;
        y = y1;
        if at_break {
            // the next piece's slope (k[6] is the last one's)
            stats.rhs_evals += 1;
            sys.rhs(t.next_up(), &y, &mut k[0])
                .map_err(OdeError::System)?;
            if !all_finite(&k[0]) {
                return Err(OdeError::NonFinite { t });
            }
        } else {
            k[0] = k[6];
        }
        for j in 0..ne {
            g_prev[j] = g_new[j];
            if g_new[j] > 0.0 {
                sign[j] = 1.0;
            } else if g_new[j] < 0.0 {
                sign[j] = -1.0;
            }
        }
        h = hnew;
    }
}

/// Locate the crossing of event `j` inside `step` by safeguarded Anderson–Björck on
/// `φ(t) = s · g_j(t, dense(t))`, `φ(t0) > 0 ≥ φ(t1)`. Returns the right end of
/// the final bracket.
#[allow(clippy::too_many_arguments)]
fn locate<const N: usize, S: System<N>>(
    sys: &mut S,
    step: &Step<'_, N>,
    j: usize,
    s: f64,
    g0: f64,
    g1: f64,
    g_tmp: &mut [f64],
    stats: &mut Stats,
) -> Result<f64, OdeError<S::Error>> {
    let (mut a, mut b) = (step.t0, step.t1);
    let (mut fa, mut fb) = (s * g0, s * g1);
    let tol = 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1.0);
    let mut yc = [0.0; N];
    // Which endpoint holds the newest iterate (initially t1).
    let mut newest_b = true;
    let mut width_ref = (b - a).abs();
    let mut stalled = 0u32;
    let mut bisect = false;
    for _ in 0..MAX_ROOT_ITERS {
        if fb == 0.0 || (b - a).abs() <= tol {
            break;
        }
        let mid = a + 0.5 * (b - a);
        let mut c = if bisect {
            mid
        } else {
            b - fb * (b - a) / (fb - fa)
        };
        // Strictly inside (a, b) in either orientation, else bisect.
        let inside = (c - a) * (b - c) > 0.0; // false for NaN too
        if !inside {
            c = mid;
        }
        if c == a || c == b {
            break; // a and b are adjacent floats
        }
        step.eval(c, &mut yc);
        stats.event_evals += 1;
        sys.events(c, &yc, g_tmp).map_err(OdeError::System)?;
        let fc = s * g_tmp[j];
        if !fc.is_finite() {
            return Err(OdeError::NonFinite { t: c });
        }
        let replace_b = fc <= 0.0;
        if !bisect && replace_b == newest_b {
            // The retained endpoint is the older one: Anderson–Björck
            // scaling of its value (m = 1/2 when the ratio is unusable).
            let f_replaced = if replace_b { fb } else { fa };
            let m = 1.0 - fc / f_replaced;
            let m = if m > 0.0 { m } else { 0.5 };
            if replace_b {
                fa *= m;
            } else {
                fb *= m;
            }
        }
        if replace_b {
            b = c;
            fb = fc;
        } else {
            a = c;
            fa = fc;
        }
        newest_b = replace_b;
        // Safeguard: bisect after three iterations without halving.
        let w = (b - a).abs();
        if bisect || w <= 0.5 * width_ref {
            width_ref = w;
            stalled = 0;
            bisect = false;
        } else {
            stalled += 1;
            bisect = stalled >= 3;
        }
    }
    Ok(b)
}

/// Re-step from the accepted step's start to the event time, report the step
/// to the observer, and build the outcome.
#[allow(clippy::too_many_arguments)]
fn finish_at_event<const N: usize, S: System<N>>(
    sys: &mut S,
    step: &Step<'_, N>,
    k: &[[f64; N]; 7],
    ts: f64,
    index: usize,
    g_tmp: &mut [f64],
    stats: &mut Stats,
    mut observer: impl FnMut(&Step<'_, N>),
) -> Result<(Outcome<N>, Stats), OdeError<S::Error>> {
    let y_event;
    if ts == step.t1 {
        y_event = *step.y1;
        observer(step);
    } else {
        let hs = ts - step.t0;
        let mut kk = [[0.0; N]; 7];
        kk[0] = k[0];
        let mut ye = [0.0; N];
        dopri_stages(sys, step.t0, step.y0, hs, ts, &mut kk, &mut ye, stats)
            .map_err(OdeError::System)?;
        if !all_finite(&ye) || !all_finite(&kk[6]) {
            return Err(OdeError::NonFinite { t: ts });
        }
        let mut cont = [[0.0; N]; 4];
        dense_coeffs(step.y0, &ye, &kk, hs, &mut cont);
        observer(&Step {
            t0: step.t0,
            t1: ts,
            y0: step.y0,
            y1: &ye,
            cont: &cont,
        });
        y_event = ye;
    }
    stats.event_evals += 1;
    sys.events(ts, &y_event, g_tmp).map_err(OdeError::System)?;
    let g = g_tmp[index];
    if !g.is_finite() {
        return Err(OdeError::NonFinite { t: ts });
    }
    Ok((
        Outcome::Event {
            index,
            t: ts,
            y: y_event,
            g,
        },
        *stats,
    ))
}
