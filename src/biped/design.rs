//! Gait design as a constrained optimisation, then an event-based controller per gait.
//!
//! **Shape.** The common end-of-step posture and the gaits' shape parameters (mid-step and late
//! bumps of the virtual constraints) are chosen by Nelder–Mead with restarts (deterministic:
//! no random numbers) on a penalty objective: the physical limits of [`Limits`] and the URDF's
//! effort limits are hard constraints, enforced with a margin by quadratic penalties that
//! dominate everything else — every joint torque within its limit, `|τ_q3| ≤ b·F_N`, normal
//! force ≥ 20 % of body weight, friction ratio ≤ 0.6, swing foot ≥ 2 cm above the ground over
//! the middle 60 % of the step — all checked on the whole stride (every accepted integration
//! step and the dense-output midpoint between steps). Among feasible shapes it minimises the
//! heading and speed errors and the mechanical cost of transport. The straight gait G1 fixes
//! the common posture; the turning gaits G0 and G2 then move antisymmetric (left/right) shape
//! entries from G1's.
//!
//! **Event-based control** ([`design_control`]): `B = ∂ρ/∂a` by central differences for every
//! candidate knob (each shape field, moved alike or antisymmetrically on the stride's two
//! steps); for each pair of knobs the gain `K = B⁻¹(λ_c I − J)` places both eigenvalues of the
//! closed-loop Jacobian `J + BK` at `λ_c` (0.2: well inside 0.3, not deadbeat); the pair with
//! the smallest gain is kept, after the closed-loop spectral radius is measured on the
//! closed-loop map itself.
//!
//! `safeswitch biped design --out models/biped3d-gaits.toml` runs it; the result is
//! deterministic.

use super::event::{ControlEntry, ControlKnob, EventLaw, FIELDS};
use super::gait::{
    FixedPoint, GaitEntry, GaitFile, Limits, Mat2, Posture, PostureParams, StepShape, fixed_point,
    jacobian, spectral_radius, step_constraints,
};
use super::model::Biped;
use super::report::GaitSummary;
use super::stride::{GaitSteps, StepOptions};

/// What a gait should achieve.
#[derive(Clone, Debug)]
pub struct Target {
    pub name: String,
    pub description: String,
    /// Heading change per stride, rad (positive = counter-clockwise).
    pub heading: f64,
    pub speed: f64,
}

/// Shape parameters as a vector (one step).
pub fn shape_to_vec(s: &StepShape) -> [f64; 7] {
    [
        s.ankle_roll,
        s.stance_knee,
        s.torso_pitch,
        s.stance_hip_roll,
        s.swing_hip_roll,
        s.swing_hip_pitch,
        s.swing_knee,
    ]
}

pub fn vec_to_shape(v: &[f64; 7]) -> StepShape {
    StepShape {
        start_rate: None,
        ankle_roll: v[0],
        stance_knee: v[1],
        torso_pitch: v[2],
        stance_hip_roll: v[3],
        swing_hip_roll: v[4],
        swing_hip_pitch: v[5],
        swing_knee: v[6],
        late: [0.0; 7],
    }
}

pub fn gait_steps(posture: &Posture, shapes: &[StepShape; 2]) -> GaitSteps {
    GaitSteps::open_loop([
        step_constraints(posture, &shapes[0]),
        step_constraints(posture, &shapes[1]),
    ])
}

/// Fixed point of a shape, found from `z0` (first a few plain iterations of the map, which
/// converge when the gait is stable, then Newton).
pub fn fixed_point_of(
    biped: &Biped,
    posture: &Posture,
    shapes: &[StepShape; 2],
    z0: [f64; 2],
    opts: &StepOptions,
) -> Result<FixedPoint, String> {
    let steps = gait_steps(posture, shapes);
    let mut z = z0;
    for _ in 0..4 {
        match super::gait::rho(biped, &steps, z, opts) {
            Ok(n) => z = n,
            Err(_) => break,
        }
    }
    fixed_point(biped, &steps, z, 1e-11, opts)
        .or_else(|_| fixed_point(biped, &steps, z0, 1e-11, opts))
}

