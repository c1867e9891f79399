//! `safeswitch simulate --leader`: the paper's Section IV-D on a verified biped certificate —
//! a leader pulls the pelvis; G1 alone, the paper's rule and the certified supervisor (the rule
//! gated by the certificate's dwell time) are compared, and the figures written.

use super::simulate::SimulateOptions;
use super::{Report, parse_floats};
use crate::biped::leader::{self, Ellipse, LeaderPath, Policy, Scenario};
use crate::io::shown_path;
use anyhow::{Context, bail};
use safeswitch_kernel as kernel;
use serde::Serialize;
use std::fmt;
use std::path::PathBuf;

/// The leader experiment's result.
#[derive(Clone, Debug, Serialize)]
pub struct LeaderReport {
    /// "straight" or "curve".
    pub leader: String,
    /// The leader's speed (G1's), m/s.
    pub speed: f64,
    /// Impedance gains K (N/m) and N (N·s/m).
    pub gains: [f64; 2],
    pub strides: usize,
    pub n0: u32,
    pub na_num: u32,
    pub na_den: u32,
    /// G1 alone (no switching).
    pub single: RunSummary,
    /// The paper's rule σ(k+1) = sign(Φk) + 1.
    pub paper: SupervisedRun,
    /// The same rule gated by the certificate's ADT token bucket.
    pub certified: SupervisedRun,
    /// The figures written.
    pub figures: Vec<PathBuf>,
}

/// One run's tracking.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub final_lateral_error: f64,
    pub max_lateral_error: f64,
    pub max_distance: f64,
    pub peak_force: f64,
    /// Where and why the robot fell, if it did.
    pub fell: Option<FellAt>,
}

#[derive(Clone, Debug, Serialize)]
pub struct FellAt {
    pub stride: usize,
    pub reason: String,
}

/// A switching run and its checks against the certificate.
#[derive(Clone, Debug, Serialize)]
pub struct SupervisedRun {
    #[serde(flatten)]
    pub run: RunSummary,
    /// σ(0) σ(1) … as digits.
    pub signal: String,
    pub switches: usize,
    /// The signal satisfies ADT(N̄0, N̄a).
    pub admissible: bool,
    /// Every z inside ∩p Bp.
    pub inside: bool,
    /// max_p Vp/cp over the run.
    pub worst_ratio: f64,
    pub peak_impulse: f64,
    pub force: ForceVerdict,
}

/// Whether the run's force stayed within the certificate's force class.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "verdict", rename_all = "kebab-case")]
pub enum ForceVerdict {
    /// Every stride's peak |F(t)| ≤ F̄.
    Certified { peak: f64, bound: f64 },
    /// Some stride's peak is over F̄ (first at `first_stride`), or there is no F̄.
    Observed {
        peak: f64,
        bound: Option<f64>,
        first_stride: Option<usize>,
    },
}

impl SupervisedRun {
    /// Nothing fell, the signal is ADT and every state inside the basins.
    pub fn ok(&self) -> bool {
        self.run.fell.is_none() && self.admissible && self.inside
    }
}

fn summary(run: &leader::LeaderRun, fell: &Option<(usize, crate::biped::Fell)>) -> RunSummary {
    RunSummary {
        final_lateral_error: run.final_lateral_error,
        max_lateral_error: run.max_lateral_error,
        max_distance: run.max_distance,
        peak_force: run.peak_force,
        fell: fell.as_ref().map(|(k, e)| FellAt {
            stride: *k,
            reason: e.to_string(),
        }),
    }
}

