//! Interval rigid-body dynamics, first piece: the joint-space inertia matrix `D([q])` over a
//! box of configurations (composite-rigid-body algorithm in world coordinates, the same
//! maths as [`crate::rbd::mass_matrix`], Featherstone ch. 6), evaluated in outward-rounded
//! interval arithmetic — naively ([`mass_matrix`]) and in the centred (mean-value) form
//! ([`mass_matrix_centred`]) with the derivatives `∂D/∂qⱼ([q])` from interval forward-mode
//! duals ([`IDual`]).
//!
//! This is the "dedicated interval path" of `proofs/validated-numerics.md` §8, item 1, kept
//! self-contained (small fixed 3-vectors and 3×3 matrices over the [`IScalar`] trait) until
//! an `RbdScalar` trait replaces the `RealField` bounds of `src/rbd`. The model's float
//! constants (joint frames, masses, inertias) are taken as exact.

use super::linalg::IMatrix;
use super::{Interval, IntervalError};
use crate::rbd::Model;
use nalgebra::{Matrix3, Vector3};
use std::ops::{Add, Mul, Sub};

/// The operations the interval CRBA needs: a ring with float constants, `sin`, `cos`.
/// Every implementation must be an enclosure: the result contains the exact operation
/// applied to every point of the operands.
pub trait IScalar: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    fn cst(x: f64) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
}

impl IScalar for Interval {
    fn cst(x: f64) -> Self {
        Interval::point(x)
    }
    fn sin(self) -> Self {
        Interval::sin(self)
    }
    fn cos(self) -> Self {
        Interval::cos(self)
    }
}

/// A first-order forward-mode dual number over intervals: `v` encloses the value and `d[j]`
/// the partial derivative `∂/∂xⱼ`, both over a box (the chain rule in interval arithmetic
/// gives an enclosure of the gradient at every point of the box).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IDual<const N: usize> {
    pub v: Interval,
    pub d: [Interval; N],
}

impl<const N: usize> IDual<N> {
    /// The variable `xⱼ ∈ v` (seed `∂xⱼ/∂xⱼ = 1`).
    pub fn var(v: Interval, j: usize) -> Self {
        let mut d = [Interval::ZERO; N];
        d[j] = Interval::ONE;
        IDual { v, d }
    }
}

impl<const N: usize> Add for IDual<N> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        IDual {
            v: self.v + o.v,
            d: std::array::from_fn(|j| self.d[j] + o.d[j]),
        }
    }
}

impl<const N: usize> Sub for IDual<N> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        IDual {
            v: self.v - o.v,
            d: std::array::from_fn(|j| self.d[j] - o.d[j]),
        }
    }
}

impl<const N: usize> Mul for IDual<N> {
    type Output = Self;
    // The product rule (u v)' = u' v + u v' has a `+` by design.
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, o: Self) -> Self {
        IDual {
            v: self.v * o.v,
            d: std::array::from_fn(|j| self.d[j] * o.v + self.v * o.d[j]),
        }
    }
}

impl<const N: usize> IScalar for IDual<N> {
    fn cst(x: f64) -> Self {
        IDual {
            v: Interval::point(x),
            d: [Interval::ZERO; N],
        }
    }
    fn sin(self) -> Self {
        let c = self.v.cos();
        IDual {
            v: self.v.sin(),
            d: std::array::from_fn(|j| self.d[j] * c),
        }
    }
    fn cos(self) -> Self {
        let s = -self.v.sin();
        IDual {
            v: self.v.cos(),
            d: std::array::from_fn(|j| self.d[j] * s),
        }
    }
}

type V3<T> = [T; 3];
type M3<T> = [[T; 3]; 3];

fn v3<T: IScalar>(v: &Vector3<f64>) -> V3<T> {
    [T::cst(v.x), T::cst(v.y), T::cst(v.z)]
}

fn m3<T: IScalar>(m: &Matrix3<f64>) -> M3<T> {
    std::array::from_fn(|i| std::array::from_fn(|j| T::cst(m[(i, j)])))
}

fn add<T: IScalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    std::array::from_fn(|i| a[i] + b[i])
}

fn scale<T: IScalar>(a: &V3<T>, s: T) -> V3<T> {
    std::array::from_fn(|i| a[i] * s)
}

fn dot<T: IScalar>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross<T: IScalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn mv<T: IScalar>(m: &M3<T>, v: &V3<T>) -> V3<T> {
    std::array::from_fn(|i| dot(&m[i], v))
}

