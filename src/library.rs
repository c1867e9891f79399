//! Primitive-library files (TOML).
//!
//! ```toml
//! name = "demo: three gaits"
//!
//! [settings]
//! kappa = "auto"        # or "max-margin", or an exact number, e.g. "1/500"
//! epsilon = "0.95"      # optional; default halfway between λ and 1
//! decay = "0.35"        # optional common λ for every basin search
//! lyapunov = "auto"     # or "each", "common", "equation" (see `LyapunovMode`)
//! switching = "max-chatter"  # or "every-stride" (see `SwitchingTarget`)
//!
//! [[primitive]]
//! name = "G1"
//! fixed_point = ["0", "0"]
//! coordinates = "deviation"   # map given in x = z − z*, with f(0) = 0; or "absolute"
//! map = ["0.3*x0 + 0.1*x1 + x0^2", "-0.05*x0 + 0.25*x1"]
//! ```
//!
//! Every number is a *string* and is read exactly (`"0.1"` is 1/10): a TOML float would already
//! have been rounded to binary. A primitive is either a polynomial map (`map`) or a reference to
//! a built-in model (`model = "…"`; the biped arrives in a later release and is refused by name
//! until then).

use crate::expr::{ExprError, parse_polynomial};
use crate::poly::Polynomial;
use crate::rational::parse_rational;
use num_rational::BigRational;
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LibraryFile {
    name: Option<String>,
    #[serde(default)]
    settings: SettingsFile,
    #[serde(rename = "primitive", default)]
    primitives: Vec<PrimitiveFile>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SettingsFile {
    kappa: Option<String>,
    epsilon: Option<String>,
    decay: Option<String>,
    rel_tol: Option<f64>,
    na_denominator: Option<u32>,
    lyapunov: Option<String>,
    switching: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PrimitiveFile {
    name: String,
    fixed_point: Vec<String>,
    map: Option<Vec<String>>,
    coordinates: Option<String>,
    model: Option<String>,
    decay: Option<String>,
    lyapunov: Option<Vec<Vec<String>>>,
}

/// How κ is chosen.
#[derive(Clone, Debug, PartialEq)]
pub enum Kappa {
    /// Maximise N̄0, then minimise N̄a.
    Auto,
    /// Among κ with N̄0 ≥ 1, maximise the nesting slack `r*/μ^N̄0 − ω`, which is what the
    /// disturbance margin δ is made of (for primitives whose basins nearly coincide, where
    /// N̄0 = 1 is all there is and `Auto` leaves almost no slack).
    MaxMargin,
    Value(BigRational),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub kappa: Kappa,
    pub epsilon: Option<BigRational>,
    pub decay: Option<BigRational>,
    pub rel_tol: f64,
    pub na_denominator: u32,
    /// How the primitives' Lyapunov matrices are chosen.
    pub lyapunov: LyapunovMode,
    /// Which switching class the certificate is made for.
    pub switching: SwitchingTarget,
}

/// The switching class a certificate is made for (`proofs/dwell-time.md`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SwitchingTarget {
    /// The paper's reading: the largest chatter bound N̄0 with μ^N̄0·ω ≤ r*, then N̄a from ε.
    /// The margin δ gets what μ^N̄0 leaves.
    #[default]
    MaxChatter,
    /// Every switching signal, a switch at every stride included: N̄0 = 0 and N̄a = 1
    /// (N(i, k) ≤ k − i always), ε = λμ (needs λμ < 1), and κ chosen for the largest δ. With
    /// N̄a ≤ 1 a larger N̄0 only costs margin: ADT(N̄0, N̄a) is every signal either way.
    EveryStride,
}

impl SwitchingTarget {
    pub fn name(self) -> &'static str {
        match self {
            SwitchingTarget::MaxChatter => "max-chatter",
            SwitchingTarget::EveryStride => "every-stride",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "max-chatter" => Some(SwitchingTarget::MaxChatter),
            "every-stride" => Some(SwitchingTarget::EveryStride),
            _ => None,
        }
    }
}

/// How the quadratic Lyapunov functions `Vp = (z − z*p)ᵀPp(z − z*p)` of a library are chosen
/// (a primitive's own `lyapunov` is always kept as given).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LyapunovMode {
    /// Each primitive's `Pp` from its discrete Lyapunov equation; only the level is searched.
    Equation,
    /// Each primitive's `Pp` searched for the largest basin (V–s alternation).
    Each,
    /// One `P` for every primitive (μ then depends only on the fixed points' distances in
    /// it): the best, by the switching bounds, of the primitives' searched and
    /// Lyapunov-equation matrices, each used for every primitive.
    Common,
    /// All three; the certificate with the largest N̄0, then the smallest N̄a, then the
    /// largest δ.
    #[default]
    Auto,
}

