//! Sealing and opening certificates: round trips, determinism, and tampering — every
//! single-byte change and every truncation of a sealed certificate must be refused by the
//! kernel; key files are created 0600, never overwritten, and read back exactly.

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use ed25519_dalek::{Signer, SigningKey};
use safeswitch::cert::envelope::{
    KeyError, SigningKeyFile, generate_key, public_key_path, read_public_key, read_signing_key,
    seal, write_key_pair,
};
use safeswitch_kernel::envelope::{
    CanonError, EnvelopeError, EnvelopeSignature, PAYLOAD_TYPE, encode_envelope, key_id,
    open_envelope, pae, parse_public_key,
};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// A deterministic 64-bit LCG (Knuth's MMIX constants); the high bits are used.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn key(seed: u8) -> SigningKey {
    SigningKey::from_bytes(&[seed; 32])
}

fn public(key: &SigningKey) -> [u8; 32] {
    key.verifying_key().to_bytes()
}

/// A body shaped like a real certificate: nested objects, rational strings, matrices,
/// non-ASCII text; a few KB once canonical.
fn realistic_body() -> Value {
    let mut rng = Lcg(2024);
    let mut rational = || {
        let p = rng.next() % 200_000;
        let q = 1 + rng.next() % 99_999;
        let sign = if rng.next().is_multiple_of(2) {
            ""
        } else {
            "-"
        };
        format!("{sign}{p}/{q}")
    };
    let mut primitives = Vec::new();
    for name in ["G1 (slow)", "G2", "G3 \u{e9}lan"] {
        let gram: Vec<Vec<String>> = (0..8)
            .map(|_| (0..8).map(|_| rational()).collect())
            .collect();
        primitives.push(json!({
            "name": name,
            "z_star": [rational(), rational(), rational()],
            "P": [[rational(), rational()], [rational(), rational()]],
            "c": rational(),
            "lambda": "12345/67891",
            "Q": {"basis": [[0, 0], [1, 0], [0, 1], [2, 0], [1, 1], [0, 2], [3, 0], [2, 1]], "matrix": gram},
        }));
    }
    json!({
        "schema_version": 1,
        "tool": {"name": "safeswitch", "version": "0.1.0"},
        "model_sha256": "9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08",
        "settings": {"degree": 4, "kappa": "1/100", "alpha": "-3/7", "note": "tab\there \"quoted\""},
        "primitives": primitives,
        "bounds": {"N0": 3, "Na": "41/5", "omega": {"G1->G2": {"t": "7/9", "tau": "2/3"}}},
        "evidence": {"fit_residual_max": "1/1000000", "samples": 5000, "method": "grid"},
    })
}

// ----------------------------------------------------------------------------- seal / open

#[test]
fn seal_then_open_with_the_right_key_gives_the_body_back() {
    let k = key(1);
    let body = realistic_body();
    let env = seal(&body, &k).unwrap();
    assert!(env.len() > 4000, "realistic: {} bytes", env.len());
    assert_eq!(env.last(), Some(&b'\n'));
    assert_eq!(open_envelope(&env, &public(&k)), Ok(body));
}

#[test]
fn another_key_cannot_open_it() {
    let env = seal(&realistic_body(), &key(1)).unwrap();
    let other = public(&key(2));
    let got = open_envelope(&env, &other);
    assert!(
        matches!(
            got,
            Err(EnvelopeError::NoSignatureForKey { .. } | EnvelopeError::BadSignature { .. })
        ),
        "{got:?}"
    );
}

#[test]
fn sealing_is_deterministic() {
    let body = realistic_body();
    let a = seal(&body, &key(1)).unwrap();
    let b = seal(&body, &key(1)).unwrap();
    assert_eq!(a, b);
    // The same body built with its keys in another order seals to the same bytes.
    let reordered: Value =
        serde_json::from_str(&serde_json::to_string_pretty(&body).unwrap()).unwrap();
    assert_eq!(seal(&reordered, &key(1)).unwrap(), a);
    assert_ne!(seal(&body, &key(2)).unwrap(), a);
}

#[test]
fn seal_refuses_floats() {
    let mut body = realistic_body();
    body["settings"]["kappa"] = json!(0.01);
    assert_eq!(seal(&body, &key(1)), Err(CanonError::Float));
    assert_eq!(
        seal(&json!({"a": [1, {"b": 1.0}]}), &key(1)),
        Err(CanonError::Float)
    );
}

