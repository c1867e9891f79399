//! The command line: the README's main job works, and bad input gets a clear message, a
//! non-zero exit, and no output file.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_safeswitch"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("safeswitch-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn example_certifies_and_writes_json() {
    let dir = scratch("ok");
    let out = dir.join("basin.json");
    let o = bin()
        .args(["roa", "--example", "planar-cubic", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("kernel: ACCEPTED"), "{stdout}");
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let level = doc["level"].as_str().unwrap();
    assert!(
        level.contains('/') || level.parse::<i64>().is_ok(),
        "level {level} is not exact"
    );
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

fn fails_with(args: &[&str], needle: &str) {
    let dir = scratch(&needle.replace(' ', "_"));
    let out = dir.join("basin.json");
    let o = bin().args(args).arg("--out").arg(&out).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "succeeded on {args:?}");
    assert!(
        stderr.contains(needle),
        "message for {args:?} lacks {needle:?}: {stderr}"
    );
    assert!(!out.exists(), "output written despite the error");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "stray files after an error"
    );
}

#[test]
fn nonfinite_coefficient_is_named() {
    fails_with(
        &["roa", "--map", "NaN*x0 + x0^2", "--fixed-point", "0"],
        "NaN",
    );
    fails_with(&["roa", "--map", "inf*x0", "--fixed-point", "0"], "inf");
}

#[test]
fn unstable_map_is_named() {
    fails_with(
        &["roa", "--map", "1.5*x0 + x0^2", "--fixed-point", "0"],
        "spectral radius 1.5",
    );
}

#[test]
fn false_fixed_point_is_named() {
    fails_with(
        &["roa", "--map", "1/2*x0 + x0^2", "--fixed-point", "1"],
        "not one",
    );
}

#[test]
fn decay_out_of_range_is_named() {
    fails_with(
        &[
            "roa",
            "--map",
            "1/2*x0 + x0^2",
            "--fixed-point",
            "0",
            "--decay",
            "1",
        ],
        "decay",
    );
}

#[test]
fn indefinite_lyapunov_matrix_is_named() {
    fails_with(
        &[
            "roa",
            "--example",
            "planar-quadratic",
            "--lyapunov",
            "1,0;0,-1",
        ],
        "not symmetric positive definite",
    );
}

#[test]
fn unknown_example_is_named() {
    fails_with(&["roa", "--example", "no-such-map"], "no-such-map");
}

#[test]
fn certify_then_verify_the_demo_library() {
    let dir = scratch("certify");
    let cert = dir.join("cert.json");
    let o = certify_demo(None, &cert);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains(&format!(
            "next: safeswitch verify --cert {} --pubkey {}",
            cert.display(),
            cert.with_extension("pub").display()
        )),
        "no next step suggested: {stdout}"
    );
    for needle in [
        "G1-straight",
        "κ  =",
        "N̄0 =",
        "N̄a =",
        "δ  =",
        "ephemeral key",
    ] {
        assert!(
            stdout.contains(needle),
            "summary lacks {needle:?}:\n{stdout}"
        );
    }
    let public = dir.join("cert.pub");
    let o = bin()
        .args(["verify", "--cert"])
        .arg(&cert)
        .arg("--pubkey")
        .arg(&public)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}");
    assert!(
        stdout.contains("VERIFIED") && stdout.contains("every switching signal"),
        "{stdout}"
    );
    assert!(!stdout.contains("no --pubkey"), "{stdout}");
    // Without --pubkey: works, and says plainly that the key was not pinned.
    let o = bin()
        .args(["verify", "--cert"])
        .arg(&cert)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("no --pubkey given"));
    // A tampered file is rejected with a non-zero exit.
    let mut bytes = std::fs::read(&cert).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x01;
    let bad = dir.join("bad.json");
    std::fs::write(&bad, &bytes).unwrap();
    let o = bin()
        .args(["verify", "--cert"])
        .arg(&bad)
        .arg("--pubkey")
        .arg(&public)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("REJECTED"));
}

/// `certify --library models/demo-three-gaits.toml [--key KEY] --out OUT`.
fn certify_demo(key: Option<&std::path::Path>, out: &std::path::Path) -> std::process::Output {
    let mut cmd = bin();
    cmd.args(["certify", "--library", "models/demo-three-gaits.toml"]);
    if let Some(k) = key {
        cmd.arg("--key").arg(k);
    }
    cmd.arg("--out").arg(out).output().unwrap()
}

