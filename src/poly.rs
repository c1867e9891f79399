//! Sparse multivariate polynomials over a scalar type.
//!
//! Monomials are exponent vectors ordered *graded*: total degree first, then
//! the exponent vectors lexicographically.  A [`Polynomial`] is a sparse map
//! from monomials to coefficients that never stores an exact zero, so two
//! polynomials are equal iff their term maps are equal.

use std::cmp::Ordering;
use std::collections::{BTreeMap, HashMap};
use std::fmt::{self, Display};

use num_bigint::BigInt;
use num_rational::BigRational;

use crate::rational;

/// Exponent vector; length = number of variables.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub struct Monomial(Vec<u32>);

impl Monomial {
    /// Monomial with the given exponent vector (its length is the number of variables).
    pub fn new(exponents: Vec<u32>) -> Self {
        Monomial(exponents)
    }

    /// The unit monomial (all exponents zero).
    pub fn one(nvars: usize) -> Self {
        Monomial(vec![0; nvars])
    }

    /// The monomial `x_i`.
    ///
    /// # Panics
    /// If `i >= nvars`.
    pub fn var(nvars: usize, i: usize) -> Self {
        assert!(
            i < nvars,
            "Monomial::var: index {i} out of range for {nvars} variables"
        );
        let mut e = vec![0; nvars];
        e[i] = 1;
        Monomial(e)
    }

    /// Exponent of each variable.
    pub fn exponents(&self) -> &[u32] {
        &self.0
    }

    /// Number of variables.
    pub fn nvars(&self) -> usize {
        self.0.len()
    }

    /// Total degree.
    pub fn degree(&self) -> u32 {
        self.0.iter().sum()
    }

    /// Product of monomials (adds exponents).
    ///
    /// # Panics
    /// If the numbers of variables differ (programmer error).
    pub fn mul(&self, other: &Monomial) -> Monomial {
        assert_eq!(
            self.0.len(),
            other.0.len(),
            "Monomial::mul: number of variables differs"
        );
        Monomial(self.0.iter().zip(&other.0).map(|(a, b)| a + b).collect())
    }

    /// True for the unit monomial.
    pub fn is_one(&self) -> bool {
        self.0.iter().all(|&e| e == 0)
    }
}

impl Ord for Monomial {
    fn cmp(&self, other: &Self) -> Ordering {
        self.degree()
            .cmp(&other.degree())
            .then_with(|| self.0.cmp(&other.0))
    }
}

impl PartialOrd for Monomial {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Display for Monomial {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut first = true;
        for (i, &e) in self.0.iter().enumerate() {
            if e == 0 {
                continue;
            }
            if !first {
                f.write_str("*")?;
            }
            first = false;
            if e == 1 {
                write!(f, "x{i}")?;
            } else {
                write!(f, "x{i}^{e}")?;
            }
        }
        if first {
            f.write_str("1")?;
        }
        Ok(())
    }
}

/// Push all exponent vectors of `nvars` variables with total degree exactly
/// `deg`, in ascending lexicographic order.
fn push_homogeneous(nvars: usize, deg: u32, prefix: &mut Vec<u32>, out: &mut Vec<Monomial>) {
    if prefix.len() + 1 == nvars {
        prefix.push(deg);
        out.push(Monomial(prefix.clone()));
        prefix.pop();
        return;
    }
    for e in 0..=deg {
        prefix.push(e);
        push_homogeneous(nvars, deg - e, prefix, out);
        prefix.pop();
    }
}

/// graded monomial basis: all monomials in `nvars` variables with
/// `min_deg <= degree <= max_deg`, in the graded order of [`Monomial`].
/// Empty if `min_deg > max_deg`. With `nvars == 0` the only monomial is the
/// unit (degree 0).
pub fn graded_basis(nvars: usize, min_deg: u32, max_deg: u32) -> Vec<Monomial> {
    let mut out = Vec::new();
    if min_deg > max_deg {
        return out;
    }
    if nvars == 0 {
        if min_deg == 0 {
            out.push(Monomial(Vec::new()));
        }
        return out;
    }
    let mut prefix = Vec::with_capacity(nvars);
    for d in min_deg..=max_deg {
        push_homogeneous(nvars, d, &mut prefix, &mut out);
    }
    debug_assert!(out.windows(2).all(|w| w[0] < w[1]));
    out
}

