//! Libraries of *sampled* stride maps, whatever computes them: each primitive's map
//! ρp: ℝ² → ℝ² is a function `z ↦ Result<ρp(z), fall>` (the built-in biped's integrator, an
//! external simulator behind the sampler protocol, `crate::sampler`), or a fixed set of rows
//! (`certify --samples`). This module is the part the built-in biped and every user's robot
//! share:
//!
//! 1. [`newton_fixed_point`]: Newton on ρ(z) − z = 0 with a central-difference Jacobian, and
//!    [`exact_fixed_point`]: the short rational z*p near it;
//! 2. [`grow`]: sample each map on a box around z*p ([`crate::fit::design_points`], cached),
//!    fit polynomials (degree by held-out error), shift each fit so that the rational z*p is an
//!    exact fixed point, certify ([`crate::certify::certify_library`]); then grow the sampled
//!    regions — ellipses of the certified basins, then `growth`× larger — while no sample falls,
//!    the fit residual stays within `max_residual_share` of δ and the margin it leaves,
//!    δ − max_p(e_p + shift), grows.
//!
//! What is certified is the *fitted* maps; how well they stand for the true maps is empirical
//! evidence (the [`PrimitiveFit`]s), which the kernel does not check.

use crate::certify::Certified;
use crate::fit::{
    Cache, Design, FitReport, PolyFit, Region, Sample, design_points, fit_select,
    sample_cached_checked,
};
use crate::library::{Kappa, Library, Primitive, Settings, from_deviation};
use crate::poly::{Monomial, Polynomial};
use crate::rational::{round_to_denominator, simplest_within, to_f64};
use num_bigint::BigInt;
use num_rational::BigRational;
use serde::{Deserialize, Serialize};

/// A stride map as the sampler sees it: `Err` is a fall (recorded, never fitted).
pub type StrideMap<'a> = dyn Fn([f64; 2]) -> Result<[f64; 2], String> + Sync + 'a;

/// How the maps are sampled and fitted and how the regions grow (the built-in biped's values
/// are the defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplingSettings {
    /// Half-widths of the first sampled box around z*p.
    pub half_width: [f64; 2],
    /// Chebyshev–Lobatto points per axis.
    pub per_axis: usize,
    /// Candidate fit degrees (chosen by held-out error).
    pub min_degree: usize,
    pub max_degree: usize,
    /// Fit coefficients are rounded to multiples of 2^-bits.
    pub coefficient_bits: u32,
    /// Each growth step samples ellipses `growth`× (in each axis) the last certified basins.
    pub growth: f64,
    /// Most growth steps.
    pub growth_steps: usize,
    /// A grown region is kept only while max_p (e_p + shift) ≤ this share of δ.
    pub max_residual_share: f64,
}

impl Default for SamplingSettings {
    fn default() -> Self {
        SamplingSettings {
            half_width: [0.11, 0.165],
            per_axis: 15,
            min_degree: 1,
            max_degree: 5,
            coefficient_bits: 40,
            growth: 1.1,
            growth_steps: 8,
            max_residual_share: 0.5,
        }
    }
}

impl SamplingSettings {
    /// Refuses settings the pipeline cannot use, naming the field.
    pub fn check(&self) -> Result<(), String> {
        if !self.half_width.iter().all(|w| w.is_finite() && *w > 0.0) {
            return Err(format!(
                "half_width {:?}: need two finite positive numbers",
                self.half_width
            ));
        }
        if !(3..=40).contains(&self.per_axis) {
            return Err(format!("per_axis = {}: need 3 ..= 40", self.per_axis));
        }
        if self.min_degree < 1 || self.min_degree > self.max_degree || self.max_degree > 8 {
            return Err(format!(
                "degrees {}..={}: need 1 ≤ min_degree ≤ max_degree ≤ 8",
                self.min_degree, self.max_degree
            ));
        }
        if !(8..=60).contains(&self.coefficient_bits) {
            return Err(format!(
                "coefficient_bits = {}: need 8 ..= 60",
                self.coefficient_bits
            ));
        }
        if !(self.growth.is_finite() && self.growth >= 1.0) {
            return Err(format!("growth = {}: need ≥ 1", self.growth));
        }
        if !(self.max_residual_share > 0.0 && self.max_residual_share <= 1.0) {
            return Err(format!(
                "max_residual_share = {}: need (0, 1]",
                self.max_residual_share
            ));
        }
        Ok(())
    }
}