#[test]
fn keygen_and_signing_with_a_given_key() {
    let dir = scratch("keygen");
    let key = dir.join("KEY");
    let o = bin().args(["keygen", "--out"]).arg(&key).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(&key).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600, "secret key mode {mode:o}");
    // keygen refuses to overwrite.
    let o = bin().args(["keygen", "--out"]).arg(&key).output().unwrap();
    assert!(!o.status.success());
    let cert = dir.join("c.json");
    let o = certify_demo(Some(&key), &cert);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin()
        .args(["verify", "--cert"])
        .arg(&cert)
        .arg("--pubkey")
        .arg(dir.join("KEY.pub"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The same key twice: byte-identical certificates.
    let cert2 = dir.join("c2.json");
    let o = certify_demo(Some(&key), &cert2);
    assert!(o.status.success());
    assert_eq!(
        std::fs::read(&cert).unwrap(),
        std::fs::read(&cert2).unwrap()
    );
}

fn certify_fails_with(library_text: &str, needle: &str) {
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = COUNT.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let dir = scratch(&format!("badlib-{k}"));
    let lib = dir.join("lib.toml");
    std::fs::write(&lib, library_text).unwrap();
    let cert = dir.join("cert.json");
    let o = bin()
        .args(["certify", "--library"])
        .arg(&lib)
        .arg("--out")
        .arg(&cert)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "certified a bad library");
    assert!(
        stderr.contains(needle),
        "message lacks {needle:?}: {stderr}"
    );
    assert!(
        !cert.exists() && !dir.join("cert.pub").exists(),
        "files written despite the error"
    );
}

#[test]
fn bad_libraries_are_refused_by_name() {
    let prim = |name: &str, map: &str| {
        format!("[[primitive]]\nname = \"{name}\"\nfixed_point = [\"0\"]\nmap = [\"{map}\"]\n")
    };
    certify_fails_with(&prim("G", "NaN*x0"), "NaN");
    certify_fails_with(&prim("Wobbly", "1.1*x0 + x0^2"), "primitive Wobbly");
    certify_fails_with(
        "[[primitive]]\nname = \"G\"\nfixed_point = [0.5]\nmap = [\"x0\"]\n",
        "invalid type",
    );
    certify_fails_with("[settings]\nkappa = \"5\"\n", "no [[primitive]]");
    certify_fails_with(
        &format!(
            "[settings]\nkappa = \"1000\"\n{}",
            prim("G", "1/2*x0 + x0^2")
        ),
        "κ = 1000",
    );
    // Two primitives whose fixed points are too far apart for their basins.
    certify_fails_with(
        &format!(
            "{}{}",
            prim("A", "1/2*x0 + x0^2"),
            "[[primitive]]\nname = \"B\"\nfixed_point = [\"3\"]\ncoordinates = \"deviation\"\nmap = [\"1/2*x0 + x0^2\"]\n"
        ),
        "inside every basin",
    );
}

#[test]
fn simulate_the_reference_certificate() {
    let dir = scratch("simulate");
    let (report, svg) = (dir.join("report.json"), dir.join("fig.svg"));
    let o = bin()
        .args([
            "simulate",
            "--cert",
            "certificates/demo-three-gaits.json",
            "--runs",
            "500",
            "--out",
        ])
        .arg(&report)
        .arg("--svg")
        .arg(&svg)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains("VERIFIED") && stdout.contains("escapes from ∩ int Bp: 0 of 500"),
        "{stdout}"
    );
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(doc["escapes"], 0);
    assert!(doc["max_basin_ratio"].as_f64().unwrap() < 1.0);
    let fig = std::fs::read_to_string(&svg).unwrap();
    assert!(
        fig.starts_with("<svg")
            && fig.contains("stroke-dasharray")
            && fig.matches("<circle").count() > 50
    );
}

#[test]
fn simulate_negative_control_and_refusals() {
    let o = bin()
        .args([
            "simulate",
            "--cert",
            "certificates/negative-fast-switching.json",
            "--runs",
            "100",
            "--ignore-dwell",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}");
    assert!(
        stdout.contains("OUTSIDE") && !stdout.contains("escapes from ∩ int Bp: 0 of"),
        "{stdout}"
    );
    // A certificate that fails verification is refused, and nothing is written.
    let dir = scratch("simulate-bad");
    let mut bytes = std::fs::read("certificates/demo-three-gaits.json").unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x04;
    let bad = dir.join("bad.json");
    std::fs::write(&bad, &bytes).unwrap();
    let report = dir.join("r.json");
    let o = bin()
        .args(["simulate", "--cert"])
        .arg(&bad)
        .args(["--pubkey", "certificates/demo-three-gaits.pub", "--out"])
        .arg(&report)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("REJECTED"));
    assert!(!report.exists());
    let o = bin()
        .args([
            "simulate",
            "--cert",
            "certificates/demo-three-gaits.json",
            "--disturbance",
            "NaN",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--disturbance"));
}
