//! The built-in biped library: each gait's restricted Poincaré map ρp is sampled on a box
//! around its fixed point (in parallel, cached on disk), fitted by a polynomial, shifted so
//! that a rational z*p is an exact fixed point, and handed to the same certify pipeline as a
//! polynomial library. The basin search is limited to the largest `{Vp ≤ c}` inside the box.
//!
//! What the certificate proves is about the *fitted* maps. How well they stand for the true
//! maps is empirical evidence, recorded under `evidence`: the fit residual bound `ep` (the final
//! fit's largest residual over all samples plus a Lipschitz inflation between samples; held-out
//! errors choose the degree) and the force sensitivity (how far ρp
//! moves per N·s of stride-integrated force at the pelvis). The true switched system is a
//! disturbed version of the certified one with `|d_k| ≤ ep + S·|∫F dt|`; it is inside the
//! certificate while that stays below δ.

use super::dynamics::ConstantForce;
use super::force::ForceGain;
use super::gait::{Gait, GaitFile};
use super::model::{BUILTIN_URDF, Biped};
use super::stride::{StepOptions, stride};
use crate::fit::{Cache, Design, FitReport, Region, design_points, fit_select, sample_cached};
use crate::library::{Kappa, Library, Primitive, Settings, from_deviation};
use crate::poly::{Monomial, Polynomial};
use crate::rational::{round_to_denominator, simplest_within, to_f64};
use num_bigint::BigInt;
use num_rational::BigRational;
use serde::Serialize;

/// How the library is built.
#[derive(Clone, Debug, Serialize)]
pub struct BipedLibrarySettings {
    /// Half-widths of the sampled box around z*p, rad/s.
    pub half_width: [f64; 2],
    /// Chebyshev–Lobatto points per axis.
    pub per_axis: usize,
    /// Candidate fit degrees (chosen by held-out error). At most 5: the degree-6 fits of the
    /// event-controlled maps give SDPs the solver cannot finish (a basin of level ~1e-8).
    pub min_degree: usize,
    pub max_degree: usize,
    /// Fit coefficients are rounded to multiples of 2^-bits.
    pub coefficient_bits: u32,
    /// Force magnitude of the sensitivity probe, N.
    pub force_probe: f64,
    /// The force of the profile runs that measure the force gain's remainder; the largest
    /// force bound F̄ the certificate may state, N.
    pub force_bound_probe: f64,
    /// Common decay λ of the basin search ("auto" — halfway between each V's linear rate and
    /// 1 — when None). The default 1/2: the event-controlled gaits contract at 0.2 per stride
    /// (V at 0.04), and the basins are limited by the sampled regions, not by the SoS, so a
    /// fast decay costs almost no basin and shortens N̄a = ln μ / ln(ε/λ) (README, "the decay
    /// λ").
    pub decay: Option<String>,
    /// κ: "auto" (largest N̄0, then smallest N̄a), "max-margin" (largest nesting slack, hence
    /// δ) or an exact number.
    pub kappa: String,
    /// ε ∈ (λ, 1) of the dwell-time bound (default halfway between λ and 1): larger ε gives
    /// a shorter dwell time N̄a and a smaller margin δ.
    pub epsilon: Option<String>,
    /// Integrator relative tolerance of the stride map.
    pub rtol: f64,
    /// Region growth: each step samples ellipses `growth`× (in each axis) the last certified
    /// basins.
    pub growth: f64,
    /// Most growth steps.
    pub growth_steps: usize,
    /// A grown region is kept only while max_p (e_p + shift) ≤ this share of δ.
    pub max_residual_share: f64,
    /// How the gaits' Lyapunov matrices are chosen ("each", "common", "equation", "auto").
    pub lyapunov: String,
    /// The switching class ("every-stride": every signal, N̄0 = 0, N̄a = 1, κ for the largest
    /// δ; "max-chatter": the paper's largest N̄0).
    pub switching: String,
}