/// The certification choices, as text (the library-file spelling).
#[derive(Clone, Debug, PartialEq)]
pub struct CertifyChoices<'a> {
    /// Common decay λ ("auto" when `None`).
    pub decay: Option<&'a str>,
    /// "auto", "max-margin" or an exact number.
    pub kappa: &'a str,
    pub epsilon: Option<&'a str>,
    /// "each", "common", "equation", "auto".
    pub lyapunov: &'a str,
    /// "every-stride" or "max-chatter".
    pub switching: &'a str,
}

/// The library settings of fitted maps from the certification choices (relative tolerance
/// 1e-5, N̄a with denominator 4).
pub fn library_settings(c: &CertifyChoices) -> Result<Settings, String> {
    let exact = |what: &str, s: &str| {
        crate::rational::parse_rational(s).map_err(|e| format!("{what}: {e}"))
    };
    Ok(Settings {
        switching: crate::library::SwitchingTarget::parse(c.switching)
            .ok_or_else(|| format!("switching: unknown target {:?}", c.switching))?,
        kappa: match c.kappa {
            "auto" => Kappa::Auto,
            "max-margin" => Kappa::MaxMargin,
            other => Kappa::Value(exact("kappa", other)?),
        },
        epsilon: c.epsilon.map(|e| exact("epsilon", e)).transpose()?,
        decay: match c.decay {
            None | Some("auto") => None,
            Some(d) => Some(exact("decay", d)?),
        },
        rel_tol: 1e-5,
        na_denominator: 4,
        lyapunov: crate::library::LyapunovMode::parse(c.lyapunov)
            .ok_or_else(|| format!("lyapunov: unknown mode {:?}", c.lyapunov))?,
    })
}

/// A float fixed point found by [`newton_fixed_point`].
#[derive(Clone, Debug)]
pub struct Newton {
    pub z: [f64; 2],
    /// ‖ρ(z) − z‖.
    pub residual: f64,
    /// The central-difference Jacobian at `z`.
    pub jacobian: [[f64; 2]; 2],
    pub iterations: usize,
}

/// Central-difference Jacobian of `map` at z (step `h` relative to |z_c|, at least `h`).
pub fn central_jacobian(map: &StrideMap, z: [f64; 2], h: f64) -> Result<[[f64; 2]; 2], String> {
    central_jacobian_of(map, z, h)
}

/// [`central_jacobian`] for a map with any error type (the biped's `Fell`).
pub fn central_jacobian_of<E>(
    map: impl Fn([f64; 2]) -> Result<[f64; 2], E>,
    z: [f64; 2],
    h: f64,
) -> Result<[[f64; 2]; 2], E> {
    let mut j = [[0.0; 2]; 2];
    for c in 0..2 {
        let e = h * z[c].abs().max(1.0);
        let mut zp = z;
        let mut zm = z;
        zp[c] += e;
        zm[c] -= e;
        let (fp, fm) = (map(zp)?, map(zm)?);
        for r in 0..2 {
            j[r][c] = (fp[r] - fm[r]) / (2.0 * e);
        }
    }
    Ok(j)
}

