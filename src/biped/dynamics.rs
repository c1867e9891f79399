//! The closed-loop swing phase, two ways.
//!
//! **Zero dynamics (4 states).** On the constraint surface `q = (q1, θ, h(θ))`,
//! `q̇ = b₁ q̇1 + b₂ q̇2` with `b₁ = e₁`, `b₂ = e₂ + Σ_a h'_a e_a`, and
//! `q̈ = b₁ q̈1 + b₂ q̈2 + c`, `c = Σ_a h''_a q̇2² e_a`. The two passive rows of
//! `D q̈ + C q̇ + G = B u + J_Eᵀ F_e` carry no input (`B = [0; I₇]`), so
//! `[D b₁, D b₂]_{1:2} (q̈1, q̈2)ᵀ = −(RNEA(q, q̇, c) − J_Eᵀ F_e)_{1:2}`: one CRBA, one RNEA and
//! a 2×2 solve per evaluation, using the full model's `D` and bias restricted to the surface.
//!
//! **Full order (18 states).** The input–output linearising controller: with
//! `y = q_a − h(q2)`, `ÿ = L q̈ − h'' q̇2²`, `L = [0, −h', I₇]`, it solves
//! `[D −B; L 0] (q̈, u) = (J_Eᵀ F_e − C q̇ − G, v + h'' q̇2²)`, `v = −K_p y − K_d ẏ`,
//! so `ÿ = v` exactly; the controller knows `F_e` (the paper's `Γ_p(x, F_e)`).
//!
//! Both carry the same terminal events: swing-foot impact (falling through the ground after
//! mid-step; before mid-step it is a scuff), phase stall, negative normal force, a knee below
//! the ground, and overshoot of the phase.

use super::constraints::{ConstraintValue, Correction, NA, StepConstraints};
use super::model::{Biped, mirror};
use crate::ode::{Direction, System};
use crate::rbd::{self, Workspace};
use nalgebra::{DMatrix, DVector, Matrix3xX, SMatrix, SVector, Vector3};

/// Gravity magnitude (the URDF model's gravity is along −Z).
pub const GRAVITY: f64 = 9.81;
/// Below this phase rate (rad/s) the step is declared stalled.
pub const THETA_DOT_MIN: f64 = 0.02;
/// The impact event is armed from this phase on; a touchdown before it is a scuff.
pub const IMPACT_ARMED: f64 = 0.5;
/// Phase beyond which the swing foot is declared to have missed the ground.
pub const PHASE_MAX: f64 = 1.3;
/// Output-regulation gains of the full-order controller (natural frequency 20 rad/s,
/// critically damped): they only act on numerical drift, the linearisation is exact.
pub const KP: f64 = 400.0;
pub const KD: f64 = 40.0;

/// A horizontal force on the pelvis centre, in the world frame.
pub trait ExternalForce: Sync {
    /// Force `(F_x, F_y)` at absolute time `t`, given the pelvis position and velocity.
    fn force(&self, t: f64, pelvis: &Vector3<f64>, pelvis_velocity: &Vector3<f64>) -> [f64; 2];
    /// True when the force is identically zero (lets the dynamics skip `J_Eᵀ F`).
    fn is_zero(&self) -> bool {
        false
    }
    /// Where the force next jumps: the first absolute time `s > t` at which it may take a new
    /// value (it is continuous in time on `(t, s)`). `None` (the default): continuous from `t`
    /// on. The integrator ends its steps at these times (see [`crate::ode::System::next_breakpoint`]).
    fn next_switch(&self, _t: f64) -> Option<f64> {
        None
    }
}

/// A constant horizontal force (world frame); `[0, 0]` is no force.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConstantForce(pub [f64; 2]);

impl ExternalForce for ConstantForce {
    fn force(&self, _t: f64, _p: &Vector3<f64>, _v: &Vector3<f64>) -> [f64; 2] {
        self.0
    }
    fn is_zero(&self) -> bool {
        self.0 == [0.0, 0.0]
    }
}

/// Where a step's canonical coordinates sit in the world: mirrored or not, the stance
/// foot's position (in the step's coordinates), and the absolute time at the step's start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub mirrored: bool,
    pub foot: Vector3<f64>,
    pub t0: f64,
}

impl Frame {
    pub fn to_world(&self, v: &Vector3<f64>) -> Vector3<f64> {
        if self.mirrored { mirror(v) } else { *v }
    }
}

/// Everything a step's dynamics needs.
pub struct StepContext<'a> {
    pub biped: &'a Biped,
    pub constraints: &'a StepConstraints,
    pub correction: Correction,
    pub force: &'a dyn ExternalForce,
    pub frame: Frame,
}

