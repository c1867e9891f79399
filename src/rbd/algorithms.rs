//! Recursive algorithms over the tree, generic over the scalar `T` (f64, dual numbers, …).
//!
//! Everything is computed in world coordinates at the world origin (see [`super::spatial`]):
//! after forward kinematics each body `i` has rotation `R_i`, origin `p_i`, joint motion
//! subspace `S_i = (z_i, p_i × z_i)` with `z_i = R_i a_i`, and world inertia `I_i`.
//!
//! * RNEA (Featherstone Table 5.1, world-frame form):
//!   `v_i = v_λ(i) + S_i q̇_i`, `a_i = a_λ(i) + S_i q̈_i + v_i × S_i q̇_i` (because `Ṡ_i = v_i × S_i`,
//!   `S_i` being fixed in body `i`), with `a_root = −g` (gravity as a fictitious upward
//!   acceleration of the base); `f_i = I_i a_i + v_i ×* I_i v_i`; then from the leaves
//!   `τ_i = S_iᵀ f_i`, `f_λ(i) += f_i`.
//! * CRBA (Table 6.2): composite inertias `I^c_i = I_i + Σ_children I^c_j` (plain sums in one
//!   frame); `F_i = I^c_i S_i`, `D_ii = S_iᵀ F_i`, `D_ij = D_ji = S_jᵀ F_i` for every ancestor
//!   `j` of `i`; all other entries vanish.
//! * Coriolis matrix (Echeandia & Wensing 2021, body-level factorisation): with
//!   `B_i(v) x = ½ (v ×* I_i x − I_i (v × x) + x ×* I_i v)`, which satisfies `B_i(v) v = v ×* I_i v`
//!   and `İ_i − 2 B_i = −(I_i v)×̄*` skew, `C = Σ_i J_iᵀ (I_i J̇_i + B_i(v_i) J_i)` where
//!   `J_i` has columns `S_j` (`j` ancestor-or-self of `i`) and `J̇_i` columns `v_j × S_j`.
//!   Then `C q̇ = bias − G` and `Ḋ − 2C = Σ (J̇ᵀ I J − Jᵀ I J̇) + Jᵀ(İ − 2B)J` is skew.
//!
//! No heap allocation happens in these functions: all per-body storage lives in
//! [`Workspace`] and outputs are written into caller-provided matrices.

use super::model::Model;
use super::spatial::{Force, Inertia, Motion};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix3xX, RealField, Vector3};

#[inline]
fn c<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert(x)
}

#[inline]
fn c3<T: RealField + Copy>(v: &Vector3<f64>) -> Vector3<T> {
    Vector3::new(c(v.x), c(v.y), c(v.z))
}

#[inline]
fn c33<T: RealField + Copy>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(c)
}

/// Preallocated per-body storage for one model. Create once with [`Workspace::new`] and
/// reuse; all algorithms overwrite what they need.
#[derive(Clone, Debug)]
pub struct Workspace<T: RealField + Copy> {
    n: usize,
    /// World rotation and origin of each body frame.
    rot: Vec<Matrix3<T>>,
    pos: Vec<Vector3<T>>,
    /// Joint motion subspace in world coordinates.
    s: Vec<Motion<T>>,
    /// World inertia of each body and composite (subtree) inertia.
    inertia: Vec<Inertia<T>>,
    comp: Vec<Inertia<T>>,
    /// Body velocity and acceleration, body force.
    v: Vec<Motion<T>>,
    a: Vec<Motion<T>>,
    f: Vec<Force<T>>,
}

impl<T: RealField + Copy> Workspace<T> {
    /// Storage sized for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Workspace {
            n,
            rot: vec![Matrix3::identity(); n],
            pos: vec![Vector3::zeros(); n],
            s: vec![Motion::zero(); n],
            inertia: vec![Inertia::zero(); n],
            comp: vec![Inertia::zero(); n],
            v: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            f: vec![Force::zero(); n],
        }
    }
    /// World motion subspace (axis twist) of joint `i`, valid after forward kinematics.
    pub fn motion_subspace(&self, i: usize) -> Motion<T> {
        self.s[i]
    }
    /// World spatial inertia of body `i` about the world origin, valid after forward
    /// kinematics.
    pub fn world_inertia(&self, i: usize) -> Inertia<T> {
        self.inertia[i]
    }
    /// Spatial velocity of body `i` after [`rnea`], [`bias`], [`point_velocity`] and the
    /// other velocity-dependent functions.
    pub fn body_velocity(&self, i: usize) -> Motion<T> {
        self.v[i]
    }
}

