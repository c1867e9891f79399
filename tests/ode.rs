//! Tests of the Dormand–Prince 5(4) integrator with dense output and event
//! location (`safeswitch::ode`).

use nalgebra::Matrix2;
use proptest::prelude::*;
use safeswitch::ode::{Direction, OdeError, Options, Outcome, Stats, Step, System, solve};

const G: f64 = 9.81;

// ------------------------------------------------------------------ systems

/// `y'' = -y` as a first-order system `(x, v)`.
struct Harmonic;

impl System<2> for Harmonic {
    type Error = ();
    fn rhs(&mut self, _t: f64, y: &[f64; 2], dy: &mut [f64; 2]) -> Result<(), ()> {
        dy[0] = y[1];
        dy[1] = -y[0];
        Ok(())
    }
}

/// `y' = λ y`.
struct Exponential(f64);

impl System<1> for Exponential {
    type Error = ();
    fn rhs(&mut self, _t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
        dy[0] = self.0 * y[0];
        Ok(())
    }
}

/// `y' = cos t`.
struct Cosine;

impl System<1> for Cosine {
    type Error = ();
    fn rhs(&mut self, t: f64, _y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
        dy[0] = t.cos();
        Ok(())
    }
}

/// A ball `(height, velocity)` under gravity; event `j` is
/// `sign_j · (height − level_j)` with direction `dir_j`.
struct Ball {
    events: Vec<(f64, f64, Direction)>,
}

impl Ball {
    fn new(events: &[(f64, f64, Direction)]) -> Self {
        Ball {
            events: events.to_vec(),
        }
    }
    fn ground() -> Self {
        Ball::new(&[(0.0, 1.0, Direction::Falling)])
    }
}

impl System<2> for Ball {
    type Error = ();
    fn rhs(&mut self, _t: f64, y: &[f64; 2], dy: &mut [f64; 2]) -> Result<(), ()> {
        dy[0] = y[1];
        dy[1] = -G;
        Ok(())
    }
    fn n_events(&self) -> usize {
        self.events.len()
    }
    fn events(&mut self, _t: f64, y: &[f64; 2], g: &mut [f64]) -> Result<(), ()> {
        for (gj, &(level, sign, _)) in g.iter_mut().zip(&self.events) {
            *gj = sign * (y[0] - level);
        }
        Ok(())
    }
    fn direction(&self, j: usize) -> Direction {
        self.events[j].2
    }
}

/// The two times at which a ball thrown from height `h0` with velocity `v0`
/// is at height `level` (smaller root first).
fn ball_times(h0: f64, v0: f64, level: f64) -> (f64, f64) {
    let disc = (v0 * v0 + 2.0 * G * (h0 - level)).sqrt();
    ((v0 - disc) / G, (v0 + disc) / G)
}

