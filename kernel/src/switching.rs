//! The switching obligations of a certificate: ω, μ, nesting, the chatter bound N̄0, the
//! average dwell time N̄a and the disturbance margin δ — all exact.
//!
//! Justifications: `proofs/s-lemma.md` (the (τ, t) bound on ω), `proofs/mu-omega-ratio.md`
//! (μ = ω/κ), `proofs/dwell-time.md` (N̄0, N̄a, the token bucket and δ).

use crate::limits::Limits;
use crate::psd::check_psd;
use crate::sos::{BasinCertificate, KernelError, check_basin};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

type Q = BigRational;

/// A quadratic `V(z) = (z − center)ᵀ P (z − center)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Quadratic<'a> {
    pub center: &'a [Q],
    pub matrix: &'a [Vec<Q>],
}

/// `t ≥ max{ V_q(z) : V_p(z) ≤ level }` certified by `τ ≥ 0` (S-lemma; `proofs/s-lemma.md`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PairBound {
    /// Index of the primitive whose sublevel set is the constraint.
    pub p: usize,
    /// Index of the primitive whose function is maximised.
    pub q: usize,
    pub t: Q,
    pub tau: Q,
}

/// The external-disturbance margin: rational upper bounds `L_p ≥ λ_max(P_p)` and
/// `s_p ≥ √(λ min(r*, c_p) L_p)`, the claimed δ, and optionally the force budget that spends it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Disturbance {
    pub delta: Q,
    pub lambda_max: Vec<Q>,
    pub sqrt_bound: Vec<Q>,
    pub force: Option<ForceBudget>,
}

/// How δ is spent on a physical force class (`proofs/force-budget.md`): the model maps'
/// stated fit residual `e`, fixed-point shift `h`, and force gain `β(F̄) = g1·F̄ + g2·F̄²` for
/// horizontal pelvis forces with `|F(t)| ≤ F̄` newtons. The kernel checks only the arithmetic
/// `e + h + g1·F̄ + g2·F̄² ≤ δ` (all ≥ 0); `e`, `g1`, `g2` are measured (empirical), and the
/// certificate's `evidence` says how.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ForceBudget {
    /// `e`, the largest fit residual bound over the primitives (state units).
    pub residual: Q,
    /// `h`, the largest fixed-point shift of the fits.
    pub shift: Q,
    /// `g1`, state change per newton of the force bound.
    pub gain: Q,
    /// `g2`, the second-order remainder per newton².
    pub gain2: Q,
    /// `F̄`, newtons.
    pub bound: Q,
}

/// Everything a certificate claims, as exact objects.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SwitchingCertificate {
    pub names: Vec<String>,
    pub primitives: Vec<BasinCertificate>,
    /// λ, a common decay factor (λ_p ≤ λ < 1).
    pub decay: Q,
    pub kappa: Q,
    /// ω ≥ ω_pq(κ) for every ordered pair, with one certificate per pair.
    pub omega: Q,
    pub omega_pairs: Vec<PairBound>,
    /// μ ≥ ω/κ.
    pub mu: Q,
    /// r*: the level at which M(r*) ⊂ ∩_p int B_p is certified.
    pub r_star: Q,
    /// For every ordered pair (p, q): `t < c_q` bounds `V_q` on `M_p(r*)`.
    pub nesting_pairs: Vec<PairBound>,
    /// N̄0, the chatter bound.
    pub n0: u32,
    pub epsilon: Q,
    /// N̄a = na_num / na_den.
    pub na_num: u32,
    pub na_den: u32,
    pub disturbance: Disturbance,
}

/// What the kernel has verified, for reporting in words.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VerifiedClaims {
    pub names: Vec<String>,
    pub levels: Vec<Q>,
    pub decay: Q,
    pub kappa: Q,
    pub omega: Q,
    pub mu: Q,
    pub r_star: Q,
    pub n0: u32,
    pub epsilon: Q,
    pub na_num: u32,
    pub na_den: u32,
    pub delta: Q,
    pub force: Option<ForceBudget>,
}

fn range(context: &str, what: String) -> KernelError {
    KernelError::Range {
        context: context.to_string(),
        what,
    }
}

/// `x^k` by repeated squaring.
pub fn pow(x: &Q, mut k: u32) -> Q {
    let mut base = x.clone();
    let mut acc = Q::one();
    while k > 0 {
        if k & 1 == 1 {
            acc *= &base;
        }
        k >>= 1;
        if k > 0 {
            base = &base * &base;
        }
    }
    acc
}