/// Newton on `ρ(z) − z = 0` from `z0` (central-difference Jacobian with step `h`, steps longer
/// than 0.5 damped), to `‖ρ(z) − z‖ < tol`, at most 30 iterations.
pub fn newton_fixed_point(
    map: &StrideMap,
    z0: [f64; 2],
    tol: f64,
    h: f64,
) -> Result<Newton, String> {
    let mut z = z0;
    for it in 0..30 {
        let f = map(z).map_err(|e| format!("at z = {z:?}: {e}"))?;
        let r = [f[0] - z[0], f[1] - z[1]];
        let res = r[0].hypot(r[1]);
        let j = central_jacobian(map, z, h)?;
        if res < tol {
            return Ok(Newton {
                z,
                residual: res,
                jacobian: j,
                iterations: it,
            });
        }
        // (J − I) Δ = −r
        let a = [[j[0][0] - 1.0, j[0][1]], [j[1][0], j[1][1] - 1.0]];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if det.abs() < 1e-14 {
            return Err("J − I is singular: no isolated fixed point".into());
        }
        let dz = [
            -(a[1][1] * r[0] - a[0][1] * r[1]) / det,
            -(-a[1][0] * r[0] + a[0][0] * r[1]) / det,
        ];
        // damp large steps
        let n = dz[0].hypot(dz[1]);
        let scale = if n > 0.5 { 0.5 / n } else { 1.0 };
        z = [z[0] + scale * dz[0], z[1] + scale * dz[1]];
    }
    Err(format!("Newton did not converge from {z0:?}"))
}

/// The shortest rational within 1e-12 of each coordinate of `z`, and its float value.
pub fn exact_fixed_point(z: [f64; 2]) -> Result<(Vec<BigRational>, [f64; 2]), String> {
    let zq: Vec<BigRational> = z
        .iter()
        .map(|&x| simplest_within(x, 1e-12).ok_or("non-finite fixed point"))
        .collect::<Result<_, _>>()?;
    let zc = [to_f64(&zq[0]), to_f64(&zq[1])];
    Ok((zq, zc))
}

/// Where a primitive's samples come from.
pub enum Samples<'a> {
    /// A map to sample on designed points (and the grown regions).
    Map(&'a StrideMap<'a>),
    /// Given rows (`certify --samples`): fitted as they are on the box about z*p that they
    /// cover; no region growth.
    Given(Vec<Sample>),
}

/// One primitive to sample, fit and certify.
pub struct SampledPrimitive<'a> {
    pub name: String,
    pub samples: Samples<'a>,
    /// The float fixed point (Newton's, or the fit's for given samples).
    pub fixed_point_float: [f64; 2],
    /// The short rational z*p and its float value (the centre of every sampled region).
    pub zq: Vec<BigRational>,
    pub zc: [f64; 2],
    /// Half-widths of the first sampled box.
    pub half_width: [f64; 2],
}

/// What the maps are, for the library and the cache.
pub struct Source<'a> {
    /// The library's name (in the certificate).
    pub library_name: String,
    /// The certificate's model hash: it must pin down the true maps and their sampling.
    pub model_hash: String,
    /// The cache key's first part (the kind of map: the built-in biped, a sampler, …).
    pub cache_domain: &'a [u8],
    /// Run after every batch of samples, before it is cached: an `Err` aborts the build (an
    /// external sampler that broke: its failed answers are not falls).
    pub health: &'a dyn Fn() -> Result<(), String>,
}

/// The empirical evidence of one primitive's fit.
#[derive(Clone, Debug, Serialize)]
pub struct PrimitiveFit {
    pub name: String,
    pub fixed_point_float: [f64; 2],
    pub region: Region,
    pub fit: FitReport,
    /// |ρ̂(z*) − z*| removed by the exact-fixed-point shift.
    pub fixed_point_shift: f64,
    #[serde(skip)]
    pub samples_from_cache: bool,
}

/// One step of the region growth, for the evidence: the regions tried and what happened.
#[derive(Clone, Debug, Serialize)]
pub struct GrowthStep {
    /// Areas of the sampled regions, one per gait.
    pub region_areas: Vec<f64>,
    /// Areas of the certified basins (when certified).
    pub basin_areas: Vec<f64>,
    /// δ of the certificate (when certified).
    pub delta: Option<f64>,
    /// max_p (e_p + shift) / δ (when certified).
    pub residual_share: Option<f64>,
    /// "accepted", or why the growth stopped here.
    pub outcome: String,
}

/// The library [`grow`] settled on.
pub struct Grown {
    pub library: Library,
    pub fits: Vec<PrimitiveFit>,
    /// The region growth, step by step (the last entry says what stopped it).
    pub growth: Vec<GrowthStep>,
    /// The certification of `library` (deterministic: [`crate::certify::certify_library`]
    /// of it gives the same).
    pub certified: Certified,
}