// ----------------------------------------------------------------------------- tampering

fn kind(e: &EnvelopeError) -> &'static str {
    match e {
        EnvelopeError::TooLarge { .. } => "TooLarge",
        EnvelopeError::NotJson(_) => "NotJson",
        EnvelopeError::Field { .. } => "Field",
        EnvelopeError::WrongPayloadType { .. } => "WrongPayloadType",
        EnvelopeError::Base64 { .. } => "Base64",
        EnvelopeError::EnvelopeNotCanonical => "EnvelopeNotCanonical",
        EnvelopeError::BadTrustedKey(_) => "BadTrustedKey",
        EnvelopeError::NoSignatureForKey { .. } => "NoSignatureForKey",
        EnvelopeError::BadSignature { .. } => "BadSignature",
        EnvelopeError::PayloadNotJson(_) => "PayloadNotJson",
        EnvelopeError::PayloadCanon(_) => "PayloadCanon",
        EnvelopeError::PayloadNotCanonical => "PayloadNotCanonical",
        EnvelopeError::BadKeyFile(_) => "BadKeyFile",
    }
}

#[test]
fn every_single_byte_flip_is_rejected() {
    let k = key(1);
    let pk = public(&k);
    let env = seal(&realistic_body(), &k).unwrap();
    assert!(open_envelope(&env, &pk).is_ok());

    let mut rng = Lcg(0x5afe_5717c4);
    // Every position once with a random nonzero mask, then 2,000 more random (position, mask).
    let mut trials: Vec<(usize, u8)> = Vec::new();
    for pos in 0..env.len() {
        trials.push((pos, 1 + rng.below(255) as u8));
    }
    for _ in 0..2000 {
        trials.push((rng.below(env.len()), 1 + rng.below(255) as u8));
    }
    // Single-bit flips and the masks that turn whitespace into whitespace, at the end.
    for mask in [0x01, 0x02, 0x03, 0x07, 0x2a, 0x80] {
        trials.push((env.len() - 1, mask));
    }

    let mut rejected = 0usize;
    let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
    let mut accepted = Vec::new();
    for &(pos, mask) in &trials {
        assert_ne!(mask, 0);
        let mut t = env.clone();
        t[pos] ^= mask;
        match open_envelope(&t, &pk) {
            Err(e) => {
                rejected += 1;
                *kinds.entry(kind(&e)).or_default() += 1;
            }
            Ok(_) => accepted.push((pos, mask)),
        }
    }
    eprintln!(
        "{} flips over {} bytes, rejected {rejected}: {kinds:?}",
        trials.len(),
        env.len()
    );
    assert!(
        accepted.is_empty(),
        "accepted tampered envelopes: {accepted:?}"
    );
    assert!(trials.len() >= 1000 + env.len());
    assert_eq!(rejected, trials.len());
    // The flips reach every layer: the signature itself catches the payload ones.
    assert!(
        kinds.get("BadSignature").copied().unwrap_or(0) > 100,
        "{kinds:?}"
    );
}

#[test]
fn every_truncation_is_rejected() {
    let k = key(1);
    let pk = public(&k);
    let env = seal(&realistic_body(), &k).unwrap();
    let mut rejected = 0usize;
    for len in 0..env.len() {
        assert!(
            open_envelope(&env[..len], &pk).is_err(),
            "truncated to {len} of {} bytes: accepted",
            env.len()
        );
        rejected += 1;
    }
    assert_eq!(rejected, env.len());
    assert!(rejected > 4000);
    // Appending is refused too.
    for extra in [&b"\n"[..], b" ", b"x", b"{}", b"\0"] {
        let mut t = env.clone();
        t.extend_from_slice(extra);
        assert!(open_envelope(&t, &pk).is_err(), "{extra:?}");
    }
}

// ----------------------------------------------------------------------------- malformed

/// A sealed envelope's text, and the pieces to rebuild it differently.
fn sealed_text() -> (String, [u8; 32]) {
    let k = key(1);
    let env = seal(&json!({"a": "1/2", "b": [1, 2]}), &k).unwrap();
    (String::from_utf8(env).unwrap(), public(&k))
}

fn sig_entry(k: &SigningKey, payload: &[u8]) -> EnvelopeSignature {
    EnvelopeSignature {
        keyid: key_id(&public(k)),
        sig: BASE64.encode(k.sign(&pae(PAYLOAD_TYPE, payload)).to_bytes()),
    }
}