fn mm<T: IScalar>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

fn mt<T: IScalar>(a: &M3<T>) -> M3<T> {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

fn madd<T: IScalar>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] + b[i][j]))
}

fn mscale<T: IScalar>(a: &M3<T>, s: T) -> M3<T> {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] * s))
}

/// Spatial inertia about the world origin: mass, first moment `h = m c`, `Ī_O`.
#[derive(Clone, Copy)]
struct IInertia<T> {
    m: T,
    h: V3<T>,
    ibar: M3<T>,
}

impl<T: IScalar> IInertia<T> {
    fn zero() -> Self {
        let z = T::cst(0.0);
        IInertia {
            m: z,
            h: [z; 3],
            ibar: [[z; 3]; 3],
        }
    }

    /// Parallel-axis theorem: `Ī_O = I_c + m(|c|² 1 − c cᵀ)`.
    fn from_com(m: T, c: &V3<T>, icom: &M3<T>) -> Self {
        let h = scale(c, m);
        let cc = dot(c, c);
        let ibar = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let v = icom[i][j] - h[i] * c[j];
                if i == j { v + m * cc } else { v }
            })
        });
        IInertia { m, h, ibar }
    }

    fn add_assign(&mut self, o: &Self) {
        self.m = self.m + o.m;
        self.h = add(&self.h, &o.h);
        self.ibar = madd(&self.ibar, &o.ibar);
    }

    /// `I v` for the motion `(ω, v_O)`: `(Ī ω + h × v_O, m v_O − h × ω)`.
    fn mul(&self, w: &V3<T>, v: &V3<T>) -> (V3<T>, V3<T>) {
        let ang = add(&mv(&self.ibar, w), &cross(&self.h, v));
        let hw = cross(&self.h, w);
        let lin = std::array::from_fn(|i| v[i] * self.m - hw[i]);
        (ang, lin)
    }
}

/// The CRBA over any [`IScalar`]: `D(q)` row-major.
fn crba<T: IScalar>(model: &Model, q: &[T]) -> Vec<T> {
    let n = model.dof();
    let mut rot: Vec<M3<T>> = Vec::with_capacity(n);
    let mut pos: Vec<V3<T>> = Vec::with_capacity(n);
    let mut s_ang: Vec<V3<T>> = Vec::with_capacity(n);
    let mut s_lin: Vec<V3<T>> = Vec::with_capacity(n);
    let mut comp: Vec<IInertia<T>> = Vec::with_capacity(n);
    // Forward kinematics: R_i = R_λ(i)·(E + sin q·E[a]× + (1 − cos q)·E[a]×²), p_i = p_λ(i) + R_λ(i) r.
    for (i, b) in model.bodies.iter().enumerate() {
        let (s, c) = (q[i].sin(), q[i].cos());
        let local = madd(
            &madd(&m3(&b.e_tree), &mscale(&m3(&b.ek), s)),
            &mscale(&m3(&b.ek2), T::cst(1.0) - c),
        );
        let (r, p) = match b.parent {
            Some(k) => (
                mm(&rot[k], &local),
                add(&pos[k], &mv(&rot[k], &v3(&b.r_tree))),
            ),
            None => (local, v3(&b.r_tree)),
        };
        let z = mv(&r, &v3(&b.axis));
        s_lin.push(cross(&p, &z));
        s_ang.push(z);
        let inertia = if b.mass == 0.0 && b.inertia_com == Matrix3::zeros() {
            IInertia::zero()
        } else {
            let cw = add(&p, &mv(&r, &v3(&b.com)));
            let icw = mm(&mm(&r, &m3(&b.inertia_com)), &mt(&r));
            IInertia::from_com(T::cst(b.mass), &cw, &icw)
        };
        rot.push(r);
        pos.push(p);
        comp.push(inertia);
    }
    // Composite inertias, leaves first.
    for i in (0..n).rev() {
        if let Some(p) = model.bodies[i].parent {
            let ci = comp[i];
            comp[p].add_assign(&ci);
        }
    }
    // CRBA: D_ii = S_iᵀ I^c_i S_i, D_ik = D_ki = S_kᵀ I^c_i S_i for ancestors k.
    let mut d = vec![T::cst(0.0); n * n];
    for i in 0..n {
        let (fa, fl) = comp[i].mul(&s_ang[i], &s_lin[i]);
        d[i * n + i] = dot(&s_ang[i], &fa) + dot(&s_lin[i], &fl);
        let mut j = model.bodies[i].parent;
        while let Some(k) = j {
            let v = dot(&s_ang[k], &fa) + dot(&s_lin[k], &fl);
            d[i * n + k] = v;
            d[k * n + i] = v;
            j = model.bodies[k].parent;
        }
    }
    d
}