fn check<T: RealField + Copy>(m: &Model, ws: &Workspace<T>, v: &DVector<T>, what: &str) {
    assert_eq!(ws.n, m.dof(), "workspace built for another model");
    assert_eq!(
        v.len(),
        m.dof(),
        "{what} has length {} ≠ dof {}",
        v.len(),
        m.dof()
    );
}

/// Forward kinematics: world pose, axis twist and world inertia of every body.
///
/// `R_i = R_λ(i) · E_i · Rot(a_i, q_i)` and `p_i = p_λ(i) + R_λ(i) r_i`, where `(E_i, r_i)` is
/// the joint origin in the parent frame and `E_i Rot(a, q) = E_i + sin q · E_i[a]× +
/// (1 − cos q) · E_i[a]×²` (Rodrigues). The root link frame is the world frame.
pub fn forward_kinematics<T: RealField + Copy>(m: &Model, q: &DVector<T>, ws: &mut Workspace<T>) {
    check(m, ws, q, "q");
    for (i, b) in m.bodies.iter().enumerate() {
        let (s, co) = q[i].sin_cos();
        let local = c33::<T>(&b.e_tree) + c33::<T>(&b.ek) * s + c33::<T>(&b.ek2) * (T::one() - co);
        let (r, p) = match b.parent {
            Some(k) => (
                ws.rot[k] * local,
                ws.pos[k] + ws.rot[k] * c3::<T>(&b.r_tree),
            ),
            None => (local, c3::<T>(&b.r_tree)),
        };
        let z = r * c3::<T>(&b.axis);
        ws.rot[i] = r;
        ws.pos[i] = p;
        ws.s[i] = Motion {
            ang: z,
            lin: p.cross(&z),
        };
        ws.inertia[i] = if b.mass == 0.0 && b.inertia_com == Matrix3::zeros() {
            Inertia::zero()
        } else {
            let cw = p + r * c3::<T>(&b.com);
            let icw = r * c33::<T>(&b.inertia_com) * r.transpose();
            Inertia::from_com(c(b.mass), &cw, &icw)
        };
    }
}

/// World rotation of body `i`'s frame (after [`forward_kinematics`]).
pub fn body_rotation<T: RealField + Copy>(ws: &Workspace<T>, i: usize) -> Matrix3<T> {
    ws.rot[i]
}

/// World position of body `i`'s frame origin (after [`forward_kinematics`]).
pub fn body_origin<T: RealField + Copy>(ws: &Workspace<T>, i: usize) -> Vector3<T> {
    ws.pos[i]
}

/// Composite inertias `I^c_i` (sum over the subtree of `i`), from the leaves up.
fn composite<T: RealField + Copy>(m: &Model, ws: &mut Workspace<T>) {
    ws.comp.copy_from_slice(&ws.inertia);
    for i in (0..m.dof()).rev() {
        if let Some(p) = m.bodies[i].parent {
            let ci = ws.comp[i];
            ws.comp[p].add_assign(&ci);
        }
    }
}

/// Joint-space inertia matrix `D(q)` by the composite-rigid-body algorithm.
pub fn mass_matrix<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    ws: &mut Workspace<T>,
    out: &mut DMatrix<T>,
) {
    forward_kinematics(m, q, ws);
    crba_after_fk(m, ws, out);
}

fn crba_after_fk<T: RealField + Copy>(m: &Model, ws: &mut Workspace<T>, out: &mut DMatrix<T>) {
    let n = m.dof();
    assert_eq!(out.shape(), (n, n), "mass matrix output must be n×n");
    out.fill(T::zero());
    composite(m, ws);
    for i in 0..n {
        let f = ws.comp[i].mul(&ws.s[i]);
        out[(i, i)] = ws.s[i].dot(&f);
        let mut j = m.bodies[i].parent;
        while let Some(k) = j {
            let d = ws.s[k].dot(&f);
            out[(i, k)] = d;
            out[(k, i)] = d;
            j = m.bodies[k].parent;
        }
    }
}

