//! A recorded expression graph ("tape") of a vector field, evaluated in Taylor mode.
//!
//! [`record`] runs a generic [`IReal`] function once on [`Rec`] handles; every operation
//! appends a node. [`Tape::solution_coefficients`] then computes the Taylor coefficients of
//! the ODE solution `x' = f(x)` order by order, each node's `k`-th coefficient from its
//! arguments' lower ones (the recurrences of [`super::taylor`]): `O(K²)` per node instead of
//! the `O(K³)` of re-evaluating the field on growing series. Nodes that depend on no
//! time-varying input (the model's constants, the step's parameters) are constant in time and
//! carry only their 0-th coefficient. The arithmetic is the same outward-rounded interval
//! arithmetic, so each coefficient encloses the exact one (`proofs/validated-numerics.md`).

#![allow(clippy::needless_range_loop)] // coefficients of several nodes are indexed by order

use super::rbd::{IReal, IScalar};
use super::{Interval, IntervalError};
use std::cell::RefCell;
use std::ops::{Add, Mul, Sub};

#[derive(Clone, Copy, Debug)]
enum Op {
    Input(usize),
    Const(Interval),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    /// `sin a`; its `cos a` is the next node.
    Sin(u32),
    /// `cos a`; its `sin a` is the previous node.
    Cos(u32),
    Tanh(u32),
    Atan(u32),
    Sqrt(u32),
}

thread_local! {
    static TAPE: RefCell<Vec<(Op, bool)>> = const { RefCell::new(Vec::new()) };
}

/// A node of the tape being recorded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rec(u32);

fn push(op: Op, constant: bool) -> Rec {
    TAPE.with(|t| {
        let mut t = t.borrow_mut();
        t.push((op, constant));
        Rec((t.len() - 1) as u32)
    })
}

fn is_const(r: Rec) -> bool {
    TAPE.with(|t| t.borrow()[r.0 as usize].1)
}

fn binary(a: Rec, b: Rec, op: fn(u32, u32) -> Op) -> Rec {
    push(op(a.0, b.0), is_const(a) && is_const(b))
}

fn unary(a: Rec, op: fn(u32) -> Op) -> Rec {
    push(op(a.0), is_const(a))
}

impl Add for Rec {
    type Output = Rec;
    fn add(self, o: Rec) -> Rec {
        binary(self, o, Op::Add)
    }
}

impl Sub for Rec {
    type Output = Rec;
    fn sub(self, o: Rec) -> Rec {
        binary(self, o, Op::Sub)
    }
}

impl Mul for Rec {
    type Output = Rec;
    fn mul(self, o: Rec) -> Rec {
        binary(self, o, Op::Mul)
    }
}

impl IScalar for Rec {
    fn cst(x: f64) -> Self {
        push(Op::Const(Interval::point(x)), true)
    }
    fn sin(self) -> Self {
        let s = unary(self, Op::Sin);
        unary(self, Op::Cos);
        s
    }
    fn cos(self) -> Self {
        unary(self, Op::Sin);
        unary(self, Op::Cos)
    }
}

impl IReal for Rec {
    fn div(self, o: Self) -> Result<Self, IntervalError> {
        Ok(binary(self, o, Op::Div))
    }
    fn tanh(self) -> Self {
        unary(self, Op::Tanh)
    }
    fn atan(self) -> Self {
        unary(self, Op::Atan)
    }
    fn sqrt(self) -> Result<Self, IntervalError> {
        Ok(unary(self, Op::Sqrt))
    }
    /// Unknown while recording: the whole line.
    fn value(self) -> Interval {
        Interval::ENTIRE
    }
    fn from_interval(x: Interval) -> Self {
        push(Op::Const(x), true)
    }
}

/// A recorded field `ℝⁿ → ℝⁿ`.
#[derive(Clone, Debug)]
pub struct Tape {
    nodes: Vec<(Op, bool)>,
    outputs: Vec<u32>,
    dim: usize,
}

/// Record `f` on `dim` inputs; `constant[j]` marks inputs that do not change in time (their
/// field component must be identically zero).
pub fn record<F>(dim: usize, constant: &[bool], f: F) -> Result<Tape, IntervalError>
where
    F: FnOnce(&[Rec]) -> Result<Vec<Rec>, IntervalError>,
{
    TAPE.with(|t| t.borrow_mut().clear());
    let inputs: Vec<Rec> = (0..dim).map(|j| push(Op::Input(j), constant[j])).collect();
    let out = f(&inputs);
    let nodes = TAPE.with(|t| std::mem::take(&mut *t.borrow_mut()));
    let out = out?;
    if out.len() != dim {
        return Err(IntervalError::Dimension("recorded field output".into()));
    }
    Ok(Tape {
        nodes,
        outputs: out.iter().map(|r| r.0).collect(),
        dim,
    })
}

