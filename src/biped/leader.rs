//! Following a leader by switching among gait primitives (the paper's Section IV-D).
//!
//! A leader moves along an intended path `p_L(t)` (absolute time) and pulls the pelvis E
//! through an impedance, `F_e = K_L (p_L − p_E) + N_L (ṗ_L − ṗ_E)` (horizontal components,
//! scalar gains). The biped does not know `p_L`; after each stride it integrates the force
//! over the stride, reads the direction `Φ_k` of the impulse and picks the next primitive,
//! `σ(k+1) = sign(Φ_k) + 1` (0 = G0 clockwise, 1 = G1 straight, 2 = G2 counter-clockwise).
//!
//! [`run`] walks a [`Scenario`] stride by stride with the force acting continuously,
//! [`top_view_svg`] and [`signals_svg`] draw the result (top view in the style of the paper's
//! Figs. 5–6, and the switching signal), and [`check_run`] confronts a run with basin
//! ellipses and an average-dwell-time constraint (the certificate's inputs, passed in by the
//! caller).
//!
//! World frame: X forward (the biped's initial heading is +X at yaw 0), Y left, Z up; the
//! heading ψ is the stance-foot yaw (positive counter-clockwise seen from above).

use super::dynamics::{ExternalForce, Frame};
use super::gait::Gait;
use super::model::Biped;
use super::stride::{Fell, Mode, PreImpact, StepOptions, StrideOutcome, stride_from};
use crate::rbd::Workspace;
use crate::sim::adt::{admissible, switches};
use nalgebra::Vector3;
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Write;

/// The leader's intended path, relative to the biped's initial pose (its pelvis position and
/// heading at `t = 0`); [`LeaderPath::anchored`] places it in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LeaderPath {
    /// A straight line at `speed` (m/s), in the direction `heading` (rad, counter-clockwise)
    /// relative to the biped's initial heading (0 = straight ahead).
    Straight { speed: f64, heading: f64 },
    /// A circular arc of `radius` (m), tangent to the initial heading at the start, turning
    /// left (counter-clockwise) or right, travelled at `speed`.
    Curve {
        speed: f64,
        radius: f64,
        turn_left: bool,
    },
    /// An S-curve: `lead` metres straight, an arc of `radius` turning left by `angle` (rad),
    /// an arc of the same radius turning right by `angle` (back to the initial heading, offset
    /// to the left), then straight on.
    SCurve {
        speed: f64,
        lead: f64,
        radius: f64,
        angle: f64,
    },
}

impl LeaderPath {
    pub fn speed(&self) -> f64 {
        match *self {
            LeaderPath::Straight { speed, .. }
            | LeaderPath::Curve { speed, .. }
            | LeaderPath::SCurve { speed, .. } => speed,
        }
    }

    /// The path in the world, starting at `origin` with the biped's initial heading `psi0`.
    pub fn anchored(&self, origin: [f64; 2], psi0: f64) -> Trajectory {
        let dir = |a: f64| [a.cos(), a.sin()];
        let mut pieces = Vec::new();
        match *self {
            LeaderPath::Straight { heading, .. } => pieces.push(Piece::Line {
                start: origin,
                dir: dir(psi0 + heading),
                length: f64::INFINITY,
            }),
            LeaderPath::Curve {
                radius, turn_left, ..
            } => pieces.push(Piece::arc(origin, psi0, radius, turn_left, f64::INFINITY)),
            LeaderPath::SCurve {
                lead,
                radius,
                angle,
                ..
            } => {
                let d = dir(psi0);
                pieces.push(Piece::Line {
                    start: origin,
                    dir: d,
                    length: lead,
                });
                let p1 = [origin[0] + lead * d[0], origin[1] + lead * d[1]];
                let a1 = Piece::arc(p1, psi0, radius, true, radius * angle);
                let p2 = a1.end();
                pieces.push(a1);
                let a2 = Piece::arc(p2, psi0 + angle, radius, false, radius * angle);
                let p3 = a2.end();
                pieces.push(a2);
                pieces.push(Piece::Line {
                    start: p3,
                    dir: d,
                    length: f64::INFINITY,
                });
            }
        }
        Trajectory {
            speed: self.speed(),
            pieces,
        }
    }
}

/// One piece of a path, parametrised by arc length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    Line {
        start: [f64; 2],
        dir: [f64; 2],
        length: f64,
    },
    /// Arc about `center`; the point at arc length `s` is at angle `angle0 + turn·s/radius`
    /// (`turn` = +1 left, −1 right).
    Arc {
        center: [f64; 2],
        radius: f64,
        angle0: f64,
        turn: f64,
        length: f64,
    },
}

impl Piece {
    /// The arc starting at `start` with tangent heading `heading`.
    fn arc(start: [f64; 2], heading: f64, radius: f64, left: bool, length: f64) -> Piece {
        let turn = if left { 1.0 } else { -1.0 };
        let normal = heading + turn * FRAC_PI_2;
        let center = [
            start[0] + radius * normal.cos(),
            start[1] + radius * normal.sin(),
        ];
        Piece::Arc {
            center,
            radius,
            angle0: normal + PI,
            turn,
            length,
        }
    }

    fn length(&self) -> f64 {
        match *self {
            Piece::Line { length, .. } | Piece::Arc { length, .. } => length,
        }
    }

