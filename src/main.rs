//! `safeswitch`: certify safe switching among gait primitives.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use num_rational::BigRational;
use safeswitch::basin::{BasinOptions, certify_basin};
use safeswitch::expr::{parse_map, parse_vector};
use safeswitch::io::{shown, shown_path};
use safeswitch::rational::to_f64;
use safeswitch_kernel as kernel;
use serde_json::json;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "safeswitch",
    version,
    about = "Certified safe switching among dynamical movement primitives (the gaits of a 3D biped)",
    after_help = WORKFLOW
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

const WORKFLOW: &str = "\
Workflow:
  1. safeswitch certify --out cert.json
       Without --library: the built-in 3D biped's three gaits (stride maps sampled on the
       true dynamics and cached, fitted, SoS basins, switching bounds, kernel check; ~1 min).
       --library FILE.toml certifies a polynomial library instead. Your own robot: add
       `--sampler CMD` (or `--samples ROWS`) and the library is a sampled one, whose stride
       maps your simulator serves (docs/sampler-protocol.md). Writes the signed
       certificate and its public key beside it (cert.pub); --key KEY signs with your key.
  2. safeswitch verify --cert cert.json --pubkey cert.pub
       The exact kernel re-checks the signature and every claim, and states the claim.
  3. safeswitch simulate --cert cert.json --pubkey cert.pub
       Random admissible switching and disturbances on the true maps. Defaults: 10,000 runs x
       200 strides for a polynomial library; 200 runs x 20 strides for a biped certificate
       (true stride maps, ~5-10 ms per stride). An estimate is printed before it starts.
Also: roa (one basin of a polynomial map), biped (gaits, stride map, dynamics, design),
keygen (a key for certify --key), examples. `safeswitch COMMAND --help` describes each flag.";

#[derive(Subcommand)]
enum Command {
    /// Make an Ed25519 signing key: the secret at KEY (mode 0600) and the public key at KEY.pub.
    Keygen {
        /// Path of the secret key (written with mode 0600); the public key goes to PATH.pub.
        #[arg(long)]
        out: PathBuf,
    },
    /// Certify a primitive library: basins, switching bounds, signed certificate.
    Certify(CertifyArgs),
    /// Verify a certificate: signature and every exact claim, by the kernel.
    Verify {
        /// The signed certificate (from `certify`).
        #[arg(long)]
        cert: PathBuf,
        /// The trusted public key (secure mode). Without it, the .pub file beside the
        /// certificate is used, which only shows the file is self-consistent.
        #[arg(long)]
        pubkey: Option<PathBuf>,
    },
    /// Certify a basin of attraction {V ≤ c} of a polynomial map around its fixed point, with
    /// an SoS certificate checked by the exact kernel.
    Roa(RoaArgs),
    /// Validate a certificate by simulation: random admissible switching, disturbances, on the
    /// true maps of the primitives.
    Simulate(SimulateArgs),
    /// List the built-in example maps.
    Examples,
    /// The 3D biped: its gaits, its restricted Poincaré maps, its rigid-body dynamics.
    #[command(subcommand)]
    Biped(BipedCommand),
}

#[derive(Subcommand)]
enum BipedCommand {
    /// Per gait: fixed point z*, Jacobian eigenvalues, heading change, speed, step length,
    /// stride time, peak torques, normal force, friction ratio, swing-foot clearance.
    Gaits {
        #[command(flatten)]
        model: BipedModelArgs,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// One stride of the restricted Poincaré map: ρp(z, F).
    Map {
        #[command(flatten)]
        model: BipedModelArgs,
        /// Gait name (see `biped gaits`).
        #[arg(long)]
        gait: String,
        /// z = (q̇1, q̇2) at the pre-impact instant, rad/s, e.g. `--z=-0.1,1.2`.
        #[arg(long, allow_hyphen_values = true)]
        z: String,
        /// Constant horizontal force on the pelvis over the stride, N (world frame).
        #[arg(long, allow_hyphen_values = true)]
        force: Option<String>,
        /// Integrate the 18-state full-order closed loop instead of the zero dynamics.
        #[arg(long)]
        full_order: bool,
    },
    /// D(q), the bias vector C(q,q̇)q̇ + G(q) and the joint order, as JSON.
    Dynamics {
        /// URDF file (default: the built-in models/biped3d.urdf). Any revolute tree.
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Joint positions, comma separated (rad), in the printed joint order.
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// Joint velocities (rad/s); default zero.
        #[arg(long, allow_hyphen_values = true)]
        qd: Option<String>,
    },
    /// Re-run the gait design (Nelder–Mead on the constraint shapes) and write a gait file.
    Design {
        /// Where to write the gait file, e.g. my-gaits.toml (use it with `--gaits`; writing over
        /// models/biped3d-gaits.toml replaces the shipped gaits).
        #[arg(long)]
        out: PathBuf,
        /// Objective evaluations per gait (the count that made models/biped3d-gaits.toml is
        /// in its `generated_by` line).
        #[arg(long, default_value_t = 1500, value_parser = positive_count, allow_negative_numbers = true)]
        evals: usize,
        /// Heading change per stride of the turning gaits (degrees): the largest target of the
        /// continuation (steps of 5°) that keeps every limit is kept.
        #[arg(long, default_value_t = 30.0)]
        turn: f64,
        /// Start from this gait file's posture and G1 (default: the built-in gait file).
        #[arg(long)]
        from: Option<PathBuf>,
        /// Keep the starting file's G1 and posture as they are; design only the turns.
        #[arg(long)]
        turns_only: bool,
        /// Keep every gait of the starting file; design only the event controllers.
        #[arg(long, conflicts_with = "turns_only")]
        control_only: bool,
    },
}

#[derive(clap::Args)]
struct BipedModelArgs {
    /// URDF of the robot (default: the built-in models/biped3d.urdf).
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Gait file (default: the built-in models/biped3d-gaits.toml).
    #[arg(long)]
    gaits: Option<PathBuf>,
}

#[derive(clap::Args)]
struct CertifyArgs {
    /// The primitive library (TOML). Default: the built-in biped library (its three gaits'
    /// stride maps sampled, fitted and certified; samples cached on disk).
    #[arg(long)]
    library: Option<PathBuf>,
    /// Where to write the signed certificate; its public key goes beside it (cert.pub).
    #[arg(long)]
    out: PathBuf,
    /// Signing key (from `safeswitch keygen`); without it an ephemeral key is made.
    #[arg(long)]
    key: Option<PathBuf>,
    /// How the Lyapunov matrices are chosen: `each` (every primitive's P searched for the
    /// largest basin), `common` (one P for all), `equation` (each from its discrete Lyapunov
    /// equation, level only), `auto` (all three, the best N̄0, then N̄a, then δ). Default: the
    /// library's setting (`auto` for a TOML library, `common` for the built-in biped).
    #[arg(long, value_parser = ["auto", "each", "common", "equation"], allow_hyphen_values = true)]
    lyapunov: Option<String>,
    /// The switching class: `every-stride` (every switching signal, N̄0 = 0 and N̄a = 1, κ for
    /// the largest δ) or `max-chatter` (the paper's largest N̄0, then N̄a from ε). Default: the
    /// library's setting (`max-chatter` for a TOML library, `every-stride` for the biped).
    #[arg(long, value_parser = ["every-stride", "max-chatter"])]
    switching: Option<String>,
    /// The common decay λ of every basin search, an exact number such as "1/4". Default: the
    /// library's setting (1/4 for the built-in biped).
    #[arg(long)]
    decay: Option<String>,
    /// Your own robot: a command (no shell; quotes group words) that serves the stride maps of
    /// the sampled library given by --library over the sampler protocol
    /// (docs/sampler-protocol.md): safeswitch starts it once, writes JSON lines
    /// {"primitive", "z", "w"} to its stdin and reads {"z_next"} or {"fell"} per line.
    #[arg(
        long,
        requires = "library",
        conflicts_with = "samples",
        value_name = "CMD"
    )]
    sampler: Option<String>,
    /// Instead of a live sampler: a JSON Lines file of rows {"primitive", "z", "w", "z_next"}
    /// (or "fell") for the sampled library given by --library (docs/sampler-protocol.md).
    #[arg(long, requires = "library", value_name = "ROWS")]
    samples: Option<PathBuf>,
    /// Seconds to wait for the sampler's hello line and for each answer; a sampler that takes
    /// longer is stopped and nothing is written.
    #[arg(long, default_value_t = 60.0, value_parser = seconds, value_name = "SECONDS")]
    sampler_timeout: f64,
}

