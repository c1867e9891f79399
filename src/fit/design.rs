//! Sample designs in a box.

use super::Region;
use crate::sim::rng::Rng;

/// Where to sample the map in a [`Region`].
#[derive(Clone, Debug, PartialEq)]
pub enum Design {
    /// Tensor grid of `per_axis` Chebyshev–Lobatto points per axis (`per_axis²` points):
    /// `x_k = sin(π (2k − (m − 1)) / (2(m − 1)))`, k = 0..m (m = `per_axis`), i.e. the extrema
    /// of the Chebyshev polynomial T_{m−1} in ascending order, mapped to
    /// `center + half_width · x`. For m ≥ 2 this includes ±1 exactly, hence the box's corners;
    /// m = 1 gives the centre. The clustering toward the edges keeps polynomial least squares
    /// well conditioned (no Runge phenomenon).
    Chebyshev { per_axis: usize },
    /// `n` points of a Latin hypercube: each axis is cut into `n` equal strata and every
    /// stratum of every axis holds exactly one point. Deterministic from `seed` (xoshiro256**
    /// seeded by SplitMix64, [`crate::sim::rng::Rng`]). Within a stratum the point is uniform
    /// on the middle `1 − 2·10⁻⁶` of the stratum, so rounding cannot push it into a neighbour.
    /// The corners are not sampled, so a fit extrapolates there; on such designs the empirical
    /// [`crate::fit::FitReport::residual_bound`] has been seen to be exceeded near a corner
    /// (see `tests/fit.rs`). Prefer [`Design::Chebyshev`] for certificate fits.
    LatinHypercube { n: usize, seed: u64 },
    /// For an elliptic [`Region`]: the `per_axis²` Chebyshev–Lobatto grid of the square
    /// `[−1, 1]²` mapped onto the unit disk by `(x, y) ↦ (x√(1 − y²/2), y√(1 − x²/2))` (the
    /// square's edges onto the circle, clustering kept toward the boundary), then onto the
    /// ellipse by `z = center + L·u`, `L·Lᵀ = R⁻¹`. On a box region it is [`Design::Chebyshev`].
    ChebyshevDisk { per_axis: usize },
}

/// Chebyshev–Lobatto nodes on [−1, 1], ascending, symmetric to the last bit.
pub(crate) fn chebyshev_lobatto(m: usize) -> Vec<f64> {
    match m {
        0 => Vec::new(),
        1 => vec![0.0],
        _ => {
            let d = (m - 1) as f64;
            (0..m)
                .map(|k| {
                    let num = 2.0 * k as f64 - d;
                    (std::f64::consts::PI * num / (2.0 * d)).sin()
                })
                .collect()
        }
    }
}

/// The points of `design` in `region`, in a fixed order: for the Chebyshev grid, row-major with
/// axis 0 outer (`z0` ascending, then `z1` ascending); for the Latin hypercube, generation order.
pub fn design_points(region: &Region, design: &Design) -> Vec<[f64; 2]> {
    let c = region.center;
    let h = region.half_width;
    match *design {
        Design::Chebyshev { per_axis } => {
            let x = chebyshev_lobatto(per_axis);
            let mut pts = Vec::with_capacity(per_axis * per_axis);
            for &a in &x {
                for &b in &x {
                    pts.push([c[0] + h[0] * a, c[1] + h[1] * b]);
                }
            }
            pts
        }
        Design::ChebyshevDisk { per_axis } => {
            let Some(l) = region.ellipse_factor() else {
                return design_points(region, &Design::Chebyshev { per_axis });
            };
            let x = chebyshev_lobatto(per_axis);
            let mut pts = Vec::with_capacity(per_axis * per_axis);
            for &a in &x {
                for &b in &x {
                    let u = [
                        a * (1.0 - 0.5 * b * b).sqrt(),
                        b * (1.0 - 0.5 * a * a).sqrt(),
                    ];
                    pts.push([
                        c[0] + l[0][0] * u[0] + l[0][1] * u[1],
                        c[1] + l[1][0] * u[0] + l[1][1] * u[1],
                    ]);
                }
            }
            pts
        }
        Design::LatinHypercube { n, seed } => {
            if n == 0 {
                return Vec::new();
            }
            let mut rng = Rng::new(seed);
            let lo = region.lo();
            let mut axes = [vec![0.0; n], vec![0.0; n]];
            const EDGE: f64 = 1e-6;
            for (axis, coords) in axes.iter_mut().enumerate() {
                // Fisher–Yates permutation of the strata.
                let mut perm: Vec<usize> = (0..n).collect();
                for i in (1..n).rev() {
                    let j = rng.below(i + 1);
                    perm.swap(i, j);
                }
                let width = 2.0 * h[axis];
                for (k, &stratum) in perm.iter().enumerate() {
                    let u = EDGE + (1.0 - 2.0 * EDGE) * rng.uniform();
                    coords[k] = lo[axis] + width * (stratum as f64 + u) / n as f64;
                }
            }
            (0..n).map(|k| [axes[0][k], axes[1][k]]).collect()
        }
    }
}