    /// Position and unit tangent at arc length `s` from the piece's start.
    fn at(&self, s: f64) -> ([f64; 2], [f64; 2]) {
        match *self {
            Piece::Line { start, dir, .. } => ([start[0] + s * dir[0], start[1] + s * dir[1]], dir),
            Piece::Arc {
                center,
                radius,
                angle0,
                turn,
                ..
            } => {
                let a = angle0 + turn * s / radius;
                (
                    [center[0] + radius * a.cos(), center[1] + radius * a.sin()],
                    [-turn * a.sin(), turn * a.cos()],
                )
            }
        }
    }

    fn end(&self) -> [f64; 2] {
        self.at(self.length()).0
    }

    /// Signed distance of `p` from the piece (positive = left of the direction of travel),
    /// and the unsigned distance to the nearest point of the piece (for choosing the piece).
    fn offset(&self, p: [f64; 2]) -> (f64, f64) {
        match *self {
            Piece::Line { start, dir, length } => {
                let (dx, dy) = (p[0] - start[0], p[1] - start[1]);
                let along = dx * dir[0] + dy * dir[1];
                let lateral = dir[0] * dy - dir[1] * dx;
                let s = along.clamp(0.0, length);
                let (q, _) = self.at(s);
                (lateral, (p[0] - q[0]).hypot(p[1] - q[1]))
            }
            Piece::Arc {
                center,
                radius,
                angle0,
                turn,
                length,
            } => {
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                let r = dx.hypot(dy);
                let lateral = turn * (radius - r);
                // arc length of the radial projection, wrapped into [0, 2πR)
                let a = (dy.atan2(dx) - angle0) * turn;
                let s = a.rem_euclid(2.0 * PI) * radius;
                let s = if s <= length {
                    s
                } else if s - length < 2.0 * PI * radius - s {
                    length
                } else {
                    0.0
                };
                let (q, _) = self.at(s);
                (lateral, (p[0] - q[0]).hypot(p[1] - q[1]))
            }
        }
    }
}

/// The leader's path placed in the world and travelled at constant speed from `t = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub speed: f64,
    pub pieces: Vec<Piece>,
}

impl Trajectory {
    fn locate(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let mut s = self.speed * t.max(0.0);
        for (i, piece) in self.pieces.iter().enumerate() {
            if s <= piece.length() || i + 1 == self.pieces.len() {
                return piece.at(s);
            }
            s -= piece.length();
        }
        unreachable!("a trajectory has at least one piece")
    }

    /// `p_L(t)`, world frame.
    pub fn position(&self, t: f64) -> [f64; 2] {
        self.locate(t).0
    }

    /// `ṗ_L(t)`, world frame.
    pub fn velocity(&self, t: f64) -> [f64; 2] {
        let d = self.locate(t).1;
        if t < 0.0 {
            [0.0, 0.0]
        } else {
            [self.speed * d[0], self.speed * d[1]]
        }
    }

    /// Signed distance of `p` from the path (positive = left of the leader's direction of
    /// travel), measured to the nearest piece.
    pub fn lateral_error(&self, p: [f64; 2]) -> f64 {
        self.pieces
            .iter()
            .map(|piece| piece.offset(p))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(lateral, _)| lateral)
            .unwrap_or(0.0)
    }
}

/// Impedance gains: stiffness `k` (N/m) and damping `n` (N·s/m), the same in X and Y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    pub k: f64,
    pub n: f64,
}

impl Default for Gains {
    /// `K_L = 2 N/m`, `N_L = 2 N·s/m`: a 1 m offset with a 0.5 m/s velocity mismatch costs
    /// 3 N, about 1 % of the body weight (32 kg · 9.81 m/s² ≈ 314 N). The gaits are fragile
    /// under lateral pull: with `K_L ≥ 8 N/m` a 1–1.5 m lateral offset already makes the phase
    /// stall within a stride or two, so the leader has to pull gently; the policy only reads
    /// the direction of the impulse, which does not depend on the gains' scale.
    fn default() -> Self {
        Gains { k: 2.0, n: 2.0 }
    }
}

/// The leader's pull on the pelvis: `F = K_L (p_L − p_E) + N_L (ṗ_L − ṗ_E)`, horizontal.
#[derive(Clone, Debug, PartialEq)]
pub struct LeaderForce {
    pub path: Trajectory,
    pub k: f64,
    pub n: f64,
}

impl ExternalForce for LeaderForce {
    fn force(&self, t: f64, pelvis: &Vector3<f64>, pelvis_velocity: &Vector3<f64>) -> [f64; 2] {
        let p = self.path.position(t);
        let v = self.path.velocity(t);
        [
            self.k * (p[0] - pelvis.x) + self.n * (v[0] - pelvis_velocity.x),
            self.k * (p[1] - pelvis.y) + self.n * (v[1] - pelvis_velocity.y),
        ]
    }
    fn is_zero(&self) -> bool {
        self.k == 0.0 && self.n == 0.0
    }
}

/// The supervisor's switching rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Policy {
    /// The paper's `σ(k+1) = sign(Φ_k) + 1`, with G1 chosen when `|Φ_k| < dead_band`
    /// (`dead_band = 0` is the paper's rule: G1 only when `Φ_k` is exactly 0).
    Paper { dead_band: f64 },
    /// Always the same primitive (the single-primitive comparison).
    Single(usize),
}

impl Policy {
    pub const PAPER: Policy = Policy::Paper { dead_band: 0.0 };

