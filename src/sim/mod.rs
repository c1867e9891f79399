//! The simulator: switched runs of a verified certificate's primitives on their true maps, with
//! random ADT-admissible switching signals and disturbances. It is how a user sees a
//! certificate hold — and how we would see it fail (negative controls).
//!
//! For polynomial primitives the true map is the certificate's polynomial itself; the
//! disturbance `d_k` (|d_k| ≤ F·δ) is added to the state after each stride.

pub mod adt;
pub mod rng;
pub mod svg;

use crate::rational::to_f64;
use adt::TokenBucket;
use rng::Rng;
use safeswitch_kernel::switching::pow;
use safeswitch_kernel::{Poly, SwitchingCertificate, VerifiedClaims};

/// A polynomial compiled for fast evaluation: `Σ c·Π x_i^{e_i}`.
#[derive(Clone, Debug)]
struct Compiled {
    terms: Vec<(f64, Vec<u32>)>,
    max_exp: u32,
}

impl Compiled {
    fn new(p: &Poly) -> Self {
        let terms: Vec<(f64, Vec<u32>)> = p.terms().map(|(e, c)| (to_f64(c), e.clone())).collect();
        let max_exp = terms
            .iter()
            .flat_map(|(_, e)| e.iter().copied())
            .max()
            .unwrap_or(0);
        Compiled { terms, max_exp }
    }

    /// `powers[i][k] = x_i^k` must be filled up to `max_exp`.
    fn eval(&self, powers: &[[f64; 17]]) -> f64 {
        self.terms
            .iter()
            .map(|(c, e)| {
                e.iter()
                    .enumerate()
                    .fold(*c, |acc, (i, &k)| acc * powers[i][k as usize])
            })
            .sum()
    }
}

/// The true map a certified primitive stands for (e.g. the biped's stride map, of which the
/// certificate holds a fit).
#[derive(Clone)]
pub struct Truth(pub std::sync::Arc<dyn crate::primitive::Primitive>);

impl std::fmt::Debug for Truth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Truth({})", self.0.name())
    }
}

/// One primitive, in floating point, for simulation.
#[derive(Clone, Debug)]
pub struct SimPrimitive {
    pub name: String,
    map: Vec<Compiled>,
    pub center: Vec<f64>,
    /// Row-major P.
    pub p: Vec<f64>,
    pub level: f64,
    /// When set, strides run on this map instead of the certificate's polynomial; a stride
    /// that fails (the robot fell) gives a NaN state, which counts as an escape.
    pub truth: Option<Truth>,
}

impl SimPrimitive {
    pub fn v(&self, z: &[f64]) -> f64 {
        let n = z.len();
        let mut s = 0.0;
        for (i, (zi, ci)) in z.iter().zip(&self.center).enumerate() {
            let di = zi - ci;
            for (j, (zj, cj)) in z.iter().zip(&self.center).enumerate() {
                s += self.p[i * n + j] * di * (zj - cj);
            }
        }
        s
    }

    /// `∇V(z) = 2P(z − z*)`.
    fn grad(&self, z: &[f64], out: &mut [f64]) {
        let n = z.len();
        for (i, o) in out.iter_mut().enumerate().take(n) {
            *o = (0..n)
                .map(|j| 2.0 * self.p[i * n + j] * (z[j] - self.center[j]))
                .sum();
        }
    }

    /// ρ(z) into `out` (no allocation): the true map when one is attached, else the
    /// certificate's polynomial.
    pub fn step(&self, z: &[f64], out: &mut [f64]) {
        if let Some(Truth(t)) = &self.truth {
            let zero = [0.0f64; 2];
            if t.step(z, &zero[..t.input_dim().min(2)], out).is_err() {
                out.fill(f64::NAN);
            }
            return;
        }
        self.step_polynomial(z, out);
    }

    /// The certificate's polynomial map.
    pub fn step_polynomial(&self, z: &[f64], out: &mut [f64]) {
        let mut powers = [[1.0f64; 17]; 12];
        let maxe = self
            .map
            .iter()
            .map(|m| m.max_exp)
            .max()
            .unwrap_or(0)
            .min(16) as usize;
        for (i, &zi) in z.iter().enumerate() {
            for k in 1..=maxe {
                powers[i][k] = powers[i][k - 1] * zi;
            }
        }
        for (o, m) in out.iter_mut().zip(&self.map) {
            *o = m.eval(&powers[..z.len()]);
        }
    }
}

