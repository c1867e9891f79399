//! The built-in 3D biped behind the sampler protocol (docs/sampler-protocol.md): a sampler
//! like any user's, for `safeswitch certify --sampler … --library examples/biped-sampler.toml`.
//!
//! ```sh
//! cargo build --release --example biped_sampler
//! cargo run --release -- certify --sampler target/release/examples/biped_sampler \
//!     --library examples/biped-sampler.toml --out cert.json
//! ```
//!
//! It answers each request `{"primitive": "G1", "z": [q̇1, q̇2], "w": [Fx, Fy]}` with the
//! gait's restricted Poincaré map at z under the constant horizontal pelvis force w (N), computed
//! with the integrator settings of the built-in library (so at w = 0 the values are bit for bit
//! the ones `certify` samples in-process), and `{"fell": "…"}` when the robot falls.

use safeswitch::biped::library::{BipedLibrarySettings, step_options};
use safeswitch::biped::{Biped, ConstantForce, GaitFile, stride};
use safeswitch::sampler::Answer;
use std::io::{BufWriter, stdin, stdout};

fn main() {
    let biped = Biped::builtin();
    let file = GaitFile::builtin();
    let gaits = match file.gaits(&biped) {
        Ok((_, g)) => g,
        Err(e) => {
            eprintln!("biped_sampler: the built-in gaits do not load: {e}");
            std::process::exit(1);
        }
    };
    let opts = step_options(&BipedLibrarySettings::default());
    let answer = |name: &str, z: &[f64], w: &[f64]| -> Result<Answer, String> {
        let gait = gaits
            .iter()
            .find(|g| g.name == name)
            .ok_or_else(|| format!("no gait {name:?} (the gaits are G0, G1, G2)"))?;
        if z.len() != 2 || !(w.is_empty() || w.len() == 2) {
            return Err(format!(
                "z needs 2 numbers and w 0 or 2, got {} and {}",
                z.len(),
                w.len()
            ));
        }
        let force = if w.len() == 2 {
            ConstantForce([w[0], w[1]])
        } else {
            ConstantForce::default()
        };
        Ok(
            match stride(&biped, &gait.steps, [z[0], z[1]], &force, &opts) {
                Ok(o) => Answer::Next(o.z.to_vec()),
                Err(fell) => Answer::Fell(fell.to_string()),
            },
        )
    };
    let out = BufWriter::new(stdout().lock());
    if let Err(e) = safeswitch::sampler::serve(stdin().lock(), out, answer) {
        eprintln!("biped_sampler: {e}");
        std::process::exit(1);
    }
}
