//! The force class of the certificate and the gain that spends δ on it.
//!
//! The class: horizontal forces `F(t)` at the pelvis point with `|F(t)| ≤ F̄` newtons at every
//! instant of the stride — any profile (the leader's impedance force is one member). Its
//! effect on the stride map is bounded by the measured gain `β(F̄) = g1·F̄ + g2·F̄²`:
//!
//! * `g1`, the linear part: the stride is cut into `K` time segments of equal length (the
//!   last one runs to the end of the stride); `G_j = ∂ρ/∂F_j` (a 2×2 block per segment, by
//!   central differences) is the discretised force-to-z impulse response, and
//!   `sup_{|F_j| ≤ 1} |Σ_j G_j F_j| ≤ Σ_j ‖G_j‖₂`. The worst profile against the linear
//!   response is bang-bang: `F_j = F̄·G_jᵀu/|G_jᵀu|` for the worst output direction `u`.
//!   `g1` is the largest `Σ_j ‖G_j‖₂` over sampled states.
//! * `g2`, a second-order remainder: the worst bang-bang profiles, random bang-bang profiles
//!   and a profile that pushes forward on the first step and back on the second are run on
//!   the true maps at the probe force; `g2 = max (|Δz| − g1·F̄)⁺ / F̄²`.
//!
//! All of it is EMPIRICAL (finite differences at sampled states, a discretised profile);
//! the kernel checks only the arithmetic `e + h + β(F̄) ≤ δ`.

use super::dynamics::ExternalForce;
use super::model::Biped;
use super::stride::GaitSteps;
use super::stride::{StepOptions, stride};
use crate::fit::{Cache, sample_cached};
use crate::sim::rng::Rng;
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;

/// Segments per stride of the discretised impulse response.
pub const SEGMENTS: usize = 32;
/// The central-difference probe of the impulse response, N.
pub const PROBE_STEP: f64 = 1.0;

/// A piecewise-constant horizontal force (world frame): `values[j]` on
/// `[j·dt, (j+1)·dt)` of the stride's time, the last value from then on.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentForce {
    dt: f64,
    values: Vec<[f64; 2]>,
}

impl SegmentForce {
    pub fn new(dt: f64, values: Vec<[f64; 2]>) -> Result<Self, String> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!(
                "the segment length {dt} s is not a positive number"
            ));
        }
        if values.is_empty() {
            return Err("a force profile needs at least one segment".into());
        }
        if let Some(j) = values
            .iter()
            .position(|v| !(v[0].is_finite() && v[1].is_finite()))
        {
            return Err(format!("segment {j} of the force profile is not finite"));
        }
        Ok(SegmentForce { dt, values })
    }

    /// `|F(t)|` at its largest, N.
    pub fn peak(&self) -> f64 {
        self.values
            .iter()
            .map(|v| v[0].hypot(v[1]))
            .fold(0.0, f64::max)
    }

    pub fn values(&self) -> &[[f64; 2]] {
        &self.values
    }

    pub fn dt(&self) -> f64 {
        self.dt
    }
}

impl SegmentForce {
    /// The start of segment `j`, `j·dt` (the one float every lookup and breakpoint uses).
    fn start(&self, j: usize) -> f64 {
        j as f64 * self.dt
    }

    /// The segment holding `t`: the largest `j` with `start(j) ≤ t` (0 before the first, the
    /// last one after the end).
    pub fn segment(&self, t: f64) -> usize {
        let last = self.values.len() - 1;
        if t.is_nan() || t <= 0.0 {
            return 0;
        }
        let mut j = ((t / self.dt) as usize).min(last);
        // the quotient may be off by one near a boundary
        if j > 0 && self.start(j) > t {
            j -= 1;
        } else if j < last && self.start(j + 1) <= t {
            j += 1;
        }
        j
    }
}

impl ExternalForce for SegmentForce {
    fn force(&self, t: f64, _p: &Vector3<f64>, _v: &Vector3<f64>) -> [f64; 2] {
        self.values[self.segment(t)]
    }
    fn is_zero(&self) -> bool {
        self.values.iter().all(|v| *v == [0.0, 0.0])
    }
    fn next_switch(&self, t: f64) -> Option<f64> {
        let j = self.segment(t) + 1;
        (j < self.values.len())
            .then(|| self.start(j))
            .filter(|&s| s > t)
    }
}