    /// The next primitive from `Φ_k` (rad, robot frame).
    pub fn next(&self, phi: f64) -> usize {
        match *self {
            Policy::Single(p) => p,
            Policy::Paper { dead_band } => {
                if phi.abs() < dead_band || phi == 0.0 {
                    1
                } else if phi > 0.0 {
                    2
                } else {
                    0
                }
            }
        }
    }
}

/// `Φ = atan2(∫F^Y, ∫F^X)` of a world-frame impulse, expressed in the frame of a robot facing
/// `heading` (rad): the impulse is rotated by `−heading` first, so that `Φ > 0` means "the
/// leader pulls to my left" whatever the robot's world heading.
///
/// The paper integrates in the global X/Y frame, which is the same thing while the biped faces
/// +X (its Fig. 5); on a curved path the biped's heading leaves X far behind, and then only the
/// robot's own frame makes `sign(Φ)` mean "turn towards the pull". [`run`] uses the heading at
/// the END of the stride (the stance-foot yaw at the pre-impact instant), the heading the next
/// primitive starts from, so that the turn just made is accounted for.
///
/// When the leader walks abreast of the biped at the same speed, the impulse is mostly lateral
/// (`Φ ≈ ±π/2`), so a dead band on `|Φ|` only matters when the leader is ahead
/// ([`Scenario::leader_offset`]).
pub fn phi(impulse_world: [f64; 2], heading: f64) -> f64 {
    let [fx, fy] = robot_frame(impulse_world, heading);
    fy.atan2(fx)
}

/// The angle β (rad, counter-clockwise) between a gait's direction of travel and its stance-foot
/// yaw at the pre-impact instant: the direction of one free stride's displacement from z* at
/// yaw 0, less half the stride's heading change. 0 if the stride fails.
pub fn travel_offset(biped: &Biped, gait: &Gait) -> f64 {
    match crate::biped::stride::stride(
        biped,
        &gait.steps,
        gait.fixed_point,
        &crate::biped::ConstantForce::default(),
        &StepOptions::default(),
    ) {
        Ok(o) => o.displacement.y.atan2(o.displacement.x) - 0.5 * o.heading_change,
        Err(_) => 0.0,
    }
}

/// A world-frame horizontal vector in the frame of a robot facing `heading` (forward, left).
pub fn robot_frame(v: [f64; 2], heading: f64) -> [f64; 2] {
    let (s, c) = heading.sin_cos();
    [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
}

/// A leader experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub path: LeaderPath,
    pub gains: Gains,
    pub policy: Policy,
    pub strides: usize,
    pub mode: Mode,
    /// σ_0, the primitive of the first stride.
    pub start_gait: usize,
    /// The pre-impact state at `t = 0` (yaw 0, unmirrored frame, stance foot at the origin).
    pub z0: [f64; 2],
    /// Where the leader's path starts relative to the biped's initial pelvis position, in the
    /// biped's initial heading frame (forward, left), m. Zero in the paper's setting.
    pub leader_offset: [f64; 2],
    /// The certificate's ADT(N̄0, N̄a = num/den): when set, a switch the policy asks for is
    /// made only if the token bucket allows it (the supervisor the certificate covers);
    /// otherwise the current gait is kept.
    pub dwell: Option<(u32, u32, u32)>,
}

impl Scenario {
    /// The paper's straight-leader setting: start at G1's fixed point, the paper's policy.
    pub fn new(path: LeaderPath, gaits: &[Gait], strides: usize) -> Self {
        Scenario {
            path,
            gains: Gains::default(),
            policy: Policy::PAPER,
            strides,
            mode: Mode::ZeroDynamics,
            start_gait: 1,
            z0: gaits[1].fixed_point,
            leader_offset: [0.0, 0.0],
            dwell: None,
        }
    }
}

/// What happened along one stride.
#[derive(Clone, Debug, PartialEq)]
pub struct StrideRecord {
    /// σ_k.
    pub gait: usize,
    /// z_k, the pre-impact state the stride starts from.
    pub z: [f64; 2],
    /// t_k, absolute start time.
    pub t: f64,
    /// World heading at the start and at the end of the stride (rad, unwrapped from 0 at t = 0).
    pub heading: f64,
    pub heading_end: f64,
    /// `∫F dt` over the stride (N·s), world frame and the robot's end-of-stride heading frame.
    pub impulse_world: [f64; 2],
    pub impulse_robot: [f64; 2],
    /// Φ_k (rad), from `impulse_robot`.
    pub phi: f64,
    pub duration: f64,
    /// Largest |F| along the stride (N).
    pub peak_force: f64,
}

/// A recorded point of the pelvis path with the leader at the same time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    pub t: f64,
    pub stride: usize,
    pub pelvis: [f64; 2],
    pub leader: [f64; 2],
    pub force: [f64; 2],
}

/// The result of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct LeaderRun {
    pub strides: Vec<StrideRecord>,
    /// z after the last stride.
    pub z_final: [f64; 2],
    pub path: Vec<PathPoint>,
    /// Stance-foot positions (world), one per step.
    pub feet: Vec<[f64; 2]>,
    /// The leader's path as anchored in the world.
    pub trajectory: Trajectory,
    pub peak_force: f64,
    /// |p_L − p_E| at the end and its maximum along the run (m).
    pub final_distance: f64,
    pub max_distance: f64,
    /// Signed distance of the pelvis from the leader's path at the end (positive = left) and
    /// the largest |·| along the run (m).
    pub final_lateral_error: f64,
    pub max_lateral_error: f64,
    /// Lateral error at the end of each stride (m).
    pub lateral_errors: Vec<f64>,
}

