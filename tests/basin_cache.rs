//! The basin cache (`safeswitch::basin_cache`): a certification through it equals one
//! without it; an intact entry is used; an entry the kernel refuses (or that leaves its
//! region) is ignored, searched again and rewritten.

use safeswitch::certify::{certify_library, certify_library_cached};
use safeswitch::fit::Cache;
use serde_json::Value;

fn entries(dir: &std::path::Path) -> Vec<(std::path::PathBuf, Value)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let j: Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
            (p, j)
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

fn rewrite(path: &std::path::Path, f: impl Fn(&mut Value)) {
    let mut v: Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(path, serde_json::to_vec(&v).unwrap()).unwrap();
}

#[test]
fn the_cache_reproduces_the_certification_and_refuses_what_the_kernel_refuses() {
    let lib =
        safeswitch::library::load(std::path::Path::new("models/demo-three-gaits.toml")).unwrap();
    let dir = std::env::temp_dir().join(format!("safeswitch-basin-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cache = Cache::new(dir.clone());
    let fresh = certify_library(&lib).unwrap();
    let first = certify_library_cached(&lib, Some(&cache)).unwrap();
    assert_eq!(first.certificate, fresh.certificate);
    assert_eq!(first.claims, fresh.claims);
    let stored = entries(&dir);
    // the demo's common-P search: each primitive's searched and Lyapunov-equation basins,
    // then every candidate P for every primitive
    assert!(stored.len() >= 6, "{} entries", stored.len());
    for (p, e) in &stored {
        assert_eq!(e["format"], "safeswitch-basin-cache-1", "{p:?}");
        assert!(e["certificate"]["level"].is_string());
    }

    // an intact entry is used: a diagnostic the kernel does not check comes back from it
    for (p, _) in &stored {
        rewrite(p, |v| v["sdp_solves"] = 987_654.into());
    }
    let hit = certify_library_cached(&lib, Some(&cache)).unwrap();
    assert_eq!(
        hit.certificate, fresh.certificate,
        "the certificate from the cache"
    );
    assert!(
        hit.basins.iter().all(|b| b.sdp_solves == 987_654),
        "the entries were not used"
    );

    // a raised level (the SoS identity no longer holds), a changed Gram entry, a truncated
    // file: each entry is ignored, searched again and rewritten; the result is unchanged
    for (k, (p, _)) in stored.iter().enumerate() {
        match k % 3 {
            0 => rewrite(p, |v| {
                let q: num_rational::BigRational =
                    v["certificate"]["level"].as_str().unwrap().parse().unwrap();
                v["certificate"]["level"] = (q * num_rational::BigRational::from_integer(2.into()))
                    .to_string()
                    .into();
            }),
            1 => rewrite(p, |v| {
                v["certificate"]["remainder"]["matrix"][0][0] = "1000".into();
            }),
            _ => {
                let bytes = std::fs::read(p).unwrap();
                std::fs::write(p, &bytes[..bytes.len() / 2]).unwrap();
            }
        }
    }
    let again = certify_library_cached(&lib, Some(&cache)).unwrap();
    assert_eq!(again.certificate, fresh.certificate);
    assert_eq!(again.claims, fresh.claims);
    assert!(
        again.basins.iter().all(|b| b.sdp_solves != 987_654),
        "a refused entry was used"
    );
    for ((p, before), (_, after)) in stored.iter().zip(entries(&dir)) {
        assert_eq!(
            before["certificate"], after["certificate"],
            "{p:?} was not rewritten with the search's result"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
