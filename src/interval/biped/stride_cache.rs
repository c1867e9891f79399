//! A cache of whole-stride enclosures over boxes (issue 15, item 4: "cached like the samples"):
//! a cover of a gait's region is thousands of boxes of ~11 min each, so it must be resumable —
//! across runs, sessions and machines that share a cache directory — and a map's residual must
//! be re-derivable from the enclosures without integrating again. An entry holds the
//! [`ModelStride`] of one box (its two output models, steps, touchdown ranges, durations),
//! which does not depend on the fitted map: `RationalMap::residual_models` of any map is then
//! milliseconds.
//!
//! The key covers everything the enclosure depends on: the robot and the gait (their `Debug`
//! forms: every parameter, floats in round-trip form), the model degree, every integration
//! option and flag, the box's endpoints bit for bit, the crate version and the entry format. A
//! damaged entry (unparsable, another key, checksum mismatch, another box or degree, an invalid
//! interval) is reported and recomputed. The checksum guards against accidents, not against an
//! adversary: a cached enclosure is the producer's validated numerics, re-run by a reviewer
//! from scratch (proofs/validated-numerics.md §11–12).

use super::ModelStride;
use crate::biped::Biped;
use crate::biped::stride::GaitSteps;
use crate::fit::Cache;
use crate::interval::tm::{Tm, terms};
use crate::interval::{FlowOptions, Interval};
use serde::{Deserialize, Serialize};

/// Entry format tag (bump when an entry's meaning changes).
pub const FORMAT: &str = "safeswitch-tm-stride-1";

/// The key of a box's enclosure (see the module documentation).
#[allow(clippy::too_many_arguments)]
pub fn key(
    biped: &Biped,
    gait: &GaitSteps,
    k: usize,
    opts: &FlowOptions,
    taylor_order: usize,
    taylor_jacobian: bool,
    centred_orders: usize,
    theta_param: bool,
    z: [Interval; 2],
    force_bound: f64,
) -> String {
    let robot = format!("{biped:?}");
    let steps = format!("{gait:?}");
    let mut flags =
        format!("{k} {opts:?} {taylor_order} {taylor_jacobian} {centred_orders} {theta_param}");
    // a forced enclosure (the inclusion with |F| ≤ force_bound) is another entry; the
    // input-free key is the one before forces existed, so its entries stay valid
    if force_bound != 0.0 {
        flags.push_str(&format!(" force {:016x}", force_bound.to_bits()));
    }
    let b: Vec<u8> = z
        .iter()
        .flat_map(|x| [x.lo().to_bits(), x.hi().to_bits()])
        .flat_map(u64::to_le_bytes)
        .collect();
    Cache::key(&[
        FORMAT.as_bytes(),
        env!("CARGO_PKG_VERSION").as_bytes(),
        robot.as_bytes(),
        steps.as_bytes(),
        flags.as_bytes(),
        &b,
    ])
}

#[derive(Serialize, Deserialize)]
struct Entry {
    format: String,
    key: String,
    degree: usize,
    /// `[lo, hi]` pairs: the box, then each model's coefficients (graded order) and remainder.
    z: [[f64; 2]; 2],
    out: [Vec<[f64; 2]>; 2],
    steps: usize,
    touchdowns: [[f64; 2]; 2],
    durations: [[f64; 2]; 2],
    sha256: String,
}

fn pair(x: Interval) -> [f64; 2] {
    [x.lo(), x.hi()]
}

fn checksum(e: &Entry) -> String {
    let mut bits: Vec<u8> = Vec::new();
    let mut put = |x: f64| bits.extend(x.to_bits().to_le_bytes());
    for p in e.z.iter().chain(&e.touchdowns).chain(&e.durations) {
        p.iter().for_each(|&x| put(x));
    }
    for m in &e.out {
        for p in m {
            p.iter().for_each(|&x| put(x));
        }
    }
    crate::io::sha256_hex(&[
        e.format.as_bytes(),
        e.key.as_bytes(),
        &(e.degree as u64).to_le_bytes(),
        &(e.steps as u64).to_le_bytes(),
        &bits,
    ])
}