impl StepContext<'_> {
    /// The integrator's breakpoint after ODE time `t` (time from the frame's `t0`): the last
    /// ODE time `b > t` whose absolute time `t0 + b` (as computed in floats) falls before the
    /// force's next switch, so that `b` is on the current piece and the float after it on the next.
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let t0 = self.frame.t0;
        let s = self.force.next_switch(t0 + t.next_up())?;
        let mut b = s - t0;
        // a few floats of rounding at most; give up (no breakpoint) if t0 dwarfs b
        for _ in 0..64 {
            if t0 + b >= s {
                b = b.next_down();
            } else if t0 + b.next_up() < s {
                b = b.next_up();
            } else {
                return (b > t).then_some(b);
            }
        }
        None
    }
}

/// The instantaneous closed-loop quantities at one state.
#[derive(Clone, Copy, Debug)]
pub struct Point {
    pub q: [f64; 9],
    pub qd: [f64; 9],
    pub qdd: [f64; 9],
    /// Actuator torques (q3 … q9).
    pub u: [f64; NA],
    /// Ground reaction force at the stance foot (step frame).
    pub grf: Vector3<f64>,
    /// External force (step frame).
    pub force: Vector3<f64>,
    pub foot_height: f64,
    pub knee_height: f64,
    pub s: f64,
    /// `|y|∞`, the virtual-constraint error (zero on the zero dynamics by construction).
    pub y_error: f64,
}

impl Point {
    fn bare(q: [f64; 9], qd: [f64; 9], qdd: [f64; 9], s: f64) -> Self {
        Point {
            q,
            qd,
            qdd,
            u: [0.0; NA],
            grf: Vector3::zeros(),
            force: Vector3::zeros(),
            foot_height: 0.0,
            knee_height: 0.0,
            s,
            y_error: 0.0,
        }
    }
}

/// Preallocated buffers: evaluations allocate nothing.
pub struct Buffers {
    ws: Workspace<f64>,
    d: DMatrix<f64>,
    q: DVector<f64>,
    qd: DVector<f64>,
    acc: DVector<f64>,
    tau: DVector<f64>,
    jac: Matrix3xX<f64>,
}

impl Buffers {
    pub fn new(biped: &Biped) -> Self {
        let n = biped.model.dof();
        Buffers {
            ws: Workspace::new(&biped.model),
            d: DMatrix::zeros(n, n),
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            acc: DVector::zeros(n),
            tau: DVector::zeros(n),
            jac: Matrix3xX::zeros(n),
        }
    }
}

impl Buffers {
    pub fn workspace(&mut self) -> &mut Workspace<f64> {
        &mut self.ws
    }
}

