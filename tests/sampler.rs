//! Stride maps from any simulator (issue 14, item 1): `certify --sampler CMD --library FILE` and
//! `certify --samples ROWS --library FILE` (docs/sampler-protocol.md).
//!
//! - every bad sampler (exits early, prints garbage, answers NaN, hangs past
//!   `--sampler-timeout`, answers with the wrong dimension, speaks another protocol) gets a
//!   clear error naming what went wrong, a non-zero exit, and no output file;
//! - the built-in biped behind the protocol (`examples/biped_sampler.rs`) answers bit for bit
//!   what the in-process stride map computes (certifying through it gives the built-in
//!   certificate's claims: `tests/biped_certify.rs`, which shares its built library's basin
//!   searches with that run);
//! - the Python simplest walker (`examples/simplest_walker_sampler.py`) certifies when
//!   `python3` is present;
//! - `--samples` certifies from rows, refuses rows that fell, and the cache key (the model hash)
//!   depends on the sampler command and the model version.

#[allow(dead_code)]
mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_safeswitch")
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("safeswitch-sampler-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SMALL_LIBRARY: &str = r#"
name = "a bad-sampler fixture"
model_version = "fixture 1"
state_dim = 2
input_dim = 1

[sampling]
half_width = [0.1, 0.1]
per_axis = 5
max_degree = 2

[[primitive]]
name = "A"
fixed_point = [0.5, -0.25]
"#;

/// `certify --sampler "sh SCRIPT"` on the small library in a fresh directory.
fn certify_with_script(tag: &str, script: &str, extra: &[&str]) -> (Output, PathBuf) {
    let dir = temp_dir(tag);
    let lib = dir.join("lib.toml");
    std::fs::write(&lib, SMALL_LIBRARY).unwrap();
    let sh = dir.join("sampler.sh");
    std::fs::write(&sh, script).unwrap();
    let out = dir.join("cert.json");
    let output = Command::new(bin())
        .args(["certify", "--sampler"])
        .arg(format!("sh '{}'", sh.display()))
        .arg("--library")
        .arg(&lib)
        .arg("--out")
        .arg(&out)
        .args(extra)
        .env("SAFESWITCH_CACHE", dir.join("cache"))
        .output()
        .unwrap();
    (output, dir)
}

fn assert_refused(output: &Output, dir: &Path, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success(),
        "a bad sampler must fail the run; stderr: {stderr}"
    );
    for n in needles {
        assert!(stderr.contains(n), "the error should say {n:?}: {stderr}");
    }
    assert!(
        !dir.join("cert.json").exists() && !dir.join("cert.pub").exists(),
        "no output file after a failure"
    );
    // nothing cached from a broken run
    assert!(
        !dir.join("cache").exists()
            || std::fs::read_dir(dir.join("cache"))
                .unwrap()
                .next()
                .is_none(),
        "a broken run left a cache entry"
    );
}

const HELLO: &str = "echo '{\"protocol\": 1}'\n";

#[test]
fn a_sampler_that_exits_early_is_refused() {
    // answers two requests, then exits with status 3
    let script = format!(
        "{HELLO}read l; echo '{{\"z_next\": [0.5, -0.25]}}'\nread l; echo '{{\"z_next\": [0.5, -0.25]}}'\nread l; exit 3\n"
    );
    let (o, d) = certify_with_script("exits", &script, &[]);
    assert_refused(&o, &d, &["exited early", "request 3", "exit status: 3"]);
    // ... and one that exits in the middle of the sampling (after Newton's 5 requests): the
    // requests in flight are not taken for falls, and nothing is cached
    let script = format!(
        "{HELLO}i=0\nwhile read l; do i=$((i+1)); [ $i -gt 15 ] && exit 4; echo '{{\"z_next\": [0.5, -0.25]}}'; done\n"
    );
    let (o, d) = certify_with_script("exits-mid", &script, &[]);
    assert_refused(&o, &d, &["exited early", "request 16", "exit status: 4"]);
}

#[test]
fn a_sampler_that_prints_garbage_is_refused() {
    let script = format!("{HELLO}while read l; do echo 'z_next = 0.5, -0.25'; done\n");
    let (o, d) = certify_with_script("garbage", &script, &[]);
    assert_refused(&o, &d, &["garbage", "not JSON", "z_next = 0.5, -0.25"]);
    // a JSON object without z_next or fell is garbage too
    let script = format!("{HELLO}while read l; do echo '{{\"z\": [0.5, -0.25]}}'; done\n");
    let (o, d) = certify_with_script("garbage2", &script, &[]);
    assert_refused(&o, &d, &["garbage", "expected {\"z_next\""]);
}

