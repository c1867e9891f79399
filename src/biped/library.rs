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
    /// Candidate fit degrees (chosen by held-out error).
    pub min_degree: usize,
    pub max_degree: usize,
    /// Fit coefficients are rounded to multiples of 2^-bits.
    pub coefficient_bits: u32,
    /// Force magnitude of the sensitivity probe, N.
    pub force_probe: f64,
    /// Common decay λ of the basin search ("auto" when None).
    pub decay: Option<String>,
    /// κ: "auto" (largest N̄0, then smallest N̄a), "max-margin" (largest nesting slack, hence
    /// δ) or an exact number.
    pub kappa: String,
    /// ε ∈ (λ, 1) of the dwell-time bound (default halfway between λ and 1): larger ε gives
    /// a shorter dwell time N̄a and a smaller margin δ.
    pub epsilon: Option<String>,
    /// Integrator relative tolerance of the stride map.
    pub rtol: f64,
}

impl Default for BipedLibrarySettings {
    fn default() -> Self {
        BipedLibrarySettings {
            half_width: [0.11, 0.165],
            per_axis: 15,
            min_degree: 1,
            max_degree: 6,
            coefficient_bits: 40,
            force_probe: 5.0,
            decay: None,
            kappa: "max-margin".into(),
            epsilon: Some("19/20".into()),
            rtol: 1e-11,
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

/// The certificate's model hash: SHA-256 over the URDF, the gait file and the settings.
pub fn model_hash(gait_file: &GaitFile, settings: &BipedLibrarySettings) -> String {
    let settings_json = serde_json::to_string(settings).expect("settings serialise");
    sha256_hex(&[
        BUILTIN_URDF.as_bytes(),
        gait_file.to_toml().as_bytes(),
        settings_json.as_bytes(),
    ])
}

/// Build the library from the robot and its gaits.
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
    let den = BigInt::from(1u64) << settings.coefficient_bits as usize;
    let mut primitives = Vec::new();
    let mut evidence = Vec::new();
    for gait in gaits {
        let fp = super::gait::fixed_point(biped, &gait.steps, gait.fixed_point, 1e-11, &opts)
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
        let region = Region {
            center: zc,
            half_width: settings.half_width,
        };
        let points = design_points(
            &region,
            &Design::Chebyshev {
                per_axis: settings.per_axis,
            },
        );
        let map = |z: [f64; 2]| -> Result<[f64; 2], String> {
            super::gait::rho(biped, &gait.steps, z, &opts).map_err(|e| e.to_string())
        };
        let key = Cache::key(&[
            b"safeswitch biped stride samples v1",
            model_hash.as_bytes(),
            gait.name.as_bytes(),
        ]);
        let (samples, hit) = sample_cached(
            &map,
            &points,
            cache,
            &key,
            &format!("sampling ρ_{}", gait.name),
        );
        let (fit, report) =
            fit_select(&samples, &region, settings.min_degree..=settings.max_degree)
                .map_err(|e| format!("gait {}: {e}", gait.name))?;
        if report.fell > 0 {
            // A basin inside the box could contain states from which the robot falls; the fit
            // knows nothing there. Refuse rather than certify around them.
            return Err(format!(
                "gait {}: {} of {} samples fell inside the sampled box (half-widths {:?}); shrink it",
                gait.name,
                report.fell,
                samples.len(),
                settings.half_width
            ));
        }
        // Deviation coordinates about the rational z*: f(x) = ρ̂(z* + x) − z*, constant term
        // dropped so that f(0) = 0 exactly.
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
        let map_abs = from_deviation(&dev, &zq);
        // Force sensitivity at z*: the stride-integrated force is |F|·T.
        let free = stride(biped, &gait.steps, fp.z, &ConstantForce::default(), &opts)
            .map_err(|e| format!("gait {}: {e}", gait.name))?;
        let mut sens = 0.0f64;
        for k in 0..8 {
            let a = std::f64::consts::TAU * k as f64 / 8.0;
            let f = [
                settings.force_probe * a.cos(),
                settings.force_probe * a.sin(),
            ];
            let r = stride(biped, &gait.steps, fp.z, &ConstantForce(f), &opts).map_err(|e| {
                format!(
                    "gait {} under a {:.1} N probe: {e}",
                    gait.name, settings.force_probe
                )
            })?;
            let d = (r.z[0] - free.z[0]).hypot(r.z[1] - free.z[1]);
            sens = sens.max(d / (settings.force_probe * free.duration));
        }
        evidence.push(GaitEvidence {
            name: gait.name.clone(),
            fixed_point_float: fp.z,
            region,
            fit: report,
            fixed_point_shift: shift,
            force_sensitivity: sens,
            stride_time: free.duration,
            samples_from_cache: hit,
        });
        primitives.push(Primitive {
            name: gait.name.clone(),
            map: map_abs,
            fixed_point: zq,
            decay: None,
            lyapunov: None,
            within_box: Some(settings.half_width.to_vec()),
        });
    }
    let decay = match &settings.decay {
        Some(d) => Some(crate::rational::parse_rational(d).map_err(|e| format!("decay: {e}"))?),
        None => None,
    };
    let library = Library {
        name: "biped3d: three gaits of the built-in 3D biped (fitted restricted Poincaré maps)"
            .into(),
        settings: Settings {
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
        },
        primitives,
        sha256: model_hash,
    };
    Ok(BipedLibrary {
        library,
        evidence,
        settings: settings.clone(),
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
            self.evidence_json(to_f64(&certified.claims.delta)),
        )
    }

    /// The certificate's `evidence` section (empirical; the kernel does not check it).
    pub fn evidence_json(&self, delta: f64) -> serde_json::Value {
        let m = self.margins(delta);
        serde_json::json!({
            "note": "EMPIRICAL. The kernel certifies the fitted polynomial maps exactly; how well they stand for the true stride maps of the biped is evidence from sampling, not proof.",
            "method": "restricted Poincaré maps over one stride (zero dynamics, DOPRI5 with bracketed impact events) sampled on a Chebyshev–Lobatto grid around each fixed point; least-squares polynomial fits, degree chosen by held-out error; e_p = max sample residual + residual Lipschitz estimate × covering radius; S_p = max over 8 directions of |ρ(z*, F) − ρ(z*, 0)| / (|F|·T)",
            "settings": self.settings,
            "gaits": self.evidence,
            "margins": m,
            "reading": if m.max_integrated_force > 0.0 {
                format!("the fit residual uses {:.1}% of δ; a stride-integrated force up to {:.3e} N·s keeps the true maps inside the certificate (empirically)", 100.0 * m.residual_share, m.max_integrated_force)
            } else {
                format!("the fit residual bound is {:.2}× δ: the certificate covers the fitted maps, and the true maps only as far as the residual evidence is pessimistic", m.residual_share)
            },
        })
    }
}
