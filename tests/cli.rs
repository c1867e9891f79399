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