#[test]
fn a_sampler_that_answers_nan_or_infinity_is_refused() {
    for (tag, value) in [
        ("nan", "NaN"),
        ("inf", "Infinity"),
        ("huge", "1e999"),
        ("neg", "-Infinity"),
    ] {
        let script =
            format!("{HELLO}while read l; do echo '{{\"z_next\": [0.5, {value}]}}'; done\n");
        let (o, d) = certify_with_script(tag, &script, &[]);
        assert_refused(&o, &d, &["non-finite", "request 1"]);
    }
}

#[test]
fn a_sampler_that_hangs_is_stopped_at_the_timeout() {
    // answers the first request, then never again (exec: the sleep is the process killed)
    let script =
        format!("{HELLO}read l; echo '{{\"z_next\": [0.5, -0.25]}}'\nread l; exec sleep 60\n");
    let t = std::time::Instant::now();
    let (o, d) = certify_with_script("hangs", &script, &["--sampler-timeout", "0.5"]);
    assert_refused(
        &o,
        &d,
        &[
            "did not answer request 2",
            "within 0.5 s",
            "--sampler-timeout",
        ],
    );
    assert!(
        t.elapsed().as_secs_f64() < 30.0,
        "the timeout stopped the wait (took {:?})",
        t.elapsed()
    );
    // a sampler that never says hello is stopped the same way
    let (o, d) = certify_with_script("silent", "exec sleep 60\n", &["--sampler-timeout", "0.5"]);
    assert_refused(&o, &d, &["did not answer the hello line"]);
}

#[test]
fn a_sampler_with_the_wrong_dimension_is_refused() {
    let script =
        format!("{HELLO}while read l; do echo '{{\"z_next\": [0.5, -0.25, 1.0]}}'; done\n");
    let (o, d) = certify_with_script("dim", &script, &[]);
    assert_refused(
        &o,
        &d,
        &["dimension 3", "the library's state dimension is 2"],
    );
}

#[test]
fn a_sampler_of_another_protocol_or_none_is_refused() {
    let (o, d) = certify_with_script("proto", "echo '{\"protocol\": 2}'\ncat\n", &[]);
    assert_refused(&o, &d, &["speaks protocol 2", "protocol 1"]);
    let dir = temp_dir("nocmd");
    let lib = dir.join("lib.toml");
    std::fs::write(&lib, SMALL_LIBRARY).unwrap();
    let o = Command::new(bin())
        .args(["certify", "--sampler", "/nonexistent/sampler --flag"])
        .arg("--library")
        .arg(&lib)
        .arg("--out")
        .arg(dir.join("cert.json"))
        .output()
        .unwrap();
    assert_refused(&o, &dir, &["cannot start the sampler"]);
}

#[test]
fn a_sampler_reporting_an_error_stops_the_run_and_falls_are_not_errors() {
    let script =
        format!("{HELLO}while read l; do echo '{{\"error\": \"license expired\"}}'; done\n");
    let (o, d) = certify_with_script("reported", &script, &[]);
    assert_refused(&o, &d, &["license expired"]);
    // every answer a fall: Newton finds no fixed point (a clear message, not a protocol error)
    let script = format!("{HELLO}while read l; do echo '{{\"fell\": \"tripped\"}}'; done\n");
    let (o, d) = certify_with_script("falls", &script, &[]);
    assert_refused(&o, &d, &["primitive A", "no fixed point", "tripped"]);
}

#[test]
fn a_library_of_another_state_dimension_is_refused_naming_the_limitation() {
    let dir = temp_dir("dim3");
    let lib = dir.join("lib.toml");
    std::fs::write(
        &lib,
        SMALL_LIBRARY
            .replace("state_dim = 2", "state_dim = 3")
            .replace("[0.5, -0.25]", "[0.5, -0.25, 0.0]"),
    )
    .unwrap();
    let o = Command::new(bin())
        .args(["certify", "--sampler", "true"])
        .arg("--library")
        .arg(&lib)
        .arg("--out")
        .arg(dir.join("cert.json"))
        .output()
        .unwrap();
    assert_refused(&o, &dir, &["state_dim = 3", "2-dimensional states only"]);
}

