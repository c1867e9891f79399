//! One step and one stride (two steps) of the closed loop, and the restricted Poincaré map.
//!
//! A step starts at a pre-impact state on `S ∩ Z`: impact (rigid, extended coordinates),
//! relabel + mirror, post-impact correction, swing phase until the swing foot touches down
//! after mid-step. A stride is two steps (one on each leg); with `z = (q̇1, q̇2)`
//! at the pre-impact instant, `z_{k+1} = ρ_p(z_k, F_e)`. The configuration on `S ∩ Z` is the
//! common end-of-step posture, and nothing depends on the yaw `q1` (yaw equivariance), so
//! the map is two-dimensional.
//!
//! A stride that does not end in a proper touchdown is a typed [`Fell`], never a state.

use super::constraints::{Correction, NA, StepConstraints};
use super::dynamics::{
    Buffers, ClosedLoop, EV_FOOT, EV_KNEE, EV_NORMAL, EV_PHASE, EV_STALL, ExternalForce, Frame,
    FullOrder, IMPACT_ARMED, Point, StepContext, THETA_DOT_MIN, ZeroDynamics, surface_state,
};
use super::event::EventLaw;
use super::model::{Biped, mirror};
use crate::ode::{self, Outcome};
use nalgebra::Vector3;

/// Why a step did not end in a touchdown.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Fell {
    #[error("the phase stalled (θ̇ dropped to zero at s = {s:.3})")]
    PhaseStall { s: f64 },
    #[error("the swing foot touched the ground before mid-step (s = {s:.3})")]
    Scuff { s: f64 },
    #[error("a knee went below the ground (s = {s:.3})")]
    KneeBelowGround { s: f64 },
    #[error("the normal force at the stance foot became negative (s = {s:.3})")]
    NegativeNormalForce { s: f64 },
    #[error("the swing foot missed the ground (phase s = {s:.3} without touchdown)")]
    Overshoot { s: f64 },
    #[error("no touchdown within {t:.2} s")]
    Timeout { t: f64 },
    #[error(
        "the impact impulse pulls the foot into the ground (vertical impulse {impulse:.3} N·s)"
    )]
    NegativeImpulse { impulse: f64 },
    #[error("the old stance foot does not lift off after impact (vertical velocity {vz:.4} m/s)")]
    NoLiftoff { vz: f64 },
    #[error("the phase does not advance after impact (θ̇⁺ = {theta_dot:.4} rad/s)")]
    NoProgress { theta_dot: f64 },
    #[error("the dynamics failed: {0}")]
    Dynamics(String),
}

/// Which closed-loop model integrates the swing phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    ZeroDynamics,
    FullOrder,
}

#[derive(Clone, Debug)]
pub struct StepOptions {
    pub ode: ode::Options,
    pub mode: Mode,
    /// Compute torques, forces and clearances along the step (costs about one extra
    /// dynamics evaluation per accepted integration step).
    pub detail: bool,
    /// Keep the sampled trajectory.
    pub record: bool,
    /// Longest allowed step duration, s.
    pub t_max: f64,
}

impl Default for StepOptions {
    fn default() -> Self {
        StepOptions {
            ode: ode::Options {
                rtol: 1e-10,
                atol: 1e-11,
                ..ode::Options::default()
            },
            mode: Mode::ZeroDynamics,
            detail: false,
            record: false,
            t_max: 3.0,
        }
    }
}

/// A pre-impact state (canonical coordinates of its frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreImpact {
    pub q: [f64; 9],
    pub qd: [f64; 9],
}

/// The middle of a step over which the swing foot must clear the ground (phase range).
pub const MID_STEP: (f64, f64) = (0.2, 0.8);

/// A point of a recorded trajectory, in world coordinates where it matters.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Absolute time.
    pub t: f64,
    /// Canonical state of the step's frame.
    pub q: [f64; 9],
    pub qd: [f64; 9],
    pub pelvis: Vector3<f64>,
    pub stance_foot: Vector3<f64>,
    pub force: Vector3<f64>,
    pub y_error: f64,
    /// Actuator torques q3 … q9 (N·m).
    pub u: [f64; NA],
    /// Ground reaction force at the stance foot (world frame, N).
    pub grf: Vector3<f64>,
    /// Normalised phase of the step.
    pub s: f64,
    /// Swing-foot height (m).
    pub foot_height: f64,
}