fn check_dim(model: &Model, len: usize) -> Result<(), IntervalError> {
    if len == model.dof() {
        Ok(())
    } else {
        Err(IntervalError::Dimension(format!(
            "mass_matrix: {len} coordinates for {} joints",
            model.dof()
        )))
    }
}

/// An interval matrix containing the joint-space inertia `D(q)` of `model` for every
/// `q ∈ [q]` (naive interval evaluation).
pub fn mass_matrix(model: &Model, q: &[Interval]) -> Result<IMatrix, IntervalError> {
    check_dim(model, q.len())?;
    let n = model.dof();
    let d = crba(model, q);
    Ok(IMatrix::from_fn(n, n, |i, j| d[i * n + j]))
}

/// `D(q)` over `[q]` in the centred form `D(q̂) + Σⱼ ∂D/∂qⱼ([q]) ([q]ⱼ − q̂ⱼ)`, `q̂ = mid [q]`
/// (mean-value theorem per entry; the derivatives from [`IDual`]), intersected with the
/// naive enclosure. `N` must be the model's number of joints.
pub fn mass_matrix_centred<const N: usize>(
    model: &Model,
    q: &[Interval; N],
) -> Result<IMatrix, IntervalError> {
    check_dim(model, N)?;
    let qc: Vec<Interval> = q.iter().map(|x| Interval::point(x.mid())).collect();
    let dc = crba(model, &qc);
    let duals: Vec<IDual<N>> = (0..N).map(|j| IDual::var(q[j], j)).collect();
    let dd = crba(model, &duals);
    let offs: Vec<Interval> = (0..N).map(|j| q[j] - qc[j]).collect();
    Ok(IMatrix::from_fn(N, N, |i, k| {
        let e = &dd[i * N + k];
        let centred = (0..N).fold(dc[i * N + k], |acc, j| acc + e.d[j] * offs[j]);
        centred.intersect(e.v).unwrap_or(centred)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rbd::{Workspace, biped3d};
    use nalgebra::{DMatrix, DVector};

    fn float_d(model: &Model, q: &[f64]) -> DMatrix<f64> {
        let mut ws = Workspace::<f64>::new(model);
        let mut d = DMatrix::zeros(model.dof(), model.dof());
        crate::rbd::mass_matrix(model, &DVector::from_column_slice(q), &mut ws, &mut d);
        d
    }

    /// `D([q])` for boxes around configurations of the biped contains the float `D(q)` at
    /// sampled points (allowing the float CRBA's own rounding, ≤ 1e-13 here), its width
    /// grows linearly with the radius, and a point box is within 1e-12 of the float D
    /// (measured 5e-13).
    #[test]
    fn biped_mass_matrix_box_contains_sampled_float_matrices() {
        let model = biped3d();
        let n = model.dof();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..3 {
            let q0: Vec<f64> = (0..n).map(|_| 0.6 * (rnd() - 0.5)).collect();
            let mut widths = Vec::new();
            let mut widths_c = Vec::new();
            for r in [0.0, 1e-4, 1e-3] {
                let qb: Vec<Interval> = q0.iter().map(|&c| Interval::centered(c, r)).collect();
                let d = mass_matrix(&model, &qb).unwrap();
                let qa: [Interval; 9] = std::array::from_fn(|i| qb[i]);
                let dcen = mass_matrix_centred(&model, &qa).unwrap();
                for _ in 0..if r == 0.0 { 1 } else { 20 } {
                    let q: Vec<f64> = qb
                        .iter()
                        .map(|x| (x.lo() + rnd() * (x.hi() - x.lo())).clamp(x.lo(), x.hi()))
                        .collect();
                    let df = float_d(&model, &q);
                    for i in 0..n {
                        for j in 0..n {
                            assert!(
                                d[(i, j)].inflate(1e-13).contains(df[(i, j)]),
                                "case {case} r {r}: D[{i}{j}] {:?} ∌ {}",
                                d[(i, j)],
                                df[(i, j)]
                            );
                            assert!(
                                dcen[(i, j)].inflate(1e-13).contains(df[(i, j)]),
                                "case {case} r {r}: centred D[{i}{j}] {:?} ∌ {}",
                                dcen[(i, j)],
                                df[(i, j)]
                            );
                        }
                    }
                }
                widths.push(d.width());
                widths_c.push(dcen.width());
            }
            assert!(widths[0] < 1e-12, "point box width {:e}", widths[0]);
            // Linear in r: the 1e-3 box is ≈ 10× the 1e-4 box (not r-independent slack).
            let ratio = widths[2] / widths[1];
            assert!(
                (8.0..12.0).contains(&ratio),
                "width ratio {ratio}: {widths:?}"
            );
            // Naive (not centred) evaluation: measured width ≈ 3–5 % of max|D| ≈ 21 at
            // r = 1e-3 over all 9 coordinates, 8–15× (see the eprintln) the first-order spread
            // maxᵢₖ Σⱼ|∂D_ik/∂qⱼ|·2r (central differences); the mean-value form is the planned
            // tightening.
            let dmax = float_d(&model, &q0).amax();
            let mut spread = DMatrix::<f64>::zeros(n, n);
            for jq in 0..n {
                let (mut qa, mut qb) = (q0.clone(), q0.clone());
                qa[jq] += 1e-6;
                qb[jq] -= 1e-6;
                let dd = (float_d(&model, &qa) - float_d(&model, &qb)) / 2e-6;
                spread += dd.abs() * 2e-3;
            }
            let first_order = spread.amax();
            let factor = widths[2] / first_order;
            let factor_c = widths_c[2] / first_order;
            eprintln!(
                "case {case}: max|D| {dmax:.3}, widths {widths:?}, first-order spread {first_order:.4}, factor {factor:.2}; centred widths {widths_c:?}, factor {factor_c:.3}"
            );
            // The centred form removes the dependency to first order: within 10 % of the
            // first-order spread at r = 1e-3 (the O(r²) term and the derivatives' own
            // overestimation are the rest), and never below it.
            assert!(
                factor_c > 0.9 && factor_c < 1.1,
                "centred width / first-order spread {factor_c}"
            );
            // Dependency (R·I·Rᵀ, the rotation chain) costs 8–15×: too wide for the biped's
            // integration, hence the planned mean-value form D(q̂) + Σⱼ ∂D/∂qⱼ([q])(qⱼ − q̂ⱼ).
            assert!(
                factor > 0.9 && factor < 25.0,
                "width / first-order spread {factor}"
            );
            assert!(
                widths[2] < 0.1 * dmax,
                "D width at r = 1e-3: {:e}",
                widths[2]
            );
        }
    }

    /// The interval duals give the derivatives: at a point configuration, `∂D/∂qⱼ` encloses
    /// the central difference of the float CRBA (step 1e-6, error ≲ 1e-8 here).
    #[test]
    fn dual_derivatives_of_d_match_central_differences() {
        let model = biped3d();
        let q0: [f64; 9] = [0.1, -0.2, 0.3, 0.05, -0.4, 0.2, 0.15, -0.1, 0.25];
        let duals: Vec<IDual<9>> = (0..9)
            .map(|j| IDual::var(Interval::point(q0[j]), j))
            .collect();
        let dd = crba(&model, &duals);
        let mut worst: f64 = 0.0;
        for j in 0..9 {
            let (mut qa, mut qb) = (q0, q0);
            qa[j] += 1e-6;
            qb[j] -= 1e-6;
            let fd = (float_d(&model, &qa) - float_d(&model, &qb)) / 2e-6;
            for i in 0..9 {
                for k in 0..9 {
                    let e = dd[i * 9 + k].d[j];
                    assert!(e.width() < 1e-11, "point derivative width {:e}", e.width());
                    worst = worst.max((e.mid() - fd[(i, k)]).abs());
                    assert!(
                        e.inflate(1e-7).contains(fd[(i, k)]),
                        "∂D[{i}{k}]/∂q{j}: {e:?} vs {}",
                        fd[(i, k)]
                    );
                }
            }
        }
        // And it is not trivially satisfied: the derivatives are O(1) and mostly non-zero.
        let nonzero = dd
            .iter()
            .flat_map(|e| e.d.iter())
            .filter(|x| x.mag() > 1e-3)
            .count();
        assert!(nonzero > 100, "only {nonzero} non-negligible partials");
        assert!(worst < 1e-7, "worst |dual − central difference| {worst:e}");
    }
}
