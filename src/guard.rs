//! The run-time guard built from a verified certificate: the std side of the `no_std` crate
//! `safeswitch-guard`, which holds the decision (the ADT token bucket, shared with
//! [`crate::sim::adt`]). Here the certificate is verified and the primitives' names are mapped to
//! the guard's indices.

use safeswitch_kernel::Limits;
use safeswitch_kernel::verify::{Verified, VerifyError, verify_envelope};

pub use safeswitch_guard::{Guard, GuardError, MAX_PRIMITIVES, TokenBucket};

/// Why no guard was built, or a name was not understood.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CertifiedGuardError {
    /// The certificate did not verify: no guard is built from it.
    #[error("the certificate did not verify, so no guard is built: {0}")]
    NotVerified(#[from] VerifyError),
    /// A primitive name the certificate does not have.
    #[error("no primitive named {name:?} in the certificate (it has: {known})")]
    UnknownPrimitive { name: String, known: String },
    /// The certified numbers do not make a guard (cannot happen for a verified certificate).
    #[error("cannot build the guard: {0}")]
    Guard(#[from] GuardError),
}

/// A [`Guard`] with the certificate's primitive names (index `i` is `names()[i]`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CertifiedGuard {
    guard: Guard,
    names: Vec<String>,
}

/// Verifies `envelope` with `trusted_key` (and the kernel's default limits) and builds the guard
/// of its ADT(N̄0, N̄a), running the primitive named `initial`. Errors unless the certificate
/// verified.
pub fn from_certificate(
    envelope: &[u8],
    trusted_key: &[u8; 32],
    initial: &str,
) -> Result<CertifiedGuard, CertifiedGuardError> {
    let verified = verify_envelope(envelope, trusted_key, &Limits::default())?;
    from_verified(&verified, initial)
}

/// The guard of a certificate already verified by
/// [`verify_envelope`](safeswitch_kernel::verify::verify_envelope), running `initial`.
pub fn from_verified(
    verified: &Verified,
    initial: &str,
) -> Result<CertifiedGuard, CertifiedGuardError> {
    let c = &verified.claims;
    let names = c.names.clone();
    let primitives = u32::try_from(names.len()).unwrap_or(u32::MAX);
    let initial = index_of(&names, initial)?;
    let guard = Guard::new(
        c.n0.into(),
        c.na_num.into(),
        c.na_den.into(),
        primitives,
        initial,
    )?;
    Ok(CertifiedGuard { guard, names })
}

fn index_of(names: &[String], name: &str) -> Result<u32, CertifiedGuardError> {
    names
        .iter()
        .position(|n| n == name)
        .and_then(|i| u32::try_from(i).ok())
        .ok_or_else(|| CertifiedGuardError::UnknownPrimitive {
            name: name.to_string(),
            known: names.join(", "),
        })
}

impl CertifiedGuard {
    /// The index guard.
    pub fn guard(&self) -> &Guard {
        &self.guard
    }

    /// The primitives' names, by index.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The index of the primitive `name`.
    pub fn index(&self, name: &str) -> Result<u32, CertifiedGuardError> {
        index_of(&self.names, name)
    }

    /// The name of the primitive running now.
    pub fn current_name(&self) -> &str {
        &self.names[self.guard.current() as usize]
    }

    /// [`Guard::request`] by name: `Ok(true)` granted (one stride, now running `name`),
    /// `Ok(false)` refused (nothing changed).
    pub fn request(&mut self, name: &str) -> Result<bool, CertifiedGuardError> {
        let p = self.index(name)?;
        Ok(self.guard.request(p)?)
    }

    /// [`Guard::stride`] by name: one stride, on `name` if ADT allows it, else on the current
    /// primitive; returns the name of the primitive to run.
    pub fn stride(&mut self, name: &str) -> Result<&str, CertifiedGuardError> {
        let p = self.index(name)?;
        self.guard.stride(p)?;
        Ok(self.current_name())
    }

    /// The index guard, e.g. to copy its integers into C storage.
    pub fn into_guard(self) -> Guard {
        self.guard
    }
}