/// Coefficient ring for [`Polynomial`].
pub trait Scalar:
    Clone
    + PartialEq
    + std::fmt::Debug
    + num_traits::Zero
    + num_traits::One
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Neg<Output = Self>
{
}
impl Scalar for f64 {}
impl Scalar for BigRational {}

/// `*slot = *slot + v` without cloning the old value.
fn add_into<T: Scalar>(slot: &mut T, v: T) {
    let old = std::mem::replace(slot, T::zero());
    *slot = old + v;
}

/// Sparse polynomial; never stores an exact-zero coefficient (`T::is_zero()`).
#[derive(Clone, PartialEq, Debug)]
pub struct Polynomial<T> {
    nvars: usize,
    terms: BTreeMap<Monomial, T>,
}

impl<T: Scalar> Polynomial<T> {
    /// The zero polynomial in `nvars` variables.
    pub fn zero(nvars: usize) -> Self {
        Polynomial {
            nvars,
            terms: BTreeMap::new(),
        }
    }

    /// The constant `c` (the zero polynomial if `c` is zero).
    pub fn constant(nvars: usize, c: T) -> Self {
        let mut p = Self::zero(nvars);
        if !c.is_zero() {
            p.terms.insert(Monomial::one(nvars), c);
        }
        p
    }

    /// The variable `x_i`.
    ///
    /// # Panics
    /// If `i >= nvars`.
    pub fn var(nvars: usize, i: usize) -> Self {
        let mut p = Self::zero(nvars);
        p.terms.insert(Monomial::var(nvars, i), T::one());
        p
    }

    /// Sum of the given terms: duplicates are added, zeros dropped.
    ///
    /// # Panics
    /// If a monomial has a different number of variables.
    pub fn from_terms(nvars: usize, terms: impl IntoIterator<Item = (Monomial, T)>) -> Self {
        let mut p = Self::zero(nvars);
        for (m, c) in terms {
            p.add_term(m, c);
        }
        p
    }

    /// Number of variables.
    pub fn nvars(&self) -> usize {
        self.nvars
    }

    /// Terms in graded order (ascending).
    pub fn terms(&self) -> impl Iterator<Item = (&Monomial, &T)> {
        self.terms.iter()
    }

    /// Coefficient of `m` (zero if absent).
    pub fn coeff(&self, m: &Monomial) -> T {
        self.terms.get(m).cloned().unwrap_or_else(T::zero)
    }

    /// Total degree; 0 for the zero polynomial.
    pub fn degree(&self) -> u32 {
        self.terms.keys().next_back().map_or(0, Monomial::degree)
    }

    /// Lowest total degree present; 0 for the zero polynomial.
    pub fn min_degree(&self) -> u32 {
        self.terms.keys().next().map_or(0, Monomial::degree)
    }

    /// True iff there are no terms.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// Number of (non-zero) terms.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// Same as [`Polynomial::is_zero`].
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    fn check_same_nvars(&self, o: &Self, op: &str) {
        assert_eq!(
            self.nvars, o.nvars,
            "Polynomial::{op}: number of variables differs"
        );
    }

    /// Sum.
    ///
    /// # Panics
    /// If the numbers of variables differ (also for `sub`, `mul`).
    pub fn add(&self, o: &Self) -> Self {
        self.check_same_nvars(o, "add");
        let mut r = self.clone();
        for (m, c) in &o.terms {
            r.add_term(m.clone(), c.clone());
        }
        r
    }

    /// Difference.
    pub fn sub(&self, o: &Self) -> Self {
        self.check_same_nvars(o, "sub");
        let mut r = self.clone();
        for (m, c) in &o.terms {
            r.add_term(m.clone(), -c.clone());
        }
        r
    }

