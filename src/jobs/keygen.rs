//! `safeswitch keygen`: an Ed25519 signing key pair for `certify --key`.

use super::Report;
use crate::io::shown_path;
use serde::Serialize;
use std::fmt;
use std::path::PathBuf;

/// Options of `keygen`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct KeygenOptions {
    /// Path of the secret key (written with mode 0600); the public key goes to PATH.pub.
    #[arg(long)]
    pub out: PathBuf,
}

/// What `keygen` wrote.
#[derive(Clone, Debug, Serialize)]
pub struct KeygenReport {
    /// The secret key's path (mode 0600).
    pub secret_key: PathBuf,
    /// The public key's path.
    pub public_key: PathBuf,
    /// Hex SHA-256 of the public key.
    pub key_id: String,
}

/// Makes a key pair and writes it (each file atomically).
pub fn keygen(options: &KeygenOptions) -> anyhow::Result<KeygenReport> {
    use crate::cert::envelope::{generate_key, write_key_pair};
    super::check_outputs([options.out.as_path()])?;
    let key = generate_key();
    let public_key = write_key_pair(&options.out, &key)?;
    let key_id = safeswitch_kernel::envelope::key_id(&key.verifying_key().to_bytes());
    Ok(KeygenReport {
        secret_key: options.out.clone(),
        public_key,
        key_id,
    })
}

impl fmt::Display for KeygenReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "wrote secret key {} (mode 0600) and public key {}",
            shown_path(&self.secret_key),
            shown_path(&self.public_key)
        )?;
        writeln!(f, "key id {}", self.key_id)
    }
}

impl Report for KeygenReport {}