/// What happened along a step.
#[derive(Clone, Debug, Default)]
pub struct StepReport {
    pub duration: f64,
    /// Ground impulse at touchdown of the step's start (step frame before relabelling).
    pub impulse: Vector3<f64>,
    pub liftoff: Vector3<f64>,
    /// Step length: horizontal distance between the feet at the impact that starts it.
    pub step_length: f64,
    pub correction: Correction,
    pub peak_torque: [f64; NA],
    pub min_normal_force: f64,
    pub max_friction_ratio: f64,
    pub max_swing_height: f64,
    /// Lowest swing-foot height over the middle 60 % of the step (0.2 ≤ s ≤ 0.8).
    pub min_mid_clearance: f64,
    /// Largest `|τ_q3| / F_N` (m): how far beside the contact point the centre of pressure
    /// must lie for the ground to supply the stance-foot roll torque (∞ when `F_N ≤ 0`).
    pub max_roll_cop: f64,
    /// Positive actuator work over the step, `∫ Σ_j max(u_j q̇_j, 0) dt` (J), by the trapezoid
    /// rule over the points where the limits are checked (the mechanical cost of transport's
    /// numerator: negative work is not recovered).
    pub positive_work: f64,
    pub max_y_error: f64,
    pub samples: Vec<Sample>,
}

impl StepReport {
    fn absorb(&mut self, p: &Point) {
        for (pk, u) in self.peak_torque.iter_mut().zip(&p.u) {
            *pk = pk.max(u.abs());
        }
        self.min_normal_force = self.min_normal_force.min(p.grf.z);
        let tangential = (p.grf.x * p.grf.x + p.grf.y * p.grf.y).sqrt();
        let ratio = if p.grf.z > 0.0 {
            tangential / p.grf.z
        } else {
            f64::INFINITY
        };
        self.max_friction_ratio = self.max_friction_ratio.max(ratio);
        self.max_swing_height = self.max_swing_height.max(p.foot_height);
        if (MID_STEP.0..=MID_STEP.1).contains(&p.s) {
            self.min_mid_clearance = self.min_mid_clearance.min(p.foot_height);
        }
        let cop = if p.grf.z > 0.0 {
            p.u[0].abs() / p.grf.z
        } else {
            f64::INFINITY
        };
        self.max_roll_cop = self.max_roll_cop.max(cop);
        self.max_y_error = self.max_y_error.max(p.y_error);
    }
}

/// The result of one step.
#[derive(Clone, Debug)]
pub struct StepOutcome {
    pub pre: PreImpact,
    pub frame: Frame,
    pub report: StepReport,
}

/// One step from a pre-impact state: impact, relabel, swing phase to the next touchdown.
pub fn step(
    biped: &Biped,
    constraints: &StepConstraints,
    pre: &PreImpact,
    frame: &Frame,
    force: &dyn ExternalForce,
    opts: &StepOptions,
) -> Result<StepOutcome, Fell> {
    let imp = biped.impact(&pre.q, &pre.qd).map_err(Fell::Dynamics)?;
    if imp.impulse.z <= 0.0 {
        return Err(Fell::NegativeImpulse {
            impulse: imp.impulse.z,
        });
    }
    if imp.liftoff.z < 0.0 {
        return Err(Fell::NoLiftoff { vz: imp.liftoff.z });
    }
    let correction = constraints
        .correction_for(&imp.q, &imp.qd)
        .ok_or(Fell::NoProgress {
            theta_dot: imp.qd[1],
        })?;
    let new_frame = Frame {
        mirrored: !frame.mirrored,
        foot: mirror(&(frame.foot + imp.foot)),
        t0: frame.t0,
    };
    let ctx = StepContext {
        biped,
        constraints,
        correction,
        force,
        frame: new_frame,
    };
    let mut report = StepReport {
        impulse: imp.impulse,
        liftoff: imp.liftoff,
        step_length: (imp.foot.x * imp.foot.x + imp.foot.y * imp.foot.y).sqrt(),
        correction,
        min_normal_force: f64::INFINITY,
        min_mid_clearance: f64::INFINITY,
        max_roll_cop: 0.0,
        ..Default::default()
    };
    let (t_end, x_end, index) = match opts.mode {
        Mode::ZeroDynamics => {
            let y0 = [imp.q[0], imp.q[1], imp.qd[0], imp.qd[1]];
            let mut sys = ZeroDynamics {
                ctx,
                buf: Buffers::new(biped),
            };
            let (t, y, index) = swing(&mut sys, y0, opts, biped, &new_frame, &mut report)?;
            let cv = constraints.eval(y[1], &correction);
            let (q, qd) = surface_state(&y, &cv);
            (t, PreImpact { q, qd }, (index, cv.s))
        }
        Mode::FullOrder => {
            let mut y0 = [0.0; 18];
            y0[..9].copy_from_slice(&imp.q);
            y0[9..].copy_from_slice(&imp.qd);
            let mut sys = FullOrder {
                ctx,
                buf: Buffers::new(biped),
            };
            let (t, y, index) = swing(&mut sys, y0, opts, biped, &new_frame, &mut report)?;
            let q: [f64; 9] = std::array::from_fn(|i| y[i]);
            let qd: [f64; 9] = std::array::from_fn(|i| y[9 + i]);
            (t, PreImpact { q, qd }, (index, constraints.phase(q[1])))
        }
    };
    let (index, s) = index;
    match index {
        EV_FOOT if s >= IMPACT_ARMED => {}
        EV_FOOT => return Err(Fell::Scuff { s }),
        EV_STALL => return Err(Fell::PhaseStall { s }),
        EV_NORMAL => return Err(Fell::NegativeNormalForce { s }),
        EV_KNEE => return Err(Fell::KneeBelowGround { s }),
        EV_PHASE => return Err(Fell::Overshoot { s }),
        other => return Err(Fell::Dynamics(format!("unknown event {other}"))),
    }
    report.duration = t_end;
    Ok(StepOutcome {
        pre: x_end,
        frame: Frame {
            t0: new_frame.t0 + t_end,
            ..new_frame
        },
        report,
    })
}