/// `--sampler-timeout`: finite seconds > 0.
fn seconds(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 && x <= 86_400.0 => Ok(x),
        _ => Err(format!(
            "must be a number of seconds in (0, 86400], not {s:?}"
        )),
    }
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// The signed certificate to simulate (from `certify`); it is verified first, as by `verify`.
    #[arg(long)]
    cert: PathBuf,
    /// Trusted public key; default: the .pub beside the certificate (as `verify`).
    #[arg(long)]
    pubkey: Option<PathBuf>,
    /// Number of runs (each: a random initial state, switching signal and disturbance).
    /// Default: 10000 for a polynomial library; 200 for a biped certificate (true maps).
    #[arg(long, value_parser = positive_count, allow_negative_numbers = true)]
    runs: Option<usize>,
    /// Strides per run. Default: 200 for a polynomial library; 20 for a biped certificate
    /// (24 with --leader).
    #[arg(long, value_parser = positive_count, allow_negative_numbers = true)]
    strides: Option<usize>,
    /// Seed of the random streams (run i draws from stream i, so results do not depend on the
    /// number of threads).
    #[arg(long, default_value_t = 1, value_parser = seed_value, allow_negative_numbers = true)]
    seed: u64,
    /// F: disturbances |d| ≤ F·δ. Inside the certificate: F ≤ 1 for exact maps; for a biped
    /// certificate (true maps within e_p of the fits, empirically) F ≤ 1 − e_p/δ, the default.
    #[arg(long, value_name = "F", value_parser = disturbance_factor, allow_negative_numbers = true)]
    disturbance: Option<f64>,
    /// Only this kind of disturbance (default: all, in turn).
    #[arg(long, value_parser = ["random", "constant", "adversarial", "all"])]
    disturbance_kind: Option<String>,
    /// For a biped certificate: instead of additive disturbances, drive the true maps with
    /// horizontal pelvis force profiles with |F(t)| ≤ F newtons at every instant (inside the
    /// certificate when F ≤ its force bound F̄).
    #[arg(long, value_name = "NEWTONS", value_parser = force_newtons, conflicts_with_all = ["disturbance", "disturbance_kind", "leader"])]
    force: Option<f64>,
    /// Only this kind of force profile (default: all, in turn).
    #[arg(long, requires = "force", value_parser = ["random", "bang-bang", "adversarial", "all"])]
    force_kind: Option<String>,
    /// Switch at every stride regardless of the dwell-time bound (a negative control).
    #[arg(long)]
    ignore_dwell: bool,
    /// Write the report as JSON (atomically).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write a figure like the paper's Fig. 4 (2-D states).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// For a biped certificate: integrate the 18-state full-order closed loop instead of the
    /// zero dynamics.
    #[arg(long)]
    full_order: bool,
    /// For a biped certificate: the paper's leader experiment instead of random runs —
    /// `straight` (the leader walks straight at the gait speed) or `curve`. Prints the drift
    /// with G1 alone against the switching supervisor (the paper's Φ rule gated by the
    /// certificate's dwell time) and writes the figures under --figures.
    #[arg(long, value_parser = ["straight", "curve"])]
    leader: Option<String>,
    /// Directory for the leader experiment's figures (path, switching signal, z on the basins).
    #[arg(long, default_value = "figures")]
    figures: PathBuf,
    /// Leader impedance gains K,N (N/m, N·s/m); default 0.3,0.3 (peak force below 1 N: the
    /// gaits' basins are small). Only with --leader.
    #[arg(long, requires = "leader", allow_hyphen_values = true)]
    leader_gains: Option<String>,
}

#[derive(clap::Args)]
struct RoaArgs {
    /// A built-in example (see `safeswitch examples`).
    #[arg(long, conflicts_with_all = ["map", "fixed_point"])]
    example: Option<String>,
    /// The map, components separated by ';', e.g. "1/2*x0 + x0^2" (exact coefficients).
    #[arg(long, requires = "fixed_point", allow_hyphen_values = true)]
    map: Option<String>,
    /// The fixed point, comma separated exact numbers, e.g. "0,0" or "-0.03,1.19".
    #[arg(long, allow_hyphen_values = true)]
    fixed_point: Option<String>,
    /// Decay factor λ ∈ (0,1) (default: halfway between the linear rate and 1).
    #[arg(long, allow_hyphen_values = true)]
    decay: Option<String>,
    /// Lyapunov matrix P, rows separated by ';' (default: discrete Lyapunov solution).
    #[arg(long, allow_hyphen_values = true)]
    lyapunov: Option<String>,
    /// Write the exact certificate as JSON (atomically).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `--runs`, `--strides`, `--evals`: a whole number ≥ 1.
fn positive_count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("must be a whole number ≥ 1, not {s:?}")),
    }
}

/// `--seed`: a whole number in 0..=2^64−1.
fn seed_value(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| format!("must be a whole number from 0 to {}, not {s:?}", u64::MAX))
}

/// `--disturbance`: a finite number ≥ 0.
/// F as given, or to 4 significant digits when it came out of arithmetic.
fn shown_factor(f: f64) -> String {
    let short = format!("{f:.4}");
    if short.parse::<f64>() == Ok(f) {
        format!("{f}")
    } else {
        short
    }
}

fn force_newtons(s: &str) -> std::result::Result<f64, String> {
    let f: f64 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a number of newtons"))?;
    if f.is_finite() && f >= 0.0 {
        Ok(f)
    } else {
        Err(format!("the force bound must be finite and ≥ 0 N, got {s}"))
    }
}

fn disturbance_factor(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(f) if f >= 0.0 && f.is_finite() => Ok(f),
        Ok(_) => Err(format!(
            "must be a finite number ≥ 0 (F in |d| ≤ F·δ), not {s:?}"
        )),
        Err(_) => Err(format!("not a number: {s:?}")),
    }
}

fn main() {
    let cli = Cli::parse();
    let result = check_outputs(&cli.command).and_then(|()| match cli.command {
        Command::Roa(args) => roa(args),
        Command::Simulate(args) => simulate(args),
        Command::Keygen { out } => keygen(&out),
        Command::Certify(args) => certify(args),
        Command::Verify { cert, pubkey } => verify(&cert, pubkey.as_deref()),
        Command::Biped(cmd) => biped(cmd),
        Command::Examples => {
            for (name, map, z, about) in safeswitch::examples::EXAMPLES {
                println!("{name}\n    {about}\n    map: {map}\n    fixed point: {z}");
            }
            Ok(())
        }
    });
    if let Err(e) = result {
        eprintln!("error: {}", error_message(&e));
        std::process::exit(1);
    }
}

/// The error and its causes, each said once: a cause whose text the message already holds
/// (an error that prints its source and also returns it as its source) is not repeated.
/// Control characters from user-given text are escaped; line breaks are kept (a TOML parse
/// error is several lines).
fn error_message(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg.split('\n').map(shown).collect::<Vec<_>>().join("\n")
}

/// Every output path of `cmd` is checked before any work: its directory exists and is
/// writable (so an unwritable `--out` is not found after the whole computation).
fn check_outputs(cmd: &Command) -> Result<()> {
    let outs: Vec<&std::path::Path> = match cmd {
        Command::Keygen { out } => vec![out],
        Command::Certify(a) => vec![&a.out],
        Command::Roa(a) => a.out.iter().map(PathBuf::as_path).collect(),
        Command::Simulate(a) => a.out.iter().chain(&a.svg).map(PathBuf::as_path).collect(),
        Command::Biped(BipedCommand::Design { out, .. }) => vec![out],
        _ => vec![],
    };
    for out in outs {
        safeswitch::io::check_output_dir(out).map_err(anyhow::Error::msg)?;
    }
    Ok(())
}

fn rationals(v: &[BigRational]) -> Vec<String> {
    v.iter().map(ToString::to_string).collect()
}

fn matrix(m: &[Vec<BigRational>]) -> Vec<Vec<String>> {
    m.iter().map(|r| rationals(r)).collect()
}

