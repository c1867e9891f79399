//! Sampled libraries: a TOML file naming the primitives of a user's robot (their approximate
//! fixed points, the state and input dimensions, a model version), certified from a live
//! sampler (`certify --sampler CMD --library FILE`) or from a file of rows
//! (`certify --samples ROWS --library FILE`). The schema is in `docs/sampler-protocol.md`:
//!
//! ```toml
//! name = "my walker"
//! model_version = "walker 1.3, MuJoCo 3.1, timestep 1e-4"   # part of every cache key
//! state_dim = 2          # z (2 is the only dimension this version fits)
//! input_dim = 0          # w; sampled at w = 0
//!
//! [settings]             # certification (all optional)
//! decay = "1/10"         # common λ, exact ("auto": halfway between V's linear rate and 1)
//! kappa = "max-margin"   # or "auto", or an exact number
//! lyapunov = "common"    # or "each", "equation", "auto"
//! switching = "every-stride"  # or "max-chatter"
//!
//! [sampling]             # all optional, the built-in biped's values are the defaults
//! half_width = [0.11, 0.165]
//! per_axis = 15
//!
//! [[primitive]]
//! name = "G1"
//! fixed_point = [-0.2989, 1.3779]   # a guess: refined by Newton through the sampler
//! ```

use super::{Answer, Sampler};
use crate::fit::{Cache, Sample};
use crate::sampled::{
    CertifyChoices, Grown, PrimitiveFit, SampledPrimitive, Samples, SamplingSettings, Source,
    exact_fixed_point, newton_fixed_point,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Duration;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CertifySettingsFile {
    pub decay: Option<String>,
    pub kappa: Option<String>,
    pub epsilon: Option<String>,
    pub lyapunov: Option<String>,
    pub switching: Option<String>,
}

/// Newton on the fixed point through the sampler.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NewtonSettings {
    /// Stop at ‖ρ(z) − z‖ < tol.
    pub tol: f64,
    /// Central-difference step, relative to max(|z_i|, 1).
    pub step: f64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tol: 1e-11,
            step: 1e-6,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrimitiveEntry {
    pub name: String,
    /// The approximate fixed point (a guess).
    pub fixed_point: Vec<f64>,
    /// This primitive's first box (default: `[sampling] half_width`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_width: Option<[f64; 2]>,
}

/// A sampled library file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampledLibraryFile {
    pub name: Option<String>,
    /// The user's version of the model behind the sampler: part of the model hash and of every
    /// cache key (change it whenever the simulator or the robot changes).
    pub model_version: String,
    pub state_dim: usize,
    #[serde(default)]
    pub input_dim: usize,
    /// When set (and `input_dim > 0`): evidence of the input's effect, |ρ(z*, w) − ρ(z*, 0)|/|w|
    /// for w = ±probe along each input axis (empirical; not in the certified claims).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_probe: Option<f64>,
    #[serde(default)]
    pub settings: CertifySettingsFile,
    #[serde(default)]
    pub sampling: SamplingSettings,
    #[serde(default)]
    pub newton: NewtonSettings,
    #[serde(rename = "primitive", default)]
    pub primitives: Vec<PrimitiveEntry>,
}

/// The largest input dimension accepted (w is sent as zeros).
const MAX_INPUT_DIM: usize = 64;