/// The switched system a certificate describes, with its certified numbers in floating point.
#[derive(Clone, Debug)]
pub struct System {
    pub prims: Vec<SimPrimitive>,
    pub n: usize,
    pub omega: f64,
    pub n0: u32,
    pub na_num: u32,
    pub na_den: u32,
    pub delta: f64,
    /// μ^N̄0 (ω + (ε/λ)·ᾱ(δ)/(1 − ε)): the certified bound on V_σ(k)(z_k) (exact, then rounded up).
    pub bound: f64,
    /// μ^N̄0 ω, the radius of the shaded set of the figure.
    pub reach: f64,
    /// Force profiles on the true maps (biped certificates): `Disturbance::Force` runs use it.
    pub force: Option<ForceModel>,
}

/// Horizontal pelvis force profiles for runs on true maps whose input `w` is a profile of
/// `segments` 2-vectors (the biped's [`crate::primitive::BipedGait`]).
#[derive(Clone, Debug)]
pub struct ForceModel {
    /// |F(t)| ≤ this at every instant, N.
    pub bound: f64,
    pub segments: usize,
    /// Each primitive's impulse response at its fixed point (for adversarial profiles).
    pub responses: Vec<crate::biped::force::ImpulseResponse>,
}

/// How a stride's force profile is drawn (|F_j| ≤ F̄ on every segment).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForceKind {
    /// Each segment uniform in the disk of radius F̄.
    Random,
    /// One random direction per stride, a random sign per segment, full magnitude F̄.
    BangBang,
    /// The bang-bang profile that pushes the predicted next state furthest along the gradient
    /// of the next primitive's V (against the impulse response at the gait's fixed point).
    Adversarial,
}

impl ForceModel {
    fn profile(
        &self,
        kind: ForceKind,
        sys: &System,
        (sigma, new_sigma): (usize, usize),
        z: &[f64],
        rng: &mut Rng,
        w: &mut Vec<f64>,
    ) {
        w.clear();
        let f = self.bound;
        match kind {
            ForceKind::Random => {
                for _ in 0..self.segments {
                    let a = std::f64::consts::TAU * rng.uniform();
                    let r = f * rng.uniform().sqrt();
                    w.extend([r * a.cos(), r * a.sin()]);
                }
            }
            ForceKind::BangBang => {
                let a = std::f64::consts::TAU * rng.uniform();
                let d = [a.cos(), a.sin()];
                for _ in 0..self.segments {
                    let sgn = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                    w.extend([sgn * f * d[0], sgn * f * d[1]]);
                }
            }
            ForceKind::Adversarial => {
                let mut pred = vec![0.0; sys.n];
                sys.prims[sigma].step_polynomial(z, &mut pred);
                let mut grad = vec![0.0; sys.n];
                sys.prims[new_sigma].grad(&pred, &mut grad);
                let g = grad.iter().map(|x| x * x).sum::<f64>().sqrt();
                let u = if g > 0.0 && sys.n == 2 {
                    [grad[0] / g, grad[1] / g]
                } else {
                    let a = std::f64::consts::TAU * rng.uniform();
                    [a.cos(), a.sin()]
                };
                for v in self.responses[sigma].worst_profile(u, f) {
                    w.extend(v);
                }
            }
        }
    }
}

impl System {
    /// Builds the system from a verified certificate (the claims must be the kernel's).
    pub fn new(cert: &SwitchingCertificate, claims: &VerifiedClaims) -> Self {
        let prims: Vec<SimPrimitive> = cert
            .names
            .iter()
            .zip(&cert.primitives)
            .map(|(name, b)| SimPrimitive {
                name: name.clone(),
                map: b.map.iter().map(Compiled::new).collect(),
                center: b.fixed_point.iter().map(to_f64).collect(),
                p: b.lyapunov.iter().flatten().map(to_f64).collect(),
                level: to_f64(&b.level),
                truth: None,
            })
            .collect();
        let d = &cert.disturbance;
        let two = num_rational::BigRational::from_integer(2.into());
        let alpha = d
            .lambda_max
            .iter()
            .zip(&d.sqrt_bound)
            .map(|(l, s)| &two * s * &d.delta + l * &d.delta * &d.delta)
            .max()
            .unwrap_or_default();
        let one = num_rational::BigRational::from_integer(1.into());
        let mu_n0 = pow(&claims.mu, claims.n0);
        let bound = &mu_n0
            * (&claims.omega + &claims.epsilon / &claims.decay * alpha / (&one - &claims.epsilon));
        let reach = &mu_n0 * &claims.omega;
        System {
            n: prims[0].center.len(),
            prims,
            omega: to_f64(&claims.omega),
            n0: claims.n0,
            na_num: claims.na_num,
            na_den: claims.na_den,
            delta: to_f64(&claims.delta),
            bound: to_f64(&bound),
            reach: to_f64(&reach),
            force: None,
        }
    }