fn roa(args: RoaArgs) -> Result<()> {
    let (map_text, z_text) = match (&args.example, &args.map, &args.fixed_point) {
        (Some(name), _, _) => {
            let (m, z, _) = safeswitch::examples::find(name).with_context(|| {
                format!("no built-in example named {name:?} (see `safeswitch examples`)")
            })?;
            (m.to_string(), z.to_string())
        }
        (None, Some(m), Some(z)) => (m.clone(), z.clone()),
        _ => bail!("give --example NAME, or --map and --fixed-point"),
    };
    let map = parse_map(&map_text)?;
    let fixed_point = parse_vector(&z_text)?;
    check_map_limits("--map", &map, &fixed_point)?;
    let mut options = BasinOptions::default();
    if let Some(d) = &args.decay {
        options.decay = Some(parse_vector(d)?.pop().context("empty --decay")?);
    }
    if let Some(p) = &args.lyapunov {
        options.lyapunov = Some(p.split(';').map(parse_vector).collect::<Result<_, _>>()?);
    }
    let basin = certify_basin(&map, &fixed_point, &options)?;
    // The producer already ran the kernel; run it once more here, visibly, on exactly what is
    // reported and written.
    let cert = &basin.certificate;
    kernel::check_basin(cert, &kernel::Limits::default())
        .context("the exact kernel rejected the certificate")?;

    println!("map:            {map_text}");
    println!("fixed point z*: ({})", rationals(&fixed_point).join(", "));
    println!(
        "spectral radius of the Jacobian at z*: {:.6}",
        basin.spectral_radius
    );
    println!("V(z) = (z−z*)ᵀP(z−z*), P = {:?}", matrix(&cert.lyapunov));
    println!("linear decay rate of V: {:.6}", basin.linear_decay);
    println!(
        "decay λ:        {} ({:.6})",
        cert.decay,
        to_f64(&cert.decay)
    );
    println!(
        "certified level c: {} ({:.9})",
        cert.level,
        to_f64(&cert.level)
    );
    if let Some(h) = basin.float_upper_level {
        println!("smallest level found infeasible (floating point, not a proof): {h:.9}");
    }
    if basin.iterates.len() > 1 {
        let areas: Vec<String> = basin
            .iterates
            .iter()
            .map(|c| format!("{:.4}", safeswitch::basin::volume(c)))
            .collect();
        println!(
            "shape search (V–s alternation): {} kernel-checked iterates, {} of {{V ≤ c}}: {}",
            basin.iterates.len(),
            if fixed_point.len() == 2 {
                "area"
            } else {
                "volume"
            },
            areas.join(" → ")
        );
    } else {
        println!(
            "{} of {{V ≤ c}}: {:.4}",
            if fixed_point.len() == 2 {
                "area"
            } else {
                "volume"
            },
            safeswitch::basin::volume(cert)
        );
    }
    println!(
        "Gram blocks: S {}×{}, Q {}×{}; SDPs solved: {}",
        cert.multiplier.basis.len(),
        cert.multiplier.basis.len(),
        cert.remainder.basis.len(),
        cert.remainder.basis.len(),
        basin.sdp_solves
    );
    println!(
        "kernel: ACCEPTED — V(ρ(z)) ≤ λ·V(z) for every z with V(z) ≤ c (exact rational check)"
    );

    if let Some(out) = &args.out {
        let poly = |p: &kernel::Poly| {
            p.terms()
                .map(|(e, c)| json!({"exponents": e, "coefficient": c.to_string()}))
                .collect::<Vec<_>>()
        };
        let doc = json!({
            "kind": "safeswitch basin certificate (pre-release format)",
            "map": cert.map.iter().map(poly).collect::<Vec<_>>(),
            "fixed_point": rationals(&cert.fixed_point),
            "lyapunov": matrix(&cert.lyapunov),
            "decay": cert.decay.to_string(),
            "level": cert.level.to_string(),
            "multiplier": {"basis": cert.multiplier.basis, "gram": matrix(&cert.multiplier.matrix)},
            "remainder": {"basis": cert.remainder.basis, "gram": matrix(&cert.remainder.matrix)},
        });
        let mut bytes = serde_json::to_vec_pretty(&doc)?;
        bytes.push(b'\n');
        safeswitch::io::write_atomic(out, &bytes)
            .with_context(|| format!("cannot write {}", shown_path(out)))?;
        println!("wrote {}", shown_path(out));
    }
    Ok(())
}

/// The kernel's size limits on a map and its fixed point, checked before any SDP is solved
/// (the kernel would refuse the certificate at the end otherwise, after all the work).
fn check_map_limits(
    what: &str,
    map: &[safeswitch::poly::Polynomial<BigRational>],
    fixed_point: &[BigRational],
) -> Result<()> {
    let kmap: Vec<kernel::Poly> = map
        .iter()
        .map(safeswitch::sos::round::kernel_poly)
        .collect();
    kernel::check_map_limits(&kmap, fixed_point, &kernel::Limits::default()).map_err(|e| {
        anyhow::anyhow!(
            "{what}: refused before solving, the exact kernel would not accept it: {e} \
             (kernel/src/limits.rs)"
        )
    })
}

/// A library file, read with a bound; names with control characters (which the kernel would
/// refuse in the certificate) are refused here, before any work, shown escaped.
fn load_library(path: &std::path::Path) -> Result<safeswitch::library::Library> {
    let bytes = safeswitch::io::read_bounded(path, safeswitch::io::MAX_MODEL_BYTES)
        .with_context(|| format!("cannot read {}", shown_path(path)))?;
    let lib = match safeswitch::library::parse(&bytes, &shown_path(path)) {
        Ok(lib) => lib,
        Err(e) if String::from_utf8_lossy(&bytes).contains("model_version") => bail!(
            "{}: this looks like a sampled library (it has model_version); certify it with \
             --sampler CMD or --samples ROWS (docs/sampler-protocol.md) ({e})",
            shown_path(path)
        ),
        Err(e) => return Err(e.into()),
    };
    let bad = |s: &str| s.chars().any(kernel::body::is_forbidden_char);
    if bad(&lib.name) {
        bail!(
            "{}: the library name \"{}\" contains a control character (names may not)",
            shown_path(path),
            shown(&lib.name)
        );
    }
    if let Some(p) = lib.primitives.iter().find(|p| bad(&p.name)) {
        bail!(
            "{}: the primitive name \"{}\" contains a control character (names may not)",
            shown_path(path),
            shown(&p.name)
        );
    }
    for p in &lib.primitives {
        check_map_limits(
            &format!("{}: primitive {}", shown_path(path), shown(&p.name)),
            &p.map,
            &p.fixed_point,
        )?;
    }
    Ok(lib)
}

/// `cert.json` → `cert.pub`.
fn pub_beside(cert: &std::path::Path) -> PathBuf {
    cert.with_extension("pub")
}

fn keygen(out: &std::path::Path) -> Result<()> {
    use safeswitch::cert::envelope::{generate_key, write_key_pair};
    let key = generate_key();
    let pub_path = write_key_pair(out, &key)?;
    let id = kernel::envelope::key_id(&key.verifying_key().to_bytes());
    println!(
        "wrote secret key {} (mode 0600) and public key {}",
        shown_path(out),
        shown_path(&pub_path)
    );
    println!("key id {id}");
    Ok(())
}

fn f(x: &BigRational) -> f64 {
    to_f64(x)
}

/// Seals `body` with `key`, checks the envelope exactly as `verify` will, and writes it to `out`
/// and its public key beside it (each atomically); returns the key's path.
fn seal_check_write(
    body: &serde_json::Value,
    key: &ed25519_dalek::SigningKey,
    out: &std::path::Path,
) -> Result<PathBuf> {
    use safeswitch::cert::envelope::seal;
    let envelope = seal(body, key).context("cannot canonicalise the certificate body")?;
    let public = key.verifying_key().to_bytes();
    kernel::verify::verify_envelope(&envelope, &public, &kernel::Limits::default())
        .context("the kernel rejected the certificate just produced (a producer bug)")?;
    let pub_path = pub_beside(out);
    safeswitch::io::write_atomic(out, &envelope)
        .with_context(|| format!("cannot write {}", shown_path(out)))?;
    safeswitch::io::write_atomic(
        &pub_path,
        kernel::envelope::format_public_key(&public).as_bytes(),
    )
    .with_context(|| format!("cannot write {}", shown_path(&pub_path)))?;
    Ok(pub_path)
}