/// Velocities and velocity-product accelerations (plus `a_root`, plus `S q̈` when given),
/// after forward kinematics.
fn forward_pass<T: RealField + Copy>(
    m: &Model,
    qd: &DVector<T>,
    qdd: Option<&DVector<T>>,
    a_root: Motion<T>,
    ws: &mut Workspace<T>,
) {
    for (i, b) in m.bodies.iter().enumerate() {
        let sqd = ws.s[i].scale(qd[i]);
        let (vp, ap) = match b.parent {
            Some(k) => (ws.v[k], ws.a[k]),
            None => (Motion::zero(), a_root),
        };
        let v = vp.add(&sqd);
        let mut a = ap.add(&v.cross_motion(&sqd));
        if let Some(qdd) = qdd {
            a = a.add(&ws.s[i].scale(qdd[i]));
        }
        ws.v[i] = v;
        ws.a[i] = a;
    }
}

fn gravity_accel<T: RealField + Copy>(m: &Model) -> Motion<T> {
    Motion {
        ang: Vector3::zeros(),
        lin: -c3::<T>(&m.gravity),
    }
}

/// Backward pass of RNEA: body forces, joint torques.
fn backward_pass<T: RealField + Copy>(m: &Model, ws: &mut Workspace<T>, out: &mut DVector<T>) {
    let n = m.dof();
    assert_eq!(out.len(), n, "torque output must have length n");
    for i in 0..n {
        let iv = ws.inertia[i].mul(&ws.v[i]);
        let ia = ws.inertia[i].mul(&ws.a[i]);
        ws.f[i] = ia.add(&ws.v[i].cross_force(&iv));
    }
    for i in (0..n).rev() {
        out[i] = ws.s[i].dot(&ws.f[i]);
        if let Some(p) = m.bodies[i].parent {
            let fi = ws.f[i];
            ws.f[p] = ws.f[p].add(&fi);
        }
    }
}

/// Inverse dynamics by the recursive Newton–Euler algorithm:
/// `τ = D(q) q̈ + C(q, q̇) q̇ + G(q)`, gravity included.
pub fn rnea<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    qdd: &DVector<T>,
    ws: &mut Workspace<T>,
    out: &mut DVector<T>,
) {
    check(m, ws, qd, "qd");
    check(m, ws, qdd, "qdd");
    forward_kinematics(m, q, ws);
    forward_pass(m, qd, Some(qdd), gravity_accel(m), ws);
    backward_pass(m, ws, out);
}

/// `C(q, q̇) q̇ + G(q)`: RNEA with `q̈ = 0`.
pub fn bias<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    ws: &mut Workspace<T>,
    out: &mut DVector<T>,
) {
    check(m, ws, qd, "qd");
    forward_kinematics(m, q, ws);
    forward_pass(m, qd, None, gravity_accel(m), ws);
    backward_pass(m, ws, out);
}

/// `D(q)` and `C(q, q̇) q̇ + G(q)` sharing one forward-kinematics pass.
pub fn mass_matrix_and_bias<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    ws: &mut Workspace<T>,
    d_out: &mut DMatrix<T>,
    bias_out: &mut DVector<T>,
) {
    check(m, ws, qd, "qd");
    forward_kinematics(m, q, ws);
    crba_after_fk(m, ws, d_out);
    forward_pass(m, qd, None, gravity_accel(m), ws);
    backward_pass(m, ws, bias_out);
}

/// `G(q) = ∂V/∂q`, the torque that holds the robot still against gravity (RNEA with
/// `q̇ = q̈ = 0`). The generalised gravity *force* on the robot is `−G`.
pub fn gravity_torques<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    ws: &mut Workspace<T>,
    out: &mut DVector<T>,
) {
    forward_kinematics(m, q, ws);
    let n = m.dof();
    for i in 0..n {
        ws.v[i] = Motion::zero();
        ws.a[i] = gravity_accel(m);
    }
    backward_pass(m, ws, out);
}

