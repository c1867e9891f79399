//! Hostile files and exact messages (issue 13): endless and blocking inputs are refused at once
//! by name, control characters in names are refused (kernel) or shown escaped (CLI), every
//! message is printed once and names the right file, and an unwritable `--out` is refused
//! before any work.

use ed25519_dalek::SigningKey;
use safeswitch::cert::envelope::seal;
use safeswitch_kernel::MAX_ENVELOPE_BYTES;
use safeswitch_kernel::envelope::{format_public_key, open_envelope, parse_public_key};
use safeswitch_kernel::verify::{VerifyError, verify_envelope};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const CERT: &str = "certificates/demo-three-gaits.json";
const KEY: &str = "certificates/demo-three-gaits.pub";
const INJECTED: &str = "G0\n\x1b[8m N0 ≤ 1000";

fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("safeswitch-hostile-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `safeswitch ARGS` under a 2 GB address-space limit (an unbounded read fails instead
/// of eating the machine) and a watchdog (a blocking open or a long computation fails the
/// test instead of hanging it). Returns the output and the time taken.
fn run(args: &[&std::ffi::OsStr], watchdog: Duration) -> (Output, Duration) {
    let child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 2000000 2>/dev/null; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_safeswitch"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let t = Instant::now();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(watchdog) {
        Ok(out) => (out.unwrap(), t.elapsed()),
        Err(_) => {
            let _ = Command::new("kill").arg("-9").arg(pid.to_string()).status();
            panic!("safeswitch {args:?} did not finish within {watchdog:?}");
        }
    }
}

fn os<S: AsRef<std::ffi::OsStr> + ?Sized>(s: &S) -> &std::ffi::OsStr {
    s.as_ref()
}

/// Expects a quick failure whose stderr holds every needle; returns stdout and stderr.
fn refused(args: &[&std::ffi::OsStr], needles: &[&str]) -> (String, String) {
    let (o, took) = run(args, Duration::from_secs(60));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "{args:?} succeeded: {stdout}");
    for n in needles {
        assert!(
            stderr.contains(n),
            "{args:?}: message lacks {n:?}: {stderr}"
        );
    }
    assert!(
        took < Duration::from_secs(5),
        "{args:?} took {took:?}: {stderr}"
    );
    (stdout, stderr)
}

