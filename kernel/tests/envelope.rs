//! The envelope layer: RFC 8785 canonical JSON, DSSE PAE, key ids and key files, and
//! `open_envelope` on valid and hostile envelopes (built here by hand, signed with a key
//! from a fixed seed).

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use ed25519_dalek::{Signer, SigningKey};
use safeswitch_kernel::envelope::{
    CanonError, EnvelopeError, EnvelopeSignature, MAX_CANONICAL_DEPTH, MAX_ENVELOPE_BYTES,
    MAX_SIGNATURES, PAYLOAD_TYPE, canonical_json, decode_hex32, encode_envelope, format_public_key,
    hex_lower, key_id, open_envelope, pae, parse_public_key,
};
use serde_json::{Value, json};

fn canon(v: &Value) -> String {
    String::from_utf8(canonical_json(v).expect("canonical")).expect("utf-8")
}

fn parse(text: &str) -> Value {
    serde_json::from_str(text).expect("test JSON")
}

// ----------------------------------------------------------------------------- JCS

#[test]
fn jcs_sorts_keys_by_utf16_code_units() {
    // UTF-16: é = 00E9 < 😀 = D83D DE00 < ｡ = FF61.
    // UTF-8 (and Rust `str` order) would put ｡ (EF BD A1) before 😀 (F0 9F 98 80).
    let v = parse(r#"{"\uff61":3,"\ud83d\ude00":2,"\u00e9":1}"#);
    assert_eq!(canon(&v), "{\"\u{e9}\":1,\"\u{1f600}\":2,\"\u{ff61}\":3}");

    // The key set of RFC 8785 §3.2.3, ordered by hand from the code units:
    // \r 000D, 1 0031, U+0080, ö 00F6, € 20AC, 😀 D83D, דּ FB33.
    let v = parse(
        r#"{"\u20ac":"Euro","\r":"CR","\ufb33":"Dalet","1":"One","\ud83d\ude00":"Emoji","\u0080":"Control","\u00f6":"o"}"#,
    );
    assert_eq!(
        canon(&v),
        "{\"\\r\":\"CR\",\"1\":\"One\",\"\u{80}\":\"Control\",\"\u{f6}\":\"o\",\
         \"\u{20ac}\":\"Euro\",\"\u{1f600}\":\"Emoji\",\"\u{fb33}\":\"Dalet\"}"
    );

    // Prefixes sort first; ASCII by code.
    let v = json!({"b": 0, "aa": 0, "a": 0, "B": 0, "": 0});
    assert_eq!(canon(&v), r#"{"":0,"B":0,"a":0,"aa":0,"b":0}"#);
}

#[test]
fn jcs_escapes_like_json_stringify() {
    let s = "\u{0}\u{1}\u{1f}\u{7f}\"\\/\u{8}\u{c}\n\r\t\u{2028}\u{e9}\u{1f600}<>&'";
    let got = canon(&Value::String(s.to_string()));
    let want = "\"\\u0000\\u0001\\u001f\u{7f}\\\"\\\\/\\b\\f\\n\\r\\t\u{2028}\u{e9}\u{1f600}<>&'\"";
    assert_eq!(got, want);
    // Escapes in keys too, and lowercase hex.
    let v = json!({"\u{1b}k\n": "\u{0b}"});
    assert_eq!(canon(&v), r#"{"\u001bk\n":"\u000b"}"#);
}

#[test]
fn jcs_nested_integers_and_literals() {
    let v = parse(
        r#" { "z" : [ 1 , -2 , { "y" : null , "x" : [ ] } , { } ] ,
              "m" : { "b" : true , "a" : false } , "r" : "12345/67891" } "#,
    );
    assert_eq!(
        canon(&v),
        r#"{"m":{"a":false,"b":true},"r":"12345/67891","z":[1,-2,{"x":[],"y":null},{}]}"#
    );
    let v = json!([0, -1, i64::MIN, i64::MAX, u64::MAX]);
    assert_eq!(
        canon(&v),
        "[0,-1,-9223372036854775808,9223372036854775807,18446744073709551615]"
    );
}

#[test]
fn jcs_refuses_floats_anywhere() {
    for text in [
        "1.5",
        "1.0",
        "1e3",
        "-0.0",
        "[1,2,3.25]",
        r#"{"a":{"b":[0,{"c":6.02e23}]}}"#,
        // Beyond u64: serde_json stores it as a float.
        "123456789012345678901234567890",
    ] {
        assert_eq!(
            canonical_json(&parse(text)),
            Err(CanonError::Float),
            "{text}"
        );
    }
    assert_eq!(canonical_json(&json!(2.0)), Err(CanonError::Float));
}

#[test]
fn jcs_refuses_too_deep_values_without_overflowing() {
    let mut v = json!(0);
    for _ in 0..(MAX_CANONICAL_DEPTH + 10) {
        v = Value::Array(vec![v]);
    }
    assert_eq!(
        canonical_json(&v),
        Err(CanonError::TooDeep {
            limit: MAX_CANONICAL_DEPTH
        })
    );
    let mut ok = json!(0);
    for _ in 0..MAX_CANONICAL_DEPTH {
        ok = json!({ "k": ok });
    }
    assert!(canonical_json(&ok).is_ok());
}

#[test]
fn jcs_is_a_fixed_point() {
    let v = parse(r#"{"b":[{"d":"\u0007é","c":-5}],"a":"x"}"#);
    let once = canonical_json(&v).unwrap();
    let again = canonical_json(&serde_json::from_slice(&once).unwrap()).unwrap();
    assert_eq!(once, again);
}

// ----------------------------------------------------------------------------- PAE, keys

#[test]
fn pae_matches_the_dsse_spec_example() {
    assert_eq!(
        pae("http://example.com/HelloWorld", b"hello world"),
        b"DSSEv1 29 http://example.com/HelloWorld 11 hello world".to_vec()
    );
    assert_eq!(pae("", b""), b"DSSEv1 0  0 ".to_vec());
}

const RFC8032_SEED: &str = "9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60";
const RFC8032_PUBLIC: &str = "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a";

#[test]
fn key_id_and_key_file_of_the_rfc8032_test_key() {
    let key = SigningKey::from_bytes(&decode_hex32(RFC8032_SEED).unwrap());
    let public = key.verifying_key().to_bytes();
    assert_eq!(hex_lower(&public), RFC8032_PUBLIC);
    // sha256 of the 32 raw bytes, computed independently (sha256sum).
    assert_eq!(
        key_id(&public),
        "21fe31dfa154a261626bf854046fd2271b7bed4b6abe45aa58877ef47f9721b9"
    );
    let file = format_public_key(&public);
    assert_eq!(file, format!("ed25519-pub:{RFC8032_PUBLIC}\n"));
    assert_eq!(parse_public_key(&file), Ok(public));
    assert_eq!(parse_public_key(file.trim_end()), Ok(public));
}

#[test]
fn malformed_public_key_files_are_refused() {
    let good = format!("ed25519-pub:{RFC8032_PUBLIC}");
    let non_point = (2u8..=255)
        .map(|b| {
            let mut k = [0u8; 32];
            k[0] = b;
            k
        })
        .find(|k| ed25519_dalek::VerifyingKey::from_bytes(k).is_err())
        .expect("some y has no x");
    let mut identity = [0u8; 32];
    identity[0] = 1; // y = 1: the neutral element, small order
    for bad in [
        String::new(),
        "\n".to_string(),
        RFC8032_PUBLIC.to_string(),
        format!("ed25519-public:{RFC8032_PUBLIC}"),
        format!("ED25519-PUB:{RFC8032_PUBLIC}"),
        good.to_uppercase().replace("ED25519-PUB", "ed25519-pub"),
        format!("{good}\n\n"),
        format!("{good}\r\n"),
        format!("{good} "),
        format!(" {good}"),
        format!("{good}\nsecond line"),
        format!("{good}00"),
        good[..good.len() - 2].to_string(),
        format!("ed25519-pub:{}", hex_lower(&non_point)),
        format_public_key(&identity),
    ] {
        assert!(
            matches!(parse_public_key(&bad), Err(EnvelopeError::BadKeyFile(_))),
            "{bad:?}"
        );
    }
}

// ----------------------------------------------------------------------------- envelopes

fn test_key(seed_byte: u8) -> SigningKey {
    SigningKey::from_bytes(&[seed_byte; 32])
}

fn public(key: &SigningKey) -> [u8; 32] {
    key.verifying_key().to_bytes()
}

fn signature_entry(key: &SigningKey, payload_type: &str, payload: &[u8]) -> EnvelopeSignature {
    EnvelopeSignature {
        keyid: key_id(&public(key)),
        sig: BASE64.encode(key.sign(&pae(payload_type, payload)).to_bytes()),
    }
}

/// An envelope in canonical form, signed by `key` over exactly `payload`.
fn envelope(payload: &[u8], key: &SigningKey) -> Vec<u8> {
    encode_envelope(
        PAYLOAD_TYPE,
        &BASE64.encode(payload),
        &[signature_entry(key, PAYLOAD_TYPE, payload)],
    )
}

fn body() -> Value {
    json!({
        "schema": 1,
        "name": "gaits \u{e9}\u{1f600}",
        "c": "12345/67891",
        "P": [["1/2", "-3/4"], ["-3/4", "5"]],
        "nested": {"b": [1, 2, {"z": null}], "a": true}
    })
}

#[test]
fn round_trip_with_the_right_key() {
    let key = test_key(7);
    let bytes = envelope(&canonical_json(&body()).unwrap(), &key);
    assert_eq!(bytes.last(), Some(&b'\n'));
    assert_eq!(open_envelope(&bytes, &public(&key)), Ok(body()));
}

#[test]
fn another_key_finds_no_signature() {
    let bytes = envelope(&canonical_json(&body()).unwrap(), &test_key(7));
    let other = public(&test_key(8));
    assert_eq!(
        open_envelope(&bytes, &other),
        Err(EnvelopeError::NoSignatureForKey {
            keyid: key_id(&other)
        })
    );
}

#[test]
fn a_keyid_claiming_the_trusted_key_does_not_help_a_forger() {
    let trusted = test_key(7);
    let forger = test_key(8);
    let payload = canonical_json(&body()).unwrap();
    let mut entry = signature_entry(&forger, PAYLOAD_TYPE, &payload);
    entry.keyid = key_id(&public(&trusted));
    let bytes = encode_envelope(PAYLOAD_TYPE, &BASE64.encode(&payload), &[entry]);
    assert_eq!(
        open_envelope(&bytes, &public(&trusted)),
        Err(EnvelopeError::BadSignature {
            keyid: key_id(&public(&trusted))
        })
    );
}

#[test]
fn several_signatures_one_of_them_good() {
    let trusted = test_key(7);
    let payload = canonical_json(&body()).unwrap();
    let mut forged = signature_entry(&test_key(9), PAYLOAD_TYPE, &payload);
    forged.keyid = key_id(&public(&trusted));
    let sigs = [
        signature_entry(&test_key(8), PAYLOAD_TYPE, &payload),
        forged,
        signature_entry(&trusted, PAYLOAD_TYPE, &payload),
    ];
    let bytes = encode_envelope(PAYLOAD_TYPE, &BASE64.encode(&payload), &sigs);
    assert_eq!(open_envelope(&bytes, &public(&trusted)), Ok(body()));
    // …and for the key of the first entry too.
    assert_eq!(open_envelope(&bytes, &public(&test_key(8))), Ok(body()));
}

#[test]
fn signature_over_another_payload_type_is_refused() {
    let key = test_key(7);
    let payload = canonical_json(&body()).unwrap();
    let entry = signature_entry(&key, "application/json", &payload);
    let bytes = encode_envelope(PAYLOAD_TYPE, &BASE64.encode(&payload), &[entry]);
    assert!(matches!(
        open_envelope(&bytes, &public(&key)),
        Err(EnvelopeError::BadSignature { .. })
    ));
}

#[test]
fn non_canonical_payloads_are_refused_even_when_signed() {
    let key = test_key(7);
    for text in [
        r#"{"b":1,"a":2}"#,
        r#"{"a": 2}"#,
        "{\"a\":2}\n",
        r#"{"a":"\u0041"}"#,
        r#"{"a":"\/"}"#,
        r#"{"a":1,"a":1}"#,
        r#"{"a":-0}"#,
        r#"{"a":01}"#,
    ] {
        let bytes = envelope(text.as_bytes(), &key);
        let got = open_envelope(&bytes, &public(&key));
        assert!(
            matches!(
                got,
                Err(EnvelopeError::PayloadNotCanonical
                    | EnvelopeError::PayloadNotJson(_)
                    // "-0" is parsed as a float
                    | EnvelopeError::PayloadCanon(CanonError::Float))
            ),
            "{text}: {got:?}"
        );
    }
    let bytes = envelope(br#"{"b":1,"a":2}"#, &key);
    assert_eq!(
        open_envelope(&bytes, &public(&key)),
        Err(EnvelopeError::PayloadNotCanonical)
    );
    let bytes = envelope(br#"{"a":1.5}"#, &key);
    assert_eq!(
        open_envelope(&bytes, &public(&key)),
        Err(EnvelopeError::PayloadCanon(CanonError::Float))
    );
    let bytes = envelope(b"{\"a\":", &key);
    assert!(matches!(
        open_envelope(&bytes, &public(&key)),
        Err(EnvelopeError::PayloadNotJson(_))
    ));
    let bytes = envelope(b"", &key);
    assert!(matches!(
        open_envelope(&bytes, &public(&key)),
        Err(EnvelopeError::PayloadNotJson(_))
    ));
}

/// A valid envelope's fields, as strings, to rebuild by hand.
fn valid_parts() -> (SigningKey, String, String, String) {
    let key = test_key(7);
    let payload = canonical_json(&body()).unwrap();
    let entry = signature_entry(&key, PAYLOAD_TYPE, &payload);
    (key, BASE64.encode(&payload), entry.keyid, entry.sig)
}

fn field_name(r: Result<Value, EnvelopeError>) -> (String, String) {
    match r {
        Err(EnvelopeError::Field { name, why }) => (name, why),
        other => panic!("expected a Field error, got {other:?}"),
    }
}

#[test]
fn envelope_structure_errors_name_the_field() {
    let (key, payload, keyid, sig) = valid_parts();
    let pk = public(&key);
    let t = PAYLOAD_TYPE;
    let cases: Vec<(String, &str, &str)> = vec![
        (
            format!(
                r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[{{"keyid":"{keyid}","sig":"{sig}"}}],"extra":1}}"#
            ),
            "extra",
            "unknown",
        ),
        (
            format!(
                r#"{{"payloadType":"{t}","payload":"{payload}","payload":"{payload}","signatures":[{{"keyid":"{keyid}","sig":"{sig}"}}]}}"#
            ),
            "payload",
            "duplicate",
        ),
        (
            format!(
                r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[{{"keyid":"{keyid}","keyid":"{keyid}","sig":"{sig}"}}]}}"#
            ),
            "signatures[0].keyid",
            "duplicate",
        ),
        (
            format!(
                r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[{{"keyid":"{keyid}","sig":"{sig}","public":"x"}}]}}"#
            ),
            "signatures[0].public",
            "unknown",
        ),
        (
            format!(
                r#"{{"payloadType":"{t}","signatures":[{{"keyid":"{keyid}","sig":"{sig}"}}]}}"#
            ),
            "payload",
            "missing",
        ),
        (
            format!(
                r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[{{"keyid":"{keyid}"}}]}}"#
            ),
            "signatures[0].sig",
            "missing",
        ),
        (
            format!(r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[]}}"#),
            "signatures",
            "empty",
        ),
        (
            format!(r#"{{"payloadType":"{t}","payload":"{payload}","signatures":{{}}}}"#),
            "signatures",
            "must be an array",
        ),
        (
            format!(r#"{{"payloadType":"{t}","payload":7,"signatures":[]}}"#),
            "payload",
            "must be a string",
        ),
        (
            format!(r#"{{"payloadType":null,"payload":"{payload}","signatures":[]}}"#),
            "payloadType",
            "must be a string",
        ),
        (
            format!(r#"{{"payloadType":"{t}","payload":"{payload}","signatures":["{sig}"]}}"#),
            "signatures[0]",
            "must be an object",
        ),
        (
            format!(
                r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[{{"keyid":["{keyid}"],"sig":"{sig}"}}]}}"#
            ),
            "signatures[0].keyid",
            "must be a string",
        ),
        (
            format!(
                r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[{{"keyid":"{keyid}","sig":"AAAA"}}]}}"#
            ),
            "signatures[0].sig",
            "64",
        ),
        ("[]".to_string(), "(envelope)", "must be an object"),
        ("\"x\"".to_string(), "(envelope)", "must be an object"),
    ];
    for (text, name, why) in cases {
        let (got_name, got_why) = field_name(open_envelope(text.as_bytes(), &pk));
        assert_eq!(got_name, name, "{text}");
        assert!(got_why.contains(why), "{text}: {got_why}");
    }
}

