//! Degree selection by held-out error, and the empirical error evidence of a fit.

use super::poly::fit_points;
use super::{Datum, FitError, PolyFit, Region, Sample, dist, usable};
use crate::sim::rng::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Seed of the shuffle that splits the usable samples into training and held-out sets.
const SPLIT_SEED: u64 = 0x5AFE_5817_C4F1_7000;
/// One in `HOLDOUT_EVERY` usable samples is held out (at least one, never all).
const HOLDOUT_EVERY: usize = 4;
/// Neighbours per sample in the Lipschitz estimate.
const NEIGHBOURS: usize = 8;
/// Grid nodes per axis in the covering-radius computation.
const COVER_GRID: usize = 201;

/// Evidence about a fit ρ̂ of ρ over a region. **EMPIRICAL — not a proof, and not something
/// the proof kernel checks.** Every number is computed from finitely many samples of ρ;
/// `residual_bound` is a bound on |ρ − ρ̂| over the region only *if* the residual's true
/// Lipschitz constant does not exceed the estimate `residual_lipschitz`, which the samples
/// cannot guarantee. Residuals are Euclidean norms in ℝ²: |r(z)| = ‖ρ(z) − ρ̂(z)‖₂.
///
/// Known failure mode: where the design is thin (the unsampled corners of a Latin hypercube)
/// the fit extrapolates, the residual grows faster than any slope seen between neighbouring
/// samples, and the true error can exceed `residual_bound` (about 2× in a test example).
/// On Chebyshev tensor grids, which contain the corners, the tests' examples are covered with
/// a margin of 1.5–6×.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FitReport {
    /// The chosen total degree.
    pub degree: usize,
    /// Usable samples in the training split (used to compare degrees).
    pub train_samples: usize,
    /// Usable samples in the held-out split (a seeded shuffle holds out one in four).
    pub heldout_samples: usize,
    /// Samples where ρ failed (the robot fell); never fitted.
    pub fell: usize,
    /// Max residual of the chosen degree's training-split fit on the training split.
    pub train_max_residual: f64,
    /// Max residual of the chosen degree's training-split fit on the held-out split.
    pub heldout_max_residual: f64,
    /// RMS residual of the same fit on the held-out split: √(Σ|r|² / n_heldout).
    pub heldout_rms: f64,
    /// Per candidate degree that could be fitted on the training split: (degree, held-out max
    /// residual).
    pub candidates: Vec<(usize, f64)>,
    /// Candidate degrees that could not be fitted on the training split, and why.
    pub skipped: Vec<(usize, String)>,
    /// Max residual of the FINAL fit (all usable samples, chosen degree) over all usable
    /// samples: max_s |r(s)|.
    pub max_residual: f64,
    /// Estimate L̂ of the Lipschitz constant of the final residual r(z) = ρ(z) − ρ̂(z):
    /// max over each usable sample a and its nearest usable neighbours b of
    /// |r(a) − r(b)| / |a − b|. This can only under-estimate the true constant on the sampled
    /// pairs, and says nothing about ρ between samples.
    pub residual_lipschitz: f64,
    /// Covering radius h of the usable sample points in the region: an upper bound on
    /// max_{z ∈ region} min_s |z − s|, computed as the max over a 201×201 grid of the region of
    /// the distance to the nearest usable sample, plus half the grid cell's diagonal (every z
    /// is within that of a grid node, so h is an upper bound for the point set, not an
    /// estimate). Falls leave holes and so enlarge h.
    pub covering_radius: f64,
    /// e_p = max_residual + residual_lipschitz · covering_radius. If |r| were L̂-Lipschitz,
    /// then for every z in the region, with s its nearest usable sample (|z − s| ≤ h),
    /// |r(z)| ≤ |r(s)| + L̂·|z − s| ≤ e_p. This is the empirical bound on |ρ − ρ̂| over the
    /// region handed to the certificate.
    pub residual_bound: f64,
    /// How the numbers were obtained, in words.
    pub method: String,
}

/// Euclidean residuals |ρ(z) − ρ̂(z)| at the usable samples, in sample order, with their points.
pub fn sample_residuals(fit: &PolyFit, samples: &[Sample]) -> Vec<([f64; 2], f64)> {
    samples
        .iter()
        .filter_map(|s| s.value.as_ref().ok().map(|v| (s.z, residual(fit, s.z, *v))))
        .collect()
}

fn residual_vec(fit: &PolyFit, z: [f64; 2], v: [f64; 2]) -> [f64; 2] {
    let p = fit.eval(z);
    [v[0] - p[0], v[1] - p[1]]
}