/// World position of the point `p_local` (body-`body` frame coordinates).
pub fn point_position<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    body: usize,
    p_local: &Vector3<f64>,
    ws: &mut Workspace<T>,
) -> Vector3<T> {
    forward_kinematics(m, q, ws);
    ws.pos[body] + ws.rot[body] * c3::<T>(p_local)
}

/// World linear-velocity Jacobian (3×n) of a body point: column `j` is `z_j × (p − p_j)`
/// for `j` ancestor-or-self of `body` (`= S_j,lin + S_j,ang × p`), zero otherwise.
pub fn point_jacobian<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    body: usize,
    p_local: &Vector3<f64>,
    ws: &mut Workspace<T>,
    out: &mut Matrix3xX<T>,
) {
    assert_eq!(out.ncols(), m.dof(), "Jacobian output must be 3×n");
    let p = point_position(m, q, body, p_local, ws);
    out.fill(T::zero());
    let mut j = Some(body);
    while let Some(k) = j {
        out.set_column(k, &ws.s[k].point_velocity(&p));
        j = m.bodies[k].parent;
    }
}

/// World velocity of a body point.
pub fn point_velocity<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    body: usize,
    p_local: &Vector3<f64>,
    ws: &mut Workspace<T>,
) -> Vector3<T> {
    check(m, ws, qd, "qd");
    let p = point_position(m, q, body, p_local, ws);
    forward_pass(m, qd, None, Motion::zero(), ws);
    ws.v[body].point_velocity(&p)
}

/// Classical acceleration of a world point `p` of a body with twist `v` and spatial
/// acceleration `a`: `a_O + α × p + ω × (v_O + ω × p)`.
#[inline]
fn point_accel<T: RealField + Copy>(v: &Motion<T>, a: &Motion<T>, p: &Vector3<T>) -> Vector3<T> {
    a.point_velocity(p) + v.ang.cross(&v.point_velocity(p))
}

/// `J̇(q, q̇) q̇` of a body point in the world frame: the point's acceleration at `q̈ = 0`
/// without gravity.
pub fn point_jdot_qd<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    body: usize,
    p_local: &Vector3<f64>,
    ws: &mut Workspace<T>,
) -> Vector3<T> {
    check(m, ws, qd, "qd");
    let p = point_position(m, q, body, p_local, ws);
    forward_pass(m, qd, None, Motion::zero(), ws);
    point_accel(&ws.v[body], &ws.a[body], &p)
}

/// World centre of mass of the whole robot (moving bodies).
pub fn com<T: RealField + Copy>(m: &Model, q: &DVector<T>, ws: &mut Workspace<T>) -> Vector3<T> {
    forward_kinematics(m, q, ws);
    let mut h = Vector3::zeros();
    for i in 0..m.dof() {
        h += ws.inertia[i].h;
    }
    h / c::<T>(m.total_mass)
}

/// CoM Jacobian (3×n). Column `j` is `(M_j S_j,lin + S_j,ang × h_j) / M`, where `M_j` and
/// `h_j` are the mass and first moment of the subtree of `j`.
pub fn com_jacobian<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    ws: &mut Workspace<T>,
    out: &mut Matrix3xX<T>,
) {
    assert_eq!(out.ncols(), m.dof(), "Jacobian output must be 3×n");
    forward_kinematics(m, q, ws);
    composite(m, ws);
    let inv_m = T::one() / c::<T>(m.total_mass);
    for j in 0..m.dof() {
        let s = &ws.s[j];
        let col = (s.lin * ws.comp[j].m + s.ang.cross(&ws.comp[j].h)) * inv_m;
        out.set_column(j, &col);
    }
}

/// CoM velocity `J_com q̇`.
pub fn com_velocity<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    ws: &mut Workspace<T>,
) -> Vector3<T> {
    check(m, ws, qd, "qd");
    forward_kinematics(m, q, ws);
    forward_pass(m, qd, None, Motion::zero(), ws);
    let mut p = Vector3::zeros();
    for i in 0..m.dof() {
        p += ws.inertia[i].mul(&ws.v[i]).lin;
    }
    p / c::<T>(m.total_mass)
}

