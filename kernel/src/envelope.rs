//! Opening a signed certificate: the DSSE envelope, its Ed25519 signature, and the canonical
//! (RFC 8785 / JCS) form of the body.
//!
//! Nothing here is mathematics, so no `proofs/` file justifies it; it implements three
//! published formats — RFC 8785 (JSON Canonicalization Scheme), DSSE v1 (Dead Simple Signing
//! Envelope: the pre-authentication encoding PAE) and RFC 8032 (Ed25519, checked with
//! `verify_strict`, which also refuses small-order keys and non-canonical `R`/`S`).
//!
//! The rules are strict on purpose, so that **a certificate has exactly one byte
//! representation**: given a body and a key there is exactly one file `open_envelope`
//! accepts (Ed25519 signatures are deterministic). Concretely:
//!
//! * the payload must be byte-identical to the JCS form of the JSON it parses to (no floats,
//!   no whitespace, sorted keys, no duplicate keys, no escapes other than the mandatory ones);
//! * the envelope itself must be byte-identical to [`encode_envelope`] of its fields: compact,
//!   fields in the order `payloadType`, `payload`, `signatures` (and `keyid`, `sig` inside each
//!   signature), strings escaped as JCS does, one trailing newline. This is what makes every
//!   single-byte change of a valid file fail (even one that turns a newline into a space).
//!
//! serde_json parses a JSON number with a fraction or exponent into an `f64` internally; this
//! module never computes with such a value — it only detects it and refuses.

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use ed25519_dalek::{Signature, VerifyingKey};
use serde::de::{
    self, Deserialize, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor,
};
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::fmt;

/// The DSSE `payloadType` of a safeswitch certificate body.
pub const PAYLOAD_TYPE: &str = "application/vnd.safeswitch.certificate.v1+json";

/// Largest envelope [`open_envelope`] reads, in bytes (checked before parsing).
pub const MAX_ENVELOPE_BYTES: usize = 32 * 1024 * 1024;

/// Most signatures an envelope may carry. Every signature whose key id matches the trusted
/// key is verified, so without a bound a hostile file could demand ~10⁵ verifications.
pub const MAX_SIGNATURES: usize = 16;

/// Deepest nesting of arrays/objects [`canonical_json`] serialises (it recurses; a `Value`
/// built in memory can be arbitrarily deep). serde_json's parser already stops at 128.
pub const MAX_CANONICAL_DEPTH: usize = 256;

const PUBLIC_KEY_PREFIX: &str = "ed25519-pub:";

/// Why a JSON value has no canonical form here.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CanonError {
    /// A number that is not an integer (fraction or exponent, or an integer too large for
    /// 64 bits, which serde_json stores as a float). Certificate bodies carry rationals as
    /// `"p/q"` strings instead.
    Float,
    /// Nesting deeper than [`MAX_CANONICAL_DEPTH`].
    TooDeep { limit: usize },
}

impl fmt::Display for CanonError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CanonError::Float => write!(
                f,
                "the JSON contains a non-integer number (floats are not allowed; write rationals as \"p/q\" strings)"
            ),
            CanonError::TooDeep { limit } => {
                write!(
                    f,
                    "the JSON nests arrays/objects deeper than {limit} levels"
                )
            }
        }
    }
}

impl std::error::Error for CanonError {}

/// Why an envelope (or a public key file) was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EnvelopeError {
    /// The file exceeds [`MAX_ENVELOPE_BYTES`].
    TooLarge { bytes: usize, limit: usize },
    /// The envelope is not (UTF-8) JSON.
    NotJson(String),
    /// A field is missing, unknown, duplicated, of the wrong type or of the wrong shape.
    /// `name` is a path such as `payload` or `signatures[1].sig`.
    Field { name: String, why: String },
    /// `payloadType` is not [`PAYLOAD_TYPE`].
    WrongPayloadType { found: String },
    /// The named field is not strict standard base64 (padded, canonical, no whitespace).
    Base64 { field: String },
    /// The envelope is valid JSON with valid fields but not in the one canonical byte form
    /// ([`encode_envelope`]): e.g. reformatted, fields reordered, escapes changed.
    EnvelopeNotCanonical,
    /// The trusted key itself is not a usable Ed25519 public key.
    BadTrustedKey(String),
    /// No signature names the trusted key's id.
    NoSignatureForKey { keyid: String },
    /// Signatures name the trusted key's id, but none verifies.
    BadSignature { keyid: String },
    /// The signed payload is not JSON.
    PayloadNotJson(String),
    /// The signed payload is JSON without a canonical form (a float, too deep).
    PayloadCanon(CanonError),
    /// The signed payload is JSON but not byte-identical to its canonical (JCS) form.
    PayloadNotCanonical,
    /// A public key file is malformed.
    BadKeyFile(String),
}

