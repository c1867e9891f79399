//! `safeswitch certify`: a primitive library's basins by SoS, the switching bounds, the
//! kernel's check, and a signed certificate — for a polynomial library (TOML), the built-in
//! biped (its stride maps sampled, fitted, regions grown), or a sampled library served by a
//! sampler or given as rows.

use super::verify::{Claims, pub_beside};
use super::{Progress, Report, fmt_eigenvalues};
use crate::biped::library::Margins;
use crate::io::{shown, shown_path};
use crate::rational::to_f64;
use crate::sampled::GrowthStep;
use anyhow::{Context, bail};
use safeswitch_kernel as kernel;
use serde::Serialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// Options of `certify`.
#[derive(clap::Args, Clone, Debug)]
pub struct CertifyOptions {
    /// The primitive library (TOML). Default: the built-in biped library (its three gaits'
    /// stride maps sampled, fitted and certified; samples cached on disk).
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Where to write the signed certificate; its public key goes beside it (cert.pub).
    #[arg(long)]
    pub out: PathBuf,
    /// Signing key (from `safeswitch keygen`); without it an ephemeral key is made.
    #[arg(long)]
    pub key: Option<PathBuf>,
    /// How the Lyapunov matrices are chosen: `each` (every primitive's P searched for the
    /// largest basin), `common` (one P for all), `equation` (each from its discrete Lyapunov
    /// equation, level only), `auto` (all three, the best N̄0, then N̄a, then δ). Default: the
    /// library's setting (`auto` for a TOML library, `common` for the built-in biped).
    #[arg(long, value_parser = ["auto", "each", "common", "equation"], allow_hyphen_values = true)]
    pub lyapunov: Option<String>,
    /// The switching class: `every-stride` (every switching signal, N̄0 = 0 and N̄a = 1, κ for
    /// the largest δ) or `max-chatter` (the paper's largest N̄0, then N̄a from ε). Default: the
    /// library's setting (`max-chatter` for a TOML library, `every-stride` for the biped).
    #[arg(long, value_parser = ["every-stride", "max-chatter"])]
    pub switching: Option<String>,
    /// The common decay λ of every basin search, an exact number such as "1/4". Default: the
    /// library's setting (1/4 for the built-in biped).
    #[arg(long)]
    pub decay: Option<String>,
    /// Your own robot: a command (no shell; quotes group words) that serves the stride maps of
    /// the sampled library given by --library over the sampler protocol
    /// (docs/sampler-protocol.md): safeswitch starts it once, writes JSON lines
    /// {"primitive", "z", "w"} to its stdin and reads {"z_next"} or {"fell"} per line.
    #[arg(
        long,
        requires = "library",
        conflicts_with = "samples",
        value_name = "CMD"
    )]
    pub sampler: Option<String>,
    /// Instead of a live sampler: a JSON Lines file of rows {"primitive", "z", "w", "z_next"}
    /// (or "fell") for the sampled library given by --library (docs/sampler-protocol.md).
    #[arg(long, requires = "library", value_name = "ROWS")]
    pub samples: Option<PathBuf>,
    /// Seconds to wait for the sampler's hello line and for each answer; a sampler that takes
    /// longer is stopped and nothing is written.
    #[arg(long, default_value_t = 60.0, value_parser = super::parse::seconds, value_name = "SECONDS")]
    pub sampler_timeout: f64,
    /// The built-in biped: certify only these gaits (comma-separated names, e.g. `G0,G1`).
    #[arg(
        long,
        conflicts_with = "library",
        value_delimiter = ',',
        value_name = "NAMES"
    )]
    pub gaits: Option<Vec<String>>,
    /// The built-in biped with a rigorous fit residual: sample and fit each gait on the box
    /// z* ± W (rad/s, no region growth, fits of degree ≤ 3), cover that box by whole-stride
    /// Taylor-model enclosures of the true map (hours: ~15 min per box per core, 2 × 2 boxes
    /// per gait; cached per box, so an interrupted run resumes), and spend the proven bound
    /// e^valid in the force budget instead of the empirical e_p. The certificate gets a
    /// `validated` section (not re-checked by the kernel; `verify --recheck-residual`).
    #[arg(
        long,
        conflicts_with = "library",
        value_name = "W",
        allow_hyphen_values = true
    )]
    pub validated_region: Option<f64>,
    /// With `--validated-region`: also enclose the stride maps under every horizontal pelvis
    /// force history |F(t)| ≤ F̄ (N; the differential inclusion, the same boxes again: as
    /// long as the force-free covers), and spend the proven forced residual in the force
    /// budget — F̄ = this bound and a validated force gain, so no link of the budget is
    /// sampled.
    #[arg(
        long,
        requires = "validated_region",
        value_name = "F",
        allow_hyphen_values = true
    )]
    pub validated_force: Option<f64>,
}

impl CertifyOptions {
    /// The defaults of the CLI, writing to `out`.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        CertifyOptions {
            library: None,
            out: out.into(),
            key: None,
            lyapunov: None,
            switching: None,
            decay: None,
            sampler: None,
            samples: None,
            sampler_timeout: 60.0,
            gaits: None,
            validated_region: None,
            validated_force: None,
        }
    }
}