#[test]
fn too_many_signatures_are_refused_before_verifying() {
    let (key, payload, keyid, sig) = valid_parts();
    let sigs = vec![EnvelopeSignature { keyid, sig }; MAX_SIGNATURES + 1];
    let bytes = encode_envelope(PAYLOAD_TYPE, &payload, &sigs);
    let (name, _) = field_name(open_envelope(&bytes, &public(&key)));
    assert_eq!(name, "signatures");
    let sigs = &sigs[..MAX_SIGNATURES];
    let bytes = encode_envelope(PAYLOAD_TYPE, &payload, sigs);
    assert_eq!(open_envelope(&bytes, &public(&key)), Ok(body()));
}

#[test]
fn wrong_payload_type_is_refused() {
    let (key, payload, keyid, sig) = valid_parts();
    for t in [
        "application/json",
        "",
        "application/vnd.safeswitch.certificate.v2+json",
        "application/vnd.safeswitch.certificate.v1+json ",
    ] {
        let bytes = encode_envelope(
            t,
            &payload,
            &[EnvelopeSignature {
                keyid: keyid.clone(),
                sig: sig.clone(),
            }],
        );
        assert_eq!(
            open_envelope(&bytes, &public(&key)),
            Err(EnvelopeError::WrongPayloadType {
                found: t.to_string()
            })
        );
    }
}