impl Default for BipedLibrarySettings {
    fn default() -> Self {
        BipedLibrarySettings {
            half_width: [0.11, 0.165],
            per_axis: 15,
            min_degree: 1,
            max_degree: 5,
            coefficient_bits: 40,
            force_probe: 5.0,
            force_bound_probe: 2.0,
            decay: Some("1/10".into()),
            kappa: "max-margin".into(),
            epsilon: None,
            rtol: 1e-11,
            growth: 1.1,
            growth_steps: 8,
            max_residual_share: 0.5,
            lyapunov: "common".into(),
            switching: "every-stride".into(),
        }
    }
}

/// The empirical evidence for one gait.
#[derive(Clone, Debug, Serialize)]
pub struct GaitEvidence {
    pub name: String,
    pub fixed_point_float: [f64; 2],
    pub region: Region,
    pub fit: FitReport,
    /// |ρ̂(z*) − z*| removed by the exact-fixed-point shift.
    pub fixed_point_shift: f64,
    /// max over directions of |ρ(z*, F) − ρ(z*, 0)| / (|F|·T), (rad/s) per N·s.
    pub force_sensitivity: f64,
    pub stride_time: f64,
    #[serde(skip)]
    pub samples_from_cache: bool,
}

pub struct BipedLibrary {
    pub library: Library,
    pub evidence: Vec<GaitEvidence>,
    pub settings: BipedLibrarySettings,
    /// The region growth, step by step (the last entry says what stopped it).
    pub growth: Vec<GrowthStep>,
    /// The certification of `library` made while growing (the same as
    /// [`crate::certify::certify_library`] gives: it is deterministic), with the force budget
    /// attached to its disturbance section.
    pub certified: Option<crate::certify::Certified>,
    /// The measured force gains, one per gait (empirical).
    pub force: Vec<ForceGain>,
}

fn sha256_hex(parts: &[&[u8]]) -> String {
    use sha2::Digest;
    let mut h = sha2::Sha256::new();
    for p in parts {
        h.update((p.len() as u64).to_le_bytes());
        h.update(p);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The certificate's model hash: SHA-256 over the URDF, the gait file and the settings that
/// define the true stride maps and their sampling — not the certification settings (Lyapunov
/// mode, switching target, decay, κ, ε), which leave the true maps and the samples alone (so
/// the sample cache serves them all, and `simulate` knows the true maps of any of them).
pub fn model_hash(gait_file: &GaitFile, settings: &BipedLibrarySettings) -> String {
    let sampling = BipedLibrarySettings {
        lyapunov: String::new(),
        switching: String::new(),
        decay: None,
        kappa: String::new(),
        epsilon: None,
        ..settings.clone()
    };
    let settings_json = serde_json::to_string(&sampling).expect("settings serialise");
    sha256_hex(&[
        BUILTIN_URDF.as_bytes(),
        gait_file.to_toml().as_bytes(),
        settings_json.as_bytes(),
    ])
}

/// Whether `hash` is the model hash of the built-in robot and `gait_file` under the default
/// sampling settings (any certification settings: see [`model_hash`]), so that the true maps
/// of such a certificate are the built-in ones.
pub fn is_builtin_model(gait_file: &GaitFile, hash: &str) -> bool {
    model_hash(gait_file, &BipedLibrarySettings::default()) == hash
}

/// What is fixed for a gait whatever region is sampled: its fixed point and force response.
struct GaitSetup<'g> {
    gait: &'g Gait,
    fixed_point_float: [f64; 2],
    /// The short rational fixed point and its float value.
    zq: Vec<BigRational>,
    zc: [f64; 2],
    force_sensitivity: f64,
    stride_time: f64,
}

fn setup<'g>(
    biped: &Biped,
    gait: &'g Gait,
    settings: &BipedLibrarySettings,
    opts: &StepOptions,
) -> Result<GaitSetup<'g>, String> {
    let fp = super::gait::fixed_point(biped, &gait.steps, gait.fixed_point, 1e-11, opts)
        .map_err(|e| format!("gait {}: {e}", gait.name))?;
    if fp.spectral_radius >= 1.0 {
        return Err(format!(
            "gait {} is not stable: spectral radius {:.4} ≥ 1",
            gait.name, fp.spectral_radius
        ));
    }
    // A short rational fixed point within 1e-12 of the float one.
    let zq: Vec<BigRational> =
        fp.z.iter()
            .map(|&x| simplest_within(x, 1e-12).ok_or("non-finite fixed point"))
            .collect::<Result<_, _>>()?;
    let zc = [to_f64(&zq[0]), to_f64(&zq[1])];
    // Force sensitivity at z*: the stride-integrated force is |F|·T.
    let free = stride(biped, &gait.steps, fp.z, &ConstantForce::default(), opts)
        .map_err(|e| format!("gait {}: {e}", gait.name))?;
    let mut sens = 0.0f64;
    for k in 0..8 {
        let a = std::f64::consts::TAU * k as f64 / 8.0;
        let f = [
            settings.force_probe * a.cos(),
            settings.force_probe * a.sin(),
        ];
        let r = stride(biped, &gait.steps, fp.z, &ConstantForce(f), opts).map_err(|e| {
            format!(
                "gait {} under a {:.1} N probe: {e}",
                gait.name, settings.force_probe
            )
        })?;
        let d = (r.z[0] - free.z[0]).hypot(r.z[1] - free.z[1]);
        sens = sens.max(d / (settings.force_probe * free.duration));
    }
    Ok(GaitSetup {
        gait,
        fixed_point_float: fp.z,
        zq,
        zc,
        force_sensitivity: sens,
        stride_time: free.duration,
    })
}

