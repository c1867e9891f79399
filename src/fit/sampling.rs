//! Parallel evaluation of the map at design points, and an on-disk cache of the results.

use super::Sample;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Evaluates `f` at every point in parallel (rayon's current pool) and returns the samples in
/// input order, whatever the number of threads: the result depends only on `f` and `points`.
///
/// An `Err` from `f` is a fall and is recorded as such. A panic in `f` is not caught (it is a
/// bug, not a fall) and propagates. When stderr is a terminal a progress bar labelled `label`
/// is drawn there (and cleared at the end); otherwise (tests, CI, redirected logs) nothing is
/// printed.
pub fn sample<F>(f: &F, points: &[[f64; 2]], label: &str) -> Vec<Sample>
where
    F: Fn([f64; 2]) -> Result<[f64; 2], String> + Sync,
{
    let bar = progress_bar(points.len() as u64, label);
    let fell = AtomicUsize::new(0);
    let out: Vec<Sample> = points
        .par_iter()
        .map(|&z| {
            let value = f(z);
            if value.is_err() {
                let k = fell.fetch_add(1, Ordering::Relaxed) + 1;
                bar.set_message(format!("{label} ({k} fell)"));
            }
            bar.inc(1);
            Sample { z, value }
        })
        .collect();
    bar.finish_and_clear();
    out
}

fn progress_bar(len: u64, label: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let style = ProgressStyle::with_template(
        "{msg} [{bar:40}] {pos}/{len} points, {elapsed_precise} elapsed, eta {eta}",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr())
        .with_style(style)
        .with_message(label.to_string())
}

/// An on-disk cache of [`Sample`] sets.
///
/// Each entry is one JSON file `<key>.json` in the cache directory, where `key` is the hex
/// SHA-256 of caller-supplied bytes ([`Cache::key`]) that must pin down everything the samples
/// depend on (model, gait, design, simulator settings, code version). Files are written
/// atomically ([`crate::io::write_atomic`]), so a crash never leaves a half-written entry.
/// Nothing read back is trusted blindly: the file stores its key and a SHA-256 checksum of the
/// sampled points and values, and is read with a bound ([`crate::io::read_bounded`]).
/// [`Cache::lookup`] tells a miss (no file, an older format version, a different point set —
/// compared exactly, bit for bit up to the sign of zero) from a corrupt entry (unreadable,
/// not a regular file, truncated, unparsable, stored under a different key, checksum
/// mismatch); [`sample_cached`] re-samples either way and warns on stderr, naming the file,
/// about a corrupt one.
#[derive(Clone, Debug)]
pub struct Cache {
    dir: PathBuf,
}

/// Version 2 added `sha256`; entries of version 1 are misses.
const CACHE_FORMAT: u32 = 2;
const KEY_DOMAIN: &[u8] = b"safeswitch/fit/sample-cache/v1";
const CHECKSUM_DOMAIN: &[u8] = b"safeswitch/fit/sample-cache/values/v2";

#[derive(Serialize, Deserialize)]
struct CacheFile {
    format: u32,
    key: String,
    /// [`checksum`] of `samples`.
    sha256: String,
    samples: Vec<Sample>,
}

#[derive(Deserialize)]
struct CacheHeader {
    format: u32,
}

/// What [`Cache::lookup`] found.
#[derive(Clone, Debug, PartialEq)]
pub enum Lookup {
    /// A valid entry for exactly these points.
    Hit(Vec<Sample>),
    /// No entry, an entry of an older format, or one for other points.
    Miss,
    /// An entry that must not be used; the message names the file and says why.
    Corrupt(String),
}

/// Hex SHA-256 of the samples, points and values bit for bit (falls with their message).
fn checksum(samples: &[Sample]) -> String {
    let mut h = Sha256::new();
    h.update(CHECKSUM_DOMAIN);
    h.update((samples.len() as u64).to_le_bytes());
    for s in samples {
        h.update(s.z[0].to_bits().to_le_bytes());
        h.update(s.z[1].to_bits().to_le_bytes());
        match &s.value {
            Ok(v) => {
                h.update([0u8]);
                h.update(v[0].to_bits().to_le_bytes());
                h.update(v[1].to_bits().to_le_bytes());
            }
            Err(e) => {
                h.update([1u8]);
                h.update((e.len() as u64).to_le_bytes());
                h.update(e.as_bytes());
            }
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

impl Cache {
    pub fn new(dir: PathBuf) -> Self {
        Cache { dir }
    }

    /// `$SAFESWITCH_CACHE` if set and non-empty, else `.safeswitch-cache/` under the current
    /// directory.
    pub fn default_dir() -> PathBuf {
        match std::env::var_os("SAFESWITCH_CACHE") {
            Some(d) if !d.is_empty() => PathBuf::from(d),
            _ => std::env::current_dir()
                .unwrap_or_else(|_| PathBuf::from("."))
                .join(".safeswitch-cache"),
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Hex SHA-256 (64 lowercase digits) of a domain tag and the parts, each prefixed by its
    /// length (so `["ab", "c"]` and `["a", "bc"]` get different keys).
    pub fn key(parts: &[&[u8]]) -> String {
        let mut h = Sha256::new();
        h.update(KEY_DOMAIN);
        for p in parts {
            h.update((p.len() as u64).to_le_bytes());
            h.update(p);
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The file an entry lives in, or `None` for a key that is not 64 hex digits (never turned
    /// into a path).
    pub fn path(&self, key: &str) -> Option<PathBuf> {
        let valid = key.len() == 64 && key.bytes().all(|b| b.is_ascii_hexdigit());
        valid.then(|| self.dir.join(format!("{key}.json")))
    }

    /// The cached samples for `key`, if the entry exists, is intact (see [`Cache::lookup`]),
    /// and its points are exactly `points` in the same order.
    pub fn load(&self, key: &str, points: &[[f64; 2]]) -> Option<Vec<Sample>> {
        match self.lookup(key, points) {
            Lookup::Hit(s) => Some(s),
            Lookup::Miss | Lookup::Corrupt(_) => None,
        }
    }

    /// The entry for `key`: a hit, a miss, or corrupt (with why, naming the file).
    pub fn lookup(&self, key: &str, points: &[[f64; 2]]) -> Lookup {
        let Some(path) = self.path(key) else {
            return Lookup::Miss;
        };
        let shown = crate::io::shown_path(&path);
        let bytes = match crate::io::read_cache_entry(&path) {
            Ok(Some(b)) => b,
            Ok(None) => return Lookup::Miss,
            Err(why) => return Lookup::Corrupt(why),
        };
        let corrupt = |why: String| Lookup::Corrupt(format!("{shown}: {why}"));
        let header: CacheHeader = match serde_json::from_slice(&bytes) {
            Ok(h) => h,
            Err(e) => return corrupt(format!("unparsable or truncated ({e})")),
        };
        if header.format != CACHE_FORMAT {
            return Lookup::Miss;
        }
        let file: CacheFile = match serde_json::from_slice(&bytes) {
            Ok(f) => f,
            Err(e) => return corrupt(format!("unparsable ({e})")),
        };
        if file.key != key {
            return corrupt("stored under another key".to_string());
        }
        if checksum(&file.samples) != file.sha256 {
            return corrupt("the checksum of its values does not match".to_string());
        }
        let same = file.samples.len() == points.len()
            && file
                .samples
                .iter()
                .zip(points)
                .all(|(s, p)| s.z[0] == p[0] && s.z[1] == p[1]);
        if same {
            Lookup::Hit(file.samples)
        } else {
            Lookup::Miss
        }
    }

    /// Stores `samples` under `key` (creating the directory). Refuses (InvalidInput) an invalid
    /// key or non-finite numbers, which JSON cannot represent faithfully.
    pub fn store(&self, key: &str, samples: &[Sample]) -> std::io::Result<()> {
        let invalid = |msg: String| std::io::Error::new(std::io::ErrorKind::InvalidInput, msg);
        let path = self
            .path(key)
            .ok_or_else(|| invalid(format!("cache key {key:?} is not 64 hex digits")))?;
        for s in samples {
            let finite = s.z.iter().all(|x| x.is_finite())
                && s.value
                    .as_ref()
                    .map_or(true, |v| v.iter().all(|x| x.is_finite()));
            if !finite {
                return Err(invalid(format!("non-finite number in sample {s:?}")));
            }
        }
        std::fs::create_dir_all(&self.dir)?;
        let file = CacheFile {
            format: CACHE_FORMAT,
            key: key.to_string(),
            sha256: checksum(samples),
            samples: samples.to_vec(),
        };
        let json = serde_json::to_vec(&file).map_err(std::io::Error::other)?;
        crate::io::write_atomic(&path, &json)
    }
}

/// [`sample`] through `cache`: returns the cached samples and `true` on a valid hit, else
/// evaluates, stores (a failed store is reported on stderr, not fatal) and returns `false`.
/// A corrupt entry is re-sampled with a warning on stderr naming the file.
pub fn sample_cached<F>(
    f: &F,
    points: &[[f64; 2]],
    cache: Option<&Cache>,
    key: &str,
    label: &str,
) -> (Vec<Sample>, bool)
where
    F: Fn([f64; 2]) -> Result<[f64; 2], String> + Sync,
{
    let r = sample_cached_report(f, points, cache, key, label);
    if let Some(w) = &r.corrupt {
        eprintln!("{w}");
    }
    (r.samples, r.hit)
}

/// What [`sample_cached_report`] did.
#[derive(Clone, Debug)]
pub struct CachedSamples {
    pub samples: Vec<Sample>,
    /// Taken from a valid cache entry.
    pub hit: bool,
    /// The warning (naming the file) when the entry was corrupt and re-sampled;
    /// [`sample_cached`] prints it on stderr.
    pub corrupt: Option<String>,
}

/// [`sample_cached`], returning the warning about a corrupt entry instead of printing it.
pub fn sample_cached_report<F>(
    f: &F,
    points: &[[f64; 2]],
    cache: Option<&Cache>,
    key: &str,
    label: &str,
) -> CachedSamples
where
    F: Fn([f64; 2]) -> Result<[f64; 2], String> + Sync,
{
    sample_cached_checked(f, points, cache, key, label, &|| Ok(()))
        .expect("the check always passes")
}

/// [`sample_cached_report`] with a `check` run after sampling and before storing: when it fails
/// (a map whose `Err` values are not all falls — an external sampler that broke, say) nothing
/// is stored and its error is returned, so a broken run never enters the cache.
pub fn sample_cached_checked<F>(
    f: &F,
    points: &[[f64; 2]],
    cache: Option<&Cache>,
    key: &str,
    label: &str,
    check: &dyn Fn() -> Result<(), String>,
) -> Result<CachedSamples, String>
where
    F: Fn([f64; 2]) -> Result<[f64; 2], String> + Sync,
{
    let mut corrupt = None;
    if let Some(c) = cache {
        match c.lookup(key, points) {
            Lookup::Hit(samples) => {
                return Ok(CachedSamples {
                    samples,
                    hit: true,
                    corrupt: None,
                });
            }
            Lookup::Miss => {}
            Lookup::Corrupt(why) => {
                corrupt = Some(format!(
                    "warning: corrupt sample cache entry {why}; re-sampling {label}"
                ));
            }
        }
    }
    let samples = sample(f, points, label);
    check()?;
    if let Some(c) = cache
        && let Err(e) = c.store(key, &samples)
    {
        eprintln!(
            "warning: could not cache samples for {label} in {}: {e}",
            c.dir().display()
        );
    }
    Ok(CachedSamples {
        samples,
        hit: false,
        corrupt,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(z: [f64; 2]) -> Result<[f64; 2], String> {
        if z[0] > 0.9 {
            return Err("fell".to_string());
        }
        Ok([0.5 * z[0] + z[1] * z[1], 0.25 * z[1] - 0.125 * z[0]])
    }

    #[test]
    fn corrupt_entries_are_resampled_with_a_warning_naming_the_file() {
        let dir =
            std::env::temp_dir().join(format!("safeswitch-cache-corrupt-{}", std::process::id()));
        let cache = Cache::new(dir.clone());
        let points: Vec<[f64; 2]> = (0..12)
            .map(|i| [0.1 * f64::from(i), 0.3 - 0.05 * f64::from(i)])
            .collect();
        let key = Cache::key(&[b"corruption test"]);
        let first = sample_cached_report(&map, &points, Some(&cache), &key, "test");
        assert!(!first.hit && first.corrupt.is_none());
        let again = sample_cached_report(&map, &points, Some(&cache), &key, "test");
        assert!(again.hit && again.corrupt.is_none());
        assert_eq!(again.samples, first.samples);

        // Flip one digit of one sampled value: still valid JSON, wrong checksum.
        let path = cache.path(&key).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\"sha256\":"), "{text}");
        let at = text.find("\"Ok\":[").unwrap() + "\"Ok\":[".len();
        let digit = text[at..]
            .find(|c: char| c.is_ascii_digit() && c != '0')
            .unwrap()
            + at;
        let mut bytes = text.into_bytes();
        bytes[digit] = if bytes[digit] == b'9' {
            b'1'
        } else {
            bytes[digit] + 1
        };
        std::fs::write(&path, &bytes).unwrap();
        let tampered: CacheFile = serde_json::from_slice(&bytes).unwrap();
        assert_ne!(tampered.samples, first.samples, "the flip changed a value");
        assert!(matches!(cache.lookup(&key, &points), Lookup::Corrupt(_)));
        assert_eq!(cache.load(&key, &points), None);
        let r = sample_cached_report(&map, &points, Some(&cache), &key, "test");
        assert!(!r.hit);
        let w = r.corrupt.expect("the corruption is reported");
        assert!(
            w.contains(&path.display().to_string()) && w.contains("checksum"),
            "{w}"
        );
        assert_eq!(
            r.samples, first.samples,
            "re-sampled, not the tampered values"
        );
        // ... and the entry was rewritten intact.
        assert!(matches!(cache.lookup(&key, &points), Lookup::Hit(_)));

        // Truncated and unparsable entries are corrupt too, never used.
        let good = std::fs::read(&path).unwrap();
        std::fs::write(&path, &good[..good.len() / 2]).unwrap();
        let r = sample_cached_report(&map, &points, Some(&cache), &key, "test");
        assert!(!r.hit && r.corrupt.is_some_and(|w| w.contains("truncated")));
        std::fs::write(&path, b"\x00\xffnot json").unwrap();
        assert!(matches!(cache.lookup(&key, &points), Lookup::Corrupt(_)));

        // An entry of the previous format (no checksum) is a plain miss, without a warning.
        let mut old: serde_json::Value = serde_json::from_slice(&good).unwrap();
        old["format"] = 1.into();
        old.as_object_mut().unwrap().remove("sha256");
        std::fs::write(&path, serde_json::to_vec(&old).unwrap()).unwrap();
        assert_eq!(cache.lookup(&key, &points), Lookup::Miss);

        // A checksum that matches but under another key's file name is not trusted.
        let other = Cache::key(&[b"another"]);
        std::fs::write(cache.path(&other).unwrap(), &good).unwrap();
        assert!(matches!(cache.lookup(&other, &points), Lookup::Corrupt(_)));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