impl SampledLibraryFile {
    /// Parses and validates; `origin` names the file in messages.
    pub fn parse(text: &str, origin: &str) -> Result<Self, String> {
        let f: SampledLibraryFile = toml::from_str(text)
            .map_err(|e| format!("{origin} is not a valid sampled library: {e}"))?;
        let bad = |m: String| Err(format!("{origin}: {m}"));
        if f.state_dim != 2 {
            return bad(format!(
                "state_dim = {}: this version fits stride maps of 2-dimensional states only (the \
                 fit module works on z ∈ ℝ²); reduce the Poincaré map to 2 states",
                f.state_dim
            ));
        }
        if f.input_dim > MAX_INPUT_DIM {
            return bad(format!(
                "input_dim = {}: at most {MAX_INPUT_DIM}",
                f.input_dim
            ));
        }
        if let Some(p) = f.input_probe
            && !(p.is_finite() && p > 0.0)
        {
            return bad(format!("input_probe = {p}: need a finite number > 0"));
        }
        if f.model_version.trim().is_empty() {
            return bad(
                "model_version is empty: name the model's version (it keys the cache)".into(),
            );
        }
        if let Err(e) = f.sampling.check() {
            return bad(format!("[sampling] {e}"));
        }
        if !(f.newton.tol > 0.0 && f.newton.tol < 1.0 && f.newton.step > 0.0 && f.newton.step < 1.0)
        {
            return bad("[newton] tol and step must be in (0, 1)".into());
        }
        if f.primitives.is_empty() {
            return bad("no [[primitive]] entries".into());
        }
        for (k, p) in f.primitives.iter().enumerate() {
            if p.name.is_empty() || p.name.chars().any(char::is_control) {
                return bad(format!(
                    "primitive {}: a name must be non-empty, without control characters",
                    k + 1
                ));
            }
            if f.primitives[..k].iter().any(|q| q.name == p.name) {
                return bad(format!("primitive {}: the name is used twice", p.name));
            }
            if p.fixed_point.len() != f.state_dim || !p.fixed_point.iter().all(|x| x.is_finite()) {
                return bad(format!(
                    "primitive {}: fixed_point needs {} finite numbers",
                    p.name, f.state_dim
                ));
            }
            if let Some(w) = p.half_width
                && !w.iter().all(|x| x.is_finite() && *x > 0.0)
            {
                return bad(format!("primitive {}: half_width must be positive", p.name));
            }
        }
        Ok(f)
    }

    /// The certification choices, with the sampled defaults (κ for the largest δ, one common
    /// Lyapunov matrix, every-stride switching, λ auto) and the command line's overrides.
    pub fn choices<'a>(&'a self, overrides: &Overrides<'a>) -> CertifyChoices<'a> {
        let s = &self.settings;
        CertifyChoices {
            decay: overrides.decay.or(s.decay.as_deref()),
            kappa: s.kappa.as_deref().unwrap_or("max-margin"),
            epsilon: s.epsilon.as_deref(),
            lyapunov: overrides
                .lyapunov
                .or(s.lyapunov.as_deref())
                .unwrap_or("common"),
            switching: overrides
                .switching
                .or(s.switching.as_deref())
                .unwrap_or("every-stride"),
        }
    }

    /// The model hash: what defines the true maps and their sampling — the origin of the maps
    /// (the sampler command, or the rows' SHA-256), `model_version`, the dimensions, the
    /// primitives and the sampling settings; not the certification settings (so the cache
    /// serves them all).
    pub fn model_hash(&self, origin: &MapOrigin) -> String {
        let origin_text = match origin {
            MapOrigin::Sampler(cmd) => format!("sampler\0{cmd}"),
            MapOrigin::Rows(sha) => format!("rows\0{sha}"),
        };
        let defining = serde_json::json!({
            "model_version": self.model_version,
            "state_dim": self.state_dim,
            "input_dim": self.input_dim,
            "sampling": self.sampling,
            "newton": self.newton,
            "primitives": self.primitives,
        });
        crate::io::sha256_hex(&[
            b"safeswitch sampled library v1",
            origin_text.as_bytes(),
            defining.to_string().as_bytes(),
        ])
    }
}

/// Where the true maps come from.
pub enum MapOrigin {
    /// The sampler command line, as given.
    Sampler(String),
    /// The SHA-256 of the rows file.
    Rows(String),
}

/// Command-line overrides of the library's settings.
#[derive(Clone, Debug, Default)]
pub struct Overrides<'a> {
    pub lyapunov: Option<&'a str>,
    pub switching: Option<&'a str>,
    pub decay: Option<&'a str>,
}

/// The empirical evidence of a sampled library's primitive.
#[derive(Clone, Debug, Serialize)]
pub struct SampledEvidence {
    #[serde(flatten)]
    pub fit: PrimitiveFit,
    /// Newton's iterations through the sampler (none for rows) and its residual ‖ρ(z) − z‖.
    pub newton_iterations: Option<usize>,
    pub newton_residual: Option<f64>,
    /// Eigenvalue moduli of the central-difference Jacobian at the float fixed point
    /// (of the fit, for rows).
    pub spectral_radius: f64,
    /// max over w = ±input_probe along each input axis of |ρ(z*, w) − ρ(z*, 0)| / |w|, at the
    /// float fixed point (when `input_probe` is set); probes that fell are counted instead.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_sensitivity: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_probes_fell: Option<usize>,
}