fn certify(args: CertifyArgs) -> Result<()> {
    use safeswitch::cert::envelope::{generate_key, read_signing_key};
    // Read the key before the (longer) computation, so a bad key fails fast.
    let (key, ephemeral) = match &args.key {
        Some(k) => (read_signing_key(k)?, false),
        None => (generate_key(), true),
    };
    let mode = args
        .lyapunov
        .as_deref()
        .map(|m| safeswitch::library::LyapunovMode::parse(m).expect("clap checked it"));
    let switching = args
        .switching
        .as_deref()
        .map(|m| safeswitch::library::SwitchingTarget::parse(m).expect("clap checked it"));
    let decay = args
        .decay
        .as_deref()
        .map(|d| {
            safeswitch::rational::parse_rational(d)
                .map_err(|e| anyhow::anyhow!("--decay {d:?}: {e}"))
                .and_then(|q| {
                    use num_traits::{One, Signed};
                    if q.is_positive() && q < num_rational::BigRational::one() {
                        Ok(q)
                    } else {
                        Err(anyhow::anyhow!("--decay {d:?}: λ must be in (0, 1)"))
                    }
                })
        })
        .transpose()?;
    if args.sampler.is_some() || args.samples.is_some() {
        return certify_sampled(&args, key, ephemeral);
    }
    let (lib, biped_lib) = match &args.library {
        Some(l) => {
            let mut lib = load_library(l)?;
            if let Some(m) = mode {
                lib.settings.lyapunov = m;
            }
            if let Some(t) = switching {
                lib.settings.switching = t;
            }
            if let Some(d) = &decay {
                lib.settings.decay = Some(d.clone());
            }
            (lib, None)
        }
        None => {
            println!(
                "no --library given: certifying the built-in biped library (models/biped3d.urdf, \
                 models/biped3d-gaits.toml); sample cache {}",
                safeswitch::fit::Cache::default_dir().display()
            );
            let b = build_biped_library(
                args.lyapunov.as_deref(),
                args.switching.as_deref(),
                args.decay.as_deref(),
            )?;
            (b.library.clone(), Some(b))
        }
    };
    // the biped library was certified while its regions were grown: the same (deterministic)
    // result, not computed twice
    let c = match biped_lib.as_ref().and_then(|b| b.certified.clone()) {
        Some(c) => c,
        None => {
            eprintln!(
                "certifying {} primitives: basins by SoS (Lyapunov mode {}), then the switching bounds …",
                lib.primitives.len(),
                lib.settings.lyapunov.name()
            );
            safeswitch::certify::certify_library(&lib)?
        }
    };
    let delta_f = safeswitch::rational::to_f64(&c.claims.delta);
    let body = match &biped_lib {
        None => safeswitch::cert::body::body(&lib, &c),
        Some(b) => b.body(&c),
    };
    let pub_path = seal_check_write(&body, &key, &args.out)?;
    let public = key.verifying_key().to_bytes();

    let k = &c.claims;
    print_claims(&lib, &c);
    if let Some(b) = &biped_lib {
        println!();
        println!(
            "{:<6} {:>7} {:>9} {:>6} {:>12} {:>12} {:>18}",
            "gait", "degree", "samples", "fell", "held-out", "e_p", "S [rad/(N·s²)]"
        );
        for e in &b.evidence {
            println!(
                "{:<6} {:>7} {:>9} {:>6} {:>12.3e} {:>12.3e} {:>18.4e}",
                e.name,
                e.fit.degree,
                e.fit.train_samples + e.fit.heldout_samples,
                e.fit.fell,
                e.fit.heldout_max_residual,
                e.fit.residual_bound,
                e.force_sensitivity
            );
        }
        let m = b.margins(delta_f);
        println!(
            "fit residual (empirical) max (e_p + fixed-point shift) = {:.3e} = {:.1}% of δ",
            m.residual_bound,
            100.0 * m.residual_share
        );
        println!();
        println!(
            "{:<6} {:>14} {:>14} {:>14} {:>16}   force gain (empirical; {} segments per stride)",
            "gait",
            "g1 [1/(N·s)]",
            "worst linear",
            "at z*, 2K seg",
            "measured/linear",
            safeswitch::biped::force::SEGMENTS
        );
        for (e, g) in b.evidence.iter().zip(&b.force) {
            let worst = g.states.iter().map(|s| s.worst_linear).fold(0.0, f64::max);
            let ratio = g
                .states
                .iter()
                .map(|s| s.measured / (s.bound * g.probe))
                .fold(0.0, f64::max);
            println!(
                "{:<6} {:>14.4e} {:>14.4e} {:>14.4e} {:>16.3}",
                e.name, g.gain, worst, g.bound_refined, ratio
            );
        }
        if let Some(f) = &k.force {
            println!(
                "force class: every horizontal pelvis force with |F(t)| ≤ F̄ = {:.3} N at every instant \
                 (e + h + g1·F̄ + g2·F̄² ≤ δ checked by the kernel; e, h, g1, g2 empirical)",
                safeswitch::rational::to_f64(&f.bound)
            );
        } else if m.max_integrated_force > 0.0 {
            println!(
                "constant pelvis force still inside δ: |F|·T ≤ {:.3e} N·s (empirical, constant pushes only: \
                 a force that changes sign within a stride can move z further per N·s)",
                m.max_integrated_force
            );
        } else {
            println!(
                "the fit residual alone exceeds δ: the certificate holds for the fitted maps; for the true maps only as evidence"
            );
        }
        println!("sampled regions (grown from the box until the true map stops them):");
        for (k, g) in b.growth.iter().enumerate() {
            let areas: Vec<String> = g.region_areas.iter().map(|a| format!("{a:.4}")).collect();
            let basins: Vec<String> = g.basin_areas.iter().map(|a| format!("{a:.4}")).collect();
            println!(
                "  {k}: region areas [{}], basin areas [{}], δ {}, residual {} — {}",
                areas.join(", "),
                basins.join(", "),
                g.delta.map_or("—".into(), |d| format!("{d:.3e}")),
                g.residual_share
                    .map_or("—".into(), |r| format!("{:.0}% of δ", 100.0 * r)),
                g.outcome
            );
        }
    }
    println!();
    println!(
        "wrote {} and {}",
        shown_path(&args.out),
        shown_path(&pub_path)
    );
    if ephemeral {
        println!(
            "signed with an ephemeral key, id {}",
            kernel::envelope::key_id(&public)
        );
    } else {
        println!("signed with key id {}", kernel::envelope::key_id(&public));
    }
    println!(
        "next: safeswitch verify --cert {} --pubkey {}   (then `simulate --cert …`)",
        shown_path(&args.out),
        shown_path(&pub_path)
    );
    Ok(())
}

