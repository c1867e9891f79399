//! Signing certificates (producer side): Ed25519 key files and the DSSE envelope.
//!
//! The envelope format, canonical JSON and the checks are defined once, in the trusted kernel
//! (`safeswitch_kernel::envelope`); this module only holds the secret key and signs. [`seal`]
//! writes exactly the bytes `safeswitch_kernel::envelope::open_envelope` accepts, so a sealed
//! certificate is byte-identical for the same body and key (Ed25519 signing is
//! deterministic).
//!
//! File formats (one line each, a trailing newline, nothing else):
//!
//! * secret key `KEY`: `ed25519-secret:<64 lowercase hex digits of the 32-byte seed>`,
//!   created with mode 0600;
//! * public key `KEY.pub`: `ed25519-pub:<64 lowercase hex digits>` (what `verify --pubkey`
//!   reads; see `safeswitch_kernel::envelope::parse_public_key`).

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use ed25519_dalek::{Signer, SigningKey};
use safeswitch_kernel::envelope::{
    self as kernel_envelope, CanonError, EnvelopeError, EnvelopeSignature, PAYLOAD_TYPE,
};
use std::ffi::OsString;
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Everything that can go wrong with key files.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    #[error("refusing to overwrite the existing secret key file {}", path.display())]
    Exists { path: PathBuf },
    #[error("key file {} does not exist", path.display())]
    NotFound { path: PathBuf },
    #[error("key file {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("key file {} is malformed: {why}", path.display())]
    Malformed { path: PathBuf, why: String },
    #[error("the operating system's random number generator failed: {0}")]
    Randomness(String),
}

/// An Ed25519 signing key together with its file format:
/// `ed25519-secret:<64 lowercase hex digits of the 32-byte seed>\n`.
///
/// `Debug` shows the key id only, never the secret.
pub struct SigningKeyFile {
    key: SigningKey,
}

impl SigningKeyFile {
    /// The first characters of every secret key file.
    pub const PREFIX: &'static str = "ed25519-secret:";

    pub fn new(key: SigningKey) -> SigningKeyFile {
        SigningKeyFile { key }
    }

    pub fn key(&self) -> &SigningKey {
        &self.key
    }

    pub fn into_key(self) -> SigningKey {
        self.key
    }

    /// The 32 raw public-key bytes.
    pub fn public_key(&self) -> [u8; 32] {
        self.key.verifying_key().to_bytes()
    }

    /// The file's contents (the secret, in hex).
    pub fn to_text(&self) -> String {
        format!(
            "{}{}\n",
            Self::PREFIX,
            kernel_envelope::hex_lower(self.key.as_bytes())
        )
    }

    /// Reads the file's contents; `Err` says what is wrong (never echoing the secret).
    pub fn parse(text: &str) -> Result<SigningKeyFile, String> {
        let rest = text.strip_prefix(Self::PREFIX).ok_or_else(|| {
            format!(
                "must be one line \"{}<64 lowercase hex digits>\" (wrong prefix)",
                Self::PREFIX
            )
        })?;
        let hex = rest.strip_suffix('\n').unwrap_or(rest);
        let seed = kernel_envelope::decode_hex32(hex).ok_or_else(|| {
            format!(
                "must be one line \"{}<64 lowercase hex digits>\" (the seed is not 64 lowercase hex digits, or there is more in the file)",
                Self::PREFIX
            )
        })?;
        Ok(SigningKeyFile::new(SigningKey::from_bytes(&seed)))
    }
}

impl fmt::Debug for SigningKeyFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SigningKeyFile")
            .field("keyid", &kernel_envelope::key_id(&self.public_key()))
            .finish_non_exhaustive()
    }
}

/// A new signing key from the operating system's randomness.
///
/// # Panics
/// If the OS random number generator fails (it does not on any supported system); use
/// [`try_generate_key`] to get an error instead.
pub fn generate_key() -> SigningKey {
    match try_generate_key() {
        Ok(key) => key,
        Err(e) => panic!("{e}"),
    }
}

/// A new signing key from the operating system's randomness (`getrandom`).
pub fn try_generate_key() -> Result<SigningKey, KeyError> {
    let mut seed = [0u8; 32];
    getrandom::fill(&mut seed).map_err(|e| KeyError::Randomness(e.to_string()))?;
    let key = SigningKey::from_bytes(&seed);
    seed.fill(0);
    Ok(key)
}

/// `path` with `.pub` appended (`KEY` → `KEY.pub`, `k.secret` → `k.secret.pub`).
pub fn public_key_path(path: &Path) -> PathBuf {
    let mut name = OsString::from(path.as_os_str());
    name.push(".pub");
    PathBuf::from(name)
}

