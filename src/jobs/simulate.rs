//! `safeswitch simulate`: verify a certificate, then run the switched system on its TRUE maps
//! (random admissible switching, disturbances or force profiles), or, on a biped certificate,
//! the paper's leader experiment ([`super::leader`]).

use super::verify::{VerifyOptions, open};
use super::{Progress, Report, fmt_seconds};
use crate::io::{shown, shown_path};
use crate::sim::{self, BatchSettings, Disturbance, Switching};
use anyhow::{Context, bail};
use safeswitch_kernel as kernel;
use serde::Serialize;
use serde_json::json;
use std::fmt;
use std::path::PathBuf;

/// Options of `simulate`.
#[derive(clap::Args, Clone, Debug)]
pub struct SimulateOptions {
    /// The signed certificate to simulate (from `certify`); it is verified first, as by `verify`.
    #[arg(long)]
    pub cert: PathBuf,
    /// Trusted public key; default: the .pub beside the certificate (as `verify`).
    #[arg(long)]
    pub pubkey: Option<PathBuf>,
    /// Number of runs (each: a random initial state, switching signal and disturbance).
    /// Default: 10000 for a polynomial library; 200 for a biped certificate (true maps).
    #[arg(long, value_parser = super::parse::positive_count, allow_negative_numbers = true)]
    pub runs: Option<usize>,
    /// Strides per run. Default: 200 for a polynomial library; 20 for a biped certificate
    /// (24 with --leader).
    #[arg(long, value_parser = super::parse::positive_count, allow_negative_numbers = true)]
    pub strides: Option<usize>,
    /// Seed of the random streams (run i draws from stream i, so results do not depend on the
    /// number of threads).
    #[arg(long, default_value_t = 1, value_parser = super::parse::seed_value, allow_negative_numbers = true)]
    pub seed: u64,
    /// F: disturbances |d| ≤ F·δ. Inside the certificate: F ≤ 1 for exact maps; for a biped
    /// certificate (true maps within e_p of the fits, empirically) F ≤ 1 − e_p/δ, the default.
    #[arg(long, value_name = "F", value_parser = super::parse::disturbance_factor, allow_negative_numbers = true)]
    pub disturbance: Option<f64>,
    /// Only this kind of disturbance (default: all, in turn).
    #[arg(long, value_parser = ["random", "constant", "adversarial", "all"])]
    pub disturbance_kind: Option<String>,
    /// For a biped certificate: instead of additive disturbances, drive the true maps with
    /// horizontal pelvis force profiles with |F(t)| ≤ F newtons at every instant (inside the
    /// certificate when F ≤ its force bound F̄).
    #[arg(long, value_name = "NEWTONS", value_parser = super::parse::force_newtons, conflicts_with_all = ["disturbance", "disturbance_kind", "leader"])]
    pub force: Option<f64>,
    /// Only this kind of force profile (default: all, in turn).
    #[arg(long, requires = "force", value_parser = ["random", "bang-bang", "adversarial", "all"])]
    pub force_kind: Option<String>,
    /// Switch at every stride regardless of the dwell-time bound (a negative control).
    #[arg(long)]
    pub ignore_dwell: bool,
    /// Write the report as JSON (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a figure like the paper's Fig. 4 (2-D states).
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// For a biped certificate: integrate the 18-state full-order closed loop instead of the
    /// zero dynamics.
    #[arg(long)]
    pub full_order: bool,
    /// For a biped certificate: the paper's leader experiment instead of random runs —
    /// `straight` (the leader walks straight at the gait speed) or `curve`. Prints the drift
    /// with G1 alone against the switching supervisor (the paper's Φ rule gated by the
    /// certificate's dwell time) and writes the figures under --figures.
    #[arg(long, value_parser = ["straight", "curve"])]
    pub leader: Option<String>,
    /// Directory for the leader experiment's figures (path, switching signal, z on the basins).
    #[arg(long, default_value = "figures")]
    pub figures: PathBuf,
    /// Leader impedance gains K,N (N/m, N·s/m); default 0.3,0.3 (peak force below 1 N: the
    /// gaits' basins are small). Only with --leader.
    #[arg(long, requires = "leader", allow_hyphen_values = true)]
    pub leader_gains: Option<String>,
}

