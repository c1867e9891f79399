//! Issue 14, item 3 ("A thin CLI"): every subcommand's `--json` prints one JSON document on
//! stdout carrying what its text shows, and the library's job (`safeswitch::jobs`) gives the
//! same report as the command. Only small inputs: the demo library, the reference
//! certificates, the planar-cubic example, one stride of the biped.

#[allow(dead_code)]
mod common;
use safeswitch::jobs::{self, Quiet};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_safeswitch"))
        .args(args)
        .output()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("safeswitch-json-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// The command succeeded and its whole stdout is one JSON document.
fn json_of(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "{}{}",
        text(o),
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&text(o))
        .unwrap_or_else(|e| panic!("stdout is not one JSON document ({e}):\n{}", text(o)))
}

/// The line of `text` that starts with `prefix`.
fn line<'a>(text: &'a str, prefix: &str) -> &'a str {
    text.lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starting {prefix:?} in\n{text}"))
}

/// `v` with the named top-level fields removed (run times differ between two runs).
fn without(mut v: Value, fields: &[&str]) -> Value {
    for f in fields {
        v.as_object_mut().unwrap().remove(*f);
    }
    v
}

fn s(v: &Value) -> &str {
    v.as_str().unwrap_or_else(|| panic!("{v} is not a string"))
}

#[test]
fn verify_json_carries_the_claims_and_equals_the_library_report() {
    let args = [
        "verify",
        "--cert",
        "certificates/demo-three-gaits.json",
        "--pubkey",
        "certificates/demo-three-gaits.pub",
    ];
    let t = text(&run(&args));
    let o = run(&[&args[..], &["--json"]].concat());
    let v = json_of(&o);
    let c = &v["claims"];
    assert_eq!(
        c["names"],
        serde_json::json!(["G0-right", "G1-straight", "G2-left"])
    );
    assert_eq!(s(&c["kappa"]), "196/5643");
    assert_eq!(c["n0"], 2);
    assert_eq!(
        (c["na_num"].as_u64(), c["na_den"].as_u64()),
        (Some(7), Some(10))
    );
    assert_eq!(v["pinned_key"], true);
    // what the text shows: the key id and the statement
    assert_eq!(
        line(&t, "VERIFIED"),
        format!("VERIFIED (key id {})", s(&v["key_id"]))
    );
    assert!(t.contains(s(&v["statement"])), "{t}");
    assert!(s(&v["statement"]).contains("N̄0 = 2"), "{}", v["statement"]);
    // the library's job: the same report
    let r = jobs::verify::verify(
        &jobs::verify::VerifyOptions {
            cert: "certificates/demo-three-gaits.json".into(),
            pubkey: Some("certificates/demo-three-gaits.pub".into()),
            ..Default::default()
        },
        &Quiet,
    )
    .unwrap();
    assert_eq!(serde_json::to_value(&r).unwrap(), v);
    assert_eq!(r.to_string(), t);
}

#[test]
fn verify_json_without_a_pinned_key_keeps_the_note_off_stdout() {
    let o = run(&[
        "--json",
        "verify",
        "--cert",
        "certificates/demo-three-gaits.json",
    ]);
    let v = json_of(&o);
    assert_eq!(v["pinned_key"], false);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no --pubkey given"));
    // the library reports the same note through its progress
    let lines = Mutex::new(vec![]);
    let r = jobs::verify::verify(
        &jobs::verify::VerifyOptions {
            cert: "certificates/demo-three-gaits.json".into(),
            pubkey: None,
            ..Default::default()
        },
        &lines,
    )
    .unwrap();
    assert!(!r.pinned_key);
    let lines = lines.into_inner().unwrap();
    assert_eq!(lines.len(), 1);
    assert!(lines[0].starts_with("note: no --pubkey given"), "{lines:?}");
}