/// Fixed point of a shape after matching each step's start rate to its post-impact velocity
/// on the orbit (two rounds: the orbit moves a little when the rates change). Returns the
/// matched shapes.
pub fn evaluate(
    biped: &Biped,
    posture: &Posture,
    shapes: &[StepShape; 2],
    z0: [f64; 2],
    opts: &StepOptions,
) -> Result<([StepShape; 2], FixedPoint), String> {
    let mut shapes = *shapes;
    let mut fp = fixed_point_of(biped, posture, &shapes, z0, opts)?;
    let span = posture.theta_minus() - posture.theta_plus();
    for _ in 0..2 {
        for (k, shape) in shapes.iter_mut().enumerate() {
            let c = step_constraints(posture, shape);
            let v0 = fp.stride.steps[k].correction.v0;
            let rate: [f64; 7] = std::array::from_fn(|j| {
                (c.alpha[j][1] - c.alpha[j][0]) * super::constraints::DEGREE as f64 / span + v0[j]
            });
            shape.start_rate = Some(rate);
        }
        fp = fixed_point_of(biped, posture, &shapes, fp.z, opts)?;
    }
    Ok((shapes, fp))
}

/// Nelder–Mead minimisation (standard coefficients), deterministic; `f` may return ∞ for
/// infeasible points.
pub fn nelder_mead(
    mut f: impl FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: &[f64],
    max_evals: usize,
) -> (Vec<f64>, f64, usize) {
    let n = x0.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    let mut evals = 0usize;
    let mut eval = |x: &[f64], evals: &mut usize| {
        *evals += 1;
        let v = f(x);
        if v.is_nan() { f64::INFINITY } else { v }
    };
    simplex.push((x0.to_vec(), eval(x0, &mut evals)));
    for i in 0..n {
        let mut x = x0.to_vec();
        x[i] += step[i];
        let v = eval(&x, &mut evals);
        simplex.push((x, v));
    }
    while evals < max_evals {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[n].1);
        if (worst - best).abs() <= 1e-10 * (1.0 + best.abs()) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|p| p.0[j]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|j| centroid[j] + t * (simplex[n].0[j] - centroid[j]))
                .collect()
        };
        let xr = along(-1.0);
        let fr = eval(&xr, &mut evals);
        if fr < simplex[0].1 {
            let xe = along(-2.0);
            let fe = eval(&xe, &mut evals);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let (xc, fc) = if fr < simplex[n].1 {
                let x = along(-0.5);
                let v = eval(&x, &mut evals);
                (x, v)
            } else {
                let x = along(0.5);
                let v = eval(&x, &mut evals);
                (x, v)
            };
            if fc < simplex[n].1.min(fr) {
                simplex[n] = (xc, fc);
            } else {
                let x0 = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    for (pj, x0j) in p.0.iter_mut().zip(&x0) {
                        *pj = x0j + 0.5 * (*pj - x0j);
                    }
                    p.1 = eval(&p.0, &mut evals);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, v) = simplex.swap_remove(0);
    (x, v, evals)
}

/// One design variable: a posture parameter, or a shape entry moved alike on both steps of the
/// stride (`Both`) or in opposite senses (`Anti`, for turning).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Var {
    /// 0 θ⁻, 1 stance knee, 2 swing knee, 3 torso pitch, 4/5 landing velocity (forward, up).
    Posture(usize),
    /// Mid-step bump of shape field `i` ([`FIELDS`]).
    Bump(usize, Sense),
    /// Late bump of joint q_{3+j}.
    Late(usize, Sense),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sense {
    Both,
    Anti,
}