/// Integrate a swing phase to its first terminal event: `(t, y, event index)`, with the
/// step's statistics (and samples, if asked) gathered at every accepted integration step.
fn swing<const N: usize, S: ClosedLoop<N>>(
    sys: &mut S,
    y0: [f64; N],
    opts: &StepOptions,
    biped: &Biped,
    frame: &Frame,
    report: &mut StepReport,
) -> Result<(f64, [f64; N], usize), Fell> {
    // A terminal event fires on a sign change during the step; a condition that already holds
    // at its start must be caught here.
    let p0 = sys.point(frame.t0, &y0).map_err(Fell::Dynamics)?;
    if p0.qd[1] <= THETA_DOT_MIN {
        return Err(Fell::PhaseStall { s: p0.s });
    }
    if p0.grf.z <= 0.0 {
        return Err(Fell::NegativeNormalForce { s: p0.s });
    }
    if p0.knee_height <= 0.0 {
        return Err(Fell::KneeBelowGround { s: p0.s });
    }
    let keep = opts.detail || opts.record;
    let mut states: Vec<(f64, [f64; N])> = Vec::new();
    if keep {
        states.push((0.0, y0));
    }
    let (outcome, _) = ode::solve(sys, 0.0, y0, opts.t_max, &opts.ode, |s| {
        if keep {
            // the limits are checked at every accepted step and at the dense-output midpoint
            // between steps, so that nothing between two accepted points goes unseen
            if opts.detail {
                let mut mid = [0.0; N];
                let tm = 0.5 * (s.t0 + s.t1);
                s.eval(tm, &mut mid);
                states.push((tm, mid));
            }
            states.push((s.t1, *s.y1()));
        }
    })
    .map_err(|e| Fell::Dynamics(format!("{e:?}")))?;
    let mut last: Option<(f64, f64)> = None;
    for (t, x) in &states {
        let p = sys.point(frame.t0 + t, x).map_err(Fell::Dynamics)?;
        let power: f64 =
            p.u.iter()
                .zip(&p.qd[2..])
                .map(|(u, v)| (u * v).max(0.0))
                .sum();
        if let Some((t0, p0)) = last {
            report.positive_work += 0.5 * (power + p0) * (t - t0);
        }
        last = Some((*t, power));
        record(biped, report, &p, frame, *t, opts.record, sys.buffers());
    }
    match outcome {
        Outcome::Reached { t, .. } => Err(Fell::Timeout { t }),
        Outcome::Event { index, t, y, .. } => Ok((t, y, index)),
    }
}

fn record(
    biped: &Biped,
    report: &mut StepReport,
    p: &Point,
    frame: &Frame,
    t: f64,
    keep: bool,
    buf: &mut Buffers,
) {
    report.absorb(p);
    if keep {
        let pelvis = biped.body_point(&p.q, biped.torso, &biped.pelvis, buf.workspace());
        report.samples.push(Sample {
            t: frame.t0 + t,
            q: p.q,
            qd: p.qd,
            pelvis: frame.to_world(&(pelvis + frame.foot)),
            stance_foot: frame.to_world(&frame.foot),
            force: frame.to_world(&p.force),
            y_error: p.y_error,
            u: p.u,
            grf: frame.to_world(&p.grf),
            s: p.s,
            foot_height: p.foot_height,
        });
    }
}

