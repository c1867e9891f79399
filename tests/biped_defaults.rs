//! Issue 13, "Defaults that trap": `simulate` on a biped certificate without --runs/--strides
//! uses biped-sized defaults, says so, and estimates its run time before it starts; off a
//! terminal it prints one summary line, no progress bar. `biped design` reports progress.

use std::process::{Command, Output};
use std::sync::mpsc;
use std::time::Duration;

/// Runs the binary on a thread; fails the test if it has not finished within `limit`.
fn run_within(args: &[&str], limit: Duration) -> Output {
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let o = Command::new(env!("CARGO_BIN_EXE_safeswitch"))
            .args(&args)
            .output()
            .unwrap();
        let _ = tx.send(o);
    });
    rx.recv_timeout(limit)
        .unwrap_or_else(|_| panic!("not finished within {limit:?}: the defaults are too large"))
}

#[test]
fn biped_simulate_without_runs_uses_biped_defaults() {
    // 200 × 20 true strides take well under a minute on 2 cores; the old default, 10,000 × 200,
    // would take hours
    let o = run_within(
        &[
            "simulate",
            "--cert",
            "certificates/biped3d.json",
            "--pubkey",
            "certificates/biped3d.pub",
        ],
        Duration::from_secs(900),
    );
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{out}\n{err}");
    let lines: Vec<&str> = out.lines().collect();
    let sim = lines
        .iter()
        .position(|l| l.starts_with("simulating "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        lines[sim].starts_with(
            "simulating 200 runs × 20 strides (the biped defaults: no --runs or --strides given)"
        ),
        "{out}"
    );
    // the estimate comes before the results
    let est = lines
        .iter()
        .position(|l| l.starts_with("estimated run time: "))
        .unwrap_or_else(|| panic!("no estimate in\n{out}"));
    let res = lines
        .iter()
        .position(|l| l.starts_with("escapes from ∩ int Bp: "))
        .unwrap();
    assert!(sim < est && est < res, "{out}");
    assert!(lines[res].contains("of 200 runs"), "{out}");
    // off a terminal: one summary line, no progress bar
    assert_eq!(
        lines
            .iter()
            .filter(|l| l.starts_with("ran 200 runs × 20 strides in "))
            .count(),
        1,
        "{out}"
    );
    assert!(!err.contains('\r') && !err.contains("eta"), "{err}");
}

#[test]
fn biped_design_reports_progress() {
    let dir = std::env::temp_dir().join(format!("safeswitch-design-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("my-gaits.toml");
    let o = run_within(
        &[
            "biped",
            "design",
            "--evals",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
        Duration::from_secs(600),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // a progress line per optimisation at least (the first evaluation is reported at once):
    // G1, then each stage of the turn continuation of G2; G0 is G2 mirrored (not optimised)
    for stage in ["G1: ", "G2 at 5°: ", "G2 at 30°: "] {
        assert!(
            err.lines().any(|l| l.starts_with(stage)
                && l.contains(" evaluations so far")
                && l.contains("best objective ")),
            "no progress for {stage:?} in\n{err}"
        );
    }
    assert!(err.lines().any(|l| l.starts_with("G0: z* = ")), "{err}");
    assert!(out.exists());
}
