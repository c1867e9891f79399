//! `safeswitch biped …`: the built-in 3D biped's gaits, one stride of its restricted Poincaré
//! map, its rigid-body dynamics, and the gait design.

use super::{Report, fmt_eigenvalues, parse_floats};
use crate::biped::report::GaitSummary;
use crate::io::shown_path;
use anyhow::{Context, bail};
use serde::{Serialize, Serializer};
use serde_json::json;
use std::fmt;
use std::path::PathBuf;

/// The robot and gait file of a `biped` subcommand.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct BipedModelOptions {
    /// URDF of the robot (default: the built-in models/biped3d.urdf).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Gait file (default: the built-in models/biped3d-gaits.toml).
    #[arg(long)]
    pub gaits: Option<PathBuf>,
}

fn load_biped(
    args: &BipedModelOptions,
) -> anyhow::Result<(
    crate::biped::Biped,
    crate::biped::GaitFile,
    Vec<crate::biped::Gait>,
)> {
    use crate::biped::{Biped, GaitFile};
    let biped = match &args.urdf {
        Some(p) => Biped::load(p).with_context(|| format!("cannot use {}", shown_path(p)))?,
        None => Biped::builtin(),
    };
    let file = match &args.gaits {
        Some(p) => GaitFile::load(p)?,
        None => GaitFile::builtin(),
    };
    let (_, gaits) = file.gaits(&biped)?;
    Ok((biped, file, gaits))
}

/// Options of `biped gaits`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct GaitsOptions {
    #[command(flatten)]
    pub model: BipedModelOptions,
}

/// The gaits and their checks. Serialises as the array of gait summaries.
#[derive(Clone, Debug)]
pub struct GaitsReport {
    pub gaits: Vec<GaitSummary>,
    /// b of the foot's roll-moment limit (m).
    pub foot_half_width: f64,
    /// Per gait, the physical limits it breaks (empty: every limit kept).
    pub violations: Vec<Vec<String>>,
}

impl Serialize for GaitsReport {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.gaits.serialize(s)
    }
}

/// Per gait: fixed point, Jacobian, speeds, torques, forces, clearance, and the limits checked.
pub fn gaits(options: &GaitsOptions) -> anyhow::Result<GaitsReport> {
    use crate::biped::StepOptions;
    use crate::biped::report::summarise;
    let (biped, file, gaits) = load_biped(&options.model)?;
    let opts = StepOptions {
        detail: true,
        ..StepOptions::default()
    };
    let mut out = vec![];
    for g in &gaits {
        out.push(summarise(&biped, g, &file.limits, &opts).map_err(anyhow::Error::msg)?);
    }
    let violations = out
        .iter()
        .map(|s| {
            s.violations(&file.limits)
                .iter()
                .map(ToString::to_string)
                .collect()
        })
        .collect();
    Ok(GaitsReport {
        gaits: out,
        foot_half_width: file.limits.foot_half_width,
        violations,
    })
}

impl fmt::Display for GaitsReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (s, v) in self.gaits.iter().zip(&self.violations) {
            let eig = fmt_eigenvalues(&s.eigenvalues);
            writeln!(f, "{} — {}", s.name, s.description)?;
            writeln!(
                f,
                "  fixed point z* = (q̇1, q̇2) = ({:.6}, {:.6}) rad/s   ‖ρ(z*) − z*‖ = {:.1e}",
                s.fixed_point[0], s.fixed_point[1], s.residual
            )?;
            writeln!(
                f,
                "  Jacobian eigenvalues {}   spectral radius {:.4}{}",
                eig.join(", "),
                s.spectral_radius,
                if s.event_controlled {
                    format!(
                        " with the event controller, {:.4} without",
                        s.open_loop_spectral_radius
                    )
                } else {
                    " (no event controller)".to_string()
                }
            )?;
            writeln!(
                f,
                "  heading change {:+.2}°/stride   speed {:.3} m/s   step length {:.3} m   stride time {:.3} s",
                s.heading_change_deg, s.speed, s.step_length, s.stride_time
            )?;
            let t: Vec<String> = s
                .peak_torques
                .iter()
                .zip(&s.torque_limits)
                .map(|(x, l)| format!("{x:.1}/{l:.0}"))
                .collect();
            writeln!(f, "  peak |τ| / limit, q3…q9 [N·m]: {}", t.join(", "))?;
            writeln!(
                f,
                "  worst |τ_q3|/(b·F_N) {:.3} (b = {} m)   min normal force {:.1} N ({:.0} % of weight)   worst friction ratio {:.3}",
                s.worst_roll_ratio,
                self.foot_half_width,
                s.min_normal_force,
                100.0 * s.min_normal_force_share,
                s.max_friction_ratio
            )?;
            writeln!(
                f,
                "  swing foot: highest {:.3} m, lowest over the middle 60 % of the step {:.3} m   cost of transport {:.3}",
                s.swing_clearance, s.min_mid_clearance, s.cost_of_transport
            )?;
            if v.is_empty() {
                writeln!(f, "  every physical limit kept")?;
            } else {
                writeln!(f, "  BREAKS: {}", v.join("; "))?;
            }
        }
        Ok(())
    }
}

