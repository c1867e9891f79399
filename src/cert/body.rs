//! The certificate body: every exact claim as JSON with no floats (rationals as `"p/q"`
//! strings in lowest terms), in the schema the kernel reads (`safeswitch_kernel::body`), plus
//! informational `model`, `settings` and `evidence` sections.

use crate::certify::Certified;
use crate::library::{Kappa, Library};
use num_rational::BigRational;
use safeswitch_kernel::{Gram, PairBound, Poly};
use serde_json::{Value, json};

pub(crate) fn q(x: &BigRational) -> Value {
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

/// Builds the body for a certified library given exactly (TOML). Deterministic: no clock, no
/// randomness.
pub fn body(lib: &Library, c: &Certified) -> Value {
    body_with(
        lib,
        c,
        "polynomial primitive library (TOML)",
        json!({
            "note": "Empirical or floating-point information; the kernel does not check it.",
            "polynomial_maps": "the maps are given exactly by the library file; no fit residual applies",
        }),
    )
}

/// Floating-point numbers of informational sections as decimal strings (the canonical
/// envelope admits integers only: every number a verifier reads must be exact, so a float is
/// shown for what it is, a rounded decimal).
pub fn stringify_floats(v: Value) -> Value {
    match v {
        Value::Number(n) if n.is_f64() => {
            Value::String(format!("{}", n.as_f64().unwrap_or(f64::NAN)))
        }
        Value::Array(a) => Value::Array(a.into_iter().map(stringify_floats).collect()),
        Value::Object(o) => Value::Object(
            o.into_iter()
                .map(|(k, x)| (k, stringify_floats(x)))
                .collect(),
        ),
        other => other,
    }
}

/// The body with a model kind and an `evidence` section of the caller's (for fitted maps:
/// the empirical fit residuals and force sensitivities, which the kernel does not check).
pub fn body_with(lib: &Library, c: &Certified, kind: &str, evidence: Value) -> Value {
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
        Kappa::MaxMargin => "max-margin".to_string(),
        Kappa::Value(k) => k.to_string(),
    };
    json!({
        "schema": safeswitch_kernel::body::SCHEMA,
        "tool": format!("safeswitch {}", env!("CARGO_PKG_VERSION")),
        "model": {"name": lib.name, "sha256": lib.sha256, "kind": kind},
        "settings": {
            "kappa": kappa_setting,
            "epsilon": lib.settings.epsilon.as_ref().map(|e| e.to_string()).unwrap_or_else(|| "default".into()),
            "decay": lib.settings.decay.as_ref().map(|e| e.to_string()).unwrap_or_else(|| "default".into()),
            "rel_tol_ppm": ((lib.settings.rel_tol * 1e6).round() as i64).to_string(),
            "na_denominator": lib.settings.na_denominator,
            "lyapunov": lib.settings.lyapunov.name(),
            "switching": lib.settings.switching.name(),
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
        "disturbance": disturbance(&cert.disturbance),
        "evidence": stringify_floats(evidence),
    })
}

fn disturbance(d: &safeswitch_kernel::Disturbance) -> Value {
    let mut v = json!({
        "delta": q(&d.delta),
        "lambda_max": qs(&d.lambda_max),
        "sqrt_bound": qs(&d.sqrt_bound),
    });
    if let Some(f) = &d.force {
        v["force"] = json!({
            "residual": q(&f.residual),
            "shift": q(&f.shift),
            "gain": q(&f.gain),
            "gain2": q(&f.gain2),
            "bound": q(&f.bound),
        });
    }
    v
}