#[test]
fn non_canonical_payloads_with_valid_signatures_are_refused() {
    let k = key(1);
    for payload in [
        &br#"{"b":[1,2],"a":"1/2"}"#[..],
        br#"{"a": "1/2","b":[1,2]}"#,
        b"{\"a\":\"1/2\",\"b\":[1,2]}\n",
        br#"{"a":"1\/2","b":[1,2]}"#,
        br#"{"a":"1/2","a":"1/2","b":[1,2]}"#,
    ] {
        let env = encode_envelope(
            PAYLOAD_TYPE,
            &BASE64.encode(payload),
            &[sig_entry(&k, payload)],
        );
        assert_eq!(
            open_envelope(&env, &public(&k)),
            Err(EnvelopeError::PayloadNotCanonical),
            "{}",
            String::from_utf8_lossy(payload)
        );
    }
}

#[test]
fn wrong_payload_type_is_refused() {
    let (text, pk) = sealed_text();
    let bad = text.replace(PAYLOAD_TYPE, "application/json");
    assert_eq!(
        open_envelope(bad.as_bytes(), &pk),
        Err(EnvelopeError::WrongPayloadType {
            found: "application/json".to_string()
        })
    );
}

#[test]
fn unknown_extra_field_is_refused() {
    let (text, pk) = sealed_text();
    let bad = text.replace("]}\n", "],\"comment\":\"hi\"}\n");
    assert_ne!(bad, text);
    assert_eq!(
        open_envelope(bad.as_bytes(), &pk),
        Err(EnvelopeError::Field {
            name: "comment".to_string(),
            why: "unknown field".to_string()
        })
    );
    let bad = text.replace("\"}]}", "\",\"cert\":\"x\"}]}");
    assert_ne!(bad, text);
    assert!(matches!(
        open_envelope(bad.as_bytes(), &pk),
        Err(EnvelopeError::Field { name, .. }) if name == "signatures[0].cert"
    ));
}

#[test]
fn duplicate_field_is_refused() {
    let (text, pk) = sealed_text();
    let v: Value = serde_json::from_str(&text).unwrap();
    let payload = v["payload"].as_str().unwrap();
    // A second "payload" (even an identical one) would let two readers see two bodies.
    let bad = text.replace(
        ",\"signatures\"",
        &format!(",\"payload\":\"{payload}\",\"signatures\""),
    );
    assert_ne!(bad, text);
    assert_eq!(
        open_envelope(bad.as_bytes(), &pk),
        Err(EnvelopeError::Field {
            name: "payload".to_string(),
            why: "duplicate field".to_string()
        })
    );
}

#[test]
fn bad_base64_is_refused() {
    let (text, pk) = sealed_text();
    let v: Value = serde_json::from_str(&text).unwrap();
    let payload = v["payload"].as_str().unwrap();
    let sig = v["signatures"][0]["sig"].as_str().unwrap();
    for (bad, field) in [
        (text.replace(payload, &format!("{payload}=")), "payload"),
        (text.replace(payload, &payload[1..]), "payload"),
        (text.replace(payload, &format!("*{payload}")), "payload"),
        (
            text.replace(sig, sig.trim_end_matches('=')),
            "signatures[0].sig",
        ),
        (
            text.replace(sig, &format!("{}%{}", &sig[..10], &sig[11..])),
            "signatures[0].sig",
        ),
    ] {
        assert_eq!(
            open_envelope(bad.as_bytes(), &pk),
            Err(EnvelopeError::Base64 {
                field: field.to_string()
            }),
            "{bad}"
        );
    }
}

#[test]
fn empty_signature_list_is_refused() {
    let (text, pk) = sealed_text();
    let start = text.find("\"signatures\":[").unwrap() + "\"signatures\":[".len();
    let bad = format!("{}]}}\n", &text[..start]);
    assert!(matches!(
        open_envelope(bad.as_bytes(), &pk),
        Err(EnvelopeError::Field { name, why }) if name == "signatures" && why.contains("empty")
    ));
}

// ----------------------------------------------------------------------------- key files