impl fmt::Display for EnvelopeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EnvelopeError::TooLarge { bytes, limit } => {
                write!(
                    f,
                    "envelope is {bytes} bytes, more than the limit of {limit}"
                )
            }
            EnvelopeError::NotJson(e) => write!(f, "envelope is not JSON: {e}"),
            EnvelopeError::Field { name, why } => write!(f, "envelope field `{name}`: {why}"),
            EnvelopeError::WrongPayloadType { found } => write!(
                f,
                "envelope payloadType is {found:?}, expected {PAYLOAD_TYPE:?}"
            ),
            EnvelopeError::Base64 { field } => write!(
                f,
                "envelope field `{field}` is not strict padded standard base64"
            ),
            EnvelopeError::EnvelopeNotCanonical => write!(
                f,
                "envelope is not in canonical form (compact JSON, fields in the order payloadType, payload, signatures[keyid, sig], one trailing newline); it was altered or not written by safeswitch"
            ),
            EnvelopeError::BadTrustedKey(why) => write!(f, "trusted public key unusable: {why}"),
            EnvelopeError::NoSignatureForKey { keyid } => {
                write!(
                    f,
                    "no signature in the envelope is by the trusted key (key id {keyid})"
                )
            }
            EnvelopeError::BadSignature { keyid } => write!(
                f,
                "signature by key id {keyid} does not verify: the certificate was altered or signed by another key"
            ),
            EnvelopeError::PayloadNotJson(e) => write!(f, "signed payload is not JSON: {e}"),
            EnvelopeError::PayloadCanon(e) => write!(f, "signed payload: {e}"),
            EnvelopeError::PayloadNotCanonical => write!(
                f,
                "signed payload is not canonical JSON (RFC 8785): every certificate must have exactly one byte representation"
            ),
            EnvelopeError::BadKeyFile(why) => write!(f, "public key file: {why}"),
        }
    }
}

impl std::error::Error for EnvelopeError {}

// ---------------------------------------------------------------------------------------
// Canonical JSON (RFC 8785), integers only
// ---------------------------------------------------------------------------------------

/// RFC 8785 (JCS) canonical serialisation of a JSON value that contains no floats: object
/// keys sorted by their UTF-16 code units, no whitespace, strings escaped as ECMAScript's
/// `JSON.stringify` does (`\"` `\\` `\b` `\f` `\n` `\r` `\t`, other controls below U+0020 as
/// `\u00xx` in lowercase hex, everything else literal UTF-8), integers in plain decimal.
///
/// Any non-integer number is refused with [`CanonError::Float`]. Integers beyond ±2⁵³ are
/// written exactly (JCS proper would round them through an IEEE double); certificate bodies
/// should carry large integers as strings anyway.
pub fn canonical_json(v: &Value) -> Result<Vec<u8>, CanonError> {
    let mut out = Vec::new();
    write_canonical(v, 0, &mut out)?;
    Ok(out)
}

fn write_canonical(v: &Value, depth: usize, out: &mut Vec<u8>) -> Result<(), CanonError> {
    match v {
        Value::Null => out.extend_from_slice(b"null"),
        Value::Bool(true) => out.extend_from_slice(b"true"),
        Value::Bool(false) => out.extend_from_slice(b"false"),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                out.extend_from_slice(i.to_string().as_bytes());
            } else if let Some(u) = n.as_u64() {
                out.extend_from_slice(u.to_string().as_bytes());
            } else {
                return Err(CanonError::Float);
            }
        }
        Value::String(s) => write_json_string(s, out),
        Value::Array(items) => {
            if depth >= MAX_CANONICAL_DEPTH {
                return Err(CanonError::TooDeep {
                    limit: MAX_CANONICAL_DEPTH,
                });
            }
            out.push(b'[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(b',');
                }
                write_canonical(item, depth + 1, out)?;
            }
            out.push(b']');
        }
        Value::Object(map) => {
            if depth >= MAX_CANONICAL_DEPTH {
                return Err(CanonError::TooDeep {
                    limit: MAX_CANONICAL_DEPTH,
                });
            }
            let mut entries: Vec<(&String, &Value)> = map.iter().collect();
            // RFC 8785 §3.2.3: sort by UTF-16 code units, which differs from UTF-8 byte
            // order (and from Rust's `str` order) for characters above U+FFFF.
            entries.sort_by(|a, b| a.0.encode_utf16().cmp(b.0.encode_utf16()));
            out.push(b'{');
            for (i, (key, value)) in entries.into_iter().enumerate() {
                if i > 0 {
                    out.push(b',');
                }
                write_json_string(key, out);
                out.push(b':');
                write_canonical(value, depth + 1, out)?;
            }
            out.push(b'}');
        }
    }
    Ok(())
}

