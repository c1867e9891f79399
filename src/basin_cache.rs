//! The basin searches' results, cached on disk beside the stride samples.
//!
//! A basin search (the SoS programs of [`crate::basin::certify_basin`]) is the slowest part
//! of certifying a sampled library, and it is deterministic: the same map, fixed point and
//! options give the same basin. An entry stores what the search found — `P`, λ, the level,
//! both Gram matrices and the shape search's iterates, exactly, plus its float diagnostics —
//! keyed by a hash of the map's exact coefficients, the fixed point, the options and this
//! crate's version. Nothing in an entry is trusted: on loading, every certificate in it is
//! rebuilt around the *requested* map and fixed point and must pass [`kernel::check_basin`]
//! again, else the entry is ignored (with a warning) and the search re-run. The certificate
//! of a run from the cache is therefore checked exactly as one from a fresh search, and it is
//! the same certificate whenever the entry was written by this version.

use crate::basin::{Basin, BasinError, BasinOptions, certify_basin};
use crate::fit::Cache;
use crate::poly::Polynomial;
use num_rational::BigRational;
use safeswitch_kernel as kernel;
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// The format tag of a basin entry (a different tag is a miss).
const FORMAT: &str = "safeswitch-basin-cache-1";

#[derive(Serialize, Deserialize)]
struct GramEntry {
    basis: Vec<Vec<u32>>,
    matrix: Vec<Vec<String>>,
}

#[derive(Serialize, Deserialize)]
struct CertEntry {
    lyapunov: Vec<Vec<String>>,
    decay: String,
    level: String,
    multiplier: GramEntry,
    remainder: GramEntry,
}

#[derive(Serialize, Deserialize)]
struct Entry {
    format: String,
    key: String,
    certificate: CertEntry,
    iterates: Vec<CertEntry>,
    float_upper_level: Option<f64>,
    spectral_radius: f64,
    linear_decay: f64,
    sdp_solves: usize,
}

fn strings(m: &[Vec<BigRational>]) -> Vec<Vec<String>> {
    m.iter()
        .map(|r| r.iter().map(|x| x.to_string()).collect())
        .collect()
}

fn gram_entry(g: &kernel::Gram) -> GramEntry {
    GramEntry {
        basis: g.basis.clone(),
        matrix: strings(&g.matrix),
    }
}

fn cert_entry(c: &kernel::BasinCertificate) -> CertEntry {
    CertEntry {
        lyapunov: strings(&c.lyapunov),
        decay: c.decay.to_string(),
        level: c.level.to_string(),
        multiplier: gram_entry(&c.multiplier),
        remainder: gram_entry(&c.remainder),
    }
}

fn rational(s: &str) -> Result<BigRational, String> {
    BigRational::from_str(s).map_err(|e| format!("{s:?} is not a rational ({e})"))
}

fn rationals(m: &[Vec<String>]) -> Result<Vec<Vec<BigRational>>, String> {
    m.iter()
        .map(|r| r.iter().map(|x| rational(x)).collect())
        .collect()
}

fn gram(g: &GramEntry) -> Result<kernel::Gram, String> {
    Ok(kernel::Gram {
        basis: g.basis.clone(),
        matrix: rationals(&g.matrix)?,
    })
}

/// The certificate an entry describes, around the requested map and fixed point, checked
/// by the kernel and against the region the options confine the basin to.
fn certificate(
    e: &CertEntry,
    map: &[kernel::Poly],
    fixed_point: &[BigRational],
    opts: &BasinOptions,
) -> Result<kernel::BasinCertificate, String> {
    let cert = kernel::BasinCertificate {
        map: map.to_vec(),
        fixed_point: fixed_point.to_vec(),
        lyapunov: rationals(&e.lyapunov)?,
        decay: rational(&e.decay)?,
        level: rational(&e.level)?,
        multiplier: gram(&e.multiplier)?,
        remainder: gram(&e.remainder)?,
    };
    kernel::check_basin(&cert, &kernel::Limits::default())
        .map_err(|e| format!("the kernel refuses it: {e}"))?;
    if !crate::basin::is_confined(opts, &cert.lyapunov, &cert.level) {
        return Err("its basin leaves the sampled region".into());
    }
    Ok(cert)
}

