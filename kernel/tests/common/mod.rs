//! Shared by the kernel's tests on the reference certificates: open one with its own key, and
//! re-seal a changed body under a test key, so that only the kernel's mathematics (or its body
//! reader) can refuse the change, never the signature.

#![allow(dead_code)] // each test file uses a part

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use ed25519_dalek::{Signer, SigningKey};
use num_rational::BigRational;
use safeswitch_kernel::Limits;
use safeswitch_kernel::envelope::{
    EnvelopeSignature, PAYLOAD_TYPE, canonical_json, encode_envelope, key_id, open_envelope, pae,
    parse_public_key,
};
use safeswitch_kernel::verify::{Verified, VerifyError, verify_envelope};
use serde_json::Value;
use std::path::PathBuf;

/// The reference certificates under `certificates/`.
pub const REFERENCES: [&str; 3] = ["demo-three-gaits", "negative-fast-switching", "biped3d"];

fn path(name: &str, ext: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../certificates")
        .join(format!("{name}.{ext}"))
}

/// The reference envelope's bytes and its trusted key.
pub fn reference(name: &str) -> (Vec<u8>, [u8; 32]) {
    let bytes = std::fs::read(path(name, "json")).expect("reference certificate");
    let key = parse_public_key(&std::fs::read_to_string(path(name, "pub")).expect("key file"))
        .expect("reference key");
    (bytes, key)
}

/// The reference certificate's body, opened with its own key.
pub fn reference_body(name: &str) -> Value {
    let (bytes, key) = reference(name);
    open_envelope(&bytes, &key).expect("reference opens")
}

fn test_key() -> SigningKey {
    SigningKey::from_bytes(&[0x5a; 32])
}

/// `body` in a valid envelope signed by the test key, and that key.
pub fn seal(body: &Value) -> (Vec<u8>, [u8; 32]) {
    let key = test_key();
    let payload = canonical_json(body).expect("canonical body");
    let sig = key.sign(&pae(PAYLOAD_TYPE, &payload));
    let public = key.verifying_key().to_bytes();
    let bytes = encode_envelope(
        PAYLOAD_TYPE,
        &BASE64.encode(&payload),
        &[EnvelopeSignature {
            keyid: key_id(&public),
            sig: BASE64.encode(sig.to_bytes()),
        }],
    );
    (bytes, public)
}

/// Seals `body` under the test key and runs the whole check.
pub fn verify_body(body: &Value) -> Result<Verified, VerifyError> {
    let (bytes, key) = seal(body);
    verify_envelope(&bytes, &key, &Limits::default())
}

/// A rational claim of the body (a string such as `"-3/4"`).
pub fn rational(v: &Value) -> BigRational {
    v.as_str()
        .expect("a rational string")
        .parse()
        .expect("a rational")
}

/// The body's string form of `x` (lowest terms, as the schema requires).
pub fn text(x: &BigRational) -> Value {
    Value::String(x.to_string())
}