/// Stores the enclosure under `key` (atomically: a temporary file, then a rename). Refuses
/// (InvalidInput) an invalid key or a non-finite number, which JSON cannot hold faithfully.
pub fn store<const K: usize>(cache: &Cache, key: &str, s: &ModelStride<K>) -> std::io::Result<()> {
    let invalid = |msg: String| std::io::Error::new(std::io::ErrorKind::InvalidInput, msg);
    let path = cache
        .path(key)
        .ok_or_else(|| invalid(format!("cache key {key:?} is not 64 hex digits")))?;
    let model = |t: &Tm<K>| -> Vec<[f64; 2]> {
        t.c[..terms(K)]
            .iter()
            .chain(std::iter::once(&t.rem))
            .map(|&x| pair(x))
            .collect()
    };
    let mut e = Entry {
        format: FORMAT.into(),
        key: key.into(),
        degree: K,
        z: s.z.map(pair),
        out: [model(&s.out[0]), model(&s.out[1])],
        steps: s.steps,
        touchdowns: s.touchdowns.map(pair),
        durations: s.durations.map(pair),
        sha256: String::new(),
    };
    let finite =
        e.z.iter()
            .chain(&e.touchdowns)
            .chain(&e.durations)
            .chain(e.out.iter().flatten())
            .flatten()
            .all(|x| x.is_finite());
    if !finite {
        return Err(invalid("a non-finite number in the enclosure".into()));
    }
    e.sha256 = checksum(&e);
    std::fs::create_dir_all(cache.dir())?;
    let json = serde_json::to_vec(&e).map_err(std::io::Error::other)?;
    crate::io::write_atomic(&path, &json)
}

/// What [`load`] found.
#[derive(Debug)]
pub enum Lookup<const K: usize> {
    Hit(Box<ModelStride<K>>),
    Miss,
    /// A damaged entry, with why (naming the file).
    Corrupt(String),
}

/// The enclosure stored under `key` for the box `z` at degree `K` (see the module
/// documentation for what makes an entry damaged).
pub fn load<const K: usize>(cache: &Cache, key: &str, z: [Interval; 2]) -> Lookup<K> {
    let Some(path) = cache.path(key) else {
        return Lookup::Miss;
    };
    let bytes = match crate::io::read_cache_entry(&path) {
        Ok(Some(b)) => b,
        Ok(None) => return Lookup::Miss,
        Err(why) => return Lookup::Corrupt(why),
    };
    match parse::<K>(&bytes, key, z) {
        Ok(s) => Lookup::Hit(Box::new(s)),
        Err(why) => Lookup::Corrupt(format!("{}: {why}", crate::io::shown_path(&path))),
    }
}

fn parse<const K: usize>(
    bytes: &[u8],
    key: &str,
    z: [Interval; 2],
) -> Result<ModelStride<K>, String> {
    let e: Entry =
        serde_json::from_slice(bytes).map_err(|e| format!("unparsable or truncated ({e})"))?;
    if e.format != FORMAT {
        return Err(format!("format {:?}, not {FORMAT:?}", e.format));
    }
    if e.key != key {
        return Err("stored under another key".into());
    }
    if checksum(&e) != e.sha256 {
        return Err("the checksum of its numbers does not match".into());
    }
    if e.degree != K || e.out.iter().any(|m| m.len() != terms(K) + 1) {
        return Err(format!(
            "degree {} with {} terms, not {K}",
            e.degree,
            e.out[0].len()
        ));
    }
    let iv = |p: [f64; 2]| {
        Interval::try_new(p[0], p[1])
            .filter(|x| x.is_bounded())
            .ok_or_else(|| format!("[{}, {}] is not a bounded interval", p[0], p[1]))
    };
    let box_ = [iv(e.z[0])?, iv(e.z[1])?];
    if box_ != z {
        return Err(format!("another box ({} × {})", box_[0], box_[1]));
    }
    let model = |m: &[[f64; 2]]| -> Result<Tm<K>, String> {
        let mut t = Tm::<K>::constant(Interval::ZERO);
        for (i, &p) in m[..terms(K)].iter().enumerate() {
            t.c[i] = iv(p)?;
        }
        t.rem = iv(m[terms(K)])?;
        Ok(t)
    };
    Ok(ModelStride {
        z: box_,
        out: [model(&e.out[0])?, model(&e.out[1])?],
        steps: e.steps,
        touchdowns: [iv(e.touchdowns[0])?, iv(e.touchdowns[1])?],
        durations: [iv(e.durations[0])?, iv(e.durations[1])?],
    })
}

