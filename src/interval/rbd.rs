//! Interval rigid-body dynamics, first piece: the joint-space inertia matrix `D([q])` over a
//! box of configurations (composite-rigid-body algorithm in world coordinates, the same
//! maths as [`crate::rbd::mass_matrix`], Featherstone ch. 6), evaluated in outward-rounded
//! interval arithmetic.
//!
//! This is the "dedicated interval path" of `proofs/validated-numerics.md` §8, item 1, kept
//! self-contained (small fixed 3-vectors and 3×3 matrices of [`Interval`]) until the
//! `RbdScalar` trait replaces the `RealField` bounds of `src/rbd`. The model's float
//! constants (joint frames, masses, inertias) are taken as exact.

use super::linalg::IMatrix;
use super::{Interval, IntervalError};
use crate::rbd::Model;
use nalgebra::{Matrix3, Vector3};

type V3 = [Interval; 3];
type M3 = [[Interval; 3]; 3];

const Z: Interval = Interval::ZERO;

fn v3(v: &Vector3<f64>) -> V3 {
    [v.x.into(), v.y.into(), v.z.into()]
}

fn m3(m: &Matrix3<f64>) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| Interval::point(m[(i, j)])))
}

fn add(a: &V3, b: &V3) -> V3 {
    std::array::from_fn(|i| a[i] + b[i])
}

fn scale(a: &V3, s: Interval) -> V3 {
    std::array::from_fn(|i| a[i] * s)
}

fn dot(a: &V3, b: &V3) -> Interval {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn mv(m: &M3, v: &V3) -> V3 {
    std::array::from_fn(|i| dot(&m[i], v))
}

fn mm(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

fn mt(a: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

fn madd(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] + b[i][j]))
}

fn mscale(a: &M3, s: Interval) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] * s))
}

/// Spatial inertia about the world origin: mass, first moment `h = m c`, `Ī_O`.
#[derive(Clone, Copy)]
struct IInertia {
    m: Interval,
    h: V3,
    ibar: M3,
}

impl IInertia {
    const ZERO: IInertia = IInertia {
        m: Z,
        h: [Z; 3],
        ibar: [[Z; 3]; 3],
    };

    /// Parallel-axis theorem: `Ī_O = I_c + m(|c|² 1 − c cᵀ)`.
    fn from_com(m: Interval, c: &V3, icom: &M3) -> IInertia {
        let h = scale(c, m);
        let cc = dot(c, c);
        let ibar = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let d = if i == j { m * cc } else { Z };
                icom[i][j] - h[i] * c[j] + d
            })
        });
        IInertia { m, h, ibar }
    }

    fn add_assign(&mut self, o: &IInertia) {
        self.m += o.m;
        self.h = add(&self.h, &o.h);
        self.ibar = madd(&self.ibar, &o.ibar);
    }

    /// `I v` for the motion `(ω, v_O)`: `(Ī ω + h × v_O, m v_O − h × ω)`.
    fn mul(&self, w: &V3, v: &V3) -> (V3, V3) {
        let ang = add(&mv(&self.ibar, w), &cross(&self.h, v));
        let hw = cross(&self.h, w);
        let lin = std::array::from_fn(|i| v[i] * self.m - hw[i]);
        (ang, lin)
    }
}

/// An interval matrix containing the joint-space inertia `D(q)` of `model` for every
/// `q ∈ [q]` (one interval per coordinate).
pub fn mass_matrix(model: &Model, q: &[Interval]) -> Result<IMatrix, IntervalError> {
    let n = model.dof();
    if q.len() != n {
        return Err(IntervalError::Dimension(format!(
            "mass_matrix: {} coordinates for {} joints",
            q.len(),
            n
        )));
    }
    let mut rot: Vec<M3> = Vec::with_capacity(n);
    let mut pos: Vec<V3> = Vec::with_capacity(n);
    let mut s_ang: Vec<V3> = Vec::with_capacity(n);
    let mut s_lin: Vec<V3> = Vec::with_capacity(n);
    let mut comp: Vec<IInertia> = Vec::with_capacity(n);
    // Forward kinematics: R_i = R_λ(i)·(E + sin q·E[a]× + (1 − cos q)·E[a]×²), p_i = p_λ(i) + R_λ(i) r.
    for (i, b) in model.bodies.iter().enumerate() {
        let (s, c) = (q[i].sin(), q[i].cos());
        let local = madd(
            &madd(&m3(&b.e_tree), &mscale(&m3(&b.ek), s)),
            &mscale(&m3(&b.ek2), Interval::ONE - c),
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
            IInertia::ZERO
        } else {
            let cw = add(&p, &mv(&r, &v3(&b.com)));
            let icw = mm(&mm(&r, &m3(&b.inertia_com)), &mt(&r));
            IInertia::from_com(Interval::point(b.mass), &cw, &icw)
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
    let mut d = IMatrix::zeros(n, n);
    for i in 0..n {
        let (fa, fl) = comp[i].mul(&s_ang[i], &s_lin[i]);
        d[(i, i)] = dot(&s_ang[i], &fa) + dot(&s_lin[i], &fl);
        let mut j = model.bodies[i].parent;
        while let Some(k) = j {
            let v = dot(&s_ang[k], &fa) + dot(&s_lin[k], &fl);
            d[(i, k)] = v;
            d[(k, i)] = v;
            j = model.bodies[k].parent;
        }
    }
    Ok(d)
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
            for r in [0.0, 1e-4, 1e-3] {
                let qb: Vec<Interval> = q0.iter().map(|&c| Interval::centered(c, r)).collect();
                let d = mass_matrix(&model, &qb).unwrap();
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
                        }
                    }
                }
                widths.push(d.width());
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
            eprintln!(
                "case {case}: max|D| {dmax:.3}, widths {widths:?}, first-order spread {first_order:.4}, factor {factor:.2}"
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
}