impl LyapunovMode {
    pub const ALL: [LyapunovMode; 4] = [
        LyapunovMode::Equation,
        LyapunovMode::Each,
        LyapunovMode::Common,
        LyapunovMode::Auto,
    ];

    /// The name used in library files, on the command line and in certificates.
    pub fn name(self) -> &'static str {
        match self {
            LyapunovMode::Equation => "equation",
            LyapunovMode::Each => "each",
            LyapunovMode::Common => "common",
            LyapunovMode::Auto => "auto",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == s)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    pub name: String,
    /// The map in absolute coordinates `z`.
    pub map: Vec<Polynomial<BigRational>>,
    pub fixed_point: Vec<BigRational>,
    pub decay: Option<BigRational>,
    pub lyapunov: Option<Vec<Vec<BigRational>>>,
    /// Half-widths of the box around the fixed point the basin must stay in (a fitted map is
    /// only trusted where it was sampled); `None` for maps given exactly.
    pub within_box: Option<Vec<f64>>,
    /// `R`: keep the basin inside `{(z − z*)ᵀR(z − z*) ≤ 1}` (an elliptic fitted region).
    pub within_ellipse: Option<Vec<Vec<f64>>>,
}

/// `ρ(z) = z* + f(z − z*)`: a map given in deviation coordinates, in absolute coordinates.
pub fn from_deviation(
    f: &[Polynomial<BigRational>],
    fixed_point: &[BigRational],
) -> Vec<Polynomial<BigRational>> {
    let n = fixed_point.len();
    let shift: Vec<Polynomial<BigRational>> = (0..n)
        .map(|i| Polynomial::var(n, i).sub(&Polynomial::constant(n, fixed_point[i].clone())))
        .collect();
    f.iter()
        .enumerate()
        .map(|(i, f)| {
            f.compose(&shift)
                .add(&Polynomial::constant(n, fixed_point[i].clone()))
        })
        .collect()
}

#[derive(Clone, Debug, PartialEq)]
pub struct Library {
    pub name: String,
    pub settings: Settings,
    pub primitives: Vec<Primitive>,
    /// SHA-256 (hex) of the file's bytes: the model description hash of the certificate.
    pub sha256: String,
}

#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path} is not a valid library file: {message}")]
    Toml { path: String, message: String },
    #[error("primitive {primitive}: {what}")]
    Primitive { primitive: String, what: String },
    #[error("settings: {0}")]
    Settings(String),
    /// Any of the above but `Io`/`Toml`, with the file it is in.
    #[error("{path}: {source}")]
    InFile {
        path: String,
        source: Box<LibraryError>,
    },
    #[error(transparent)]
    Expr(#[from] ExprError),
}

fn exact(what: &str, s: &str) -> Result<BigRational, String> {
    parse_rational(s).map_err(|e| format!("{what}: {e}"))
}

/// Reads and validates a library file.
pub fn load(path: &Path) -> Result<Library, LibraryError> {
    let bytes = crate::io::read_bounded(path, crate::io::MAX_MODEL_BYTES).map_err(|source| {
        LibraryError::Io {
            path: path.display().to_string(),
            source,
        }
    })?;
    parse(&bytes, &path.display().to_string())
}

/// Parses library text; `origin` names it in messages (every error but a TOML one, which
/// names it already, comes as [`LibraryError::InFile`]).
pub fn parse(bytes: &[u8], origin: &str) -> Result<Library, LibraryError> {
    parse_in(bytes, origin).map_err(|e| match e {
        e @ (LibraryError::Toml { .. } | LibraryError::Io { .. }) => e,
        other => LibraryError::InFile {
            path: origin.to_string(),
            source: Box::new(other),
        },
    })
}

