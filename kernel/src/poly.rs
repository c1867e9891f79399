//! The kernel's own sparse polynomials over ℚ: just enough algebra to recompute the
//! polynomials a certificate talks about and compare them coefficient by coefficient.
//!
//! The producer has a richer, generic polynomial type; the kernel deliberately does not use it,
//! so that no producer bug can make a false identity look true.

use num_rational::BigRational;
use num_traits::{One, Zero};
use std::collections::BTreeMap;

/// Exponent vector of a monomial (length = number of variables).
pub type Exponents = Vec<u32>;

/// A polynomial in `nvars` variables; zero coefficients are never stored, so two polynomials
/// are equal iff their term maps are equal.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Poly {
    nvars: usize,
    terms: BTreeMap<Exponents, BigRational>,
}

impl Poly {
    pub fn zero(nvars: usize) -> Self {
        Poly {
            nvars,
            terms: BTreeMap::new(),
        }
    }

    pub fn constant(nvars: usize, c: BigRational) -> Self {
        let mut p = Poly::zero(nvars);
        p.add_term(vec![0; nvars], c);
        p
    }

    /// The variable `x_i`.
    pub fn var(nvars: usize, i: usize) -> Self {
        let mut e = vec![0; nvars];
        e[i] = 1;
        let mut p = Poly::zero(nvars);
        p.add_term(e, BigRational::one());
        p
    }

    /// Builds a polynomial from terms; duplicates are summed. Exponent vectors must have
    /// length `nvars` (checked by the caller; see [`crate::limits`]).
    pub fn from_terms(
        nvars: usize,
        terms: impl IntoIterator<Item = (Exponents, BigRational)>,
    ) -> Self {
        let mut p = Poly::zero(nvars);
        for (e, c) in terms {
            p.add_term(e, c);
        }
        p
    }

    pub fn nvars(&self) -> usize {
        self.nvars
    }

    pub fn terms(&self) -> impl Iterator<Item = (&Exponents, &BigRational)> {
        self.terms.iter()
    }

    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    pub fn degree(&self) -> u32 {
        self.terms
            .keys()
            .map(|e| e.iter().sum::<u32>())
            .max()
            .unwrap_or(0)
    }

    pub fn coeff(&self, e: &[u32]) -> BigRational {
        self.terms.get(e).cloned().unwrap_or_else(BigRational::zero)
    }

    /// Adds `c·x^e` in place.
    pub fn add_term(&mut self, e: Exponents, c: BigRational) {
        if c.is_zero() {
            return;
        }
        match self.terms.entry(e) {
            std::collections::btree_map::Entry::Vacant(v) => {
                v.insert(c);
            }
            std::collections::btree_map::Entry::Occupied(mut o) => {
                *o.get_mut() += c;
                if o.get().is_zero() {
                    o.remove();
                }
            }
        }
    }

    pub fn add(&self, other: &Poly) -> Poly {
        let mut r = self.clone();
        for (e, c) in &other.terms {
            r.add_term(e.clone(), c.clone());
        }
        r
    }

    pub fn sub(&self, other: &Poly) -> Poly {
        let mut r = self.clone();
        for (e, c) in &other.terms {
            r.add_term(e.clone(), -c.clone());
        }
        r
    }

    pub fn scale(&self, s: &BigRational) -> Poly {
        if s.is_zero() {
            return Poly::zero(self.nvars);
        }
        Poly {
            nvars: self.nvars,
            terms: self.terms.iter().map(|(e, c)| (e.clone(), c * s)).collect(),
        }
    }

    pub fn mul(&self, other: &Poly) -> Poly {
        let mut r = Poly::zero(self.nvars);
        for (e1, c1) in &self.terms {
            for (e2, c2) in &other.terms {
                let e: Exponents = e1.iter().zip(e2).map(|(a, b)| a + b).collect();
                r.add_term(e, c1 * c2);
            }
        }
        r
    }

    /// `self(maps[0], …, maps[n−1])`; `maps.len()` must equal `self.nvars()`, and the result
    /// lives in the variables of the maps (`result_nvars`).
    pub fn compose(&self, maps: &[Poly], result_nvars: usize) -> Poly {
        // powers[i][k] = maps[i]^k, built incrementally up to the largest exponent used.
        let mut max_exp = vec![0u32; self.nvars];
        for e in self.terms.keys() {
            for (m, &x) in max_exp.iter_mut().zip(e) {
                *m = (*m).max(x);
            }
        }
        let powers: Vec<Vec<Poly>> = maps
            .iter()
            .zip(&max_exp)
            .map(|(f, &k)| {
                let mut v = vec![Poly::constant(result_nvars, BigRational::one())];
                for j in 1..=k as usize {
                    let next = v[j - 1].mul(f);
                    v.push(next);
                }
                v
            })
            .collect();
        let mut r = Poly::zero(result_nvars);
        for (e, c) in &self.terms {
            let mut t = Poly::constant(result_nvars, c.clone());
            for (i, &k) in e.iter().enumerate() {
                if k > 0 {
                    t = t.mul(&powers[i][k as usize]);
                }
            }
            for (e, c) in t.terms {
                r.add_term(e, c);
            }
        }
        r
    }

    pub fn eval(&self, x: &[BigRational]) -> BigRational {
        let mut s = BigRational::zero();
        for (e, c) in &self.terms {
            let mut t = c.clone();
            for (xi, &k) in x.iter().zip(e) {
                for _ in 0..k {
                    t *= xi;
                }
            }
            s += t;
        }
        s
    }

    /// The quadratic form `vᵀ M v` of a vector of polynomials (M need not be symmetric: the
    /// form is computed literally as Σᵢⱼ Mᵢⱼ vᵢ vⱼ).
    pub fn quadratic_form(m: &[Vec<BigRational>], v: &[Poly], nvars: usize) -> Poly {
        let mut r = Poly::zero(nvars);
        for (i, row) in m.iter().enumerate() {
            for (j, mij) in row.iter().enumerate() {
                if !mij.is_zero() {
                    for (e, c) in v[i].mul(&v[j]).terms {
                        r.add_term(e, c * mij);
                    }
                }
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(n: i64) -> BigRational {
        BigRational::from_integer(n.into())
    }

    #[test]
    fn compose_by_hand() {
        // p = x0^2 + x1 at (y0 + y1, y0*y1) = y0^2 + 2 y0 y1 + y1^2 + y0 y1
        let p = Poly::from_terms(2, [(vec![2, 0], q(1)), (vec![0, 1], q(1))]);
        let f0 = Poly::var(2, 0).add(&Poly::var(2, 1));
        let f1 = Poly::var(2, 0).mul(&Poly::var(2, 1));
        let r = p.compose(&[f0, f1], 2);
        let expect = Poly::from_terms(
            2,
            [(vec![2, 0], q(1)), (vec![1, 1], q(3)), (vec![0, 2], q(1))],
        );
        assert_eq!(r, expect);
    }

    #[test]
    fn cancellation_removes_terms() {
        let x = Poly::var(1, 0);
        assert!(x.sub(&x).is_zero());
        assert_eq!(x.sub(&x), Poly::zero(1));
    }
}