impl LeaderRun {
    /// σ_0 … σ_{N−1}.
    pub fn signal(&self) -> Vec<usize> {
        self.strides.iter().map(|s| s.gait).collect()
    }

    /// z_0 … z_N.
    pub fn states(&self) -> Vec<[f64; 2]> {
        self.strides
            .iter()
            .map(|s| s.z)
            .chain(std::iter::once(self.z_final))
            .collect()
    }

    pub fn switch_count(&self) -> usize {
        switches(&self.signal()).into_iter().filter(|&s| s).count()
    }

    /// Total heading change (rad).
    pub fn heading_change(&self) -> f64 {
        match (self.strides.first(), self.strides.last()) {
            (Some(a), Some(b)) => b.heading_end - a.heading,
            _ => 0.0,
        }
    }
}

fn world_heading(pre: &PreImpact, frame: &Frame) -> f64 {
    if frame.mirrored { -pre.q[0] } else { pre.q[0] }
}

/// The pelvis position (world) of a pre-impact state.
pub fn pelvis_position(biped: &Biped, pre: &PreImpact, frame: &Frame) -> Vector3<f64> {
    let mut ws = Workspace::<f64>::new(&biped.model);
    let local = biped.body_point(&pre.q, biped.torso, &biped.pelvis, &mut ws);
    frame.to_world(&(local + frame.foot))
}

/// Walks the scenario stride by stride: the force acts continuously in absolute time, the
/// policy picks σ(k+1) from Φ_k at the end of stride k. Deterministic. A fall ends the run.
pub fn run(biped: &Biped, gaits: &[Gait], scenario: &Scenario) -> Result<LeaderRun, Fell> {
    match run_partial(biped, gaits, scenario) {
        (r, None) => Ok(r),
        (_, Some((_, fell))) => Err(fell),
    }
}

/// As [`run`], but a fall returns the strides completed before it, with the index of the
/// stride that fell.
pub fn run_partial(
    biped: &Biped,
    gaits: &[Gait],
    scenario: &Scenario,
) -> (LeaderRun, Option<(usize, Fell)>) {
    assert!(
        scenario.start_gait < gaits.len(),
        "start gait {} out of range",
        scenario.start_gait
    );
    let opts = StepOptions {
        mode: scenario.mode,
        record: true,
        ..StepOptions::default()
    };
    let mut pre = gaits[scenario.start_gait]
        .steps
        .pre_impact(scenario.z0, 0.0);
    let mut frame = Frame {
        mirrored: false,
        foot: Vector3::zeros(),
        t0: 0.0,
    };
    // The robot's "forward" is its direction of travel, not the stance-foot yaw at the
    // pre-impact instant: the yaw swings within a stride, and the gaits walk at a fixed angle
    // β from their pre-impact yaw (20° for the event-controlled G1). β is measured on the
    // start gait's orbit (the chord of one free stride, less half its turn); the leader's path
    // starts along it and Φ is taken in that frame.
    let beta = travel_offset(biped, &gaits[scenario.start_gait]);
    let psi0 = world_heading(&pre, &frame) + beta;
    let p0 = pelvis_position(biped, &pre, &frame);
    let off = scenario.leader_offset;
    let (s0, c0) = psi0.sin_cos();
    let origin = [
        p0.x + c0 * off[0] - s0 * off[1],
        p0.y + s0 * off[0] + c0 * off[1],
    ];
    let trajectory = scenario.path.anchored(origin, psi0);
    let force = LeaderForce {
        path: trajectory.clone(),
        k: scenario.gains.k,
        n: scenario.gains.n,
    };
    let mut strides = Vec::with_capacity(scenario.strides);
    let mut path = Vec::new();
    let mut feet = Vec::new();
    let mut lateral_errors = Vec::new();
    let mut sigma = scenario.start_gait;
    let mut z = scenario.z0;
    let mut failure = None;
    // The stance-foot yaw is an Euler angle in (−π, π]; the heading is tracked unwrapped.
    let mut heading = psi0;
    let mut bucket = scenario
        .dwell
        .map(|(n0, num, den)| crate::sim::adt::TokenBucket::new(n0, num, den));
    for k in 0..scenario.strides {
        let Some(gait) = gaits.get(sigma) else {
            failure = Some((k, Fell::Dynamics(format!("the policy chose gait {sigma}"))));
            break;
        };
        let t = frame.t0;
        let out: StrideOutcome = match stride_from(biped, &gait.steps, &pre, &frame, &force, &opts)
        {
            Ok(o) => o,
            Err(e) => {
                failure = Some((k, e));
                break;
            }
        };
        let mut impulse = [0.0; 2];
        let mut peak: f64 = 0.0;
        for step in &out.steps {
            if let Some(first) = step.samples.first() {
                feet.push([first.stance_foot.x, first.stance_foot.y]);
            }
            for w in step.samples.windows(2) {
                let dt = w[1].t - w[0].t;
                impulse[0] += 0.5 * dt * (w[0].force.x + w[1].force.x);
                impulse[1] += 0.5 * dt * (w[0].force.y + w[1].force.y);
            }
            for s in &step.samples {
                peak = peak.max(s.force.x.hypot(s.force.y));
                path.push(PathPoint {
                    t: s.t,
                    stride: k,
                    pelvis: [s.pelvis.x, s.pelvis.y],
                    leader: trajectory.position(s.t),
                    force: [s.force.x, s.force.y],
                });
            }
        }
        let (next_pre, next_frame) = out.end;
        let turn = world_heading(&next_pre, &next_frame) - world_heading(&pre, &frame);
        let heading_end = heading + (turn + PI).rem_euclid(2.0 * PI) - PI;
        // heading is tracked from psi0, which includes β: the travel frame
        let impulse_robot = robot_frame(impulse, heading_end);
        let phi_k = impulse_robot[1].atan2(impulse_robot[0]);
        strides.push(StrideRecord {
            gait: sigma,
            z,
            t,
            heading,
            heading_end,
            impulse_world: impulse,
            impulse_robot,
            phi: phi_k,
            duration: out.duration,
            peak_force: peak,
        });
        let pe = pelvis_position(biped, &next_pre, &next_frame);
        lateral_errors.push(trajectory.lateral_error([pe.x, pe.y]));
        let wanted = scenario.policy.next(phi_k);
        sigma = match bucket.as_mut() {
            None => wanted,
            Some(b) => {
                let switch = wanted != sigma && b.can_switch();
                b.step(switch);
                if switch { wanted } else { sigma }
            }
        };
        heading = heading_end;
        z = out.z;
        pre = next_pre;
        frame = next_frame;
    }
    let peak_force = strides.iter().map(|s| s.peak_force).fold(0.0, f64::max);
    let dist = |p: &PathPoint| (p.leader[0] - p.pelvis[0]).hypot(p.leader[1] - p.pelvis[1]);
    let max_distance = path.iter().map(dist).fold(0.0, f64::max);
    let final_distance = path.last().map(dist).unwrap_or(0.0);
    let max_lateral_error = path
        .iter()
        .map(|p| trajectory.lateral_error(p.pelvis).abs())
        .fold(0.0, f64::max);
    let final_lateral_error = path
        .last()
        .map(|p| trajectory.lateral_error(p.pelvis))
        .unwrap_or(0.0);
    let run = LeaderRun {
        strides,
        z_final: z,
        path,
        feet,
        trajectory,
        peak_force,
        final_distance,
        max_distance,
        final_lateral_error,
        max_lateral_error,
        lateral_errors,
    };
    (run, failure)
}