impl SimulateOptions {
    /// The defaults of the CLI, on the certificate `cert`.
    pub fn new(cert: impl Into<PathBuf>) -> Self {
        SimulateOptions {
            cert: cert.into(),
            pubkey: None,
            runs: None,
            strides: None,
            seed: 1,
            disturbance: None,
            disturbance_kind: None,
            force: None,
            force_kind: None,
            ignore_dwell: false,
            out: None,
            svg: None,
            full_order: false,
            leader: None,
            figures: PathBuf::from("figures"),
            leader_gains: None,
        }
    }
}

/// What `simulate` found: random runs, or the leader experiment.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "experiment", rename_all = "kebab-case")]
pub enum SimulateReport {
    Runs(RunsReport),
    Leader(super::leader::LeaderReport),
}

/// A batch of random admissible runs.
#[derive(Clone, Debug, Serialize)]
pub struct RunsReport {
    pub certificate: PathBuf,
    /// The key id the certificate was verified with.
    pub key_id: String,
    /// A biped certificate: the strides ran on the true maps.
    pub biped: bool,
    /// "zero dynamics" or "full order" (biped certificates), else none.
    pub true_maps: Option<String>,
    pub runs: usize,
    pub strides: usize,
    pub seed: u64,
    /// F of |d| ≤ F·δ (0 with force profiles).
    pub disturbance_factor: f64,
    /// Only this disturbance kind (none: all in turn).
    pub disturbance_kind: Option<String>,
    /// Force profiles |F(t)| ≤ this many newtons, instead of disturbances.
    pub force: Option<f64>,
    /// The certificate's force bound F̄, N.
    pub force_bound: Option<f64>,
    pub delta: f64,
    pub ignore_dwell: bool,
    /// Whether the runs are inside what the certificate covers (an escape then means the
    /// certificate is wrong).
    pub inside_certificate: bool,
    /// The estimate said before the runs.
    pub estimated_seconds: f64,
    pub seconds_per_stride: f64,
    pub threads: usize,
    pub escapes: usize,
    pub first_escape: Option<Escape>,
    /// Largest max_p Vp(z)/cp (must stay < 1).
    pub max_basin_ratio: f64,
    /// Largest Vσ(k)(z_k).
    pub max_w: f64,
    /// μ^N̄0·(ω + (ε/λ)α(δ)/(1−ε)).
    pub certified_bound: f64,
    pub total_switches: usize,
    pub max_switches_in_a_run: usize,
    pub greedy_runs: usize,
    pub inadmissible_runs: usize,
    pub seconds: f64,
    /// The figure: written here (`--svg`), or `skipped` when the state is not 2-D.
    pub svg: Option<PathBuf>,
    pub svg_skipped: bool,
    /// The `--out` report's file.
    pub report_file: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, Serialize, PartialEq, Eq)]
pub struct Escape {
    pub run: usize,
    pub stride: usize,
}

/// F as given, or to 4 significant digits when it came out of arithmetic.
fn shown_factor(f: f64) -> String {
    let short = format!("{f:.4}");
    if short.parse::<f64>() == Ok(f) {
        format!("{f}")
    } else {
        short
    }
}