/// `J̇_com q̇`: the mass-weighted mean of the body CoM accelerations at `q̈ = 0`, no gravity.
pub fn com_jdot_qd<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    ws: &mut Workspace<T>,
) -> Vector3<T> {
    check(m, ws, qd, "qd");
    forward_kinematics(m, q, ws);
    forward_pass(m, qd, None, Motion::zero(), ws);
    let mut acc = Vector3::zeros();
    for (i, b) in m.bodies.iter().enumerate() {
        if b.mass == 0.0 {
            continue;
        }
        let mi = c::<T>(b.mass);
        let ci = ws.inertia[i].h / mi;
        acc += point_accel(&ws.v[i], &ws.a[i], &ci) * mi;
    }
    acc / c::<T>(m.total_mass)
}

/// Kinetic energy `½ Σ v_iᵀ I_i v_i` (= `½ q̇ᵀ D q̇`).
pub fn kinetic_energy<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    ws: &mut Workspace<T>,
) -> T {
    check(m, ws, qd, "qd");
    forward_kinematics(m, q, ws);
    forward_pass(m, qd, None, Motion::zero(), ws);
    let mut k = T::zero();
    for i in 0..m.dof() {
        k += ws.v[i].dot(&ws.inertia[i].mul(&ws.v[i]));
    }
    k * c::<T>(0.5)
}

/// Potential energy `V = −Σ m_i g · c_i` (zero with all CoMs at the height of the world
/// origin).
pub fn potential_energy<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    ws: &mut Workspace<T>,
) -> T {
    forward_kinematics(m, q, ws);
    let g = c3::<T>(&m.gravity);
    let mut v = T::zero();
    for i in 0..m.dof() {
        v -= g.dot(&ws.inertia[i].h);
    }
    v
}

/// Total angular momentum about the world point `point`: `L_P = L_O − P × p`, where
/// `(L_O, p) = Σ I_i v_i` is the total spatial momentum at the origin.
pub fn angular_momentum_about<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    point: &Vector3<T>,
    ws: &mut Workspace<T>,
) -> Vector3<T> {
    check(m, ws, qd, "qd");
    forward_kinematics(m, q, ws);
    forward_pass(m, qd, None, Motion::zero(), ws);
    let mut h = Force::zero();
    for i in 0..m.dof() {
        h = h.add(&ws.inertia[i].mul(&ws.v[i]));
    }
    h.ang - point.cross(&h.lin)
}

/// A Coriolis matrix `C(q, q̇)` with `C q̇ = bias − G` and `Ḋ − 2C` skew-symmetric (see the
/// module documentation for the factorisation). `O(n·d²)` for tree depth `d`.
pub fn coriolis_matrix<T: RealField + Copy>(
    m: &Model,
    q: &DVector<T>,
    qd: &DVector<T>,
    ws: &mut Workspace<T>,
    out: &mut DMatrix<T>,
) {
    let n = m.dof();
    check(m, ws, qd, "qd");
    assert_eq!(out.shape(), (n, n), "Coriolis output must be n×n");
    forward_kinematics(m, q, ws);
    forward_pass(m, qd, None, Motion::zero(), ws);
    out.fill(T::zero());
    let half = c::<T>(0.5);
    for i in 0..n {
        let inertia = ws.inertia[i];
        let vi = ws.v[i];
        let ivi = inertia.mul(&vi);
        let mut kk = Some(i);
        while let Some(k) = kk {
            let sk = ws.s[k];
            let sdot = ws.v[k].cross_motion(&sk);
            // F = I Ṡ_k + ½ (v ×* I S_k − I (v × S_k) + S_k ×* I v)
            let b = vi
                .cross_force(&inertia.mul(&sk))
                .add(&neg(&inertia.mul(&vi.cross_motion(&sk))))
                .add(&sk.cross_force(&ivi));
            let f = inertia.mul(&sdot).add(&Force {
                ang: b.ang * half,
                lin: b.lin * half,
            });
            let mut jj = Some(i);
            while let Some(j) = jj {
                out[(j, k)] += ws.s[j].dot(&f);
                jj = m.bodies[j].parent;
            }
            kk = m.bodies[k].parent;
        }
    }
}

#[inline]
fn neg<T: RealField + Copy>(f: &Force<T>) -> Force<T> {
    Force {
        ang: -f.ang,
        lin: -f.lin,
    }
}