/// Writes `s` as a JSON string the way RFC 8785 §3.2.2.2 (ECMAScript `JSON.stringify`) does.
fn write_json_string(s: &str, out: &mut Vec<u8>) {
    const HEX: &[u8; 16] = b"0123456789abcdef";
    out.push(b'"');
    // Bytes ≥ 0x80 belong to multi-byte UTF-8 sequences and are copied literally.
    for &b in s.as_bytes() {
        match b {
            b'"' => out.extend_from_slice(b"\\\""),
            b'\\' => out.extend_from_slice(b"\\\\"),
            0x08 => out.extend_from_slice(b"\\b"),
            0x0c => out.extend_from_slice(b"\\f"),
            b'\n' => out.extend_from_slice(b"\\n"),
            b'\r' => out.extend_from_slice(b"\\r"),
            b'\t' => out.extend_from_slice(b"\\t"),
            0x00..=0x1f => {
                out.extend_from_slice(b"\\u00");
                out.push(HEX[usize::from(b >> 4)]);
                out.push(HEX[usize::from(b & 0x0f)]);
            }
            _ => out.push(b),
        }
    }
    out.push(b'"');
}

// ---------------------------------------------------------------------------------------
// DSSE, key ids, key files
// ---------------------------------------------------------------------------------------

/// DSSE v1 pre-authentication encoding, the byte string that is actually signed:
/// `"DSSEv1" SP LEN(type) SP type SP LEN(body) SP body`, LEN the ASCII decimal byte length.
/// Binding the type into the signed bytes stops a signature being replayed under another type.
pub fn pae(payload_type: &str, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload_type.len() + payload.len() + 32);
    out.extend_from_slice(b"DSSEv1 ");
    out.extend_from_slice(payload_type.len().to_string().as_bytes());
    out.push(b' ');
    out.extend_from_slice(payload_type.as_bytes());
    out.push(b' ');
    out.extend_from_slice(payload.len().to_string().as_bytes());
    out.push(b' ');
    out.extend_from_slice(payload);
    out
}

/// Lowercase hex of `bytes`.
pub fn hex_lower(bytes: &[u8]) -> String {
    const HEX: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(bytes.len() * 2);
    for &b in bytes {
        s.push(char::from(HEX[usize::from(b >> 4)]));
        s.push(char::from(HEX[usize::from(b & 0x0f)]));
    }
    s
}

/// Exactly 64 lowercase hex digits → 32 bytes; anything else → `None`.
pub fn decode_hex32(s: &str) -> Option<[u8; 32]> {
    fn digit(c: u8) -> Option<u8> {
        match c {
            b'0'..=b'9' => Some(c - b'0'),
            b'a'..=b'f' => Some(c - b'a' + 10),
            _ => None,
        }
    }
    let bytes = s.as_bytes();
    if bytes.len() != 64 {
        return None;
    }
    let mut out = [0u8; 32];
    for (o, pair) in out.iter_mut().zip(bytes.chunks_exact(2)) {
        *o = (digit(pair[0])? << 4) | digit(pair[1])?;
    }
    Some(out)
}

/// Lowercase hex SHA-256 of the 32 raw public-key bytes (the DSSE `keyid`).
pub fn key_id(public_key: &[u8; 32]) -> String {
    hex_lower(&Sha256::digest(public_key))
}