fn k_inv(k: usize) -> Interval {
    Interval::ONE / Interval::point(k as f64)
}

impl Tape {
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The Taylor coefficients `x_0 … x_order` of the solution of `x' = f(x)` through every
    /// point of the box `x0`.
    pub fn solution_coefficients(
        &self,
        x0: &[Interval],
        order: usize,
    ) -> Result<Vec<Vec<Interval>>, IntervalError> {
        self.solution_coefficients_of(x0, order)
    }

    /// [`Tape::solution_coefficients`] over any [`IReal`] coefficient type (e.g. `IDual`:
    /// the derivatives of the coefficients with respect to the initial state).
    pub fn solution_coefficients_of<C: IReal>(
        &self,
        x0: &[C],
        order: usize,
    ) -> Result<Vec<Vec<C>>, IntervalError> {
        // the node-by-order table is large (nodes × orders × a Taylor model of ~0.7 kB): it
        // is kept per thread and type between calls instead of being faulted in afresh
        let mut c: Vec<C> = SCRATCH.with(|s| {
            s.borrow_mut()
                .remove(&std::any::TypeId::of::<C>())
                .and_then(|b| b.downcast::<Vec<C>>().ok())
                .map(|b| *b)
                .unwrap_or_default()
        });
        let out = self.coefficients_into(x0, order, &mut c);
        SCRATCH.with(|s| {
            s.borrow_mut()
                .insert(std::any::TypeId::of::<C>(), Box::new(c));
        });
        out
    }

    fn coefficients_into<C: IReal>(
        &self,
        x0: &[C],
        order: usize,
        c: &mut Vec<C>,
    ) -> Result<Vec<Vec<C>>, IntervalError> {
        let zero = C::cst(0.0);
        let num = |j: usize| C::cst(j as f64);
        let kinv = |k: usize| C::from_interval(k_inv(k));
        if x0.len() != self.dim {
            return Err(IntervalError::Dimension("tape input".into()));
        }
        let l = order + 1;
        let n = self.nodes.len();
        // coefficient k of node i at c[i * l + k]; aux for tanh (p = 1 − t²)
        c.clear();
        c.resize(n * l, zero);
        let mut aux: Vec<C> = Vec::new();
        let mut aux_of = vec![usize::MAX; n];
        for (i, (op, _)) in self.nodes.iter().enumerate() {
            if matches!(op, Op::Tanh(_)) {
                aux_of[i] = aux.len();
                aux.extend(std::iter::repeat_n(zero, l));
            }
        }
        let mut xs: Vec<Vec<C>> = x0.iter().map(|&v| vec![v]).collect();
        for k in 0..l {
            for i in 0..n {
                let (op, constant) = self.nodes[i];
                if constant && k > 0 {
                    continue; // stays 0
                }
                let at = |j: u32, m: usize| c[j as usize * l + m];
                let cj = |j: u32| self.nodes[j as usize].1;
                let v = match op {
                    Op::Input(j) => {
                        if k < xs[j].len() {
                            xs[j][k]
                        } else {
                            zero
                        }
                    }
                    Op::Const(x) => C::from_interval(x),
                    Op::Add(a, b) => at(a, k) + at(b, k),
                    Op::Sub(a, b) => at(a, k) - at(b, k),
                    Op::Mul(a, b) => {
                        if cj(a) {
                            at(a, 0) * at(b, k)
                        } else if cj(b) {
                            at(a, k) * at(b, 0)
                        } else {
                            let (a, b) = (a as usize * l, b as usize * l);
                            C::cauchy(&c[a..=a + k], &c[b..=b + k])
                        }
                    }
                    Op::Div(a, b) => {
                        let mut acc = at(a, k);
                        if !cj(b) && k > 0 {
                            // Σ_{j=1}^{k} b_j r_{k−j}
                            let b = b as usize * l;
                            acc = acc - C::cauchy(&c[b + 1..=b + k], &c[i * l..i * l + k]);
                        }
                        acc.div(at(b, 0))?
                    }
                    Op::Sin(a) => {
                        if k == 0 {
                            IScalar::sin(at(a, 0))
                        } else {
                            // s_k = (1/k) Σ j a_j c_{k−j}, c = node i + 1
                            let mut acc = zero;
                            for j in 1..=k {
                                acc = acc + num(j) * at(a, j) * c[(i + 1) * l + k - j];
                            }
                            acc * kinv(k)
                        }
                    }
                    Op::Cos(a) => {
                        if k == 0 {
                            IScalar::cos(at(a, 0))
                        } else {
                            let mut acc = zero;
                            for j in 1..=k {
                                acc = acc + num(j) * at(a, j) * c[(i - 1) * l + k - j];
                            }
                            zero - acc * kinv(k)
                        }
                    }
                    Op::Tanh(a) => {
                        let p = aux_of[i];
                        let t = if k == 0 {
                            IReal::tanh(at(a, 0))
                        } else {
                            let mut acc = zero;
                            for j in 1..=k {
                                acc = acc + num(j) * at(a, j) * aux[p + k - j];
                            }
                            acc * kinv(k)
                        };
                        c[i * l + k] = t;
                        let own = &c[i * l..=i * l + k];
                        let sq = C::cauchy(own, own);
                        aux[p + k] = if k == 0 { C::cst(1.0) - sq } else { zero - sq };
                        t
                    }
                    Op::Atan(a) => {
                        // r' = a' / (1 + a²): r_k = (1/k) q_{k−1}, q (1 + a²) = a'
                        if k == 0 {
                            IReal::atan(at(a, 0))
                        } else {
                            return Err(IntervalError::Dimension(format!(
                                "atan of a time-varying argument (node {i}) is not supported"
                            )));
                        }
                    }
                    Op::Sqrt(a) => {
                        if k == 0 {
                            IReal::sqrt(at(a, 0))?
                        } else {
                            // Σ_{j=1}^{k−1} r_j r_{k−j}
                            let own = &c[i * l + 1..i * l + k];
                            let acc = at(a, k) - C::cauchy(own, own);
                            acc.div(c[i * l] * C::cst(2.0))?
                        }
                    }
                };
                c[i * l + k] = v;
            }
            if k + 1 < l {
                for (j, x) in xs.iter_mut().enumerate() {
                    let o = self.outputs[j] as usize;
                    x.push(c[o * l + k] * kinv(k + 1));
                }
            }
        }
        Ok((0..l).map(|k| xs.iter().map(|x| x[k]).collect()).collect())
    }
}