/// Why a region could not be used for a gait.
enum RegionFailure {
    /// Some samples fell: the true map is not defined on the whole region.
    Fell {
        gait: String,
        fell: usize,
        of: usize,
    },
    Other(String),
}

/// Samples one gait's map on `region`, fits it, and shifts the fit to the exact fixed point.
fn fit_gait(
    biped: &Biped,
    g: &GaitSetup,
    region: Region,
    settings: &BipedLibrarySettings,
    opts: &StepOptions,
    model_hash: &str,
    cache: Option<&Cache>,
) -> Result<(Primitive, GaitEvidence), RegionFailure> {
    let gait = g.gait;
    let design = if region.ellipse.is_some() {
        Design::ChebyshevDisk {
            per_axis: settings.per_axis,
        }
    } else {
        Design::Chebyshev {
            per_axis: settings.per_axis,
        }
    };
    let points = design_points(&region, &design);
    let map = |z: [f64; 2]| -> Result<[f64; 2], String> {
        super::gait::rho(biped, &gait.steps, z, opts).map_err(|e| e.to_string())
    };
    let region_json = serde_json::to_string(&region).expect("a region serialises");
    let key = Cache::key(&[
        b"safeswitch biped stride samples v2",
        model_hash.as_bytes(),
        gait.name.as_bytes(),
        region_json.as_bytes(),
    ]);
    let (samples, hit) = sample_cached(
        &map,
        &points,
        cache,
        &key,
        &format!("sampling ρ_{}", gait.name),
    );
    let fell = samples.iter().filter(|s| s.fell()).count();
    if fell > 0 {
        // A basin inside the region could contain states from which the robot falls; the
        // fit knows nothing there. Refuse rather than certify around them.
        return Err(RegionFailure::Fell {
            gait: gait.name.clone(),
            fell,
            of: samples.len(),
        });
    }
    let (fit, report) = fit_select(&samples, &region, settings.min_degree..=settings.max_degree)
        .map_err(|e| RegionFailure::Other(format!("gait {}: {e}", gait.name)))?;
    if std::env::var_os("SAFESWITCH_DEBUG_BASINS").is_some() {
        eprintln!(
            "fit {}: degree {}, max residual {:.3e}, held-out {:.3e}, candidates {:?}",
            gait.name,
            report.degree,
            report.max_residual,
            report.heldout_max_residual,
            report.candidates
        );
    }
    // Deviation coordinates about the rational z*: f(x) = ρ̂(z* + x) − z*, constant term
    // dropped so that f(0) = 0 exactly.
    let den = BigInt::from(1u64) << settings.coefficient_bits as usize;
    let mut shift = 0.0f64;
    let mut dev = Vec::new();
    for (comp, &zc_comp) in g.zc.iter().enumerate() {
        let mut terms = Vec::new();
        for (k, &(i, j)) in fit.monomials.iter().enumerate() {
            let c = fit.coeffs[comp][k];
            if i == 0 && j == 0 {
                shift = shift.hypot(c - zc_comp);
                continue;
            }
            let cq = round_to_denominator(c, &den)
                .ok_or_else(|| RegionFailure::Other("non-finite fit coefficient".into()))?;
            terms.push((Monomial::new(vec![i, j]), cq));
        }
        dev.push(Polynomial::from_terms(2, terms));
    }
    let (within_box, within_ellipse) = match region.ellipse {
        None => (Some(region.half_width.to_vec()), None),
        Some(r) => (None, Some(r.iter().map(|row| row.to_vec()).collect())),
    };
    Ok((
        Primitive {
            name: gait.name.clone(),
            map: from_deviation(&dev, &g.zq),
            fixed_point: g.zq.clone(),
            decay: None,
            lyapunov: None,
            within_box,
            within_ellipse,
        },
        GaitEvidence {
            name: gait.name.clone(),
            fixed_point_float: g.fixed_point_float,
            region,
            fit: report,
            fixed_point_shift: shift,
            force_sensitivity: g.force_sensitivity,
            stride_time: g.stride_time,
            samples_from_cache: hit,
        },
    ))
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

/// Build the library from the robot and its gaits: sample each gait on the box
/// `settings.half_width`, fit, certify; then grow (see [`BipedLibrarySettings::growth`]):
/// sample on the ellipses of the certified basins, then on ellipses `growth`× them, refit,
/// recertify, and keep the new regions while no sample falls, the fit residual stays within
/// `max_residual_share` of δ, and the margin it leaves, δ − max_p(e_p + shift), grows. The certification of the returned library is kept in `certified`.
pub fn build(
    biped: &Biped,
    gait_file: &GaitFile,
    gaits: &[Gait],
    settings: &BipedLibrarySettings,
    cache: Option<&Cache>,
) -> Result<BipedLibrary, String> {
    let opts = StepOptions {
        ode: crate::ode::Options {
            rtol: settings.rtol,
            atol: settings.rtol * 0.1,
            ..crate::ode::Options::default()
        },
        ..StepOptions::default()
    };
    let model_hash = model_hash(gait_file, settings);
    let setups: Vec<GaitSetup> = gaits
        .iter()
        .map(|g| setup(biped, g, settings, &opts))
        .collect::<Result<_, _>>()?;
    let library_settings = library_settings(settings)?;
    let assemble = |regions: &[Region]| -> Result<BipedLibrary, RegionFailure> {
        let mut primitives = Vec::new();
        let mut evidence = Vec::new();
        for (g, region) in setups.iter().zip(regions) {
            let (p, e) = fit_gait(biped, g, *region, settings, &opts, &model_hash, cache)?;
            primitives.push(p);
            evidence.push(e);
        }
        Ok(BipedLibrary {
            library: Library {
                name: "biped3d: three gaits of the built-in 3D biped (fitted restricted Poincaré maps)"
                    .into(),
                settings: library_settings.clone(),
                primitives,
                sha256: model_hash.clone(),
            },
            evidence,
            settings: settings.clone(),
            growth: Vec::new(),
            certified: None,
            force: Vec::new(),
        })
    };
    let boxes: Vec<Region> = setups
        .iter()
        .map(|g| Region::new(g.zc, settings.half_width))
        .collect();
    let mut best = assemble(&boxes).map_err(|e| match e {
        RegionFailure::Fell { gait, fell, of } => format!(
            "gait {gait}: {fell} of {of} samples fell inside the sampled box (half-widths {:?}); shrink it",
            settings.half_width
        ),
        RegionFailure::Other(m) => m,
    })?;
    eprintln!("certifying the sampled box (basins by SoS, switching bounds) …");
    let certified = crate::certify::certify_library(&best.library).map_err(|e| e.to_string())?;
    let mut growth = vec![growth_step(
        &best,
        &certified,
        "accepted (the initial box)".into(),
    )];
    best.certified = Some(certified);
    for step in 0..settings.growth_steps {
        let current = best.certified.as_ref().expect("certified");
        // the first step only reshapes (the ellipse of the basins), later ones grow
        let factor = if step == 0 { 1.0 } else { settings.growth };
        let regions: Vec<Region> = setups
            .iter()
            .zip(&current.basins)
            .map(|(g, b)| {
                let p = &b.certificate.lyapunov;
                let k = 1.0 / (to_f64(&b.certificate.level) * factor * factor);
                let r01 = to_f64(&p[0][1]) * k;
                Region::ellipse(
                    g.zc,
                    [[to_f64(&p[0][0]) * k, r01], [r01, to_f64(&p[1][1]) * k]],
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
        let candidate = match assemble(&regions) {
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
        };
        let certified = match crate::certify::certify_library(&candidate.library) {
            Ok(c) => c,
            Err(e) => {
                growth.push(stop(format!("stopped: certification failed ({e})")));
                break;
            }
        };
        let m = candidate.margins(to_f64(&certified.claims.delta));
        let old = best.margins(to_f64(&current.claims.delta));
        let filled = certified
            .basins
            .iter()
            .all(|b| b.float_upper_level.is_none());
        let verdict = if m.residual_share > settings.max_residual_share {
            Some(format!(
                "stopped: fit residual {:.0}% of δ (limit {:.0}%)",
                100.0 * m.residual_share,
                100.0 * settings.max_residual_share
            ))
        } else if m.delta - m.residual_bound <= old.delta - old.residual_bound {
            Some(format!(
                "stopped: δ − e_p = {:.3e} no larger than {:.3e} ({})",
                m.delta - m.residual_bound,
                old.delta - old.residual_bound,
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
                growth.push(growth_step(&candidate, &certified, why));
                break;
            }
            None => {
                growth.push(growth_step(&candidate, &certified, "accepted".into()));
                best = candidate;
                best.certified = Some(certified);
            }
        }
    }
    best.growth = growth;
    attach_force_budget(
        biped,
        &setups,
        &mut best,
        settings,
        &opts,
        &model_hash,
        cache,
    )?;
    Ok(best)
}

/// Points on the boundary `{V_p = c_p}` of a certified basin (and its centre first).
fn basin_states(b: &crate::basin::Basin, count: usize) -> Vec<[f64; 2]> {
    let c = &b.certificate;
    let z = [to_f64(&c.fixed_point[0]), to_f64(&c.fixed_point[1])];
    let p = [
        [to_f64(&c.lyapunov[0][0]), to_f64(&c.lyapunov[0][1])],
        [to_f64(&c.lyapunov[1][0]), to_f64(&c.lyapunov[1][1])],
    ];
    let level = to_f64(&c.level);
    let mut out = vec![z];
    for k in 0..count {
        let a = std::f64::consts::TAU * k as f64 / count as f64;
        let d = [a.cos(), a.sin()];
        let v = p[0][0] * d[0] * d[0] + 2.0 * p[0][1] * d[0] * d[1] + p[1][1] * d[1] * d[1];
        let r = (level / v).sqrt();
        out.push([z[0] + r * d[0], z[1] + r * d[1]]);
    }
    out
}

/// A short rational a little above a non-negative float (within 2·10⁻⁶ relative).
fn rational_above(x: f64) -> BigRational {
    let x = crate::rational::exact_from_f64(x.max(0.0))
        .unwrap_or_else(|| BigRational::from_integer(0.into()));
    let lo = &x * BigRational::new(BigInt::from(1_000_001), BigInt::from(1_000_000));
    let hi = &x * BigRational::new(BigInt::from(1_000_002), BigInt::from(1_000_000));
    crate::rational::simplest_in_interval(&lo, &hi)
}

/// Measures each gait's force gain on its certified basin, spends what the fit residual
/// leaves of δ on a force bound F̄ (N, at most the probe), and attaches the budget to the
/// certificate (the kernel re-checks `e + h + g1·F̄ + g2·F̄² ≤ δ`).
fn attach_force_budget(
    biped: &Biped,
    setups: &[GaitSetup],
    lib: &mut BipedLibrary,
    settings: &BipedLibrarySettings,
    opts: &StepOptions,
    model_hash: &str,
    cache: Option<&Cache>,
) -> Result<(), String> {
    let Some(certified) = lib.certified.as_mut() else {
        return Ok(());
    };
    eprintln!(
        "measuring the force gains (impulse responses on {} segments per stride, profiles at {} N) …",
        super::force::SEGMENTS,
        settings.force_bound_probe
    );
    let mut gains = Vec::with_capacity(setups.len());
    for (g, b) in setups.iter().zip(&certified.basins) {
        let states = basin_states(b, 8);
        let prefix = format!("{model_hash} {}", g.gait.name);
        let gain = super::force::force_gain(
            biped,
            &g.gait.steps,
            &states,
            g.stride_time,
            settings.force_bound_probe,
            opts,
            cache.map(|cache| super::force::ExperimentCache {
                cache,
                prefix: &prefix,
            }),
        )
        .map_err(|e| format!("gait {}: force gain: {e}", g.gait.name))?;
        gains.push(gain);
    }
    let delta = certified.certificate.disturbance.delta.clone();
    lib.force = gains;
    let budget = lib.force_budget(&delta);
    let certified = lib.certified.as_mut().expect("checked above");
    certified.certificate.disturbance.force = budget;
    certified.claims = safeswitch_kernel::check_switching(
        &certified.certificate,
        &safeswitch_kernel::Limits::default(),
    )
    .map_err(|e| format!("the kernel refused the force budget (a producer bug): {e}"))?;
    Ok(())
}

impl BipedLibrary {
    /// The force budget for margin `delta`: e, h and the gains rounded up to short rationals,
    /// F̄ the largest whole millinewton (at most the probe) with e + h + g1·F̄ + g2·F̄² ≤ δ;
    /// `None` when the fit residual leaves nothing (or no gains were measured).
    pub fn force_budget(&self, delta: &BigRational) -> Option<safeswitch_kernel::ForceBudget> {
        if self.force.is_empty() {
            return None;
        }
        let e = self
            .evidence
            .iter()
            .map(|e| e.fit.residual_bound)
            .fold(0.0, f64::max);
        let h = self
            .evidence
            .iter()
            .map(|e| e.fixed_point_shift)
            .fold(0.0, f64::max);
        let g1 = self.force.iter().map(|g| g.gain).fold(0.0, f64::max);
        let g2 = self.force.iter().map(|g| g.gain2).fold(0.0, f64::max);
        let probe = self
            .force
            .iter()
            .map(|g| g.probe)
            .fold(f64::INFINITY, f64::min);
        let (eq, hq, g1q, g2q) = (
            rational_above(e),
            rational_above(h),
            rational_above(g1),
            rational_above(g2),
        );
        let left = delta - &eq - &hq;
        use num_traits::Signed;
        if !left.is_positive() || g1 <= 0.0 {
            return None;
        }
        let (lf, a, b2) = (to_f64(&left), to_f64(&g1q), to_f64(&g2q));
        let fbar = if b2 > 0.0 {
            (-a + (a * a + 4.0 * b2 * lf).sqrt()) / (2.0 * b2)
        } else {
            lf / a
        }
        .min(probe);
        // F̄ in whole millinewtons, rounded down until the exact budget holds.
        let mut milli = (fbar * 1000.0).floor() as i64;
        while milli > 0 {
            let f = BigRational::new(BigInt::from(milli), BigInt::from(1000));
            let spent = &eq + &hq + &g1q * &f + &g2q * &f * &f;
            if &spent <= delta {
                return Some(safeswitch_kernel::ForceBudget {
                    residual: eq,
                    shift: hq,
                    gain: g1q,
                    gain2: g2q,
                    bound: f,
                });
            }
            milli -= 1;
        }
        None
    }

    /// [`crate::certify::certify_library`] of this library with the force budget of its
    /// measured gains attached (the kernel re-checks it): what `build` keeps in `certified`.
    pub fn certify(&self) -> Result<crate::certify::Certified, String> {
        let mut c = crate::certify::certify_library(&self.library).map_err(|e| e.to_string())?;
        c.certificate.disturbance.force = self.force_budget(&c.certificate.disturbance.delta);
        c.claims = safeswitch_kernel::check_switching(
            &c.certificate,
            &safeswitch_kernel::Limits::default(),
        )
        .map_err(|e| format!("the kernel refused the force budget (a producer bug): {e}"))?;
        Ok(c)
    }
}

fn region_area(r: &Region) -> f64 {
    match r.ellipse {
        None => 4.0 * r.half_width[0] * r.half_width[1],
        Some(m) => std::f64::consts::PI / (m[0][0] * m[1][1] - m[0][1] * m[1][0]).sqrt(),
    }
}

fn growth_step(
    lib: &BipedLibrary,
    certified: &crate::certify::Certified,
    outcome: String,
) -> GrowthStep {
    let delta = to_f64(&certified.claims.delta);
    GrowthStep {
        region_areas: lib
            .evidence
            .iter()
            .map(|e| region_area(&e.region))
            .collect(),
        basin_areas: certified
            .basins
            .iter()
            .map(|b| crate::basin::volume(&b.certificate))
            .collect(),
        delta: Some(delta),
        residual_share: Some(lib.margins(delta).residual_share),
        outcome,
    }
}

fn library_settings(settings: &BipedLibrarySettings) -> Result<Settings, String> {
    let decay = match &settings.decay {
        Some(d) => Some(crate::rational::parse_rational(d).map_err(|e| format!("decay: {e}"))?),
        None => None,
    };
    Ok(Settings {
        switching: crate::library::SwitchingTarget::parse(&settings.switching)
            .ok_or_else(|| format!("switching: unknown target {:?}", settings.switching))?,
        kappa: match settings.kappa.as_str() {
            "auto" => Kappa::Auto,
            "max-margin" => Kappa::MaxMargin,
            other => Kappa::Value(
                crate::rational::parse_rational(other).map_err(|e| format!("kappa: {e}"))?,
            ),
        },
        epsilon: match &settings.epsilon {
            Some(e) => {
                Some(crate::rational::parse_rational(e).map_err(|e| format!("epsilon: {e}"))?)
            }
            None => None,
        },
        decay,
        rel_tol: 1e-5,
        na_denominator: 4,
        lyapunov: crate::library::LyapunovMode::parse(&settings.lyapunov)
            .ok_or_else(|| format!("lyapunov: unknown mode {:?}", settings.lyapunov))?,
    })
}

/// How the certified disturbance margin δ is used by the fit residual and what is left for a
/// leader's force (empirical).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Margins {
    /// δ (Euclidean, in z), rounded from the exact certified value.
    pub delta: f64,
    /// max_p (e_p + fixed-point shift): the empirical bound on |ρ_true − ρ_certified|.
    pub residual_bound: f64,
    /// residual_bound / δ.
    pub residual_share: f64,
    /// max_p S_p.
    pub force_sensitivity: f64,
    /// (δ − residual_bound) / max S_p: the largest stride-integrated force (N·s) still inside δ,
    /// or a negative number when the residual alone exceeds δ.
    pub max_integrated_force: f64,
}

impl BipedLibrary {
    pub fn margins(&self, delta: f64) -> Margins {
        // |ρ_true − ρ_certified| ≤ e_p + the constant removed by the exact-fixed-point shift
        let ep = self
            .evidence
            .iter()
            .map(|e| e.fit.residual_bound + e.fixed_point_shift)
            .fold(0.0, f64::max);
        let s = self
            .evidence
            .iter()
            .map(|e| e.force_sensitivity)
            .fold(0.0, f64::max);
        Margins {
            delta,
            residual_bound: ep,
            residual_share: ep / delta,
            force_sensitivity: s,
            max_integrated_force: (delta - ep) / s,
        }
    }

    /// The certificate body: the exact claims of `certified` (from this library), the model
    /// kind, and the evidence section. The one place `certify` and the reference test build it.
    pub fn body(&self, certified: &crate::certify::Certified) -> serde_json::Value {
        crate::cert::body::body_with(
            &self.library,
            certified,
            "fitted restricted Poincaré maps of the built-in 3D biped",
            self.evidence_json(
                to_f64(&certified.claims.delta),
                certified.claims.force.as_ref(),
            ),
        )
    }

    /// The certificate's `evidence` section (empirical; the kernel does not check it).
    pub fn evidence_json(
        &self,
        delta: f64,
        force: Option<&safeswitch_kernel::ForceBudget>,
    ) -> serde_json::Value {
        let m = self.margins(delta);
        let force_class = match force {
            Some(f) => serde_json::json!({
                "claim": "horizontal forces at the pelvis point with |F(t)| ≤ F̄ newtons at every instant of every stride, any profile",
                "bound_newtons": to_f64(&f.bound),
                "chain": "e + h + g1·F̄ + g2·F̄² ≤ δ: the arithmetic is checked by the kernel (disturbance.force); e (fit residual bound), h (fixed-point shift), g1 and g2 (force gain) are EMPIRICAL",
                "gains": self.force,
            }),
            None => serde_json::json!({
                "claim": "none: the fit residual leaves nothing of δ for a force",
                "gains": self.force,
            }),
        };
        serde_json::json!({
            "note": "EMPIRICAL. The kernel certifies the fitted polynomial maps exactly; how well they stand for the true stride maps of the biped is evidence from sampling, not proof.",
            "method": "restricted Poincaré maps over one stride (zero dynamics, DOPRI5 with bracketed impact events) sampled on a Chebyshev–Lobatto grid around each fixed point; least-squares polynomial fits, degree chosen by held-out error; e_p = max sample residual + residual Lipschitz estimate × covering radius; S_p = max over 8 directions of |ρ(z*, F) − ρ(z*, 0)| / (|F|·T)",
            "settings": self.settings,
            "gaits": self.evidence,
            "margins": m,
            "region_growth": self.growth,
            "force_class": force_class,
            "reading": if let Some(f) = force {
                format!("the fit residual uses {:.1}% of δ; the rest covers every horizontal pelvis force with |F(t)| ≤ {:.3} N at every instant (given the empirical e_p and force gain: see force_class)", 100.0 * m.residual_share, to_f64(&f.bound))
            } else if m.max_integrated_force > 0.0 {
                format!("the fit residual uses {:.1}% of δ; a constant pelvis force with |F|·T up to {:.3e} N·s keeps the true maps inside the certificate (empirically, and for constant forces only: S_p is measured with constant pushes, and a force that changes sign within a stride can move z further per N·s)", 100.0 * m.residual_share, m.max_integrated_force)
            } else {
                format!("the fit residual bound is {:.2}× δ: the certificate covers the fitted maps, and the true maps only as far as the residual evidence is pessimistic", m.residual_share)
            },
        })
    }
}