/// A fresh empty directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let dir =
            std::env::temp_dir().join(format!("safeswitch-envelope-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn key_pair_files_mode_format_and_no_overwrite() {
    use std::os::unix::fs::PermissionsExt;

    let dir = TempDir::new("pair");
    let path = dir.0.join("KEY");
    let k = generate_key();
    let pub_path = write_key_pair(&path, &k).unwrap();
    assert_eq!(pub_path, dir.0.join("KEY.pub"));
    assert_eq!(public_key_path(&path), pub_path);

    let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600, "secret key mode {mode:o}");

    let secret_text = std::fs::read_to_string(&path).unwrap();
    assert!(secret_text.starts_with("ed25519-secret:") && secret_text.ends_with('\n'));
    assert_eq!(secret_text.len(), "ed25519-secret:".len() + 64 + 1);
    let pub_text = std::fs::read_to_string(&pub_path).unwrap();
    assert_eq!(parse_public_key(&pub_text), Ok(public(&k)));
    assert_eq!(read_public_key(&pub_path).unwrap(), public(&k));
    assert_eq!(read_signing_key(&path).unwrap().to_bytes(), k.to_bytes());

    // No temporary files left behind.
    let mut names: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["KEY", "KEY.pub"]);

    // Refuses to overwrite, names the file, leaves both files as they were.
    let err = write_key_pair(&path, &generate_key()).unwrap_err();
    assert!(
        matches!(&err, KeyError::Exists { path: p } if *p == path),
        "{err:?}"
    );
    assert!(err.to_string().contains("KEY"), "{err}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), secret_text);
    assert_eq!(std::fs::read_to_string(&pub_path).unwrap(), pub_text);

    // A sealed certificate opens with the key read back from the .pub file.
    let signer = read_signing_key(&path).unwrap();
    let env = seal(&realistic_body(), &signer).unwrap();
    assert_eq!(
        open_envelope(&env, &read_public_key(&pub_path).unwrap()),
        Ok(realistic_body())
    );
}

#[test]
fn generated_keys_differ() {
    assert_ne!(generate_key().to_bytes(), generate_key().to_bytes());
}

#[test]
fn malformed_and_missing_key_files_are_clear_errors() {
    let dir = TempDir::new("bad");
    let good = SigningKeyFile::new(key(3)).to_text();
    let bad_secret = [
        String::new(),
        good.trim_end().to_uppercase(),
        good.replace("ed25519-secret:", "ed25519-pub:"),
        good.replace("ed25519-secret:", ""),
        format!("{good}\n"),
        format!("{good}extra"),
        good[..good.len() - 3].to_string() + "\n",
        good.replace('\n', "0\n"),
        good.replacen("03", "0g", 1),
        good.replace('\n', "\r\n"),
    ];
    for (i, text) in bad_secret.iter().enumerate() {
        let path = dir.0.join(format!("secret{i}"));
        std::fs::write(&path, text).unwrap();
        let err = read_signing_key(&path).unwrap_err();
        assert!(
            matches!(&err, KeyError::Malformed { path: p, .. } if *p == path),
            "{text:?}: {err:?}"
        );
        assert!(!err.to_string().contains(good.trim_end()), "secret echoed");
    }
    let binary = dir.0.join("binary");
    std::fs::write(&binary, b"\xff\xfe").unwrap();
    assert!(matches!(
        read_signing_key(&binary),
        Err(KeyError::Malformed { .. })
    ));

    let missing = dir.0.join("nope");
    let err = read_signing_key(&missing).unwrap_err();
    assert!(matches!(&err, KeyError::NotFound { .. }), "{err:?}");
    assert!(err.to_string().contains("nope"));
    assert!(matches!(
        read_public_key(&missing),
        Err(KeyError::NotFound { .. })
    ));

    let pub_path = dir.0.join("x.pub");
    std::fs::write(&pub_path, good.replace("secret", "pub") + "junk").unwrap();
    assert!(matches!(
        read_public_key(&pub_path),
        Err(KeyError::Malformed { .. })
    ));
    // A secret key file is not a public key file.
    std::fs::write(&pub_path, &good).unwrap();
    assert!(matches!(
        read_public_key(&pub_path),
        Err(KeyError::Malformed { .. })
    ));
    // Round trip of the good text.
    let ok = dir.0.join("ok");
    std::fs::write(&ok, &good).unwrap();
    assert_eq!(read_signing_key(&ok).unwrap().to_bytes(), key(3).to_bytes());
}

#[test]
fn secret_key_file_debug_does_not_leak_the_secret() {
    let f = SigningKeyFile::new(key(3));
    let debug = format!("{f:?}");
    let hex = f.to_text();
    let secret_hex = hex.trim_end().trim_start_matches("ed25519-secret:");
    assert!(!debug.contains(secret_hex), "{debug}");
    assert!(debug.contains(&key_id(&f.public_key())));
}