    /// Product (double loop).
    pub fn mul(&self, o: &Self) -> Self {
        self.check_same_nvars(o, "mul");
        if self.is_zero() || o.is_zero() {
            return Self::zero(self.nvars);
        }
        let mut acc: HashMap<Monomial, T> = HashMap::with_capacity(self.len() * o.len());
        for (ma, ca) in &self.terms {
            for (mb, cb) in &o.terms {
                let prod = ca.clone() * cb.clone();
                match acc.entry(ma.mul(mb)) {
                    std::collections::hash_map::Entry::Occupied(mut e) => {
                        add_into(e.get_mut(), prod)
                    }
                    std::collections::hash_map::Entry::Vacant(e) => {
                        e.insert(prod);
                    }
                }
            }
        }
        Polynomial {
            nvars: self.nvars,
            terms: acc.into_iter().filter(|(_, c)| !c.is_zero()).collect(),
        }
    }

    /// Negation.
    pub fn neg(&self) -> Self {
        Polynomial {
            nvars: self.nvars,
            terms: self
                .terms
                .iter()
                .map(|(m, c)| (m.clone(), -c.clone()))
                .collect(),
        }
    }

    /// Multiply every coefficient by `c` (products that are zero are dropped).
    pub fn scale(&self, c: &T) -> Self {
        if c.is_zero() {
            return Self::zero(self.nvars);
        }
        Polynomial {
            nvars: self.nvars,
            terms: self
                .terms
                .iter()
                .map(|(m, a)| (m.clone(), a.clone() * c.clone()))
                .filter(|(_, a)| !a.is_zero())
                .collect(),
        }
    }

    /// `self^k` by repeated squaring; `pow(0)` is the constant 1 (also for the zero polynomial).
    pub fn pow(&self, k: u32) -> Self {
        let mut result = Self::constant(self.nvars, T::one());
        if k == 0 {
            return result;
        }
        let mut base = self.clone();
        let mut k = k;
        loop {
            if k & 1 == 1 {
                result = result.mul(&base);
            }
            k >>= 1;
            if k == 0 {
                break;
            }
            base = base.mul(&base);
        }
        result
    }

    /// Add `c * m` in place; the term is removed if it cancels to zero.
    ///
    /// # Panics
    /// If `m` has a different number of variables.
    pub fn add_term(&mut self, m: Monomial, c: T) {
        assert_eq!(
            m.nvars(),
            self.nvars,
            "Polynomial::add_term: monomial has the wrong number of variables"
        );
        if c.is_zero() {
            return;
        }
        match self.terms.entry(m) {
            std::collections::btree_map::Entry::Occupied(mut e) => {
                add_into(e.get_mut(), c);
                if e.get().is_zero() {
                    e.remove();
                }
            }
            std::collections::btree_map::Entry::Vacant(e) => {
                e.insert(c);
            }
        }
    }

    /// `self(maps[0](y), ..., maps[n-1](y))`; `maps.len() == self.nvars()`;
    /// all maps share one nvars (the result's). With no maps (a polynomial in
    /// 0 variables) the result has 0 variables; use
    /// [`Polynomial::compose_with_nvars`] to choose it.
    pub fn compose(&self, maps: &[Polynomial<T>]) -> Polynomial<T> {
        let out = maps.first().map_or(0, Polynomial::nvars);
        self.compose_with_nvars(maps, out)
    }

