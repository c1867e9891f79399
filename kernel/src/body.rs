//! Reading a certificate body (JSON, schema `safeswitch.certificate.v1`) into exact objects.
//!
//! The reader is strict: unknown fields are refused (except inside the informational
//! `settings`, `model`, `evidence` and `validated` objects, which the kernel does not
//! interpret), rationals
//! must be in lowest terms (`"-3/4"`, `"5"`), and every size is bounded before any arithmetic.
//! The field reference is `certificates/README.md`.

use crate::limits::Limits;
use crate::poly::Poly;
use crate::sos::{BasinCertificate, Gram};
use crate::switching::{Disturbance, ForceBudget, PairBound, SwitchingCertificate};
use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Zero};
use serde_json::{Map, Value};
use std::fmt;

pub const SCHEMA: &str = "safeswitch.certificate.v1";

/// A malformed body: `path` locates the field (e.g. `primitives[1].lyapunov[0][1]`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BodyError {
    pub path: String,
    pub why: String,
}

impl fmt::Display for BodyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "certificate field {}: {}", self.path, self.why)
    }
}

impl std::error::Error for BodyError {}

/// The parts of a body that are not claims: they are reported, not checked.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyInfo {
    pub tool: String,
    pub model: Value,
    pub settings: Value,
    pub evidence: Value,
    /// The producer's validated-numerics section (a rigorous fit residual computed outside
    /// the kernel, `Value::Null` when absent): read as text only, never interpreted.
    pub validated: Value,
}

