//! Polynomial surrogates of an expensive stride map, with empirical evidence of their quality.
//!
//! The stride map ρ: ℝ² → ℝ² of a biped (pre-impact velocities `z = (q̇1, q̇2)` to the next
//! pre-impact velocities) costs milliseconds per evaluation and may fail (the robot fell). The
//! certificate works with a polynomial ρ̂ ≈ ρ around a gait's fixed point z*, so this module
//!
//! 1. lays out sample points in a [`Region`] around z* ([`design_points`], [`Design`]),
//! 2. evaluates the map at them in parallel, optionally through an on-disk [`Cache`]
//!    ([`sample`], [`sample_cached`]); a fall is recorded in the [`Sample`], never fitted,
//! 3. fits a total-degree polynomial by least squares ([`fit`], [`PolyFit`]), and
//! 4. chooses the degree by held-out error and reports evidence about the error |ρ − ρ̂| over
//!    the region ([`fit_select`], [`FitReport`]).
//!
//! **Everything in [`FitReport`] is empirical evidence, not a proof.** The map is only known at
//! finitely many points, so no finite computation here can bound |ρ − ρ̂| between them without
//! an assumption about ρ (a Lipschitz constant of the residual). The report estimates that
//! constant from the samples themselves; the proof kernel does not check it, and a map that
//! wiggles between samples can violate the reported bound.

mod design;
mod poly;
mod sampling;
mod select;

pub use design::{Design, design_points};
pub use poly::{PolyFit, fit, monomials, num_coeffs};
pub use sampling::{
    Cache, CachedSamples, sample, sample_cached, sample_cached_checked, sample_cached_report,
};
pub use select::{FitReport, covering_radius, fit_select, residual_lipschitz, sample_residuals};

use serde::{Deserialize, Serialize};

/// A box around a centre, |z_i − center_i| ≤ half_width_i for i = 0, 1, or an ellipse
/// `(z − center)ᵀR(z − center) ≤ 1` (then `half_width` is its bounding box,
/// `√((R⁻¹)_ii)`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Region {
    pub center: [f64; 2],
    pub half_width: [f64; 2],
    /// `R` of an elliptic region (symmetric positive definite); `None`: the box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ellipse: Option<[[f64; 2]; 2]>,
}

impl Region {
    pub fn new(center: [f64; 2], half_width: [f64; 2]) -> Self {
        Region {
            center,
            half_width,
            ellipse: None,
        }
    }

    /// The ellipse `(z − center)ᵀR(z − center) ≤ 1`; `None` unless `R` is symmetric positive
    /// definite with finite entries.
    pub fn ellipse(center: [f64; 2], r: [[f64; 2]; 2]) -> Option<Self> {
        let det = r[0][0] * r[1][1] - r[0][1] * r[1][0];
        let ok = r.iter().flatten().all(|x| x.is_finite())
            && r[0][1] == r[1][0]
            && r[0][0] > 0.0
            && det > 0.0;
        if !ok {
            return None;
        }
        // R⁻¹ = [[r11, −r01], [−r01, r00]] / det
        let half_width = [(r[1][1] / det).sqrt(), (r[0][0] / det).sqrt()];
        Some(Region {
            center,
            half_width,
            ellipse: Some(r),
        })
    }

    /// `L` with `L·Lᵀ = R⁻¹` (lower triangular): `z = center + L·u` maps the unit disk onto the
    /// ellipse. `None` for a box.
    pub fn ellipse_factor(&self) -> Option<[[f64; 2]; 2]> {
        let r = self.ellipse?;
        let det = r[0][0] * r[1][1] - r[0][1] * r[1][0];
        let (a, b, c) = (r[1][1] / det, -r[0][1] / det, r[0][0] / det);
        let l00 = a.sqrt();
        let l10 = b / l00;
        let l11 = (c - l10 * l10).sqrt();
        Some([[l00, 0.0], [l10, l11]])
    }

    /// Lower corner `center − half_width`.
    pub fn lo(&self) -> [f64; 2] {
        [
            self.center[0] - self.half_width[0],
            self.center[1] - self.half_width[1],
        ]
    }

    /// Upper corner `center + half_width`.
    pub fn hi(&self) -> [f64; 2] {
        [
            self.center[0] + self.half_width[0],
            self.center[1] + self.half_width[1],
        ]
    }