/// Writes the secret key to `path` (mode 0600 from creation on, never partially written,
/// never over an existing file) and the public key to `path.pub` (replacing any old one).
/// Returns the public key's path.
pub fn write_key_pair(path: &Path, key: &SigningKey) -> Result<PathBuf, KeyError> {
    let file = SigningKeyFile::new(key.clone());
    write_secret_new(path, file.to_text().as_bytes())?;
    let pub_path = public_key_path(path);
    let text = kernel_envelope::format_public_key(&file.public_key());
    crate::io::write_atomic(&pub_path, text.as_bytes()).map_err(|source| KeyError::Io {
        path: pub_path.clone(),
        source,
    })?;
    Ok(pub_path)
}

/// Creates `path` with `bytes`, readable and writable by the owner only, refusing to replace
/// an existing file. The bytes go to a temporary file in the same directory that is created
/// with mode 0600 (so the secret is never readable by others, not even for an instant),
/// flushed, then hard-linked to `path` — a link, unlike a rename, fails if `path` exists, so
/// a file that appeared meanwhile is not clobbered either. Where the file system has no hard
/// links it falls back to a rename after checking again that `path` is absent.
pub fn write_secret_new(path: &Path, bytes: &[u8]) -> Result<(), KeyError> {
    use std::os::unix::fs::OpenOptionsExt;

    let io_error = |source| KeyError::Io {
        path: path.to_path_buf(),
        source,
    };
    if path.symlink_metadata().is_ok() {
        return Err(KeyError::Exists {
            path: path.to_path_buf(),
        });
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path.file_name().ok_or_else(|| {
        io_error(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "no file name",
        ))
    })?;
    let (tmp, mut f) = (0..100)
        .find_map(|attempt| {
            let tmp = dir.join(format!(
                ".{}.tmp-{}-{attempt}",
                name.to_string_lossy(),
                std::process::id()
            ));
            let opened = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .mode(0o600)
                .open(&tmp);
            match opened {
                Ok(f) => Some(Ok((tmp, f))),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => None,
                Err(e) => Some(Err(e)),
            }
        })
        .unwrap_or_else(|| {
            Err(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "could not create a temporary file beside it",
            ))
        })
        .map_err(io_error)?;
    let result = (|| {
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        match std::fs::hard_link(&tmp, path) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
            Err(_) if path.symlink_metadata().is_err() => {
                std::fs::rename(&tmp, path).map(|()| true)
            }
            Err(_) => Ok(false),
        }
    })();
    let _ = std::fs::remove_file(&tmp);
    match result {
        Ok(true) => Ok(()),
        Ok(false) => Err(KeyError::Exists {
            path: path.to_path_buf(),
        }),
        Err(e) => Err(io_error(e)),
    }
}

fn read_key_text(path: &Path) -> Result<String, KeyError> {
    crate::io::read_bounded_text(path, crate::io::MAX_KEY_BYTES).map_err(|source| {
        match source.kind() {
            std::io::ErrorKind::NotFound => KeyError::NotFound {
                path: path.to_path_buf(),
            },
            std::io::ErrorKind::InvalidData => KeyError::Malformed {
                path: path.to_path_buf(),
                why: "not UTF-8 text".to_string(),
            },
            _ => KeyError::Io {
                path: path.to_path_buf(),
                source,
            },
        }
    })
}

/// Reads a secret key file written by [`write_key_pair`].
pub fn read_signing_key(path: &Path) -> Result<SigningKey, KeyError> {
    let text = read_key_text(path)?;
    SigningKeyFile::parse(&text)
        .map(SigningKeyFile::into_key)
        .map_err(|why| KeyError::Malformed {
            path: path.to_path_buf(),
            why,
        })
}

/// Reads a public key file (`ed25519-pub:<hex>`), checking that it is a usable key.
pub fn read_public_key(path: &Path) -> Result<[u8; 32], KeyError> {
    let text = read_key_text(path)?;
    kernel_envelope::parse_public_key(&text).map_err(|e| KeyError::Malformed {
        path: path.to_path_buf(),
        why: match e {
            EnvelopeError::BadKeyFile(why) => why,
            other => other.to_string(),
        },
    })
}

/// Seals a certificate body: canonicalises `body` (RFC 8785, refusing floats), base64-encodes
/// it, signs the DSSE `PAE(PAYLOAD_TYPE, payload)` with `key` and returns the envelope
/// `{"payloadType":…,"payload":…,"signatures":[{"keyid":…,"sig":…}]}` + newline, compact and
/// deterministic: the same body and key give the same bytes.
pub fn seal(body: &serde_json::Value, key: &SigningKey) -> Result<Vec<u8>, CanonError> {
    let payload = kernel_envelope::canonical_json(body)?;
    let signature = key.sign(&kernel_envelope::pae(PAYLOAD_TYPE, &payload));
    let entry = EnvelopeSignature {
        keyid: kernel_envelope::key_id(&key.verifying_key().to_bytes()),
        sig: BASE64.encode(signature.to_bytes()),
    };
    Ok(kernel_envelope::encode_envelope(
        PAYLOAD_TYPE,
        &BASE64.encode(&payload),
        &[entry],
    ))
}