/// A certified sampled library.
pub struct SampledLibrary {
    pub file: SampledLibraryFile,
    pub grown: Grown,
    pub evidence: Vec<SampledEvidence>,
    /// "sampler" or "rows".
    pub origin: &'static str,
    /// The sampler command or the rows file's SHA-256.
    pub origin_detail: String,
    /// Requests answered by the sampler (0 for rows).
    pub requests: u64,
}

fn spectral_radius(j: &[[f64; 2]; 2]) -> f64 {
    crate::biped::gait::spectral_radius(j)
}

/// Certifies `file` through a running sampler: Newton on each fixed point, then
/// [`crate::sampled::grow`].
pub fn certify_with_sampler(
    file: SampledLibraryFile,
    command: &str,
    timeout: Duration,
    overrides: &Overrides,
    cache: Option<&Cache>,
) -> Result<SampledLibrary, String> {
    let settings = crate::sampled::library_settings(&file.choices(overrides))?;
    let sampler = Sampler::start(command, file.state_dim, timeout).map_err(|e| e.to_string())?;
    let requests = std::sync::atomic::AtomicU64::new(0);
    let w = vec![0.0; file.input_dim];
    let maps: Vec<_> = file
        .primitives
        .iter()
        .map(|p| {
            let (sampler, w, requests, name) = (&sampler, &w, &requests, p.name.as_str());
            move |z: [f64; 2]| -> Result<[f64; 2], String> {
                requests.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                match sampler.eval(name, &z, w)? {
                    Answer::Next(v) => Ok([v[0], v[1]]),
                    Answer::Fell(why) => Err(why),
                }
            }
        })
        .collect();
    let mut primitives = Vec::new();
    let mut extra = Vec::new();
    for (p, map) in file.primitives.iter().zip(&maps) {
        let guess = [p.fixed_point[0], p.fixed_point[1]];
        let n = newton_fixed_point(map, guess, file.newton.tol, file.newton.step).map_err(|e| {
            match sampler.failure() {
                Some(f) => f,
                None => format!("primitive {}: no fixed point near {guess:?}: {e}", p.name),
            }
        })?;
        let rho = spectral_radius(&n.jacobian);
        if rho >= 1.0 {
            return Err(format!(
                "primitive {} is not stable: spectral radius {rho:.4} ≥ 1 at its fixed point {:?}",
                p.name, n.z
            ));
        }
        eprintln!(
            "primitive {}: fixed point {:?} (‖ρ(z) − z‖ = {:.1e}, {} Newton steps), spectral radius {rho:.4}",
            p.name, n.z, n.residual, n.iterations
        );
        let (zq, zc) = exact_fixed_point(n.z)?;
        primitives.push(SampledPrimitive {
            name: p.name.clone(),
            samples: Samples::Map(map),
            fixed_point_float: n.z,
            zq,
            zc,
            half_width: p.half_width.unwrap_or(file.sampling.half_width),
        });
        let probe = input_probe(&sampler, &p.name, n.z, file.input_dim, file.input_probe)?;
        extra.push((Some(n.iterations), Some(n.residual), rho, probe));
    }
    let origin = MapOrigin::Sampler(command.to_string());
    let health = || sampler.health();
    let source = Source {
        library_name: file
            .name
            .clone()
            .unwrap_or_else(|| "a sampled library".into()),
        model_hash: file.model_hash(&origin),
        cache_domain: b"safeswitch sampler stride samples v1",
        health: &health,
    };
    let grown = crate::sampled::grow(&primitives, &source, &file.sampling, &settings, cache)?;
    sampler.health()?;
    sampler.finish();
    let evidence = evidence(&grown, extra);
    Ok(SampledLibrary {
        file,
        grown,
        evidence,
        origin: "sampler",
        origin_detail: command.to_string(),
        requests: requests.load(std::sync::atomic::Ordering::Relaxed),
    })
}

/// Newton's iterations and residual, the spectral radius, the input probe (sensitivity, falls).
type Extra = (Option<usize>, Option<f64>, f64, Option<(f64, usize)>);