/// Runs the three supervisors and writes the figures under `options.figures`.
pub fn leader_experiment(
    v: &kernel::verify::Verified,
    sys: &crate::sim::System,
    kind: &str,
    options: &SimulateOptions,
) -> anyhow::Result<LeaderReport> {
    use crate::biped::{Biped, GaitFile, Mode};
    let biped = Biped::builtin();
    let (_, gaits) = GaitFile::builtin().gaits(&biped)?;
    // primitives in the certificate's order must be G0, G1, G2 (the policy's indices)
    let names: Vec<&str> = v.certificate.names.iter().map(String::as_str).collect();
    if names != ["G0", "G1", "G2"] {
        bail!(
            "the leader policy needs primitives G0, G1, G2 in that order; the certificate has {names:?}"
        );
    }
    let g1 = &gaits[1];
    let free = crate::biped::stride(
        &biped,
        &g1.steps,
        g1.fixed_point,
        &crate::biped::ConstantForce::default(),
        &crate::biped::StepOptions::default(),
    )?;
    let speed = free.displacement.x.hypot(free.displacement.y) / free.duration;
    let path = match kind {
        "straight" => LeaderPath::Straight {
            speed,
            heading: 0.0,
        },
        "curve" => LeaderPath::Curve {
            speed,
            radius: 8.0,
            turn_left: true,
        },
        other => bail!("--leader {other:?}: not a leader path (straight or curve)"),
    };
    let strides = options.strides.unwrap_or(24);
    let mode = if options.full_order {
        Mode::FullOrder
    } else {
        Mode::ZeroDynamics
    };
    let c = &v.claims;
    let mut paper = Scenario::new(path, &gaits, strides);
    paper.mode = mode;
    {
        let kn = parse_floats(
            "--leader-gains",
            options.leader_gains.as_deref().unwrap_or("0.3,0.3"),
        )?;
        if kn.len() != 2 || kn.iter().any(|x| *x < 0.0) {
            bail!("--leader-gains needs two non-negative numbers K,N");
        }
        paper.gains.k = kn[0];
        paper.gains.n = kn[1];
    }
    let mut gated = paper.clone();
    gated.dwell = Some((c.n0, c.na_num, c.na_den));
    let mut single = paper.clone();
    single.policy = Policy::Single(1);
    let (run_single, fell_single) = leader::run_partial(&biped, &gaits, &single);
    let (run_paper, fell_paper) = leader::run_partial(&biped, &gaits, &paper);
    let (run_switch, fell_switch) = leader::run_partial(&biped, &gaits, &gated);
    let basins: Vec<Ellipse> = sys
        .prims
        .iter()
        .map(|p| Ellipse {
            center: [p.center[0], p.center[1]],
            p: [[p.p[0], p.p[1]], [p.p[2], p.p[3]]],
            level: p.level,
        })
        .collect();
    let fbar = c.force.as_ref().map(|f| crate::rational::to_f64(&f.bound));
    let supervised = |run: &leader::LeaderRun, failed: &Option<(usize, crate::biped::Fell)>| {
        let check = leader::check_run(run, &basins, c.n0, c.na_num, c.na_den);
        SupervisedRun {
            run: summary(run, failed),
            signal: run
                .signal()
                .iter()
                .map(|s| char::from(b'0' + *s as u8))
                .collect(),
            switches: check.switches,
            admissible: check.admissible,
            inside: check.inside(),
            worst_ratio: check.worst_ratio,
            peak_impulse: run
                .strides
                .iter()
                .map(|s| s.impulse_world[0].hypot(s.impulse_world[1]))
                .fold(0.0, f64::max),
            force: match leader::force_verdict(run, fbar) {
                leader::ForceVerdict::Certified { peak, bound } => {
                    ForceVerdict::Certified { peak, bound }
                }
                leader::ForceVerdict::Observed {
                    peak,
                    bound,
                    first_stride,
                } => ForceVerdict::Observed {
                    peak,
                    bound,
                    first_stride,
                },
            },
        }
    };
    let report_paper = supervised(&run_paper, &fell_paper);
    let report_switch = supervised(&run_switch, &fell_switch);

    std::fs::create_dir_all(&options.figures)
        .with_context(|| format!("cannot create {}", shown_path(&options.figures)))?;
    let mut figures = vec![];
    let mut write = |name: &str, text: String| -> anyhow::Result<()> {
        let p = options.figures.join(name);
        crate::io::write_atomic(&p, text.as_bytes())
            .with_context(|| format!("cannot write {}", shown_path(&p)))?;
        figures.push(p);
        Ok(())
    };
    write(
        &format!("leader-{kind}-path.svg"),
        leader::top_view_svg(
            &[
                ("G1 alone", &run_single, &fell_single),
                ("paper's rule", &run_paper, &fell_paper),
                ("certified supervisor", &run_switch, &fell_switch),
            ]
            .map(|(name, run, fell)| leader::TopViewRun {
                name,
                run,
                fell_at: fell.as_ref().map(|(k, _)| *k),
            }),
            &format!("leader ({kind}): pelvis paths, top view"),
        ),
    )?;
    write(
        &format!("leader-{kind}-signal.svg"),
        leader::signals_svg(
            &[
                ("paper's rule", &run_paper),
                ("certified supervisor", &run_switch),
            ],
            &format!("leader ({kind}): switching signal σ(k)"),
        ),
    )?;
    let trace: Vec<(usize, Vec<f64>)> = run_switch
        .strides
        .iter()
        .map(|s| (s.gait, s.z.to_vec()))
        .collect();
    if let Some(fig) =
        crate::sim::svg::figure(sys, &[trace], &format!("leader ({kind}): z on the basins"))
    {
        write(&format!("leader-{kind}-basins.svg"), fig)?;
    }
    Ok(LeaderReport {
        leader: kind.to_string(),
        speed,
        gains: [paper.gains.k, paper.gains.n],
        strides,
        n0: c.n0,
        na_num: c.na_num,
        na_den: c.na_den,
        single: summary(&run_single, &fell_single),
        paper: report_paper,
        certified: report_switch,
        figures,
    })
}