/// Refuses powers whose result would exceed the bit limit (numerator or denominator).
fn check_power_size(context: &str, x: &Q, k: u32, limits: &Limits) -> Result<(), KernelError> {
    let bits = x.numer().bits().max(x.denom().bits()).max(1);
    if bits.saturating_mul(u64::from(k)) > limits.max_bits.saturating_mul(16) {
        return Err(KernelError::Limit {
            context: context.to_string(),
            what: format!("a power with exponent {k} of a {bits}-bit number"),
        });
    }
    Ok(())
}

fn quad_at(m: &[Vec<Q>], u: &[Q], v: &[Q]) -> Q {
    let mut s = Q::zero();
    for (i, row) in m.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            s += x * &u[i] * &v[j];
        }
    }
    s
}

/// Checks a (τ, t) S-lemma bound: τ ≥ 0 and
/// `[[τP_p − P_q, P_q z_q − τP_p z_p], [·ᵀ, t − τ·level + τ z_pᵀP_p z_p − z_qᵀP_q z_q]] ⪰ 0`.
pub fn check_pair_bound(
    context: &str,
    vp: &Quadratic<'_>,
    vq: &Quadratic<'_>,
    level: &Q,
    bound: &PairBound,
    limits: &Limits,
) -> Result<(), KernelError> {
    limits.check_rational(context, &bound.t)?;
    limits.check_rational(context, &bound.tau)?;
    if bound.tau.is_negative() {
        return Err(range(context, format!("τ = {} is negative", bound.tau)));
    }
    let n = vp.center.len();
    let (pp, pq, zp, zq) = (vp.matrix, vq.matrix, vp.center, vq.center);
    let tau = &bound.tau;
    let mut m = vec![vec![Q::zero(); n + 1]; n + 1];
    for i in 0..n {
        for j in 0..n {
            m[i][j] = tau * &pp[i][j] - &pq[i][j];
        }
        let mut h = Q::zero();
        for j in 0..n {
            h += &pq[i][j] * &zq[j] - tau * &pp[i][j] * &zp[j];
        }
        m[i][n] = h.clone();
        m[n][i] = h;
    }
    m[n][n] = &bound.t - tau * level + tau * quad_at(pp, zp, zp) - quad_at(pq, zq, zq);
    check_psd(&m).map_err(|error| KernelError::Matrix {
        context: context.to_string(),
        error,
    })
}

/// Every ordered pair `(p, q)` exactly once.
fn check_pair_set(context: &str, pairs: &[PairBound], np: usize) -> Result<(), KernelError> {
    let mut seen = vec![false; np * np];
    for b in pairs {
        if b.p >= np || b.q >= np {
            return Err(KernelError::Shape {
                context: context.to_string(),
                what: format!(
                    "pair ({}, {}) names a primitive that does not exist",
                    b.p, b.q
                ),
            });
        }
        if std::mem::replace(&mut seen[b.p * np + b.q], true) {
            return Err(KernelError::Shape {
                context: context.to_string(),
                what: format!("pair ({}, {}) appears twice", b.p, b.q),
            });
        }
    }
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(KernelError::Shape {
            context: context.to_string(),
            what: format!("no certificate for pair ({}, {})", k / np, k % np),
        });
    }
    Ok(())
}