/// Parses a public key file: one line `ed25519-pub:<64 lowercase hex chars>` (a trailing
/// newline is allowed, nothing else). The key must also be a valid Ed25519 point of large
/// order, so that a typo cannot produce a key that "verifies" forged signatures.
pub fn parse_public_key(text: &str) -> Result<[u8; 32], EnvelopeError> {
    let bad = |why: &str| EnvelopeError::BadKeyFile(why.to_string());
    let rest = text.strip_prefix(PUBLIC_KEY_PREFIX).ok_or_else(|| {
        bad("must be one line \"ed25519-pub:<64 lowercase hex digits>\" (wrong prefix)")
    })?;
    let hex = rest.strip_suffix('\n').unwrap_or(rest);
    let key = decode_hex32(hex).ok_or_else(|| {
        bad("must be one line \"ed25519-pub:<64 lowercase hex digits>\" (the key is not 64 lowercase hex digits, or there is more on the line or in the file)")
    })?;
    let point = VerifyingKey::from_bytes(&key)
        .map_err(|_| bad("the 32 bytes are not an Ed25519 public key (not a curve point)"))?;
    if point.is_weak() {
        return Err(bad("the key is a small-order (weak) Ed25519 point"));
    }
    Ok(key)
}

/// The public key file for `key`: `"ed25519-pub:<hex>\n"` (what [`parse_public_key`] reads).
pub fn format_public_key(key: &[u8; 32]) -> String {
    format!("{PUBLIC_KEY_PREFIX}{}\n", hex_lower(key))
}

/// One DSSE signature as it appears in the envelope: the key id and the base64 signature.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EnvelopeSignature {
    pub keyid: String,
    pub sig: String,
}

/// The one canonical byte form of an envelope with these (already base64-encoded) fields:
/// `{"payloadType":…,"payload":…,"signatures":[{"keyid":…,"sig":…},…]}` + `"\n"`, compact,
/// strings escaped as in [`canonical_json`]. The producer writes exactly this;
/// [`open_envelope`] accepts nothing else.
pub fn encode_envelope(
    payload_type: &str,
    payload_base64: &str,
    signatures: &[EnvelopeSignature],
) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload_base64.len() + 256);
    out.extend_from_slice(b"{\"payloadType\":");
    write_json_string(payload_type, &mut out);
    out.extend_from_slice(b",\"payload\":");
    write_json_string(payload_base64, &mut out);
    out.extend_from_slice(b",\"signatures\":[");
    for (i, s) in signatures.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        out.extend_from_slice(b"{\"keyid\":");
        write_json_string(&s.keyid, &mut out);
        out.extend_from_slice(b",\"sig\":");
        write_json_string(&s.sig, &mut out);
        out.push(b'}');
    }
    out.extend_from_slice(b"]}\n");
    out
}

// ---------------------------------------------------------------------------------------
// Opening
// ---------------------------------------------------------------------------------------

