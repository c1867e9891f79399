//! The certificate body: every exact claim as JSON with no floats (rationals as `"p/q"`
//! strings in lowest terms), in the schema the kernel reads (`safeswitch_kernel::body`), plus
//! informational `model`, `settings` and `evidence` sections.

use crate::certify::Certified;
use crate::library::{Kappa, Library};
use num_rational::BigRational;
use safeswitch_kernel::{Gram, PairBound, Poly};
use serde_json::{Value, json};

fn q(x: &BigRational) -> Value {
    Value::String(x.to_string())
}

fn qs(v: &[BigRational]) -> Value {
    Value::Array(v.iter().map(q).collect())
}

fn matrix(m: &[Vec<BigRational>]) -> Value {
    Value::Array(m.iter().map(|r| qs(r)).collect())
}

fn poly(p: &Poly) -> Value {
    Value::Array(
        p.terms()
            .map(|(e, c)| json!({"e": e, "c": c.to_string()}))
            .collect(),
    )
}

fn gram(g: &Gram) -> Value {
    json!({"basis": g.basis, "gram": matrix(&g.matrix)})
}

fn pairs(ps: &[PairBound]) -> Value {
    Value::Array(
        ps.iter()
            .map(|b| json!({"p": b.p, "q": b.q, "t": q(&b.t), "tau": q(&b.tau)}))
            .collect(),
    )
}

/// Builds the body for a certified library. Deterministic: no clock, no randomness.
pub fn body(lib: &Library, c: &Certified) -> Value {
    let cert = &c.certificate;
    let primitives: Vec<Value> = cert
        .names
        .iter()
        .zip(&cert.primitives)
        .map(|(name, b)| {
            json!({
                "name": name,
                "fixed_point": qs(&b.fixed_point),
                "map": Value::Array(b.map.iter().map(poly).collect()),
                "lyapunov": matrix(&b.lyapunov),
                "decay": q(&b.decay),
                "level": q(&b.level),
                "multiplier": gram(&b.multiplier),
                "remainder": gram(&b.remainder),
            })
        })
        .collect();
    let kappa_setting = match &lib.settings.kappa {
        Kappa::Auto => "auto".to_string(),
        Kappa::Value(k) => k.to_string(),
    };
    json!({
        "schema": safeswitch_kernel::body::SCHEMA,
        "tool": format!("safeswitch {}", env!("CARGO_PKG_VERSION")),
        "model": {"name": lib.name, "sha256": lib.sha256, "kind": "polynomial primitive library (TOML)"},
        "settings": {
            "kappa": kappa_setting,
            "epsilon": lib.settings.epsilon.as_ref().map(|e| e.to_string()).unwrap_or_else(|| "default".into()),
            "decay": lib.settings.decay.as_ref().map(|e| e.to_string()).unwrap_or_else(|| "default".into()),
            "rel_tol_ppm": ((lib.settings.rel_tol * 1e6).round() as i64).to_string(),
            "na_denominator": lib.settings.na_denominator,
        },
        "state_dimension": cert.primitives[0].fixed_point.len(),
        "primitives": primitives,
        "decay": q(&cert.decay),
        "kappa": q(&cert.kappa),
        "omega": {"value": q(&cert.omega), "pairs": pairs(&cert.omega_pairs)},
        "mu": q(&cert.mu),
        "nesting": {"r_star": q(&cert.r_star), "pairs": pairs(&cert.nesting_pairs)},
        "n0": cert.n0,
        "epsilon": q(&cert.epsilon),
        "na": {"num": cert.na_num, "den": cert.na_den},
        "disturbance": {
            "delta": q(&cert.disturbance.delta),
            "lambda_max": qs(&cert.disturbance.lambda_max),
            "sqrt_bound": qs(&cert.disturbance.sqrt_bound),
        },
        "evidence": {
            "note": "Empirical or floating-point information; the kernel does not check it.",
            "polynomial_maps": "the maps are given exactly by the library file; no fit residual applies",
        },
    })
}