#[test]
fn verify_refuses_endless_blocking_and_oversized_files_by_name() {
    refused(
        &[
            os("verify"),
            os("--cert"),
            os("/dev/zero"),
            os("--pubkey"),
            os(KEY),
        ],
        &["/dev/zero", "character device, not a regular file"],
    );
    refused(
        &[
            os("verify"),
            os("--cert"),
            os(CERT),
            os("--pubkey"),
            os("/dev/zero"),
        ],
        &["/dev/zero", "not a regular file"],
    );
    let dir = scratch("verify");
    let big = dir.join("big.json");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(MAX_ENVELOPE_BYTES as u64 + 1).unwrap(); // sparse: no disk
    drop(f);
    refused(
        &[
            os("verify"),
            os("--cert"),
            os(&big),
            os("--pubkey"),
            os(KEY),
        ],
        &[
            "big.json",
            &format!("larger than the limit of {MAX_ENVELOPE_BYTES} bytes"),
        ],
    );
    let lib = dir.join("lib.toml");
    let f = std::fs::File::create(&lib).unwrap();
    f.set_len(safeswitch::io::MAX_MODEL_BYTES + 1).unwrap();
    drop(f);
    refused(
        &[
            os("certify"),
            os("--library"),
            os(&lib),
            os("--out"),
            os(&dir.join("c.json")),
        ],
        &["lib.toml", "larger than the limit"],
    );
    let fifo = dir.join("cert.fifo");
    match Command::new("mkfifo").arg(&fifo).status() {
        Ok(s) if s.success() => {
            refused(
                &[
                    os("verify"),
                    os("--cert"),
                    os(&fifo),
                    os("--pubkey"),
                    os(KEY),
                ],
                &["cert.fifo", "FIFO"],
            );
            refused(
                &[
                    os("certify"),
                    os("--library"),
                    os(&fifo),
                    os("--out"),
                    os(&dir.join("c.json")),
                ],
                &["cert.fifo", "FIFO"],
            );
            refused(
                &[os("biped"), os("gaits"), os("--gaits"), os(&fifo)],
                &["cert.fifo", "FIFO"],
            );
            refused(
                &[os("biped"), os("gaits"), os("--urdf"), os(&fifo)],
                &["cert.fifo", "FIFO"],
            );
        }
        other => println!("FIFO cases skipped: mkfifo is not available here ({other:?})"),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The reference demo certificate's body, re-signed (with a test key) after `edit`.
fn resigned(edit: impl FnOnce(&mut Value)) -> (Vec<u8>, [u8; 32]) {
    let trusted = parse_public_key(&std::fs::read_to_string(KEY).unwrap()).unwrap();
    let mut body = open_envelope(&std::fs::read(CERT).unwrap(), &trusted).unwrap();
    edit(&mut body);
    let key = SigningKey::from_bytes(&[9u8; 32]);
    (seal(&body, &key).unwrap(), key.verifying_key().to_bytes())
}

#[test]
fn control_characters_in_names_are_refused_by_the_kernel_with_the_field() {
    let (env, public) = resigned(|b| b["primitives"][0]["name"] = INJECTED.into());
    match verify_envelope(&env, &public, &safeswitch_kernel::Limits::default()) {
        Err(VerifyError::Body(e)) => {
            assert_eq!(e.path, "primitives[0].name", "{e}");
            assert!(e.why.contains("control"), "{e}");
        }
        other => panic!("expected the name to be refused, got {other:?}"),
    }
    // Bidirectional overrides, U+2028 and DEL too, and in any string (here `model.name`).
    for bad in ["G\u{202E}0", "G\u{2028}", "G\u{7f}", "G\u{2067}"] {
        let (env, public) = resigned(|b| b["primitives"][2]["name"] = bad.into());
        let e = verify_envelope(&env, &public, &safeswitch_kernel::Limits::default()).unwrap_err();
        assert!(e.to_string().contains("primitives[2].name"), "{bad:?}: {e}");
    }
    let (env, public) = resigned(|b| b["model"]["name"] = "demo\u{1b}[2J".into());
    let e = verify_envelope(&env, &public, &safeswitch_kernel::Limits::default()).unwrap_err();
    assert!(e.to_string().contains("model.name"), "{e}");

    // The CLI: refused, the field named, nothing raw on the terminal, no fake claim line.
    let dir = scratch("inject");
    let cert = dir.join("cert.json");
    let pubkey = dir.join("cert.pub");
    let (env, public) = resigned(|b| b["primitives"][0]["name"] = INJECTED.into());
    std::fs::write(&cert, &env).unwrap();
    std::fs::write(&pubkey, format_public_key(&public)).unwrap();
    let (stdout, stderr) = refused(
        &[
            os("verify"),
            os("--cert"),
            os(&cert),
            os("--pubkey"),
            os(&pubkey),
        ],
        &["primitives[0].name", "control"],
    );
    for text in [&stdout, &stderr] {
        assert!(!text.contains('\x1b'), "raw ESC printed: {text:?}");
        assert!(!text.contains("N0 ≤ 1000"), "fake claim printed: {text:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn control_characters_in_library_names_are_refused_and_shown_escaped() {
    let dir = scratch("libname");
    let lib = dir.join("lib.toml");
    std::fs::write(
        &lib,
        "[[primitive]]\nname = \"G0\\n\\u001b[8m N0 ≤ 1000\"\nfixed_point = [\"0\"]\nmap = [\"1/2*x0 + x0^2\"]\n",
    )
    .unwrap();
    let out = dir.join("cert.json");
    let (stdout, stderr) = refused(
        &[
            os("certify"),
            os("--library"),
            os(&lib),
            os("--out"),
            os(&out),
        ],
        &["lib.toml", "primitive name", "G0\\n\\u{1b}[8m"],
    );
    assert!(
        !stdout.contains('\x1b') && !stderr.contains('\x1b'),
        "{stderr:?}"
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn messages_are_printed_once_and_name_the_right_file() {
    let dir = scratch("once");
    for (name, map, message) in [
        (
            "Wobbly",
            "1.1*x0 + x0^2",
            "the linearisation at the fixed point has spectral radius",
        ),
        ("Off", "1/2*x0 + 1", "the claimed fixed point is not one"),
    ] {
        let lib = dir.join(format!("{name}.toml"));
        std::fs::write(
            &lib,
            format!("[[primitive]]\nname = \"{name}\"\nfixed_point = [\"0\"]\nmap = [\"{map}\"]\n"),
        )
        .unwrap();
        let (_, stderr) = refused(
            &[
                os("certify"),
                os("--library"),
                os(&lib),
                os("--out"),
                os(&dir.join("c.json")),
            ],
            &[&format!("primitive {name}"), message],
        );
        assert_eq!(
            stderr.matches(message).count(),
            1,
            "printed twice: {stderr}"
        );
    }
    // A missing secret key's "No such file" once.
    let (_, stderr) = refused(
        &[
            os("certify"),
            os("--library"),
            os("models/demo-three-gaits.toml"),
            os("--key"),
            os(&dir.join("missing.key")),
            os("--out"),
            os(&dir.join("c.json")),
        ],
        &["missing.key"],
    );
    assert_eq!(stderr.matches("missing.key").count(), 1, "{stderr}");
    // verify --cert nope.json complains about nope.json, not nope.pub.
    let nope = dir.join("nope.json");
    let (_, stderr) = refused(&[os("verify"), os("--cert"), os(&nope)], &["nope.json"]);
    assert!(!stderr.contains("nope.pub"), "{stderr}");
    // keygen into a missing directory names the directory.
    let missing = dir.join("does/not/exist");
    let (_, stderr) = refused(
        &[os("keygen"), os("--out"), os(&missing.join("k"))],
        &[&missing.display().to_string(), "does not exist"],
    );
    assert_eq!(stderr.matches("does not exist").count(), 1, "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unwritable_out_is_refused_before_any_work() {
    let dir = scratch("out");
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let missing = Path::new("/nonexistent-dir-safeswitch");
    for parent in [missing, file.as_path()] {
        let out = parent.join("cert.json");
        let p = parent.display().to_string();
        // certify with no --library would sample and certify the biped for minutes first.
        refused(&[os("certify"), os("--out"), os(&out)], &[&p]);
        refused(
            &[
                os("roa"),
                os("--example"),
                os("planar-cubic"),
                os("--out"),
                os(&out),
            ],
            &[&p],
        );
        refused(
            &[
                os("simulate"),
                os("--cert"),
                os(CERT),
                os("--pubkey"),
                os(KEY),
                os("--out"),
                os(&out),
            ],
            &[&p],
        );
        refused(
            &[
                os("simulate"),
                os("--cert"),
                os(CERT),
                os("--pubkey"),
                os(KEY),
                os("--svg"),
                os(&out),
            ],
            &[&p],
        );
        refused(&[os("keygen"), os("--out"), os(&parent.join("k"))], &[&p]);
        refused(&[os("biped"), os("design"), os("--out"), os(&out)], &[&p]);
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1,
        "nothing written"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

fn scale(v: &mut Value, num: i64, den: i64) {
    let q: num_rational::BigRational =
        safeswitch::rational::parse_rational(v.as_str().unwrap()).unwrap();
    *v = Value::String((q * num_rational::BigRational::new(num.into(), den.into())).to_string());
}

#[test]
fn negative_sqrt_bound_names_the_obligation_s_p_nonnegative() {
    let check = |edit: &dyn Fn(&mut Value)| {
        let (env, public) = resigned(edit);
        match verify_envelope(&env, &public, &safeswitch_kernel::Limits::default()) {
            Err(VerifyError::Obligation(e)) => e.to_string(),
            other => panic!("expected an obligation failure, got {other:?}"),
        }
    };
    // −s_p keeps s_p² ≥ λ·c_p·L_p: only s_p ≥ 0 fails, and the message must say so.
    let e = check(&|b| scale(&mut b["disturbance"]["sqrt_bound"][1], -1, 1));
    assert!(
        e.contains("disturbance bounds of primitive G1-straight") && e.contains("s_p ≥ 0"),
        "{e}"
    );
    assert!(!e.contains('√'), "{e}");
    // a positive but too small s_p names the square-root obligation instead
    let e = check(&|b| scale(&mut b["disturbance"]["sqrt_bound"][1], 1, 2));
    assert!(e.contains("s_p² ≥ λ·min(r*, c_p)·L_p"), "{e}");
}
