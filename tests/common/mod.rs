//! Shared by the reference-certificate tests: byte identity where the producer's numerics take
//! the same path as where the references were made, claim equality within a tolerance elsewhere.

use safeswitch::rational::to_f64;
use safeswitch_kernel::VerifiedClaims;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Whether this machine runs the producer's floating point as the reference machine did: faer
/// and clarabel dispatch their SIMD kernels at run time (pulp), and the highest path compiled in
/// is x86-64 with AVX2 and FMA (`x86-v3`; `x86-v4` is not enabled). Every x86-64 CPU with those
/// takes that path; other CPUs (no AVX2/FMA, or not x86-64) take another, whose rounding can
/// differ in the last bits.
pub fn same_simd_path() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The reference payload must be reproduced byte for byte on the reference SIMD path; on any
/// other path the claims must agree: names, N̄0 and N̄a exactly, every rational claim within a
/// relative 1e-6.
pub fn assert_reproduced(
    what: &str,
    reference_payload: &[u8],
    fresh_payload: &[u8],
    reference: &VerifiedClaims,
    fresh: &VerifiedClaims,
) {
    if reference_payload == fresh_payload {
        return;
    }
    assert!(
        !same_simd_path(),
        "re-certifying {what} changed the certificate body (regenerate it with `certify` if the \
         model, gaits or producer changed)"
    );
    eprintln!(
        "note: {what}: not byte-identical on this CPU (another SIMD path than the reference \
         machine's); comparing the claims within 1e-6"
    );
    if let Err(e) = claims_agree(reference, fresh) {
        panic!("{what}: {e}");
    }
}

/// Names, N̄0 and N̄a exactly, every rational claim within a relative 1e-6.
pub fn claims_agree(reference: &VerifiedClaims, fresh: &VerifiedClaims) -> Result<(), String> {
    if reference.names != fresh.names {
        return Err(format!("names {:?} vs {:?}", reference.names, fresh.names));
    }
    if reference.n0 != fresh.n0
        || (reference.na_num, reference.na_den) != (fresh.na_num, fresh.na_den)
    {
        return Err("N̄0 or N̄a differ".into());
    }
    let close = |label: &str, a: &num_rational::BigRational, b: &num_rational::BigRational| {
        let (a, b) = (to_f64(a), to_f64(b));
        if (a - b).abs() <= 1e-6 * a.abs().max(b.abs()) {
            Ok(())
        } else {
            Err(format!("{label} {a} vs {b}"))
        }
    };
    close("λ", &reference.decay, &fresh.decay)?;
    close("κ", &reference.kappa, &fresh.kappa)?;
    close("ω", &reference.omega, &fresh.omega)?;
    close("μ", &reference.mu, &fresh.mu)?;
    close("r*", &reference.r_star, &fresh.r_star)?;
    close("ε", &reference.epsilon, &fresh.epsilon)?;
    close("δ", &reference.delta, &fresh.delta)?;
    if reference.levels.len() != fresh.levels.len() {
        return Err("a different number of levels".into());
    }
    for (a, b) in reference.levels.iter().zip(&fresh.levels) {
        close("a level", a, b)?;
    }
    Ok(())
}

/// `target/<profile>/examples/biped_sampler`, built with cargo when this test target was built
/// alone (`cargo test --test sampler` does not build the examples).
pub fn biped_sampler_example() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap();
    let path = profile_dir
        .join("examples")
        .join(format!("biped_sampler{}", std::env::consts::EXE_SUFFIX));
    if !path.exists() {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let mut cmd = Command::new(cargo);
        cmd.args(["build", "--example", "biped_sampler"]);
        if release {
            cmd.arg("--release");
        }
        if let Some(target) = profile_dir.parent() {
            cmd.env("CARGO_TARGET_DIR", target);
        }
        let status = cmd.status().expect("cargo runs");
        assert!(status.success(), "building examples/biped_sampler failed");
    }
    path
}

/// The verified claims of a certificate with its `.pub` beside it.
pub fn verify_out(out: &Path) -> safeswitch_kernel::VerifiedClaims {
    let env = std::fs::read(out).unwrap();
    let key = safeswitch_kernel::envelope::parse_public_key(
        &std::fs::read_to_string(out.with_extension("pub")).unwrap(),
    )
    .unwrap();
    safeswitch_kernel::verify::verify_envelope(&env, &key, &safeswitch_kernel::Limits::default())
        .unwrap()
        .claims
}

/// The certificate body of a signed envelope.
pub fn payload(path: &Path) -> serde_json::Value {
    use base64::Engine;
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    serde_json::from_slice(
        &base64::engine::general_purpose::STANDARD
            .decode(doc["payload"].as_str().unwrap())
            .unwrap(),
    )
    .unwrap()
}

/// A contracting quadratic map about `c` (exact in the protocol's floats).
pub fn toy_map(c: [f64; 2], z: [f64; 2]) -> [f64; 2] {
    let x = [z[0] - c[0], z[1] - c[1]];
    [
        c[0] + 0.3 * x[0] + 0.1 * x[1] + 0.2 * x[0] * x[0],
        c[1] - 0.05 * x[0] + 0.25 * x[1] - 0.1 * x[0] * x[1],
    ]
}

pub const ROWS_LIBRARY: &str = r#"
name = "toy maps from rows"
model_version = "toy 1"
state_dim = 2
input_dim = 0

[settings]
decay = "1/2"

[sampling]
max_degree = 3

[[primitive]]
name = "P"
fixed_point = [0.0, 1.0]

[[primitive]]
name = "Q"
fixed_point = [0.01, 1.0]
"#;

/// The rows of `ROWS_LIBRARY`'s two toy maps on a 9×9 grid each (row `fell_at` a fall).
pub fn rows_file(fell_at: Option<usize>) -> String {
    let mut rows = String::new();
    let mut k = 0;
    for (name, c) in [("P", [0.0, 1.0]), ("Q", [0.01, 1.0])] {
        for i in 0..9 {
            for j in 0..9 {
                let z = [c[0] - 0.3 + 0.075 * i as f64, c[1] - 0.3 + 0.075 * j as f64];
                let line = if fell_at == Some(k) {
                    serde_json::json!({"primitive": name, "z": z, "w": [], "fell": "slipped"})
                } else {
                    serde_json::json!({"primitive": name, "z": z, "w": [], "z_next": toy_map(c, z)})
                };
                rows.push_str(&line.to_string());
                rows.push('\n');
                k += 1;
            }
        }
    }
    rows
}
