//! The certify pipeline for a primitive library: basins, then the switching bounds, then the
//! exact certificate (checked by the kernel before it is returned).

use crate::basin::{Basin, BasinError, BasinOptions, ShapeSearch};
use crate::bounds::{
    BoundsError, Lyapunov, certify_pair, lambda_max_bound, omega_float, r_star_float, sqrt_upper,
};
use crate::fit::Cache;
use crate::library::{Kappa, Library, LyapunovMode, SwitchingTarget};
use crate::rational::{simplest_in_interval, simplest_within, to_f64};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use rayon::prelude::*;
use safeswitch_kernel as kernel;
use safeswitch_kernel::switching::pow;
use safeswitch_kernel::{Disturbance, PairBound, SwitchingCertificate, VerifiedClaims};

type Q = BigRational;

#[derive(Debug, thiserror::Error)]
pub enum CertifyError {
    #[error("primitive {primitive}: {source}")]
    Basin {
        primitive: String,
        source: BasinError,
    },
    #[error(transparent)]
    Bounds(#[from] BoundsError),
    #[error("the kernel rejected the assembled certificate (a producer bug): {0}")]
    Kernel(kernel::KernelError),
}

/// Floating-point companions of the exact claims, for the summary (never certified).
#[derive(Clone, Debug)]
pub struct FloatSummary {
    pub omega_exact: f64,
    pub r_star: f64,
    pub n0_real: f64,
    pub na_real: f64,
    pub eigenvalues: Vec<Vec<(f64, f64)>>,
}

#[derive(Clone, Debug)]
pub struct Certified {
    pub certificate: SwitchingCertificate,
    pub claims: VerifiedClaims,
    pub basins: Vec<Basin>,
    pub floats: FloatSummary,
}

fn q_int(k: i64) -> Q {
    Q::from_integer(BigInt::from(k))
}

/// A short rational in `[x(1 − 2r), x(1 − r)]` (strictly below a positive `x`).
fn just_below(x: f64, r: f64) -> Option<Q> {
    simplest_within(x * (1.0 - 1.5 * r), 0.5 * r * x)
}

fn jacobian_eigenvalues(map: &[crate::poly::Polynomial<Q>], z: &[Q]) -> Vec<(f64, f64)> {
    let n = z.len();
    let zf: Vec<f64> = z.iter().map(to_f64).collect();
    let m = nalgebra::DMatrix::from_fn(n, n, |i, j| {
        // ∂ρ_i/∂z_j at z*, by differentiating each monomial.
        let mut s = 0.0;
        for (mono, c) in map[i].terms() {
            let e = mono.exponents();
            if e[j] == 0 {
                continue;
            }
            let mut t = to_f64(c) * f64::from(e[j]);
            for (k, &ek) in e.iter().enumerate() {
                let p = if k == j { ek - 1 } else { ek };
                t *= zf[k].powi(p as i32);
            }
            s += t;
        }
        s
    });
    m.complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect()
}

/// Every primitive's basin, with `common` (if given) as the Lyapunov matrix of those that do not
/// fix their own, and the shape searched or not.
fn basins_with(
    lib: &Library,
    common: Option<&Vec<Vec<Q>>>,
    shape: ShapeSearch,
    cache: Option<&Cache>,
) -> Result<Vec<Basin>, CertifyError> {
    // in parallel; the results are collected in order and the first error (in primitive
    // order) is the one reported, so the outcome does not depend on the schedule
    let results: Vec<Result<Basin, CertifyError>> = lib
        .primitives
        .par_iter()
        .map(|p| {
            let options = BasinOptions {
                decay: p.decay.clone().or_else(|| lib.settings.decay.clone()),
                lyapunov: p.lyapunov.clone().or_else(|| common.cloned()),
                rel_tol: lib.settings.rel_tol,
                within_box: p.within_box.clone(),
                within_ellipse: p.within_ellipse.clone(),
                shape,
                ..BasinOptions::default()
            };
            crate::basin_cache::certify_basin_cached(&p.map, &p.fixed_point, &options, cache)
                .map_err(|source| CertifyError::Basin {
                    primitive: p.name.clone(),
                    source,
                })
        })
        .collect();
    results.into_iter().collect()
}

/// The better of two certifications: larger N̄0, then smaller N̄a, then larger δ.
fn better(a: &Certified, b: &Certified) -> bool {
    let (x, y) = (&a.claims, &b.claims);
    let na = |c: &VerifiedClaims| Q::new(c.na_num.into(), c.na_den.max(1).into());
    (x.n0, std::cmp::Reverse(na(x)), &x.delta) > (y.n0, std::cmp::Reverse(na(y)), &y.delta)
}

/// Certifies a library (see ARCHITECTURE §4), choosing the Lyapunov matrices as its settings
/// say ([`LyapunovMode`]).
pub fn certify_library(lib: &Library) -> Result<Certified, CertifyError> {
    certify_library_cached(lib, None)
}

/// [`certify_library`] with the basin searches through `cache` (see [`crate::basin_cache`]:
/// an entry is used only when the kernel accepts its certificates again, so the result is the
/// same as without the cache).
pub fn certify_library_cached(
    lib: &Library,
    cache: Option<&Cache>,
) -> Result<Certified, CertifyError> {
    let mode = lib.settings.lyapunov;
    if mode == LyapunovMode::Equation {
        return certify_basins(lib, basins_with(lib, None, ShapeSearch::Fixed, cache)?);
    }
    if mode == LyapunovMode::Each {
        return certify_basins(lib, basins_with(lib, None, ShapeSearch::default(), cache)?);
    }
    let (each, equation) = rayon::join(
        || basins_with(lib, None, ShapeSearch::default(), cache),
        || basins_with(lib, None, ShapeSearch::Fixed, cache),
    );
    // one P for all: every primitive's searched and Lyapunov-equation P in turn (whether or
    // not those basins nest as they are), each used for every primitive
    let mut candidates: Vec<Vec<Vec<Q>>> = Vec::new();
    for b in each.iter().chain(equation.iter()).flatten() {
        if !candidates.contains(&b.certificate.lyapunov) {
            candidates.push(b.certificate.lyapunov.clone());
        }
    }
    if candidates.is_empty() {
        // neither search found basins (any basin would be a candidate): say why
        return Err(each
            .err()
            .or(equation.err())
            .expect("no basins without an error"));
    }
    let mut results: Vec<Result<Certified, CertifyError>> = candidates
        .par_iter()
        .map(|p| {
            basins_with(lib, Some(p), ShapeSearch::Fixed, cache)
                .and_then(|b| certify_basins(lib, b))
        })
        .collect();
    if mode == LyapunovMode::Auto {
        results.push(each.and_then(|b| certify_basins(lib, b)));
        results.push(equation.and_then(|b| certify_basins(lib, b)));
    }
    let mut best: Option<Certified> = None;
    let mut first_error = None;
    for r in results {
        match r {
            Ok(c) => {
                if best.as_ref().is_none_or(|b| better(&c, b)) {
                    best = Some(c);
                }
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    best.ok_or_else(|| first_error.expect("at least one candidate was tried"))
}

/// The switching bounds and the exact certificate for the given basins.
#[allow(clippy::needless_range_loop)] // pairs (p, q) index several parallel arrays
pub fn certify_basins(lib: &Library, basins: Vec<Basin>) -> Result<Certified, CertifyError> {
    let np = basins.len();
    if std::env::var_os("SAFESWITCH_DEBUG_BASINS").is_some() {
        for b in &basins {
            eprintln!(
                "basin: P = {:?}, level {}, decay {}",
                b.certificate
                    .lyapunov
                    .iter()
                    .map(|r| r.iter().map(crate::rational::to_f64).collect::<Vec<_>>())
                    .collect::<Vec<_>>(),
                crate::rational::to_f64(&b.certificate.level),
                b.decay()
            );
        }
    }
    let lambda = basins
        .iter()
        .map(|b| b.decay().clone())
        .max()
        .expect("at least one primitive");
    let vs: Vec<Lyapunov> = basins
        .iter()
        .map(|b| {
            Lyapunov::new(
                b.certificate.fixed_point.clone(),
                b.certificate.lyapunov.clone(),
            )
        })
        .collect();
    let levels: Vec<Q> = basins.iter().map(|b| b.level().clone()).collect();
    let levels_f: Vec<f64> = levels.iter().map(to_f64).collect();
    let cmin = levels.iter().min().expect("nonempty").clone();
    let cmin_f = to_f64(&cmin);

    // 2. r* and its nesting certificates.
    let r_float = r_star_float(&vs, &levels_f)?;
    let mut nesting = None;
    for back in [1e-9, 1e-7, 1e-5, 1e-3, 1e-2] {
        let Some(r) = just_below(r_float, back) else {
            continue;
        };
        let mut pairs = Vec::with_capacity(np * np);
        let mut ok = true;
        for p in 0..np {
            for q in 0..np {
                let (b, _) = certify_pair(p, q, &vs, &r)?;
                if b.t >= levels[q] {
                    ok = false;
                }
                pairs.push(b);
            }
        }
        if ok {
            nesting = Some((r, pairs));
            break;
        }
    }
    let (r_star, nesting_pairs) = nesting.ok_or_else(|| BoundsError::Certification {
        what: "the nesting M(r*) ⊂ ∩ int B_p".into(),
        why: "no rational r* just below the float value passed".into(),
    })?;
    let r_star_f = to_f64(&r_star);

    // 3. κ.
    let kappa = match &lib.settings.kappa {
        Kappa::Value(k) => {
            if !k.is_positive() || k > &cmin {
                return Err(BoundsError::KappaOutOfRange {
                    kappa: k.to_string(),
                    min_level: cmin.to_string(),
                }
                .into());
            }
            k.clone()
        }
        Kappa::Auto | Kappa::MaxMargin => {
            auto_kappa(&vs, cmin_f, r_star_f, to_f64(&lambda), &lib.settings)?
        }
    };

    // 4. ω and μ.
    let mut omega_pairs: Vec<PairBound> = Vec::with_capacity(np * np);
    // The secular-equation values come with each certified pair; their maximum is ω(κ).
    let mut omega_exact = 0.0f64;
    for p in 0..np {
        for q in 0..np {
            let (bound, value) = certify_pair(p, q, &vs, &kappa)?;
            omega_exact = omega_exact.max(value);
            omega_pairs.push(bound);
        }
    }
    let omega = omega_pairs
        .iter()
        .map(|b| b.t.clone())
        .max()
        .expect("nonempty");
    let ratio = &omega / &kappa;
    let mu = simplest_in_interval(
        &ratio,
        &(&ratio * (Q::one() + Q::new(1.into(), BigInt::from(10u64.pow(12))))),
    );

    // 5–6. N̄0, ε and N̄a.
    let (n0, epsilon, na_num, na_den, n0_real, na_real) = match lib.settings.switching {
        SwitchingTarget::MaxChatter => {
            chatter_and_dwell(lib, &lambda, &kappa, &omega, &mu, &r_star)?
        }
        SwitchingTarget::EveryStride => every_stride(lib, &lambda, &kappa, &omega, &mu, &r_star)?,
    };
    let eps_over_lambda = &epsilon / &lambda;

    // 7. δ.
    let mut lambda_max = Vec::with_capacity(np);
    let mut sqrt_bound = Vec::with_capacity(np);
    for (v, c) in vs.iter().zip(&levels) {
        let l = lambda_max_bound(v)?;
        // The one-step bound is used where V_p ≤ r* (proofs/dwell-time.md).
        let reach = if &r_star < c { &r_star } else { c };
        sqrt_bound.push(sqrt_upper(&(&lambda * reach * &l)));
        lambda_max.push(l);
    }
    let mu_n0 = pow(&mu, n0);
    let one = Q::one();
    let budget = (&r_star / &mu_n0 - &omega) * (&one - &epsilon) / &eps_over_lambda;
    let alpha_at = |d: &Q| -> Q {
        lambda_max
            .iter()
            .zip(&sqrt_bound)
            .map(|(l, s)| q_int(2) * s * d + l * d * d)
            .max()
            .expect("nonempty")
    };
    let mut delta = Q::zero();
    if budget.is_positive() {
        let bf = to_f64(&budget);
        let df = lambda_max
            .iter()
            .zip(&sqrt_bound)
            .map(|(l, s)| {
                let (l, s) = (to_f64(l), to_f64(s));
                (-s + (s * s + l * bf).sqrt()) / l
            })
            .fold(f64::INFINITY, f64::min);
        let mut back = 1e-9;
        while back < 0.5 {
            if let Some(d) = just_below(df, back)
                && alpha_at(&d) <= budget
            {
                delta = d;
                break;
            }
            back *= 10.0;
        }
    }

    let certificate = SwitchingCertificate {
        names: lib.primitives.iter().map(|p| p.name.clone()).collect(),
        primitives: basins.iter().map(|b| b.certificate.clone()).collect(),
        decay: lambda,
        kappa,
        omega,
        omega_pairs,
        mu,
        r_star,
        nesting_pairs,
        n0,
        epsilon,
        na_num,
        na_den,
        disturbance: Disturbance {
            delta,
            lambda_max,
            sqrt_bound,
            force: None,
        },
    };
    let claims = kernel::check_switching(&certificate, &kernel::Limits::default())
        .map_err(CertifyError::Kernel)?;
    let eigenvalues = lib
        .primitives
        .iter()
        .map(|p| jacobian_eigenvalues(&p.map, &p.fixed_point))
        .collect();
    Ok(Certified {
        certificate,
        claims,
        basins,
        floats: FloatSummary {
            omega_exact,
            r_star: r_star_f,
            n0_real,
            na_real,
            eigenvalues,
        },
    })
}

type SwitchingChoice = (u32, Q, u32, u32, f64, f64);

/// The paper's reading: the largest N̄0 with μ^N̄0·ω ≤ r*, then N̄a from ε.
fn chatter_and_dwell(
    lib: &Library,
    lambda: &Q,
    kappa: &Q,
    omega: &Q,
    mu: &Q,
    r_star: &Q,
) -> Result<SwitchingChoice, CertifyError> {
    let (mu_f, r_star_f) = (to_f64(mu), to_f64(r_star));
    let n0_real = if mu_f > 1.0 {
        (r_star_f / to_f64(omega)).ln() / mu_f.ln()
    } else {
        f64::INFINITY
    };
    let mut n0: u32 = if n0_real.is_finite() {
        n0_real.floor().clamp(0.0, 64.0) as u32
    } else {
        64
    };
    while n0 > 0 && pow(mu, n0) * omega > *r_star {
        n0 -= 1;
    }
    if n0 == 0 {
        return Err(BoundsError::NoChatterBound {
            kappa: kappa.to_string(),
            reach: mu_f * to_f64(omega),
            r_star: r_star_f,
        }
        .into());
    }
    let epsilon = match &lib.settings.epsilon {
        Some(e) => e.clone(),
        None => default_epsilon(lambda),
    };
    if epsilon <= *lambda || epsilon >= Q::one() {
        return Err(BoundsError::EpsilonOutOfRange {
            epsilon: epsilon.to_string(),
            lambda: lambda.to_string(),
        }
        .into());
    }
    let eps_over_lambda = &epsilon / lambda;
    let na_real = mu_f.ln() / to_f64(&eps_over_lambda).ln();
    let b = lib.settings.na_denominator;
    let mut a = (na_real * f64::from(b)).ceil().clamp(1.0, 1e6) as u32;
    while pow(&eps_over_lambda, a) < pow(mu, b) {
        a += 1;
    }
    let g = num_integer::gcd(a, b);
    Ok((n0, epsilon, a / g, b / g, n0_real, na_real))
}

/// Every switching signal: N̄0 = 0, N̄a = 1, ε the shortest rational in [λμ, λμ(1 + 10⁻⁹)]
/// (or the library's ε if it is larger), which needs λμ < 1 and ω < r*.
fn every_stride(
    lib: &Library,
    lambda: &Q,
    kappa: &Q,
    omega: &Q,
    mu: &Q,
    r_star: &Q,
) -> Result<SwitchingChoice, CertifyError> {
    let lm = lambda * mu;
    if lm >= Q::one() || omega >= r_star {
        return Err(BoundsError::NoEveryStride {
            kappa: kappa.to_string(),
            lambda_mu: to_f64(&lm),
            omega: to_f64(omega),
            r_star: to_f64(r_star),
        }
        .into());
    }
    // ε > λ strictly (μ = 1 would give ε = λ).
    let low = if &lm > lambda {
        lm.clone()
    } else {
        lambda + (Q::one() - lambda) / q_int(1_000_000)
    };
    let high = &low + (Q::one() - &low) / q_int(1_000_000_000);
    let mut epsilon = simplest_in_interval(&low, &high);
    if let Some(e) = &lib.settings.epsilon {
        if *e < lm || *e >= Q::one() {
            return Err(BoundsError::EpsilonOutOfRange {
                epsilon: e.to_string(),
                lambda: format!("{lambda} (and every-stride switching needs ε ≥ λμ = {lm})"),
            }
            .into());
        }
        epsilon = e.clone();
    }
    let na_real = to_f64(mu).ln() / to_f64(&(&epsilon / lambda)).ln();
    Ok((0, epsilon, 1, 1, 0.0, na_real))
}

/// ε halfway between λ and 1, as a short rational.
fn default_epsilon(lambda: &Q) -> Q {
    let mid = (lambda + Q::one()) / q_int(2);
    let width = (Q::one() - lambda) / q_int(8);
    simplest_in_interval(&(&mid - &width), &(&mid + &width))
}

/// κ maximising ⌊N̄0⌋ (≥ 1), then minimising N̄a, over a geometric grid of fractions of min c_p.
fn auto_kappa(
    vs: &[Lyapunov],
    cmin: f64,
    r_star: f64,
    lambda: f64,
    settings: &crate::library::Settings,
) -> Result<Q, BoundsError> {
    let eps = settings
        .epsilon
        .as_ref()
        .map(to_f64)
        .unwrap_or(0.5 * (lambda + 1.0));
    let mut best: Option<(u32, f64, f64)> = None;
    let steps = 120;
    for k in 0..=steps {
        let f = 10f64.powf(-6.0 * (1.0 - k as f64 / steps as f64));
        let kappa = cmin * f * (1.0 - 1e-9);
        let omega = omega_float(vs, kappa)?;
        let mu = omega / kappa;
        if settings.switching == SwitchingTarget::MaxChatter && omega * mu >= r_star * (1.0 - 1e-6)
        {
            continue;
        }
        let n0 = if mu > 1.0 + 1e-12 {
            ((r_star / omega).ln() / mu.ln()).floor().min(64.0) as u32
        } else {
            64
        };
        let na = mu.ln() / (eps / lambda).ln();
        if settings.switching == SwitchingTarget::EveryStride {
            // The δ budget (r* − ω)(1 − ε)/(ε/λ) with ε = λμ.
            let lm = lambda * mu;
            if lm >= 1.0 || omega >= r_star {
                continue;
            }
            let score = (r_star - omega) * (1.0 - lm) / mu;
            if best.is_none_or(|(_, s, _)| score > s) {
                best = Some((0, score, kappa));
            }
            continue;
        }
        let better = match (&settings.kappa, best) {
            (_, None) => true,
            (Kappa::MaxMargin, Some((_, slack, _))) => r_star / mu.powi(n0 as i32) - omega > slack,
            (_, Some((bn0, bna, _))) => n0 > bn0 || (n0 == bn0 && na < bna),
        };
        // for MaxMargin the second slot holds the slack
        let score = match settings.kappa {
            Kappa::MaxMargin => r_star / mu.powi(n0 as i32) - omega,
            _ => na,
        };
        if n0 >= 1 && better {
            best = Some((n0, score, kappa));
        }
    }
    let (_, _, kappa) = best.ok_or(BoundsError::NoKappa { r_star })?;
    Ok(simplest_within(kappa * (1.0 - 1e-7), kappa * 1e-7).unwrap_or_else(|| q_int(0)))
}