/// `certify --sampler CMD --library FILE` or `certify --samples ROWS --library FILE`.
fn certify_sampled(
    args: &CertifyArgs,
    key: ed25519_dalek::SigningKey,
    ephemeral: bool,
) -> Result<()> {
    use safeswitch::sampler::library::{
        Overrides, SampledLibraryFile, certify_with_rows, certify_with_sampler,
    };
    let path = args.library.as_ref().expect("clap requires --library");
    let text = safeswitch::io::read_bounded_text(path, safeswitch::io::MAX_MODEL_BYTES)
        .with_context(|| format!("cannot read {}", shown_path(path)))?;
    let file = SampledLibraryFile::parse(&text, &shown_path(path)).map_err(anyhow::Error::msg)?;
    if let Some(d) = &args.decay {
        safeswitch::rational::parse_rational(d)
            .map_err(|e| anyhow::anyhow!("--decay {d:?}: {e}"))?;
    }
    let overrides = Overrides {
        lyapunov: args.lyapunov.as_deref(),
        switching: args.switching.as_deref(),
        decay: args.decay.as_deref(),
    };
    let t = std::time::Instant::now();
    let lib = match (&args.sampler, &args.samples) {
        (Some(cmd), _) => {
            let cache = safeswitch::fit::Cache::new(safeswitch::fit::Cache::default_dir());
            println!(
                "certifying {} through the sampler `{}` (protocol {}, timeout {} s); sample cache {}",
                shown_path(path),
                shown(cmd),
                safeswitch::sampler::PROTOCOL,
                args.sampler_timeout,
                cache.dir().display()
            );
            certify_with_sampler(
                file,
                cmd,
                std::time::Duration::from_secs_f64(args.sampler_timeout),
                &overrides,
                Some(&cache),
            )
        }
        (None, Some(rows)) => {
            let rows_text = safeswitch::io::read_bounded_text(rows, safeswitch::io::MAX_MODEL_BYTES)
                .with_context(|| format!("cannot read {}", shown_path(rows)))?;
            println!(
                "certifying {} from the rows in {}",
                shown_path(path),
                shown_path(rows)
            );
            certify_with_rows(file, &rows_text, &shown_path(rows), &overrides)
        }
        (None, None) => unreachable!("checked by the caller"),
    }
    .map_err(anyhow::Error::msg)?;
    let c = &lib.grown.certified;
    let body = lib.body();
    let pub_path = seal_check_write(&body, &key, &args.out)?;
    let public = key.verifying_key().to_bytes();
    println!(
        "sampled, fitted and certified {} primitives in {:.1} s ({} sampler requests, {} from the cache)",
        lib.evidence.len(),
        t.elapsed().as_secs_f64(),
        lib.requests,
        lib.evidence
            .iter()
            .filter(|e| e.fit.samples_from_cache)
            .count()
    );
    print_claims(&lib.grown.library, c);
    println!();
    println!(
        "{:<14} {:>7} {:>9} {:>12} {:>12} {:>14} {:>14}",
        "primitive", "degree", "samples", "held-out", "e_p", "spectral rad.", "|∂ρ/∂w| (emp.)"
    );
    for e in &lib.evidence {
        println!(
            "{:<14} {:>7} {:>9} {:>12.3e} {:>12.3e} {:>14.4} {:>14}",
            shown(&e.fit.name),
            e.fit.fit.degree,
            e.fit.fit.train_samples + e.fit.fit.heldout_samples,
            e.fit.fit.heldout_max_residual,
            e.fit.fit.residual_bound,
            e.spectral_radius,
            match (e.input_sensitivity, e.input_probes_fell) {
                (Some(s), Some(0)) => format!("{s:.4e}"),
                (Some(s), Some(k)) => format!("{s:.4e} ({k} fell)"),
                _ => "—".into(),
            }
        );
    }
    let residual = safeswitch::sampled::residual_bound(&lib.grown.fits);
    println!(
        "fit residual (empirical) max (e_p + fixed-point shift) = {:.3e} = {:.1}% of δ",
        residual,
        100.0 * residual / f(&c.claims.delta)
    );
    println!("sampled regions:");
    for (k, g) in lib.grown.growth.iter().enumerate() {
        println!(
            "  {k}: δ {} — {}",
            g.delta.map_or("—".into(), |d| format!("{d:.3e}")),
            g.outcome
        );
    }
    println!();
    println!(
        "wrote {} and {}",
        shown_path(&args.out),
        shown_path(&pub_path)
    );
    println!(
        "signed with {}key id {}",
        if ephemeral { "an ephemeral " } else { "" },
        kernel::envelope::key_id(&public)
    );
    Ok(())
}

/// The library's basins and the certified claims, as `certify` prints them.
fn print_claims(lib: &safeswitch::library::Library, c: &safeswitch::certify::Certified) {
    let k = &c.claims;
    println!("library: {} (sha256 {})", shown(&lib.name), lib.sha256);
    println!();
    println!(
        "{:<14} {:>24} {:>28} {:>10} {:>14} {:>12} {:>8}",
        "primitive", "z*", "eigenvalues of Dρ(z*)", "λp", "cp", "area", "SDPs"
    );
    for (i, b) in c.basins.iter().enumerate() {
        let z: Vec<String> = b
            .certificate
            .fixed_point
            .iter()
            .map(|x| format!("{:.4}", f(x)))
            .collect();
        let e = fmt_eigenvalues(&c.floats.eigenvalues[i]);
        println!(
            "{:<14} {:>24} {:>28} {:>10} {:>14.6} {:>12.6} {:>8}",
            shown(&k.names[i]),
            format!("({})", z.join(", ")),
            e.join(", "),
            b.certificate.decay.to_string(),
            f(b.level()),
            safeswitch::basin::volume(&b.certificate),
            b.sdp_solves
        );
    }
    println!();
    println!("λ  = {} ({:.6})   common decay", k.decay, f(&k.decay));
    println!("κ  = {} ({:.6})", k.kappa, f(&k.kappa));
    println!(
        "ω  = {:.9}   (certified bound; exact ω(κ) = {:.9})",
        f(&k.omega),
        c.floats.omega_exact
    );
    println!("μ  = {:.9}   (= ω/κ)", f(&k.mu));
    println!("r* = {:.9}   (M(r*) ⊂ ∩ int Bp)", f(&k.r_star));
    println!("N̄0 = {}   (ln(r*/ω)/ln μ = {:.4})", k.n0, c.floats.n0_real);
    println!("ε  = {} ({:.6})", k.epsilon, f(&k.epsilon));
    println!(
        "N̄a = {}/{} = {:.4}   (ln μ / ln(ε/λ) = {:.4}){}",
        k.na_num,
        k.na_den,
        f64::from(k.na_num) / f64::from(k.na_den),
        c.floats.na_real,
        if k.na_num <= k.na_den {
            "  → switching at every stride is safe"
        } else {
            ""
        }
    );
    println!(
        "δ  = {:.6e}   (disturbance margin, |d| ≤ δ in z)",
        f(&k.delta)
    );
}

fn verify(cert: &std::path::Path, pubkey: Option<&std::path::Path>) -> Result<()> {
    let v = verify_file(cert, pubkey)?;
    println!("{}", v.claims.statement());
    Ok(())
}

/// The shared first step of `verify` and `simulate`: key rules, envelope, every obligation.
fn verify_file(
    cert: &std::path::Path,
    pubkey: Option<&std::path::Path>,
) -> Result<kernel::verify::Verified> {
    let bytes = safeswitch::io::read_bounded(cert, safeswitch::io::MAX_CERTIFICATE_BYTES)
        .with_context(|| format!("cannot read the certificate {}", shown_path(cert)))?;
    let (key_path, pinned) = match pubkey {
        Some(p) => (p.to_path_buf(), true),
        None => (pub_beside(cert), false),
    };
    if !pinned {
        println!(
            "note: no --pubkey given; using {} from beside the certificate. This shows the file is \
             self-consistent, not who made it — pass --pubkey with a key you trust.",
            shown_path(&key_path)
        );
    }
    let key = safeswitch::cert::envelope::read_public_key(&key_path)?;
    match kernel::verify::verify_envelope(&bytes, &key, &kernel::Limits::default()) {
        Ok(v) => {
            println!("VERIFIED (key id {})", kernel::envelope::key_id(&key));
            Ok(v)
        }
        Err(e) => bail!("REJECTED: {e}"),
    }
}