/// max_p (e_p + fixed-point shift): the empirical bound on |ρ_true − ρ_certified|.
pub fn residual_bound(fits: &[PrimitiveFit]) -> f64 {
    fits.iter()
        .map(|e| e.fit.residual_bound + e.fixed_point_shift)
        .fold(0.0, f64::max)
}

/// Why a region could not be used.
enum RegionFailure {
    /// Some samples fell: the true map is not defined on the whole region.
    Fell {
        gait: String,
        fell: usize,
        of: usize,
    },
    Other(String),
    /// The source broke (see [`Source::health`]): abort.
    Fatal(String),
}

/// The fit `ρ̂` in deviation coordinates about the rational z*, its constant term dropped so
/// that z* is an exact fixed point; returns the map and the size of the dropped shift.
fn shifted_fit(
    fit: &PolyFit,
    zq: &[BigRational],
    zc: [f64; 2],
    bits: u32,
) -> Result<(Vec<Polynomial<BigRational>>, f64), String> {
    let den = BigInt::from(1u64) << bits as usize;
    let mut shift = 0.0f64;
    let mut dev = Vec::new();
    for (comp, &zc_comp) in zc.iter().enumerate() {
        let mut terms = Vec::new();
        for (k, &(i, j)) in fit.monomials.iter().enumerate() {
            let c = fit.coeffs[comp][k];
            if i == 0 && j == 0 {
                shift = shift.hypot(c - zc_comp);
                continue;
            }
            let cq = round_to_denominator(c, &den).ok_or("non-finite fit coefficient")?;
            terms.push((Monomial::new(vec![i, j]), cq));
        }
        dev.push(Polynomial::from_terms(2, terms));
    }
    Ok((from_deviation(&dev, zq), shift))
}

/// Samples one primitive on `region` (or takes its given rows), fits it, and shifts the fit to
/// the exact fixed point.
fn fit_primitive(
    p: &SampledPrimitive,
    region: Region,
    sampling: &SamplingSettings,
    source: &Source,
    cache: Option<&Cache>,
) -> Result<(Primitive, PrimitiveFit), RegionFailure> {
    let (samples, hit) = match &p.samples {
        Samples::Given(rows) => (rows.clone(), false),
        Samples::Map(map) => {
            let design = if region.ellipse.is_some() {
                Design::ChebyshevDisk {
                    per_axis: sampling.per_axis,
                }
            } else {
                Design::Chebyshev {
                    per_axis: sampling.per_axis,
                }
            };
            let points = design_points(&region, &design);
            let region_json = serde_json::to_string(&region).expect("a region serialises");
            let key = Cache::key(&[
                source.cache_domain,
                source.model_hash.as_bytes(),
                p.name.as_bytes(),
                region_json.as_bytes(),
            ]);
            let r = sample_cached_checked(
                map,
                &points,
                cache,
                &key,
                &format!("sampling ρ_{}", p.name),
                source.health,
            )
            .map_err(RegionFailure::Fatal)?;
            if let Some(w) = &r.corrupt {
                eprintln!("{w}");
            }
            (r.samples, r.hit)
        }
    };
    let fell = samples.iter().filter(|s| s.fell()).count();
    if fell > 0 {
        // A basin inside the region could contain states from which the robot falls; the
        // fit knows nothing there. Refuse rather than certify around them.
        return Err(RegionFailure::Fell {
            gait: p.name.clone(),
            fell,
            of: samples.len(),
        });
    }
    let (fit, report) = fit_select(&samples, &region, sampling.min_degree..=sampling.max_degree)
        .map_err(|e| RegionFailure::Other(format!("gait {}: {e}", p.name)))?;
    if std::env::var_os("SAFESWITCH_DEBUG_BASINS").is_some() {
        eprintln!(
            "fit {}: degree {}, max residual {:.3e}, held-out {:.3e}, candidates {:?}",
            p.name,
            report.degree,
            report.max_residual,
            report.heldout_max_residual,
            report.candidates
        );
    }
    let (map, shift) =
        shifted_fit(&fit, &p.zq, p.zc, sampling.coefficient_bits).map_err(RegionFailure::Other)?;
    let (within_box, within_ellipse) = match region.ellipse {
        None => (Some(region.half_width.to_vec()), None),
        Some(r) => (None, Some(r.iter().map(|row| row.to_vec()).collect())),
    };
    Ok((
        Primitive {
            name: p.name.clone(),
            map,
            fixed_point: p.zq.clone(),
            decay: None,
            lyapunov: None,
            within_box,
            within_ellipse,
        },
        PrimitiveFit {
            name: p.name.clone(),
            fixed_point_float: p.fixed_point_float,
            region,
            fit: report,
            fixed_point_shift: shift,
            samples_from_cache: hit,
        },
    ))
}

