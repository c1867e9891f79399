//! Benchmarks of the SoS engine: one basin search (2-D cubic map, quadratic V, bisection,
//! exact check) and the exact check of a 10×10 Gram identity.

#![allow(clippy::needless_range_loop)] // matrix code reads best with indices

use criterion::{Criterion, criterion_group, criterion_main};
use num_rational::BigRational;
use safeswitch::basin::{BasinOptions, ShapeSearch, certify_basin};
use safeswitch::expr::{parse_map, parse_vector};
use safeswitch::poly::graded_basis;
use safeswitch_kernel::{Gram, Limits, Poly, check_sos};
use std::hint::black_box;

fn basin_search(c: &mut Criterion) {
    let (map, z, _) = safeswitch::examples::find("planar-cubic").unwrap();
    let map = parse_map(map).unwrap();
    let z = parse_vector(z).unwrap();
    // the level alone (P from the Lyapunov equation): 21 SDPs
    let options = BasinOptions {
        rel_tol: 1e-5,
        shape: ShapeSearch::Fixed,
        ..BasinOptions::default()
    };
    c.bench_function("basin_search_2d_cubic", |b| {
        b.iter(|| certify_basin(black_box(&map), black_box(&z), &options).unwrap())
    });
    // with the shape search (V–s alternation until the area grows < 1 %)
    let options = BasinOptions {
        rel_tol: 1e-5,
        ..BasinOptions::default()
    };
    c.bench_function("shape_search_2d_cubic", |b| {
        b.iter(|| certify_basin(black_box(&map), black_box(&z), &options).unwrap())
    });
}

fn gram_identity_10(c: &mut Criterion) {
    // Q = L Lᵀ + I with a deterministic rational L (denominators up to 2^20, like rounded
    // SDP output); p = mᵀQm over the 10 monomials of degree ≤ 3 in 2 variables.
    let basis = graded_basis(2, 0, 3);
    assert_eq!(basis.len(), 10);
    let n = basis.len();
    let den = BigRational::from_integer((1i64 << 20).into());
    let l: Vec<Vec<BigRational>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if j <= i {
                        let v = ((i * 7919 + j * 104729) % 2_000_003) as i64 - 1_000_000;
                        BigRational::from_integer(v.into()) / &den
                    } else {
                        BigRational::from_integer(0.into())
                    }
                })
                .collect()
        })
        .collect();
    let mut q = vec![vec![BigRational::from_integer(0.into()); n]; n];
    for i in 0..n {
        for j in 0..n {
            let mut s = if i == j {
                BigRational::from_integer(1.into())
            } else {
                BigRational::from_integer(0.into())
            };
            for (a, b) in l[i].iter().zip(&l[j]) {
                s += a * b;
            }
            q[i][j] = s;
        }
    }
    let exps: Vec<Vec<u32>> = basis.iter().map(|m| m.exponents().to_vec()).collect();
    let mut p = Poly::zero(2);
    for i in 0..n {
        for j in 0..n {
            let e: Vec<u32> = exps[i].iter().zip(&exps[j]).map(|(a, b)| a + b).collect();
            p.add_term(e, q[i][j].clone());
        }
    }
    let gram = Gram {
        basis: exps,
        matrix: q,
    };
    let limits = Limits::default();
    check_sos("bench", &p, &gram, &limits).unwrap();
    c.bench_function("exact_check_gram_10x10", |b| {
        b.iter(|| check_sos("bench", black_box(&p), black_box(&gram), &limits).unwrap())
    });
}

criterion_group!(benches, basin_search, gram_identity_10);
criterion_main!(benches);
