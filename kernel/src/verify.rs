//! The whole check: envelope bytes + trusted public key → verified claims, or the failed
//! obligation.

use crate::body::{BodyError, BodyInfo, read_body};
use crate::envelope::{EnvelopeError, open_envelope};
use crate::limits::Limits;
use crate::sos::KernelError;
use crate::switching::{SwitchingCertificate, VerifiedClaims, check_switching};
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum VerifyError {
    /// The envelope or its signature.
    Envelope(EnvelopeError),
    /// The body is malformed.
    Body(BodyError),
    /// A claim is false (or unproven by its hints).
    Obligation(KernelError),
}

impl fmt::Display for VerifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VerifyError::Envelope(e) => write!(f, "envelope rejected: {e}"),
            VerifyError::Body(e) => write!(f, "body rejected: {e}"),
            VerifyError::Obligation(e) => write!(f, "obligation failed: {e}"),
        }
    }
}

impl std::error::Error for VerifyError {}

/// A verified certificate: the claims (all checked exactly) and the informational parts.
#[derive(Clone, Debug, PartialEq)]
pub struct Verified {
    pub claims: VerifiedClaims,
    /// The checked certificate itself (maps, Lyapunov functions, levels), e.g. for simulation.
    pub certificate: SwitchingCertificate,
    pub info: BodyInfo,
}

/// Opens the envelope with the trusted key, reads the body, checks every obligation.
pub fn verify_envelope(
    bytes: &[u8],
    trusted_key: &[u8; 32],
    limits: &Limits,
) -> Result<Verified, VerifyError> {
    let body = open_envelope(bytes, trusted_key).map_err(VerifyError::Envelope)?;
    let (cert, info) = read_body(&body, limits).map_err(VerifyError::Body)?;
    let claims = check_switching(&cert, limits).map_err(VerifyError::Obligation)?;
    Ok(Verified {
        claims,
        certificate: cert,
        info,
    })
}

impl VerifiedClaims {
    /// The verified claim in words.
    pub fn statement(&self) -> String {
        self.statement_with(false, false)
    }

    /// The verified claim in words; `validated`: the certificate has a `validated` section,
    /// whose (unchecked) claim is that e bounds the true maps' residual rigorously;
    /// `validated_force`: the section also encloses the maps under every force history, so
    /// that e + β(F̄) is a validated bound too (not a measured gain).
    pub fn statement_with(&self, validated: bool, validated_force: bool) -> String {
        let names = self.names.join(", ");
        let class = if self.na_num <= self.na_den {
            // N(i, k) ≤ k − i always (one switch per stride at most), so N̄a ≤ 1 admits all.
            format!(
                "every switching signal — a switch at every stride included (ADT(N̄0, N̄a) with N̄0 = {}, N̄a = {}/{} ≤ 1 admits them all) —",
                self.n0, self.na_num, self.na_den
            )
        } else {
            format!(
                "every switching signal with chatter bound N0 ≤ {} and average dwell time Na ≥ {}/{} strides,",
                self.n0, self.na_num, self.na_den
            )
        };
        let mut s = format!(
            "For the primitives {names} — the model maps ρ_p in the certificate — with V_p(z) = (z − z*_p)ᵀP_p(z − z*_p)\n\
             and basins B_p = {{V_p ≤ c_p}}:\n\
             {class}\n\
             started anywhere in ∩_p {{V_p ≤ ω}} with ω = {}, keeps the state inside ∩_p int B_p forever",
            self.omega
        );
        if self.delta > num_rational::BigRational::from_integer(0.into()) {
            s.push_str(&format!(
                ",\neven under disturbances z⁺ = ρ_σ(z) + d with Euclidean norm |d| ≤ δ = {}",
                self.delta
            ));
        }
        if let Some(f) = &self.force {
            s.push_str(&format!(
                ";\nwith the stated fit residual e = {}, fixed-point shift h = {} and force gain\n\
                 β(F̄) = {}·F̄ + {}·F̄² ({}), that covers the true\n\
                 maps under every horizontal pelvis force with |F(t)| ≤ F̄ = {} N ≈ {} N at every\n\
                 instant (e + h + β(F̄) ≤ δ, checked exactly)",
                f.residual,
                f.shift,
                f.gain,
                f.gain2,
                if validated && validated_force {
                    "e and e + β(F̄) from validated numerics — every force history at once, \
                     see `validated`; not checked by the kernel"
                } else if validated {
                    "e from validated numerics, see `validated`; the gains measured, see \
                     `evidence`; neither checked by the kernel"
                } else {
                    "measured, not checked: see `evidence`"
                },
                f.bound,
                {
                    let x = ratio_f64(&f.bound);
                    if x >= 0.01 {
                        format!("{x:.3}")
                    } else {
                        format!("{x:.3e}")
                    }
                }
            ));
        }
        s.push_str(&format!(
            ".\n(λ = {}, κ = {}, μ = {}, r* = {}, ε = {}; c_p = {})",
            self.decay,
            self.kappa,
            self.mu,
            self.r_star,
            self.epsilon,
            self.levels
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ));
        s
    }
}

/// A display approximation of a rational (never used in a decision).
fn ratio_f64(q: &num_rational::BigRational) -> f64 {
    use num_traits::ToPrimitive;
    q.to_f64().unwrap_or(f64::NAN)
}