/// What `certify` certified and wrote.
#[derive(Clone, Debug, Serialize)]
pub struct CertifyReport {
    /// "polynomial library", "built-in biped", "sampler" or "rows".
    pub source: String,
    pub library: LibraryInfo,
    /// Every primitive's certified basin.
    pub primitives: Vec<PrimitiveRow>,
    /// The certified claims (exact, with floats).
    pub claims: Claims,
    /// Float diagnostics of the claims.
    pub diagnostics: ClaimDiagnostics,
    /// The built-in biped's fits, force gains and region growth.
    pub biped: Option<BipedEvidence>,
    /// A sampled library's fits and region growth.
    pub sampled: Option<SampledEvidence>,
    /// `--validated-region`: each gait's cover and proven residual (validated numerics, not
    /// re-checked by the kernel).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validated: Option<ValidatedEvidence>,
    pub certificate: PathBuf,
    pub public_key: PathBuf,
    pub key_id: String,
    /// Signed with a key made for this run (no `--key`).
    pub ephemeral_key: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct LibraryInfo {
    pub name: String,
    pub sha256: String,
}

/// One primitive's row of the basin table.
#[derive(Clone, Debug, Serialize)]
pub struct PrimitiveRow {
    pub name: String,
    pub fixed_point: Vec<String>,
    pub fixed_point_approx: Vec<f64>,
    /// Eigenvalues of Dρ(z*), (re, im).
    pub eigenvalues: Vec<(f64, f64)>,
    pub decay: String,
    pub level: String,
    pub level_approx: f64,
    /// Area (2-D) or volume of the basin.
    pub area: f64,
    pub sdp_solves: usize,
}

/// Floats computed beside the exact claims.
#[derive(Clone, Debug, Serialize)]
pub struct ClaimDiagnostics {
    /// ω(κ) from the secular equation (the claim is a certified bound above it).
    pub omega_exact: f64,
    /// ln(r*/ω)/ln μ.
    pub n0_real: f64,
    /// ln μ / ln(ε/λ).
    pub na_real: f64,
}

/// The built-in biped's evidence, as `certify` prints it.
#[derive(Clone, Debug, Serialize)]
pub struct BipedEvidence {
    /// Seconds to sample, fit and certify (with the region growth).
    pub seconds: f64,
    /// Gaits whose samples came from the cache.
    pub from_cache: usize,
    pub gaits: Vec<BipedGaitRow>,
    pub margins: Margins,
    /// Segments per stride of the force-gain measurement.
    pub force_segments: usize,
    pub force_gains: Vec<ForceGainRow>,
    pub growth: Vec<GrowthStep>,
}

/// What `--validated-region` computed.
#[derive(Clone, Debug, Serialize)]
pub struct ValidatedEvidence {
    /// e^valid, the rational the force budget spends ("p/q"), and as a float.
    pub bound: String,
    pub bound_approx: f64,
    pub gaits: Vec<ValidatedRow>,
    /// With `--validated-force`: the certified F̄ (N) and the forced covers.
    pub force_bound: Option<f64>,
    pub force_gaits: Vec<ValidatedRow>,
}

fn rows(covers: &[crate::biped::validated::GaitCover]) -> Vec<ValidatedRow> {
    covers
        .iter()
        .map(|c| ValidatedRow {
            name: c.name.clone(),
            boxes: c.boxes.len(),
            integrated: c.integrated,
            from_cache: c.from_cache,
            seconds: c.seconds,
            bound: c.bound,
        })
        .collect()
}

#[derive(Clone, Debug, Serialize)]
pub struct ValidatedRow {
    pub name: String,
    pub boxes: usize,
    pub integrated: usize,
    pub from_cache: usize,
    pub seconds: f64,
    pub bound: f64,
}

/// One cover's report line (the force-free and the forced covers alike).
impl std::fmt::Display for ValidatedRow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "  {}: {} boxes ({} integrated, {} from the stride cache, {:.1} s), bound {:.3e}",
            self.name, self.boxes, self.integrated, self.from_cache, self.seconds, self.bound
        )
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct BipedGaitRow {
    pub name: String,
    pub degree: usize,
    pub samples: usize,
    pub fell: usize,
    pub heldout_max_residual: f64,
    pub residual_bound: f64,
    pub force_sensitivity: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ForceGainRow {
    pub name: String,
    /// g1 [1/(N·s)].
    pub gain: f64,
    pub worst_linear: f64,
    /// At z* with twice the segments.
    pub bound_refined: f64,
    pub measured_over_linear: f64,
}

/// A sampled library's evidence, as `certify` prints it.
#[derive(Clone, Debug, Serialize)]
pub struct SampledEvidence {
    /// The sampler command, or the rows file's SHA-256.
    pub origin: String,
    pub seconds: f64,
    pub requests: u64,
    /// Primitives whose samples came from the cache.
    pub from_cache: usize,
    pub primitives: Vec<SampledRow>,
    /// max (e_p + fixed-point shift).
    pub residual_bound: f64,
    pub growth: Vec<GrowthStep>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SampledRow {
    pub name: String,
    pub degree: usize,
    pub samples: usize,
    pub heldout_max_residual: f64,
    pub residual_bound: f64,
    pub spectral_radius: f64,
    pub input_sensitivity: Option<f64>,
    pub input_probes_fell: Option<usize>,
}

/// A library file, read with a bound; names with control characters (which the kernel would
/// refuse in the certificate) are refused here, before any work, shown escaped.
pub fn load_library(path: &Path) -> anyhow::Result<crate::library::Library> {
    let bytes = crate::io::read_bounded(path, crate::io::MAX_MODEL_BYTES)
        .with_context(|| format!("cannot read {}", shown_path(path)))?;
    let lib = match crate::library::parse(&bytes, &shown_path(path)) {
        Ok(lib) => lib,
        Err(e) if String::from_utf8_lossy(&bytes).contains("model_version") => bail!(
            "{}: this looks like a sampled library (it has model_version); certify it with \
             --sampler CMD or --samples ROWS (docs/sampler-protocol.md) ({e})",
            shown_path(path)
        ),
        Err(e) => return Err(e.into()),
    };
    let bad = |s: &str| s.chars().any(kernel::body::is_forbidden_char);
    if bad(&lib.name) {
        bail!(
            "{}: the library name \"{}\" contains a control character (names may not)",
            shown_path(path),
            shown(&lib.name)
        );
    }
    if let Some(p) = lib.primitives.iter().find(|p| bad(&p.name)) {
        bail!(
            "{}: the primitive name \"{}\" contains a control character (names may not)",
            shown_path(path),
            shown(&p.name)
        );
    }
    for p in &lib.primitives {
        super::roa::check_map_limits(
            &format!("{}: primitive {}", shown_path(path), shown(&p.name)),
            &p.map,
            &p.fixed_point,
        )?;
    }
    Ok(lib)
}

/// Seals `body` with `key`, checks the envelope exactly as `verify` will, and writes it to `out`
/// and its public key beside it (each atomically); returns the key's path.
fn seal_check_write(
    body: &serde_json::Value,
    key: &ed25519_dalek::SigningKey,
    out: &Path,
) -> anyhow::Result<PathBuf> {
    use crate::cert::envelope::seal;
    let envelope = seal(body, key).context("cannot canonicalise the certificate body")?;
    let public = key.verifying_key().to_bytes();
    kernel::verify::verify_envelope(&envelope, &public, &kernel::Limits::default())
        .context("the kernel rejected the certificate just produced (a producer bug)")?;
    let pub_path = pub_beside(out);
    crate::io::write_atomic(out, &envelope)
        .with_context(|| format!("cannot write {}", shown_path(out)))?;
    crate::io::write_atomic(
        &pub_path,
        kernel::envelope::format_public_key(&public).as_bytes(),
    )
    .with_context(|| format!("cannot write {}", shown_path(&pub_path)))?;
    Ok(pub_path)
}

/// The basin table and the claims of a certification.
fn claims_part(
    lib: &crate::library::Library,
    c: &crate::certify::Certified,
) -> (LibraryInfo, Vec<PrimitiveRow>, Claims, ClaimDiagnostics) {
    let primitives = c
        .basins
        .iter()
        .enumerate()
        .map(|(i, b)| PrimitiveRow {
            name: c.claims.names[i].clone(),
            fixed_point: b
                .certificate
                .fixed_point
                .iter()
                .map(ToString::to_string)
                .collect(),
            fixed_point_approx: b.certificate.fixed_point.iter().map(to_f64).collect(),
            eigenvalues: c.floats.eigenvalues[i].clone(),
            decay: b.certificate.decay.to_string(),
            level: b.level().to_string(),
            level_approx: to_f64(b.level()),
            area: crate::basin::volume(&b.certificate),
            sdp_solves: b.sdp_solves,
        })
        .collect();
    (
        LibraryInfo {
            name: lib.name.clone(),
            sha256: lib.sha256.clone(),
        },
        primitives,
        Claims::of(&c.claims),
        ClaimDiagnostics {
            omega_exact: c.floats.omega_exact,
            n0_real: c.floats.n0_real,
            na_real: c.floats.na_real,
        },
    )
}

/// Certifies, signs, checks and writes the certificate and its public key.
pub fn certify(options: &CertifyOptions, progress: &dyn Progress) -> anyhow::Result<CertifyReport> {
    use crate::cert::envelope::{generate_key, read_signing_key};
    super::check_outputs([options.out.as_path()])?;
    // Read the key before the (longer) computation, so a bad key fails fast.
    let (key, ephemeral) = match &options.key {
        Some(k) => (read_signing_key(k)?, false),
        None => (generate_key(), true),
    };
    let mode = options
        .lyapunov
        .as_deref()
        .map(|m| {
            crate::library::LyapunovMode::parse(m)
                .ok_or_else(|| anyhow::anyhow!("--lyapunov {m:?}: not a Lyapunov mode"))
        })
        .transpose()?;
    let switching = options
        .switching
        .as_deref()
        .map(|m| {
            crate::library::SwitchingTarget::parse(m)
                .ok_or_else(|| anyhow::anyhow!("--switching {m:?}: not a switching target"))
        })
        .transpose()?;
    let decay = options
        .decay
        .as_deref()
        .map(|d| {
            crate::rational::parse_rational(d)
                .map_err(|e| anyhow::anyhow!("--decay {d:?}: {e}"))
                .and_then(|q| {
                    use num_traits::{One, Signed};
                    if q.is_positive() && q < num_rational::BigRational::one() {
                        Ok(q)
                    } else {
                        Err(anyhow::anyhow!("--decay {d:?}: λ must be in (0, 1)"))
                    }
                })
        })
        .transpose()?;
    if options.sampler.is_some() || options.samples.is_some() {
        return certify_sampled(options, key, ephemeral, progress);
    }
    let (lib, biped_lib) = match &options.library {
        Some(l) => {
            let mut lib = load_library(l)?;
            if let Some(m) = mode {
                lib.settings.lyapunov = m;
            }
            if let Some(t) = switching {
                lib.settings.switching = t;
            }
            if let Some(d) = &decay {
                lib.settings.decay = Some(d.clone());
            }
            (lib, None)
        }
        None => {
            progress.line(&format!(
                "no --library given: certifying the built-in biped library (models/biped3d.urdf, \
                 models/biped3d-gaits.toml); sample cache {}",
                crate::fit::Cache::default_dir().display()
            ));
            let b = build_biped_library(options, progress)?;
            (b.0.library.clone(), Some(b))
        }
    };
    // the biped library was certified while its regions were grown: the same (deterministic)
    // result, not computed twice
    let mut c = match biped_lib.as_ref().and_then(|b| b.0.certified.clone()) {
        Some(c) => c,
        None => {
            progress.note(&format!(
                "certifying {} primitives: basins by SoS (Lyapunov mode {}), then the switching bounds …",
                lib.primitives.len(),
                lib.settings.lyapunov.name()
            ));
            crate::certify::certify_library(&lib)?
        }
    };
    let validated = match (&biped_lib, options.validated_region) {
        (Some(b), Some(w)) => Some(validate_biped(
            &b.0,
            &mut c,
            w,
            options.validated_force,
            progress,
        )?),
        _ => None,
    };
    let delta_f = to_f64(&c.claims.delta);
    let mut body = match &biped_lib {
        None => crate::cert::body::body(&lib, &c),
        Some(b) => b.0.body(&c),
    };
    if let Some((v, _, _)) = &validated {
        body["validated"] = v.clone();
        if v.get("force").is_some() {
            body["evidence"]["force_class"]["chain"] = serde_json::Value::String(
                "e + g1·F̄ ≤ δ: the arithmetic is checked by the kernel (disturbance.force); e is the VALIDATED force-free residual and e + g1·F̄ the VALIDATED residual under every horizontal pelvis force history |F(t)| ≤ F̄ (section `validated`, `force`: validated numerics, not re-checked by the kernel), both against the certified maps themselves (h = 0, g2 = 0); the measured gains under `force` are not used".into(),
            );
            body["evidence"]["reading"] = serde_json::Value::String(format!(
                "the validated residuals cover every horizontal pelvis force with |F(t)| ≤ F̄ = {} N on the validated regions (no sampled link)",
                c.claims.force.as_ref().map_or(0.0, |f| to_f64(&f.bound))
            ));
        } else {
            body["evidence"]["force_class"]["chain"] = serde_json::Value::String(
            "e + h + g1·F̄ + g2·F̄² ≤ δ: the arithmetic is checked by the kernel (disturbance.force); e is the VALIDATED residual (section `validated`: validated numerics, not re-checked by the kernel) against the certified maps themselves, so h = 0; g1 and g2 (force gain) are EMPIRICAL".into(),
        );
            body["evidence"]["reading"] = serde_json::Value::String(format!(
                "the validated residual e^valid uses {:.2}% of δ on the validated regions; the rest covers every horizontal pelvis force with |F(t)| ≤ F̄ (given the empirical force gain: see force_class)",
                100.0
                    * to_f64(
                        &c.claims
                            .force
                            .as_ref()
                            .map(|f| f.residual.clone())
                            .unwrap_or_default()
                    )
                    / delta_f
            ));
        }
    }
    let public_key = seal_check_write(&body, &key, &options.out)?;
    let public = key.verifying_key().to_bytes();
    let (library, primitives, claims, diagnostics) = claims_part(&lib, &c);
    let biped = biped_lib.as_ref().map(|(b, seconds)| BipedEvidence {
        seconds: *seconds,
        from_cache: b.evidence.iter().filter(|e| e.samples_from_cache).count(),
        gaits: b
            .evidence
            .iter()
            .map(|e| BipedGaitRow {
                name: e.name.clone(),
                degree: e.fit.degree,
                samples: e.fit.train_samples + e.fit.heldout_samples,
                fell: e.fit.fell,
                heldout_max_residual: e.fit.heldout_max_residual,
                residual_bound: e.fit.residual_bound,
                force_sensitivity: e.force_sensitivity,
            })
            .collect(),
        margins: b.margins(delta_f),
        force_segments: crate::biped::force::SEGMENTS,
        force_gains: b
            .evidence
            .iter()
            .zip(&b.force)
            .map(|(e, g)| ForceGainRow {
                name: e.name.clone(),
                gain: g.gain,
                worst_linear: g.states.iter().map(|s| s.worst_linear).fold(0.0, f64::max),
                bound_refined: g.bound_refined,
                measured_over_linear: g
                    .states
                    .iter()
                    .map(|s| s.measured / (s.bound * g.probe))
                    .fold(0.0, f64::max),
            })
            .collect(),
        growth: b.growth.clone(),
    });
    Ok(CertifyReport {
        source: if biped.is_some() {
            "built-in biped"
        } else {
            "polynomial library"
        }
        .into(),
        library,
        primitives,
        claims,
        diagnostics,
        biped,
        sampled: None,
        validated: validated.map(|(_, covers, forced)| ValidatedEvidence {
            force_bound: (!forced.is_empty())
                .then(|| c.claims.force.as_ref().map_or(0.0, |f| to_f64(&f.bound))),
            force_gaits: rows(&forced),
            bound: c
                .claims
                .force
                .as_ref()
                .map_or_else(String::new, |f| f.residual.to_string()),
            bound_approx: covers.iter().map(|c| c.bound).fold(0.0, f64::max),
            gaits: rows(&covers),
        }),
        certificate: options.out.clone(),
        public_key,
        key_id: kernel::envelope::key_id(&public),
        ephemeral_key: ephemeral,
    })
}

/// The built-in biped library: sample (cached), fit, and assemble the primitives.
fn build_biped_library(
    options: &CertifyOptions,
    progress: &dyn Progress,
) -> anyhow::Result<(crate::biped::library::BipedLibrary, f64)> {
    use crate::biped::library::{BipedLibrarySettings, build};
    use crate::biped::{Biped, GaitFile};
    let biped = Biped::builtin();
    let file = GaitFile::builtin();
    let (_, all) = file.gaits(&biped)?;
    let gaits = match &options.gaits {
        None => all,
        Some(names) => pick_gaits(&all, names)?,
    };
    if let Some(f) = options.validated_force
        && !(f.is_finite() && f > 0.0 && f <= 10.0)
    {
        bail!("--validated-force {f}: a force bound in (0, 10] N");
    }
    let cache = crate::fit::Cache::new(crate::fit::Cache::default_dir());
    let t = std::time::Instant::now();
    let mut settings = BipedLibrarySettings::default();
    if let Some(w) = options.validated_region {
        if !(w.is_finite() && w > 0.0 && w <= 0.05) {
            bail!("--validated-region {w}: a half-width in (0, 0.05] rad/s");
        }
        // the fitted region is the validated one (no growth, low degrees)
        settings = crate::biped::library::validated_region_settings(w);
    }
    if let Some(m) = &options.lyapunov {
        settings.lyapunov = m.to_string();
    }
    if let Some(m) = &options.switching {
        settings.switching = m.to_string();
    }
    if let Some(d) = &options.decay {
        settings.decay = Some(d.to_string());
    }
    let lib = build(&biped, &file, &gaits, &settings, Some(&cache)).map_err(|e| match options
        .validated_region
    {
        Some(w) => anyhow::anyhow!(
            "{e}\n(with --validated-region {w}: every basin lies in its gait's box z* ± {w}; a larger W, \
             or fewer --gaits with closer fixed points — G0,G1 certify at 1.2e-2 — may certify)"
        ),
        None => anyhow::Error::msg(e),
    })?;
    let seconds = t.elapsed().as_secs_f64();
    let hits = lib.evidence.iter().filter(|e| e.samples_from_cache).count();
    progress.line(&format!(
        "sampled, fitted and certified {} gaits ({}) in {:.1} s ({} sampled from the cache)",
        lib.evidence.len(),
        if settings.growth_steps > 0 {
            "regions grown"
        } else {
            "on the box z* ± half-width, no growth"
        },
        seconds,
        hits
    ));
    Ok((lib, seconds))
}

/// The built-in gaits named (in the order given; each once).
fn pick_gaits(
    all: &[crate::biped::Gait],
    names: &[String],
) -> anyhow::Result<Vec<crate::biped::Gait>> {
    let mut out: Vec<crate::biped::Gait> = Vec::new();
    for n in names {
        let g = all.iter().find(|g| &g.name == n).with_context(|| {
            let known: Vec<&str> = all.iter().map(|g| g.name.as_str()).collect();
            format!("--gaits: no built-in gait {n:?} (the gaits are {known:?})")
        })?;
        if out.iter().any(|o| o.name == g.name) {
            bail!("--gaits: {n:?} named twice");
        }
        out.push(g.clone());
    }
    if out.is_empty() {
        bail!("--gaits: name at least one gait");
    }
    Ok(out)
}

/// `certify --validated-region W`: cover every gait's region with validated enclosures of
/// its true stride map, bound the certified map's residual on each box, and spend the largest
/// bound (h = 0: the bound is against the certified map itself) in the force budget; the
/// kernel re-checks the budget. Returns the section and the covers.
fn validate_biped(
    b: &crate::biped::library::BipedLibrary,
    c: &mut crate::certify::Certified,
    w: f64,
    force: Option<f64>,
    progress: &dyn Progress,
) -> anyhow::Result<(
    serde_json::Value,
    Vec<crate::biped::validated::GaitCover>,
    Vec<crate::biped::validated::GaitCover>,
)> {
    use crate::biped::validated::{ValidatedSettings, cover_gait, section};
    use crate::biped::{Biped, GaitFile};
    use crate::interval::biped::RationalMap;
    let biped = Biped::builtin();
    let file = GaitFile::builtin();
    let (_, all) = file.gaits(&biped)?;
    let vs = ValidatedSettings::for_region(w);
    let body = b.body(c);
    let delta = to_f64(&c.claims.delta);
    let target = b.settings.max_residual_share * delta;
    let cache = crate::fit::Cache::new(crate::fit::Cache::default_dir());
    // each primitive's gait and certified map, for the force-free and the forced covers
    let mut primitives = Vec::new();
    for (k, name) in c.certificate.names.iter().enumerate() {
        let gait = all
            .iter()
            .find(|g| &g.name == name)
            .with_context(|| format!("no built-in gait {name}"))?;
        let map =
            RationalMap::from_json(&body["primitives"][k]["map"]).map_err(anyhow::Error::msg)?;
        primitives.push((gait, map));
    }
    let done = |what: &str, cover: &crate::biped::validated::GaitCover| {
        progress.line(&format!(
            "  {} {what}: {} boxes ({} integrated, {} from the cache, {:.1} s), bound {:.3e}",
            cover.name,
            cover.boxes.len(),
            cover.integrated,
            cover.from_cache,
            cover.seconds,
            cover.bound
        ))
    };
    let line = |l: &str| progress.line(l);
    let mut covers = Vec::new();
    for (k, (gait, map)) in primitives.iter().enumerate() {
        let name = &gait.name;
        progress.line(&format!(
            "validated residual of {name}: covering z* ± {w:e} with boxes of radius ≤ {:e} (degree-{} Taylor models; target {target:.3e} = {}·δ; stride cache {}) …",
            vs.radius,
            vs.degree,
            b.settings.max_residual_share,
            cache.dir().display()
        ));
        let cover = cover_gait(&biped, gait, map, &vs, target, Some(&cache), &line)
            .map_err(anyhow::Error::msg)?;
        let region = cover.region;
        let basin = &c.certificate.primitives[k];
        if !crate::biped::validated::basin_inside(
            &basin.lyapunov,
            &basin.level,
            &basin.fixed_point,
            &region,
        )
        .map_err(anyhow::Error::msg)?
        {
            bail!(
                "gait {name}: its basin {{V ≤ {}}} is not inside the validated region {region:?}",
                basin.level
            );
        }
        done("force-free", &cover);
        covers.push(cover);
    }
    let (mut v, eq) = section(&file, &vs, &covers).map_err(anyhow::Error::msg)?;
    let mut forced_covers = Vec::new();
    let budget = match force {
        None => b
            .force_budget_spending(&c.claims.delta, eq.clone(), num_rational::BigRational::from_integer(0.into()))
            .with_context(|| {
                format!(
                    "the validated residual e^valid = {eq} leaves nothing of δ = {} for a force (or no force gains were measured)",
                    c.claims.delta
                )
            })?,
        Some(f) => {
            // the same boxes under every force history |F(t)| ≤ F̄ (no splitting: the cover
            // of the force-free run is the one whose residuals matter; a box that does not
            // close under the force is an error)
            let vf = ValidatedSettings {
                force_bound: f,
                ..vs.clone()
            };
            let mut forced = Vec::new();
            for (gait, map) in &primitives {
                progress.line(&format!(
                    "validated residual of {} under every pelvis force |F(t)| ≤ {f} N (the differential inclusion) …",
                    gait.name
                ));
                let cover = cover_gait(&biped, gait, map, &vf, f64::INFINITY, Some(&cache), &line)
                    .map_err(anyhow::Error::msg)?;
                done("forced", &cover);
                forced.push(cover);
            }
            let (fs, budget) =
                crate::biped::validated::force_section(&vf, &forced, &eq, &c.claims.delta)
                    .map_err(anyhow::Error::msg)?;
            v["force"] = fs;
            forced_covers = forced;
            budget
        }
    };
    c.certificate.disturbance.force = Some(budget);
    c.claims =
        kernel::check_switching(&c.certificate, &kernel::Limits::default()).map_err(|e| {
            anyhow::anyhow!("the kernel refused the validated force budget (a producer bug): {e}")
        })?;
    Ok((
        crate::cert::body::stringify_floats(v),
        covers,
        forced_covers,
    ))
}

/// `certify --sampler CMD --library FILE` or `certify --samples ROWS --library FILE`.
fn certify_sampled(
    options: &CertifyOptions,
    key: ed25519_dalek::SigningKey,
    ephemeral: bool,
    progress: &dyn Progress,
) -> anyhow::Result<CertifyReport> {
    use crate::sampler::library::{
        Overrides, SampledLibraryFile, certify_with_rows, certify_with_sampler,
    };
    let path = options
        .library
        .as_ref()
        .context("--sampler and --samples need --library (a sampled library file)")?;
    let text = crate::io::read_bounded_text(path, crate::io::MAX_MODEL_BYTES)
        .with_context(|| format!("cannot read {}", shown_path(path)))?;
    let file = SampledLibraryFile::parse(&text, &shown_path(path)).map_err(anyhow::Error::msg)?;
    if let Some(d) = &options.decay {
        crate::rational::parse_rational(d).map_err(|e| anyhow::anyhow!("--decay {d:?}: {e}"))?;
    }
    let overrides = Overrides {
        lyapunov: options.lyapunov.as_deref(),
        switching: options.switching.as_deref(),
        decay: options.decay.as_deref(),
    };
    let t = std::time::Instant::now();
    let (lib, source) = match (&options.sampler, &options.samples) {
        (Some(cmd), _) => {
            let cache = crate::fit::Cache::new(crate::fit::Cache::default_dir());
            progress.line(&format!(
                "certifying {} through the sampler `{}` (protocol {}, timeout {} s); sample cache {}",
                shown_path(path),
                shown(cmd),
                crate::sampler::PROTOCOL,
                options.sampler_timeout,
                cache.dir().display()
            ));
            (
                certify_with_sampler(
                    file,
                    cmd,
                    std::time::Duration::from_secs_f64(options.sampler_timeout),
                    &overrides,
                    Some(&cache),
                ),
                "sampler",
            )
        }
        (None, Some(rows)) => {
            let rows_text = crate::io::read_bounded_text(rows, crate::io::MAX_MODEL_BYTES)
                .with_context(|| format!("cannot read {}", shown_path(rows)))?;
            progress.line(&format!(
                "certifying {} from the rows in {}",
                shown_path(path),
                shown_path(rows)
            ));
            (
                certify_with_rows(file, &rows_text, &shown_path(rows), &overrides),
                "rows",
            )
        }
        (None, None) => bail!("give --sampler CMD or --samples ROWS"),
    };
    let lib = lib.map_err(anyhow::Error::msg)?;
    let c = &lib.grown.certified;
    let body = lib.body();
    let public_key = seal_check_write(&body, &key, &options.out)?;
    let public = key.verifying_key().to_bytes();
    let seconds = t.elapsed().as_secs_f64();
    let (library, primitives, claims, diagnostics) = claims_part(&lib.grown.library, c);
    let sampled = SampledEvidence {
        origin: lib.origin_detail.clone(),
        seconds,
        requests: lib.requests,
        from_cache: lib
            .evidence
            .iter()
            .filter(|e| e.fit.samples_from_cache)
            .count(),
        primitives: lib
            .evidence
            .iter()
            .map(|e| SampledRow {
                name: e.fit.name.clone(),
                degree: e.fit.fit.degree,
                samples: e.fit.fit.train_samples + e.fit.fit.heldout_samples,
                heldout_max_residual: e.fit.fit.heldout_max_residual,
                residual_bound: e.fit.fit.residual_bound,
                spectral_radius: e.spectral_radius,
                input_sensitivity: e.input_sensitivity,
                input_probes_fell: e.input_probes_fell,
            })
            .collect(),
        residual_bound: crate::sampled::residual_bound(&lib.grown.fits),
        growth: lib.grown.growth.clone(),
    };
    Ok(CertifyReport {
        source: source.into(),
        library,
        primitives,
        claims,
        diagnostics,
        biped: None,
        sampled: Some(sampled),
        validated: None,
        certificate: options.out.clone(),
        public_key,
        key_id: kernel::envelope::key_id(&public),
        ephemeral_key: ephemeral,
    })
}

impl CertifyReport {
    /// The library's basins and the certified claims.
    fn fmt_claims(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let k = &self.claims;
        let a = &k.approx;
        let d = &self.diagnostics;
        writeln!(
            f,
            "library: {} (sha256 {})",
            shown(&self.library.name),
            self.library.sha256
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "{:<14} {:>24} {:>28} {:>10} {:>14} {:>12} {:>8}",
            "primitive", "z*", "eigenvalues of Dρ(z*)", "λp", "cp", "area", "SDPs"
        )?;
        for p in &self.primitives {
            let z: Vec<String> = p
                .fixed_point_approx
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect();
            writeln!(
                f,
                "{:<14} {:>24} {:>28} {:>10} {:>14.6} {:>12.6} {:>8}",
                shown(&p.name),
                format!("({})", z.join(", ")),
                fmt_eigenvalues(&p.eigenvalues).join(", "),
                p.decay,
                p.level_approx,
                p.area,
                p.sdp_solves
            )?;
        }
        writeln!(f)?;
        writeln!(f, "λ  = {} ({:.6})   common decay", k.decay, a.decay)?;
        writeln!(f, "κ  = {} ({:.6})", k.kappa, a.kappa)?;
        writeln!(
            f,
            "ω  = {:.9}   (certified bound; exact ω(κ) = {:.9})",
            a.omega, d.omega_exact
        )?;
        writeln!(f, "μ  = {:.9}   (= ω/κ)", a.mu)?;
        writeln!(f, "r* = {:.9}   (M(r*) ⊂ ∩ int Bp)", a.r_star)?;
        writeln!(f, "N̄0 = {}   (ln(r*/ω)/ln μ = {:.4})", k.n0, d.n0_real)?;
        writeln!(f, "ε  = {} ({:.6})", k.epsilon, a.epsilon)?;
        writeln!(
            f,
            "N̄a = {}/{} = {:.4}   (ln μ / ln(ε/λ) = {:.4}){}",
            k.na_num,
            k.na_den,
            a.na,
            d.na_real,
            if k.na_num <= k.na_den {
                "  → switching at every stride is safe"
            } else {
                ""
            }
        )?;
        writeln!(
            f,
            "δ  = {:.6e}   (disturbance margin, |d| ≤ δ in z)",
            a.delta
        )
    }

    fn fmt_biped(&self, b: &BipedEvidence, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f)?;
        writeln!(
            f,
            "{:<6} {:>7} {:>9} {:>6} {:>12} {:>12} {:>18}",
            "gait", "degree", "samples", "fell", "held-out", "e_p", "S [rad/(N·s²)]"
        )?;
        for e in &b.gaits {
            writeln!(
                f,
                "{:<6} {:>7} {:>9} {:>6} {:>12.3e} {:>12.3e} {:>18.4e}",
                e.name,
                e.degree,
                e.samples,
                e.fell,
                e.heldout_max_residual,
                e.residual_bound,
                e.force_sensitivity
            )?;
        }
        let m = &b.margins;
        writeln!(
            f,
            "fit residual (empirical) max (e_p + fixed-point shift) = {:.3e} = {:.1}% of δ",
            m.residual_bound,
            100.0 * m.residual_share
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "{:<6} {:>14} {:>14} {:>14} {:>16}   force gain (empirical; {} segments per stride)",
            "gait",
            "g1 [1/(N·s)]",
            "worst linear",
            "at z*, 2K seg",
            "measured/linear",
            b.force_segments
        )?;
        for g in &b.force_gains {
            writeln!(
                f,
                "{:<6} {:>14.4e} {:>14.4e} {:>14.4e} {:>16.3}",
                g.name, g.gain, g.worst_linear, g.bound_refined, g.measured_over_linear
            )?;
        }
        if let Some(fc) = &self.claims.force {
            writeln!(
                f,
                "force class: every horizontal pelvis force with |F(t)| ≤ F̄ = {} N at every instant \
                 (e + h + g1·F̄ + g2·F̄² ≤ δ checked by the kernel; {})",
                if fc.bound_newtons >= 0.01 {
                    format!("{:.3}", fc.bound_newtons)
                } else {
                    format!("{:.3e}", fc.bound_newtons)
                },
                if self
                    .validated
                    .as_ref()
                    .is_some_and(|v| v.force_bound.is_some())
                {
                    "e and e + g1·F̄ validated (below), h = g2 = 0: no link sampled"
                } else if self.validated.is_some() {
                    "e validated (below), h = 0, g1, g2 empirical"
                } else {
                    "e, h, g1, g2 empirical"
                }
            )?;
        } else if m.max_integrated_force > 0.0 {
            writeln!(
                f,
                "constant pelvis force still inside δ: |F|·T ≤ {:.3e} N·s (empirical, constant pushes only: \
                 a force that changes sign within a stride can move z further per N·s)",
                m.max_integrated_force
            )?;
        } else {
            writeln!(
                f,
                "the fit residual alone exceeds δ: the certificate holds for the fitted maps; for the true maps only as evidence"
            )?;
        }
        writeln!(
            f,
            "sampled regions (grown from the box until the true map stops them):"
        )?;
        for (k, g) in b.growth.iter().enumerate() {
            let areas: Vec<String> = g.region_areas.iter().map(|a| format!("{a:.4}")).collect();
            let basins: Vec<String> = g.basin_areas.iter().map(|a| format!("{a:.4}")).collect();
            writeln!(
                f,
                "  {k}: region areas [{}], basin areas [{}], δ {}, residual {} — {}",
                areas.join(", "),
                basins.join(", "),
                g.delta.map_or("—".into(), |d| format!("{d:.3e}")),
                g.residual_share
                    .map_or("—".into(), |r| format!("{:.0}% of δ", 100.0 * r)),
                g.outcome
            )?;
        }
        Ok(())
    }

    fn fmt_sampled(&self, s: &SampledEvidence, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "sampled, fitted and certified {} primitives in {:.1} s ({} sampler requests, {} from the cache)",
            s.primitives.len(),
            s.seconds,
            s.requests,
            s.from_cache
        )?;
        self.fmt_claims(f)?;
        writeln!(f)?;
        writeln!(
            f,
            "{:<14} {:>7} {:>9} {:>12} {:>12} {:>14} {:>14}",
            "primitive", "degree", "samples", "held-out", "e_p", "spectral rad.", "|∂ρ/∂w| (emp.)"
        )?;
        for e in &s.primitives {
            writeln!(
                f,
                "{:<14} {:>7} {:>9} {:>12.3e} {:>12.3e} {:>14.4} {:>14}",
                shown(&e.name),
                e.degree,
                e.samples,
                e.heldout_max_residual,
                e.residual_bound,
                e.spectral_radius,
                match (e.input_sensitivity, e.input_probes_fell) {
                    (Some(s), Some(0)) => format!("{s:.4e}"),
                    (Some(s), Some(k)) => format!("{s:.4e} ({k} fell)"),
                    _ => "—".into(),
                }
            )?;
        }
        writeln!(
            f,
            "fit residual (empirical) max (e_p + fixed-point shift) = {:.3e} = {:.1}% of δ",
            s.residual_bound,
            100.0 * s.residual_bound / self.claims.approx.delta
        )?;
        writeln!(f, "sampled regions:")?;
        for (k, g) in s.growth.iter().enumerate() {
            writeln!(
                f,
                "  {k}: δ {} — {}",
                g.delta.map_or("—".into(), |d| format!("{d:.3e}")),
                g.outcome
            )?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "wrote {} and {}",
            shown_path(&self.certificate),
            shown_path(&self.public_key)
        )?;
        writeln!(
            f,
            "signed with {}key id {}",
            if self.ephemeral_key {
                "an ephemeral "
            } else {
                ""
            },
            self.key_id
        )
    }
}