/// Apply the variables' values `x` (offsets) to a base posture and shape.
pub fn apply(
    posture: &PostureParams,
    base: &[StepShape; 2],
    vars: &[Var],
    x: &[f64],
) -> (PostureParams, [StepShape; 2]) {
    let mut p = *posture;
    let mut v = [shape_to_vec(&base[0]), shape_to_vec(&base[1])];
    let mut late = [base[0].late, base[1].late];
    let signs = |s: Sense| match s {
        Sense::Both => [1.0, 1.0],
        Sense::Anti => [1.0, -1.0],
    };
    for (var, &xi) in vars.iter().zip(x) {
        match *var {
            Var::Posture(i) => match i {
                0 => p.theta_minus += xi,
                1 => p.knee_stance += xi,
                2 => p.knee_swing += xi,
                3 => p.torso_pitch += xi,
                4 => p.landing_velocity[0] += xi,
                _ => p.landing_velocity[1] += xi,
            },
            Var::Bump(i, s) => {
                let g = signs(s);
                v[0][i] += g[0] * xi;
                v[1][i] += g[1] * xi;
            }
            Var::Late(j, s) => {
                let g = signs(s);
                late[0][j] += g[0] * xi;
                late[1][j] += g[1] * xi;
            }
        }
    }
    let mut shapes = [vec_to_shape(&v[0]), vec_to_shape(&v[1])];
    shapes[0].late = late[0];
    shapes[1].late = late[1];
    // the start rates are re-matched by `evaluate`
    (p, shapes)
}

/// The physical limits the design aims at, with a margin so that the controlled gait keeps
/// them a little off its orbit and after the final, tighter re-evaluation.
const MARGIN: f64 = 0.9;

/// The penalty objective (smaller is better): the limits as hinge-squared penalties (weight
/// 10⁴ per unit of relative violation), then heading, speed and cost of transport.
pub fn objective(target: &Target, s: &GaitSummary, limits: &Limits) -> f64 {
    let hinge = |x: f64| if x > 0.0 { x * x } else { 0.0 };
    let mut pen = 0.0;
    for (t, l) in s.peak_torques.iter().zip(&s.torque_limits) {
        pen += hinge(t / (MARGIN * l) - 1.0);
    }
    pen += hinge(s.worst_roll_ratio / MARGIN - 1.0);
    pen += hinge(1.0 - s.min_normal_force_share / (limits.min_normal_force_share / MARGIN));
    pen += hinge(s.max_friction_ratio / (MARGIN * limits.max_friction_ratio) - 1.0);
    pen += hinge(1.0 - s.min_mid_clearance / (limits.min_mid_clearance / MARGIN));
    // an open loop that is far from stable makes the event controller work hard
    pen += hinge(s.open_loop_spectral_radius - 0.95);
    let heading = (s.heading_change_deg - target.heading.to_degrees()) / 1.0;
    let speed = (s.speed - target.speed) / 0.02;
    1e4 * pen + 10.0 * (heading * heading + speed * speed) + s.cost_of_transport
}

/// The design's view of one shape: fixed point with matched start rates, and its summary.
pub fn assess(
    biped: &Biped,
    posture: &Posture,
    shapes: &[StepShape; 2],
    z0: [f64; 2],
    limits: &Limits,
    opts: &StepOptions,
) -> Result<([StepShape; 2], FixedPoint, GaitSummary), String> {
    let (shapes, fp) = evaluate(biped, posture, shapes, z0, opts)?;
    let summary = GaitSummary::from_fixed_point("", "", &fp, biped, limits);
    Ok((shapes, fp, summary))
}

/// Nelder–Mead from `x0`, restarted from the best point with half the step while the budget
/// lasts and the restart still improves.
pub fn nelder_mead_restarts(
    mut f: impl FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: &[f64],
    max_evals: usize,
) -> (Vec<f64>, f64, usize) {
    let (mut x, mut v, mut used) = nelder_mead(&mut f, x0, step, max_evals);
    let mut scale = 0.5;
    while used + 2 * (x0.len() + 1) < max_evals {
        let st: Vec<f64> = step.iter().map(|s| s * scale).collect();
        let (x2, v2, n) = nelder_mead(&mut f, &x, &st, max_evals - used);
        used += n;
        let gain = v - v2;
        if v2 < v {
            x = x2;
            v = v2;
        }
        if gain <= 1e-6 * (1.0 + v.abs()) {
            scale *= 0.5;
            if scale < 1e-3 {
                break;
            }
        }
    }
    (x, v, used)
}

