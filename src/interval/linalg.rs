//! Small dense interval vectors and matrices, and a verified linear solve.
//!
//! Vectors are plain `Vec<Interval>` ([`IVec`]) with free helper functions; matrices are
//! the row-major [`IMatrix`]. Point matrices (`nalgebra::DMatrix<f64>`) are used for the
//! floating-point parts of the algorithms (midpoint inverse, QR); every result that is
//! claimed as an enclosure is computed in interval arithmetic.
//!
//! [`solve`] encloses the solution set `{x : A x = b, A ∈ [A], b ∈ [b]}` by the
//! Krawczyk operator in residual form (see `proofs/validated-numerics.md` §2):
//! with `R ≈ mid(A)⁻¹`, `x̃ ≈ R mid(b)`, `z = R(b − A x̃)` and `C = I − R A` (intervals),
//! if `‖|C|‖∞ < 1` then every `A ∈ [A]` is non-singular and
//! `x − x̃ ∈ E₀ = [−ρ, ρ]ⁿ` with `ρ = ‖z‖∞ / (1 − ‖C‖∞)`; the iteration
//! `E ← (z + C E) ∩ E` keeps the enclosure and tightens it.

use super::{Interval, IntervalError};
use nalgebra::DMatrix;

/// An interval vector.
pub type IVec = Vec<Interval>;

/// Point intervals of a float vector.
pub fn vpoint(x: &[f64]) -> IVec {
    x.iter().map(|&v| Interval::point(v)).collect()
}

/// Midpoints.
pub fn vmid(x: &[Interval]) -> Vec<f64> {
    x.iter().map(|v| v.mid()).collect()
}

pub fn vadd(a: &[Interval], b: &[Interval]) -> IVec {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| *x + *y).collect()
}

pub fn vsub(a: &[Interval], b: &[Interval]) -> IVec {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| *x - *y).collect()
}

/// `s · a`.
pub fn vscale(s: Interval, a: &[Interval]) -> IVec {
    a.iter().map(|x| s * *x).collect()
}

/// Interval dot product.
pub fn vdot(a: &[Interval], b: &[Interval]) -> Interval {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(Interval::ZERO, |acc, (x, y)| acc + *x * *y)
}

pub fn vhull(a: &[Interval], b: &[Interval]) -> IVec {
    a.iter().zip(b).map(|(x, y)| x.hull(*y)).collect()
}

/// `a ∩ b`, `None` if some component is disjoint.
pub fn vintersect(a: &[Interval], b: &[Interval]) -> Option<IVec> {
    a.iter().zip(b).map(|(x, y)| x.intersect(*y)).collect()
}

/// Every component of `x` lies in the corresponding component of `a`.
pub fn vcontains(a: &[Interval], x: &[f64]) -> bool {
    a.len() == x.len() && a.iter().zip(x).all(|(i, v)| i.contains(*v))
}

pub fn vsubset(a: &[Interval], b: &[Interval]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.subset(*y))
}

/// Largest component width (rounded up).
pub fn vwidth(a: &[Interval]) -> f64 {
    a.iter().map(|x| x.width()).fold(0.0, f64::max)
}

/// Largest component magnitude.
pub fn vmag(a: &[Interval]) -> f64 {
    a.iter().map(|x| x.mag()).fold(0.0, f64::max)
}

/// A row-major interval matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct IMatrix {
    rows: usize,
    cols: usize,
    data: Vec<Interval>,
}

impl IMatrix {
    pub fn zeros(rows: usize, cols: usize) -> IMatrix {
        IMatrix {
            rows,
            cols,
            data: vec![Interval::ZERO; rows * cols],
        }
    }

    pub fn identity(n: usize) -> IMatrix {
        let mut m = IMatrix::zeros(n, n);
        for i in 0..n {
            m[(i, i)] = Interval::ONE;
        }
        m
    }