impl super::ValidatedGait<'_> {
    /// [`ValidatedGait::stride_models`](super::ValidatedGait::stride_models) through `cache`:
    /// the entry for this gait, options and box if there is an intact one (`true`), else the
    /// enclosure computed and stored (a failed store is reported on stderr, not fatal). A
    /// damaged entry is reported on stderr and recomputed. Failures are not cached.
    pub fn stride_models_cached<const K: usize>(
        &self,
        z: [Interval; 2],
        opts: &FlowOptions,
        cache: Option<&Cache>,
    ) -> Result<(ModelStride<K>, bool), super::StrideFailure> {
        let Some(cache) = cache else {
            return self.stride_models::<K>(z, opts).map(|s| (s, false));
        };
        let key = key(
            self.biped,
            self.gait,
            K,
            opts,
            self.taylor_order,
            self.taylor_jacobian,
            self.centred_orders,
            self.theta_param,
            z,
            self.force_bound,
        );
        match load::<K>(cache, &key, z) {
            Lookup::Hit(s) => return Ok((*s, true)),
            Lookup::Miss => {}
            Lookup::Corrupt(why) => {
                eprintln!("warning: stride cache entry ignored (integrating again): {why}")
            }
        }
        let s = self.stride_models::<K>(z, opts)?;
        if let Err(e) = store(cache, &key, &s) {
            eprintln!("warning: the stride enclosure could not be cached: {e}");
        }
        Ok((s, false))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stride() -> ModelStride<3> {
        let z = [
            Interval::centered(-0.3, 3e-3),
            Interval::centered(1.38, 3e-3),
        ];
        let a = Tm::<3>::var(z[0], 0);
        let b = Tm::<3>::var(z[1], 1);
        let mut out = [a * b + Tm::constant(Interval::point(0.1)), b * b * a];
        out[0].rem = Interval::new(-1e-6, 2e-6);
        ModelStride {
            z,
            out,
            steps: 1398,
            touchdowns: [Interval::new(0.343, 0.3431); 2],
            durations: [Interval::new(0.47, 0.48), Interval::new(0.43, 0.44)],
        }
    }

    fn dir(tag: &str) -> Cache {
        let d = std::env::temp_dir().join(format!(
            "safeswitch-stride-cache-{tag}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&d);
        Cache::new(d)
    }

    /// A stored enclosure comes back bit for bit; a different box, degree or key is not a hit.
    #[test]
    fn an_entry_round_trips_and_is_bound_to_its_box_degree_and_key() {
        let cache = dir("roundtrip");
        let s = stride();
        let key = Cache::key(&[b"stride cache test"]);
        assert!(matches!(load::<3>(&cache, &key, s.z), Lookup::Miss));
        store(&cache, &key, &s).unwrap();
        match load::<3>(&cache, &key, s.z) {
            Lookup::Hit(t) => {
                assert_eq!(t.z, s.z);
                assert_eq!(t.out[0], s.out[0]);
                assert_eq!(t.out[1], s.out[1]);
                assert_eq!(
                    (t.steps, t.touchdowns, t.durations),
                    (s.steps, s.touchdowns, s.durations)
                );
            }
            other => panic!("{other:?}"),
        }
        let other_box = [s.z[0], Interval::centered(1.38, 2e-3)];
        assert!(
            matches!(load::<3>(&cache, &key, other_box), Lookup::Corrupt(w) if w.contains("another box"))
        );
        assert!(matches!(load::<4>(&cache, &key, s.z), Lookup::Corrupt(w) if w.contains("degree")));
        // the file of one key copied under another
        let other = Cache::key(&[b"another"]);
        std::fs::copy(cache.path(&key).unwrap(), cache.path(&other).unwrap()).unwrap();
        assert!(
            matches!(load::<3>(&cache, &other, s.z), Lookup::Corrupt(w) if w.contains("another key"))
        );
        let _ = std::fs::remove_dir_all(cache.dir());
    }

    /// A changed digit, a truncated file and an inverted interval (with its checksum redone)
    /// are each reported as damaged, naming the file, never returned.
    #[test]
    fn damaged_entries_are_refused_with_a_reason() {
        let cache = dir("damaged");
        let s = stride();
        let key = Cache::key(&[b"stride cache damage"]);
        store(&cache, &key, &s).unwrap();
        let path = cache.path(&key).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let mut e: Entry = serde_json::from_str(&text).unwrap();
        let corrupt = |bytes: &[u8]| {
            std::fs::write(&path, bytes).unwrap();
            match load::<3>(&cache, &key, s.z) {
                Lookup::Corrupt(w) => {
                    assert!(w.contains(&crate::io::shown_path(&path)), "{w}");
                    w
                }
                other => panic!("{other:?}"),
            }
        };
        e.out[1][2][1] += 1e-9;
        let w = corrupt(&serde_json::to_vec(&e).unwrap());
        assert!(w.contains("checksum"), "{w}");
        let w = corrupt(&text.as_bytes()[..text.len() / 2]);
        assert!(w.contains("unparsable"), "{w}");
        e.out[1][2] = [1.0, 0.0];
        e.sha256 = checksum(&e);
        let w = corrupt(&serde_json::to_vec(&e).unwrap());
        assert!(w.contains("not a bounded interval"), "{w}");
        // a non-finite enclosure is not stored
        let mut bad = stride();
        bad.out[0].rem = Interval::ENTIRE;
        assert!(store(&cache, &key, &bad).is_err());
        let _ = std::fs::remove_dir_all(cache.dir());
    }

    /// The key moves with every input: the box's last bit, the degree, an option, the gait.
    #[test]
    fn the_key_follows_every_input() {
        let biped = Biped::builtin();
        let (_, gaits) = crate::biped::GaitFile::builtin().gaits(&biped).unwrap();
        let opts = FlowOptions::default();
        let z = stride().z;
        let k = |g: &GaitSteps, k: usize, o: &FlowOptions, z: [Interval; 2]| {
            key(&biped, g, k, o, 12, true, 3, true, z, 0.0)
        };
        let base = k(&gaits[0].steps, 5, &opts, z);
        let nudged = [z[0], Interval::new(z[1].lo(), z[1].hi().next_up())];
        let looser = FlowOptions {
            centre_tol: 1e-8,
            ..opts
        };
        let others = [
            k(&gaits[0].steps, 5, &opts, nudged),
            k(&gaits[0].steps, 6, &opts, z),
            k(&gaits[0].steps, 5, &looser, z),
            k(&gaits[1].steps, 5, &opts, z),
            key(
                &biped,
                &gaits[0].steps,
                5,
                &opts,
                12,
                false,
                3,
                true,
                z,
                0.0,
            ),
        ];
        assert_eq!(base, k(&gaits[0].steps, 5, &opts, z));
        for o in &others {
            assert_ne!(&base, o);
        }
    }
}