impl StepContext<'_> {
    /// `J_Eᵀ F` into `buf.tau`-free storage; returns the force (step frame) and its torque.
    fn external(&self, buf: &mut Buffers, t: f64) -> (Vector3<f64>, [f64; 9]) {
        let mut tau = [0.0; 9];
        if self.force.is_zero() {
            return (Vector3::zeros(), tau);
        }
        let b = self.biped;
        let p = rbd::point_position(&b.model, &buf.q, b.torso, &b.pelvis, &mut buf.ws);
        let v = rbd::point_velocity(&b.model, &buf.q, &buf.qd, b.torso, &b.pelvis, &mut buf.ws);
        let pw = self.frame.to_world(&(p + self.frame.foot));
        let vw = self.frame.to_world(&v);
        let [fx, fy] = self.force.force(t, &pw, &vw);
        let f = self.frame.to_world(&Vector3::new(fx, fy, 0.0));
        rbd::point_jacobian(
            &b.model,
            &buf.q,
            b.torso,
            &b.pelvis,
            &mut buf.ws,
            &mut buf.jac,
        );
        for (j, t) in tau.iter_mut().enumerate() {
            *t = buf.jac[(0, j)] * f.x + buf.jac[(1, j)] * f.y + buf.jac[(2, j)] * f.z;
        }
        (f, tau)
    }

    /// Zero-dynamics accelerations at `x = (q1, q2, q̇1, q̇2)`.
    pub fn zd_accel(
        &self,
        buf: &mut Buffers,
        t: f64,
        x: &[f64; 4],
        detail: bool,
    ) -> Result<Point, String> {
        let cv = self.constraints.eval(x[1], &self.correction);
        let (q, qd) = surface_state(x, &cv);
        buf.q.copy_from_slice(&q);
        buf.qd.copy_from_slice(&qd);
        let (force, tau_ext) = self.external(buf, t);
        let m = &self.biped.model;
        // one kinematics pass for D and the bias; RNEA(q, q̇, c) = D c + bias
        rbd::mass_matrix_and_bias(m, &buf.q, &buf.qd, &mut buf.ws, &mut buf.d, &mut buf.tau);
        let w2 = x[3] * x[3];
        for r in 0..2 {
            buf.tau[r] += (0..NA)
                .map(|a| buf.d[(r, 2 + a)] * cv.ddh[a] * w2)
                .sum::<f64>();
        }
        let d = &buf.d;
        let col2 = |r: usize| d[(r, 1)] + (0..NA).map(|a| d[(r, 2 + a)] * cv.dh[a]).sum::<f64>();
        let (a11, a12, a21, a22) = (d[(0, 0)], col2(0), d[(1, 0)], col2(1));
        let r1 = tau_ext[0] - buf.tau[0];
        let r2 = tau_ext[1] - buf.tau[1];
        let det = a11 * a22 - a12 * a21;
        if !det.is_finite() || det.abs() < 1e-12 * (a11 * a22).abs().max(1e-300) {
            return Err(format!("the zero dynamics are singular at θ = {:.4}", x[1]));
        }
        let qdd1 = (r1 * a22 - a12 * r2) / det;
        let qdd2 = (a11 * r2 - a21 * r1) / det;
        let mut qdd = [0.0; 9];
        qdd[0] = qdd1;
        qdd[1] = qdd2;
        for a in 0..NA {
            qdd[2 + a] = cv.dh[a] * qdd2 + cv.ddh[a] * x[3] * x[3];
        }
        Ok(if detail {
            self.finish(buf, q, qd, qdd, force, &tau_ext, cv.s, 0.0)
        } else {
            Point::bare(q, qd, qdd, cv.s)
        })
    }

    /// Full-order accelerations and torques at `x = (q, q̇)`.
    pub fn full_accel(
        &self,
        buf: &mut Buffers,
        t: f64,
        x: &[f64; 18],
        detail: bool,
    ) -> Result<Point, String> {
        let q: [f64; 9] = std::array::from_fn(|i| x[i]);
        let qd: [f64; 9] = std::array::from_fn(|i| x[9 + i]);
        let cv = self.constraints.eval(q[1], &self.correction);
        buf.q.copy_from_slice(&q);
        buf.qd.copy_from_slice(&qd);
        let (force, tau_ext) = self.external(buf, t);
        let m = &self.biped.model;
        rbd::mass_matrix_and_bias(m, &buf.q, &buf.qd, &mut buf.ws, &mut buf.d, &mut buf.tau);
        let mut a = SMatrix::<f64, 16, 16>::zeros();
        let mut rhs = SVector::<f64, 16>::zeros();
        for i in 0..9 {
            for j in 0..9 {
                a[(i, j)] = buf.d[(i, j)];
            }
            rhs[i] = tau_ext[i] - buf.tau[i];
        }
        let mut y_error = 0.0f64;
        for k in 0..NA {
            a[(2 + k, 9 + k)] = -1.0; // −B u
            a[(9 + k, 1)] = -cv.dh[k]; // L = [0, −h', I]
            a[(9 + k, 2 + k)] = 1.0;
            let y = q[2 + k] - cv.h[k];
            let yd = qd[2 + k] - cv.dh[k] * qd[1];
            y_error = y_error.max(y.abs());
            rhs[9 + k] = -KP * y - KD * yd + cv.ddh[k] * qd[1] * qd[1];
        }
        let sol = a
            .lu()
            .solve(&rhs)
            .ok_or_else(|| format!("the decoupling matrix is singular at θ = {:.4}", q[1]))?;
        let qdd: [f64; 9] = std::array::from_fn(|i| sol[i]);
        Ok(if detail {
            self.finish(buf, q, qd, qdd, force, &tau_ext, cv.s, y_error)
        } else {
            Point::bare(q, qd, qdd, cv.s)
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        buf: &mut Buffers,
        q: [f64; 9],
        qd: [f64; 9],
        qdd: [f64; 9],
        force: Vector3<f64>,
        tau_ext: &[f64; 9],
        s: f64,
        y_error: f64,
    ) -> Point {
        let b = self.biped;
        let m = &b.model;
        let foot = rbd::point_position(m, &buf.q, b.swing_tibia, &b.foot, &mut buf.ws);
        let knee_a = rbd::body_origin(&buf.ws, b.stance_femur);
        let knee_b = rbd::body_origin(&buf.ws, b.swing_tibia);
        buf.acc.copy_from_slice(&qdd);
        rbd::rnea(m, &buf.q, &buf.qd, &buf.acc, &mut buf.ws, &mut buf.tau);
        let u: [f64; NA] = std::array::from_fn(|a| buf.tau[2 + a] - tau_ext[2 + a]);
        rbd::com_jacobian(m, &buf.q, &mut buf.ws, &mut buf.jac);
        let jdqd = rbd::com_jdot_qd(m, &buf.q, &buf.qd, &mut buf.ws);
        let acc = &buf.jac * &buf.acc + jdqd;
        // m a_com = GRF + F_e + m g  ⇒  GRF = m (a_com + g ẑ) − F_e
        let grf = b.mass * (acc + Vector3::new(0.0, 0.0, GRAVITY)) - force;
        Point {
            q,
            qd,
            qdd,
            u,
            grf,
            force,
            foot_height: foot.z,
            knee_height: knee_a.z.min(knee_b.z),
            s,
            y_error,
        }
    }

    fn event_values(&self, p: &Point, g: &mut [f64]) {
        g[0] = p.foot_height;
        g[1] = p.qd[1] - THETA_DOT_MIN;
        g[2] = p.grf.z;
        g[3] = p.knee_height;
        g[4] = PHASE_MAX - p.s;
    }
}

/// Event indices.
pub const EV_FOOT: usize = 0;
pub const EV_STALL: usize = 1;
pub const EV_NORMAL: usize = 2;
pub const EV_KNEE: usize = 3;
pub const EV_PHASE: usize = 4;
const N_EVENTS: usize = 5;

/// The configuration and velocity on the constraint surface.
pub fn surface_state(x: &[f64; 4], cv: &ConstraintValue) -> ([f64; 9], [f64; 9]) {
    let mut q = [0.0; 9];
    let mut qd = [0.0; 9];
    q[0] = x[0];
    q[1] = x[1];
    qd[0] = x[2];
    qd[1] = x[3];
    for a in 0..NA {
        q[2 + a] = cv.h[a];
        qd[2 + a] = cv.dh[a] * x[3];
    }
    (q, qd)
}

/// The zero-dynamics ODE (`x = (q1, q2, q̇1, q̇2)`, time measured from the frame's `t0`).
pub struct ZeroDynamics<'a> {
    pub ctx: StepContext<'a>,
    pub buf: Buffers,
}