fn fell_text(f: &Option<FellAt>) -> String {
    match f {
        None => String::new(),
        Some(e) => format!("  (FELL at stride {}: {})", e.stride, e.reason),
    }
}

impl fmt::Display for LeaderReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "leader: {}, speed {:.3} m/s, gains K = {} N/m, N = {} N·s/m, {} strides",
            self.leader, self.speed, self.gains[0], self.gains[1], self.strides
        )?;
        let s = &self.single;
        writeln!(
            f,
            "G1 alone:            final lateral error {:+.3} m, max {:.3} m, peak force {:.2} N{}",
            s.final_lateral_error,
            s.max_lateral_error,
            s.peak_force,
            fell_text(&s.fell)
        )?;
        for (label, r) in [
            ("paper's rule", &self.paper),
            ("certified supervisor", &self.certified),
        ] {
            writeln!(
                f,
                "{label:<20} final lateral error {:+.3} m, max {:.3} m, max distance {:.3} m, peak force {:.2} N{}",
                r.run.final_lateral_error,
                r.run.max_lateral_error,
                r.run.max_distance,
                r.run.peak_force,
                fell_text(&r.run.fell)
            )?;
            writeln!(
                f,
                "{:<20} σ = {}: {} switches, ADT(N̄0 = {}, N̄a = {}/{}) {}; every z inside ∩p Bp: {} (max_p Vp/cp = {:.4}); peak stride impulse {:.3} N·s",
                "",
                r.signal,
                r.switches,
                self.n0,
                self.na_num,
                self.na_den,
                if r.admissible {
                    "satisfied"
                } else {
                    "VIOLATED"
                },
                if r.inside { "yes" } else { "NO" },
                r.worst_ratio,
                r.peak_impulse
            )?;
            writeln!(
                f,
                "{:<20} force: {}",
                "",
                match &r.force {
                    ForceVerdict::Certified { peak, bound } => format!(
                        "every stride's peak |F(t)| ≤ F̄ = {bound:.3} N (largest {peak:.3} N): CERTIFIED \
                         (given the certificate's empirical fit residual and force gain)"
                    ),
                    ForceVerdict::Observed {
                        peak,
                        bound: Some(b),
                        first_stride,
                    } => format!(
                        "peak |F(t)| {peak:.3} N exceeds F̄ = {b:.3} N first at stride {}: OBSERVED, not certified",
                        first_stride.unwrap_or(0)
                    ),
                    ForceVerdict::Observed { peak, .. } => format!(
                        "peak |F(t)| {peak:.3} N; the certificate states no force bound: OBSERVED, not certified"
                    ),
                }
            )?;
        }
        for p in &self.figures {
            writeln!(f, "wrote {}", shown_path(p))?;
        }
        Ok(())
    }
}

impl Report for LeaderReport {
    fn failure(&self) -> Option<String> {
        (!self.certified.ok())
            .then(|| "the certified supervisor's run left what the certificate covers".to_string())
    }
}
