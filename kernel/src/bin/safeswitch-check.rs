//! `safeswitch-check CERT PUBKEY`: checks a safeswitch certificate with nothing but the kernel.
//! Exit status 0 iff the signature and every exact claim hold.

use safeswitch_kernel::{Limits, envelope::parse_public_key, verify::verify_envelope};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: safeswitch-check CERT.json KEY.pub");
        std::process::exit(2);
    }
    let run = || -> Result<String, String> {
        let cert = std::fs::read(&args[1]).map_err(|e| format!("cannot read {}: {e}", args[1]))?;
        let key_text = std::fs::read_to_string(&args[2])
            .map_err(|e| format!("cannot read {}: {e}", args[2]))?;
        let key = parse_public_key(&key_text).map_err(|e| format!("{}: {e}", args[2]))?;
        let v = verify_envelope(&cert, &key, &Limits::default()).map_err(|e| e.to_string())?;
        Ok(v.claims.statement())
    };
    match run() {
        Ok(s) => println!("VERIFIED\n{s}"),
        Err(e) => {
            eprintln!("REJECTED: {e}");
            std::process::exit(1);
        }
    }
}