    /// [`Polynomial::compose`] with an explicit number of result variables.
    ///
    /// Uses a recursive multivariate Horner scheme (variable by variable) in
    /// which gaps between consecutive exponents are bridged by cached powers of
    /// the map components, each power computed incrementally at most once.
    ///
    /// # Panics
    /// If `maps.len() != self.nvars()` or some map has `nvars != out_nvars`.
    pub fn compose_with_nvars(&self, maps: &[Polynomial<T>], out_nvars: usize) -> Polynomial<T> {
        assert_eq!(
            maps.len(),
            self.nvars,
            "Polynomial::compose: need one map per variable"
        );
        for m in maps {
            assert_eq!(
                m.nvars, out_nvars,
                "Polynomial::compose: all maps must share the result's number of variables"
            );
        }
        if self.is_zero() {
            return Self::zero(out_nvars);
        }
        let mut lex: Vec<(&[u32], &T)> =
            self.terms.iter().map(|(m, c)| (m.exponents(), c)).collect();
        lex.sort_unstable_by(|a, b| a.0.cmp(b.0));
        let mut ctx = ComposeCtx {
            maps,
            powers: vec![Vec::new(); maps.len()],
            out_nvars,
        };
        ctx.horner(&lex, 0)
    }

    /// Evaluate at `x` (`x.len() == self.nvars()`).
    ///
    /// # Panics
    /// If `x.len() != self.nvars()`.
    pub fn eval(&self, x: &[T]) -> T {
        assert_eq!(
            x.len(),
            self.nvars,
            "Polynomial::eval: point has the wrong dimension"
        );
        // powers[i][k] = x_i^k for k up to the largest exponent of x_i.
        let mut maxexp = vec![0u32; self.nvars];
        for m in self.terms.keys() {
            for (mx, &e) in maxexp.iter_mut().zip(m.exponents()) {
                *mx = (*mx).max(e);
            }
        }
        let powers: Vec<Vec<T>> = x
            .iter()
            .zip(&maxexp)
            .map(|(xi, &mx)| {
                let mut v = Vec::with_capacity(mx as usize + 1);
                v.push(T::one());
                for k in 1..=mx as usize {
                    let next = v[k - 1].clone() * xi.clone();
                    v.push(next);
                }
                v
            })
            .collect();
        let mut sum = T::zero();
        for (m, c) in &self.terms {
            let mut t = c.clone();
            for (i, &e) in m.exponents().iter().enumerate() {
                if e > 0 {
                    t = t * powers[i][e as usize].clone();
                }
            }
            add_into(&mut sum, t);
        }
        sum
    }

    /// Apply `f` to every coefficient (results that are zero are dropped).
    pub fn map_coeffs<U: Scalar>(&self, f: impl Fn(&T) -> U) -> Polynomial<U> {
        Polynomial {
            nvars: self.nvars,
            terms: self
                .terms
                .iter()
                .map(|(m, c)| (m.clone(), f(c)))
                .filter(|(_, c)| !c.is_zero())
                .collect(),
        }
    }

    /// Keep only terms with degree in `[lo, hi]`.
    pub fn truncate_degrees(&self, lo: u32, hi: u32) -> Self {
        Polynomial {
            nvars: self.nvars,
            terms: self
                .terms
                .iter()
                .filter(|(m, _)| (lo..=hi).contains(&m.degree()))
                .map(|(m, c)| (m.clone(), c.clone()))
                .collect(),
        }
    }
}

/// State of one [`Polynomial::compose_with_nvars`] call.
struct ComposeCtx<'a, T> {
    maps: &'a [Polynomial<T>],
    /// `powers[i][k-1] = maps[i]^k`, filled on demand.
    powers: Vec<Vec<Polynomial<T>>>,
    out_nvars: usize,
}