impl fmt::Display for CertifyReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(s) = &self.sampled {
            return self.fmt_sampled(s, f);
        }
        self.fmt_claims(f)?;
        if let Some(b) = &self.biped {
            self.fmt_biped(b, f)?;
        }
        if let Some(v) = &self.validated {
            writeln!(f)?;
            writeln!(
                f,
                "validated residual (validated numerics, not re-checked by the kernel; `verify --recheck-residual` re-runs it): e^valid = {} ≈ {:.3e}, spent in the force budget with h = 0",
                v.bound, v.bound_approx
            )?;
            for g in &v.gaits {
                writeln!(f, "{g}")?;
            }
            if let Some(fb) = v.force_bound {
                writeln!(
                    f,
                    "validated residual under every horizontal pelvis force |F(t)| ≤ {fb:.3e} N (the differential inclusion; e + g1·F̄ spends it):"
                )?;
                for g in &v.force_gaits {
                    writeln!(f, "{g}")?;
                }
            }
        }
        writeln!(f)?;
        writeln!(
            f,
            "wrote {} and {}",
            shown_path(&self.certificate),
            shown_path(&self.public_key)
        )?;
        if self.ephemeral_key {
            writeln!(f, "signed with an ephemeral key, id {}", self.key_id)?;
        } else {
            writeln!(f, "signed with key id {}", self.key_id)?;
        }
        writeln!(
            f,
            "next: safeswitch verify --cert {} --pubkey {}   (then `simulate --cert …`)",
            shown_path(&self.certificate),
            shown_path(&self.public_key)
        )
    }
}

impl Report for CertifyReport {}