#[test]
fn bad_input_with_json_fails_with_a_message_and_prints_no_document() {
    let dir = scratch("bad");
    let mut bytes = std::fs::read("certificates/demo-three-gaits.json").unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x01;
    let bad = dir.join("bad.json");
    std::fs::write(&bad, &bytes).unwrap();
    let o = run(&[
        "verify",
        "--json",
        "--cert",
        bad.to_str().unwrap(),
        "--pubkey",
        "certificates/demo-three-gaits.pub",
    ]);
    assert!(!o.status.success());
    assert!(o.stdout.is_empty(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("error: REJECTED"));
    let o = run(&[
        "roa",
        "--json",
        "--map",
        "1.5*x0 + x0^2",
        "--fixed-point",
        "0",
    ]);
    assert!(!o.status.success());
    assert!(o.stdout.is_empty(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("error:"));
}

/// certify --json on the demo: κ, δ, N̄0, N̄a as the text shows them; the library's job gives
/// the same report and the same certificate bytes (same key).
#[test]
fn certify_json_carries_kappa_and_delta_and_equals_the_library_report() {
    let dir = scratch("certify");
    let key = dir.join("key");
    assert!(
        run(&["keygen", "--out", key.to_str().unwrap()])
            .status
            .success()
    );
    let certify = |out: &Path, json: bool| {
        let mut a = vec![
            "certify",
            "--library",
            "models/demo-three-gaits.toml",
            "--key",
            key.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        if json {
            a.push("--json");
        }
        run(&a)
    };
    let text_out = dir.join("text.json");
    let t = text(&certify(&text_out, false));
    let json_out = dir.join("cli.json");
    let v = json_of(&certify(&json_out, true));
    let c = &v["claims"];
    assert_eq!(v["source"], "polynomial library");
    assert_eq!(s(&c["kappa"]), "196/5643");
    assert_eq!(
        line(&t, "κ  ="),
        format!(
            "κ  = {} ({:.6})",
            s(&c["kappa"]),
            c["approx"]["kappa"].as_f64().unwrap()
        )
    );
    assert_eq!(
        line(&t, "δ  ="),
        format!(
            "δ  = {:.6e}   (disturbance margin, |d| ≤ δ in z)",
            c["approx"]["delta"].as_f64().unwrap()
        )
    );
    assert!(line(&t, "N̄0 =").starts_with(&format!("N̄0 = {} ", c["n0"])));
    assert!(line(&t, "N̄a =").starts_with(&format!("N̄a = {}/{} ", c["na_num"], c["na_den"])));
    let prims = v["primitives"].as_array().unwrap();
    assert_eq!(prims.len(), 3);
    for p in prims {
        let row = line(&t, s(&p["name"]));
        assert!(row.ends_with(&format!(" {}", p["sdp_solves"])), "{row}");
        assert!(
            row.contains(&format!("{:.6}", p["level_approx"].as_f64().unwrap())),
            "{row}"
        );
    }
    assert_eq!(v["ephemeral_key"], false);
    assert!(t.contains(&format!("signed with key id {}", s(&v["key_id"]))));
    // the library's job
    let lib_out = dir.join("lib.json");
    let mut options = jobs::certify::CertifyOptions::new(&lib_out);
    options.library = Some("models/demo-three-gaits.toml".into());
    options.key = Some(key.clone());
    let r = jobs::certify::certify(&options, &Quiet).unwrap();
    let mut lib = serde_json::to_value(&r).unwrap();
    lib["certificate"] = v["certificate"].clone();
    lib["public_key"] = v["public_key"].clone();
    assert_eq!(lib, v);
    // the same inputs and key: byte-identical certificates from the command and the library
    let cli_bytes = std::fs::read(&json_out).unwrap();
    assert_eq!(cli_bytes, std::fs::read(&lib_out).unwrap());
    assert_eq!(cli_bytes, std::fs::read(&text_out).unwrap());
    // and the report's text is the command's
    let mut lib_text = r.to_string();
    lib_text = lib_text.replace(lib_out.to_str().unwrap(), text_out.to_str().unwrap());
    lib_text = lib_text.replace(
        lib_out.with_extension("pub").to_str().unwrap(),
        text_out.with_extension("pub").to_str().unwrap(),
    );
    assert_eq!(lib_text, t);
}

#[test]
fn simulate_json_carries_the_counts_and_equals_the_library_report() {
    let args = [
        "simulate",
        "--cert",
        "certificates/demo-three-gaits.json",
        "--pubkey",
        "certificates/demo-three-gaits.pub",
        "--runs",
        "300",
        "--strides",
        "40",
        "--seed",
        "7",
    ];
    let t = text(&run(&args));
    let o = run(&[&args[..], &["--json"]].concat());
    let v = json_of(&o);
    // the progress lines went to stderr
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("simulating 300 runs × 40 strides, seed 7"),
        "{err}"
    );
    assert_eq!(v["experiment"], "runs");
    assert_eq!(
        (v["runs"].as_u64(), v["strides"].as_u64()),
        (Some(300), Some(40))
    );
    assert_eq!(v["escapes"], 0);
    assert_eq!(v["inside_certificate"], true);
    assert_eq!(
        line(&t, "escapes from"),
        format!(
            "escapes from ∩ int Bp: {} of {} runs",
            v["escapes"], v["runs"]
        )
    );
    assert_eq!(
        line(&t, "largest max_p"),
        format!(
            "largest max_p Vp(z)/cp: {:.6} (must stay < 1)",
            v["max_basin_ratio"].as_f64().unwrap()
        )
    );
    assert!(line(&t, "switches:").starts_with(&format!(
        "switches: {} in all, at most {} in one run ({} greedy runs",
        v["total_switches"], v["max_switches_in_a_run"], v["greedy_runs"]
    )));
    assert!(v["total_switches"].as_u64().unwrap() > 0);
    // the library's job: the same report but for the run times
    let mut options = jobs::simulate::SimulateOptions::new("certificates/demo-three-gaits.json");
    options.pubkey = Some("certificates/demo-three-gaits.pub".into());
    options.runs = Some(300);
    options.strides = Some(40);
    options.seed = 7;
    let r = jobs::simulate::simulate(&options, &Quiet).unwrap();
    let timing = ["seconds", "estimated_seconds", "seconds_per_stride"];
    assert_eq!(
        without(serde_json::to_value(&r).unwrap(), &timing),
        without(v, &timing)
    );
}

/// A run outside the certificate that escapes (the negative control) is reported, not failed.
#[test]
fn simulate_json_reports_the_negative_controls_escapes() {
    let v = json_of(&run(&[
        "simulate",
        "--json",
        "--cert",
        "certificates/negative-fast-switching.json",
        "--pubkey",
        "certificates/negative-fast-switching.pub",
        "--runs",
        "200",
        "--ignore-dwell",
    ]));
    assert_eq!(v["inside_certificate"], false);
    assert_eq!(v["ignore_dwell"], true);
    assert!(v["escapes"].as_u64().unwrap() > 100, "{v}");
    assert!(v["first_escape"]["run"].is_u64(), "{v}");
}

#[test]
fn simulate_leader_json_carries_the_runs_and_equals_the_library_report() {
    let dir = scratch("leader");
    let args = [
        "simulate",
        "--cert",
        "certificates/biped3d.json",
        "--pubkey",
        "certificates/biped3d.pub",
        "--leader",
        "curve",
        "--figures",
        dir.to_str().unwrap(),
        "--json",
    ];
    let v = json_of(&run(&args));
    assert_eq!(v["experiment"], "leader");
    assert_eq!(v["strides"], 24);
    let cert = &v["certified"];
    // the README's curved-leader block
    assert_eq!(s(&cert["signal"]), "122022202220022222222000");
    assert_eq!(cert["switches"], 8);
    assert_eq!(
        (cert["admissible"].as_bool(), cert["inside"].as_bool()),
        (Some(true), Some(true))
    );
    assert_eq!(cert["force"]["verdict"], "certified");
    assert!(cert["fell"].is_null());
    assert!(v["single"]["max_lateral_error"].as_f64().unwrap() > 9.0);
    let figures = v["figures"].as_array().unwrap();
    assert_eq!(figures.len(), 3);
    for f in figures {
        assert!(Path::new(s(f)).exists(), "{f}");
    }
    let mut options = jobs::simulate::SimulateOptions::new("certificates/biped3d.json");
    options.pubkey = Some("certificates/biped3d.pub".into());
    options.leader = Some("curve".into());
    options.figures = dir.clone();
    let r = jobs::simulate::simulate(&options, &Quiet).unwrap();
    assert_eq!(serde_json::to_value(&r).unwrap(), v);
}

#[test]
fn roa_json_carries_the_level_and_equals_the_library_report() {
    let dir = scratch("roa");
    let out = dir.join("basin.json");
    let args = ["roa", "--example", "planar-cubic"];
    let t = text(&run(&args));
    let v = json_of(&run(&[
        &args[..],
        &["--json", "--out", out.to_str().unwrap()],
    ]
    .concat()));
    assert_eq!(s(&v["level"]), "673/832");
    assert_eq!(
        line(&t, "certified level c:"),
        format!(
            "certified level c: {} ({:.9})",
            s(&v["level"]),
            v["level_approx"].as_f64().unwrap()
        )
    );
    assert_eq!(v["wrote"], out.to_str().unwrap());
    let written: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(written["level"], v["level"]);
    assert_eq!(written["lyapunov"], v["lyapunov"]);
    let r = jobs::roa::roa(&jobs::roa::RoaOptions {
        example: Some("planar-cubic".into()),
        ..Default::default()
    })
    .unwrap();
    assert_eq!(r.to_string(), t);
    let mut lib = serde_json::to_value(&r).unwrap();
    lib["wrote"] = v["wrote"].clone();
    assert_eq!(lib, v);
}

#[test]
fn keygen_and_examples_json() {
    let dir = scratch("keygen");
    let key = dir.join("k");
    let v = json_of(&run(&["keygen", "--json", "--out", key.to_str().unwrap()]));
    let public =
        safeswitch::cert::envelope::read_public_key(Path::new(s(&v["public_key"]))).unwrap();
    assert_eq!(
        s(&v["key_id"]),
        safeswitch_kernel::envelope::key_id(&public)
    );
    assert_eq!(v["secret_key"], key.to_str().unwrap());

    let t = text(&run(&["examples"]));
    let v = json_of(&run(&["examples", "--json"]));
    let lib = serde_json::to_value(jobs::examples::examples()).unwrap();
    assert_eq!(lib, v);
    let list = v["examples"].as_array().unwrap();
    assert!(!list.is_empty());
    for e in list {
        assert!(t.lines().any(|l| l == s(&e["name"])), "{t}");
        assert!(t.contains(&format!("    map: {}", s(&e["map"]))), "{t}");
    }
}

/// `biped map` and `biped dynamics` print JSON either way: `--json` gives the same document,
/// and a fall is still a document, with a non-zero exit.
#[test]
fn biped_map_and_dynamics_json() {
    let map = ["biped", "map", "--gait", "G1", "--z=-0.2989,1.3779"];
    let plain: Value = serde_json::from_str(&text(&run(&map))).unwrap();
    let v = json_of(&run(&[&map[..], &["--json"]].concat()));
    assert_eq!(plain, v);
    assert_eq!(v["outcome"], "stride");
    let rho = v["rho"].as_array().unwrap();
    assert!((rho[1].as_f64().unwrap() - 1.3779).abs() < 0.01, "{v}");
    let r = jobs::biped::map(&jobs::biped::MapOptions {
        gait: "G1".into(),
        z: "-0.2989,1.3779".into(),
        ..Default::default()
    })
    .unwrap();
    assert_eq!(serde_json::to_value(&r).unwrap(), v);

    let o = run(&["biped", "map", "--json", "--gait", "G1", "--z=0,0.1"]);
    assert!(!o.status.success());
    let fell: Value = serde_json::from_str(&text(&o)).unwrap();
    assert_eq!(fell["outcome"], "fell");
    assert!(String::from_utf8_lossy(&o.stderr).contains("the robot fell"));

    let dynamics = ["biped", "dynamics", "--q", "0,0.2,0,0.3,0,0,0,-0.3,0.5"];
    let plain: Value = serde_json::from_str(&text(&run(&dynamics))).unwrap();
    let v = json_of(&run(&[&dynamics[..], &["--json"]].concat()));
    assert_eq!(plain, v);
    assert!(v.is_object() && !v.as_object().unwrap().is_empty());
}

/// certify --samples --json: the sampled evidence as the text shows it, and the library's job
/// gives the same report (but for the run time) and the same certificate bytes.
#[test]
fn certify_from_rows_json_carries_the_sampled_evidence() {
    let dir = scratch("rows");
    let lib = dir.join("lib.toml");
    std::fs::write(&lib, common::ROWS_LIBRARY).unwrap();
    let rows = dir.join("rows.jsonl");
    std::fs::write(&rows, common::rows_file(None)).unwrap();
    let key = dir.join("key");
    assert!(
        run(&["keygen", "--out", key.to_str().unwrap()])
            .status
            .success()
    );
    let certify = |out: &Path, json: bool| {
        let mut a = vec![
            "certify",
            "--samples",
            rows.to_str().unwrap(),
            "--library",
            lib.to_str().unwrap(),
            "--key",
            key.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        if json {
            a.push("--json");
        }
        run(&a)
    };
    let t = text(&certify(&dir.join("text.json"), false));
    let cli_out = dir.join("cli.json");
    let o = certify(&cli_out, true);
    let v = json_of(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("from the rows in"));
    assert_eq!(v["source"], "rows");
    assert!(v["biped"].is_null());
    let sampled = &v["sampled"];
    assert_eq!(s(&sampled["origin"]).len(), 64, "{sampled}");
    assert_eq!(sampled["requests"], 0);
    let names: Vec<&str> = sampled["primitives"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| s(&p["name"]))
        .collect();
    assert_eq!(names, ["P", "Q"]);
    for p in sampled["primitives"].as_array().unwrap() {
        // the evidence table's row (the basin table above starts with the name too)
        let prefix = format!("{:<14} ", s(&p["name"]));
        let row = t.lines().rfind(|l| l.starts_with(&prefix)).unwrap();
        assert!(row.contains(&format!(" {} ", p["degree"])), "{row}");
        assert!(
            row.contains(&format!("{:.3e}", p["residual_bound"].as_f64().unwrap())),
            "{row}"
        );
    }
    let growth = sampled["growth"].as_array().unwrap();
    assert!(!growth.is_empty());
    let listed = t
        .lines()
        .skip_while(|l| *l != "sampled regions:")
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .count();
    assert_eq!(listed, growth.len(), "{t}");
    assert!(line(&t, "δ  =").contains(&format!(
        "{:.6e}",
        v["claims"]["approx"]["delta"].as_f64().unwrap()
    )));
    // the library's job
    let lib_out = dir.join("lib.json");
    let mut options = jobs::certify::CertifyOptions::new(&lib_out);
    options.library = Some(lib.clone());
    options.samples = Some(rows.clone());
    options.key = Some(key.clone());
    let r = jobs::certify::certify(&options, &Quiet).unwrap();
    let mut got = serde_json::to_value(&r).unwrap();
    got["certificate"] = v["certificate"].clone();
    got["public_key"] = v["public_key"].clone();
    got["sampled"]["seconds"] = v["sampled"]["seconds"].clone();
    assert_eq!(got, v);
    assert_eq!(
        std::fs::read(&cli_out).unwrap(),
        std::fs::read(&lib_out).unwrap()
    );
}