/// A basin estimate `B = {z : (z − c)ᵀ P (z − c) ≤ level}` (P row-major, symmetric).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipse {
    pub center: [f64; 2],
    pub p: [[f64; 2]; 2],
    pub level: f64,
}

impl Ellipse {
    /// `V(z) = (z − c)ᵀ P (z − c)`.
    pub fn value(&self, z: [f64; 2]) -> f64 {
        let d = [z[0] - self.center[0], z[1] - self.center[1]];
        let p = &self.p;
        d[0] * (p[0][0] * d[0] + p[0][1] * d[1]) + d[1] * (p[1][0] * d[0] + p[1][1] * d[1])
    }
}

/// A run confronted with the certificate's inputs.
#[derive(Clone, Debug, PartialEq)]
pub struct RunCheck {
    /// The switching signal σ_0 … σ_{N−1} satisfies ADT(N0, Na).
    pub admissible: bool,
    pub switches: usize,
    /// `max_k max_p V_p(z_k)/c_p` over z_0 … z_N (≤ 1: every state in `∩_p B_p`).
    pub worst_ratio: f64,
    /// Where the worst ratio occurs: state index k and basin index p.
    pub worst_state: usize,
    pub worst_basin: usize,
}

impl RunCheck {
    pub fn inside(&self) -> bool {
        self.worst_ratio <= 1.0
    }
}

/// Checks a signal against ADT(n0, na_num/na_den) (switch s_k = σ_k ≠ σ_{k−1}).
pub fn signal_admissible(signal: &[usize], n0: u32, na_num: u32, na_den: u32) -> bool {
    admissible(&switches(signal), n0, na_num, na_den)
}

/// Whether the run's switching signal is admissible and how deep its states sit in the
/// basins: the worst `V_p(z_k)/c_p` over all states and basins.
pub fn check_run(
    run: &LeaderRun,
    basins: &[Ellipse],
    n0: u32,
    na_num: u32,
    na_den: u32,
) -> RunCheck {
    let signal = run.signal();
    let s = switches(&signal);
    let mut worst = (f64::NEG_INFINITY, 0, 0);
    for (k, z) in run.states().into_iter().enumerate() {
        for (p, e) in basins.iter().enumerate() {
            let r = e.value(z) / e.level;
            let r = if r.is_nan() { f64::INFINITY } else { r };
            if r > worst.0 {
                worst = (r, k, p);
            }
        }
    }
    RunCheck {
        admissible: admissible(&s, n0, na_num, na_den),
        switches: s.iter().filter(|&&x| x).count(),
        worst_ratio: worst.0,
        worst_state: worst.1,
        worst_basin: worst.2,
    }
}

