//! The checked-in reference certificate verifies with the current kernel, and certifying the
//! library again reproduces its payload byte for byte (the producer is deterministic) on the
//! reference SIMD path, its claims within 1e-6 elsewhere (see `tests/common`).

#[allow(dead_code)]
mod common;

use base64::Engine;
use safeswitch_kernel::envelope::{canonical_json, parse_public_key};
use safeswitch_kernel::{Limits, verify::verify_envelope};

#[test]
fn demo_certificate_verifies_and_is_reproduced() {
    let env = std::fs::read("certificates/demo-three-gaits.json").unwrap();
    let key =
        parse_public_key(&std::fs::read_to_string("certificates/demo-three-gaits.pub").unwrap())
            .unwrap();
    let v =
        verify_envelope(&env, &key, &Limits::default()).expect("reference certificate verifies");
    assert_eq!(v.claims.names, ["G0-right", "G1-straight", "G2-left"]);

    let lib =
        safeswitch::library::load(std::path::Path::new("models/demo-three-gaits.toml")).unwrap();
    let c = safeswitch::certify::certify_library(&lib).unwrap();
    let fresh = canonical_json(&safeswitch::cert::body::body(&lib, &c)).unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&env).unwrap();
    let payload = base64::engine::general_purpose::STANDARD
        .decode(doc["payload"].as_str().unwrap())
        .unwrap();
    common::assert_reproduced("the demo library", &payload, &fresh, &v.claims, &c.claims);
}

/// The fallback comparison used off the reference SIMD path refuses a δ off by 1e-5, and on
/// the reference path a changed payload is refused outright.
#[test]
fn the_reproduction_check_can_fail() {
    let env = std::fs::read("certificates/demo-three-gaits.json").unwrap();
    let key =
        parse_public_key(&std::fs::read_to_string("certificates/demo-three-gaits.pub").unwrap())
            .unwrap();
    let v = verify_envelope(&env, &key, &Limits::default()).unwrap();
    assert_eq!(common::claims_agree(&v.claims, &v.claims), Ok(()));
    let mut off = v.claims.clone();
    off.delta = &off.delta * num_rational::BigRational::new(100_001.into(), 100_000.into());
    assert!(common::claims_agree(&v.claims, &off).is_err());
    let mut other = v.claims.clone();
    other.na_num += 1;
    assert!(common::claims_agree(&v.claims, &other).is_err());
    if common::same_simd_path() {
        let r = std::panic::catch_unwind(|| {
            common::assert_reproduced("a test", b"a", b"b", &v.claims, &v.claims)
        });
        assert!(
            r.is_err(),
            "a changed payload passed on the reference SIMD path"
        );
    } else {
        eprintln!("skipped the byte-identity half: this CPU is not on the reference SIMD path");
    }
}