fn no_obs<const N: usize>(_: &Step<'_, N>) {}

fn expect_event<const N: usize>(out: Outcome<N>) -> (usize, f64, [f64; N], f64) {
    match out {
        Outcome::Event { index, t, y, g } => (index, t, y, g),
        Outcome::Reached { t, .. } => panic!("expected an event, reached t = {t}"),
    }
}

fn expect_reached<const N: usize>(out: Outcome<N>) -> (f64, [f64; N]) {
    match out {
        Outcome::Reached { t, y } => (t, y),
        Outcome::Event { index, t, .. } => panic!("unexpected event {index} at t = {t}"),
    }
}

fn tol(rtol: f64) -> Options {
    Options {
        rtol,
        atol: rtol * 1e-2,
        ..Options::default()
    }
}

fn harmonic_error(opts: &Options) -> (f64, Stats) {
    let (out, stats) = solve(&mut Harmonic, 0.0, [1.0, 0.0], 10.0, opts, no_obs).unwrap();
    let (t, y) = expect_reached(out);
    assert_eq!(t, 10.0);
    let err = (y[0] - 10f64.cos()).abs().max((y[1] + 10f64.sin()).abs());
    (err, stats)
}

// ------------------------------------------------------------------ accuracy

#[test]
fn harmonic_oscillator_global_error() {
    let (err, stats) = harmonic_error(&Options::default());
    println!("harmonic t=10: err {err:e}, {stats:?}");
    assert!(err < 1e-8, "error {err:e}");
    assert_eq!(stats.rhs_evals, 6 * (stats.steps + stats.rejected) + 2);
}

#[test]
fn exponential_global_error() {
    let (out, stats) = solve(
        &mut Exponential(-1.0),
        0.0,
        [1.0],
        10.0,
        &Options::default(),
        no_obs,
    )
    .unwrap();
    let (_, y) = expect_reached(out);
    let rel = (y[0] / (-10f64).exp() - 1.0).abs();
    println!("exp(-t) at 10: rel err {rel:e}, {stats:?}");
    assert!(rel < 1e-8, "relative error {rel:e}");
    let (out, _) = solve(
        &mut Exponential(0.5),
        0.0,
        [1.0],
        10.0,
        &Options::default(),
        no_obs,
    )
    .unwrap();
    let (_, y) = expect_reached(out);
    let rel = (y[0] / 5f64.exp() - 1.0).abs();
    assert!(rel < 1e-8, "relative error {rel:e}");
}

#[test]
fn backward_integration() {
    let (out, _) = solve(
        &mut Exponential(-1.0),
        1.0,
        [(-1f64).exp()],
        -2.0,
        &Options::default(),
        no_obs,
    )
    .unwrap();
    let (t, y) = expect_reached(out);
    assert_eq!(t, -2.0);
    assert!((y[0] / 2f64.exp() - 1.0).abs() < 1e-8, "{}", y[0]);
}

/// Error-per-step control with local extrapolation: the global error is about
/// proportional to the tolerance, and the number of steps grows like
/// `tol^(-1/5)` (5th-order steps).
#[test]
fn error_decreases_with_tolerance() {
    let (e6, s6) = harmonic_error(&tol(1e-6));
    let (e9, s9) = harmonic_error(&tol(1e-9));
    let (e12, _) = harmonic_error(&tol(1e-12));
    let ratio = e6 / e9;
    let step_ratio = s9.steps as f64 / s6.steps as f64;
    println!(
        "err {e6:e} / {e9:e} / {e12:e}: ratio {ratio:.1}; steps {} / {} (ratio {step_ratio:.2}, 5th order: {:.2})",
        s6.steps,
        s9.steps,
        1e3f64.powf(0.2)
    );
    assert!(e9 < e6 && e12 < e9);
    assert!((30.0..3e4).contains(&ratio), "error ratio {ratio}");
    assert!((2.5..6.0).contains(&step_ratio), "step ratio {step_ratio}");
}

/// With the step size pinned (h_init = h_max = h, tolerance huge) the global
/// error is O(h⁵): halving h divides it by ≈ 32.
#[test]
fn fixed_step_convergence_order_is_five() {
    let err = |h: f64| {
        let opts = Options {
            rtol: 1e6,
            atol: 1e6,
            h_init: Some(h),
            h_max: h,
            ..Options::default()
        };
        let (e, stats) = harmonic_error(&opts);
        assert_eq!(stats.steps, (10.0 / h).round() as usize);
        assert_eq!(stats.rejected, 0);
        e
    };
    let (e1, e2, e3) = (err(0.2), err(0.1), err(0.05));
    let p1 = (e1 / e2).log2();
    let p2 = (e2 / e3).log2();
    println!("fixed step errors {e1:e} {e2:e} {e3:e}; observed orders {p1:.3} {p2:.3}");
    assert!((4.6..5.4).contains(&p1), "order {p1}");
    assert!((4.6..5.4).contains(&p2), "order {p2}");
}

// ------------------------------------------------------------------ dense output

fn dense_error(opts: &Options) -> (f64, usize) {
    let mut max_err = 0.0f64;
    let mut n = 0;
    let (out, _) = solve(&mut Cosine, 0.0, [0.0], 10.0, opts, |s: &Step<'_, 1>| {
        let mut y = [0.0];
        s.eval(s.t0, &mut y);
        assert_eq!(y, *s.y0());
        s.eval(s.t1, &mut y);
        assert_eq!(y, *s.y1());
        for i in 1..10 {
            let t = s.t0 + (s.t1 - s.t0) * i as f64 / 10.0;
            s.eval(t, &mut y);
            max_err = max_err.max((y[0] - t.sin()).abs());
        }
        n += 1;
    })
    .unwrap();
    expect_reached(out);
    (max_err, n)
}