impl Report for GaitsReport {}

/// Options of `biped map`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct MapOptions {
    #[command(flatten)]
    pub model: BipedModelOptions,
    /// Gait name (see `biped gaits`).
    #[arg(long)]
    pub gait: String,
    /// z = (q̇1, q̇2) at the pre-impact instant, rad/s, e.g. `--z=-0.1,1.2`.
    #[arg(long, allow_hyphen_values = true)]
    pub z: String,
    /// Constant horizontal force on the pelvis over the stride, N (world frame).
    #[arg(long, allow_hyphen_values = true)]
    pub force: Option<String>,
    /// Integrate the 18-state full-order closed loop instead of the zero dynamics.
    #[arg(long)]
    pub full_order: bool,
}

/// One stride: its outcome as a JSON document (the text and `--json` are the same). A fall is
/// a report too, and the command's failure.
#[derive(Clone, Debug, Serialize)]
#[serde(transparent)]
pub struct MapReport {
    pub document: serde_json::Value,
}

/// One stride of the restricted Poincaré map ρp(z, F).
pub fn map(options: &MapOptions) -> anyhow::Result<MapReport> {
    use crate::biped::{ConstantForce, Mode, StepOptions, stride};
    let (biped, _, gaits) = load_biped(&options.model)?;
    let gait = &options.gait;
    let g = gaits.iter().find(|g| &g.name == gait).with_context(|| {
        let names: Vec<&str> = gaits.iter().map(|g| g.name.as_str()).collect();
        format!("no gait `{gait}` (have: {})", names.join(", "))
    })?;
    let zv = parse_floats("--z", &options.z)?;
    if zv.len() != 2 {
        bail!("--z needs two numbers, q̇1,q̇2");
    }
    let f = match &options.force {
        Some(t) => {
            let v = parse_floats("--force", t)?;
            if v.len() != 2 {
                bail!("--force needs two numbers, FX,FY");
            }
            [v[0], v[1]]
        }
        None => [0.0, 0.0],
    };
    let opts = StepOptions {
        mode: if options.full_order {
            Mode::FullOrder
        } else {
            Mode::ZeroDynamics
        },
        ..StepOptions::default()
    };
    let document = match stride(&biped, &g.steps, [zv[0], zv[1]], &ConstantForce(f), &opts) {
        Ok(r) => json!({
            "gait": g.name,
            "z": zv,
            "force": f,
            "model": if options.full_order { "full-order" } else { "zero-dynamics" },
            "outcome": "stride",
            "rho": r.z,
            "stride_time": r.duration,
            "heading_change_deg": r.heading_change.to_degrees(),
            "displacement": [r.displacement.x, r.displacement.y],
        }),
        Err(fell) => json!({
            "gait": g.name, "z": zv, "force": f,
            "outcome": "fell", "reason": fell.to_string(),
        }),
    };
    Ok(MapReport { document })
}

fn fmt_json(v: &serde_json::Value, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    let text = serde_json::to_string_pretty(v).map_err(|_| fmt::Error)?;
    writeln!(f, "{text}")
}

impl fmt::Display for MapReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt_json(&self.document, f)
    }
}

impl Report for MapReport {
    fn failure(&self) -> Option<String> {
        (self.document["outcome"] == "fell").then(|| {
            format!(
                "the robot fell: {}",
                self.document["reason"].as_str().unwrap_or("")
            )
        })
    }
}

/// Options of `biped dynamics`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct DynamicsOptions {
    /// URDF file (default: the built-in models/biped3d.urdf). Any revolute tree.
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Joint positions, comma separated (rad), in the printed joint order.
    #[arg(long, allow_hyphen_values = true)]
    pub q: String,
    /// Joint velocities (rad/s); default zero.
    #[arg(long, allow_hyphen_values = true)]
    pub qd: Option<String>,
}