/// Opens a DSSE envelope `{"payloadType","payload","signatures":[{"keyid","sig"}]}` signed by
/// `trusted` and returns the parsed payload.
///
/// In order: size ≤ [`MAX_ENVELOPE_BYTES`]; JSON with exactly these fields (unknown, duplicate,
/// missing or mistyped fields refused); `payloadType` = [`PAYLOAD_TYPE`]; `payload` and every
/// `sig` strict padded standard base64, each `sig` 64 bytes; 1 to [`MAX_SIGNATURES`]
/// signatures; the bytes equal [`encode_envelope`] of the fields; among the signatures, those
/// whose `keyid` equals [`key_id`]`(trusted)` are tried (the key id only selects; the key is
/// the caller's, never the file's) and at least one must pass Ed25519 `verify_strict` over
/// [`pae`]`(payloadType, payload)`; finally the payload must parse as JSON and be
/// byte-identical to its own [`canonical_json`].
pub fn open_envelope(bytes: &[u8], trusted: &[u8; 32]) -> Result<Value, EnvelopeError> {
    if bytes.len() > MAX_ENVELOPE_BYTES {
        return Err(EnvelopeError::TooLarge {
            bytes: bytes.len(),
            limit: MAX_ENVELOPE_BYTES,
        });
    }
    let tree: Json =
        serde_json::from_slice(bytes).map_err(|e| EnvelopeError::NotJson(e.to_string()))?;
    let fields = object_fields(tree, "", &["payloadType", "payload", "signatures"])?;
    let [payload_type, payload, signatures] = fields;

    let payload_type = string_field(payload_type, "payloadType")?;
    if payload_type != PAYLOAD_TYPE {
        return Err(EnvelopeError::WrongPayloadType {
            found: payload_type,
        });
    }
    let payload_base64 = string_field(payload, "payload")?;
    let payload = decode_base64(&payload_base64, "payload")?;

    let Json::Array {
        items: entries,
        len,
    } = signatures
    else {
        return Err(wrong_type("signatures", "an array", &signatures));
    };
    if len == 0 {
        return Err(field_error(
            "signatures",
            "is empty: the envelope must carry at least one signature",
        ));
    }
    if len > MAX_SIGNATURES {
        return Err(field_error(
            "signatures",
            &format!("has {len} entries, more than the limit of {MAX_SIGNATURES}"),
        ));
    }
    let mut listed = Vec::with_capacity(entries.len());
    let mut decoded = Vec::with_capacity(entries.len());
    for (i, entry) in entries.into_iter().enumerate() {
        let at = format!("signatures[{i}]");
        let [keyid, sig] = object_fields(entry, &at, &["keyid", "sig"])?;
        let keyid = string_field(keyid, &format!("{at}.keyid"))?;
        let sig_field = format!("{at}.sig");
        let sig = string_field(sig, &sig_field)?;
        let raw = decode_base64(&sig, &sig_field)?;
        let raw: [u8; 64] = raw.as_slice().try_into().map_err(|_| {
            field_error(
                &sig_field,
                &format!(
                    "decodes to {} bytes, an Ed25519 signature has 64",
                    raw.len()
                ),
            )
        })?;
        decoded.push(Signature::from_bytes(&raw));
        listed.push(EnvelopeSignature { keyid, sig });
    }

    if encode_envelope(&payload_type, &payload_base64, &listed) != bytes {
        return Err(EnvelopeError::EnvelopeNotCanonical);
    }

    let verifying = VerifyingKey::from_bytes(trusted)
        .map_err(|_| EnvelopeError::BadTrustedKey("not an Ed25519 curve point".to_string()))?;
    let keyid = key_id(trusted);
    let message = pae(&payload_type, &payload);
    let mut selected = 0usize;
    let mut verified = false;
    for (entry, signature) in listed.iter().zip(&decoded) {
        if entry.keyid == keyid {
            selected += 1;
            if verifying.verify_strict(&message, signature).is_ok() {
                verified = true;
                break;
            }
        }
    }
    if selected == 0 {
        return Err(EnvelopeError::NoSignatureForKey { keyid });
    }
    if !verified {
        return Err(EnvelopeError::BadSignature { keyid });
    }

    let value: Value = serde_json::from_slice(&payload)
        .map_err(|e| EnvelopeError::PayloadNotJson(e.to_string()))?;
    let canonical = canonical_json(&value).map_err(EnvelopeError::PayloadCanon)?;
    if canonical != payload {
        return Err(EnvelopeError::PayloadNotCanonical);
    }
    Ok(value)
}

fn field_error(name: &str, why: &str) -> EnvelopeError {
    EnvelopeError::Field {
        name: name.to_string(),
        why: why.to_string(),
    }
}

fn wrong_type(name: &str, expected: &str, found: &Json) -> EnvelopeError {
    field_error(name, &format!("must be {expected}, found {}", found.kind()))
}

fn string_field(v: Json, name: &str) -> Result<String, EnvelopeError> {
    match v {
        Json::String(s) => Ok(s),
        other => Err(wrong_type(name, "a string", &other)),
    }
}

fn decode_base64(s: &str, field: &str) -> Result<Vec<u8>, EnvelopeError> {
    // The STANDARD engine requires canonical padding and rejects non-zero trailing bits, so
    // each byte string has exactly one accepted encoding.
    BASE64.decode(s).map_err(|_| EnvelopeError::Base64 {
        field: field.to_string(),
    })
}

/// Splits a JSON object into exactly the fields `names` (in that order), refusing a value
/// that is not an object and unknown, duplicate or missing fields.
fn object_fields<const N: usize>(
    v: Json,
    at: &str,
    names: &[&str; N],
) -> Result<[Json; N], EnvelopeError> {
    let path = |name: &str| {
        if at.is_empty() {
            name.to_string()
        } else {
            format!("{at}.{name}")
        }
    };
    let Json::Object(entries) = v else {
        let whole = if at.is_empty() { "(envelope)" } else { at };
        return Err(wrong_type(whole, "an object", &v));
    };
    let mut slots: [Option<Json>; N] = std::array::from_fn(|_| None);
    for (key, value) in entries {
        let Some(i) = names.iter().position(|n| *n == key) else {
            return Err(field_error(&path(&key), "unknown field"));
        };
        if slots[i].is_some() {
            return Err(field_error(&path(&key), "duplicate field"));
        }
        slots[i] = Some(value);
    }
    let mut out: [Json; N] = std::array::from_fn(|_| Json::Null);
    for (i, slot) in slots.into_iter().enumerate() {
        out[i] = slot.ok_or_else(|| field_error(&path(names[i]), "missing"))?;
    }
    Ok(out)
}

