//! `safeswitch verify`: the kernel checks a certificate's signature with a trusted key, then
//! every exact claim, and states the verified claim in words.

use super::{Progress, Report, exact};
use crate::io::shown_path;
use crate::rational::to_f64;
use anyhow::{Context, bail};
use safeswitch_kernel as kernel;
use serde::Serialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// Options of `verify` (and the certificate part of `simulate`).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct VerifyOptions {
    /// The signed certificate (from `certify`).
    #[arg(long)]
    pub cert: PathBuf,
    /// The trusted public key (secure mode). Without it, the .pub file beside the
    /// certificate is used, which only shows the file is self-consistent.
    #[arg(long)]
    pub pubkey: Option<PathBuf>,
    /// After the kernel: re-derive the certificate's `validated` section (a built-in biped
    /// certificate made with `certify --validated-region`): the boxes tile every gait's region,
    /// each basin lies inside it (exact), and every box's stride enclosure is integrated again
    /// and its residual bound recomputed — minutes to hours (about 15 min per box per core).
    #[arg(long)]
    pub recheck_residual: bool,
    /// With --recheck-residual: take the enclosures from this stride cache where it has them
    /// (only the residuals and the geometry are then re-derived, not the integration).
    #[arg(long, requires = "recheck_residual", value_name = "DIR")]
    pub stride_cache: Option<PathBuf>,
    /// With --stride-cache: a box the cache does not hold is a failure, not integrated (a
    /// quick re-check of the geometry and the residuals in seconds).
    #[arg(long, requires = "stride_cache")]
    pub cache_only: bool,
}

/// The verified claims, exact (rationals as `"p/q"`) with a float beside each for reading.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Claims {
    pub names: Vec<String>,
    /// The basin levels c_p, in the order of `names`.
    pub levels: Vec<String>,
    pub decay: String,
    pub kappa: String,
    pub omega: String,
    pub mu: String,
    pub r_star: String,
    pub n0: u32,
    pub epsilon: String,
    /// N̄a = na_num/na_den.
    pub na_num: u32,
    pub na_den: u32,
    pub delta: String,
    /// The force class, when the certificate states one.
    pub force: Option<ForceClaim>,
    /// The same numbers as floats (rounded; the exact strings are the claim).
    pub approx: ApproxClaims,
}

/// The force class: |F(t)| ≤ bound newtons at every instant.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ForceClaim {
    pub bound: String,
    pub bound_newtons: f64,
    pub residual: String,
    pub shift: String,
    pub gain: String,
    pub gain2: String,
}

/// Floats of the claims.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ApproxClaims {
    pub levels: Vec<f64>,
    pub decay: f64,
    pub kappa: f64,
    pub omega: f64,
    pub mu: f64,
    pub r_star: f64,
    pub epsilon: f64,
    pub na: f64,
    pub delta: f64,
}

impl Claims {
    pub fn of(c: &kernel::VerifiedClaims) -> Claims {
        Claims {
            names: c.names.clone(),
            levels: c.levels.iter().map(exact).collect(),
            decay: exact(&c.decay),
            kappa: exact(&c.kappa),
            omega: exact(&c.omega),
            mu: exact(&c.mu),
            r_star: exact(&c.r_star),
            n0: c.n0,
            epsilon: exact(&c.epsilon),
            na_num: c.na_num,
            na_den: c.na_den,
            delta: exact(&c.delta),
            force: c.force.as_ref().map(|f| ForceClaim {
                bound: exact(&f.bound),
                bound_newtons: to_f64(&f.bound),
                residual: exact(&f.residual),
                shift: exact(&f.shift),
                gain: exact(&f.gain),
                gain2: exact(&f.gain2),
            }),
            approx: ApproxClaims {
                levels: c.levels.iter().map(to_f64).collect(),
                decay: to_f64(&c.decay),
                kappa: to_f64(&c.kappa),
                omega: to_f64(&c.omega),
                mu: to_f64(&c.mu),
                r_star: to_f64(&c.r_star),
                epsilon: to_f64(&c.epsilon),
                na: f64::from(c.na_num) / f64::from(c.na_den),
                delta: to_f64(&c.delta),
            },
        }
    }
}

/// What `verify` established.
#[derive(Clone, Debug, Serialize)]
pub struct VerifyReport {
    pub certificate: PathBuf,
    /// The key the signature was checked with.
    pub public_key: PathBuf,
    /// Whether that key was given (`--pubkey`) or only found beside the certificate.
    pub pinned_key: bool,
    pub key_id: String,
    pub claims: Claims,
    /// The verified claim in words.
    pub statement: String,
    /// The `validated` section's bound e^valid ("p/q"), when the certificate has one (not
    /// checked by the kernel).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validated_bound: Option<String>,
    /// What `--recheck-residual` re-derived.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recheck: Option<crate::biped::validated::Rechecked>,
}

/// A certificate verified by the kernel, with the key that verified it.
pub struct Opened {
    pub verified: kernel::verify::Verified,
    pub key_path: PathBuf,
    pub pinned: bool,
    pub key_id: String,
}

/// `cert.json` → `cert.pub`.
pub fn pub_beside(cert: &Path) -> PathBuf {
    cert.with_extension("pub")
}