    /// Force profiles for the runs (the primitives must have true maps taking profiles).
    pub fn with_force(mut self, force: ForceModel) -> Self {
        self.force = Some(force);
        self
    }

    /// Run the primitives on their true maps (matched by position).
    pub fn with_truths(mut self, truths: Vec<Truth>) -> Self {
        for (p, t) in self.prims.iter_mut().zip(truths) {
            p.truth = Some(t);
        }
        self
    }

    /// A full token bucket of the certified ADT(N̄0, N̄a).
    pub fn bucket(&self) -> TokenBucket {
        TokenBucket::new(self.n0, self.na_num, self.na_den)
    }

    /// `max_p V_p(z)/c_p`: below 1 iff z is in the interior of every basin.
    pub fn basin_ratio(&self, z: &[f64]) -> f64 {
        self.prims
            .iter()
            .map(|p| p.v(z) / p.level)
            .fold(0.0, f64::max)
    }

    fn in_start_set(&self, z: &[f64]) -> bool {
        self.prims.iter().all(|p| p.v(z) <= self.omega)
    }

    /// The point `base_p + frac·t·dir`, where `t` is the largest step along the ray from the
    /// fixed point of primitive `base` with every `V_q ≤ ω` (found by bisection): `frac = 1` is
    /// on the boundary of `∩_q M_q(ω)`. `None` if the fixed point itself is outside.
    pub fn ray_point(&self, base: usize, dir: &[f64], frac: f64) -> Option<Vec<f64>> {
        let c = &self.prims[base].center;
        let at = |t: f64| -> Vec<f64> { c.iter().zip(dir).map(|(b, d)| b + t * d).collect() };
        if !self.in_start_set(&at(0.0)) {
            return None;
        }
        let mut hi = 1e-3;
        while self.in_start_set(&at(hi)) && hi < 1e6 {
            hi *= 2.0;
        }
        let mut lo = 0.0;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.in_start_set(&at(mid)) {
                lo = mid
            } else {
                hi = mid
            }
        }
        Some(at(lo * frac.clamp(0.0, 1.0)))
    }

    /// A random point of `∩_p M_p(ω)`; with probability `boundary`, on its boundary.
    pub fn initial_state(&self, rng: &mut Rng, boundary: f64) -> Vec<f64> {
        loop {
            let base = rng.below(self.prims.len());
            let dir = rng.unit_vector(self.n);
            let frac = if rng.uniform() < boundary {
                1.0
            } else {
                rng.uniform().powf(1.0 / self.n as f64)
            };
            if let Some(z) = self.ray_point(base, &dir, frac) {
                return z;
            }
        }
    }
}

/// How disturbances are drawn, with `|d| ≤ F·δ`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Disturbance {
    None,
    /// Uniform in the ball, independently each stride.
    Random,
    /// One random vector of norm F·δ for the whole run.
    Constant,
    /// Greedy: each stride the `d` (norm F·δ) that maximises the next `V_σ`, along the gradient
    /// of V_σ and refined over a few directions.
    Adversarial,
    /// No additive `d`: a horizontal force profile drives the true map (needs
    /// [`System::with_force`] and true maps; otherwise no disturbance).
    Force(ForceKind),
}

/// How the switching signal is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Switching {
    /// Switch with probability `rate` whenever the token bucket allows.
    Random { rate: f64 },
    /// Switch whenever the token bucket allows (the extreme admissible signals).
    Greedy,
    /// Switch every stride, ignoring the dwell-time constraint (a negative control).
    IgnoreDwell,
}

/// The outcome of one run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunResult {
    pub max_basin_ratio: f64,
    pub max_w: f64,
    pub escaped: bool,
    /// Stride of the first escape.
    pub escape_step: Option<usize>,
    pub switches: usize,
    pub admissible: bool,
}