/// Checks every obligation of a switching certificate; see the module documentation.
pub fn check_switching(
    cert: &SwitchingCertificate,
    limits: &Limits,
) -> Result<VerifiedClaims, KernelError> {
    let np = cert.primitives.len();
    if np == 0 || np > limits.max_matrix || cert.names.len() != np {
        return Err(KernelError::Shape {
            context: "primitives".into(),
            what: format!("{np} primitives with {} names", cert.names.len()),
        });
    }
    for (name, x) in [
        ("decay λ", &cert.decay),
        ("κ", &cert.kappa),
        ("ω", &cert.omega),
        ("μ", &cert.mu),
        ("r*", &cert.r_star),
        ("ε", &cert.epsilon),
        ("δ", &cert.disturbance.delta),
    ] {
        limits.check_rational(name, x)?;
    }

    // 1. Every primitive's basin, all of one dimension.
    let n = cert.primitives[0].fixed_point.len();
    for (name, p) in cert.names.iter().zip(&cert.primitives) {
        if p.fixed_point.len() != n {
            return Err(KernelError::Shape {
                context: format!("primitive {name}"),
                what: format!("dimension {} differs from {n}", p.fixed_point.len()),
            });
        }
        check_basin(p, limits).map_err(|e| e.within(&format!("primitive {name}")))?;
    }
    let quads: Vec<Quadratic<'_>> = cert
        .primitives
        .iter()
        .map(|p| Quadratic {
            center: &p.fixed_point,
            matrix: &p.lyapunov,
        })
        .collect();
    let levels: Vec<Q> = cert.primitives.iter().map(|p| p.level.clone()).collect();

    // 2. The common decay λ.
    let lambda = &cert.decay;
    if !lambda.is_positive() || lambda >= &Q::one() {
        return Err(range("decay λ", format!("λ = {lambda} is not in (0, 1)")));
    }
    for (name, p) in cert.names.iter().zip(&cert.primitives) {
        if &p.decay > lambda {
            return Err(range(
                "decay λ",
                format!("λ = {lambda} is below primitive {name}'s λ_p = {}", p.decay),
            ));
        }
    }

    // 3. κ ≤ min c_p.
    if !cert.kappa.is_positive() {
        return Err(range("κ", format!("κ = {} is not positive", cert.kappa)));
    }
    for (name, c) in cert.names.iter().zip(&levels) {
        if &cert.kappa > c {
            return Err(range(
                "κ",
                format!(
                    "κ = {} exceeds the basin level c = {c} of primitive {name}",
                    cert.kappa
                ),
            ));
        }
    }

    // 4. ω ≥ t_pq ≥ ω_pq(κ) for all ordered pairs.
    check_pair_set("ω pairs", &cert.omega_pairs, np)?;
    for b in &cert.omega_pairs {
        let ctx = format!("ω pair ({}, {})", cert.names[b.p], cert.names[b.q]);
        check_pair_bound(&ctx, &quads[b.p], &quads[b.q], &cert.kappa, b, limits)?;
        if b.t > cert.omega {
            return Err(range(
                &ctx,
                format!("ω = {} is below this pair's bound t = {}", cert.omega, b.t),
            ));
        }
    }

    // 5. μ ≥ ω/κ (and so μ ≥ 1, since t_pp ≥ κ).
    if &cert.mu * &cert.kappa < cert.omega {
        return Err(range(
            "μ",
            format!(
                "μ = {} is below ω/κ = {}",
                cert.mu,
                &cert.omega / &cert.kappa
            ),
        ));
    }

    // 6. Nesting: for every ordered (q, p), V_p < c_p on M_q(r*).
    if !cert.r_star.is_positive() {
        return Err(range("r*", format!("r* = {} is not positive", cert.r_star)));
    }
    check_pair_set("nesting pairs", &cert.nesting_pairs, np)?;
    for b in &cert.nesting_pairs {
        let ctx = format!("nesting pair ({}, {})", cert.names[b.p], cert.names[b.q]);
        check_pair_bound(&ctx, &quads[b.p], &quads[b.q], &cert.r_star, b, limits)?;
        if b.t >= levels[b.q] {
            return Err(range(
                &ctx,
                format!(
                    "the bound t = {} on V_{} over M_{}(r*) is not below its basin level c = {}",
                    b.t, cert.names[b.q], cert.names[b.p], levels[b.q]
                ),
            ));
        }
    }

    // 7. ε and N̄a: λ < ε < 1 and (ε/λ)^a ≥ μ^b.
    let eps = &cert.epsilon;
    if eps <= lambda || eps >= &Q::one() {
        return Err(range(
            "ε",
            format!("ε = {eps} is not in (λ, 1) = ({lambda}, 1)"),
        ));
    }
    if cert.na_num == 0 || cert.na_den == 0 {
        return Err(range(
            "N̄a",
            "numerator and denominator must be positive".into(),
        ));
    }
    let ratio = eps / lambda;
    check_power_size("N̄a", &ratio, cert.na_num, limits)?;
    check_power_size("N̄a", &cert.mu, cert.na_den, limits)?;
    if pow(&ratio, cert.na_num) < pow(&cert.mu, cert.na_den) {
        return Err(range(
            "N̄a",
            format!(
                "N̄a = {}/{} is below ln μ / ln(ε/λ): (ε/λ)^{} < μ^{}",
                cert.na_num, cert.na_den, cert.na_num, cert.na_den
            ),
        ));
    }

    // 8. N̄0 and δ: μ^N̄0 [ω + (ε/λ) ᾱ(δ)/(1 − ε)] ≤ r*, with ᾱ from checked upper bounds.
    // N̄0 = 0 is allowed (with N̄a ≤ 1 it admits every switching signal).
    check_power_size("N̄0", &cert.mu, cert.n0, limits)?;
    let d = &cert.disturbance;
    if d.lambda_max.len() != np || d.sqrt_bound.len() != np {
        return Err(KernelError::Shape {
            context: "disturbance".into(),
            what: format!(
                "{np} primitives but {} / {} bounds",
                d.lambda_max.len(),
                d.sqrt_bound.len()
            ),
        });
    }
    if d.delta.is_negative() {
        return Err(range("δ", format!("δ = {} is negative", d.delta)));
    }
    let mut alpha = Q::zero();
    for (k, name) in cert.names.iter().enumerate() {
        let ctx = format!("disturbance bounds of primitive {name}");
        let l = &d.lambda_max[k];
        let s = &d.sqrt_bound[k];
        limits.check_rational(&ctx, l)?;
        limits.check_rational(&ctx, s)?;
        // L·I − P ⪰ 0 ⇒ L ≥ λ_max(P).
        let p = &cert.primitives[k].lyapunov;
        let m: Vec<Vec<Q>> = p
            .iter()
            .enumerate()
            .map(|(i, row)| {
                row.iter()
                    .enumerate()
                    .map(|(j, x)| if i == j { l - x } else { -x.clone() })
                    .collect()
            })
            .collect();
        check_psd(&m).map_err(|error| KernelError::Matrix {
            context: format!("L·I − P of primitive {name}"),
            error,
        })?;
        // s ≥ 0 and s² ≥ λ·min(r*, c_p)·L ⇒ s ≥ √(λ V_p L) wherever the proof applies the
        // one-step bound (V_p = W ≤ r* there; proofs/dwell-time.md).
        if s.is_negative() {
            return Err(range(
                &ctx,
                format!("s_p = {s} is negative: the obligation s_p ≥ 0 fails"),
            ));
        }
        let reach_level = if cert.r_star < levels[k] {
            &cert.r_star
        } else {
            &levels[k]
        };
        if s * s < lambda * reach_level * l {
            return Err(range(
                &ctx,
                format!(
                    "s_p = {s}: the obligation s_p² ≥ λ·min(r*, c_p)·L_p (s_p ≥ √(λ·min(r*, c_p)·L_p)) fails"
                ),
            ));
        }
        let a = BigRational::from_integer(BigInt::from(2)) * s * &d.delta + l * &d.delta * &d.delta;
        if a > alpha {
            alpha = a;
        }
    }
    let inflation = &ratio * &alpha / (Q::one() - eps);
    let reach = pow(&cert.mu, cert.n0) * (&cert.omega + &inflation);
    if reach > cert.r_star {
        let what = if d.delta.is_zero() {
            format!(
                "N̄0 = {}: μ^N̄0·ω = {} exceeds r* = {}",
                cert.n0, reach, cert.r_star
            )
        } else {
            format!(
                "N̄0 = {}, δ = {}: μ^N̄0·(ω + (ε/λ)·α(δ)/(1−ε)) = {} exceeds r* = {}",
                cert.n0, d.delta, reach, cert.r_star
            )
        };
        return Err(range("N̄0 and δ", what));
    }

    // 9. The force budget, if stated: e + h + g1·F̄ + g2·F̄² ≤ δ (proofs/force-budget.md).
    if let Some(f) = &d.force {
        let ctx = "force budget";
        for (name, x) in [
            ("residual e", &f.residual),
            ("shift h", &f.shift),
            ("gain g1", &f.gain),
            ("gain g2", &f.gain2),
            ("force bound F̄", &f.bound),
        ] {
            limits.check_rational(ctx, x)?;
            if x.is_negative() {
                return Err(range(ctx, format!("{name} = {x} is negative")));
            }
        }
        let spent = &f.residual + &f.shift + &f.gain * &f.bound + &f.gain2 * &f.bound * &f.bound;
        if spent > d.delta {
            return Err(range(
                ctx,
                format!(
                    "e + h + g1·F̄ + g2·F̄² = {spent} exceeds δ = {} (F̄ = {} N)",
                    d.delta, f.bound
                ),
            ));
        }
    }

    Ok(VerifiedClaims {
        names: cert.names.clone(),
        levels,
        decay: lambda.clone(),
        kappa: cert.kappa.clone(),
        omega: cert.omega.clone(),
        mu: cert.mu.clone(),
        r_star: cert.r_star.clone(),
        n0: cert.n0,
        epsilon: eps.clone(),
        na_num: cert.na_num,
        na_den: cert.na_den,
        delta: d.delta.clone(),
        force: d.force.clone(),
    })
}