/// Verifies the certificate, then runs the experiment `options` asks for.
pub fn simulate(
    options: &SimulateOptions,
    progress: &dyn Progress,
) -> anyhow::Result<SimulateReport> {
    super::check_outputs(options.out.iter().chain(&options.svg).map(PathBuf::as_path))?;
    let kind = match options.disturbance_kind.as_deref() {
        None | Some("all") => None,
        Some("random") => Some(Disturbance::Random),
        Some("constant") => Some(Disturbance::Constant),
        Some("adversarial") => Some(Disturbance::Adversarial),
        Some(other) => bail!("--disturbance-kind {other:?}: not a disturbance kind"),
    };
    let opened = open(
        &VerifyOptions {
            cert: options.cert.clone(),
            pubkey: options.pubkey.clone(),
            ..VerifyOptions::default()
        },
        progress,
    )?;
    progress.line(&format!("VERIFIED (key id {})", opened.key_id));
    let v = &opened.verified;
    let mut sys = sim::System::new(&v.certificate, &v.claims);
    let is_biped = v.info.model["kind"]
        .as_str()
        .is_some_and(|k| k.contains("biped"));
    let true_maps = if options.full_order {
        "18-state full-order closed loop"
    } else {
        "zero dynamics"
    };
    if is_biped {
        sys = sys.with_truths(biped_truths(v, options.full_order)?);
        progress.line(&format!(
            "biped certificate: strides run on the TRUE stride maps ({true_maps}), not on the certified fits"
        ));
    } else if options.full_order || options.leader.is_some() {
        bail!("--full-order and --leader apply to biped certificates only");
    }
    if let Some(kind) = &options.leader {
        return super::leader::leader_experiment(v, &sys, kind, options)
            .map(SimulateReport::Leader);
    }
    // The largest F inside the certificate: for fitted maps, the true map is the certified one
    // disturbed by up to e_p (+ the fixed-point shift), which uses part of δ (empirical).
    let f_inside = if is_biped {
        let share = v.info.evidence["margins"]["residual_share"]
            .as_str()
            .and_then(|x| x.parse::<f64>().ok())
            .unwrap_or(f64::INFINITY);
        progress.line(&format!(
            "the fits' residual bound uses {:.1}% of δ (empirical): disturbances up to {:.3}·δ are inside",
            100.0 * share,
            (1.0 - share).max(0.0)
        ));
        (1.0 - share).max(0.0)
    } else {
        1.0
    };
    let fbar = v
        .claims
        .force
        .as_ref()
        .map(|b| crate::rational::to_f64(&b.bound));
    if let (true, None, Some(fbar)) = (is_biped, options.force, fbar) {
        progress.line(&format!(
            "this certificate states a force class (|F(t)| ≤ F̄ = {fbar:.3} N): `--force {fbar:.3}` drives the true maps with force profiles instead"
        ));
    }
    let factor = if options.force.is_some() {
        0.0
    } else {
        options.disturbance.unwrap_or(f_inside)
    };
    let mut kind = kind;
    let force_inside = match options.force {
        None => true,
        Some(f) => {
            if !is_biped {
                bail!("--force applies to biped certificates only");
            }
            match fbar {
                Some(fb) => progress.line(&format!(
                    "force profiles |F(t)| ≤ {f} N on the true maps; the certificate's force bound F̄ = {fb:.3} N"
                )),
                None => progress.line(&format!(
                    "force profiles |F(t)| ≤ {f} N on the true maps; the certificate states no force bound"
                )),
            }
            let model = force_model(v, &sys, f)?;
            sys = sys.with_force(model);
            kind = match options.force_kind.as_deref() {
                None | Some("all") => None,
                Some("random") => Some(Disturbance::Force(sim::ForceKind::Random)),
                Some("bang-bang") => Some(Disturbance::Force(sim::ForceKind::BangBang)),
                Some("adversarial") => Some(Disturbance::Force(sim::ForceKind::Adversarial)),
                Some(other) => bail!("--force-kind {other:?}: not a force profile kind"),
            };
            fbar.is_some_and(|fb| f <= fb)
        }
    };
    // The true biped maps cost ~5–10 ms a stride: the polynomial defaults (2 million strides)
    // would run for hours, so a biped certificate gets smaller defaults, said so.
    let (default_runs, default_strides) = if is_biped { (200, 20) } else { (10_000, 200) };
    let runs = options.runs.unwrap_or(default_runs);
    let strides = options.strides.unwrap_or(default_strides);
    let defaults_note = match (is_biped, options.runs.is_none(), options.strides.is_none()) {
        (true, true, true) => " (the biped defaults: no --runs or --strides given)",
        (true, true, false) => " (--runs: the biped default)",
        (true, false, true) => " (--strides: the biped default)",
        _ => "",
    };
    let settings = BatchSettings {
        runs,
        strides,
        seed: options.seed,
        disturbance_factor: factor,
        ignore_dwell: options.ignore_dwell,
        disturbance: kind,
        force_profiles: options.force.is_some(),
    };
    let inside = !options.ignore_dwell && factor <= f_inside && force_inside;
    let what = match options.force {
        Some(f) => format!("force profiles |F(t)| ≤ {f} N"),
        None => format!(
            "disturbances |d| ≤ {}·δ = {:.3e}",
            shown_factor(factor),
            factor * sys.delta
        ),
    };
    progress.line(&format!(
        "simulating {} runs × {} strides{defaults_note}, seed {}, {what}{} — {} the certificate",
        runs,
        strides,
        options.seed,
        if options.ignore_dwell {
            ", switching at every stride (dwell time ignored)"
        } else {
            ""
        },
        if inside { "inside" } else { "OUTSIDE" }
    ));
    // An estimate before starting: a few strides timed at the fixed points, times the strides
    // to run, over the threads the batch uses.
    let per_stride = seconds_per_stride(&sys);
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(runs);
    let total_strides = runs as f64 * strides as f64;
    let estimate = total_strides * per_stride / threads as f64;
    progress.line(&format!(
        "estimated run time: {} ({} strides at {} each, timed at the fixed points, on {threads} threads)",
        fmt_seconds(estimate),
        runs * strides,
        fmt_seconds(per_stride)
    ));
    progress.runs_started(runs);
    let t = std::time::Instant::now();
    let report = sim::batch(
        &sys,
        &settings,
        Some(&|done: usize| progress.runs_done(done)),
    );
    progress.runs_finished();
    let elapsed = t.elapsed().as_secs_f64();
    let mut svg_skipped = false;
    if let Some(path) = &options.svg {
        let traces = figure_traces(&sys, options, kind, factor, runs, strides);
        let name = options
            .cert
            .file_stem()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let title = format!(
            "{name}: {} runs shown, F = {}",
            traces.len(),
            sim::svg::sig3(factor)
        );
        match sim::svg::figure(&sys, &traces, &title) {
            Some(svg) => {
                crate::io::write_atomic(path, svg.as_bytes())
                    .with_context(|| format!("cannot write {}", shown_path(path)))?;
            }
            None => svg_skipped = true,
        }
    }
    if let Some(path) = &options.out {
        let doc = json!({
            "kind": "safeswitch simulation report (empirical evidence, not a certificate)",
            "certificate": options.cert.display().to_string(),
            "runs": report.runs, "strides": report.strides, "seed": options.seed,
            "disturbance_factor": factor, "delta": sys.delta,
            "ignore_dwell": options.ignore_dwell,
            "inside_certificate": inside,
            "escapes": report.escapes,
            "first_escape": report.first_escape.map(|(i, k)| json!({"run": i, "stride": k})),
            "max_basin_ratio": report.max_basin_ratio,
            "max_w": report.max_w, "certified_bound": sys.bound,
            "total_switches": report.total_switches,
            "max_switches_in_a_run": report.max_switches_in_a_run,
            "greedy_runs": report.greedy_runs,
            "inadmissible_runs": report.inadmissible_runs,
            "seconds": elapsed,
        });
        let mut bytes = serde_json::to_vec_pretty(&doc)?;
        bytes.push(b'\n');
        crate::io::write_atomic(path, &bytes)
            .with_context(|| format!("cannot write {}", shown_path(path)))?;
    }
    Ok(SimulateReport::Runs(RunsReport {
        certificate: options.cert.clone(),
        key_id: opened.key_id.clone(),
        biped: is_biped,
        true_maps: is_biped.then(|| true_maps.to_string()),
        runs,
        strides,
        seed: options.seed,
        disturbance_factor: factor,
        disturbance_kind: options
            .force
            .is_none()
            .then(|| options.disturbance_kind.clone())
            .flatten(),
        force: options.force,
        force_bound: fbar,
        delta: sys.delta,
        ignore_dwell: options.ignore_dwell,
        inside_certificate: inside,
        estimated_seconds: estimate,
        seconds_per_stride: per_stride,
        threads,
        escapes: report.escapes,
        first_escape: report
            .first_escape
            .map(|(run, stride)| Escape { run, stride }),
        max_basin_ratio: report.max_basin_ratio,
        max_w: report.max_w,
        certified_bound: sys.bound,
        total_switches: report.total_switches,
        max_switches_in_a_run: report.max_switches_in_a_run,
        greedy_runs: report.greedy_runs,
        inadmissible_runs: report.inadmissible_runs,
        seconds: elapsed,
        svg: options.svg.clone().filter(|_| !svg_skipped),
        svg_skipped,
        report_file: options.out.clone(),
    }))
}