#[test]
fn bad_base64_is_refused_with_the_field_named() {
    let (key, payload, keyid, sig) = valid_parts();
    let pk = public(&key);
    let with = |payload: &str, sig: &str| {
        encode_envelope(
            PAYLOAD_TYPE,
            payload,
            &[EnvelopeSignature {
                keyid: keyid.clone(),
                sig: sig.to_string(),
            }],
        )
    };
    let unpadded = sig.trim_end_matches('=');
    assert_ne!(unpadded, sig, "a 64-byte signature encodes with padding");
    // The last character before "==" carries 4 unused bits; setting one is non-canonical.
    let mut chars: Vec<char> = sig.chars().collect();
    let last = chars.len() - 3;
    let alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let pos = alphabet.find(chars[last]).unwrap();
    chars[last] = alphabet.chars().nth(pos ^ 1).unwrap();
    let trailing_bits: String = chars.into_iter().collect();
    let urlsafe = sig.replace('+', "-").replace('/', "_");
    for bad_sig in [
        unpadded.to_string(),
        trailing_bits,
        format!("{sig}="),
        format!(" {sig}"),
        format!("{}\n{}", &sig[..4], &sig[4..]),
        "!!!!".to_string(),
    ] {
        assert_eq!(
            open_envelope(&with(&payload, &bad_sig), &pk),
            Err(EnvelopeError::Base64 {
                field: "signatures[0].sig".to_string()
            }),
            "{bad_sig}"
        );
    }
    if urlsafe != sig {
        assert!(matches!(
            open_envelope(&with(&payload, &urlsafe), &pk),
            Err(EnvelopeError::Base64 { .. })
        ));
    }
    for bad_payload in [
        format!("{payload}A"),
        payload.trim_end_matches('=').to_string() + "x",
        format!("{payload}===="),
        "*".to_string(),
    ] {
        assert_eq!(
            open_envelope(&with(&bad_payload, &sig), &pk),
            Err(EnvelopeError::Base64 {
                field: "payload".to_string()
            }),
            "{bad_payload}"
        );
    }
}