/// The cache key of a basin search: the map's exact coefficients, the fixed point, every
/// option, and the crate version (a new version may search differently).
pub fn key(
    map: &[Polynomial<BigRational>],
    fixed_point: &[BigRational],
    opts: &BasinOptions,
) -> String {
    let map = format!("{map:?}");
    let z = format!("{fixed_point:?}");
    let o = format!("{opts:?}");
    Cache::key(&[
        FORMAT.as_bytes(),
        env!("CARGO_PKG_VERSION").as_bytes(),
        map.as_bytes(),
        z.as_bytes(),
        o.as_bytes(),
    ])
}

/// The cached basin for `key`, if there is an intact entry whose certificates the kernel
/// accepts for `map` and `fixed_point`. A damaged or refused entry is reported on stderr and
/// is a miss.
pub fn load(
    cache: &Cache,
    key: &str,
    map: &[kernel::Poly],
    fixed_point: &[BigRational],
    opts: &BasinOptions,
) -> Option<Basin> {
    let path = cache.path(key)?;
    let bytes = crate::io::read_bounded(&path, crate::io::MAX_CACHE_BYTES).ok()?;
    let shown = crate::io::shown_path(&path);
    let parsed = serde_json::from_slice::<Entry>(&bytes)
        .map_err(|e| format!("unparsable or truncated ({e})"))
        .and_then(|e| {
            if e.format != FORMAT {
                Err(format!("format {:?}, not {FORMAT:?}", e.format))
            } else if e.key != key {
                Err("stored under another key".into())
            } else {
                Ok(e)
            }
        })
        .and_then(|e| {
            let checked = certificate(&e.certificate, map, fixed_point, opts)?;
            let iterates = e
                .iterates
                .iter()
                .map(|c| {
                    certificate(c, map, fixed_point, opts)
                        .map_err(|why| format!("an iterate: {why}"))
                })
                .collect::<Result<Vec<_>, String>>()?;
            Ok(Basin {
                certificate: checked,
                float_upper_level: e.float_upper_level,
                spectral_radius: e.spectral_radius,
                linear_decay: e.linear_decay,
                sdp_solves: e.sdp_solves,
                iterates,
            })
        });
    match parsed {
        Ok(b) => Some(b),
        Err(why) => {
            eprintln!("warning: basin cache entry {shown} ignored (searching again): {why}");
            None
        }
    }
}

/// Stores `basin` under `key` (a failure is reported on stderr, not fatal).
pub fn store(cache: &Cache, key: &str, basin: &Basin) {
    let entry = Entry {
        format: FORMAT.into(),
        key: key.into(),
        certificate: cert_entry(&basin.certificate),
        iterates: basin.iterates.iter().map(cert_entry).collect(),
        float_upper_level: basin.float_upper_level,
        spectral_radius: basin.spectral_radius,
        linear_decay: basin.linear_decay,
        sdp_solves: basin.sdp_solves,
    };
    let Some(path) = cache.path(key) else { return };
    let written = serde_json::to_vec(&entry)
        .map_err(std::io::Error::other)
        .and_then(|json| {
            std::fs::create_dir_all(cache.dir())?;
            crate::io::write_atomic(&path, &json)
        });
    if let Err(e) = written {
        eprintln!(
            "warning: could not store the basin in the cache ({}): {e}",
            crate::io::shown_path(&path)
        );
    }
}

/// [`certify_basin`] through `cache` (none: the search alone): a valid entry is returned, else
/// the search runs and its result is stored.
pub fn certify_basin_cached(
    map: &[Polynomial<BigRational>],
    fixed_point: &[BigRational],
    opts: &BasinOptions,
    cache: Option<&Cache>,
) -> Result<Basin, BasinError> {
    let Some(cache) = cache else {
        return certify_basin(map, fixed_point, opts);
    };
    let key = key(map, fixed_point, opts);
    let kernel_map: Vec<kernel::Poly> = map.iter().map(crate::sos::round::kernel_poly).collect();
    if let Some(b) = load(cache, &key, &kernel_map, fixed_point, opts) {
        return Ok(b);
    }
    let b = certify_basin(map, fixed_point, opts)?;
    store(cache, &key, &b);
    Ok(b)
}