/// The discretised force-to-z impulse response at one state: `blocks[j][i][a] = ∂z⁺_i/∂F_{j,a}`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImpulseResponse {
    pub dt: f64,
    pub blocks: Vec<[[f64; 2]; 2]>,
}

fn spectral_norm(g: &[[f64; 2]; 2]) -> f64 {
    // largest singular value of a 2×2 matrix
    let (a, b, c, d) = (g[0][0], g[0][1], g[1][0], g[1][1]);
    let s = a * a + b * b + c * c + d * d;
    let det = a * d - b * c;
    let disc = (s * s - 4.0 * det * det).max(0.0).sqrt();
    ((s + disc) / 2.0).sqrt()
}

impl ImpulseResponse {
    /// `Σ_j ‖G_j‖₂`: |Δz| ≤ this × F̄ for every discretised profile with |F_j| ≤ F̄ (linearly).
    pub fn bound(&self) -> f64 {
        self.blocks.iter().map(spectral_norm).sum()
    }

    /// `max_u Σ_j |G_jᵀu|` over unit output directions (720 of them) and the direction.
    pub fn worst(&self) -> (f64, [f64; 2]) {
        let mut best = (0.0, [1.0, 0.0]);
        for k in 0..720 {
            let a = std::f64::consts::PI * k as f64 / 360.0;
            let u = [a.cos(), a.sin()];
            let v: f64 = self
                .blocks
                .iter()
                .map(|g| {
                    let x = g[0][0] * u[0] + g[1][0] * u[1];
                    let y = g[0][1] * u[0] + g[1][1] * u[1];
                    x.hypot(y)
                })
                .sum();
            if v > best.0 {
                best = (v, u);
            }
        }
        best
    }

    /// The bang-bang profile `F_j = F̄·G_jᵀu/|G_jᵀu|` that pushes z furthest along `u`.
    pub fn worst_profile(&self, u: [f64; 2], fbar: f64) -> Vec<[f64; 2]> {
        self.blocks
            .iter()
            .map(|g| {
                let x = g[0][0] * u[0] + g[1][0] * u[1];
                let y = g[0][1] * u[0] + g[1][1] * u[1];
                let n = x.hypot(y);
                if n > 0.0 {
                    [fbar * x / n, fbar * y / n]
                } else {
                    [0.0, 0.0]
                }
            })
            .collect()
    }

    /// The linear prediction `Σ_j G_j F_j`.
    pub fn response(&self, values: &[[f64; 2]]) -> [f64; 2] {
        let mut out = [0.0; 2];
        for (g, f) in self.blocks.iter().zip(values) {
            for (i, o) in out.iter_mut().enumerate() {
                *o += g[i][0] * f[0] + g[i][1] * f[1];
            }
        }
        out
    }
}

/// One stride of `steps` from `z` under the profile `values` (segments of `dt`).
pub fn stride_under(
    biped: &Biped,
    steps: &GaitSteps,
    z: [f64; 2],
    dt: f64,
    values: Vec<[f64; 2]>,
    opts: &StepOptions,
) -> Result<[f64; 2], String> {
    let f = SegmentForce::new(dt, values)?;
    stride(biped, steps, z, &f, opts)
        .map(|r| r.z)
        .map_err(|e| e.to_string())
}

/// Where force experiments are cached: the sample cache and a prefix naming the true map
/// (model hash and gait), to which the state, segment length and profiles are added.
#[derive(Clone, Copy)]
pub struct ExperimentCache<'a> {
    pub cache: &'a Cache,
    pub prefix: &'a str,
}