fn parse_in(bytes: &[u8], origin: &str) -> Result<Library, LibraryError> {
    use sha2::Digest;
    let sha256 = sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<String>();
    let text = std::str::from_utf8(bytes).map_err(|e| LibraryError::Toml {
        path: origin.to_string(),
        message: format!("not UTF-8: {e}"),
    })?;
    let file: LibraryFile = toml::from_str(text).map_err(|e| LibraryError::Toml {
        path: origin.to_string(),
        message: e.to_string(),
    })?;
    let s = &file.settings;
    let kappa = match s.kappa.as_deref() {
        None | Some("auto") => Kappa::Auto,
        Some("max-margin") => Kappa::MaxMargin,
        Some(v) => Kappa::Value(exact("kappa", v).map_err(LibraryError::Settings)?),
    };
    let opt = |name: &str, v: &Option<String>| -> Result<Option<BigRational>, LibraryError> {
        v.as_deref()
            .map(|x| exact(name, x))
            .transpose()
            .map_err(LibraryError::Settings)
    };
    let rel_tol = s.rel_tol.unwrap_or(1e-5);
    if !(rel_tol > 0.0 && rel_tol < 0.1) {
        return Err(LibraryError::Settings(format!(
            "rel_tol = {rel_tol} must be in (0, 0.1)"
        )));
    }
    let switching = match s.switching.as_deref() {
        None => SwitchingTarget::MaxChatter,
        Some(v) => SwitchingTarget::parse(v).ok_or_else(|| {
            LibraryError::Settings(format!(
                "switching = {v:?}: expected \"max-chatter\" or \"every-stride\""
            ))
        })?,
    };
    let settings = Settings {
        switching,
        kappa,
        epsilon: opt("epsilon", &s.epsilon)?,
        decay: opt("decay", &s.decay)?,
        rel_tol,
        na_denominator: s.na_denominator.unwrap_or(100).clamp(1, 10_000),
        lyapunov: match s.lyapunov.as_deref() {
            None => LyapunovMode::Auto,
            Some(v) => LyapunovMode::parse(v).ok_or_else(|| {
                LibraryError::Settings(format!(
                    "lyapunov = {v:?}: expected \"auto\", \"each\", \"common\" or \"equation\""
                ))
            })?,
        },
    };
    if file.primitives.is_empty() {
        return Err(LibraryError::Settings(
            "the library has no [[primitive]] entries".into(),
        ));
    }
    let mut primitives = Vec::new();
    for p in &file.primitives {
        let err = |what: String| LibraryError::Primitive {
            primitive: p.name.clone(),
            what,
        };
        if primitives.iter().any(|q: &Primitive| q.name == p.name) {
            return Err(err("the name is used twice".into()));
        }
        if let Some(model) = &p.model {
            return Err(err(format!(
                "built-in model {model:?} is not available in this version (only polynomial maps are)"
            )));
        }
        let map_text = p
            .map
            .as_ref()
            .ok_or_else(|| err("needs a `map` (or a `model`)".into()))?;
        let n = p.fixed_point.len();
        if n == 0 || map_text.len() != n {
            return Err(err(format!(
                "{} map components for a fixed point of dimension {n}",
                map_text.len()
            )));
        }
        let fixed_point = p
            .fixed_point
            .iter()
            .map(|x| exact("fixed_point", x))
            .collect::<Result<Vec<_>, _>>()
            .map_err(err)?;
        let parsed = map_text
            .iter()
            .enumerate()
            .map(|(k, t)| {
                parse_polynomial(t, n).map_err(|e| err(format!("map component {k}: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let map = match p.coordinates.as_deref().unwrap_or("absolute") {
            "absolute" => parsed,
            "deviation" => from_deviation(&parsed, &fixed_point),
            other => {
                return Err(err(format!(
                    "coordinates = {other:?}; expected \"absolute\" or \"deviation\""
                )));
            }
        };
        let decay = p
            .decay
            .as_deref()
            .map(|x| exact("decay", x))
            .transpose()
            .map_err(err)?;
        let lyapunov = match &p.lyapunov {
            None => None,
            Some(rows) => Some(
                rows.iter()
                    .map(|r| r.iter().map(|x| exact("lyapunov", x)).collect())
                    .collect::<Result<Vec<Vec<_>>, _>>()
                    .map_err(err)?,
            ),
        };
        primitives.push(Primitive {
            name: p.name.clone(),
            map,
            fixed_point,
            decay,
            lyapunov,
            within_box: None,
            within_ellipse: None,
        });
    }
    let n = primitives[0].fixed_point.len();
    if let Some(p) = primitives.iter().find(|p| p.fixed_point.len() != n) {
        return Err(LibraryError::Primitive {
            primitive: p.name.clone(),
            what: format!(
                "dimension {} differs from the first primitive's {n}",
                p.fixed_point.len()
            ),
        });
    }
    Ok(Library {
        name: file.name.unwrap_or_else(|| origin.to_string()),
        settings,
        primitives,
        sha256,
    })
}