/// The first runs again, traced, for the figure (greedy switching, or every stride with
/// `--ignore-dwell`).
fn figure_traces(
    sys: &sim::System,
    options: &SimulateOptions,
    kind: Option<Disturbance>,
    factor: f64,
    runs: usize,
    strides: usize,
) -> Vec<Vec<(usize, Vec<f64>)>> {
    let mut traces = Vec::new();
    for i in 0..6.min(runs) {
        let mut rng = sim::rng::Rng::stream(options.seed, i as u64);
        let switching = if options.ignore_dwell {
            Switching::IgnoreDwell
        } else {
            Switching::Greedy
        };
        let z0 = sys.initial_state(&mut rng, 0.5);
        let mut trace = Vec::new();
        let d = kind.unwrap_or(if factor > 0.0 {
            Disturbance::Adversarial
        } else {
            Disturbance::None
        });
        let signal = sim::generate_signal(
            &mut rng,
            sys.prims.len(),
            strides.min(60),
            sys.bucket(),
            switching,
        );
        sim::run(
            sys,
            &z0,
            &signal,
            d,
            factor * sys.delta,
            &mut rng,
            Some(&mut trace),
        );
        traces.push(trace);
    }
    traces
}

/// Seconds per stride of `sys`'s maps (the true ones where it has them), timed at the fixed
/// points: at least three strides of each primitive, and at least 2 ms in all.
fn seconds_per_stride(sys: &sim::System) -> f64 {
    let mut out = vec![0.0; sys.n];
    let t = std::time::Instant::now();
    let mut k = 0usize;
    while k < 3 * sys.prims.len() || (k < 100_000 && t.elapsed().as_secs_f64() < 0.002) {
        let p = &sys.prims[k % sys.prims.len()];
        match (&sys.force, &p.truth) {
            // a force profile switches 32 times a stride: time it as it will run
            (Some(f), Some(sim::Truth(tr))) => {
                let w: Vec<f64> = (0..f.segments)
                    .flat_map(|j| {
                        let s = if j % 2 == 0 { f.bound } else { -f.bound };
                        [s, 0.0]
                    })
                    .collect();
                let _ = tr.step(&p.center, &w, &mut out);
            }
            _ => p.step(&p.center, &mut out),
        }
        k += 1;
    }
    t.elapsed().as_secs_f64() / k as f64
}

