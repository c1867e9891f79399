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
/// Nothing read back is trusted blindly: the file stores its key, and [`Cache::load`] returns
/// `None` (recompute) when the file is missing, unparsable, of another format version, stored
/// under a different key, or holds a different point set (compared exactly, bit for bit up to
/// the sign of zero).
#[derive(Clone, Debug)]
pub struct Cache {
    dir: PathBuf,
}

const CACHE_FORMAT: u32 = 1;
const KEY_DOMAIN: &[u8] = b"safeswitch/fit/sample-cache/v1";

#[derive(Serialize, Deserialize)]
struct CacheFile {
    format: u32,
    key: String,
    samples: Vec<Sample>,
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

    /// The cached samples for `key`, if the entry exists, parses, was stored under `key`, and
    /// its points are exactly `points` in the same order.
    pub fn load(&self, key: &str, points: &[[f64; 2]]) -> Option<Vec<Sample>> {
        let bytes = std::fs::read(self.path(key)?).ok()?;
        let file: CacheFile = serde_json::from_slice(&bytes).ok()?;
        if file.format != CACHE_FORMAT || file.key != key || file.samples.len() != points.len() {
            return None;
        }
        let same = file
            .samples
            .iter()
            .zip(points)
            .all(|(s, p)| s.z[0] == p[0] && s.z[1] == p[1]);
        same.then_some(file.samples)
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
            samples: samples.to_vec(),
        };
        let json = serde_json::to_vec(&file).map_err(std::io::Error::other)?;
        crate::io::write_atomic(&path, &json)
    }
}

/// [`sample`] through `cache`: returns the cached samples and `true` on a valid hit, else
/// evaluates, stores (a failed store is reported on stderr, not fatal) and returns `false`.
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
    if let Some(hit) = cache.and_then(|c| c.load(key, points)) {
        return (hit, true);
    }
    let samples = sample(f, points, label);
    if let Some(c) = cache
        && let Err(e) = c.store(key, &samples)
    {
        eprintln!(
            "warning: could not cache samples for {label} in {}: {e}",
            c.dir().display()
        );
    }
    (samples, false)
}
