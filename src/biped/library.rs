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
use crate::fit::{Cache, FitReport, Region};
use crate::library::{Library, Settings};
use crate::rational::to_f64;
use crate::sampled::{CertifyChoices, SampledPrimitive, Samples, SamplingSettings, Source};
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
            half_width: [0.2, 0.3],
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

impl BipedLibrarySettings {
    /// The sampling, fit and growth part (for [`crate::sampled::grow`]).
    pub fn sampling(&self) -> SamplingSettings {
        SamplingSettings {
            half_width: self.half_width,
            per_axis: self.per_axis,
            min_degree: self.min_degree,
            max_degree: self.max_degree,
            coefficient_bits: self.coefficient_bits,
            growth: self.growth,
            growth_steps: self.growth_steps,
            max_residual_share: self.max_residual_share,
        }
    }

    /// The certification choices.
    pub fn choices(&self) -> CertifyChoices<'_> {
        CertifyChoices {
            decay: self.decay.as_deref(),
            kappa: &self.kappa,
            epsilon: self.epsilon.as_deref(),
            lyapunov: &self.lyapunov,
            switching: &self.switching,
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

/// The sampling settings of `certify --validated-region w`: each gait sampled and fitted on the
/// box z* ± w(1 − 10⁻⁶), a hair inside the region its validated cover encloses (the cover is
/// centred on the gait file's float fixed point, the basin on the certificate's rational one,
/// up to 10⁻¹² apart, and a basin may reach its box's edge exactly), no region growth, and fits
/// of degree ≤ 3 (a degree-5 fit on a box 10⁻² wide has coefficients ~w⁻⁵ the SoS solver
/// cannot handle).
pub fn validated_region_settings(w: f64) -> BipedLibrarySettings {
    let inside = w * (1.0 - 1e-6);
    BipedLibrarySettings {
        half_width: [inside, inside],
        growth_steps: 0,
        max_degree: 3,
        ..BipedLibrarySettings::default()
    }
}

/// SHA-256 over the built-in URDF and `gait_file` alone: the true stride maps, whatever the
/// sampling (the key of a certificate's `validated` section, [`super::validated`]).
pub fn true_maps_hash(gait_file: &GaitFile) -> String {
    sha256_hex(&[BUILTIN_URDF.as_bytes(), gait_file.to_toml().as_bytes()])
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
    let (zq, zc) = crate::sampled::exact_fixed_point(fp.z)?;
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

pub use crate::sampled::GrowthStep;

/// Build the library from the robot and its gaits: sample each gait on the box
/// `settings.half_width`, fit, certify; then grow (see [`BipedLibrarySettings::growth`]):
/// sample on the ellipses of the certified basins, then on ellipses `growth`× them, refit,
/// recertify, and keep the new regions while no sample falls, the fit residual stays within
/// `max_residual_share` of δ, and the margin it leaves, δ − max_p(e_p + shift), grows
/// ([`crate::sampled::grow`], shared with every sampled library). The certification of the
/// returned library is kept in `certified`.
pub fn build(
    biped: &Biped,
    gait_file: &GaitFile,
    gaits: &[Gait],
    settings: &BipedLibrarySettings,
    cache: Option<&Cache>,
) -> Result<BipedLibrary, String> {
    let opts = step_options(settings);
    let model_hash = model_hash(gait_file, settings);
    let setups: Vec<GaitSetup> = gaits
        .iter()
        .map(|g| setup(biped, g, settings, &opts))
        .collect::<Result<_, _>>()?;
    let library_settings = library_settings(settings)?;
    let maps: Vec<_> = setups
        .iter()
        .map(|g| {
            let steps = &g.gait.steps;
            let opts = &opts;
            move |z: [f64; 2]| -> Result<[f64; 2], String> {
                super::gait::rho(biped, steps, z, opts).map_err(|e| e.to_string())
            }
        })
        .collect();
    let primitives: Vec<SampledPrimitive> = setups
        .iter()
        .zip(&maps)
        .map(|(g, map)| SampledPrimitive {
            name: g.gait.name.clone(),
            samples: Samples::Map(map),
            fixed_point_float: g.fixed_point_float,
            zq: g.zq.clone(),
            zc: g.zc,
            half_width: settings.half_width,
        })
        .collect();
    let source = Source {
        library_name:
            "biped3d: three gaits of the built-in 3D biped (fitted restricted Poincaré maps)".into(),
        model_hash: model_hash.clone(),
        cache_domain: b"safeswitch biped stride samples v2",
        health: &|| Ok(()),
    };
    let grown = crate::sampled::grow(
        &primitives,
        &source,
        &settings.sampling(),
        &library_settings,
        cache,
    )?;
    let evidence = grown
        .fits
        .into_iter()
        .zip(&setups)
        .map(|(f, g)| GaitEvidence {
            name: f.name,
            fixed_point_float: f.fixed_point_float,
            region: f.region,
            fit: f.fit,
            fixed_point_shift: f.fixed_point_shift,
            force_sensitivity: g.force_sensitivity,
            stride_time: g.stride_time,
            samples_from_cache: f.samples_from_cache,
        })
        .collect();
    let mut best = BipedLibrary {
        library: grown.library,
        evidence,
        settings: settings.clone(),
        growth: grown.growth,
        certified: Some(grown.certified),
        force: Vec::new(),
    };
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

/// The integrator settings of the library's stride maps (`settings.rtol`, atol = rtol/10):
/// the maps `build` samples, and what a sampler serving the built-in biped must use.
pub fn step_options(settings: &BipedLibrarySettings) -> StepOptions {
    StepOptions {
        ode: crate::ode::Options {
            rtol: settings.rtol,
            atol: settings.rtol * 0.1,
            ..crate::ode::Options::default()
        },
        ..StepOptions::default()
    }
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

/// The simplest rational in `[x(1 + 10⁻⁶), x(1 + 2·10⁻⁶)]`: a short exact number above a
/// non-negative float bound (within 2·10⁻⁶ relative), how the producer states the residual,
/// the shift, the force gains and the validated bound. NaN, infinities and negatives are
/// refused (a NaN residual must not become a zero one).
pub(crate) fn rational_above(x: f64) -> Result<BigRational, String> {
    use num_traits::Signed;
    let x_q =
        crate::rational::exact_from_f64(x).ok_or_else(|| format!("{x} is not a finite number"))?;
    if x_q.is_negative() {
        return Err(format!("{x} is negative"));
    }
    let lo = &x_q * BigRational::new(BigInt::from(1_000_001), BigInt::from(1_000_000));
    let hi = &x_q * BigRational::new(BigInt::from(1_000_002), BigInt::from(1_000_000));
    Ok(crate::rational::simplest_in_interval(&lo, &hi))
}

/// The simplest rational in `[x(1 − 10⁻⁶), x]` for a float `x > 0`: a short exact number at
/// most `x` (a force bound the enclosures were computed for, stated no larger). Refuses NaN,
/// infinities and non-positive numbers.
pub(crate) fn rational_below(x: f64) -> Result<BigRational, String> {
    use num_traits::Signed;
    let x_q =
        crate::rational::exact_from_f64(x).ok_or_else(|| format!("{x} is not a finite number"))?;
    if !x_q.is_positive() {
        return Err(format!("{x} is not positive"));
    }
    let lo = &x_q * BigRational::new(BigInt::from(999_999), BigInt::from(1_000_000));
    Ok(crate::rational::simplest_in_interval(&lo, &x_q))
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
        self.force_budget_spending(delta, rational_above(e).ok()?, rational_above(h).ok()?)
    }

    /// The force budget for margin `delta` with the residual `eq` and shift `hq` given (a
    /// validated residual against the certified map itself has `hq = 0`): F̄ the largest whole
    /// millinewton (at most the probe) with `eq + hq + g1·F̄ + g2·F̄² ≤ δ`, the gains rounded up.
    pub fn force_budget_spending(
        &self,
        delta: &BigRational,
        eq: BigRational,
        hq: BigRational,
    ) -> Option<safeswitch_kernel::ForceBudget> {
        if self.force.is_empty() {
            return None;
        }
        let g1 = self.force.iter().map(|g| g.gain).fold(0.0, f64::max);
        let g2 = self.force.iter().map(|g| g.gain2).fold(0.0, f64::max);
        let probe = self
            .force
            .iter()
            .map(|g| g.probe)
            .fold(f64::INFINITY, f64::min);
        let (g1q, g2q) = (rational_above(g1).ok()?, rational_above(g2).ok()?);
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

fn library_settings(settings: &BipedLibrarySettings) -> Result<Settings, String> {
    crate::sampled::library_settings(&settings.choices())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rationals_above_and_below_are_on_their_side_close_and_refuse_what_is_not_a_bound() {
        for x in [0.0, 5.29e-5, 7.269e-5, 1.0 / 3.0, 2.5e-9, 1.9e-3, 1.77] {
            let r = rational_above(x).unwrap();
            let e = BigRational::from_float(x).unwrap();
            assert!(r >= e, "{x}");
            assert!(crate::rational::to_f64(&(r - e)) <= 2e-6 * x, "{x}");
        }
        for bad in [-1e-9, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(rational_above(bad).is_err(), "{bad}");
        }
        for x in [2.5e-4, 1.0 / 3.0, 0.045, 7e-4] {
            let r = rational_below(x).unwrap();
            let e = BigRational::from_float(x).unwrap();
            assert!(r <= e, "{x}");
            assert!(crate::rational::to_f64(&(&e - &r)) <= 1e-6 * x, "{x}");
        }
        // 2.5e-4 as a float is above 1/4000: the force bound is stated as that
        assert_eq!(
            rational_below(2.5e-4).unwrap(),
            BigRational::new(BigInt::from(1), BigInt::from(4000))
        );
        for bad in [0.0, -1e-9, f64::NAN, f64::INFINITY] {
            assert!(rational_below(bad).is_err(), "{bad}");
        }
    }
}