fn evidence(grown: &Grown, extra: Vec<Extra>) -> Vec<SampledEvidence> {
    grown
        .fits
        .iter()
        .zip(extra)
        .map(|(f, (it, res, rho, probe))| SampledEvidence {
            fit: f.clone(),
            newton_iterations: it,
            newton_residual: res,
            spectral_radius: rho,
            input_sensitivity: probe.map(|p| p.0),
            input_probes_fell: probe.map(|p| p.1),
        })
        .collect()
}

/// The input probe at the fixed point `z` (see [`SampledEvidence::input_sensitivity`]):
/// `None` without a probe; a protocol error aborts.
fn input_probe(
    sampler: &Sampler,
    name: &str,
    z: [f64; 2],
    input_dim: usize,
    probe: Option<f64>,
) -> Result<Option<(f64, usize)>, String> {
    let Some(size) = probe.filter(|_| input_dim > 0) else {
        return Ok(None);
    };
    let at = |w: &[f64]| sampler.eval(name, &z, w);
    let base = match at(&vec![0.0; input_dim])? {
        Answer::Next(v) => v,
        Answer::Fell(why) => {
            return Err(format!(
                "primitive {name}: the sampler fell at its own fixed point {z:?}: {why}"
            ));
        }
    };
    let (mut worst, mut fell) = (0.0f64, 0);
    for axis in 0..input_dim {
        for sign in [1.0, -1.0] {
            let mut w = vec![0.0; input_dim];
            w[axis] = sign * size;
            match at(&w)? {
                Answer::Next(v) => {
                    worst = worst.max((v[0] - base[0]).hypot(v[1] - base[1]) / size);
                }
                Answer::Fell(_) => fell += 1,
            }
        }
    }
    Ok(Some((worst, fell)))
}

/// One row of a samples file (JSON Lines, one object per line): the request and the answer of
/// the protocol in one object, `{"primitive": …, "z": […], "w": […], "z_next": […]}` or
/// `{…, "fell": "reason"}`.
pub fn parse_rows(
    text: &str,
    origin: &str,
    file: &SampledLibraryFile,
) -> Result<BTreeMap<String, Vec<Sample>>, String> {
    let mut rows: BTreeMap<String, Vec<Sample>> = BTreeMap::new();
    for (k, line) in text.lines().enumerate() {
        let at = format!("{origin}:{}", k + 1);
        if line.trim().is_empty() || line.trim_start().starts_with('#') {
            continue;
        }
        // the answer first: a non-finite value is named as such, not as unparsable JSON
        let value = match super::parse_answer(line, "the row", file.state_dim) {
            Ok(Answer::Next(v)) => Ok([v[0], v[1]]),
            Ok(Answer::Fell(why)) => Err(why),
            Err(e) => return Err(format!("{at}: {e}")),
        };
        let (p, z, w) = super::parse_request(line).map_err(|e| format!("{at}: {e}"))?;
        if !file.primitives.iter().any(|q| q.name == p) {
            return Err(format!("{at}: primitive {p:?} is not in the library"));
        }
        if z.len() != file.state_dim || !z.iter().all(|x| x.is_finite()) {
            return Err(format!("{at}: z needs {} finite numbers", file.state_dim));
        }
        if w.len() != file.input_dim {
            return Err(format!(
                "{at}: w has dimension {}; the library's input_dim is {}",
                w.len(),
                file.input_dim
            ));
        }
        if w.iter().any(|x| *x != 0.0) {
            return Err(format!(
                "{at}: only rows at w = 0 are fitted in this version (the map is fitted in z alone)"
            ));
        }
        rows.entry(p).or_default().push(Sample {
            z: [z[0], z[1]],
            value,
        });
    }
    Ok(rows)
}