    /// Whether `z` lies in the closed region.
    pub fn contains(&self, z: [f64; 2]) -> bool {
        let x = [z[0] - self.center[0], z[1] - self.center[1]];
        match self.ellipse {
            None => (0..2).all(|i| x[i].abs() <= self.half_width[i]),
            Some(r) => {
                r[0][0] * x[0] * x[0] + 2.0 * r[0][1] * x[0] * x[1] + r[1][1] * x[1] * x[1]
                    <= 1.0 + 1e-12
            }
        }
    }

    fn check(&self) -> Result<(), FitError> {
        let ok = (0..2).all(|i| {
            self.center[i].is_finite() && self.half_width[i].is_finite() && self.half_width[i] > 0.0
        });
        if ok {
            Ok(())
        } else {
            Err(FitError::BadRegion {
                center: self.center,
                half_width: self.half_width,
            })
        }
    }
}

/// One evaluation of the map: the point and either the map's value there or why it failed
/// (a fall). Falls are recorded and counted, never fitted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub z: [f64; 2],
    pub value: Result<[f64; 2], String>,
}

impl Sample {
    pub fn fell(&self) -> bool {
        self.value.is_err()
    }
}

/// Why a fit could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("no samples")]
    NoSamples,
    #[error("all {0} samples fell")]
    AllFell(usize),
    #[error(
        "only {usable} usable samples for degree {degree} ({coeffs} coefficients){}",
        if *fell > 0 { format!("; {fell} samples fell") } else { String::new() }
    )]
    TooFewSamples {
        usable: usize,
        degree: usize,
        coeffs: usize,
        fell: usize,
    },
    #[error("sample {index} at z = {z:?} has a non-finite value {value:?}")]
    NonFiniteValue {
        index: usize,
        z: [f64; 2],
        value: [f64; 2],
    },
    #[error("sample {index} has a non-finite point z = {z:?}")]
    NonFinitePoint { index: usize, z: [f64; 2] },
    #[error("scale {0:?} must have finite positive components")]
    BadScale([f64; 2]),
    #[error(
        "region centre {center:?}, half-width {half_width:?}: need finite centre and finite positive half-widths"
    )]
    BadRegion {
        center: [f64; 2],
        half_width: [f64; 2],
    },
    #[error(
        "degree {degree} fit is numerically rank-deficient: {usable} samples, {coeffs} coefficients, \
         numerical rank {rank}, condition number {cond:.3e} of the scaled design matrix (limit {limit:.0e})"
    )]
    RankDeficient {
        degree: usize,
        usable: usize,
        coeffs: usize,
        rank: usize,
        cond: f64,
        limit: f64,
    },
    #[error("the SVD of the degree-{degree} design matrix did not converge")]
    SvdFailed { degree: usize },
    #[error("empty degree range {start}..={end}")]
    EmptyDegreeRange { start: usize, end: usize },
    #[error("need at least 2 usable samples to hold some out, have {0}")]
    TooFewToSplit(usize),
    #[error("no candidate degree could be fitted on the training split: {}", .0.join("; "))]
    NoCandidate(Vec<String>),
}

/// The usable samples: `(z, value)` for every `Ok` sample, after checking that every point and
/// every value is finite. Errors with [`FitError::NoSamples`] / [`FitError::AllFell`] when there
/// is nothing to fit.
/// A usable sample: the point and the map's value there.
pub(crate) type Datum = ([f64; 2], [f64; 2]);

pub(crate) fn usable(samples: &[Sample]) -> Result<Vec<Datum>, FitError> {
    if samples.is_empty() {
        return Err(FitError::NoSamples);
    }
    let mut out = Vec::with_capacity(samples.len());
    for (index, s) in samples.iter().enumerate() {
        if let Ok(v) = &s.value {
            if !(s.z[0].is_finite() && s.z[1].is_finite()) {
                return Err(FitError::NonFinitePoint { index, z: s.z });
            }
            if !(v[0].is_finite() && v[1].is_finite()) {
                return Err(FitError::NonFiniteValue {
                    index,
                    z: s.z,
                    value: *v,
                });
            }
            out.push((s.z, *v));
        }
    }
    if out.is_empty() {
        return Err(FitError::AllFell(samples.len()));
    }
    Ok(out)
}

pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
