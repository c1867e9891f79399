//! `safeswitch-check CERT PUBKEY`: checks a safeswitch certificate with nothing but the kernel.
//! Exit status 0 iff the signature and every exact claim hold.
//!
//! Both files are read with a bound (`read_file_bounded`): the certificate up to the
//! envelope limit, the key up to 4 KiB; FIFOs, devices and directories are refused by name.

use safeswitch_kernel::{
    Limits, MAX_ENVELOPE_BYTES, MAX_KEY_FILE_BYTES, body::escape_forbidden,
    envelope::parse_public_key, read_file_bounded, verify::verify_envelope,
};
use std::path::Path;

const USAGE: &str = "\
usage: safeswitch-check CERT.json KEY.pub

Checks a safeswitch certificate with nothing but the exact kernel: the Ed25519 signature of
the envelope CERT.json under the public key KEY.pub, then every claim of the body (basins,
switching bounds, dwell time, disturbance margin) in rational arithmetic.
Prints VERIFIED and the claim (exit 0), or REJECTED and the failed obligation (exit 1);
wrong arguments exit 2.";

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() == 2 && matches!(args[1].as_str(), "-h" | "--help") {
        // a closed stdout is not a reason to panic
        use std::io::Write;
        let _ = writeln!(std::io::stdout(), "{USAGE}");
        return;
    }
    if args.len() != 3 {
        eprintln!("usage: safeswitch-check CERT.json KEY.pub (--help for more)");
        std::process::exit(2);
    }
    let run = || -> Result<String, String> {
        let cert = read_file_bounded(Path::new(&args[1]), MAX_ENVELOPE_BYTES as u64)?;
        let key_bytes = read_file_bounded(Path::new(&args[2]), MAX_KEY_FILE_BYTES)?;
        let key_text = String::from_utf8(key_bytes)
            .map_err(|_| format!("{}: public key file: not UTF-8 text", args[2]))?;
        let key = parse_public_key(&key_text).map_err(|e| format!("{}: {e}", args[2]))?;
        let v = verify_envelope(&cert, &key, &Limits::default()).map_err(|e| e.to_string())?;
        Ok(v.claims.statement())
    };
    match run() {
        Ok(s) => {
            // a closed stdout (`| head`) is not a reason to panic
            use std::io::Write;
            let _ = writeln!(std::io::stdout(), "VERIFIED\n{s}");
        }
        Err(e) => {
            eprintln!("REJECTED: {}", escape_forbidden(&e));
            std::process::exit(1);
        }
    }
}