#[test]
fn dense_output_matches_sine() {
    let (err, n) = dense_error(&Options::default());
    println!("dense output, rtol 1e-10: max interior error {err:e} over {n} steps");
    assert!(err < 1e-9, "dense error {err:e}");
    // Long steps: the interpolant stays 4th-order accurate (error ≈ h⁵).
    let opts = Options {
        rtol: 1e6,
        atol: 1e6,
        h_init: Some(0.25),
        h_max: 0.25,
        ..Options::default()
    };
    let (err_h, _) = dense_error(&opts);
    let opts = Options {
        h_init: Some(0.125),
        h_max: 0.125,
        ..opts
    };
    let (err_h2, _) = dense_error(&opts);
    let p = (err_h / err_h2).log2();
    println!("dense output, fixed h 0.25 / 0.125: {err_h:e} / {err_h2:e}, order {p:.2}");
    assert!(err_h < 1e-5, "{err_h:e}");
    assert!(p > 3.5, "dense order {p}");
}

// ------------------------------------------------------------------ events

#[test]
fn falling_ball_event_is_precise() {
    let (h0, v0) = (1.0, 0.3);
    let (_, t_exact) = ball_times(h0, v0, 0.0);
    let mut steps = Vec::new();
    let (out, stats) = solve(
        &mut Ball::ground(),
        0.0,
        [h0, v0],
        10.0,
        &Options::default(),
        |s: &Step<'_, 2>| steps.push((s.t0, s.t1, *s.y1())),
    )
    .unwrap();
    let (index, t, y, g) = expect_event(out);
    println!(
        "ball: t* = {t:.17} (exact {t_exact:.17}, diff {:e}), y = {y:?}, g = {g:e}, {stats:?}",
        t - t_exact
    );
    assert_eq!(index, 0);
    assert!((t - t_exact).abs() < 1e-12, "{t} vs {t_exact}");
    assert!(y[0].abs() < 1e-12 && g == y[0]);
    assert!((y[1] + G * t_exact - v0).abs() < 1e-11);
    // The observer saw contiguous steps, the last one ending at the event.
    assert!(!steps.is_empty());
    assert_eq!(steps[0].0, 0.0);
    for w in steps.windows(2) {
        assert_eq!(w[0].1, w[1].0);
    }
    let last = steps.last().unwrap();
    assert_eq!(last.1, t);
    assert_eq!(last.2, y);
}

#[test]
fn rising_event_and_direction_filtering() {
    // The ball rises from 1 to 1 + v0²/(2G) ≈ 1.00459 and falls back.
    let (h0, v0, level) = (1.0, 0.3, 1.002);
    let (t_up, t_down) = ball_times(h0, v0, level);
    let run = |dir: Direction| {
        let (out, _) = solve(
            &mut Ball::new(&[(level, 1.0, dir)]),
            0.0,
            [h0, v0],
            10.0,
            &Options::default(),
            no_obs,
        )
        .unwrap();
        expect_event(out)
    };
    let (_, t, y, _) = run(Direction::Rising);
    assert!((t - t_up).abs() < 1e-12, "rising {t} vs {t_up}");
    assert!(y[1] > 0.0);
    let (_, t, y, _) = run(Direction::Falling);
    assert!((t - t_down).abs() < 1e-12, "falling {t} vs {t_down}");
    assert!(y[1] < 0.0);
    let (_, t, _, _) = run(Direction::Either);
    assert!((t - t_up).abs() < 1e-12, "either {t} vs {t_up}");
    // Rising of −(h − level) is the falling crossing of h.
    let (out, _) = solve(
        &mut Ball::new(&[(level, -1.0, Direction::Rising)]),
        0.0,
        [h0, v0],
        10.0,
        &Options::default(),
        no_obs,
    )
    .unwrap();
    let (_, t, _, g) = expect_event(out);
    assert!((t - t_down).abs() < 1e-12, "{t} vs {t_down}");
    assert!(g.abs() < 1e-12);
    // A level never reached from below: Rising never fires.
    let (out, _) = solve(
        &mut Ball::new(&[(0.5, 1.0, Direction::Rising)]),
        0.0,
        [h0, v0],
        0.6,
        &Options::default(),
        no_obs,
    )
    .unwrap();
    expect_reached(out);
}