thread_local! {
    /// Per-thread scratch tables of [`Tape::solution_coefficients_of`], one per coefficient
    /// type.
    static SCRATCH: std::cell::RefCell<
        std::collections::HashMap<std::any::TypeId, Box<dyn std::any::Any>>,
    > = std::cell::RefCell::new(std::collections::HashMap::new());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interval::taylor::{ITaylor, solution_coefficients};

    /// A field with every operation: the tape and the series type agree coefficient by
    /// coefficient (both enclose the same exact coefficients).
    fn field<T: IReal>(x: &[T]) -> Result<Vec<T>, IntervalError> {
        let a = x[0].sin() * x[1] + x[2].cos();
        let b = (x[0] * x[0] + T::cst(2.0)).sqrt()?;
        let c = (x[1] - T::cst(0.3)).tanh() * x[3];
        let d = a.div(b)?;
        Ok(vec![d + c, x[0] - x[2] * T::cst(0.5), c * d, T::cst(0.0)])
    }

    #[test]
    fn tape_and_series_give_overlapping_coefficients() {
        let x0 = [
            Interval::centered(0.4, 1e-3),
            Interval::point(-0.2),
            Interval::centered(1.1, 1e-4),
            Interval::point(0.7),
        ];
        let tape = record(4, &[false, false, false, true], field).unwrap();
        let a = tape.solution_coefficients(&x0, 8).unwrap();
        let b = solution_coefficients::<10, _>(|s: &[ITaylor<10>]| field(s), &x0, 8).unwrap();
        for k in 0..=8 {
            for j in 0..4 {
                assert!(
                    a[k][j].intersect(b[k][j]).is_some(),
                    "coefficient {k} of x{j}: {:?} vs {:?}",
                    a[k][j],
                    b[k][j]
                );
                let w = a[k][j].width().max(b[k][j].width());
                assert!(
                    (a[k][j].mid() - b[k][j].mid()).abs() <= w + 1e-15,
                    "coefficient {k} of x{j}"
                );
            }
        }
        // the time-constant input has no higher coefficients
        assert!((1..=8).all(|k| a[k][3] == Interval::ZERO));
        // a point start gives narrow coefficients
        let p: Vec<Interval> = x0.iter().map(|v| Interval::point(v.mid())).collect();
        let c = tape.solution_coefficients(&p, 8).unwrap();
        assert!(c.iter().flatten().all(|v| v.width() < 1e-12), "{c:?}");
    }
}