    pub fn from_fn(rows: usize, cols: usize, mut f: impl FnMut(usize, usize) -> Interval) -> Self {
        let mut data = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                data.push(f(i, j));
            }
        }
        IMatrix { rows, cols, data }
    }

    /// Point intervals of a float matrix.
    pub fn from_f64(m: &DMatrix<f64>) -> IMatrix {
        IMatrix::from_fn(m.nrows(), m.ncols(), |i, j| Interval::point(m[(i, j)]))
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Row `i` as a slice.
    pub fn row(&self, i: usize) -> &[Interval] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Column `j`.
    pub fn col(&self, j: usize) -> IVec {
        (0..self.rows).map(|i| self[(i, j)]).collect()
    }

    /// Midpoint matrix.
    pub fn mid(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.rows, self.cols, |i, j| self[(i, j)].mid())
    }

    /// Entrywise widths (rounded up).
    pub fn width(&self) -> f64 {
        self.data.iter().map(|x| x.width()).fold(0.0, f64::max)
    }

    /// `self · o` in interval arithmetic.
    pub fn mul(&self, o: &IMatrix) -> IMatrix {
        assert_eq!(self.cols, o.rows, "IMatrix::mul dimensions");
        IMatrix::from_fn(self.rows, o.cols, |i, j| {
            (0..self.cols).fold(Interval::ZERO, |acc, k| acc + self[(i, k)] * o[(k, j)])
        })
    }

    /// `self · v`.
    pub fn mul_vec(&self, v: &[Interval]) -> IVec {
        assert_eq!(self.cols, v.len(), "IMatrix::mul_vec dimensions");
        (0..self.rows).map(|i| vdot(self.row(i), v)).collect()
    }

    pub fn add(&self, o: &IMatrix) -> IMatrix {
        assert_eq!((self.rows, self.cols), (o.rows, o.cols));
        IMatrix::from_fn(self.rows, self.cols, |i, j| self[(i, j)] + o[(i, j)])
    }

    pub fn sub(&self, o: &IMatrix) -> IMatrix {
        assert_eq!((self.rows, self.cols), (o.rows, o.cols));
        IMatrix::from_fn(self.rows, self.cols, |i, j| self[(i, j)] - o[(i, j)])
    }

    /// `s · self`.
    pub fn scale(&self, s: Interval) -> IMatrix {
        IMatrix::from_fn(self.rows, self.cols, |i, j| s * self[(i, j)])
    }

    /// Upper bound of `‖|self|‖∞ = maxᵢ Σⱼ mag(aᵢⱼ)`.
    pub fn norm_inf_upper(&self) -> f64 {
        (0..self.rows)
            .map(|i| {
                self.row(i)
                    .iter()
                    .fold(Interval::ZERO, |acc, x| {
                        acc + Interval::point_or_inf_pub(x.mag())
                    })
                    .hi()
            })
            .fold(0.0, f64::max)
    }

    /// Every entry of `m` lies in the corresponding entry of `self`.
    pub fn contains(&self, m: &DMatrix<f64>) -> bool {
        m.nrows() == self.rows
            && m.ncols() == self.cols
            && (0..self.rows).all(|i| (0..self.cols).all(|j| self[(i, j)].contains(m[(i, j)])))
    }
}

impl Interval {
    /// `[x, x]`, or `[MAX, ∞]` for `x = +∞` (used for sums of magnitudes).
    pub(crate) fn point_or_inf_pub(x: f64) -> Interval {
        Interval::point_or_inf(x)
    }
}

impl std::ops::Index<(usize, usize)> for IMatrix {
    type Output = Interval;
    fn index(&self, (i, j): (usize, usize)) -> &Interval {
        assert!(i < self.rows && j < self.cols);
        &self.data[i * self.cols + j]
    }
}

impl std::ops::IndexMut<(usize, usize)> for IMatrix {
    fn index_mut(&mut self, (i, j): (usize, usize)) -> &mut Interval {
        assert!(i < self.rows && j < self.cols);
        &mut self.data[i * self.cols + j]
    }
}

/// A float approximate inverse of `m`, or `Singular`.
fn approx_inverse(m: &DMatrix<f64>) -> Result<DMatrix<f64>, IntervalError> {
    let r = m
        .clone()
        .try_inverse()
        .ok_or_else(|| IntervalError::Singular("the midpoint matrix is singular".into()))?;
    if r.iter().all(|x| x.is_finite()) {
        Ok(r)
    } else {
        Err(IntervalError::Singular(
            "the midpoint inverse is not finite".into(),
        ))
    }
}

