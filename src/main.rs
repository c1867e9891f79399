//! `safeswitch`: certify safe switching among gait primitives.
//!
//! The binary parses arguments, calls a job of [`safeswitch::jobs`] and prints its report —
//! as text, or with `--json` as one JSON document on stdout (the text said while working then
//! goes to stderr).

use anyhow::Result;
use clap::{Parser, Subcommand};
use safeswitch::io::shown;
use safeswitch::jobs::{
    self, Console, Report,
    biped::{DesignOptions, DynamicsOptions, GaitsOptions, MapOptions},
    certify::CertifyOptions,
    keygen::KeygenOptions,
    roa::RoaOptions,
    simulate::SimulateOptions,
    verify::VerifyOptions,
};

#[derive(Parser)]
#[command(
    name = "safeswitch",
    version,
    about = "Certified safe switching among dynamical movement primitives (the gaits of a 3D biped)",
    after_help = WORKFLOW
)]
struct Cli {
    /// Print the report as one JSON document on stdout (machine-readable); the text said while
    /// working goes to stderr.
    #[arg(long, global = true)]
    json: bool,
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
keygen (a key for certify --key), examples. `safeswitch COMMAND --help` describes each flag.
Every command takes --json (one JSON document on stdout).";

#[derive(Subcommand)]
enum Command {
    /// Make an Ed25519 signing key: the secret at KEY (mode 0600) and the public key at KEY.pub.
    Keygen(KeygenOptions),
    /// Certify a primitive library: basins, switching bounds, signed certificate.
    Certify(CertifyOptions),
    /// Verify a certificate: signature and every exact claim, by the kernel.
    Verify(VerifyOptions),
    /// Certify a basin of attraction {V ≤ c} of a polynomial map around its fixed point, with
    /// an SoS certificate checked by the exact kernel.
    Roa(RoaOptions),
    /// Validate a certificate by simulation: random admissible switching, disturbances, on the
    /// true maps of the primitives.
    Simulate(SimulateOptions),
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
    Gaits(GaitsOptions),
    /// One stride of the restricted Poincaré map: ρp(z, F).
    Map(MapOptions),
    /// D(q), the bias vector C(q,q̇)q̇ + G(q) and the joint order, as JSON.
    Dynamics(DynamicsOptions),
    /// Re-run the gait design (Nelder–Mead on the constraint shapes) and write a gait file.
    Design(DesignOptions),
}

fn main() {
    let cli = Cli::parse();
    let console = Console::new(cli.json);
    let json = cli.json;
    let result = match cli.command {
        Command::Keygen(o) => jobs::keygen::keygen(&o).and_then(|r| emit(json, &r)),
        Command::Certify(o) => jobs::certify::certify(&o, &console).and_then(|r| emit(json, &r)),
        Command::Verify(o) => jobs::verify::verify(&o, &console).and_then(|r| emit(json, &r)),
        Command::Roa(o) => jobs::roa::roa(&o).and_then(|r| emit(json, &r)),
        Command::Simulate(o) => jobs::simulate::simulate(&o, &console).and_then(|r| emit(json, &r)),
        Command::Examples => emit(json, &jobs::examples::examples()),
        Command::Biped(cmd) => match cmd {
            BipedCommand::Gaits(o) => jobs::biped::gaits(&o).and_then(|r| emit(json, &r)),
            BipedCommand::Map(o) => jobs::biped::map(&o).and_then(|r| emit(json, &r)),
            BipedCommand::Dynamics(o) => jobs::biped::dynamics(&o).and_then(|r| emit(json, &r)),
            BipedCommand::Design(o) => {
                jobs::biped::design(&o, &console).and_then(|r| emit(json, &r))
            }
        },
    };
    if let Err(e) = result {
        eprintln!("error: {}", error_message(&e));
        std::process::exit(1);
    }
}

/// Prints the report (its text, or with `--json` one pretty JSON document), then fails with
/// its failure if it has one.
fn emit<R: Report>(json: bool, report: &R) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(report)?);
    } else {
        print!("{report}");
    }
    match report.failure() {
        Some(why) => Err(anyhow::Error::msg(why)),
        None => Ok(()),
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