#[test]
fn the_model_hash_keys_the_sampler_command_and_the_model_version() {
    use safeswitch::sampler::library::{MapOrigin, SampledLibraryFile};
    let f = SampledLibraryFile::parse(SMALL_LIBRARY, "lib").unwrap();
    let h = f.model_hash(&MapOrigin::Sampler("python3 sim.py".into()));
    assert_eq!(
        h,
        f.model_hash(&MapOrigin::Sampler("python3 sim.py".into()))
    );
    assert_ne!(
        h,
        f.model_hash(&MapOrigin::Sampler("python3 sim.py --fast".into()))
    );
    let g =
        SampledLibraryFile::parse(&SMALL_LIBRARY.replace("fixture 1", "fixture 2"), "lib").unwrap();
    assert_ne!(
        h,
        g.model_hash(&MapOrigin::Sampler("python3 sim.py".into()))
    );
    // certification settings do not change it (the cache serves them all)
    let s = SampledLibraryFile::parse(
        &SMALL_LIBRARY.replace("[sampling]", "[settings]\ndecay = \"1/3\"\n\n[sampling]"),
        "lib",
    )
    .unwrap();
    assert_eq!(
        h,
        s.model_hash(&MapOrigin::Sampler("python3 sim.py".into()))
    );
}

#[test]
fn certify_from_rows_and_refuse_rows_that_fell() {
    let dir = temp_dir("rows");
    let lib = dir.join("lib.toml");
    std::fs::write(&lib, common::ROWS_LIBRARY).unwrap();
    let rows = dir.join("rows.jsonl");
    std::fs::write(&rows, common::rows_file(None)).unwrap();
    let out = dir.join("cert.json");
    let o = Command::new(bin())
        .args(["certify", "--samples"])
        .arg(&rows)
        .arg("--library")
        .arg(&lib)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let env = std::fs::read(&out).unwrap();
    let key = safeswitch_kernel::envelope::parse_public_key(
        &std::fs::read_to_string(dir.join("cert.pub")).unwrap(),
    )
    .unwrap();
    let v = safeswitch_kernel::verify::verify_envelope(
        &env,
        &key,
        &safeswitch_kernel::Limits::default(),
    )
    .expect("the kernel accepts the certificate from rows");
    assert_eq!(v.claims.names, ["P", "Q"]);
    assert!(v.info.model["kind"].as_str().unwrap().contains("samples"));
    // the fixed points are the fits' (the library's guesses are only where Newton starts):
    // the toy maps' fixed points are exactly (0, 1) and (0.01, 1)
    let doc: serde_json::Value = serde_json::from_slice(&env).unwrap();
    use base64::Engine;
    let body: serde_json::Value = serde_json::from_slice(
        &base64::engine::general_purpose::STANDARD
            .decode(doc["payload"].as_str().unwrap())
            .unwrap(),
    )
    .unwrap();
    // (the body holds no JSON floats: evidence numbers are strings)
    let fp = &body["evidence"]["primitives"][1]["fixed_point_float"];
    let at = |i: usize| fp[i].as_str().unwrap().parse::<f64>().unwrap();
    assert!(
        (at(0) - 0.01).abs() < 1e-9 && (at(1) - 1.0).abs() < 1e-9,
        "{fp}"
    );
    assert_eq!(body["evidence"]["origin"], "rows");

    // a row that fell inside the fitted box: refused, nothing written
    let dir = temp_dir("rows-fell");
    let lib = dir.join("lib.toml");
    std::fs::write(&lib, common::ROWS_LIBRARY).unwrap();
    let rows = dir.join("rows.jsonl");
    std::fs::write(&rows, common::rows_file(Some(40))).unwrap();
    let o = Command::new(bin())
        .args(["certify", "--samples"])
        .arg(&rows)
        .arg("--library")
        .arg(&lib)
        .arg("--out")
        .arg(dir.join("cert.json"))
        .output()
        .unwrap();
    assert_refused(&o, &dir, &["1 of 81 samples fell"]);
    // a row with a non-finite value: refused naming the line
    std::fs::write(
        &rows,
        common::rows_file(None).replacen("\"z_next\":[", "\"z_next\":[NaN,", 1),
    )
    .unwrap();
    let o = Command::new(bin())
        .args(["certify", "--samples"])
        .arg(&rows)
        .arg("--library")
        .arg(&lib)
        .arg("--out")
        .arg(dir.join("cert.json"))
        .output()
        .unwrap();
    assert_refused(&o, &dir, &["rows.jsonl:1", "non-finite"]);
}

