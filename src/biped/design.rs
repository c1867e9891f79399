//! Gait design: a few shape parameters of the virtual constraints are chosen by Nelder–Mead
//! so that the gait's fixed point is exponentially stable (spectral radius of the Jacobian of
//! ρ in the objective), walks near the target speed, turns by the target heading per stride,
//! and respects the ground contact (normal force, friction) with the swing foot clear.
//!
//! `safeswitch biped design --out models/biped3d-gaits.toml` runs it; the result is
//! deterministic.

use super::gait::{
    FixedPoint, GaitEntry, GaitFile, Posture, PostureParams, StepShape, fixed_point,
    step_constraints,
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
    /// Spectral radius the objective pushes below.
    pub max_spectral_radius: f64,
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
    }
}

pub fn gait_steps(posture: &Posture, shapes: &[StepShape; 2]) -> GaitSteps {
    GaitSteps {
        steps: [
            step_constraints(posture, &shapes[0]),
            step_constraints(posture, &shapes[1]),
        ],
    }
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

/// The penalty objective (smaller is better).
pub fn objective(target: &Target, fp: &FixedPoint) -> f64 {
    let s = GaitSummary::from_fixed_point("", "", fp);
    let hinge = |x: f64| if x > 0.0 { x * x } else { 0.0 };
    10.0 * hinge(fp.spectral_radius - target.max_spectral_radius)
        + 50.0 * (s.heading_change_deg.to_radians() - target.heading).powi(2)
        + 20.0 * (s.speed - target.speed).powi(2)
        + 10.0 * hinge(s.max_friction_ratio - 0.45)
        + 1e-3 * hinge(40.0 - s.min_normal_force)
        + 1e4 * hinge(0.02 - s.min_mid_clearance)
        + 1e-4 * hinge(s.peak_torques.iter().fold(0.0f64, |a, b| a.max(*b)) - 150.0)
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

/// Which shape entries a design varies: (step, entry) pairs; a shared entry moves both
/// steps' values together (`Both`), an antisymmetric one moves them in opposite senses.
#[derive(Clone, Copy, Debug)]
pub enum Knob {
    Both(usize),
    Anti(usize),
}

pub fn apply(base: &[StepShape; 2], knobs: &[Knob], x: &[f64]) -> [StepShape; 2] {
    let mut v = [shape_to_vec(&base[0]), shape_to_vec(&base[1])];
    for (k, &xi) in knobs.iter().zip(x) {
        match *k {
            Knob::Both(i) => {
                v[0][i] += xi;
                v[1][i] += xi;
            }
            Knob::Anti(i) => {
                v[0][i] += xi;
                v[1][i] -= xi;
            }
        }
    }
    // the start rates are re-matched by `evaluate`
    [vec_to_shape(&v[0]), vec_to_shape(&v[1])]
}

/// Optimise one gait from a base shape.
/// The search space of one gait design: a base shape, the knobs that move it, and a starting
/// guess of the fixed point.
pub struct Search<'a> {
    pub base: &'a [StepShape; 2],
    pub knobs: &'a [Knob],
    pub z0: [f64; 2],
    pub max_evals: usize,
}

pub fn design_gait(
    biped: &Biped,
    posture: &Posture,
    target: &Target,
    search: &Search<'_>,
    opts: &StepOptions,
) -> Result<(GaitEntry, FixedPoint), String> {
    design_gait_with_progress(biped, posture, target, search, opts, &mut |_: &Progress| {})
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

/// [`design_gait`], calling `progress` after the first evaluation and then whenever
/// `PROGRESS_INTERVAL` has passed since the last call.
pub fn design_gait_with_progress(
    biped: &Biped,
    posture: &Posture,
    target: &Target,
    search: &Search<'_>,
    opts: &StepOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<(GaitEntry, FixedPoint), String> {
    let Search {
        base,
        knobs,
        z0,
        max_evals,
    } = *search;
    let mut z_guess = z0;
    let start = std::time::Instant::now();
    let mut last: Option<std::time::Instant> = None;
    let (mut evals, mut best) = (0usize, f64::INFINITY);
    let (x, _, _) = nelder_mead(
        |x| {
            let shapes = apply(base, knobs, x);
            let v = match evaluate(biped, posture, &shapes, z_guess, opts) {
                Ok((_, fp)) => {
                    let v = objective(target, &fp);
                    if v.is_finite() {
                        z_guess = fp.z;
                    }
                    v
                }
                Err(_) => f64::INFINITY,
            };
            evals += 1;
            if v < best {
                best = v;
            }
            if last.is_none_or(|t| t.elapsed() >= PROGRESS_INTERVAL) {
                last = Some(std::time::Instant::now());
                progress(&Progress {
                    evals,
                    max_evals,
                    best,
                    elapsed: start.elapsed(),
                });
            }
            v
        },
        &vec![0.0; knobs.len()],
        &vec![0.05; knobs.len()],
        max_evals,
    );
    let (shapes, fp) = evaluate(biped, posture, &apply(base, knobs, &x), z_guess, opts)?;
    Ok((
        GaitEntry {
            name: target.name.clone(),
            description: target.description.clone(),
            steps: shapes,
            fixed_point: fp.z,
        },
        fp,
    ))
}

/// How often [`design_gait_with_progress`] reports.
pub const PROGRESS_INTERVAL: std::time::Duration = std::time::Duration::from_secs(3);

/// The default design: the straight gait first, then the two turning gaits from it with an
/// antisymmetric change between the left and right steps.
pub fn design_library(
    biped: &Biped,
    posture_params: &PostureParams,
    max_evals: usize,
    opts: &StepOptions,
    mut log: impl FnMut(&str),
) -> Result<GaitFile, String> {
    let posture = super::gait::design_posture(biped, posture_params)?;
    let base = [StepShape {
        swing_knee: 0.6,
        ..StepShape::default()
    }; 2];
    let straight = Target {
        name: "G1".into(),
        description: "walks straight".into(),
        heading: 0.0,
        speed: 0.65,
        max_spectral_radius: 0.6,
    };
    let sym = [Knob::Both(1), Knob::Both(2), Knob::Both(5), Knob::Both(6)];
    let search = Search {
        base: &base,
        knobs: &sym,
        z0: [0.0, 1.2],
        max_evals,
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
    let (g1, fp1) =
        design_gait_with_progress(biped, &posture, &straight, &search, opts, &mut |p| {
            report("G1", p, &mut log)
        })?;
    log(&format!(
        "G1: z* = {:?}, spectral radius {:.3}",
        fp1.z, fp1.spectral_radius
    ));
    let mut gaits = vec![];
    let turn = |name: &str, description: &str, heading: f64| Target {
        name: name.into(),
        description: description.into(),
        heading,
        speed: 0.65,
        max_spectral_radius: 0.6,
    };
    let anti = [Knob::Anti(4), Knob::Anti(0), Knob::Anti(5)];
    for target in [
        turn("G0", "turns clockwise", -0.175),
        turn("G2", "turns counter-clockwise", 0.175),
    ] {
        let search = Search {
            base: &g1.steps,
            knobs: &anti,
            z0: fp1.z,
            max_evals,
        };
        let (g, fp) =
            design_gait_with_progress(biped, &posture, &target, &search, opts, &mut |p| {
                report(&target.name, p, &mut log)
            })?;
        log(&format!(
            "{}: z* = {:?}, spectral radius {:.3}, heading {:.2}°/stride",
            g.name,
            fp.z,
            fp.spectral_radius,
            fp.stride.heading_change.to_degrees()
        ));
        gaits.push(g);
    }
    gaits.insert(1, g1);
    Ok(GaitFile {
        generated_by: format!(
            "safeswitch biped design (Nelder–Mead, {max_evals} evaluations per gait, safeswitch {})",
            env!("CARGO_PKG_VERSION")
        ),
        posture: *posture_params,
        gaits,
    })
}