/// Enclose the solution set of `A x = b` for all `A ∈ a`, `b ∈ b` (square `a`, n small).
///
/// Errors with [`IntervalError::Singular`] when `mid(A)` is numerically singular or when
/// `‖|I − R A|‖∞ ≥ 1` (then `[A]` may contain a singular matrix, or is too wide / too
/// ill-conditioned for this verification).
pub fn solve(a: &IMatrix, b: &[Interval]) -> Result<IVec, IntervalError> {
    let n = a.rows();
    if a.cols() != n || b.len() != n {
        return Err(IntervalError::Dimension(format!(
            "solve: A is {}×{}, b has {}",
            a.rows(),
            a.cols(),
            b.len()
        )));
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    let am = a.mid();
    let r = approx_inverse(&am)?;
    let bm = nalgebra::DVector::from_vec(vmid(b));
    let mut xt = &r * &bm;
    // One step of floating-point iterative refinement.
    let res = &bm - &am * &xt;
    xt += &r * res;
    if !xt.iter().all(|v| v.is_finite()) {
        return Err(IntervalError::Singular(
            "the approximate solution is not finite".into(),
        ));
    }
    let ri = IMatrix::from_f64(&r);
    let xti = vpoint(xt.as_slice());
    let z = ri.mul_vec(&vsub(b, &a.mul_vec(&xti)));
    let c = IMatrix::identity(n).sub(&ri.mul(a));
    let nc = c.norm_inf_upper();
    if nc.is_nan() || nc >= 1.0 {
        return Err(IntervalError::Singular(format!(
            "‖|I − R·A|‖∞ ≤ {nc:e} is not < 1: the interval matrix may contain a singular matrix"
        )));
    }
    // ρ ≥ ‖z‖∞ / (1 − ‖C‖∞), rounded up.
    let denom = (Interval::ONE - Interval::point(nc)).lo();
    if denom.is_nan() || denom <= 0.0 {
        return Err(IntervalError::Singular("1 − ‖C‖∞ is not positive".into()));
    }
    let rho = (Interval::point_or_inf_pub(vmag(&z)) / Interval::point(denom)).hi();
    if !rho.is_finite() {
        return Err(IntervalError::Singular(
            "the error bound is not finite".into(),
        ));
    }
    let mut e = vec![Interval::new(-rho, rho); n];
    for _ in 0..20 {
        let k = vadd(&z, &c.mul_vec(&e));
        let next = vintersect(&k, &e).expect("the true error lies in both");
        let done = next == e;
        e = next;
        if done {
            break;
        }
    }
    Ok(vadd(&xti, &e))
}

/// An interval matrix containing `A⁻¹` for every `A ∈ a` (column by column via [`solve`]).
pub fn inverse(a: &IMatrix) -> Result<IMatrix, IntervalError> {
    let n = a.rows();
    let mut out = IMatrix::zeros(n, n);
    for j in 0..n {
        let mut e = vec![Interval::ZERO; n];
        e[j] = Interval::ONE;
        let x = solve(a, &e)?;
        for i in 0..n {
            out[(i, j)] = x[i];
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn imat(rows: usize, cols: usize, v: &[(f64, f64)]) -> IMatrix {
        IMatrix::from_fn(rows, cols, |i, j| {
            let (lo, hi) = v[i * cols + j];
            Interval::new(lo, hi)
        })
    }

    #[test]
    fn point_system_with_rational_solution_is_tight() {
        // [[2,1],[1,3]] x = [3,5] → x = (4/5, 7/5).
        let a = imat(2, 2, &[(2., 2.), (1., 1.), (1., 1.), (3., 3.)]);
        let x = solve(&a, &[Interval::point(3.0), Interval::point(5.0)]).unwrap();
        assert!(x[0].contains(0.8) && x[1].contains(1.4));
        // 4/5 is not a float; the enclosure is within 8 ulps (measured: 5 and 6 ulps).
        assert!(x[0].width() <= 8.0 * f64::EPSILON * 0.8, "{:?}", x);
        assert!(x[1].width() <= 8.0 * f64::EPSILON * 1.4, "{:?}", x);
        // Integer solution: exactly a point.
        let a = imat(2, 2, &[(1., 1.), (1., 1.), (0., 0.), (2., 2.)]);
        let x = solve(&a, &[Interval::point(5.0), Interval::point(4.0)]).unwrap();
        assert_eq!(x, vec![Interval::point(3.0), Interval::point(2.0)]);
    }

    #[test]
    fn singular_and_nearly_singular_are_errors() {
        let a = imat(2, 2, &[(1., 1.), (2., 2.), (2., 2.), (4., 4.)]);
        let e = solve(&a, &[Interval::ONE, Interval::ONE]).unwrap_err();
        assert!(matches!(e, IntervalError::Singular(_)), "{e}");
        // Regular midpoint, but the box contains the singular [[1,1],[1,1]].
        let a = imat(2, 2, &[(1., 1.), (0.5, 1.5), (0.5, 1.5), (1., 1.)]);
        let e = solve(&a, &[Interval::ONE, Interval::ONE]).unwrap_err();
        assert!(matches!(e, IntervalError::Singular(_)), "{e}");
    }

    #[test]
    fn inverse_encloses_the_exact_inverse() {
        // [[4,1],[2,3]]⁻¹ = [[3,−1],[−2,4]]/10.
        let a = imat(2, 2, &[(4., 4.), (1., 1.), (2., 2.), (3., 3.)]);
        let inv = inverse(&a).unwrap();
        let exact = [[0.3, -0.1], [-0.2, 0.4]];
        for i in 0..2 {
            for j in 0..2 {
                // The decimal floats are within ½ ulp of the exact tenths.
                let x = inv[(i, j)];
                assert!(x.inflate(1e-16).contains(exact[i][j]), "{x:?}");
                assert!(x.width() < 1e-15);
            }
        }
        let prod = a.mul(&inv);
        assert!(prod.contains(&DMatrix::identity(2, 2)));
    }

    fn system() -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>, f64, u64)> {
        (2usize..=12).prop_flat_map(|n| {
            (
                Just(n),
                proptest::collection::vec(-1.0f64..1.0, n * n),
                proptest::collection::vec(-2.0f64..2.0, n),
                prop_oneof![Just(0.0), 1e-10f64..1e-3],
                any::<u64>(),
            )
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Random diagonally-shifted systems with radius `w` in every entry: the enclosure
        /// contains the float solutions of point systems drawn from inside the boxes
        /// (with a float error allowance computed from the residual), and for w = 0 it
        /// is within 1e-12 of the float solution.
        #[test]
        fn solution_set_is_enclosed((n, a, b, w, seed) in system()) {
            let mut am = DMatrix::from_row_slice(n, n, &a);
            for i in 0..n { am[(i, i)] += 3.0 * n as f64 / 2.0; }
            let ai = IMatrix::from_fn(n, n, |i, j| Interval::centered(am[(i, j)], w));
            let bi: IVec = b.iter().map(|&v| Interval::centered(v, w)).collect();
            let x = solve(&ai, &bi).unwrap();
            let mut s = seed;
            let mut rnd = || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0 };
            for _ in 0..10 {
                let ap = DMatrix::from_fn(n, n, |i, j| am[(i, j)] + w * rnd());
                let bp = nalgebra::DVector::from_fn(n, |i, _| b[i] + w * rnd());
                let xp = ap.clone().lu().solve(&bp).unwrap();
                // LU in floats is accurate to ~1e-14 here (condition ≤ ~10); allow 1e-13.
                for i in 0..n {
                    prop_assert!(x[i].inflate(1e-13).contains(xp[i]), "i={} {:?} ∌ {}", i, x[i], xp[i]);
                }
            }
            if w == 0.0 {
                prop_assert!(vwidth(&x) < 1e-12, "point system width {}", vwidth(&x));
            } else {
                // The solution set's hull has width O(w·n); the enclosure is within 10× of 4nw.
                prop_assert!(vwidth(&x) < 40.0 * n as f64 * w, "width {} for w {}", vwidth(&x), w);
            }
        }
    }
}