/// Characters no string in a certificate may contain, because a terminal would act on them
/// rather than show them: every control character (`char::is_control`: C0, DEL, C1 — newline
/// and ESC included), the line and paragraph separators U+2028/U+2029, and the bidirectional
/// embeddings, overrides and isolates U+202A–U+202E, U+2066–U+2069.
pub fn is_forbidden_char(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{2028}' | '\u{2029}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

/// `s` with every [`is_forbidden_char`] written as its Rust escape (`\n`, `\u{1b}`, …), for
/// printing text that came from a file.
pub fn escape_forbidden(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if is_forbidden_char(c) {
            if c.escape_debug().len() > 1 {
                out.extend(c.escape_debug());
            } else {
                // escape_debug leaves this one as it is: write the \u{…} form
                out.extend(c.escape_unicode());
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// Refuses a string holding an [`is_forbidden_char`], naming the field and the character.
fn check_text(s: &str, path: &str) -> Result<(), BodyError> {
    match s.chars().position(is_forbidden_char) {
        None => Ok(()),
        Some(i) => {
            let c = s.chars().nth(i).unwrap_or('\0');
            Err(err(
                path,
                format!(
                    "the string contains the control or bidirectional character {} at character {i}; \
                     certificate strings may not contain control characters",
                    c.escape_unicode()
                ),
            ))
        }
    }
}

/// Every string (and object key) inside an uninterpreted value, checked by [`check_text`].
fn check_texts(v: &Value, path: &str) -> Result<(), BodyError> {
    match v {
        Value::String(s) => check_text(s, path),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| check_texts(x, &format!("{path}[{i}]"))),
        Value::Object(m) => m.iter().try_for_each(|(k, x)| {
            let at = format!("{path}.{}", escape_forbidden(k));
            check_text(k, &at)?;
            check_texts(x, &at)
        }),
        _ => Ok(()),
    }
}

fn err(path: &str, why: impl Into<String>) -> BodyError {
    BodyError {
        path: path.to_string(),
        why: why.into(),
    }
}

struct Reader<'a> {
    limits: &'a Limits,
}

impl Reader<'_> {
    fn object<'v>(
        &self,
        v: &'v Value,
        path: &str,
        allowed: &[&str],
    ) -> Result<&'v Map<String, Value>, BodyError> {
        let m = v
            .as_object()
            .ok_or_else(|| err(path, "expected an object"))?;
        if let Some(k) = m.keys().find(|k| !allowed.contains(&k.as_str())) {
            return Err(err(path, format!("unknown field {k:?}")));
        }
        Ok(m)
    }

    fn field<'v>(
        &self,
        m: &'v Map<String, Value>,
        path: &str,
        key: &str,
    ) -> Result<&'v Value, BodyError> {
        m.get(key)
            .ok_or_else(|| err(path, format!("missing field {key:?}")))
    }

    fn array<'v>(&self, v: &'v Value, path: &str, max: usize) -> Result<&'v [Value], BodyError> {
        let a = v.as_array().ok_or_else(|| err(path, "expected an array"))?;
        if a.len() > max {
            return Err(err(path, format!("{} entries (limit {max})", a.len())));
        }
        Ok(a)
    }

    fn uint(&self, v: &Value, path: &str, max: u64) -> Result<u64, BodyError> {
        let x = v
            .as_u64()
            .ok_or_else(|| err(path, "expected a non-negative integer"))?;
        if x > max {
            return Err(err(path, format!("{x} exceeds the limit {max}")));
        }
        Ok(x)
    }

    fn string<'v>(&self, v: &'v Value, path: &str) -> Result<&'v str, BodyError> {
        let s = v.as_str().ok_or_else(|| err(path, "expected a string"))?;
        check_text(s, path)?;
        Ok(s)
    }

    /// A rational in lowest terms: `-?D(/D)?`, no leading zeros, positive denominator ≠ 1.
    fn rational(&self, v: &Value, path: &str) -> Result<BigRational, BodyError> {
        let s = self.string(v, path)?;
        let max_chars = (self.limits.max_bits / 3 + 2) as usize * 2;
        if s.len() > max_chars {
            return Err(err(
                path,
                format!("a number of {} characters (limit {max_chars})", s.len()),
            ));
        }
        let (neg, body) = match s.strip_prefix('-') {
            Some(b) => (true, b),
            None => (false, s),
        };
        let digits = |t: &str| -> Result<BigInt, BodyError> {
            let ok = !t.is_empty()
                && t.bytes().all(|b| b.is_ascii_digit())
                && (t == "0" || !t.starts_with('0'));
            if !ok {
                return Err(err(
                    path,
                    format!("{s:?} is not a rational in lowest terms"),
                ));
            }
            BigInt::parse_bytes(t.as_bytes(), 10)
                .ok_or_else(|| err(path, format!("{s:?} is not a number")))
        };
        let (num, den) = match body.split_once('/') {
            Some((a, b)) => (digits(a)?, digits(b)?),
            None => (digits(body)?, BigInt::one()),
        };
        if den.is_zero() || (body.contains('/') && den.is_one()) {
            return Err(err(path, format!("{s:?}: bad denominator")));
        }
        if !num.gcd(&den).is_one() && !num.is_zero() {
            return Err(err(path, format!("{s:?} is not in lowest terms")));
        }
        if num.is_zero() && (neg || !den.is_one()) {
            return Err(err(path, format!("{s:?}: zero must be written \"0\"")));
        }
        let q = BigRational::new_raw(if neg { -num } else { num }, den);
        self.limits
            .check_rational(path, &q)
            .map_err(|e| err(path, e.to_string()))?;
        Ok(q)
    }

    fn rationals(&self, v: &Value, path: &str, max: usize) -> Result<Vec<BigRational>, BodyError> {
        self.array(v, path, max)?
            .iter()
            .enumerate()
            .map(|(i, x)| self.rational(x, &format!("{path}[{i}]")))
            .collect()
    }

    fn matrix(&self, v: &Value, path: &str) -> Result<Vec<Vec<BigRational>>, BodyError> {
        let m = self.limits.max_matrix;
        self.array(v, path, m)?
            .iter()
            .enumerate()
            .map(|(i, r)| self.rationals(r, &format!("{path}[{i}]"), m))
            .collect()
    }

    fn exponents(&self, v: &Value, path: &str, n: usize) -> Result<Vec<u32>, BodyError> {
        let a = self.array(v, path, n)?;
        if a.len() != n {
            return Err(err(path, format!("{} exponents, expected {n}", a.len())));
        }
        a.iter()
            .enumerate()
            .map(|(i, x)| {
                self.uint(
                    x,
                    &format!("{path}[{i}]"),
                    u64::from(self.limits.max_degree),
                )
                .map(|k| k as u32)
            })
            .collect()
    }

    fn poly(&self, v: &Value, path: &str, n: usize) -> Result<Poly, BodyError> {
        let terms = self.array(v, path, self.limits.max_terms)?;
        let mut p = Poly::zero(n);
        for (i, t) in terms.iter().enumerate() {
            let tp = format!("{path}[{i}]");
            let m = self.object(t, &tp, &["e", "c"])?;
            let e = self.exponents(self.field(m, &tp, "e")?, &format!("{tp}.e"), n)?;
            let c = self.rational(self.field(m, &tp, "c")?, &format!("{tp}.c"))?;
            if c.is_zero() {
                return Err(err(&tp, "zero coefficients must be omitted"));
            }
            if p.coeff(&e) != BigRational::zero() {
                return Err(err(&tp, "the monomial appears twice"));
            }
            p.add_term(e, c);
        }
        Ok(p)
    }

    fn gram(&self, v: &Value, path: &str, n: usize) -> Result<Gram, BodyError> {
        let m = self.object(v, path, &["basis", "gram"])?;
        let bp = format!("{path}.basis");
        let basis = self
            .array(self.field(m, path, "basis")?, &bp, self.limits.max_matrix)?
            .iter()
            .enumerate()
            .map(|(i, e)| self.exponents(e, &format!("{bp}[{i}]"), n))
            .collect::<Result<Vec<_>, _>>()?;
        let matrix = self.matrix(self.field(m, path, "gram")?, &format!("{path}.gram"))?;
        Ok(Gram { basis, matrix })
    }

    fn pairs(&self, v: &Value, path: &str, np: usize) -> Result<Vec<PairBound>, BodyError> {
        self.array(v, path, np * np)?
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let bp = format!("{path}[{i}]");
                let m = self.object(b, &bp, &["p", "q", "t", "tau"])?;
                Ok(PairBound {
                    p: self.uint(self.field(m, &bp, "p")?, &format!("{bp}.p"), np as u64)? as usize,
                    q: self.uint(self.field(m, &bp, "q")?, &format!("{bp}.q"), np as u64)? as usize,
                    t: self.rational(self.field(m, &bp, "t")?, &format!("{bp}.t"))?,
                    tau: self.rational(self.field(m, &bp, "tau")?, &format!("{bp}.tau"))?,
                })
            })
            .collect()
    }

    fn primitive(
        &self,
        v: &Value,
        path: &str,
        n: usize,
    ) -> Result<(String, BasinCertificate), BodyError> {
        let m = self.object(
            v,
            path,
            &[
                "name",
                "fixed_point",
                "map",
                "lyapunov",
                "decay",
                "level",
                "multiplier",
                "remainder",
            ],
        )?;
        let name = self.string(self.field(m, path, "name")?, &format!("{path}.name"))?;
        if name.is_empty() || name.len() > 200 {
            return Err(err(
                &format!("{path}.name"),
                "names must have 1..=200 bytes (UTF-8)",
            ));
        }
        let fixed_point = self.rationals(
            self.field(m, path, "fixed_point")?,
            &format!("{path}.fixed_point"),
            n,
        )?;
        if fixed_point.len() != n {
            return Err(err(
                &format!("{path}.fixed_point"),
                format!("{} components, expected {n}", fixed_point.len()),
            ));
        }
        let mp = format!("{path}.map");
        let comps = self.array(self.field(m, path, "map")?, &mp, n)?;
        if comps.len() != n {
            return Err(err(
                &mp,
                format!("{} components, expected {n}", comps.len()),
            ));
        }
        let map = comps
            .iter()
            .enumerate()
            .map(|(i, c)| self.poly(c, &format!("{mp}[{i}]"), n))
            .collect::<Result<Vec<_>, _>>()?;
        Ok((
            name.to_string(),
            BasinCertificate {
                map,
                fixed_point,
                lyapunov: self.matrix(
                    self.field(m, path, "lyapunov")?,
                    &format!("{path}.lyapunov"),
                )?,
                decay: self.rational(self.field(m, path, "decay")?, &format!("{path}.decay"))?,
                level: self.rational(self.field(m, path, "level")?, &format!("{path}.level"))?,
                multiplier: self.gram(
                    self.field(m, path, "multiplier")?,
                    &format!("{path}.multiplier"),
                    n,
                )?,
                remainder: self.gram(
                    self.field(m, path, "remainder")?,
                    &format!("{path}.remainder"),
                    n,
                )?,
            },
        ))
    }
}