#[test]
fn event_zero_at_start_does_not_trigger() {
    // Thrown up from the ground: g = h is exactly 0 at t0.
    for dir in [Direction::Falling, Direction::Either] {
        let (out, _) = solve(
            &mut Ball::new(&[(0.0, 1.0, dir)]),
            0.0,
            [0.0, 2.0],
            10.0,
            &Options::default(),
            no_obs,
        )
        .unwrap();
        let (_, t, _, _) = expect_event(out);
        assert!((t - 4.0 / G).abs() < 1e-12, "{dir:?}: {t}");
    }
    // Moving down from the ground: the first nonzero sign is already
    // negative, so neither Falling nor Rising fires.
    for dir in [Direction::Falling, Direction::Rising, Direction::Either] {
        let (out, _) = solve(
            &mut Ball::new(&[(0.0, 1.0, dir)]),
            0.0,
            [0.0, -1.0],
            1.0,
            &Options::default(),
            no_obs,
        )
        .unwrap();
        expect_reached(out);
    }
}

#[test]
fn two_events_in_one_step_earliest_wins() {
    let (h0, v0) = (1.0, 0.3);
    let (_, t_half) = ball_times(h0, v0, 0.5);
    // The quadratic trajectory is integrated exactly, so a first step of 10
    // is accepted and both levels are crossed within it.
    let opts = Options {
        h_init: Some(10.0),
        ..Options::default()
    };
    for (events, expect) in [
        (
            [
                (0.0, 1.0, Direction::Falling),
                (0.5, 1.0, Direction::Falling),
            ],
            1,
        ),
        (
            [
                (0.5, 1.0, Direction::Falling),
                (0.0, 1.0, Direction::Falling),
            ],
            0,
        ),
    ] {
        let mut n_obs = 0;
        let (out, stats) = solve(
            &mut Ball::new(&events),
            0.0,
            [h0, v0],
            10.0,
            &opts,
            |_: &Step<'_, 2>| n_obs += 1,
        )
        .unwrap();
        assert_eq!(stats.steps, 1, "both events must fire in the same step");
        assert_eq!(n_obs, 1);
        let (index, t, y, _) = expect_event(out);
        assert_eq!(index, expect);
        assert!((t - t_half).abs() < 1e-12, "{t} vs {t_half}");
        assert!((y[0] - 0.5).abs() < 1e-12);
    }
}

/// `y' = −y` with an event depending on t alone, `g = φ(t)`: the located time
/// is limited only by the bracket width (4ε), not by the dense output.
struct TimeEvent(fn(f64) -> f64, Direction);

impl System<1> for TimeEvent {
    type Error = ();
    fn rhs(&mut self, _t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
        dy[0] = -y[0];
        Ok(())
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&mut self, t: f64, _y: &[f64; 1], g: &mut [f64]) -> Result<(), ()> {
        g[0] = (self.0)(t);
        Ok(())
    }
    fn direction(&self, _j: usize) -> Direction {
        self.1
    }
}