/// One stride from `z` under each profile (in parallel, through the sample cache when given:
/// the experiment index stands in the sample's point).
pub fn run_profiles(
    biped: &Biped,
    steps: &GaitSteps,
    z: [f64; 2],
    dt: f64,
    profiles: &[Vec<[f64; 2]>],
    opts: &StepOptions,
    cache: Option<ExperimentCache<'_>>,
) -> Vec<Result<[f64; 2], String>> {
    let points: Vec<[f64; 2]> = (0..profiles.len()).map(|k| [k as f64, 0.0]).collect();
    let map =
        |p: [f64; 2]| stride_under(biped, steps, z, dt, profiles[p[0] as usize].clone(), opts);
    match cache {
        None => points.par_iter().map(|&p| map(p)).collect(),
        Some(c) => {
            let mut bits: Vec<u8> = Vec::with_capacity(16 * profiles.len() * SEGMENTS + 32);
            for x in [z[0], z[1], dt] {
                bits.extend(x.to_bits().to_le_bytes());
            }
            for v in profiles {
                bits.extend((v.len() as u64).to_le_bytes());
                for f in v {
                    bits.extend(f[0].to_bits().to_le_bytes());
                    bits.extend(f[1].to_bits().to_le_bytes());
                }
            }
            let key = Cache::key(&[
                b"safeswitch force experiments v1",
                c.prefix.as_bytes(),
                &bits,
            ]);
            let (samples, _) =
                sample_cached(&map, &points, Some(c.cache), &key, "force experiments");
            samples.into_iter().map(|s| s.value).collect()
        }
    }
}

/// The impulse response at `z` with `segments` segments of `dt` (central differences of
/// ±`h` newtons on one segment and one axis at a time; 4·segments strides, in parallel).
pub fn impulse_response(
    biped: &Biped,
    steps: &GaitSteps,
    z: [f64; 2],
    segments: usize,
    dt: f64,
    h: f64,
    opts: &StepOptions,
) -> Result<ImpulseResponse, String> {
    impulse_response_cached(biped, steps, z, segments, dt, h, opts, None)
}

/// [`impulse_response`] through the sample cache.
#[allow(clippy::too_many_arguments)]
pub fn impulse_response_cached(
    biped: &Biped,
    steps: &GaitSteps,
    z: [f64; 2],
    segments: usize,
    dt: f64,
    h: f64,
    opts: &StepOptions,
    cache: Option<ExperimentCache<'_>>,
) -> Result<ImpulseResponse, String> {
    let profiles: Vec<Vec<[f64; 2]>> = (0..segments * 4)
        .map(|k| {
            let (j, axis, sign) = (k / 4, (k / 2) % 2, if k % 2 == 0 { 1.0 } else { -1.0 });
            let mut values = vec![[0.0; 2]; segments];
            values[j][axis] = sign * h;
            values
        })
        .collect();
    let runs = run_profiles(biped, steps, z, dt, &profiles, opts, cache);
    let mut blocks = vec![[[0.0; 2]; 2]; segments];
    for j in 0..segments {
        for axis in 0..2 {
            let plus = runs[4 * j + 2 * axis]
                .as_ref()
                .map_err(|e| format!("the stride under a {h} N probe on segment {j} fell: {e}"))?;
            let minus = runs[4 * j + 2 * axis + 1]
                .as_ref()
                .map_err(|e| format!("the stride under a −{h} N probe on segment {j} fell: {e}"))?;
            for i in 0..2 {
                blocks[j][i][axis] = (plus[i] - minus[i]) / (2.0 * h);
            }
        }
    }
    Ok(ImpulseResponse { dt, blocks })
}

/// What the gain measurement found at one state.
#[derive(Clone, Debug, Serialize)]
pub struct GainAtState {
    pub z: [f64; 2],
    /// `Σ_j ‖G_j‖₂`, (rad/s) per N.
    pub bound: f64,
    /// `max_u Σ_j |G_jᵀu|` (the worst linear response), (rad/s) per N.
    pub worst_linear: f64,
    /// The largest |ρ(z, F) − ρ(z, 0)| over the profiles run at the probe force.
    pub measured: f64,
    /// Which profile gave it.
    pub measured_by: String,
    /// `(measured − bound·F̄)⁺ / F̄²`.
    pub remainder: f64,
}

/// The measured force gain of one gait.
#[derive(Clone, Debug, Serialize)]
pub struct ForceGain {
    pub method: String,
    pub segments: usize,
    pub segment_time: f64,
    /// The force of the profile runs (and the largest F̄ the gain is stated for), N.
    pub probe: f64,
    /// `g1 = max_z Σ_j ‖G_j‖₂`.
    pub gain: f64,
    /// `g2 = max_z (measured − g1·F̄)⁺/F̄²`.
    pub gain2: f64,
    /// `Σ_j ‖G_j‖₂` at z* with twice the segments: the discretisation's convergence.
    pub bound_refined: f64,
    pub bound_at_fixed_point: f64,
    pub states: Vec<GainAtState>,
}