#[test]
fn reformatted_envelopes_are_not_canonical() {
    let key = test_key(7);
    let pk = public(&key);
    let bytes = envelope(&canonical_json(&body()).unwrap(), &key);
    let text = String::from_utf8(bytes.clone()).unwrap();
    let value: Value = serde_json::from_slice(&bytes).unwrap();
    let pretty = serde_json::to_string_pretty(&value).unwrap() + "\n";
    let sorted = canon(&value) + "\n"; // keys sorted: payload before payloadType
    for variant in [
        text.trim_end().to_string(),
        format!("{text}\n"),
        format!(" {text}"),
        text.replace("\n", "\r\n"),
        text.replacen(":", ": ", 1),
        text.replacen("/", "\\/", 1),
        pretty,
        sorted,
    ] {
        assert_eq!(
            open_envelope(variant.as_bytes(), &pk),
            Err(EnvelopeError::EnvelopeNotCanonical),
            "{variant}"
        );
    }
}

#[test]
fn non_json_and_oversized_envelopes() {
    let pk = public(&test_key(7));
    for bad in [&b""[..], b"{", b"\xff\xfe", b"{}{}", b"nul", b"{\"a\":1.5}"] {
        assert!(
            matches!(open_envelope(bad, &pk), Err(EnvelopeError::NotJson(_))),
            "{bad:?}"
        );
    }
    let huge = vec![b' '; MAX_ENVELOPE_BYTES + 1];
    assert_eq!(
        open_envelope(&huge, &pk),
        Err(EnvelopeError::TooLarge {
            bytes: MAX_ENVELOPE_BYTES + 1,
            limit: MAX_ENVELOPE_BYTES
        })
    );
    // Deeply nested input is refused by the parser, not by overflowing the stack.
    let deep = "[".repeat(100_000);
    assert!(matches!(
        open_envelope(deep.as_bytes(), &pk),
        Err(EnvelopeError::NotJson(_))
    ));
}