#[test]
fn event_bracket_reaches_machine_precision() {
    type Case = (fn(f64) -> f64, Direction, f64);
    let cases: [Case; 3] = [
        (|t| t.exp() - 2.0, Direction::Rising, std::f64::consts::LN_2),
        (|t| (t - 0.3).powi(3) * (1.0 + t), Direction::Rising, 0.3),
        (|t| 0.7 - t.sin(), Direction::Falling, 0.7f64.asin()),
    ];
    for (phi, dir, root) in cases {
        let (out, stats) = solve(
            &mut TimeEvent(phi, dir),
            0.0,
            [1.0],
            3.0,
            &Options::default(),
            no_obs,
        )
        .unwrap();
        let (_, t, y, _) = expect_event(out);
        println!(
            "time event: t* − root = {:e}, {} event evals, {stats:?}",
            t - root,
            stats.event_evals
        );
        // (For the cubic, t − 0.3 is computed exactly near 0.3, so the sign of
        // φ is exact and its only zero is the float 0.3: a triple root, slow
        // for regula falsi, handled by the bisection safeguard.)
        let allowed = 4.0 * f64::EPSILON;
        assert!((t - root).abs() <= allowed, "{t} vs {root}");
        assert!((y[0] - (-t).exp()).abs() < 1e-9);
    }
}

/// Restart after every impact with v ← −0.8 v; impact times are analytic.
fn bounce(n: usize) -> Vec<(f64, [f64; 2], Stats)> {
    let mut t = 0.0;
    let mut y = [1.0, 0.3];
    let mut out = Vec::new();
    for _ in 0..n {
        let (o, stats) = solve(
            &mut Ball::ground(),
            t,
            y,
            t + 100.0,
            &Options::default(),
            no_obs,
        )
        .unwrap();
        let (_, te, ye, _) = expect_event(o);
        out.push((te, ye, stats));
        t = te;
        y = [ye[0], -0.8 * ye[1]];
    }
    out
}

#[test]
fn bouncing_ball_ten_bounces() {
    let (_, mut t_exact) = ball_times(1.0, 0.3, 0.0);
    let mut v = (0.09 + 2.0 * G).sqrt();
    let mut total = 0;
    for (k, (t, y, stats)) in bounce(10).into_iter().enumerate() {
        println!(
            "bounce {k}: t = {t:.15}, exact {t_exact:.15}, diff {:e}, h = {:e}, rhs evals {}",
            t - t_exact,
            y[0],
            stats.rhs_evals
        );
        assert!((t - t_exact).abs() < 1e-10, "bounce {k}: {t} vs {t_exact}");
        assert!((y[1] + v).abs() < 1e-9, "bounce {k}: v {} vs {}", y[1], -v);
        total += stats.rhs_evals;
        v *= 0.8;
        t_exact += 2.0 * v / G;
    }
    println!("10 bounces: {total} rhs evals");
}

#[test]
fn deterministic_bitwise() {
    let run = || {
        let mut rec = Vec::new();
        let (out, stats) = solve(
            &mut Ball::new(&[
                (0.0, 1.0, Direction::Falling),
                (1.002, 1.0, Direction::Falling),
            ]),
            0.0,
            [1.0, 0.3],
            10.0,
            &Options::default(),
            |s: &Step<'_, 2>| {
                let mut y = [0.0; 2];
                s.eval(0.5 * (s.t0 + s.t1), &mut y);
                rec.push([s.t0, s.t1, s.y1()[0], s.y1()[1], y[0], y[1]].map(f64::to_bits));
            },
        )
        .unwrap();
        let (index, t, y, g) = expect_event(out);
        let mut harm = Vec::new();
        solve(
            &mut Harmonic,
            0.0,
            [1.0, 0.0],
            50.0,
            &tol(1e-8),
            |s: &Step<'_, 2>| harm.push([s.t1, s.y1()[0], s.y1()[1]].map(f64::to_bits)),
        )
        .unwrap();
        let b = bounce(10)
            .into_iter()
            .map(|(t, y, s)| (t.to_bits(), y.map(f64::to_bits), s))
            .collect::<Vec<_>>();
        (
            rec,
            index,
            [t, y[0], y[1], g].map(f64::to_bits),
            stats,
            harm,
            b,
        )
    };
    let first = run();
    assert!(first.0.len() > 1 && first.4.len() > 10);
    assert_eq!(first, run());
}