/// The profiles run at the probe force from each state: the worst bang-bang along ±u, four
/// random bang-bang profiles, and forward-then-back.
fn probe_profiles(g: &ImpulseResponse, probe: f64, rng: &mut Rng) -> Vec<(String, Vec<[f64; 2]>)> {
    let (_, u) = g.worst();
    let k = g.blocks.len();
    let mut out = vec![
        (
            "worst bang-bang (+u)".to_string(),
            g.worst_profile(u, probe),
        ),
        (
            "worst bang-bang (−u)".to_string(),
            g.worst_profile([-u[0], -u[1]], probe),
        ),
    ];
    for r in 0..4 {
        let values = (0..k)
            .map(|_| {
                let a = std::f64::consts::TAU * rng.uniform();
                [probe * a.cos(), probe * a.sin()]
            })
            .collect();
        out.push((format!("random bang-bang #{r}"), values));
    }
    out.push((
        "forward on the first step, back on the second".to_string(),
        (0..k)
            .map(|j| {
                if j < k / 2 {
                    [probe, 0.0]
                } else {
                    [-probe, 0.0]
                }
            })
            .collect(),
    ));
    out
}

/// Measures `g1`, `g2` over `states` (the fixed point first) for one gait (every stride
/// through the sample cache when given).
pub fn force_gain(
    biped: &Biped,
    steps: &GaitSteps,
    states: &[[f64; 2]],
    stride_time: f64,
    probe: f64,
    opts: &StepOptions,
    cache: Option<ExperimentCache<'_>>,
) -> Result<ForceGain, String> {
    let dt = stride_time / SEGMENTS as f64;
    let mut rng = Rng::new(0x5afe_f0ce);
    let mut at = Vec::with_capacity(states.len());
    let mut refined = (0.0, 0.0);
    for (s, &z) in states.iter().enumerate() {
        let free = stride_under(biped, steps, z, dt, vec![[0.0; 2]], opts)
            .map_err(|e| format!("the unforced stride from z = {z:?} fell: {e}"))?;
        let g = impulse_response_cached(biped, steps, z, SEGMENTS, dt, PROBE_STEP, opts, cache)?;
        if s == 0 {
            let fine = impulse_response_cached(
                biped,
                steps,
                z,
                2 * SEGMENTS,
                dt / 2.0,
                PROBE_STEP,
                opts,
                cache,
            )?;
            refined = (g.bound(), fine.bound());
        }
        let bound = g.bound();
        let profiles = probe_profiles(&g, probe, &mut rng);
        let values: Vec<Vec<[f64; 2]>> = profiles.iter().map(|(_, v)| v.clone()).collect();
        let shifts: Vec<Result<f64, String>> =
            run_profiles(biped, steps, z, dt, &values, opts, cache)
                .into_iter()
                .map(|r| r.map(|r| (r[0] - free[0]).hypot(r[1] - free[1])))
                .collect();
        let mut measured = (0.0, String::new());
        for ((name, _), d) in profiles.iter().zip(shifts) {
            let d = d.map_err(|e| format!("the stride from z = {z:?} under {name} fell: {e}"))?;
            if d > measured.0 {
                measured = (d, name.clone());
            }
        }
        at.push(GainAtState {
            z,
            bound,
            worst_linear: g.worst().0,
            measured: measured.0,
            measured_by: measured.1,
            remainder: (measured.0 - bound * probe).max(0.0) / (probe * probe),
        });
    }
    let gain = at.iter().map(|a| a.bound).fold(0.0, f64::max);
    let gain2 = at
        .iter()
        .map(|a| (a.measured - gain * probe).max(0.0) / (probe * probe))
        .fold(0.0, f64::max);
    Ok(ForceGain {
        method: format!(
            "EMPIRICAL: impulse response by central differences (±{PROBE_STEP} N on one of \
             {SEGMENTS} equal time segments of the stride and one axis at a time); \
             g1 = max over the sampled states of Σ_j ‖G_j‖₂ (the linear bound for every profile \
             with |F(t)| ≤ F̄ that is constant on the segments); g2 from the worst and random \
             bang-bang profiles and a forward-then-back profile at the probe force run on the \
             true maps; valid for F̄ up to the probe"
        ),
        segments: SEGMENTS,
        segment_time: dt,
        probe,
        gain,
        gain2,
        bound_at_fixed_point: refined.0,
        bound_refined: refined.1,
        states: at,
    })
}