/// A JSON tree that keeps object members in order, duplicates included (serde_json's `Value`
/// silently keeps the last of duplicate keys). Numbers are not kept: the envelope has none,
/// and an integer only needs to be reported as the wrong type. A float is not even accepted
/// here (no `visit_f64`: no float touches this crate's code), so it is reported by serde_json
/// as an invalid type, i.e. [`EnvelopeError::NotJson`].
///
/// The tree is parsed before any signature is checked, so it is kept small whatever the input:
/// containers are stored only down to the depth the envelope has (object → array → object →
/// string), arrays keep at most [`MAX_SIGNATURES`] items (more is an error wherever the array
/// is) and objects at most [`KEPT_OBJECT_ENTRIES`] members. The latter loses no error: an
/// envelope object has at most 3 known fields, so among any 4 members there is an unknown or
/// duplicate one, and [`object_fields`] reports the first.
enum Json {
    Null,
    Bool,
    Number,
    String(String),
    /// `len` counts all items; `items` holds the first ones (none below the kept depth).
    Array {
        items: Vec<Json>,
        len: usize,
    },
    /// The first members (none below the kept depth).
    Object(Vec<(String, Json)>),
}

/// Containers nested deeper than this (the top-level object is at depth 0) are not stored.
const KEPT_DEPTH: usize = 2;

/// Members of an object stored in a [`Json`] tree.
const KEPT_OBJECT_ENTRIES: usize = 8;

impl Json {
    fn kind(&self) -> &'static str {
        match self {
            Json::Null => "null",
            Json::Bool => "a boolean",
            Json::Number => "a number",
            Json::String(_) => "a string",
            Json::Array { .. } => "an array",
            Json::Object(_) => "an object",
        }
    }
}

impl<'de> Deserialize<'de> for Json {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Json, D::Error> {
        JsonAt { depth: 0 }.deserialize(deserializer)
    }
}

/// Deserialises a [`Json`] node found at `depth`.
#[derive(Clone, Copy)]
struct JsonAt {
    depth: usize,
}

impl<'de> DeserializeSeed<'de> for JsonAt {
    type Value = Json;

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Json, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for JsonAt {
    type Value = Json;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_unit<E: de::Error>(self) -> Result<Json, E> {
        Ok(Json::Null)
    }
    fn visit_none<E: de::Error>(self) -> Result<Json, E> {
        Ok(Json::Null)
    }
    fn visit_bool<E: de::Error>(self, _: bool) -> Result<Json, E> {
        Ok(Json::Bool)
    }
    fn visit_i64<E: de::Error>(self, _: i64) -> Result<Json, E> {
        Ok(Json::Number)
    }
    fn visit_u64<E: de::Error>(self, _: u64) -> Result<Json, E> {
        Ok(Json::Number)
    }
    fn visit_str<E: de::Error>(self, s: &str) -> Result<Json, E> {
        Ok(Json::String(s.to_string()))
    }
    fn visit_string<E: de::Error>(self, s: String) -> Result<Json, E> {
        Ok(Json::String(s))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Json, A::Error> {
        let child = JsonAt {
            depth: self.depth + 1,
        };
        let keep = if self.depth <= KEPT_DEPTH {
            MAX_SIGNATURES
        } else {
            0
        };
        let mut items = Vec::new();
        let mut len = 0usize;
        loop {
            let more = if items.len() < keep {
                seq.next_element_seed(child)?.map(|item| items.push(item))
            } else {
                seq.next_element::<IgnoredAny>()?.map(|_| ())
            };
            if more.is_none() {
                break;
            }
            len += 1;
        }
        Ok(Json::Array { items, len })
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Json, A::Error> {
        let child = JsonAt {
            depth: self.depth + 1,
        };
        let keep = if self.depth <= KEPT_DEPTH {
            KEPT_OBJECT_ENTRIES
        } else {
            0
        };
        let mut entries = Vec::new();
        while entries.len() < keep {
            let Some(key) = map.next_key::<String>()? else {
                return Ok(Json::Object(entries));
            };
            let value = map.next_value_seed(child)?;
            entries.push((key, value));
        }
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(Json::Object(entries))
    }
}