#[test]
fn infinite_end_time_runs_until_event() {
    let (out, _) = solve(
        &mut Ball::ground(),
        0.0,
        [1.0, 0.3],
        f64::INFINITY,
        &Options::default(),
        no_obs,
    )
    .unwrap();
    let (_, t, _, _) = expect_event(out);
    assert!((t - ball_times(1.0, 0.3, 0.0).1).abs() < 1e-12);
}

// ------------------------------------------------------------------ errors

/// Configurable misbehaviour.
struct Faulty {
    /// rhs fails (Err) for t > this.
    err_after: f64,
    /// rhs returns NaN for t > this.
    nan_after: f64,
    /// The event function fails for t > this.
    event_err_after: f64,
}

impl System<1> for Faulty {
    type Error = String;
    fn rhs(&mut self, t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), String> {
        if t > self.err_after {
            return Err(format!("rhs failed at {t}"));
        }
        dy[0] = if t > self.nan_after { f64::NAN } else { -y[0] };
        Ok(())
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&mut self, t: f64, y: &[f64; 1], g: &mut [f64]) -> Result<(), String> {
        if t > self.event_err_after {
            return Err("event failed".into());
        }
        g[0] = y[0] + 1.0;
        Ok(())
    }
}

fn faulty(err_after: f64, nan_after: f64, event_err_after: f64) -> Faulty {
    Faulty {
        err_after,
        nan_after,
        event_err_after,
    }
}

#[test]
fn rhs_error_is_propagated() {
    let inf = f64::INFINITY;
    let r = solve(
        &mut faulty(0.3, inf, inf),
        0.0,
        [1.0],
        1.0,
        &Options::default(),
        no_obs,
    );
    match r {
        Err(OdeError::System(msg)) => assert!(msg.starts_with("rhs failed")),
        other => panic!("expected System error, got {:?}", other.map(|(_, s)| s)),
    }
    let r = solve(
        &mut faulty(inf, inf, 0.3),
        0.0,
        [1.0],
        1.0,
        &Options::default(),
        no_obs,
    );
    match r {
        Err(OdeError::System(msg)) => assert_eq!(msg, "event failed"),
        other => panic!("expected System error, got {:?}", other.map(|(_, s)| s)),
    }
    // Control: no failure when the thresholds are never reached.
    assert!(
        solve(
            &mut faulty(inf, inf, inf),
            0.0,
            [1.0],
            1.0,
            &Options::default(),
            no_obs
        )
        .is_ok()
    );
}

#[test]
fn nan_rhs_is_non_finite() {
    let inf = f64::INFINITY;
    for nan_after in [-1.0, 0.5] {
        let r = solve(
            &mut faulty(inf, nan_after, inf),
            0.0,
            [1.0],
            1.0,
            &Options::default(),
            no_obs,
        );
        match r {
            Err(OdeError::NonFinite { t }) => {
                assert!(t <= nan_after.max(0.0) + 1e-12, "t = {t}");
                println!("NaN after {nan_after}: NonFinite at t = {t}");
            }
            other => panic!("expected NonFinite, got {:?}", other.map(|(_, s)| s)),
        }
    }
    let r = solve(
        &mut Exponential(-1.0),
        0.0,
        [f64::NAN],
        1.0,
        &Options::default(),
        no_obs,
    );
    assert!(matches!(r, Err(OdeError::NonFinite { t: 0.0 })));
}

struct Quadratic;

impl System<1> for Quadratic {
    type Error = ();
    fn rhs(&mut self, _t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
        dy[0] = y[0] * y[0];
        Ok(())
    }
}

#[test]
fn blow_up_stops() {
    // y' = y², y(0) = 1: y = 1/(1 − t) blows up at t = 1.
    let r = solve(&mut Quadratic, 0.0, [1.0], 2.0, &Options::default(), no_obs);
    match r {
        Err(OdeError::StepTooSmall { t, h }) => {
            println!("blow-up: StepTooSmall at t = {t}, h = {h:e}");
            assert!((t - 1.0).abs() < 1e-6 && t < 1.0);
        }
        Err(OdeError::NonFinite { t }) => {
            println!("blow-up: NonFinite at t = {t}");
            assert!((t - 1.0).abs() < 1e-6);
        }
        other => panic!("expected failure, got {:?}", other.map(|(_, s)| s)),
    }
}