/// The region of given rows: the largest box about `zc` inside their bounding box.
pub fn given_region(zc: [f64; 2], rows: &[Sample]) -> Result<Region, String> {
    let mut hw = [f64::INFINITY; 2];
    for i in 0..2 {
        let lo = rows.iter().map(|s| s.z[i]).fold(f64::INFINITY, f64::min);
        let hi = rows
            .iter()
            .map(|s| s.z[i])
            .fold(f64::NEG_INFINITY, f64::max);
        hw[i] = (zc[i] - lo).min(hi - zc[i]);
    }
    if !hw.iter().all(|w| w.is_finite() && *w > 0.0) {
        return Err(format!(
            "the rows do not surround the fixed point {zc:?} (the largest box about it inside their bounding box has half-widths {hw:?})"
        ));
    }
    Ok(Region::new(zc, hw))
}

pub fn region_area(r: &Region) -> f64 {
    match r.ellipse {
        None => 4.0 * r.half_width[0] * r.half_width[1],
        Some(m) => std::f64::consts::PI / (m[0][0] * m[1][1] - m[0][1] * m[1][0]).sqrt(),
    }
}

fn growth_step(fits: &[PrimitiveFit], certified: &Certified, outcome: String) -> GrowthStep {
    let delta = to_f64(&certified.claims.delta);
    GrowthStep {
        region_areas: fits.iter().map(|e| region_area(&e.region)).collect(),
        basin_areas: certified
            .basins
            .iter()
            .map(|b| crate::basin::volume(&b.certificate))
            .collect(),
        delta: Some(delta),
        residual_share: Some(residual_bound(fits) / delta),
        outcome,
    }
}

/// The regions of the first round: each primitive's box (or its given rows' box).
fn first_regions(primitives: &[SampledPrimitive]) -> Result<Vec<Region>, String> {
    primitives
        .iter()
        .map(|p| match &p.samples {
            Samples::Map(_) => Ok(Region::new(p.zc, p.half_width)),
            Samples::Given(rows) => {
                given_region(p.zc, rows).map_err(|e| format!("primitive {}: {e}", p.name))
            }
        })
        .collect()
}