fn residual(fit: &PolyFit, z: [f64; 2], v: [f64; 2]) -> f64 {
    let r = residual_vec(fit, z, v);
    r[0].hypot(r[1])
}

/// Lipschitz estimate of a vector field r known at `points`: the max over every point a and
/// its `neighbours` nearest other points b (Euclidean, distinct positions only) of
/// ‖r(a) − r(b)‖₂ / ‖a − b‖₂. 0 for fewer than two distinct points. Empirical: a lower bound
/// on the true Lipschitz constant of r, not an upper one.
pub fn residual_lipschitz(points: &[[f64; 2]], r: &[[f64; 2]], neighbours: usize) -> f64 {
    assert_eq!(points.len(), r.len());
    (0..points.len())
        .into_par_iter()
        .map(|a| {
            let mut near: Vec<(f64, usize)> = (0..points.len())
                .filter(|&b| b != a)
                .map(|b| (dist(points[a], points[b]), b))
                .filter(|&(d, _)| d > 0.0)
                .collect();
            let k = neighbours.min(near.len());
            if k == 0 {
                return 0.0;
            }
            near.select_nth_unstable_by(k - 1, |x, y| x.0.total_cmp(&y.0));
            near[..k]
                .iter()
                .map(|&(d, b)| dist(r[a], r[b]) / d)
                .fold(0.0, f64::max)
        })
        .reduce(|| 0.0, f64::max)
}