/// The search space of one gait design.
pub struct Search<'a> {
    pub posture: &'a PostureParams,
    pub base: &'a [StepShape; 2],
    pub vars: &'a [Var],
    pub step: f64,
    pub z0: [f64; 2],
    pub max_evals: usize,
}

/// A designed gait: its entry (shape, fixed point, no controller yet), its posture, fixed
/// point and summary.
pub struct Designed {
    pub entry: GaitEntry,
    pub posture: PostureParams,
    pub fixed_point: FixedPoint,
    pub summary: GaitSummary,
    pub objective: f64,
}

/// Where a gait design stands: objective evaluations so far (of `max_evals`), the best
/// objective value so far (∞ while no evaluation was feasible), and the time it has taken.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub evals: usize,
    pub max_evals: usize,
    pub best: f64,
    pub elapsed: std::time::Duration,
}

/// The continuation step of the turn angle (degrees per stride).
pub const TURN_STEP_DEG: f64 = 5.0;

/// One row of the turn-angle table: the best design found for a target heading change.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurnRow {
    pub target_deg: f64,
    pub heading_deg: f64,
    pub speed: f64,
    /// Largest peak |τ| over the actuated joints (N·m).
    pub peak_torque: f64,
    /// Worst |τ_q3| / (b·F_N).
    pub roll_ratio: f64,
    pub min_mid_clearance: f64,
    pub friction_ratio: f64,
    /// Every limit kept and the heading within ±2° of the target.
    pub feasible: bool,
    /// What the design breaks (empty when feasible).
    pub binding: Vec<String>,
}

/// How often [`design_gait`] reports.
pub const PROGRESS_INTERVAL: std::time::Duration = std::time::Duration::from_secs(5);