impl<T: Scalar> ComposeCtx<'_, T> {
    /// `maps[var]^k` for `k >= 1`, computed incrementally and cached.
    fn power(&mut self, var: usize, k: u32) -> &Polynomial<T> {
        let k = k as usize;
        debug_assert!(k >= 1);
        let cache = &mut self.powers[var];
        if cache.is_empty() {
            cache.push(self.maps[var].clone());
        }
        while cache.len() < k {
            let next = cache[cache.len() - 1].mul(&self.maps[var]);
            cache.push(next);
        }
        &cache[k - 1]
    }

    /// Compose the sub-polynomial given by `terms` (sorted lexicographically
    /// by exponent vector, all sharing exponents of variables `< var`; those
    /// exponents are ignored) in the variables `var..`.
    fn horner(&mut self, terms: &[(&[u32], &T)], var: usize) -> Polynomial<T> {
        if var == self.maps.len() {
            debug_assert_eq!(terms.len(), 1);
            return Polynomial::constant(self.out_nvars, terms[0].1.clone());
        }
        // Group by the exponent of `var` (contiguous, ascending).
        let mut groups: Vec<(u32, usize, usize)> = Vec::new();
        let mut start = 0;
        while start < terms.len() {
            let e = terms[start].0[var];
            let mut end = start + 1;
            while end < terms.len() && terms[end].0[var] == e {
                end += 1;
            }
            groups.push((e, start, end));
            start = end;
        }
        // Horner from the highest exponent down.
        let mut acc: Option<Polynomial<T>> = None;
        let mut prev_e = 0;
        for &(e, s, t) in groups.iter().rev() {
            let sub = self.horner(&terms[s..t], var + 1);
            acc = Some(match acc {
                None => sub,
                Some(a) => {
                    let shifted = if a.is_zero() {
                        a
                    } else {
                        a.mul(self.power(var, prev_e - e))
                    };
                    shifted.add(&sub)
                }
            });
            prev_e = e;
        }
        let acc = acc.expect("horner called on a non-empty term list");
        if prev_e > 0 && !acc.is_zero() {
            acc.mul(self.power(var, prev_e))
        } else {
            acc
        }
    }
}

impl<'b, T: Scalar> std::ops::Add<&'b Polynomial<T>> for &Polynomial<T> {
    type Output = Polynomial<T>;
    fn add(self, rhs: &'b Polynomial<T>) -> Polynomial<T> {
        Polynomial::add(self, rhs)
    }
}

impl<'b, T: Scalar> std::ops::Sub<&'b Polynomial<T>> for &Polynomial<T> {
    type Output = Polynomial<T>;
    fn sub(self, rhs: &'b Polynomial<T>) -> Polynomial<T> {
        Polynomial::sub(self, rhs)
    }
}

impl<'b, T: Scalar> std::ops::Mul<&'b Polynomial<T>> for &Polynomial<T> {
    type Output = Polynomial<T>;
    fn mul(self, rhs: &'b Polynomial<T>) -> Polynomial<T> {
        Polynomial::mul(self, rhs)
    }
}

impl<T: Scalar> std::ops::Neg for &Polynomial<T> {
    type Output = Polynomial<T>;
    fn neg(self) -> Polynomial<T> {
        Polynomial::neg(self)
    }
}

/// A coefficient of a polynomial in an `f64` polynomial was NaN or infinite.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
#[error("non-finite coefficient {value} at monomial {monomial}")]
pub struct NonFiniteCoefficient {
    /// The monomial, formatted with [`Monomial`]'s `Display`.
    pub monomial: String,
    /// The offending value.
    pub value: f64,
}

impl Polynomial<f64> {
    /// True iff every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.terms.values().all(|c| c.is_finite())
    }

    /// Largest absolute coefficient (0 for the zero polynomial, NaN if any coefficient is NaN).
    pub fn max_abs_coeff(&self) -> f64 {
        let mut m = 0.0f64;
        for c in self.terms.values() {
            if c.is_nan() {
                return f64::NAN;
            }
            m = m.max(c.abs());
        }
        m
    }

    fn convert_exact(
        &self,
        f: impl Fn(f64) -> Option<BigRational>,
    ) -> Result<Polynomial<BigRational>, NonFiniteCoefficient> {
        let mut terms = BTreeMap::new();
        for (m, &c) in &self.terms {
            let q = f(c).ok_or_else(|| NonFiniteCoefficient {
                monomial: m.to_string(),
                value: c,
            })?;
            if !num_traits::Zero::is_zero(&q) {
                terms.insert(m.clone(), q);
            }
        }
        Ok(Polynomial {
            nvars: self.nvars,
            terms,
        })
    }

    /// Every coefficient rounded to the nearest multiple of 1/denominator
    /// (ties away from zero); error names the first (graded order)
    /// non-finite coefficient's monomial.
    ///
    /// # Panics
    /// If `denominator <= 0`.
    pub fn round_to_denominator(
        &self,
        denominator: &BigInt,
    ) -> Result<Polynomial<BigRational>, NonFiniteCoefficient> {
        self.convert_exact(|c| rational::round_to_denominator(c, denominator))
    }

    /// Exact conversion of each f64 (every finite f64 is a dyadic rational).
    pub fn to_exact(&self) -> Result<Polynomial<BigRational>, NonFiniteCoefficient> {
        self.convert_exact(rational::exact_from_f64)
    }
}