#[test]
fn unusable_trusted_keys() {
    let bytes = envelope(&canonical_json(&body()).unwrap(), &test_key(7));
    let non_point = (2u8..=255)
        .map(|b| {
            let mut k = [0u8; 32];
            k[0] = b;
            k
        })
        .find(|k| ed25519_dalek::VerifyingKey::from_bytes(k).is_err())
        .unwrap();
    assert!(matches!(
        open_envelope(&bytes, &non_point),
        Err(EnvelopeError::BadTrustedKey(_) | EnvelopeError::NoSignatureForKey { .. })
    ));
}

#[test]
fn errors_display_what_failed() {
    let e = EnvelopeError::Field {
        name: "signatures[0].sig".into(),
        why: "missing".into(),
    };
    assert_eq!(e.to_string(), "envelope field `signatures[0].sig`: missing");
    assert!(
        EnvelopeError::NoSignatureForKey { keyid: "ab".into() }
            .to_string()
            .contains("ab")
    );
    assert!(CanonError::Float.to_string().contains("p/q"));
}

#[test]
fn huge_hostile_envelopes_are_refused_by_shape() {
    let (key, payload, keyid, sig) = valid_parts();
    let pk = public(&key);
    let t = PAYLOAD_TYPE;
    let entry = format!(r#"{{"keyid":"{keyid}","sig":"{sig}"}}"#);
    let many = vec![entry; 100_000].join(",");
    let text = format!(r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[{many}]}}"#);
    let (name, why) = field_name(open_envelope(text.as_bytes(), &pk));
    assert_eq!(name, "signatures");
    assert!(why.contains("100000 entries"), "{why}");

    let wide = vec!["[0,[1,{\"a\":[2]}],0,0,0,0,0,0]"; 200_000].join(",");
    let text = format!(r#"{{"payloadType":"{t}","junk":[{wide}]}}"#);
    let (name, why) = field_name(open_envelope(text.as_bytes(), &pk));
    assert_eq!((name.as_str(), why.as_str()), ("junk", "unknown field"));

    let members: Vec<String> = (0..100_000).map(|i| format!("\"k{i}\":[{i}]")).collect();
    let text = format!(r#"{{"payloadType":"{t}",{}}}"#, members.join(","));
    let (name, why) = field_name(open_envelope(text.as_bytes(), &pk));
    assert_eq!((name.as_str(), why.as_str()), ("k0", "unknown field"));

    // A duplicate as the 4th member, after all three known fields.
    let text = format!(
        r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[{}],"payloadType":"{t}"}}"#,
        format_args!(r#"{{"keyid":"{keyid}","sig":"{sig}"}}"#)
    );
    let (name, why) = field_name(open_envelope(text.as_bytes(), &pk));
    assert_eq!(
        (name.as_str(), why.as_str()),
        ("payloadType", "duplicate field")
    );

    // Containers where a signature's strings belong: reported as the wrong type.
    let text = format!(
        r#"{{"payloadType":"{t}","payload":"{payload}","signatures":[{{"keyid":{{"a":[1,2,3]}},"sig":"{sig}"}}]}}"#
    );
    let (name, why) = field_name(open_envelope(text.as_bytes(), &pk));
    assert_eq!(name, "signatures[0].keyid");
    assert!(why.contains("found an object"), "{why}");
}
