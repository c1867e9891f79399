//! A small text syntax for polynomial maps, exact in its coefficients:
//! `0.5*x0 + 1/5*x1 - 3e-1*x0*x1 + x0^2` (variables `x0, x1, …`; coefficients are integers,
//! fractions `p/q` or decimals, converted to rationals exactly — `0.1` is `1/10`).

use crate::poly::{Monomial, Polynomial};
use crate::rational::parse_rational;
use num_rational::BigRational;
use num_traits::One;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot read the polynomial {text:?}: {why}")]
pub struct ExprError {
    pub text: String,
    pub why: String,
}

/// Splits at `+`/`-`, keeping signs (`a + -b` is `a - b`), but not inside exponents such as
/// `1e-3`.
fn split_terms(s: &str) -> Vec<(bool, String)> {
    let chars: Vec<char> = s.chars().collect();
    let mut out = Vec::new();
    let mut neg = false;
    let mut cur = String::new();
    for (i, &ch) in chars.iter().enumerate() {
        let in_exponent = i >= 2
            && matches!(chars[i - 1], 'e' | 'E')
            && (chars[i - 2].is_ascii_digit() || chars[i - 2] == '.');
        if (ch == '+' || ch == '-') && !in_exponent {
            if cur.trim().is_empty() {
                neg ^= ch == '-';
            } else {
                out.push((neg, std::mem::take(&mut cur)));
                neg = ch == '-';
            }
        } else {
            cur.push(ch);
        }
    }
    if !cur.trim().is_empty() {
        out.push((neg, cur));
    }
    out
}

/// Parses one polynomial in `nvars` variables.
pub fn parse_polynomial(text: &str, nvars: usize) -> Result<Polynomial<BigRational>, ExprError> {
    let err = |why: String| ExprError {
        text: text.to_string(),
        why,
    };
    if text.trim().is_empty() {
        return Err(err("empty expression".into()));
    }
    let mut p = Polynomial::zero(nvars);
    for (neg, term) in split_terms(text) {
        let mut coeff = BigRational::one();
        let mut exps = vec![0u32; nvars];
        for factor in term.split('*') {
            let f = factor.trim();
            if f.is_empty() {
                return Err(err(format!("empty factor in term {:?}", term.trim())));
            }
            if let Some(rest) = f.strip_prefix('x') {
                let (idx, pow) = match rest.split_once('^') {
                    Some((i, e)) => (i, e),
                    None => (rest, "1"),
                };
                let i: usize = idx
                    .trim()
                    .parse()
                    .map_err(|_| err(format!("bad variable {f:?} (expected x0, x1, …)")))?;
                if i >= nvars {
                    return Err(err(format!(
                        "variable x{i} but the state has {nvars} components"
                    )));
                }
                let e: u32 = pow
                    .trim()
                    .parse()
                    .map_err(|_| err(format!("bad exponent in {f:?}")))?;
                exps[i] += e;
            } else {
                let c = parse_rational(f).map_err(|e| err(e.to_string()))?;
                coeff *= c;
            }
        }
        if neg {
            coeff = -coeff;
        }
        if !finite(&coeff) {
            return Err(err(format!(
                "the coefficient of the term {:?} is not finite in floating point (|c| > {:e}; \
                 the SoS search solves in f64)",
                term.trim(),
                f64::MAX
            )));
        }
        p.add_term(Monomial::new(exps), coeff);
    }
    if let Some((m, _)) = p.terms().find(|(_, c)| !finite(c)) {
        return Err(err(format!(
            "the terms in {} add up to a coefficient that is not finite in floating point \
             (|c| > {:e})",
            monomial_text(m.exponents()),
            f64::MAX
        )));
    }
    Ok(p)
}

/// Whether `c` is inside the range of f64 (the producer's numerics see it as a number).
fn finite(c: &BigRational) -> bool {
    crate::rational::to_f64(c).is_finite()
}

/// `x0^2*x1` for exponents `[2, 1]`; `1` for the constant monomial.
fn monomial_text(e: &[u32]) -> String {
    let f: Vec<String> = e
        .iter()
        .enumerate()
        .filter(|(_, k)| **k > 0)
        .map(|(i, k)| {
            if *k == 1 {
                format!("x{i}")
            } else {
                format!("x{i}^{k}")
            }
        })
        .collect();
    if f.is_empty() {
        "1".into()
    } else {
        f.join("*")
    }
}

/// Parses a map given as `;`-separated component polynomials.
pub fn parse_map(text: &str) -> Result<Vec<Polynomial<BigRational>>, ExprError> {
    let parts: Vec<&str> = text.split(';').collect();
    let n = parts.len();
    parts.iter().map(|t| parse_polynomial(t, n)).collect()
}

/// Parses a `,`-separated vector of exact numbers.
pub fn parse_vector(text: &str) -> Result<Vec<BigRational>, ExprError> {
    text.split(',')
        .enumerate()
        .map(|(i, t)| {
            let err = |why: String| ExprError {
                text: text.to_string(),
                why,
            };
            let x = parse_rational(t.trim()).map_err(|e| err(e.to_string()))?;
            if !finite(&x) {
                return Err(err(format!(
                    "component {i} ({:?}) is not finite in floating point (|x| > {:e})",
                    t.trim(),
                    f64::MAX
                )));
            }
            Ok(x)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_and_signs() {
        let p = parse_polynomial("0.5*x0 - 1/5*x1 + 2e-1*x0*x1 + x0^2 - 3", 2).unwrap();
        let q = |s: &str| parse_rational(s).unwrap();
        assert_eq!(p.coeff(&Monomial::new(vec![1, 0])), q("1/2"));
        assert_eq!(p.coeff(&Monomial::new(vec![0, 1])), q("-1/5"));
        assert_eq!(p.coeff(&Monomial::new(vec![1, 1])), q("1/5"));
        assert_eq!(p.coeff(&Monomial::new(vec![2, 0])), q("1"));
        assert_eq!(p.coeff(&Monomial::new(vec![0, 0])), q("-3"));
        let p = parse_polynomial("-x0 + 1e-3", 1).unwrap();
        assert_eq!(p.coeff(&Monomial::new(vec![1])), q("-1"));
        assert_eq!(p.coeff(&Monomial::new(vec![0])), q("1/1000"));
    }

    #[test]
    fn bad_input_is_named() {
        for bad in [
            "",
            "x2",
            "0.5*",
            "nan*x0",
            "inf",
            "x0^-1",
            "1/0*x0",
            "1e400*x0",
            "1e200*1e200",
            "-1e309",
        ] {
            assert!(parse_polynomial(bad, 2).is_err(), "{bad:?} accepted");
        }
        let e = parse_polynomial("1/2*x0 + 1e400*x0^2", 1).unwrap_err();
        assert!(
            e.why.contains("\"1e400*x0^2\"") && e.why.contains("not finite"),
            "{e}"
        );
        let big = "1e308*x0 + 1e308*x0";
        let e = parse_polynomial(big, 1).unwrap_err();
        assert!(e.why.contains("x0") && e.why.contains("not finite"), "{e}");
        assert!(
            parse_vector("0,1e400")
                .unwrap_err()
                .why
                .contains("component 1")
        );
    }
}