/// The force profiles of `simulate --force`: each gait's impulse response at its fixed point.
fn force_model(
    v: &kernel::verify::Verified,
    sys: &sim::System,
    bound: f64,
) -> anyhow::Result<sim::ForceModel> {
    use crate::biped::force::{PROBE_STEP, SEGMENTS, impulse_response};
    use crate::biped::{Biped, ConstantForce, GaitFile, StepOptions, stride};
    let biped = Biped::builtin();
    let (_, gaits) = GaitFile::builtin().gaits(&biped)?;
    let opts = StepOptions::default();
    let mut responses = Vec::new();
    for (name, p) in v.certificate.names.iter().zip(&sys.prims) {
        let gait = gaits
            .iter()
            .find(|g| &g.name == name)
            .with_context(|| format!("`{}` is not a built-in gait", shown(name)))?;
        let z = [p.center[0], p.center[1]];
        let nominal = stride(&biped, &gait.steps, z, &ConstantForce::default(), &opts)
            .with_context(|| format!("gait {name}: the stride from its fixed point fell"))?;
        let dt = nominal.duration / SEGMENTS as f64;
        responses.push(
            impulse_response(&biped, &gait.steps, z, SEGMENTS, dt, PROBE_STEP, &opts)
                .map_err(anyhow::Error::msg)
                .with_context(|| format!("gait {name}: impulse response"))?,
        );
    }
    Ok(sim::ForceModel {
        bound,
        segments: SEGMENTS,
        responses,
    })
}

