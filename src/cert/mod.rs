//! The certificate file: the signed envelope around the certificate body.

pub mod body;
pub mod envelope;