#[test]
fn max_steps_is_respected() {
    let opts = Options {
        max_steps: 50,
        ..Options::default()
    };
    let mut n_obs = 0;
    let r = solve(
        &mut Harmonic,
        0.0,
        [1.0, 0.0],
        1e4,
        &opts,
        |_: &Step<'_, 2>| n_obs += 1,
    );
    match r {
        Err(OdeError::TooManySteps { t, steps }) => {
            assert_eq!(steps, 50);
            assert!(t > 0.0 && t < 1e4);
        }
        other => panic!("expected TooManySteps, got {:?}", other.map(|(_, s)| s)),
    }
    assert!(n_obs <= 50);
    // Enough steps: succeeds.
    let (err, stats) = harmonic_error(&Options {
        max_steps: 1000,
        ..Options::default()
    });
    assert!(err < 1e-8 && stats.steps < 1000);
}

// ------------------------------------------------------------------ proptest

/// `y' = A y` for a 2×2 matrix `A`.
struct Linear(Matrix2<f64>);

impl System<2> for Linear {
    type Error = ();
    fn rhs(&mut self, _t: f64, y: &[f64; 2], dy: &mut [f64; 2]) -> Result<(), ()> {
        let a = &self.0;
        dy[0] = a[(0, 0)] * y[0] + a[(0, 1)] * y[1];
        dy[1] = a[(1, 0)] * y[0] + a[(1, 1)] * y[1];
        Ok(())
    }
}

/// exp(A) by scaling and squaring of a degree-20 Taylor polynomial.
fn expm(a: &Matrix2<f64>) -> Matrix2<f64> {
    let norm = a.abs().row_sum().max();
    let s = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let b = a / 2f64.powi(s);
    let mut term = Matrix2::identity();
    let mut sum = Matrix2::identity();
    for k in 1..=20 {
        term = term * b / k as f64;
        sum += term;
    }
    for _ in 0..s {
        sum = sum * sum;
    }
    sum
}

/// Largest real part of the eigenvalues of a 2×2 matrix.
fn max_real_eig(a: &Matrix2<f64>) -> f64 {
    let half_tr = 0.5 * a.trace();
    let disc = half_tr * half_tr - a.determinant();
    half_tr + if disc > 0.0 { disc.sqrt() } else { 0.0 }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    #[test]
    fn linear_2x2_matches_matrix_exponential(
        m in prop::array::uniform4(-3.0f64..3.0),
        margin in 0.05f64..2.0,
        y0 in prop::array::uniform2(-2.0f64..2.0),
    ) {
        let mut a = Matrix2::new(m[0], m[1], m[2], m[3]);
        let shift = (max_real_eig(&a) + margin).max(0.0);
        a -= Matrix2::identity() * shift;
        prop_assert!(max_real_eig(&a) < 0.0);
        let e = expm(&a);
        // The reference agrees with nalgebra's Padé exponential.
        prop_assert!((e - a.exp()).abs().max() < 1e-12);
        let exact = e * nalgebra::Vector2::new(y0[0], y0[1]);
        let (out, _) = solve(&mut Linear(a), 0.0, y0, 1.0, &Options::default(), no_obs).unwrap();
        let (t, y) = expect_reached(out);
        prop_assert_eq!(t, 1.0);
        let err = (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs());
        prop_assert!(err < 1e-7, "A = {a}, y0 = {y0:?}: error {err:e}");
    }
}

// ------------------------------------------------------------------ breakpoints

/// `y' = c_j` on the pieces `[j·dt, (j+1)·dt)` (right-continuous, like a segment force), with
/// or without announcing the jumps as breakpoints. Records every time `rhs` is called at.
struct Staircase {
    dt: f64,
    slopes: Vec<f64>,
    announce: bool,
    calls: Vec<f64>,
}