/// Build the library: sample each primitive on its box, fit, certify; then grow the regions
/// (module docs). Given rows are fitted once (no growth).
pub fn grow(
    primitives: &[SampledPrimitive],
    source: &Source,
    sampling: &SamplingSettings,
    settings: &Settings,
    cache: Option<&Cache>,
) -> Result<Grown, String> {
    let assemble = |regions: &[Region]| -> Result<(Library, Vec<PrimitiveFit>), RegionFailure> {
        let mut prims = Vec::new();
        let mut fits = Vec::new();
        for (p, region) in primitives.iter().zip(regions) {
            let (q, e) = fit_primitive(p, *region, sampling, source, cache)?;
            prims.push(q);
            fits.push(e);
        }
        Ok((
            Library {
                name: source.library_name.clone(),
                settings: settings.clone(),
                primitives: prims,
                sha256: source.model_hash.clone(),
            },
            fits,
        ))
    };
    let first = first_regions(primitives)?;
    let (mut best, mut best_fits) = assemble(&first).map_err(|e| match e {
        RegionFailure::Fell { gait, fell, of } => {
            let hw = primitives
                .iter()
                .zip(&first)
                .find(|(p, _)| p.name == gait)
                .map_or([0.0; 2], |(_, r)| r.half_width);
            format!(
                "gait {gait}: {fell} of {of} samples fell inside the sampled box (half-widths {hw:?}); shrink it"
            )
        }
        RegionFailure::Other(m) | RegionFailure::Fatal(m) => m,
    })?;
    eprintln!("certifying the sampled box (basins by SoS, switching bounds) …");
    let mut best_cert =
        crate::certify::certify_library_cached(&best, cache).map_err(|e| e.to_string())?;
    let mut growth = vec![growth_step(
        &best_fits,
        &best_cert,
        "accepted (the initial box)".into(),
    )];
    let can_grow = primitives
        .iter()
        .all(|p| matches!(p.samples, Samples::Map(_)));
    for step in 0..if can_grow { sampling.growth_steps } else { 0 } {
        // the first step only reshapes (the ellipse of the basins), later ones grow
        let factor = if step == 0 { 1.0 } else { sampling.growth };
        let regions: Vec<Region> = primitives
            .iter()
            .zip(&best_cert.basins)
            .map(|(p, b)| {
                let m = &b.certificate.lyapunov;
                let k = 1.0 / (to_f64(&b.certificate.level) * factor * factor);
                let r01 = to_f64(&m[0][1]) * k;
                Region::ellipse(
                    p.zc,
                    [[to_f64(&m[0][0]) * k, r01], [r01, to_f64(&m[1][1]) * k]],
                )
                .expect("a certified P is positive definite")
            })
            .collect();
        eprintln!(
            "region growth step {}: sampling and certifying on ellipses {factor}× the certified basins …",
            step + 1
        );
        let areas: Vec<f64> = regions.iter().map(region_area).collect();
        let stop = |outcome: String| GrowthStep {
            region_areas: areas.clone(),
            basin_areas: Vec::new(),
            delta: None,
            residual_share: None,
            outcome,
        };
        let (candidate, fits) = match assemble(&regions) {
            Ok(c) => c,
            Err(RegionFailure::Fell { gait, fell, of }) => {
                growth.push(stop(format!(
                    "stopped: falls ({fell} of {of} samples of {gait} fell)"
                )));
                break;
            }
            Err(RegionFailure::Other(m)) => {
                growth.push(stop(format!("stopped: fit failed ({m})")));
                break;
            }
            Err(RegionFailure::Fatal(m)) => return Err(m),
        };
        let certified = match crate::certify::certify_library_cached(&candidate, cache) {
            Ok(c) => c,
            Err(e) => {
                growth.push(stop(format!("stopped: certification failed ({e})")));
                break;
            }
        };
        let (delta, residual) = (to_f64(&certified.claims.delta), residual_bound(&fits));
        let (old_delta, old_residual) =
            (to_f64(&best_cert.claims.delta), residual_bound(&best_fits));
        let filled = certified
            .basins
            .iter()
            .all(|b| b.float_upper_level.is_none());
        let share = residual / delta;
        let verdict = if share > sampling.max_residual_share {
            Some(format!(
                "stopped: fit residual {:.0}% of δ (limit {:.0}%)",
                100.0 * share,
                100.0 * sampling.max_residual_share
            ))
        } else if delta - residual <= old_delta - old_residual {
            Some(format!(
                "stopped: δ − e_p = {:.3e} no larger than {:.3e} ({})",
                delta - residual,
                old_delta - old_residual,
                if filled {
                    "the basins fill the regions: the fit residual grows faster than δ"
                } else {
                    "the SoS program limits the basins inside the regions"
                }
            ))
        } else {
            None
        };
        match verdict {
            Some(why) => {
                growth.push(growth_step(&fits, &certified, why));
                break;
            }
            None => {
                growth.push(growth_step(&fits, &certified, "accepted".into()));
                best = candidate;
                best_fits = fits;
                best_cert = certified;
            }
        }
    }
    Ok(Grown {
        library: best,
        fits: best_fits,
        growth,
        certified: best_cert,
    })
}