impl Polynomial<BigRational> {
    /// Nearest-f64 conversion of each coefficient (see [`rational::to_f64`]);
    /// coefficients that underflow to 0 are dropped.
    pub fn to_f64(&self) -> Polynomial<f64> {
        self.map_coeffs(rational::to_f64)
    }
}

/// Readable and deterministic, terms in graded order, e.g. `"1/2*x0 + x0^2"`,
/// `"x0 - 3*x1^2"`; `"0"` for the zero polynomial.
impl<T: Scalar + Display> Display for Polynomial<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.terms.is_empty() {
            return f.write_str("0");
        }
        let one = T::one();
        let minus_one = -T::one();
        for (idx, (m, c)) in self.terms.iter().enumerate() {
            let body = if m.is_one() {
                c.to_string()
            } else if *c == one {
                m.to_string()
            } else if *c == minus_one {
                format!("-{m}")
            } else {
                format!("{c}*{m}")
            };
            if idx == 0 {
                f.write_str(&body)?;
            } else if let Some(rest) = body.strip_prefix('-') {
                write!(f, " - {rest}")?;
            } else {
                write!(f, " + {body}")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(n: i64) -> BigRational {
        BigRational::from_integer(n.into())
    }

    #[test]
    fn monomial_order_and_display() {
        let a = Monomial::new(vec![2, 0]);
        let b = Monomial::new(vec![0, 3]);
        let c = Monomial::new(vec![1, 1]);
        assert!(a < b, "lower degree first");
        assert!(c < a, "lex within degree: [1,1] < [2,0]");
        assert_eq!(Monomial::new(vec![2, 1]).to_string(), "x0^2*x1");
        assert_eq!(Monomial::one(3).to_string(), "1");
        assert_eq!(a.mul(&c), Monomial::new(vec![3, 1]));
    }

    #[test]
    fn display_polynomial() {
        let p = Polynomial::from_terms(
            2,
            [
                (Monomial::new(vec![2, 0]), q(1)),
                (Monomial::var(2, 0), BigRational::new(1.into(), 2.into())),
            ],
        );
        assert_eq!(p.to_string(), "1/2*x0 + x0^2");
        let r = Polynomial::from_terms(
            2,
            [
                (Monomial::one(2), q(-2)),
                (Monomial::var(2, 1), q(-1)),
                (Monomial::new(vec![0, 2]), q(-3)),
            ],
        );
        assert_eq!(r.to_string(), "-2 - x1 - 3*x1^2");
        assert_eq!(Polynomial::<f64>::zero(2).to_string(), "0");
    }

    #[test]
    fn compose_skips_and_gaps() {
        // p = 2 + x0^5 * x2 + x0^2, maps of 1 variable
        let p = Polynomial::from_terms(
            3,
            [
                (Monomial::one(3), q(2)),
                (Monomial::new(vec![5, 0, 1]), q(1)),
                (Monomial::new(vec![2, 0, 0]), q(1)),
            ],
        );
        let y = Polynomial::<BigRational>::var(1, 0);
        let one = Polynomial::constant(1, q(1));
        let maps = vec![&y + &one, Polynomial::constant(1, q(7)), y.scale(&q(3))];
        let c = p.compose(&maps);
        for t in -3..=3 {
            let yt = q(t);
            let direct = p.eval(&[q(t + 1), q(7), q(3 * t)]);
            assert_eq!(c.eval(std::slice::from_ref(&yt)), direct);
        }
        assert_eq!(c.degree(), 6);
    }
}