/// A gait: the constraints of its left-stance and right-stance steps (canonical coordinates).
#[derive(Clone, Debug, PartialEq)]
pub struct GaitSteps {
    pub steps: [StepConstraints; 2],
    /// The event controller, if the gait has one: `ρ_p` is then the closed-loop map.
    pub control: Option<EventLaw>,
}

impl GaitSteps {
    /// The open-loop gait (no event controller).
    pub fn open_loop(steps: [StepConstraints; 2]) -> Self {
        GaitSteps {
            steps,
            control: None,
        }
    }

    /// The constraints of a stride that starts at the pre-impact `z`: the event controller's
    /// update applied, if there is one.
    pub fn constraints_at(&self, z: [f64; 2]) -> std::borrow::Cow<'_, [StepConstraints; 2]> {
        match &self.control {
            None => std::borrow::Cow::Borrowed(&self.steps),
            Some(law) => std::borrow::Cow::Owned(law.apply(&self.steps, &law.parameters(z))),
        }
    }

    /// The pre-impact state on `S ∩ Z` with `z = (q̇1, q̇2)` and yaw `q1`.
    pub fn pre_impact(&self, z: [f64; 2], yaw: f64) -> PreImpact {
        let c = &self.steps[1];
        let nom = c.nominal(c.theta_minus);
        let mut q = [0.0; 9];
        let mut qd = [0.0; 9];
        q[0] = yaw;
        q[1] = c.theta_minus;
        qd[0] = z[0];
        qd[1] = z[1];
        for a in 0..NA {
            q[2 + a] = nom.h[a];
            qd[2 + a] = nom.dh[a] * z[1];
        }
        PreImpact { q, qd }
    }
}

/// The result of one stride.
#[derive(Clone, Debug)]
pub struct StrideOutcome {
    pub z: [f64; 2],
    pub duration: f64,
    /// Yaw change over the stride (rad, positive = counter-clockwise seen from above).
    pub heading_change: f64,
    /// Pelvis-independent displacement: the stance foot's, world frame.
    pub displacement: Vector3<f64>,
    pub steps: [StepReport; 2],
    pub end: (PreImpact, Frame),
}

/// One stride of a gait from an arbitrary pre-impact state and frame (used by simulators
/// that track the world pose across strides).
pub fn stride_from(
    biped: &Biped,
    gait: &GaitSteps,
    pre: &PreImpact,
    frame: &Frame,
    force: &dyn ExternalForce,
    opts: &StepOptions,
) -> Result<StrideOutcome, Fell> {
    let steps = gait.constraints_at([pre.qd[0], pre.qd[1]]);
    let a = step(biped, &steps[0], pre, frame, force, opts)?;
    let b = step(biped, &steps[1], &a.pre, &a.frame, force, opts)?;
    let yaw0 = if frame.mirrored { -pre.q[0] } else { pre.q[0] };
    let yaw1 = if b.frame.mirrored {
        -b.pre.q[0]
    } else {
        b.pre.q[0]
    };
    Ok(StrideOutcome {
        z: [b.pre.qd[0], b.pre.qd[1]],
        duration: a.report.duration + b.report.duration,
        heading_change: (yaw1 - yaw0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI,
        displacement: b.frame.to_world(&b.frame.foot) - frame.to_world(&frame.foot),
        steps: [a.report, b.report],
        end: (b.pre, b.frame),
    })
}

/// The restricted Poincaré map over one stride, `ρ_p(z, F_e)`, with its step reports.
pub fn stride(
    biped: &Biped,
    gait: &GaitSteps,
    z: [f64; 2],
    force: &dyn ExternalForce,
    opts: &StepOptions,
) -> Result<StrideOutcome, Fell> {
    if !(z[0].is_finite() && z[1].is_finite()) {
        return Err(Fell::Dynamics(format!("z = {z:?} is not finite")));
    }
    let pre = gait.pre_impact(z, 0.0);
    let frame = Frame {
        mirrored: false,
        foot: Vector3::zeros(),
        t0: 0.0,
    };
    stride_from(biped, gait, &pre, &frame, force, opts)
}