/// Upper bound on the covering radius max_{z ∈ region} min_{p ∈ points} |z − p|: the max over a
/// `grid`×`grid` lattice of the region's bounding box (corners included; for an ellipse only
/// the nodes inside it) of the distance to the nearest point, plus half the lattice cell's
/// diagonal (for an ellipse a whole diagonal: a point near its boundary is within one diagonal
/// of a node inside, for cells much smaller than the ellipse). Infinite for no points.
pub fn covering_radius(region: &Region, points: &[[f64; 2]], grid: usize) -> f64 {
    if points.is_empty() {
        return f64::INFINITY;
    }
    let grid = grid.max(2);
    let lo = region.lo();
    let step = [
        2.0 * region.half_width[0] / (grid - 1) as f64,
        2.0 * region.half_width[1] / (grid - 1) as f64,
    ];
    let node = |k: usize, axis: usize| {
        if k == grid - 1 {
            region.hi()[axis]
        } else {
            lo[axis] + step[axis] * k as f64
        }
    };
    let max_nearest = (0..grid)
        .into_par_iter()
        .map(|i| {
            let z0 = node(i, 0);
            (0..grid)
                .filter(|&j| region.contains([z0, node(j, 1)]))
                .map(|j| {
                    let z = [z0, node(j, 1)];
                    points
                        .iter()
                        .map(|&p| dist(z, p))
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(0.0, f64::max)
        })
        .reduce(|| 0.0, f64::max);
    // a point of an ellipse may have its nearest node outside it: allow a whole diagonal
    let cell = if region.ellipse.is_some() { 1.0 } else { 0.5 };
    max_nearest + cell * step[0].hypot(step[1])
}

/// Fits polynomials of each degree in `degrees` and reports empirical evidence for the best.
///
/// 1. The usable (`Ok`) samples are shuffled with a fixed seed (deterministic in the sample
///    order) and one in four is held out (at least one, never all).
/// 2. Each candidate degree is fitted on the training split ([`crate::fit::fit`], centre and
///    scale from `region`); degrees with too few training samples or a rank-deficient design
///    are skipped (listed in `skipped`).
/// 3. The degree with the least held-out max residual wins; among degrees within rounding of
///    the best (1024·ε·max|ρ| above it) the lowest is taken, so an exact polynomial of degree
///    d is reported as degree d rather than as any higher degree that also fits it exactly.
/// 4. The chosen degree is refitted on ALL usable samples; that fit is returned, and the
///    report gives its residual evidence (see [`FitReport`]).
pub fn fit_select(
    samples: &[Sample],
    region: &Region,
    degrees: std::ops::RangeInclusive<usize>,
) -> Result<(PolyFit, FitReport), FitError> {
    region.check()?;
    if degrees.is_empty() {
        return Err(FitError::EmptyDegreeRange {
            start: *degrees.start(),
            end: *degrees.end(),
        });
    }
    let data = usable(samples)?;
    let fell = samples.len() - data.len();
    let n = data.len();
    if n < 2 {
        return Err(FitError::TooFewToSplit(n));
    }
    let center = region.center;
    let scale = region.half_width;

    // Deterministic split.
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = Rng::new(SPLIT_SEED);
    for i in (1..n).rev() {
        let j = rng.below(i + 1);
        order.swap(i, j);
    }
    let n_held = (n / HOLDOUT_EVERY).clamp(1, n - 1);
    let mut held_idx = order[..n_held].to_vec();
    let mut train_idx = order[n_held..].to_vec();
    held_idx.sort_unstable();
    train_idx.sort_unstable();
    let train: Vec<_> = train_idx.iter().map(|&i| data[i]).collect();
    let held: Vec<_> = held_idx.iter().map(|&i| data[i]).collect();

    let max_res = |f: &PolyFit, set: &[Datum]| {
        set.iter()
            .map(|&(z, v)| residual(f, z, v))
            .fold(0.0, f64::max)
    };

    let mut candidates = Vec::new();
    let mut skipped = Vec::new();
    let mut fits = Vec::new();
    for d in degrees.clone() {
        match fit_points(&train, center, scale, d, fell) {
            Ok(f) => {
                candidates.push((d, max_res(&f, &held)));
                fits.push(f);
            }
            Err(e) => skipped.push((d, e.to_string())),
        }
    }
    if candidates.is_empty() {
        return Err(FitError::NoCandidate(
            skipped
                .iter()
                .map(|(d, e)| format!("degree {d}: {e}"))
                .collect(),
        ));
    }
    let best = candidates.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
    let vmax = data
        .iter()
        .map(|(_, v)| v[0].abs().max(v[1].abs()))
        .fold(0.0, f64::max);
    let tol = 1024.0 * f64::EPSILON * vmax;
    let pick = candidates
        .iter()
        .position(|c| c.1 <= best + tol)
        .expect("the best candidate qualifies");
    let degree = candidates[pick].0;
    let sel = &fits[pick];
    let train_max_residual = max_res(sel, &train);
    let heldout_max_residual = candidates[pick].1;
    let heldout_rms = (held
        .iter()
        .map(|&(z, v)| residual(sel, z, v).powi(2))
        .sum::<f64>()
        / held.len() as f64)
        .sqrt();

    let final_fit = fit_points(&data, center, scale, degree, fell)?;
    let pts: Vec<[f64; 2]> = data.iter().map(|d| d.0).collect();
    let rv: Vec<[f64; 2]> = data
        .iter()
        .map(|&(z, v)| residual_vec(&final_fit, z, v))
        .collect();
    let max_residual = rv.iter().map(|r| r[0].hypot(r[1])).fold(0.0, f64::max);
    let lip = residual_lipschitz(&pts, &rv, NEIGHBOURS);
    let h = covering_radius(region, &pts, COVER_GRID);
    let residual_bound = max_residual + lip * h;

    let mut method = format!(
        "EMPIRICAL evidence, not a proof: total-degree least squares (thin SVD of scaled monomials, \
         faer); degree {degree} chosen from {}..={} by held-out max residual on a seeded shuffle \
         holding out {n_held} of {n} usable samples, then refitted on all {n}; \
         e_p = max sample residual + L·h with L the max |Δr|/|Δz| over each sample's \
         {NEIGHBOURS} nearest neighbours and h the covering radius ({COVER_GRID}² grid + half cell diagonal)",
        degrees.start(),
        degrees.end(),
    );
    if fell > 0 {
        method.push_str(&format!(
            "; {fell} of {} samples fell: ρ is not defined everywhere in the region",
            samples.len()
        ));
    }
    let report = FitReport {
        degree,
        train_samples: train.len(),
        heldout_samples: held.len(),
        fell,
        train_max_residual,
        heldout_max_residual,
        heldout_rms,
        candidates,
        skipped,
        max_residual,
        residual_lipschitz: lip,
        covering_radius: h,
        residual_bound,
        method,
    };
    Ok((final_fit, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coeff_count_matches_monomials() {
        for d in 0..8 {
            assert_eq!(
                super::super::monomials(d).len(),
                super::super::num_coeffs(d)
            );
        }
    }

    #[test]
    fn covering_radius_of_centre_is_half_diagonal() {
        let r = Region::new([0.0, 0.0], [1.0, 1.0]);
        let h = covering_radius(&r, &[[0.0, 0.0]], 11);
        let exact = 2f64.sqrt();
        assert!(h >= exact && h < exact + 0.2, "{h}");
    }
}