/// Line styles of the strategies, in the order given: stroke colour, width, dash pattern
/// (solid, dashed, dotted), so that colour can keep meaning the active gait.
const RUN_STYLES: [(&str, f64, &str); 3] = [
    ("#000000", 2.4, ""),
    ("#666666", 2.0, "9,5"),
    ("#000000", 2.6, "0.1,5"),
];
/// The same per-primitive colours as the Fig.-4 figure (`sim::svg`).
const GAIT_COLORS: [&str; 3] = ["#d62728", "#1f77b4", "#2ca02c"];
const GAIT_NAMES: [&str; 3] = ["G0 (right)", "G1 (straight)", "G2 (left)"];
/// The leader's path: a light orange band; its position at each stride start: dark dots.
const LEADER_BAND: &str = "#f4a460";
const LEADER_DOT: &str = "#8b4500";

use crate::sim::svg::{escape, nice_ticks};

fn style_attrs(i: usize) -> String {
    let (c, w, dash) = RUN_STYLES[i % RUN_STYLES.len()];
    let mut a = format!(r#"stroke="{c}" stroke-width="{w}""#);
    if !dash.is_empty() {
        let _ = write!(a, r#" stroke-dasharray="{dash}" stroke-linecap="round""#);
    }
    a
}

fn cross(x: f64, y: f64, size: f64) -> String {
    let h = size / 2.0;
    format!(
        r#"<path d="M{:.1},{:.1} l{size},{size} m-{size},0 l{size},-{size}" stroke="black" stroke-width="3"/>"#,
        x - h,
        y - h
    )
}

/// Screen points `x,y`, dropping those within half a pixel of the last one kept.
fn thin(points: impl Iterator<Item = (f64, f64)>) -> Vec<String> {
    let mut last = (f64::NAN, f64::NAN);
    let mut out = Vec::new();
    for (x, y) in points {
        let gap = (x - last.0).hypot(y - last.1);
        if gap.is_nan() || gap >= 0.5 {
            out.push(format!("{x:.1},{y:.1}"));
            last = (x, y);
        }
    }
    out
}

/// A legend of `<g class="entry">` groups (sample, then text), stacked downwards.
struct Legend {
    body: String,
    y: f64,
}

impl Legend {
    fn entry(&mut self, sample: &str, label: &str, note: Option<&str>) {
        let _ = write!(
            self.body,
            r#"<g class="entry" transform="translate(0,{:.0})">{sample}<text x="32" y="4">{}</text>"#,
            self.y,
            escape(label)
        );
        for (i, n) in note.unwrap_or_default().lines().enumerate() {
            let _ = write!(
                self.body,
                r##"<text x="32" y="{}" font-size="11" fill="#444444">{}</text>"##,
                19 + 14 * i,
                escape(n)
            );
            self.y += 14.0;
        }
        self.body.push_str("</g>\n");
        self.y += 19.0;
    }
}

/// One strategy of the top view: its name, its run, and the stride it fell at (if it did).
pub struct TopViewRun<'a> {
    pub name: &'a str,
    pub run: &'a LeaderRun,
    pub fell_at: Option<usize>,
}

/// [`top_view_svg`] for runs that did not fall.
pub fn path_svg(runs: &[(&str, &LeaderRun)], title: &str) -> String {
    let runs: Vec<TopViewRun> = runs
        .iter()
        .map(|(name, run)| TopViewRun {
            name,
            run,
            fell_at: None,
        })
        .collect();
    top_view_svg(&runs, title)
}

/// Top view (x forward, y left, equal scales, metres): the leader's path as a light band with
/// its position at each stride start as dots, each strategy's pelvis path as one polyline in its
/// own line style (solid, dashed, dotted), stance feet as small grey squares, the start of each
/// stride as a dot coloured by the active gait (G0 red, G1 blue, G2 green), a labelled cross
/// where a run fell, and a legend right of the plot area.
pub fn top_view_svg(runs: &[TopViewRun], title: &str) -> String {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let mut grow = |p: [f64; 2]| {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    };
    for t in runs {
        for p in &t.run.path {
            grow(p.pelvis);
            grow(p.leader);
        }
        for f in &t.run.feet {
            grow(*f);
        }
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    let span = (x1 - x0).max(y1 - y0).max(0.5);
    let pad = 0.06 * span;
    let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    let (ml, mt, side) = (70.0_f64, 50.0_f64, 560.0_f64);
    let scale = side / (x1 - x0).max(y1 - y0);
    let (pw, ph) = (scale * (x1 - x0), scale * (y1 - y0));
    let lx = ml + pw + 24.0;
    let w = lx + 350.0;
    let h = (mt + ph + 56.0).max(mt + 60.0 + 34.0 * runs.len() as f64 + 19.0 * 7.0);
    let sx = |x: f64| ml + (x - x0) * scale;
    let sy = |y: f64| mt + ph - (y - y0) * scale;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="13">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="28" text-anchor="middle" font-size="15">{}</text>"#,
        ml + pw / 2.0,
        escape(title)
    );
    // Grid and nice ticks, the same step on both axes.
    // About 8 ticks on the shorter axis, at most about 20 on the longer one.
    let raw = ((x1 - x0).min(y1 - y0) / 8.0).max((x1 - x0).max(y1 - y0) / 20.0);
    let (t, decimals) = nice_ticks(0.0, 10.0 * raw, 10);
    let tick = t.get(1).copied().unwrap_or(1.0);
    let label = |v: f64| {
        let t = format!("{v:.decimals$}");
        if t.starts_with('-') && t[1..].chars().all(|c| c == '0' || c == '.') {
            t[1..].to_string()
        } else {
            t
        }
    };
    let mut gx = (x0 / tick).ceil() * tick;
    while gx <= x1 {
        let _ = writeln!(
            s,
            r##"<line x1="{0:.1}" y1="{1:.1}" x2="{0:.1}" y2="{2:.1}" stroke="#e4e4e4"/><text class="tick" x="{0:.1}" y="{3:.1}" text-anchor="middle">{4}</text>"##,
            sx(gx),
            mt,
            mt + ph,
            mt + ph + 17.0,
            label(gx)
        );
        gx += tick;
    }
    let mut gy = (y0 / tick).ceil() * tick;
    while gy <= y1 {
        let _ = writeln!(
            s,
            r##"<line x1="{0:.1}" y1="{1:.1}" x2="{2:.1}" y2="{1:.1}" stroke="#e4e4e4"/><text class="tick" x="{3:.1}" y="{4:.1}" text-anchor="end">{5}</text>"##,
            ml,
            sy(gy),
            ml + pw,
            ml - 7.0,
            sy(gy) + 4.0,
            label(gy)
        );
        gy += tick;
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">x [m]</text>"#,
        ml + pw / 2.0,
        mt + ph + 40.0
    );
    let yl = mt + ph / 2.0;
    let _ = writeln!(
        s,
        r#"<text x="18" y="{yl:.1}" text-anchor="middle" transform="rotate(-90 18 {yl:.1})">y [m]</text>"#
    );
    // Leader's path (of the longest run; all runs of one figure share it) and its position at
    // each stride start.
    if let Some(t) = runs.iter().max_by_key(|t| t.run.path.len()) {
        let pts = thin(
            t.run
                .path
                .iter()
                .map(|p| (sx(p.leader[0]), sy(p.leader[1]))),
        );
        let _ = writeln!(
            s,
            r#"<path class="leader" d="M{}" fill="none" stroke="{LEADER_BAND}" stroke-width="8" stroke-opacity="0.55" stroke-linecap="round"/>"#,
            pts.join(" L")
        );
        let mut k = usize::MAX;
        for p in &t.run.path {
            if p.stride != k {
                k = p.stride;
                let _ = writeln!(
                    s,
                    r#"<circle class="leader-stride" cx="{:.1}" cy="{:.1}" r="2.2" fill="{LEADER_DOT}"/>"#,
                    sx(p.leader[0]),
                    sy(p.leader[1])
                );
            }
        }
    }
    for t in runs {
        for f in &t.run.feet {
            let _ = writeln!(
                s,
                r##"<rect x="{:.1}" y="{:.1}" width="4" height="4" fill="#888888" fill-opacity="0.5"/>"##,
                sx(f[0]) - 2.0,
                sy(f[1]) - 2.0
            );
        }
    }
    for (i, t) in runs.iter().enumerate() {
        let pts = thin(
            t.run
                .path
                .iter()
                .map(|p| (sx(p.pelvis[0]), sy(p.pelvis[1]))),
        );
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" {}/>"#,
            pts.join(" "),
            style_attrs(i)
        );
    }
    for t in runs {
        let mut k = usize::MAX;
        for p in &t.run.path {
            if p.stride != k {
                k = p.stride;
                let g = t.run.strides[k].gait;
                let _ = writeln!(
                    s,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="{}"/>"#,
                    sx(p.pelvis[0]),
                    sy(p.pelvis[1]),
                    GAIT_COLORS[g % GAIT_COLORS.len()]
                );
            }
        }
    }
    let mut falls = 0;
    for t in runs {
        let (Some(k), Some(last)) = (t.fell_at, t.run.path.last()) else {
            continue;
        };
        falls += 1;
        let (x, y) = (sx(last.pelvis[0]), sy(last.pelvis[1]));
        let right = x < ml + pw - 150.0;
        let _ = writeln!(
            s,
            r#"<g class="fall">{}<text x="{:.1}" y="{:.1}" text-anchor="{}" font-weight="bold">{} falls (stride {k})</text></g>"#,
            cross(x, y, 14.0),
            if right { x + 12.0 } else { x - 12.0 },
            y + 24.0,
            if right { "start" } else { "end" },
            escape(t.name)
        );
    }
    let _ = writeln!(
        s,
        r#"<rect id="plot-area" x="{ml}" y="{mt}" width="{pw:.1}" height="{ph:.1}" fill="none" stroke="black"/>"#
    );
    // Legend.
    let mut lg = Legend {
        body: String::new(),
        y: 0.0,
    };
    for (i, t) in runs.iter().enumerate() {
        let same = runs[..i]
            .iter()
            .find(|u| u.run.path == t.run.path)
            .map(|u| format!("\nsame path as {}", u.name))
            .unwrap_or_default();
        lg.entry(
            &format!(r#"<line x1="0" y1="0" x2="26" y2="0" {}/>"#, style_attrs(i)),
            t.name,
            Some(&format!(
                "final lateral error {:+.3} m, peak force {:.2} N{same}",
                t.run.final_lateral_error, t.run.peak_force
            )),
        );
    }
    lg.entry(
        &format!(
            r#"<line x1="0" y1="0" x2="26" y2="0" stroke="{LEADER_BAND}" stroke-width="8" stroke-opacity="0.55"/>"#
        ),
        "leader's path",
        None,
    );
    lg.entry(
        &format!(r#"<circle cx="13" cy="0" r="2.2" fill="{LEADER_DOT}"/>"#),
        "leader at each stride start",
        None,
    );
    for (g, name) in GAIT_NAMES.iter().enumerate() {
        lg.entry(
            &format!(
                r#"<circle cx="13" cy="0" r="3" fill="{}"/>"#,
                GAIT_COLORS[g]
            ),
            &format!("stride start, {name} active"),
            None,
        );
    }
    lg.entry(
        r##"<rect x="11" y="-2" width="4" height="4" fill="#888888" fill-opacity="0.5"/>"##,
        "stance foot (one per step)",
        None,
    );
    if falls > 0 {
        lg.entry(&cross(13.0, 0.0, 12.0), "fall (last pelvis position)", None);
    }
    let _ = writeln!(
        s,
        "<g id=\"legend\" transform=\"translate({lx:.1},{:.1})\" font-size=\"12\">\n{}</g>",
        mt + 8.0,
        lg.body
    );
    s.push_str("</svg>\n");
    s
}

/// [`signals_svg`] with one panel.
pub fn signal_svg(run: &LeaderRun, title: &str) -> String {
    signals_svg(&[("σ(k)", run)], title)
}

/// The switching signals σ_k against the stride index k as step plots, one labelled panel per
/// run, stacked top to bottom in the order given.
pub fn signals_svg(rows: &[(&str, &LeaderRun)], title: &str) -> String {
    let n = rows
        .iter()
        .map(|(_, r)| r.strides.len())
        .max()
        .unwrap_or(0)
        .max(1) as f64;
    let (w, ml, mr, mt, ph, gap) = (660.0_f64, 56.0, 20.0, 40.0, 110.0_f64, 42.0);
    let h = mt + rows.len() as f64 * (ph + gap) + 30.0;
    let sx = |k: f64| ml + k / n * (w - ml - mr);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="13">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        w / 2.0,
        escape(title)
    );
    let (ticks, _) = nice_ticks(0.0, n, 8);
    for (i, (name, run)) in rows.iter().enumerate() {
        let top = mt + gap - 14.0 + i as f64 * (ph + gap);
        let sy = |g: f64| top + ph - 10.0 - g / 2.0 * (ph - 20.0);
        let sig = run.signal();
        let _ = writeln!(
            s,
            r#"<text class="panel-label" x="{ml}" y="{:.1}" font-weight="bold">{}<tspan font-weight="normal" dx="6">({} switches)</tspan></text>"#,
            top - 6.0,
            escape(name),
            run.switch_count()
        );
        let _ = writeln!(
            s,
            r#"<rect x="{ml}" y="{top:.1}" width="{}" height="{ph}" fill="none" stroke="black"/>"#,
            w - ml - mr
        );
        for (g, c) in GAIT_COLORS.iter().enumerate() {
            let _ = writeln!(
                s,
                r##"<line x1="{ml}" y1="{0:.1}" x2="{1}" y2="{0:.1}" stroke="#e4e4e4"/><text x="{2:.1}" y="{3:.1}" text-anchor="end" fill="{c}">G{g}</text>"##,
                sy(g as f64),
                w - mr,
                ml - 6.0,
                sy(g as f64) + 4.0
            );
        }
        let mut pts = Vec::new();
        for (k, &g) in sig.iter().enumerate() {
            pts.push(format!("{:.1},{:.1}", sx(k as f64), sy(g as f64)));
            pts.push(format!("{:.1},{:.1}", sx(k as f64 + 1.0), sy(g as f64)));
        }
        let _ = writeln!(
            s,
            r##"<polyline points="{}" fill="none" stroke="#222222" stroke-width="2"/>"##,
            pts.join(" ")
        );
        for &k in &ticks {
            let _ = writeln!(
                s,
                r#"<text class="tick" x="{:.1}" y="{:.1}" text-anchor="middle" font-size="11">{k}</text>"#,
                sx(k),
                top + ph + 14.0
            );
        }
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">stride k</text>"#,
        w / 2.0,
        h - 10.0
    );
    s.push_str("</svg>\n");
    s
}

/// Whether a leader run is covered by a certificate's force class.
#[derive(Clone, Debug, PartialEq)]
pub enum ForceVerdict {
    /// Every stride's peak |F(t)| is within the force bound F̄ (the certificate's claim covers
    /// the run, given its empirical fit residual and force gain).
    Certified { peak: f64, bound: f64 },
    /// Some stride's peak force exceeds F̄ (or the certificate states none): the run is only
    /// observed; `first_stride` is the first stride over.
    Observed {
        peak: f64,
        bound: Option<f64>,
        first_stride: Option<usize>,
    },
}

impl ForceVerdict {
    pub fn certified(&self) -> bool {
        matches!(self, ForceVerdict::Certified { .. })
    }
}

/// Each stride's peak force (the largest |F| at the integrator's accepted steps and their
/// midpoints) against the certificate's force bound.
pub fn force_verdict(run: &LeaderRun, bound: Option<f64>) -> ForceVerdict {
    let peak = run.strides.iter().map(|s| s.peak_force).fold(0.0, f64::max);
    match bound {
        Some(b) => match run.strides.iter().position(|s| s.peak_force > b) {
            None => ForceVerdict::Certified { peak, bound: b },
            Some(k) => ForceVerdict::Observed {
                peak,
                bound: Some(b),
                first_stride: Some(k),
            },
        },
        None => ForceVerdict::Observed {
            peak,
            bound: None,
            first_stride: None,
        },
    }
}