fn simulate(args: SimulateArgs) -> Result<()> {
    use safeswitch::sim::{self, BatchSettings, Disturbance, Switching};
    let kind = match args.disturbance_kind.as_deref() {
        None | Some("all") => None,
        Some("random") => Some(Disturbance::Random),
        Some("constant") => Some(Disturbance::Constant),
        Some("adversarial") => Some(Disturbance::Adversarial),
        Some(other) => unreachable!("clap checked --disturbance-kind {other:?}"),
    };
    let v = verify_file(&args.cert, args.pubkey.as_deref())?;
    let mut sys = sim::System::new(&v.certificate, &v.claims);
    let is_biped = v.info.model["kind"]
        .as_str()
        .is_some_and(|k| k.contains("biped"));
    if is_biped {
        sys = sys.with_truths(biped_truths(&v, args.full_order)?);
        println!(
            "biped certificate: strides run on the TRUE stride maps ({}), not on the certified fits",
            if args.full_order {
                "18-state full-order closed loop"
            } else {
                "zero dynamics"
            }
        );
    } else if args.full_order || args.leader.is_some() {
        bail!("--full-order and --leader apply to biped certificates only");
    }
    if let Some(kind) = &args.leader {
        return leader_experiment(&v, &sys, kind, &args);
    }
    // The largest F inside the certificate: for fitted maps, the true map is the certified one
    // disturbed by up to e_p (+ the fixed-point shift), which uses part of δ (empirical).
    let f_inside = if is_biped {
        let share = v.info.evidence["margins"]["residual_share"]
            .as_str()
            .and_then(|x| x.parse::<f64>().ok())
            .unwrap_or(f64::INFINITY);
        println!(
            "the fits' residual bound uses {:.1}% of δ (empirical): disturbances up to {:.3}·δ are inside",
            100.0 * share,
            (1.0 - share).max(0.0)
        );
        (1.0 - share).max(0.0)
    } else {
        1.0
    };
    if let (true, None, Some(f)) = (is_biped, args.force, &v.claims.force) {
        let fbar = safeswitch::rational::to_f64(&f.bound);
        println!(
            "this certificate states a force class (|F(t)| ≤ F̄ = {fbar:.3} N): `--force {fbar:.3}` drives the true maps with force profiles instead"
        );
    }
    let factor = if args.force.is_some() {
        0.0
    } else {
        args.disturbance.unwrap_or(f_inside)
    };
    let mut kind = kind;
    let force_inside = match args.force {
        None => true,
        Some(f) => {
            if !is_biped {
                bail!("--force applies to biped certificates only");
            }
            let fbar = v
                .claims
                .force
                .as_ref()
                .map(|b| safeswitch::rational::to_f64(&b.bound));
            match fbar {
                Some(fb) => println!(
                    "force profiles |F(t)| ≤ {f} N on the true maps; the certificate's force bound F̄ = {fb:.3} N"
                ),
                None => println!(
                    "force profiles |F(t)| ≤ {f} N on the true maps; the certificate states no force bound"
                ),
            }
            let model = force_model(&v, &sys, f)?;
            sys = sys.with_force(model);
            kind = match args.force_kind.as_deref() {
                None | Some("all") => None,
                Some("random") => Some(Disturbance::Force(sim::ForceKind::Random)),
                Some("bang-bang") => Some(Disturbance::Force(sim::ForceKind::BangBang)),
                Some("adversarial") => Some(Disturbance::Force(sim::ForceKind::Adversarial)),
                Some(other) => unreachable!("clap checked --force-kind {other:?}"),
            };
            fbar.is_some_and(|fb| f <= fb)
        }
    };
    // The true biped maps cost ~5–10 ms a stride: the polynomial defaults (2 million strides)
    // would run for hours, so a biped certificate gets smaller defaults, said so.
    let (default_runs, default_strides) = if is_biped { (200, 20) } else { (10_000, 200) };
    let runs = args.runs.unwrap_or(default_runs);
    let strides = args.strides.unwrap_or(default_strides);
    let defaults_note = match (is_biped, args.runs.is_none(), args.strides.is_none()) {
        (true, true, true) => " (the biped defaults: no --runs or --strides given)",
        (true, true, false) => " (--runs: the biped default)",
        (true, false, true) => " (--strides: the biped default)",
        _ => "",
    };
    let settings = BatchSettings {
        runs,
        strides,
        seed: args.seed,
        disturbance_factor: factor,
        ignore_dwell: args.ignore_dwell,
        disturbance: kind,
        force_profiles: args.force.is_some(),
    };
    let inside = !args.ignore_dwell && factor <= f_inside && force_inside;
    let what = match args.force {
        Some(f) => format!("force profiles |F(t)| ≤ {f} N"),
        None => format!(
            "disturbances |d| ≤ {}·δ = {:.3e}",
            shown_factor(factor),
            factor * sys.delta
        ),
    };
    println!(
        "simulating {} runs × {} strides{defaults_note}, seed {}, {what}{} — {} the certificate",
        runs,
        strides,
        args.seed,
        if args.ignore_dwell {
            ", switching at every stride (dwell time ignored)"
        } else {
            ""
        },
        if inside { "inside" } else { "OUTSIDE" }
    );
    // An estimate before starting: a few strides timed at the fixed points, times the strides
    // to run, over the threads the batch uses.
    let per_stride = seconds_per_stride(&sys);
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(runs);
    let total_strides = runs as f64 * strides as f64;
    let estimate = total_strides * per_stride / threads as f64;
    println!(
        "estimated run time: {} ({} strides at {} each, timed at the fixed points, on {threads} threads)",
        fmt_seconds(estimate),
        runs * strides,
        fmt_seconds(per_stride)
    );
    let bar = run_progress_bar(runs as u64);
    let t = std::time::Instant::now();
    let report = sim::batch(
        &sys,
        &settings,
        Some(&|done: usize| bar.set_position(done as u64)),
    );
    bar.finish_and_clear();
    let elapsed = t.elapsed().as_secs_f64();
    println!(
        "escapes from ∩ int Bp: {} of {} runs{}",
        report.escapes,
        report.runs,
        report
            .first_escape
            .map(|(i, k)| format!(" (first: run {i}, stride {k})"))
            .unwrap_or_default()
    );
    println!(
        "largest max_p Vp(z)/cp: {:.6} (must stay < 1)",
        report.max_basin_ratio
    );
    println!(
        "largest Vσ(k)(z_k): {:.6e}; certified bound μ^N̄0·(ω + (ε/λ)α(δ)/(1−ε)) = {:.6e}",
        report.max_w, sys.bound
    );
    println!(
        "switches: {} in all, at most {} in one run ({} greedy runs switching whenever the bucket allows); runs breaking ADT: {}",
        report.total_switches,
        report.max_switches_in_a_run,
        report.greedy_runs,
        report.inadmissible_runs
    );
    println!(
        "ran {runs} runs × {strides} strides in {} ({:.0} strides/s; estimated {})",
        fmt_seconds(elapsed),
        total_strides / elapsed.max(1e-9),
        fmt_seconds(estimate)
    );
    if let Some(path) = &args.svg {
        let mut traces = Vec::new();
        for i in 0..6.min(runs) {
            let mut rng = sim::rng::Rng::stream(args.seed, i as u64);
            let switching = if args.ignore_dwell {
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
                &sys,
                &z0,
                &signal,
                d,
                factor * sys.delta,
                &mut rng,
                Some(&mut trace),
            );
            traces.push(trace);
        }
        let name = args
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
                safeswitch::io::write_atomic(path, svg.as_bytes())
                    .with_context(|| format!("cannot write {}", shown_path(path)))?;
                println!("wrote {}", shown_path(path));
            }
            None => println!("no figure: the state is not two-dimensional"),
        }
    }
    if let Some(path) = &args.out {
        let doc = json!({
            "kind": "safeswitch simulation report (empirical evidence, not a certificate)",
            "certificate": args.cert.display().to_string(),
            "runs": report.runs, "strides": report.strides, "seed": args.seed,
            "disturbance_factor": factor, "delta": sys.delta,
            "ignore_dwell": args.ignore_dwell,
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
        safeswitch::io::write_atomic(path, &bytes)
            .with_context(|| format!("cannot write {}", shown_path(path)))?;
        println!("wrote {}", shown_path(path));
    }
    if inside && report.escapes > 0 {
        bail!(
            "{} runs escaped although they were inside the certificate: the certificate is wrong",
            report.escapes
        );
    }
    Ok(())
}

/// Seconds per stride of `sys`'s maps (the true ones where it has them), timed at the fixed
/// points: at least three strides of each primitive, and at least 2 ms in all.
fn seconds_per_stride(sys: &safeswitch::sim::System) -> f64 {
    let mut out = vec![0.0; sys.n];
    let t = std::time::Instant::now();
    let mut k = 0usize;
    while k < 3 * sys.prims.len() || (k < 100_000 && t.elapsed().as_secs_f64() < 0.002) {
        let p = &sys.prims[k % sys.prims.len()];
        match (&sys.force, &p.truth) {
            // a force profile switches 32 times a stride: time it as it will run
            (Some(f), Some(safeswitch::sim::Truth(tr))) => {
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

/// `0.35 ms`, `12.4 s`, `3 min 20 s`, `2 h 05 min`.
fn fmt_seconds(s: f64) -> String {
    if s < 1.0 {
        format!("{:.2} ms", 1e3 * s)
    } else if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{} min {:02} s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!(
            "{} h {:02} min",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64
        )
    }
}

/// Progress of a batch of runs on a terminal (stderr): rate and ETA, redrawn every second;
/// hidden off a terminal (the summary line after the batch says what was run and how fast).
fn run_progress_bar(runs: u64) -> indicatif::ProgressBar {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let style = ProgressStyle::with_template(
        "[{bar:40}] {pos}/{len} runs, {per_sec}, {elapsed_precise} elapsed, eta {eta}",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    let bar =
        ProgressBar::with_draw_target(Some(runs), ProgressDrawTarget::stderr()).with_style(style);
    bar.enable_steady_tick(std::time::Duration::from_secs(1));
    bar
}

/// Eigenvalues `(re, im)` as `0.1234` or `0.1234+0.0567i`.
fn fmt_eigenvalues(e: &[(f64, f64)]) -> Vec<String> {
    e.iter()
        .map(|(re, im)| {
            if im.abs() < 1e-12 {
                format!("{re:.4}")
            } else {
                format!("{re:.4}{im:+.4}i")
            }
        })
        .collect()
}

fn parse_floats(what: &str, text: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|t| {
            let v: f64 = t
                .trim()
                .parse()
                .with_context(|| format!("{what}: `{}` is not a number", t.trim()))?;
            if !v.is_finite() {
                bail!("{what}: `{}` is not finite", t.trim());
            }
            Ok(v)
        })
        .collect()
}

fn load_biped(
    args: &BipedModelArgs,
) -> Result<(
    safeswitch::biped::Biped,
    safeswitch::biped::gait::Posture,
    Vec<safeswitch::biped::Gait>,
)> {
    use safeswitch::biped::{Biped, GaitFile};
    let biped = match &args.urdf {
        Some(p) => Biped::load(p).with_context(|| format!("cannot use {}", shown_path(p)))?,
        None => Biped::builtin(),
    };
    let file = match &args.gaits {
        Some(p) => GaitFile::load(p)?,
        None => GaitFile::builtin(),
    };
    let (posture, gaits) = file.gaits(&biped)?;
    Ok((biped, posture, gaits))
}

/// The paper's Section IV-D on a verified biped certificate.
fn leader_experiment(
    v: &kernel::verify::Verified,
    sys: &safeswitch::sim::System,
    kind: &str,
    args: &SimulateArgs,
) -> Result<()> {
    use safeswitch::biped::leader::{self, Ellipse, LeaderPath, Policy, Scenario};
    use safeswitch::biped::{Biped, GaitFile, Mode};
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
    let free = safeswitch::biped::stride(
        &biped,
        &g1.steps,
        g1.fixed_point,
        &safeswitch::biped::ConstantForce::default(),
        &safeswitch::biped::StepOptions::default(),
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
        other => unreachable!("clap checked --leader {other:?}"),
    };
    let strides = args.strides.unwrap_or(24);
    let mode = if args.full_order {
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
            args.leader_gains.as_deref().unwrap_or("0.3,0.3"),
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
    println!(
        "leader: {kind}, speed {speed:.3} m/s, gains K = {} N/m, N = {} N·s/m, {strides} strides",
        paper.gains.k, paper.gains.n
    );
    let fell = |f: &Option<(usize, safeswitch::biped::Fell)>| match f {
        None => String::new(),
        Some((k, e)) => format!("  (FELL at stride {k}: {e})"),
    };
    println!(
        "G1 alone:            final lateral error {:+.3} m, max {:.3} m, peak force {:.2} N{}",
        run_single.final_lateral_error,
        run_single.max_lateral_error,
        run_single.peak_force,
        fell(&fell_single)
    );
    let fbar = c
        .force
        .as_ref()
        .map(|f| safeswitch::rational::to_f64(&f.bound));
    let mut verdicts = vec![];
    for (label, run, failed) in [
        ("paper's rule", &run_paper, &fell_paper),
        ("certified supervisor", &run_switch, &fell_switch),
    ] {
        let check = leader::check_run(run, &basins, c.n0, c.na_num, c.na_den);
        println!(
            "{label:<20} final lateral error {:+.3} m, max {:.3} m, max distance {:.3} m, peak force {:.2} N{}",
            run.final_lateral_error,
            run.max_lateral_error,
            run.max_distance,
            run.peak_force,
            fell(failed)
        );
        let signal: String = run
            .signal()
            .iter()
            .map(|s| char::from(b'0' + *s as u8))
            .collect();
        println!(
            "{:<20} σ = {signal}: {} switches, ADT(N̄0 = {}, N̄a = {}/{}) {}; every z inside ∩p Bp: {} (max_p Vp/cp = {:.4}); peak stride impulse {:.3} N·s",
            "",
            check.switches,
            c.n0,
            c.na_num,
            c.na_den,
            if check.admissible {
                "satisfied"
            } else {
                "VIOLATED"
            },
            if check.inside() { "yes" } else { "NO" },
            check.worst_ratio,
            run.strides
                .iter()
                .map(|s| s.impulse_world[0].hypot(s.impulse_world[1]))
                .fold(0.0, f64::max)
        );
        let force = leader::force_verdict(run, fbar);
        println!(
            "{:<20} force: {}",
            "",
            match &force {
                leader::ForceVerdict::Certified { peak, bound } => format!(
                    "every stride's peak |F(t)| ≤ F̄ = {bound:.3} N (largest {peak:.3} N): CERTIFIED \
                     (given the certificate's empirical fit residual and force gain)"
                ),
                leader::ForceVerdict::Observed {
                    peak,
                    bound: Some(b),
                    first_stride,
                } => format!(
                    "peak |F(t)| {peak:.3} N exceeds F̄ = {b:.3} N first at stride {}: OBSERVED, not certified",
                    first_stride.unwrap_or(0)
                ),
                leader::ForceVerdict::Observed { peak, .. } => format!(
                    "peak |F(t)| {peak:.3} N; the certificate states no force bound: OBSERVED, not certified"
                ),
            }
        );
        verdicts.push(failed.is_none() && check.admissible && check.inside());
    }
    let run_switch_gated = &run_switch;
    std::fs::create_dir_all(&args.figures)
        .with_context(|| format!("cannot create {}", shown_path(&args.figures)))?;
    let write = |name: &str, text: String| -> Result<()> {
        let p = args.figures.join(name);
        safeswitch::io::write_atomic(&p, text.as_bytes())
            .with_context(|| format!("cannot write {}", shown_path(&p)))?;
        println!("wrote {}", shown_path(&p));
        Ok(())
    };
    write(
        &format!("leader-{kind}-path.svg"),
        leader::top_view_svg(
            &[
                ("G1 alone", &run_single, &fell_single),
                ("paper's rule", &run_paper, &fell_paper),
                ("certified supervisor", run_switch_gated, &fell_switch),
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
                ("certified supervisor", run_switch_gated),
            ],
            &format!("leader ({kind}): switching signal σ(k)"),
        ),
    )?;
    let trace: Vec<(usize, Vec<f64>)> = run_switch_gated
        .strides
        .iter()
        .map(|s| (s.gait, s.z.to_vec()))
        .collect();
    if let Some(fig) =
        safeswitch::sim::svg::figure(sys, &[trace], &format!("leader ({kind}): z on the basins"))
    {
        write(&format!("leader-{kind}-basins.svg"), fig)?;
    }
    if !verdicts[1] {
        bail!("the certified supervisor's run left what the certificate covers");
    }
    Ok(())
}

/// The true stride maps of a biped certificate's primitives (the built-in robot and gaits,
/// which must be the ones the certificate was made from).
/// The force profiles of `simulate --force`: each gait's impulse response at its fixed point.
fn force_model(
    v: &kernel::verify::Verified,
    sys: &safeswitch::sim::System,
    bound: f64,
) -> Result<safeswitch::sim::ForceModel> {
    use safeswitch::biped::force::{PROBE_STEP, SEGMENTS, impulse_response};
    use safeswitch::biped::{Biped, ConstantForce, GaitFile, StepOptions, stride};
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
    Ok(safeswitch::sim::ForceModel {
        bound,
        segments: SEGMENTS,
        responses,
    })
}

fn biped_truths(
    v: &kernel::verify::Verified,
    full_order: bool,
) -> Result<Vec<safeswitch::sim::Truth>> {
    use safeswitch::biped::library::{BipedLibrarySettings, is_builtin_model, model_hash};
    use safeswitch::biped::{Biped, GaitFile, Mode, StepOptions};
    let file = GaitFile::builtin();
    let have = v.info.model["sha256"].as_str().unwrap_or("");
    if !is_builtin_model(&file, have) {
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
            let nominal = safeswitch::biped::stride(
                &biped,
                &gait.steps,
                gait.fixed_point,
                &safeswitch::biped::ConstantForce::default(),
                &StepOptions::default(),
            )
            .with_context(|| format!("gait {}: the stride from its fixed point fell", gait.name))?;
            Ok(safeswitch::sim::Truth(std::sync::Arc::new(
                safeswitch::primitive::BipedGait {
                    biped: biped.clone(),
                    gait: gait.clone(),
                    options: options.clone(),
                    force_segments: safeswitch::biped::force::SEGMENTS,
                    segment_time: nominal.duration / safeswitch::biped::force::SEGMENTS as f64,
                },
            )))
        })
        .collect()
}

/// The built-in biped library: sample (cached), fit, and assemble the primitives.
fn build_biped_library(
    lyapunov: Option<&str>,
    switching: Option<&str>,
    decay: Option<&str>,
) -> Result<safeswitch::biped::library::BipedLibrary> {
    use safeswitch::biped::library::{BipedLibrarySettings, build};
    use safeswitch::biped::{Biped, GaitFile};
    let biped = Biped::builtin();
    let file = GaitFile::builtin();
    let (_, gaits) = file.gaits(&biped)?;
    let cache = safeswitch::fit::Cache::new(safeswitch::fit::Cache::default_dir());
    let t = std::time::Instant::now();
    let mut settings = BipedLibrarySettings::default();
    if let Some(m) = lyapunov {
        settings.lyapunov = m.to_string();
    }
    if let Some(m) = switching {
        settings.switching = m.to_string();
    }
    if let Some(d) = decay {
        settings.decay = Some(d.to_string());
    }
    let lib = build(&biped, &file, &gaits, &settings, Some(&cache)).map_err(anyhow::Error::msg)?;
    let hits = lib.evidence.iter().filter(|e| e.samples_from_cache).count();
    println!(
        "sampled, fitted and certified {} gaits (regions grown) in {:.1} s ({} sampled from the cache)",
        lib.evidence.len(),
        t.elapsed().as_secs_f64(),
        hits
    );
    Ok(lib)
}

fn biped(cmd: BipedCommand) -> Result<()> {
    use safeswitch::biped::report::{dynamics_json, summarise};
    use safeswitch::biped::{ConstantForce, Mode, StepOptions, stride};
    match cmd {
        BipedCommand::Gaits { model, json } => {
            let (biped, _, gaits) = load_biped(&model)?;
            let file = match &model.gaits {
                Some(p) => safeswitch::biped::GaitFile::load(p)?,
                None => safeswitch::biped::GaitFile::builtin(),
            };
            let opts = StepOptions {
                detail: true,
                ..StepOptions::default()
            };
            let mut out = vec![];
            for g in &gaits {
                out.push(summarise(&biped, g, &file.limits, &opts).map_err(anyhow::Error::msg)?);
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&out)?);
                return Ok(());
            }
            for s in &out {
                let eig = fmt_eigenvalues(&s.eigenvalues);
                println!("{} — {}", s.name, s.description);
                println!(
                    "  fixed point z* = (q̇1, q̇2) = ({:.6}, {:.6}) rad/s   ‖ρ(z*) − z*‖ = {:.1e}",
                    s.fixed_point[0], s.fixed_point[1], s.residual
                );
                println!(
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
                );
                println!(
                    "  heading change {:+.2}°/stride   speed {:.3} m/s   step length {:.3} m   stride time {:.3} s",
                    s.heading_change_deg, s.speed, s.step_length, s.stride_time
                );
                let t: Vec<String> = s
                    .peak_torques
                    .iter()
                    .zip(&s.torque_limits)
                    .map(|(x, l)| format!("{x:.1}/{l:.0}"))
                    .collect();
                println!("  peak |τ| / limit, q3…q9 [N·m]: {}", t.join(", "));
                println!(
                    "  worst |τ_q3|/(b·F_N) {:.3} (b = {} m)   min normal force {:.1} N ({:.0} % of weight)   worst friction ratio {:.3}",
                    s.worst_roll_ratio,
                    file.limits.foot_half_width,
                    s.min_normal_force,
                    100.0 * s.min_normal_force_share,
                    s.max_friction_ratio
                );
                println!(
                    "  swing foot: highest {:.3} m, lowest over the middle 60 % of the step {:.3} m   cost of transport {:.3}",
                    s.swing_clearance, s.min_mid_clearance, s.cost_of_transport
                );
                let v = s.violations(&file.limits);
                if v.is_empty() {
                    println!("  every physical limit kept");
                } else {
                    let v: Vec<String> = v.iter().map(ToString::to_string).collect();
                    println!("  BREAKS: {}", v.join("; "));
                }
            }
            Ok(())
        }
        BipedCommand::Map {
            model,
            gait,
            z,
            force,
            full_order,
        } => {
            let (biped, _, gaits) = load_biped(&model)?;
            let g = gaits.iter().find(|g| g.name == gait).with_context(|| {
                let names: Vec<&str> = gaits.iter().map(|g| g.name.as_str()).collect();
                format!("no gait `{gait}` (have: {})", names.join(", "))
            })?;
            let zv = parse_floats("--z", &z)?;
            if zv.len() != 2 {
                bail!("--z needs two numbers, q̇1,q̇2");
            }
            let f = match &force {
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
                mode: if full_order {
                    Mode::FullOrder
                } else {
                    Mode::ZeroDynamics
                },
                ..StepOptions::default()
            };
            match stride(&biped, &g.steps, [zv[0], zv[1]], &ConstantForce(f), &opts) {
                Ok(r) => {
                    println!(
                        "{}",
                        serde_json::to_string_pretty(&json!({
                            "gait": g.name,
                            "z": zv,
                            "force": f,
                            "model": if full_order { "full-order" } else { "zero-dynamics" },
                            "outcome": "stride",
                            "rho": r.z,
                            "stride_time": r.duration,
                            "heading_change_deg": r.heading_change.to_degrees(),
                            "displacement": [r.displacement.x, r.displacement.y],
                        }))?
                    );
                    Ok(())
                }
                Err(fell) => {
                    println!(
                        "{}",
                        serde_json::to_string_pretty(&json!({
                            "gait": g.name, "z": zv, "force": f,
                            "outcome": "fell", "reason": fell.to_string(),
                        }))?
                    );
                    bail!("the robot fell: {fell}")
                }
            }
        }
        BipedCommand::Dynamics { urdf, q, qd } => {
            let model = match &urdf {
                Some(p) => safeswitch::rbd::Model::from_urdf_file(p)
                    .with_context(|| format!("cannot use {}", shown_path(p)))?,
                None => safeswitch::rbd::biped3d(),
            };
            let qv = parse_floats("--q", &q)?;
            let qdv = match &qd {
                Some(t) => parse_floats("--qd", t)?,
                None => vec![0.0; model.dof()],
            };
            let v = dynamics_json(&model, &qv, &qdv).map_err(anyhow::Error::msg)?;
            println!("{}", serde_json::to_string_pretty(&v)?);
            Ok(())
        }
        BipedCommand::Design {
            out,
            evals,
            turn,
            from,
            turns_only,
            control_only,
        } => {
            if !(turn.is_finite() && (0.0..=60.0).contains(&turn)) {
                bail!("--turn must be between 0 and 60 degrees, got {turn}");
            }
            let biped = safeswitch::biped::Biped::builtin();
            // the design's own tolerance (tighter than the simulation default), fixed so that
            // the command reproduces models/biped3d-gaits.toml
            let opts = StepOptions {
                ode: safeswitch::ode::Options {
                    rtol: 1e-11,
                    atol: 1e-12,
                    ..safeswitch::ode::Options::default()
                },
                ..StepOptions::default()
            };
            let start = match &from {
                Some(p) => safeswitch::biped::GaitFile::load(p)?,
                None => safeswitch::biped::GaitFile::builtin(),
            };
            if control_only {
                let file =
                    safeswitch::biped::design::redesign_controls(&biped, &start, &opts, |m| {
                        eprintln!("{m}")
                    })
                    .map_err(anyhow::Error::msg)?;
                safeswitch::io::write_atomic(&out, file.to_toml().as_bytes())
                    .with_context(|| format!("cannot write {}", shown_path(&out)))?;
                println!("wrote {}", shown_path(&out));
                return Ok(());
            }
            let g1 = start
                .gaits
                .iter()
                .find(|g| g.name == "G1")
                .context("the starting gait file has no G1")?;
            let file = safeswitch::biped::design::design_library(
                &biped,
                &start.posture,
                &g1.steps,
                turn,
                evals,
                turns_only,
                &opts,
                |m| eprintln!("{m}"),
            )
            .map_err(anyhow::Error::msg)?;
            safeswitch::io::write_atomic(&out, file.to_toml().as_bytes())
                .with_context(|| format!("cannot write {}", shown_path(&out)))?;
            println!("wrote {}", shown_path(&out));
            Ok(())
        }
    }
}