/// A switching signal `σ(0), …, σ(strides)` over `np` primitives. `Random` and `Greedy`
/// signals satisfy ADT(N̄0, N̄a) by construction (the token bucket); `IgnoreDwell` switches at
/// every stride.
pub fn generate_signal(
    rng: &mut Rng,
    np: usize,
    strides: usize,
    bucket: TokenBucket,
    switching: Switching,
) -> Vec<usize> {
    let mut bucket = bucket;
    let mut sigma = rng.below(np);
    let mut out = Vec::with_capacity(strides + 1);
    out.push(sigma);
    for _ in 0..strides {
        let want = np > 1
            && match switching {
                Switching::Random { rate } => bucket.can_switch() && rng.uniform() < rate,
                Switching::Greedy => bucket.can_switch(),
                Switching::IgnoreDwell => true,
            };
        if want {
            let mut q = rng.below(np - 1);
            if q >= sigma {
                q += 1;
            }
            sigma = q;
        }
        if !bucket.step(want) {
            bucket.step(false);
        }
        out.push(sigma);
    }
    out
}

/// One run along `signal` from `z0` (stride `k` uses `ρ_σ(k)`, then `d_k` is added);
/// `trace` receives every state if given.
pub fn run(
    sys: &System,
    z0: &[f64],
    signal: &[usize],
    disturbance: Disturbance,
    amplitude: f64,
    rng: &mut Rng,
    mut trace: Option<&mut Vec<(usize, Vec<f64>)>>,
) -> RunResult {
    let n = sys.n;
    let mut z = z0.to_vec();
    let mut next = vec![0.0; n];
    let mut grad = vec![0.0; n];
    let mut trial = vec![0.0; n];
    let mut best = vec![0.0; n];
    let mut dir = vec![0.0; n];
    let mut res = RunResult {
        max_basin_ratio: sys.basin_ratio(&z),
        max_w: sys.prims[signal[0]].v(&z),
        admissible: adt::admissible(&adt::switches(signal), sys.n0, sys.na_num, sys.na_den),
        switches: adt::switches(signal).iter().filter(|&&s| s).count(),
        ..RunResult::default()
    };
    let constant: Vec<f64> = rng.unit_vector(n).iter().map(|x| x * amplitude).collect();
    if let Some(t) = trace.as_deref_mut() {
        t.push((signal[0], z.clone()));
    }
    let mut profile = Vec::new();
    for (k, w) in signal.windows(2).enumerate() {
        let (sigma, new_sigma) = (w[0], w[1]);
        match (disturbance, &sys.force, &sys.prims[sigma].truth) {
            (Disturbance::Force(kind), Some(fm), Some(Truth(t))) => {
                fm.profile(kind, sys, (sigma, new_sigma), &z, rng, &mut profile);
                if t.step(&z, &profile, &mut next).is_err() {
                    next.fill(f64::NAN);
                }
            }
            _ => sys.prims[sigma].step(&z, &mut next),
        }
        match disturbance {
            Disturbance::None | Disturbance::Force(_) => {}
            Disturbance::Random => {
                rng.fill_unit_vector(&mut dir);
                let r = amplitude * rng.uniform().powf(1.0 / n as f64);
                for i in 0..n {
                    next[i] += r * dir[i];
                }
            }
            Disturbance::Constant => {
                for i in 0..n {
                    next[i] += constant[i];
                }
            }
            Disturbance::Adversarial => {
                let target = &sys.prims[new_sigma];
                target.grad(&next, &mut grad);
                let g = grad.iter().map(|x| x * x).sum::<f64>().sqrt();
                let mut best_v = f64::MIN;
                for c in 0..9 {
                    if c == 0 && g > 0.0 {
                        for (d, x) in dir.iter_mut().zip(&grad) {
                            *d = x / g;
                        }
                    } else {
                        rng.fill_unit_vector(&mut dir);
                    }
                    for i in 0..n {
                        trial[i] = next[i] + amplitude * dir[i];
                    }
                    let v = target.v(&trial);
                    if v > best_v {
                        best_v = v;
                        best.copy_from_slice(&trial);
                    }
                }
                next.copy_from_slice(&best);
            }
        }
        std::mem::swap(&mut z, &mut next);
        let ratio = sys.basin_ratio(&z);
        res.max_basin_ratio = res.max_basin_ratio.max(ratio);
        res.max_w = res.max_w.max(sys.prims[new_sigma].v(&z));
        if let Some(t) = trace.as_deref_mut() {
            t.push((new_sigma, z.clone()));
        }
        if ratio.is_nan() || ratio >= 1.0 {
            res.escaped = true;
            res.escape_step = Some(k + 1);
            break;
        }
    }
    res
}