#[test]
fn the_biped_sampler_answers_bit_for_bit_what_the_stride_map_computes() {
    use safeswitch::biped::library::{BipedLibrarySettings, step_options};
    use safeswitch::biped::{Biped, GaitFile};
    use safeswitch::sampler::{Answer, Sampler};
    let exe = common::biped_sampler_example();
    let sampler = Sampler::start(
        &format!("'{}'", exe.display()),
        2,
        std::time::Duration::from_secs(60),
    )
    .unwrap();
    let biped = Biped::builtin();
    let (_, gaits) = GaitFile::builtin().gaits(&biped).unwrap();
    let opts = step_options(&BipedLibrarySettings::default());
    for (k, g) in gaits.iter().enumerate() {
        // awkward floats: every bit of z matters
        let z = [
            g.fixed_point[0] + 0.0123456789 * k as f64 + 1e-17,
            g.fixed_point[1] - 0.031415926535 / 3.0,
        ];
        let local = safeswitch::biped::gait::rho(&biped, &g.steps, z, &opts).unwrap();
        match sampler.eval(&g.name, &z, &[0.0, 0.0]).unwrap() {
            Answer::Next(v) => {
                assert_eq!(v.len(), 2);
                assert_eq!(
                    [v[0].to_bits(), v[1].to_bits()],
                    [local[0].to_bits(), local[1].to_bits()],
                    "{}: through the protocol {v:?}, in process {local:?}",
                    g.name
                );
            }
            Answer::Fell(f) => panic!("{}: fell: {f}", g.name),
        }
    }
    // a state far off the gait falls, as a fall (data), not an error
    match sampler.eval("G1", &[0.0, 0.05], &[0.0, 0.0]).unwrap() {
        Answer::Fell(why) => assert!(!why.is_empty()),
        Answer::Next(v) => panic!("expected a fall from near standstill, got {v:?}"),
    }
    // an unknown primitive is the sampler's error, which stops the sampler
    let e = sampler.eval("G9", &[0.0, 1.0], &[0.0, 0.0]).unwrap_err();
    assert!(e.contains("reported an error") && e.contains("G9"), "{e}");
    assert!(sampler.health().is_err());
}

#[test]
fn the_python_simplest_walker_certifies_when_python3_is_present() {
    let python = Command::new("python3").arg("--version").output();
    if !python.is_ok_and(|o| o.status.success()) {
        eprintln!("skipped: python3 is not on PATH (examples/simplest_walker_sampler.py needs it)");
        return;
    }
    let dir = temp_dir("walker");
    let out = dir.join("walker.json");
    let o = Command::new(bin())
        .args([
            "certify",
            "--sampler",
            "python3 examples/simplest_walker_sampler.py",
            "--library",
            "examples/simplest-walker.toml",
            "--out",
        ])
        .arg(&out)
        .env("SAFESWITCH_CACHE", dir.join("cache"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let claims = common::verify_out(&out);
    assert_eq!(claims.names, ["ramp-9000", "ramp-9005"]);
    assert!(claims.n0 >= 1, "a chatter bound: N̄0 = {}", claims.n0);
    // the passive walker's basins are small: a long (but finite) dwell time
    assert!(
        claims.na_num > claims.na_den,
        "N̄a = {}/{}",
        claims.na_num,
        claims.na_den
    );
    assert!(stdout.contains("sampler requests"), "{stdout}");
    // the second run is served by the cache (keyed by the command and the model version)
    let o = Command::new(bin())
        .args([
            "certify",
            "--sampler",
            "python3 examples/simplest_walker_sampler.py",
            "--library",
            "examples/simplest-walker.toml",
            "--out",
        ])
        .arg(&out)
        .env("SAFESWITCH_CACHE", dir.join("cache"))
        .output()
        .unwrap();
    let again = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{again}");
    assert!(again.contains("2 from the cache"), "{again}");
    assert_eq!(common::verify_out(&out).delta, claims.delta);
}

#[test]
fn a_sampled_library_without_a_sampler_gets_a_hint() {
    let dir = temp_dir("nosampler");
    let lib = dir.join("lib.toml");
    std::fs::write(&lib, SMALL_LIBRARY).unwrap();
    let o = Command::new(bin())
        .arg("certify")
        .arg("--library")
        .arg(&lib)
        .arg("--out")
        .arg(dir.join("cert.json"))
        .output()
        .unwrap();
    assert_refused(
        &o,
        &dir,
        &["sampled library", "--sampler CMD or --samples ROWS"],
    );
}