/// Reads a body; the claims are not checked here (see [`crate::check_switching`]).
pub fn read_body(
    v: &Value,
    limits: &Limits,
) -> Result<(SwitchingCertificate, BodyInfo), BodyError> {
    let r = Reader { limits };
    let top = r.object(
        v,
        "body",
        &[
            "schema",
            "tool",
            "model",
            "settings",
            "state_dimension",
            "primitives",
            "decay",
            "kappa",
            "omega",
            "mu",
            "nesting",
            "n0",
            "epsilon",
            "na",
            "disturbance",
            "evidence",
            "validated",
        ],
    )?;
    let schema = r.string(r.field(top, "body", "schema")?, "schema")?;
    if schema != SCHEMA {
        return Err(err(
            "schema",
            format!("unknown schema {schema:?} (this kernel reads {SCHEMA:?})"),
        ));
    }
    let n = r.uint(
        r.field(top, "body", "state_dimension")?,
        "state_dimension",
        limits.max_nvars as u64,
    )? as usize;
    if n == 0 {
        return Err(err("state_dimension", "must be at least 1"));
    }
    let prims = r.array(r.field(top, "body", "primitives")?, "primitives", 64)?;
    if prims.is_empty() {
        return Err(err("primitives", "no primitives"));
    }
    let np = prims.len();
    let mut names = Vec::with_capacity(np);
    let mut primitives = Vec::with_capacity(np);
    for (i, p) in prims.iter().enumerate() {
        let (name, b) = r.primitive(p, &format!("primitives[{i}]"), n)?;
        if names.contains(&name) {
            return Err(err(
                &format!("primitives[{i}].name"),
                format!("{name:?} is used twice"),
            ));
        }
        names.push(name);
        primitives.push(b);
    }
    let om = r.object(r.field(top, "body", "omega")?, "omega", &["value", "pairs"])?;
    let ne = r.object(
        r.field(top, "body", "nesting")?,
        "nesting",
        &["r_star", "pairs"],
    )?;
    let na = r.object(r.field(top, "body", "na")?, "na", &["num", "den"])?;
    let di = r.object(
        r.field(top, "body", "disturbance")?,
        "disturbance",
        &["delta", "lambda_max", "sqrt_bound", "force"],
    )?;
    let force = match di.get("force") {
        None => None,
        Some(f) => {
            let fo = r.object(
                f,
                "disturbance.force",
                &["residual", "shift", "gain", "gain2", "bound"],
            )?;
            let q = |k: &str| {
                r.rational(
                    r.field(fo, "disturbance.force", k)?,
                    &format!("disturbance.force.{k}"),
                )
            };
            Some(ForceBudget {
                residual: q("residual")?,
                shift: q("shift")?,
                gain: q("gain")?,
                gain2: q("gain2")?,
                bound: q("bound")?,
            })
        }
    };
    let cert = SwitchingCertificate {
        names,
        primitives,
        decay: r.rational(r.field(top, "body", "decay")?, "decay")?,
        kappa: r.rational(r.field(top, "body", "kappa")?, "kappa")?,
        omega: r.rational(r.field(om, "omega", "value")?, "omega.value")?,
        omega_pairs: r.pairs(r.field(om, "omega", "pairs")?, "omega.pairs", np)?,
        mu: r.rational(r.field(top, "body", "mu")?, "mu")?,
        r_star: r.rational(r.field(ne, "nesting", "r_star")?, "nesting.r_star")?,
        nesting_pairs: r.pairs(r.field(ne, "nesting", "pairs")?, "nesting.pairs", np)?,
        n0: r.uint(r.field(top, "body", "n0")?, "n0", 1000)? as u32,
        epsilon: r.rational(r.field(top, "body", "epsilon")?, "epsilon")?,
        na_num: r.uint(r.field(na, "na", "num")?, "na.num", 100_000)? as u32,
        na_den: r.uint(r.field(na, "na", "den")?, "na.den", 100_000)? as u32,
        disturbance: Disturbance {
            delta: r.rational(r.field(di, "disturbance", "delta")?, "disturbance.delta")?,
            lambda_max: r.rationals(
                r.field(di, "disturbance", "lambda_max")?,
                "disturbance.lambda_max",
                np,
            )?,
            sqrt_bound: r.rationals(
                r.field(di, "disturbance", "sqrt_bound")?,
                "disturbance.sqrt_bound",
                np,
            )?,
            force,
        },
    };
    let info = BodyInfo {
        tool: r.string(r.field(top, "body", "tool")?, "tool")?.to_string(),
        model: r.field(top, "body", "model")?.clone(),
        settings: r.field(top, "body", "settings")?.clone(),
        evidence: top.get("evidence").cloned().unwrap_or(Value::Null),
        validated: top.get("validated").cloned().unwrap_or(Value::Null),
    };
    check_texts(&info.model, "model")?;
    check_texts(&info.settings, "settings")?;
    check_texts(&info.evidence, "evidence")?;
    check_texts(&info.validated, "validated")?;
    Ok((cert, info))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forbidden_characters() {
        for c in [
            '\n', '\r', '\t', '\u{1b}', '\u{7f}', '\u{85}', '\u{2028}', '\u{2029}',
        ] {
            assert!(is_forbidden_char(c), "{c:?}");
        }
        for c in '\u{202A}'..='\u{202E}' {
            assert!(is_forbidden_char(c), "{c:?}");
        }
        for c in '\u{2066}'..='\u{2069}' {
            assert!(is_forbidden_char(c), "{c:?}");
        }
        for c in ['a', ' ', '≤', '̇', 'é', '\u{2065}', '\u{202F}'] {
            assert!(!is_forbidden_char(c), "{c:?}");
        }
        let e = escape_forbidden("G\n\u{1b}[8m N0 ≤ 1000\u{202E}");
        assert_eq!(e, "G\\n\\u{1b}[8m N0 ≤ 1000\\u{202e}");
        assert!(!e.chars().any(is_forbidden_char));
    }

    #[test]
    fn strings_in_uninterpreted_values_are_checked_with_their_path() {
        let v = serde_json::json!({"a": [1, {"b": "ok", "c": "x\u{1b}y"}]});
        let e = check_texts(&v, "model").unwrap_err();
        assert_eq!(e.path, "model.a[1].c");
        let v = serde_json::json!({"k\u{2066}": 1});
        assert!(
            check_texts(&v, "evidence")
                .unwrap_err()
                .path
                .starts_with("evidence.k")
        );
        assert!(check_texts(&serde_json::json!({"a": ["fine", 2, null]}), "x").is_ok());
    }
}