/// Settings of a batch of runs.
#[derive(Clone, Debug)]
pub struct BatchSettings {
    pub runs: usize,
    pub strides: usize,
    pub seed: u64,
    /// F: disturbances have |d| ≤ F·δ.
    pub disturbance_factor: f64,
    pub ignore_dwell: bool,
    /// Only one kind of disturbance instead of cycling through all of them.
    pub disturbance: Option<Disturbance>,
    /// Cycle through force profiles (random, bang-bang, adversarial) instead of additive
    /// disturbances (needs [`System::with_force`]).
    pub force_profiles: bool,
}

/// Aggregate statistics of a batch.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BatchReport {
    pub runs: usize,
    pub strides: usize,
    pub escapes: usize,
    pub first_escape: Option<(usize, usize)>,
    pub max_basin_ratio: f64,
    pub max_w: f64,
    pub total_switches: usize,
    pub max_switches_in_a_run: usize,
    pub inadmissible_runs: usize,
    pub greedy_runs: usize,
}

impl BatchReport {
    fn merge(&mut self, index: usize, r: &RunResult, greedy: bool) {
        self.runs += 1;
        if r.escaped {
            self.escapes += 1;
            if self.first_escape.is_none_or(|(i, _)| index < i) {
                self.first_escape = Some((index, r.escape_step.unwrap_or(0)));
            }
        }
        self.max_basin_ratio = self.max_basin_ratio.max(r.max_basin_ratio);
        self.max_w = self.max_w.max(r.max_w);
        self.total_switches += r.switches;
        self.max_switches_in_a_run = self.max_switches_in_a_run.max(r.switches);
        self.inadmissible_runs += usize::from(!r.admissible);
        self.greedy_runs += usize::from(greedy);
    }
}

/// The switching and disturbance of run `i` (deterministic in `i`): a quarter of the runs
/// switch greedily, the rest at a random rate; disturbance kinds cycle.
fn plan(i: usize, rng: &mut Rng, s: &BatchSettings) -> (Switching, Disturbance) {
    let switching = if s.ignore_dwell {
        Switching::IgnoreDwell
    } else if i.is_multiple_of(4) {
        Switching::Greedy
    } else {
        Switching::Random {
            rate: rng.uniform(),
        }
    };
    let disturbance = s
        .disturbance
        .unwrap_or(match (s.disturbance_factor > 0.0, i % 3) {
            _ if s.force_profiles => Disturbance::Force(match i % 3 {
                0 => ForceKind::Random,
                1 => ForceKind::BangBang,
                _ => ForceKind::Adversarial,
            }),
            (false, _) => Disturbance::None,
            (true, 0) => Disturbance::Random,
            (true, 1) => Disturbance::Constant,
            (true, _) => Disturbance::Adversarial,
        });
    (switching, disturbance)
}

/// Runs a batch on all cores; the result does not depend on the number of threads (run `i`
/// uses its own random stream).
pub fn batch(
    sys: &System,
    s: &BatchSettings,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> BatchReport {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(s.runs.max(1));
    let amplitude = s.disturbance_factor * sys.delta;
    let chunk = s.runs.div_ceil(threads);
    let done = std::sync::atomic::AtomicUsize::new(0);
    type Part = (usize, Vec<(usize, RunResult, bool)>);
    let mut parts: Vec<Part> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let done = &done;
                scope.spawn(move || {
                    let mut out = Vec::new();
                    for i in (t * chunk)..((t + 1) * chunk).min(s.runs) {
                        let mut rng = Rng::stream(s.seed, i as u64);
                        let (switching, disturbance) = plan(i, &mut rng, s);
                        let z0 = sys.initial_state(&mut rng, 0.25);
                        let signal = generate_signal(
                            &mut rng,
                            sys.prims.len(),
                            s.strides,
                            sys.bucket(),
                            switching,
                        );
                        let r = run(sys, &z0, &signal, disturbance, amplitude, &mut rng, None);
                        out.push((i, r, switching == Switching::Greedy));
                        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                        if let Some(p) = progress {
                            p(d);
                        }
                    }
                    (t, out)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("simulation thread"))
            .collect()
    });
    parts.sort_by_key(|(t, _)| *t);
    let mut report = BatchReport {
        strides: s.strides,
        ..BatchReport::default()
    };
    for (_, results) in parts {
        for (i, r, greedy) in results {
            report.merge(i, &r, greedy);
        }
    }
    report
}
