//! Total-degree polynomial least squares in two variables.

use super::{Datum, FitError, Sample, usable};
use faer::Mat;
use faer::linalg::solvers::SolveLstsq;
use serde::{Deserialize, Serialize};

/// Above this condition number of the (scaled) design matrix a fit is refused as
/// rank-deficient: the coefficients would be dominated by rounding.
const COND_LIMIT: f64 = 1e10;

/// Number of monomials x0^i x1^j with i + j ≤ `degree`: (d + 1)(d + 2)/2.
pub fn num_coeffs(degree: usize) -> usize {
    (degree + 1) * (degree + 2) / 2
}

/// The exponents (i, j) of x0^i x1^j with i + j ≤ `degree` in graded order: by total degree,
/// and within a degree by decreasing power of x0: (0,0), (1,0), (0,1), (2,0), (1,1), (0,2), …
pub fn monomials(degree: usize) -> Vec<(u32, u32)> {
    let mut out = Vec::with_capacity(num_coeffs(degree));
    for t in 0..=degree as u32 {
        for j in 0..=t {
            out.push((t - j, j));
        }
    }
    out
}

/// A polynomial approximation ρ̂ of a map ℝ² → ℝ² in deviation coordinates x = z − center:
/// ρ̂_c(z) = Σ_k coeffs[c][k] · x0^i_k · x1^j_k with (i_k, j_k) = monomials[k].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolyFit {
    /// Total degree.
    pub degree: usize,
    /// The expansion point (normally the gait's fixed point z*).
    pub center: [f64; 2],
    /// Exponents (i, j) of x0^i x1^j, graded order (see [`monomials`]).
    pub monomials: Vec<(u32, u32)>,
    /// Coefficients per output component, for the UNSCALED deviation x = z − center.
    pub coeffs: [Vec<f64>; 2],
}

impl PolyFit {
    /// ρ̂(z).
    pub fn eval(&self, z: [f64; 2]) -> [f64; 2] {
        let x = [z[0] - self.center[0], z[1] - self.center[1]];
        let p0 = powers(x[0], self.degree);
        let p1 = powers(x[1], self.degree);
        let mut out = [0.0; 2];
        for (k, &(i, j)) in self.monomials.iter().enumerate() {
            let m = p0[i as usize] * p1[j as usize];
            out[0] += self.coeffs[0][k] * m;
            out[1] += self.coeffs[1][k] * m;
        }
        out
    }

    /// The coefficient of x0^i x1^j in output component `c` (0 if the monomial is absent).
    pub fn coeff(&self, c: usize, i: u32, j: u32) -> f64 {
        self.monomials
            .iter()
            .position(|&m| m == (i, j))
            .map_or(0.0, |k| self.coeffs[c][k])
    }
}

fn powers(x: f64, degree: usize) -> Vec<f64> {
    let mut p = Vec::with_capacity(degree + 1);
    let mut v = 1.0;
    for _ in 0..=degree {
        p.push(v);
        v *= x;
    }
    p
}

/// Least-squares fit of a total-degree-`degree` polynomial to each output component, in
/// deviation coordinates x = z − `center`.
///
/// Only `Ok` samples are used (falls are skipped). Internally the columns are the monomials of
/// the scaled deviation y = x / `scale` (normally the region's half-widths, so y ∈ [−1, 1]²),
/// which keeps the design matrix well conditioned; the problem min ‖A c − b‖₂ is solved per
/// output by a thin SVD (faer), and the coefficients are converted back to the unscaled
/// deviation: c_x[i,j] = c_y[i,j] / (scale0^i · scale1^j).
///
/// Errors: no samples / all fell; a non-finite point or value in an `Ok` sample; fewer usable
/// samples than coefficients; a condition number of the scaled design matrix above 10¹⁰
/// (numerically rank-deficient, e.g. all points on a line).
pub fn fit(
    samples: &[Sample],
    center: [f64; 2],
    scale: [f64; 2],
    degree: usize,
) -> Result<PolyFit, FitError> {
    let data = usable(samples)?;
    let fell = samples.len() - data.len();
    fit_points(&data, center, scale, degree, fell)
}

/// [`fit`] on already-validated `(z, value)` pairs; `fell` is only used in error messages.
pub(crate) fn fit_points(
    data: &[Datum],
    center: [f64; 2],
    scale: [f64; 2],
    degree: usize,
    fell: usize,
) -> Result<PolyFit, FitError> {
    if !(scale[0].is_finite() && scale[1].is_finite() && scale[0] > 0.0 && scale[1] > 0.0) {
        return Err(FitError::BadScale(scale));
    }
    if !(center[0].is_finite() && center[1].is_finite()) {
        return Err(FitError::BadRegion {
            center,
            half_width: scale,
        });
    }
    let mons = monomials(degree);
    let n = mons.len();
    let m = data.len();
    if m < n {
        return Err(FitError::TooFewSamples {
            usable: m,
            degree,
            coeffs: n,
            fell,
        });
    }
    let mut a = Mat::<f64>::zeros(m, n);
    let mut b = Mat::<f64>::zeros(m, 2);
    for (r, (z, v)) in data.iter().enumerate() {
        let p0 = powers((z[0] - center[0]) / scale[0], degree);
        let p1 = powers((z[1] - center[1]) / scale[1], degree);
        for (k, &(i, j)) in mons.iter().enumerate() {
            a[(r, k)] = p0[i as usize] * p1[j as usize];
        }
        b[(r, 0)] = v[0];
        b[(r, 1)] = v[1];
    }
    let svd = a.thin_svd().map_err(|_| FitError::SvdFailed { degree })?;
    let s = svd.S().column_vector();
    let smax = s[0];
    let smin = s[n - 1];
    let cond = if smin > 0.0 {
        smax / smin
    } else {
        f64::INFINITY
    };
    if cond.is_nan() || cond > COND_LIMIT {
        let tol = smax * f64::EPSILON * m.max(n) as f64;
        let rank = (0..n).filter(|&k| s[k] > tol).count();
        return Err(FitError::RankDeficient {
            degree,
            usable: m,
            coeffs: n,
            rank,
            cond,
            limit: COND_LIMIT,
        });
    }
    let c = svd.solve_lstsq(&b);
    let mut coeffs = [vec![0.0; n], vec![0.0; n]];
    for (k, &(i, j)) in mons.iter().enumerate() {
        let unscale = scale[0].powi(i as i32) * scale[1].powi(j as i32);
        coeffs[0][k] = c[(k, 0)] / unscale;
        coeffs[1][k] = c[(k, 1)] / unscale;
    }
    Ok(PolyFit {
        degree,
        center,
        monomials: mons,
        coeffs,
    })
}