/// The shared first step of `verify` and `simulate`: key rules, envelope, every obligation.
/// The note that the key is not pinned goes to `progress` before anything is read.
pub fn open(options: &VerifyOptions, progress: &dyn Progress) -> anyhow::Result<Opened> {
    let cert = &options.cert;
    let bytes = crate::io::read_bounded(cert, crate::io::MAX_CERTIFICATE_BYTES)
        .with_context(|| format!("cannot read the certificate {}", shown_path(cert)))?;
    let (key_path, pinned) = match &options.pubkey {
        Some(p) => (p.clone(), true),
        None => (pub_beside(cert), false),
    };
    if !pinned {
        progress.line(&format!(
            "note: no --pubkey given; using {} from beside the certificate. This shows the file is \
             self-consistent, not who made it — pass --pubkey with a key you trust.",
            shown_path(&key_path)
        ));
    }
    let key = crate::cert::envelope::read_public_key(&key_path)?;
    match kernel::verify::verify_envelope(&bytes, &key, &kernel::Limits::default()) {
        Ok(verified) => Ok(Opened {
            verified,
            key_path,
            pinned,
            key_id: kernel::envelope::key_id(&key),
        }),
        Err(e) => bail!("REJECTED: {e}"),
    }
}

/// Verifies a certificate: signature, then every exact claim.
pub fn verify(options: &VerifyOptions, progress: &dyn Progress) -> anyhow::Result<VerifyReport> {
    let o = open(options, progress)?;
    let validated = &o.verified.info.validated;
    let validated_bound = validated
        .get("bound")
        .and_then(serde_json::Value::as_str)
        .map(str::to_string);
    let recheck = if options.recheck_residual {
        let bytes = crate::io::read_bounded(&options.cert, crate::io::MAX_CERTIFICATE_BYTES)
            .with_context(|| {
                format!("cannot read the certificate {}", shown_path(&options.cert))
            })?;
        let key = crate::cert::envelope::read_public_key(&o.key_path)?;
        let body = kernel::envelope::open_envelope(&bytes, &key)
            .map_err(|e| anyhow::anyhow!("REJECTED: {e}"))?;
        progress.line(&format!(
            "VERIFIED by the kernel; re-checking the validated residual{} …",
            if options.stride_cache.is_some() {
                " (enclosures from the stride cache where it has them)"
            } else {
                " (every box integrated again)"
            }
        ));
        use crate::biped::validated::Source;
        let cache = options.stride_cache.clone().map(crate::fit::Cache::new);
        let source = match &cache {
            None => Source::Integrate,
            Some(c) if options.cache_only => Source::CacheOnly(c),
            Some(c) => Source::Cached(c),
        };
        let line = |l: &str| progress.line(l);
        Some(
            crate::biped::validated::recheck(&body, source, &line)
                .map_err(|e| anyhow::anyhow!("RECHECK FAILED: {e}"))?,
        )
    } else {
        None
    };
    Ok(VerifyReport {
        certificate: options.cert.clone(),
        public_key: o.key_path,
        pinned_key: o.pinned,
        key_id: o.key_id,
        claims: Claims::of(&o.verified.claims),
        statement: o
            .verified
            .claims
            .statement_with(!validated.is_null(), validated.get("force").is_some()),
        validated_bound,
        recheck,
    })
}

impl fmt::Display for VerifyReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "VERIFIED (key id {})", self.key_id)?;
        writeln!(f, "{}", self.statement)?;
        if let Some(e) = &self.validated_bound {
            writeln!(
                f,
                "The residual e ≥ {e} rests on the certificate's `validated` section ({}); \
                 `verify --recheck-residual` re-derives it.",
                crate::biped::validated::LABEL
            )?;
        }
        if let Some(r) = &self.recheck {
            writeln!(
                f,
                "RECHECKED the validated residual: bound {} (≈ {:.3e}) holds on every box:",
                r.bound,
                approx(&r.bound)
            )?;
            for g in &r.gaits {
                writeln!(
                    f,
                    "  {}: {} boxes tile the region, the basin inside it; largest bound stated {:.3e}, recomputed {:.3e} ({} from the stride cache, {:.1} s)",
                    g.name, g.boxes, g.stated, g.recomputed, g.from_cache, g.seconds
                )?;
            }
            if let Some(fr) = &r.force {
                writeln!(
                    f,
                    "RECHECKED under every pelvis force |F(t)| ≤ {} N: bound {} (≈ {:.3e}) holds on every box, and the budget spends it:",
                    fr.force_bound,
                    fr.bound,
                    approx(&fr.bound)
                )?;
                for g in &fr.gaits {
                    writeln!(
                        f,
                        "  {}: {} boxes, largest bound stated {:.3e}, recomputed {:.3e} ({} from the stride cache, {:.1} s)",
                        g.name, g.boxes, g.stated, g.recomputed, g.from_cache, g.seconds
                    )?;
                }
            }
        }
        Ok(())
    }
}

impl Report for VerifyReport {}

/// A rational bound's float approximation for a report line (0 if it does not parse: the
/// recheck that produced it has already parsed it).
fn approx(q: &str) -> f64 {
    crate::rational::to_f64(&crate::rational::parse_rational(q).unwrap_or_default())
}