impl Staircase {
    fn piece(&self, t: f64) -> usize {
        let mut j = ((t.max(0.0) / self.dt) as usize).min(self.slopes.len() - 1);
        if j > 0 && j as f64 * self.dt > t {
            j -= 1;
        } else if j + 1 < self.slopes.len() && (j + 1) as f64 * self.dt <= t {
            j += 1;
        }
        j
    }
    /// The exact solution from y(0) = 0.
    fn exact(&self, t: f64) -> f64 {
        let j = self.piece(t);
        self.slopes[..j].iter().sum::<f64>() * self.dt + self.slopes[j] * (t - j as f64 * self.dt)
    }
}

impl System<1> for Staircase {
    type Error = ();
    fn rhs(&mut self, t: f64, _y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
        self.calls.push(t);
        dy[0] = self.slopes[self.piece(t)];
        Ok(())
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let j = self.piece(t.next_up()) + 1;
        (self.announce && j < self.slopes.len()).then(|| (j as f64 * self.dt).next_down())
    }
}

fn staircase(announce: bool) -> (Staircase, f64, Stats) {
    let slopes: Vec<f64> = (0..32)
        .map(|j| if j % 3 == 0 { -1.5 } else { 2.0 + j as f64 })
        .collect();
    let mut s = Staircase {
        dt: 0.37 / 32.0,
        slopes,
        announce,
        calls: Vec::new(),
    };
    let (out, stats) = solve(&mut s, 0.0, [0.0], 0.37, &tol(1e-10), no_obs).unwrap();
    let (t, y) = expect_reached(out);
    let err = (y[0] - s.exact(t)).abs();
    (s, err, stats)
}

#[test]
fn announced_breakpoints_end_steps_exactly_and_save_the_rejections() {
    let (with, err_with, stats_with) = staircase(true);
    let (_, err_without, stats_without) = staircase(false);
    // a piecewise-linear solution is integrated exactly (to rounding) when no step straddles
    // a jump, and no step is rejected
    assert!(err_with < 1e-13, "error {err_with:e} with breakpoints");
    assert_eq!(stats_with.rejected, 0, "{stats_with:?}");
    assert!(stats_with.steps <= 40, "{stats_with:?}");
    // without them the controller must shrink onto every jump
    assert!(stats_without.rejected >= 31, "{stats_without:?}");
    assert!(
        stats_without.rhs_evals > 3 * stats_with.rhs_evals,
        "{stats_without:?} vs {stats_with:?}"
    );
    assert!(err_without > err_with, "{err_without:e} vs {err_with:e}");
    // every step's stages stay on one piece: consecutive calls within a step never straddle a
    // jump except from a step's end to the next start (a call at the float after the jump)
    for j in 1..32 {
        let jump = j as f64 * with.dt;
        let before = with
            .calls
            .iter()
            .filter(|&&t| t == jump.next_down())
            .count();
        let after = with.calls.iter().filter(|&&t| t == jump).count();
        assert!(
            before >= 2,
            "jump {j}: the step ending before it evaluates its end twice"
        );
        assert_eq!(
            after, 1,
            "jump {j}: the next piece's slope is taken once, at the jump"
        );
    }
}

#[test]
fn a_breakpoint_beyond_the_end_or_backwards_is_ignored() {
    let mut s = Staircase {
        dt: 1.0,
        slopes: vec![1.0, 3.0],
        announce: true,
        calls: Vec::new(),
    };
    // the only jump (t = 1) lies past t_end
    let (out, stats) = solve(&mut s, 0.0, [0.0], 0.5, &tol(1e-10), no_obs).unwrap();
    let (t, y) = expect_reached(out);
    assert_eq!(t, 0.5);
    assert!((y[0] - 0.5).abs() < 1e-14, "{y:?}");
    assert_eq!(stats.rejected, 0);
    // backwards from 2 to 0: breakpoints are for forward integration only; still correct
    let (out, _) = solve(&mut s, 2.0, [4.0], 0.0, &tol(1e-10), no_obs).unwrap();
    let (t, y) = expect_reached(out);
    assert_eq!(t, 0.0);
    assert!(y[0].abs() < 1e-8, "{y:?}");
}