/// D(q), the bias vector and the joint order, as a JSON document (text and `--json` alike).
#[derive(Clone, Debug, Serialize)]
#[serde(transparent)]
pub struct DynamicsReport {
    pub document: serde_json::Value,
}

/// D(q), the bias vector C(q,q̇)q̇ + G(q) and the joint order.
pub fn dynamics(options: &DynamicsOptions) -> anyhow::Result<DynamicsReport> {
    let model = match &options.urdf {
        Some(p) => crate::rbd::Model::from_urdf_file(p)
            .with_context(|| format!("cannot use {}", shown_path(p)))?,
        None => crate::rbd::biped3d(),
    };
    let qv = parse_floats("--q", &options.q)?;
    let qdv = match &options.qd {
        Some(t) => parse_floats("--qd", t)?,
        None => vec![0.0; model.dof()],
    };
    let document =
        crate::biped::report::dynamics_json(&model, &qv, &qdv).map_err(anyhow::Error::msg)?;
    Ok(DynamicsReport { document })
}

impl fmt::Display for DynamicsReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt_json(&self.document, f)
    }
}

impl Report for DynamicsReport {}

/// Options of `biped design`.
#[derive(clap::Args, Clone, Debug)]
pub struct DesignOptions {
    /// Where to write the gait file, e.g. my-gaits.toml (use it with `--gaits`; writing over
    /// models/biped3d-gaits.toml replaces the shipped gaits).
    #[arg(long)]
    pub out: PathBuf,
    /// Objective evaluations per gait (the count that made models/biped3d-gaits.toml is
    /// in its `generated_by` line).
    #[arg(long, default_value_t = 1500, value_parser = super::parse::positive_count, allow_negative_numbers = true)]
    pub evals: usize,
    /// Heading change per stride of the turning gaits (degrees): the largest target of the
    /// continuation (steps of 5°) that keeps every limit is kept.
    #[arg(long, default_value_t = 30.0)]
    pub turn: f64,
    /// Start from this gait file's posture and G1 (default: the built-in gait file).
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// Keep the starting file's G1 and posture as they are; design only the turns.
    #[arg(long)]
    pub turns_only: bool,
    /// Keep every gait of the starting file; design only the event controllers.
    #[arg(long, conflicts_with = "turns_only")]
    pub control_only: bool,
}

/// The gait file `biped design` wrote.
#[derive(Clone, Debug, Serialize)]
pub struct DesignReport {
    pub wrote: PathBuf,
}

/// Re-runs the gait design and writes the gait file (its progress goes to `progress`'s notes).
pub fn design(
    options: &DesignOptions,
    progress: &dyn super::Progress,
) -> anyhow::Result<DesignReport> {
    use crate::biped::StepOptions;
    super::check_outputs([options.out.as_path()])?;
    let turn = options.turn;
    if !(turn.is_finite() && (0.0..=60.0).contains(&turn)) {
        bail!("--turn must be between 0 and 60 degrees, got {turn}");
    }
    let biped = crate::biped::Biped::builtin();
    // the design's own tolerance (tighter than the simulation default), fixed so that
    // the command reproduces models/biped3d-gaits.toml
    let opts = StepOptions {
        ode: crate::ode::Options {
            rtol: 1e-11,
            atol: 1e-12,
            ..crate::ode::Options::default()
        },
        ..StepOptions::default()
    };
    let start = match &options.from {
        Some(p) => crate::biped::GaitFile::load(p)?,
        None => crate::biped::GaitFile::builtin(),
    };
    let file = if options.control_only {
        crate::biped::design::redesign_controls(&biped, &start, &opts, |m| progress.note(m))
            .map_err(anyhow::Error::msg)?
    } else {
        let g1 = start
            .gaits
            .iter()
            .find(|g| g.name == "G1")
            .context("the starting gait file has no G1")?;
        crate::biped::design::design_library(
            &biped,
            &start.posture,
            &g1.steps,
            turn,
            options.evals,
            options.turns_only,
            &opts,
            |m| progress.note(m),
        )
        .map_err(anyhow::Error::msg)?
    };
    crate::io::write_atomic(&options.out, file.to_toml().as_bytes())
        .with_context(|| format!("cannot write {}", shown_path(&options.out)))?;
    Ok(DesignReport {
        wrote: options.out.clone(),
    })
}

impl fmt::Display for DesignReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "wrote {}", shown_path(&self.wrote))
    }
}

impl Report for DesignReport {}