/// Certifies `file` from given rows: per primitive, a first fit about the library's guess,
/// Newton on that fit for the fixed point, the final fit about its rational rounding; no
/// region growth (nothing can be sampled).
pub fn certify_with_rows(
    file: SampledLibraryFile,
    rows_text: &str,
    rows_origin: &str,
    overrides: &Overrides,
) -> Result<SampledLibrary, String> {
    let settings = crate::sampled::library_settings(&file.choices(overrides))?;
    let mut rows = parse_rows(rows_text, rows_origin, &file)?;
    let sha = crate::io::sha256_hex(&[rows_text.as_bytes()]);
    let mut primitives = Vec::new();
    let mut extra = Vec::new();
    for p in &file.primitives {
        let given = rows
            .remove(&p.name)
            .ok_or_else(|| format!("{rows_origin}: no rows for primitive {}", p.name))?;
        let guess = [p.fixed_point[0], p.fixed_point[1]];
        let at = |what: String| format!("primitive {}: {what}", p.name);
        let region = crate::sampled::given_region(guess, &given).map_err(at)?;
        let (fit, _) = crate::fit::fit_select(
            &given,
            &region,
            file.sampling.min_degree..=file.sampling.max_degree,
        )
        .map_err(|e| at(format!("fit: {e}")))?;
        let fitted = |z: [f64; 2]| -> Result<[f64; 2], String> { Ok(fit.eval(z)) };
        let n = newton_fixed_point(&fitted, guess, file.newton.tol, file.newton.step)
            .map_err(|e| at(format!("no fixed point of the fit near {guess:?}: {e}")))?;
        let rho = spectral_radius(&n.jacobian);
        if rho >= 1.0 {
            return Err(at(format!(
                "the fit is not stable: spectral radius {rho:.4} ≥ 1 at its fixed point {:?}",
                n.z
            )));
        }
        let (zq, zc) = exact_fixed_point(n.z)?;
        primitives.push(SampledPrimitive {
            name: p.name.clone(),
            samples: Samples::Given(given),
            fixed_point_float: n.z,
            zq,
            zc,
            half_width: region.half_width,
        });
        extra.push((None, None, rho, None));
    }
    let origin = MapOrigin::Rows(sha.clone());
    let source = Source {
        library_name: file
            .name
            .clone()
            .unwrap_or_else(|| "a sampled library".into()),
        model_hash: file.model_hash(&origin),
        cache_domain: b"safeswitch sampled rows v1",
        health: &|| Ok(()),
    };
    let grown = crate::sampled::grow(&primitives, &source, &file.sampling, &settings, None)?;
    let evidence = evidence(&grown, extra);
    Ok(SampledLibrary {
        file,
        grown,
        evidence,
        origin: "rows",
        origin_detail: sha,
        requests: 0,
    })
}

impl SampledLibrary {
    /// The certificate body: the exact claims and the empirical evidence.
    pub fn body(&self) -> serde_json::Value {
        let delta = crate::rational::to_f64(&self.grown.certified.claims.delta);
        let residual = crate::sampled::residual_bound(&self.grown.fits);
        let evidence = serde_json::json!({
            "note": "EMPIRICAL. The kernel certifies the fitted polynomial maps exactly; how well they stand for the true stride maps of the user's model is evidence from sampling, not proof.",
            "method": match self.origin {
                "sampler" => "stride maps from an external sampler (protocol 1, docs/sampler-protocol.md) at w = 0; fixed points by Newton through the sampler (central differences); Chebyshev–Lobatto designs around each fixed point, regions grown on the certified basins; least-squares polynomial fits, degree chosen by held-out error; e_p = max sample residual + residual Lipschitz estimate × covering radius",
                _ => "stride maps from a file of rows at w = 0; fixed points of the fits by Newton; least-squares polynomial fits on the largest box about each fixed point inside the rows' bounding box, degree chosen by held-out error; e_p = max sample residual + residual Lipschitz estimate × covering radius",
            },
            "origin": self.origin,
            "sampler_command_or_rows_sha256": self.origin_detail,
            "model_version": self.file.model_version,
            "state_dim": self.file.state_dim,
            "input_dim": self.file.input_dim,
            "sampling": self.file.sampling,
            "primitives": self.evidence,
            "region_growth": self.grown.growth,
            "residual_bound": residual,
            "residual_share_of_delta": residual / delta,
            "reading": format!(
                "the fit residual max_p (e_p + shift) = {residual:.3e} uses {:.1}% of δ; the true maps are inside the certificate (empirically) while the rest covers their other disturbances",
                100.0 * residual / delta
            ),
        });
        crate::cert::body::body_with(
            &self.grown.library,
            &self.grown.certified,
            match self.origin {
                "sampler" => "fitted stride maps from an external sampler",
                _ => "fitted stride maps from a file of samples",
            },
            evidence,
        )
    }
}
