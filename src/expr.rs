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
        p.add_term(Monomial::new(exps), coeff);
    }
    Ok(p)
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
        .map(|t| {
            parse_rational(t.trim()).map_err(|e| ExprError {
                text: text.to_string(),
                why: e.to_string(),
            })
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
        for bad in ["", "x2", "0.5*", "nan*x0", "inf", "x0^-1", "1/0*x0"] {
            assert!(parse_polynomial(bad, 2).is_err(), "{bad:?} accepted");
        }
    }
}