/// The full-order closed loop (`x = (q, q̇)`).
pub struct FullOrder<'a> {
    pub ctx: StepContext<'a>,
    pub buf: Buffers,
}

/// A closed loop as an ODE, with the full set of instantaneous quantities at a state.
pub trait ClosedLoop<const N: usize>: System<N, Error = String> {
    /// Accelerations, torques, forces and clearances at `x` (absolute time `t`).
    fn point(&mut self, t: f64, x: &[f64; N]) -> Result<Point, String>;
    fn buffers(&mut self) -> &mut Buffers;
}

impl ClosedLoop<4> for ZeroDynamics<'_> {
    fn point(&mut self, t: f64, x: &[f64; 4]) -> Result<Point, String> {
        self.ctx.zd_accel(&mut self.buf, t, x, true)
    }
    fn buffers(&mut self) -> &mut Buffers {
        &mut self.buf
    }
}

impl ClosedLoop<18> for FullOrder<'_> {
    fn point(&mut self, t: f64, x: &[f64; 18]) -> Result<Point, String> {
        self.ctx.full_accel(&mut self.buf, t, x, true)
    }
    fn buffers(&mut self) -> &mut Buffers {
        &mut self.buf
    }
}

impl System<4> for ZeroDynamics<'_> {
    type Error = String;
    fn rhs(&mut self, t: f64, y: &[f64; 4], dy: &mut [f64; 4]) -> Result<(), String> {
        let p = self
            .ctx
            .zd_accel(&mut self.buf, self.ctx.frame.t0 + t, y, false)?;
        *dy = [y[2], y[3], p.qdd[0], p.qdd[1]];
        Ok(())
    }
    fn n_events(&self) -> usize {
        N_EVENTS
    }
    fn events(&mut self, t: f64, y: &[f64; 4], g: &mut [f64]) -> Result<(), String> {
        let p = self
            .ctx
            .zd_accel(&mut self.buf, self.ctx.frame.t0 + t, y, true)?;
        self.ctx.event_values(&p, g);
        Ok(())
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.ctx.next_breakpoint(t)
    }
    fn direction(&self, _j: usize) -> Direction {
        Direction::Falling
    }
}

impl System<18> for FullOrder<'_> {
    type Error = String;
    fn rhs(&mut self, t: f64, y: &[f64; 18], dy: &mut [f64; 18]) -> Result<(), String> {
        let p = self
            .ctx
            .full_accel(&mut self.buf, self.ctx.frame.t0 + t, y, false)?;
        dy[..9].copy_from_slice(&y[9..]);
        dy[9..].copy_from_slice(&p.qdd);
        Ok(())
    }
    fn n_events(&self) -> usize {
        N_EVENTS
    }
    fn events(&mut self, t: f64, y: &[f64; 18], g: &mut [f64]) -> Result<(), String> {
        let p = self
            .ctx
            .full_accel(&mut self.buf, self.ctx.frame.t0 + t, y, true)?;
        self.ctx.event_values(&p, g);
        Ok(())
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.ctx.next_breakpoint(t)
    }
    fn direction(&self, _j: usize) -> Direction {
        Direction::Falling
    }
}
