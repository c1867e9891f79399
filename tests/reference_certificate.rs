//! The checked-in reference certificate verifies with the current kernel, and certifying the
//! library again reproduces its payload byte for byte (the producer is deterministic).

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
    assert!(
        payload == fresh,
        "re-certifying the demo library changed the certificate body"
    );
}