/// The true stride maps of a biped certificate's primitives (the built-in robot and gaits,
/// which must be the ones the certificate was made from).
fn biped_truths(v: &kernel::verify::Verified, full_order: bool) -> anyhow::Result<Vec<sim::Truth>> {
    use crate::biped::library::{BipedLibrarySettings, is_builtin_model, model_hash};
    use crate::biped::{Biped, GaitFile, Mode, StepOptions};
    let file = GaitFile::builtin();
    let have = v.info.model["sha256"].as_str().unwrap_or("");
    // a `certify --validated-region w` certificate: the built-in maps sampled on z* ± w
    let validated_region = v.info.validated["settings"]["half_width"][0]
        .as_str()
        .and_then(|w| w.parse::<f64>().ok())
        .filter(|w| w.is_finite() && *w > 0.0);
    let validated_model = validated_region.is_some_and(|w| {
        model_hash(&file, &crate::biped::library::validated_region_settings(w)) == have
    });
    if !is_builtin_model(&file, have) && !validated_model {
        let want = model_hash(&file, &BipedLibrarySettings::default());
        bail!(
            "the certificate was made from a different biped model or gait file (model sha256 {}, \
             built-in {want}); its true maps are not available here",
            shown(have)
        );
    }
    let biped = std::sync::Arc::new(Biped::builtin());
    let (_, gaits) = file.gaits(&biped)?;
    let options = StepOptions {
        mode: if full_order {
            Mode::FullOrder
        } else {
            Mode::ZeroDynamics
        },
        ..StepOptions::default()
    };
    v.certificate
        .names
        .iter()
        .map(|name| {
            let gait = gaits.iter().find(|g| &g.name == name).with_context(|| {
                format!(
                    "the certificate's primitive `{}` is not a built-in gait",
                    shown(name)
                )
            })?;
            // The force class's segments: the nominal stride time over SEGMENTS, as the force
            // gain was measured.
            let nominal = crate::biped::stride(
                &biped,
                &gait.steps,
                gait.fixed_point,
                &crate::biped::ConstantForce::default(),
                &StepOptions::default(),
            )
            .with_context(|| format!("gait {}: the stride from its fixed point fell", gait.name))?;
            Ok(sim::Truth(std::sync::Arc::new(
                crate::primitive::BipedGait {
                    biped: biped.clone(),
                    gait: gait.clone(),
                    options: options.clone(),
                    force_segments: crate::biped::force::SEGMENTS,
                    segment_time: nominal.duration / crate::biped::force::SEGMENTS as f64,
                },
            )))
        })
        .collect()
}

impl fmt::Display for RunsReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "escapes from ∩ int Bp: {} of {} runs{}",
            self.escapes,
            self.runs,
            self.first_escape
                .map(|e| format!(" (first: run {}, stride {})", e.run, e.stride))
                .unwrap_or_default()
        )?;
        writeln!(
            f,
            "largest max_p Vp(z)/cp: {:.6} (must stay < 1)",
            self.max_basin_ratio
        )?;
        writeln!(
            f,
            "largest Vσ(k)(z_k): {:.6e}; certified bound μ^N̄0·(ω + (ε/λ)α(δ)/(1−ε)) = {:.6e}",
            self.max_w, self.certified_bound
        )?;
        writeln!(
            f,
            "switches: {} in all, at most {} in one run ({} greedy runs switching whenever the bucket allows); runs breaking ADT: {}",
            self.total_switches,
            self.max_switches_in_a_run,
            self.greedy_runs,
            self.inadmissible_runs
        )?;
        let total_strides = self.runs as f64 * self.strides as f64;
        writeln!(
            f,
            "ran {} runs × {} strides in {} ({:.0} strides/s; estimated {})",
            self.runs,
            self.strides,
            fmt_seconds(self.seconds),
            total_strides / self.seconds.max(1e-9),
            fmt_seconds(self.estimated_seconds)
        )?;
        if let Some(p) = &self.svg {
            writeln!(f, "wrote {}", shown_path(p))?;
        } else if self.svg_skipped {
            writeln!(f, "no figure: the state is not two-dimensional")?;
        }
        if let Some(p) = &self.report_file {
            writeln!(f, "wrote {}", shown_path(p))?;
        }
        Ok(())
    }
}

impl Report for RunsReport {
    fn failure(&self) -> Option<String> {
        (self.inside_certificate && self.escapes > 0).then(|| {
            format!(
                "{} runs escaped although they were inside the certificate: the certificate is wrong",
                self.escapes
            )
        })
    }
}

impl fmt::Display for SimulateReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimulateReport::Runs(r) => r.fmt(f),
            SimulateReport::Leader(r) => r.fmt(f),
        }
    }
}

impl Report for SimulateReport {
    fn failure(&self) -> Option<String> {
        match self {
            SimulateReport::Runs(r) => r.failure(),
            SimulateReport::Leader(r) => r.failure(),
        }
    }
}