/// Optimise one gait (shape and, if the search has posture variables, posture). `search_opts`
/// integrate during the search, `opts` the final evaluation.
#[allow(clippy::too_many_arguments)]
pub fn design_gait(
    biped: &Biped,
    target: &Target,
    search: &Search<'_>,
    limits: &Limits,
    search_opts: &StepOptions,
    opts: &StepOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Designed, String> {
    let mut z_guess = search.z0;
    let start = std::time::Instant::now();
    let mut last: Option<std::time::Instant> = None;
    let (mut evals, mut best) = (0usize, f64::INFINITY);
    let n = search.vars.len();
    let (x, _, _) = nelder_mead_restarts(
        |x| {
            let (pp, shapes) = apply(search.posture, search.base, search.vars, x);
            let v = match super::gait::design_posture(biped, &pp) {
                Err(_) => f64::INFINITY,
                Ok(posture) => {
                    match assess(biped, &posture, &shapes, z_guess, limits, search_opts) {
                        Ok((_, fp, s)) => {
                            let v = objective(target, &s, limits);
                            if v.is_finite() && v < best {
                                z_guess = fp.z;
                            }
                            v
                        }
                        Err(_) => f64::INFINITY,
                    }
                }
            };
            evals += 1;
            if v < best {
                best = v;
            }
            if last.is_none_or(|t| t.elapsed() >= PROGRESS_INTERVAL) {
                last = Some(std::time::Instant::now());
                progress(&Progress {
                    evals,
                    max_evals: search.max_evals,
                    best,
                    elapsed: start.elapsed(),
                });
            }
            v
        },
        &vec![0.0; n],
        &vec![search.step; n],
        search.max_evals,
    );
    let (pp, shapes) = apply(search.posture, search.base, search.vars, &x);
    let posture = super::gait::design_posture(biped, &pp)?;
    let (shapes, fp, summary) = assess(biped, &posture, &shapes, z_guess, limits, opts)?;
    let objective = objective(target, &summary, limits);
    Ok(Designed {
        entry: GaitEntry {
            name: target.name.clone(),
            description: target.description.clone(),
            steps: shapes,
            fixed_point: fp.z,
            control: None,
        },
        posture: pp,
        fixed_point: fp,
        summary,
        objective,
    })
}

/// How far from z* (rad/s) the candidate event controllers are compared on the true
/// closed-loop map (about the size of the certified basins).
pub const CONTROL_TEST_RADIUS: f64 = 0.1;

/// The event controller's saturation (rad of bump amplitude per knob).
pub const CONTROL_LIMIT: f64 = 0.15;

/// The closed-loop eigenvalue the event controller places (both eigenvalues).
pub const PLACED_EIGENVALUE: f64 = 0.2;

/// Design the event controller of a gait at its fixed point `z*` (see the module docs).
/// Returns the controller and the measured closed-loop Jacobian.
pub fn design_control(
    biped: &Biped,
    open: &GaitSteps,
    z_star: [f64; 2],
    opts: &StepOptions,
) -> Result<(ControlEntry, Mat2), String> {
    let j = jacobian(biped, open, z_star, 1e-6, opts).map_err(|e| e.to_string())?;
    let eps = 1e-4;
    let mut candidates: Vec<(ControlKnob, [f64; 2])> = vec![];
    for field in FIELDS {
        for steps in [[1.0, 1.0], [1.0, -1.0]] {
            let knob = ControlKnob {
                field: field.to_string(),
                steps,
            };
            let law = EventLaw::from_entry(
                &ControlEntry {
                    knobs: vec![knob.clone()],
                    gain: vec![[0.0, 0.0]],
                    limit: None,
                    placed: vec![],
                },
                z_star,
            )?;
            let at = |a: f64| {
                let g = GaitSteps::open_loop(law.apply(&open.steps, &[a]));
                super::gait::rho(biped, &g, z_star, opts)
            };
            if let (Ok(p), Ok(m)) = (at(eps), at(-eps)) {
                let col = [(p[0] - m[0]) / (2.0 * eps), (p[1] - m[1]) / (2.0 * eps)];
                candidates.push((knob, col));
            }
        }
    }
    let target = [
        [PLACED_EIGENVALUE - j[0][0], -j[0][1]],
        [-j[1][0], PLACED_EIGENVALUE - j[1][1]],
    ];
    let mut pairs: Vec<(f64, usize, usize, [[f64; 2]; 2])> = vec![];
    for a in 0..candidates.len() {
        for b in a + 1..candidates.len() {
            let (ca, cb) = (candidates[a].1, candidates[b].1);
            // B = [ca cb] (2×2), K = B⁻¹ target
            let det = ca[0] * cb[1] - cb[0] * ca[1];
            if det.abs() < 1e-9 {
                continue;
            }
            let inv = [[cb[1] / det, -cb[0] / det], [-ca[1] / det, ca[0] / det]];
            let k = [
                [
                    inv[0][0] * target[0][0] + inv[0][1] * target[1][0],
                    inv[0][0] * target[0][1] + inv[0][1] * target[1][1],
                ],
                [
                    inv[1][0] * target[0][0] + inv[1][1] * target[1][0],
                    inv[1][0] * target[0][1] + inv[1][1] * target[1][1],
                ],
            ];
            let norm = k.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
            pairs.push((norm, a, b, k));
        }
    }
    // The linearisation alone picks knobs whose effect is strongly nonlinear; rank the pairs
    // by the worst contraction of the closed-loop map itself over a ring of starts
    // `CONTROL_TEST_RADIUS` from z*, and keep the best whose measured spectral radius is placed.
    let ring: Vec<[f64; 2]> = (0..8)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 8.0;
            [
                z_star[0] + CONTROL_TEST_RADIUS * a.cos(),
                z_star[1] + CONTROL_TEST_RADIUS * a.sin(),
            ]
        })
        .collect();
    let mut ranked: Vec<(f64, ControlEntry)> = vec![];
    for (_, a, b, k) in pairs {
        let entry = ControlEntry {
            knobs: vec![candidates[a].0.clone(), candidates[b].0.clone()],
            gain: vec![k[0], k[1]],
            limit: Some(CONTROL_LIMIT),
            placed: vec![PLACED_EIGENVALUE, PLACED_EIGENVALUE],
        };
        let closed = GaitSteps {
            steps: open.steps.clone(),
            control: Some(EventLaw::from_entry(&entry, z_star)?),
        };
        let mut worst = 0.0f64;
        for z in &ring {
            match super::gait::rho(biped, &closed, *z, opts) {
                Ok(n) => {
                    worst =
                        worst.max((n[0] - z_star[0]).hypot(n[1] - z_star[1]) / CONTROL_TEST_RADIUS)
                }
                Err(_) => worst = f64::INFINITY,
            }
        }
        if worst.is_finite() {
            if std::env::var_os("SAFESWITCH_DEBUG_CONTROL").is_some() {
                let norm = k.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
                eprintln!(
                    "{:>16} {:?} + {:>16} {:?}: ring contraction {worst:.4}, |K| {norm:.3}",
                    entry.knobs[0].field,
                    entry.knobs[0].steps,
                    entry.knobs[1].field,
                    entry.knobs[1].steps
                );
            }
            ranked.push((worst, entry));
        }
    }
    ranked.sort_by(|x, y| x.0.total_cmp(&y.0));
    for (_, entry) in ranked.into_iter().take(6) {
        let closed = GaitSteps {
            steps: open.steps.clone(),
            control: Some(EventLaw::from_entry(&entry, z_star)?),
        };
        if let Ok(jc) = jacobian(biped, &closed, z_star, 1e-6, opts)
            && spectral_radius(&jc) < spectral_radius(&j)
            && spectral_radius(&jc) <= PLACED_EIGENVALUE + 0.05
        {
            return Ok((entry, jc));
        }
    }
    Err("no pair of knobs places the closed-loop eigenvalues (B singular?)".into())
}

/// The default design: the straight gait G1 with the common posture first, then the two
/// turning gaits from it, then an event controller for each.
#[allow(clippy::too_many_arguments)]
pub fn design_library(
    biped: &Biped,
    posture_params: &PostureParams,
    base: &[StepShape; 2],
    turn_deg: f64,
    max_evals: usize,
    keep_g1: bool,
    opts: &StepOptions,
    mut log: impl FnMut(&str),
) -> Result<GaitFile, String> {
    let limits = Limits::default();
    let search_opts = StepOptions {
        ode: crate::ode::Options {
            rtol: 1e-8,
            atol: 1e-9,
            h_max: 0.01,
            ..crate::ode::Options::default()
        },
        ..opts.clone()
    };
    let report = |name: &str, p: &Progress, log: &mut dyn FnMut(&str)| {
        log(&format!(
            "{name}: {} evaluations so far (budget {}), best objective {:.6e}, {:.0} s",
            p.evals,
            p.max_evals,
            p.best,
            p.elapsed.as_secs_f64()
        ));
    };
    let describe = |d: &Designed| {
        let s = &d.summary;
        let v: Vec<String> = s
            .violations(&limits)
            .iter()
            .map(|v| v.to_string())
            .collect();
        format!(
            "{}: z* = ({:.4}, {:.4}), open-loop radius {:.3}, heading {:+.2}°/stride, speed {:.3} m/s, peak τ {:?}, roll ratio {:.2}, clearance {:.3} m, CoT {:.3}; {}",
            d.entry.name,
            d.fixed_point.z[0],
            d.fixed_point.z[1],
            s.open_loop_spectral_radius,
            s.heading_change_deg,
            s.speed,
            s.peak_torques.map(|t| t.round()),
            s.worst_roll_ratio,
            s.min_mid_clearance,
            s.cost_of_transport,
            if v.is_empty() {
                "every limit kept".to_string()
            } else {
                format!("breaks {}", v.join("; "))
            }
        )
    };
    let straight = Target {
        name: "G1".into(),
        description: "walks straight".into(),
        heading: 0.0,
        speed: 0.65,
    };
    let mut sym: Vec<Var> = (0..6).map(Var::Posture).collect();
    sym.extend((0..7).map(|i| Var::Bump(i, Sense::Both)));
    sym.extend((0..7).map(|j| Var::Late(j, Sense::Both)));
    let search = Search {
        posture: posture_params,
        base,
        vars: &sym,
        step: 0.05,
        z0: [-0.3, 1.26],
        max_evals,
    };
    let g1 = match keep_g1 {
        false => design_gait(
            biped,
            &straight,
            &search,
            &limits,
            &search_opts,
            opts,
            &mut |p| report("G1", p, &mut log),
        )?,
        true => {
            // `base` is G1 as designed before, `posture_params` its posture
            let posture = super::gait::design_posture(biped, posture_params)?;
            let (steps, fp, summary) = assess(biped, &posture, base, search.z0, &limits, opts)?;
            Designed {
                objective: objective(&straight, &summary, &limits),
                entry: GaitEntry {
                    name: "G1".into(),
                    description: "walks straight".into(),
                    steps,
                    fixed_point: fp.z,
                    control: None,
                },
                posture: *posture_params,
                fixed_point: fp,
                summary,
            }
        }
    };
    log(&describe(&g1));
    let posture = g1.posture;
    // The turning gaits by continuation in the turn angle: G2 (counter-clockwise) from G1's
    // shape at `TURN_STEP_DEG`, then each larger target from the last; the largest target whose
    // design keeps every limit with its heading within ±2° is kept. G0 is G2's mirror image:
    // swapping the stride's two steps mirrors the periodic orbit (the left step of one is the
    // right step of the other), so G0 turns by exactly −G2's heading with the same torques,
    // forces and clearance; only its fixed point (a different phase of the mirrored orbit) is
    // found anew.
    let mut anti: Vec<Var> = (0..7).map(|i| Var::Bump(i, Sense::Anti)).collect();
    anti.extend((0..7).map(|j| Var::Late(j, Sense::Anti)));
    // the lateral shape may also change alike on both steps
    anti.extend([0, 3, 4].map(|i| Var::Bump(i, Sense::Both)));
    let mut table: Vec<TurnRow> = vec![];
    let mut base = g1.entry.steps;
    let mut z0 = g1.fixed_point.z;
    let mut chosen: Option<Designed> = None;
    // if no stage meets its target, the largest turn that keeps every limit (else the first)
    let mut fallback: Option<Designed> = None;
    let mut angle = 0.0f64;
    while angle < turn_deg - 1e-9 {
        angle = (angle + TURN_STEP_DEG).min(turn_deg);
        let target = Target {
            name: "G2".into(),
            description: "turns counter-clockwise".into(),
            heading: angle.to_radians(),
            speed: 0.65,
        };
        let search = Search {
            posture: &posture,
            base: &base,
            vars: &anti,
            step: 0.03,
            z0,
            max_evals,
        };
        let label = format!("G2 at {angle}°");
        let d = match design_gait(
            biped,
            &target,
            &search,
            &limits,
            &search_opts,
            opts,
            &mut |p| report(&label, p, &mut log),
        ) {
            Ok(d) => d,
            Err(e) => {
                // the final (tight-tolerance) evaluation failed: record it and go on from the
                // last design
                log(&format!("{label}: no gait ({e})"));
                table.push(TurnRow {
                    target_deg: angle,
                    heading_deg: f64::NAN,
                    speed: f64::NAN,
                    peak_torque: f64::NAN,
                    roll_ratio: f64::NAN,
                    min_mid_clearance: f64::NAN,
                    friction_ratio: f64::NAN,
                    feasible: false,
                    binding: vec![format!("no periodic gait found: {e}")],
                });
                continue;
            }
        };
        log(&describe(&d));
        let broken: Vec<String> = d
            .summary
            .violations(&limits)
            .into_iter()
            .filter(|v| v.what != "closed-loop spectral radius")
            .map(|v| v.to_string())
            .collect();
        let on_target = (d.summary.heading_change_deg - angle).abs() <= 2.0;
        table.push(TurnRow {
            target_deg: angle,
            heading_deg: d.summary.heading_change_deg,
            speed: d.summary.speed,
            peak_torque: d
                .summary
                .peak_torques
                .iter()
                .fold(0.0, |a: f64, b| a.max(*b)),
            roll_ratio: d.summary.worst_roll_ratio,
            min_mid_clearance: d.summary.min_mid_clearance,
            friction_ratio: d.summary.max_friction_ratio,
            feasible: broken.is_empty() && on_target,
            binding: if broken.is_empty() && !on_target {
                vec![format!(
                    "heading {:+.2}° is more than 2° from the target",
                    d.summary.heading_change_deg
                )]
            } else {
                broken
            },
        });
        base = d.entry.steps;
        z0 = d.fixed_point.z;
        let row = table.last().expect("a row was pushed");
        if row.feasible {
            chosen = Some(d);
        } else if fallback.is_none() || row.binding.iter().all(|b| b.starts_with("heading")) {
            fallback = Some(d);
        }
    }
    let g2 = match (chosen, fallback) {
        (Some(d), _) => d,
        (None, Some(d)) => {
            log(&format!(
                "warning: no turn met its target within ±2° with every limit kept; keeping the design with heading {:+.2}°/stride",
                d.summary.heading_change_deg
            ));
            d
        }
        (None, None) => return Err("no turning gait found at any target".into()),
    };
    let mirrored = [g2.entry.steps[1], g2.entry.steps[0]];
    let g2_posture = super::gait::design_posture(biped, &posture)?;
    let (steps0, fp0, summary0) = assess(
        biped,
        &g2_posture,
        &mirrored,
        g2.fixed_point.z,
        &limits,
        opts,
    )?;
    let g0 = Designed {
        entry: GaitEntry {
            name: "G0".into(),
            description: "turns clockwise".into(),
            steps: steps0,
            fixed_point: fp0.z,
            control: None,
        },
        posture,
        fixed_point: fp0,
        objective: f64::NAN,
        summary: summary0,
    };
    log(&describe(&g0));
    let g2 = Designed {
        entry: GaitEntry {
            name: "G2".into(),
            description: "turns counter-clockwise".into(),
            ..g2.entry
        },
        ..g2
    };
    let mut gaits = vec![g0, g2];
    gaits.insert(1, g1);
    let design_posture = super::gait::design_posture(biped, &posture)?;
    let mut entries = vec![];
    for d in gaits {
        let open = gait_steps(&design_posture, &d.entry.steps);
        let (control, jc) = design_control(biped, &open, d.fixed_point.z, opts)?;
        log(&format!(
            "{}: event control on {} ({:?}) and {} ({:?}), closed-loop spectral radius {:.3} (open loop {:.3})",
            d.entry.name,
            control.knobs[0].field,
            control.knobs[0].steps,
            control.knobs[1].field,
            control.knobs[1].steps,
            spectral_radius(&jc),
            d.summary.open_loop_spectral_radius
        ));
        entries.push(GaitEntry {
            control: Some(control),
            ..d.entry
        });
    }
    Ok(GaitFile {
        generated_by: format!(
            "safeswitch biped design (Nelder–Mead with restarts, {max_evals} evaluations per gait, turn continuation to ±{turn_deg}°/stride, safeswitch {})",
            env!("CARGO_PKG_VERSION")
        ),
        limits,
        posture,
        gaits: entries,
        turn_table: table,
    })
}

/// Re-design every gait's event controller in a gait file (shapes, posture and fixed points
/// kept; each fixed point refined by Newton first).
pub fn redesign_controls(
    biped: &Biped,
    file: &GaitFile,
    opts: &StepOptions,
    mut log: impl FnMut(&str),
) -> Result<GaitFile, String> {
    let posture = super::gait::design_posture(biped, &file.posture)?;
    let mut out = file.clone();
    for entry in &mut out.gaits {
        let open = gait_steps(&posture, &entry.steps);
        let fp = fixed_point(biped, &open, entry.fixed_point, 1e-11, opts)?;
        let (control, jc) = design_control(biped, &open, fp.z, opts)?;
        log(&format!(
            "{}: event control on {} ({:?}) and {} ({:?}), closed-loop spectral radius {:.3} (open loop {:.3})",
            entry.name,
            control.knobs[0].field,
            control.knobs[0].steps,
            control.knobs[1].field,
            control.knobs[1].steps,
            spectral_radius(&jc),
            fp.spectral_radius
        ));
        entry.fixed_point = fp.z;
        entry.control = Some(control);
    }
    Ok(out)
}
