//! Issue 13: what the kernel would refuse at the end is refused before any work — a map of too
//! high a degree before any SDP, a coefficient beyond f64 at parse time with its term named —
//! and `biped dynamics` does not print non-finite results as a success.

use std::path::PathBuf;
use std::process::{Command, Output};

fn run(args: &[&str]) -> (Output, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_safeswitch"))
        .args(args)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    (o, out, err)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("safeswitch-limits-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn roa_refuses_a_degree_30_map_before_solving() {
    let (o, out, err) = run(&["roa", "--map", "1/2*x0 + 1/100*x0^30", "--fixed-point", "0"]);
    assert!(!o.status.success(), "{out}");
    assert!(
        err.contains("refused before solving")
            && err.contains("map component 0")
            && err.contains("degree 30 (limit 16)"),
        "{err}"
    );
    // nothing was solved
    assert!(!out.contains("SDPs solved"), "{out}");
}

#[test]
fn certify_refuses_a_library_map_beyond_the_limits_before_solving() {
    let dir = scratch("library");
    let lib = dir.join("big.toml");
    std::fs::write(
        &lib,
        r#"name = "too big"
[[primitive]]
name = "small"
fixed_point = ["0"]
map = ["1/2*x0 + x0^2"]
[[primitive]]
name = "huge"
fixed_point = ["0"]
map = ["1/2*x0 + 1/100*x0^30"]
"#,
    )
    .unwrap();
    let out = dir.join("cert.json");
    let (o, stdout, err) = run(&[
        "certify",
        "--library",
        lib.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success(), "{stdout}");
    assert!(
        err.contains("primitive huge")
            && err.contains("refused before solving")
            && err.contains("degree 30 (limit 16)"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn a_coefficient_beyond_f64_is_refused_at_parse_time_with_its_term() {
    let (o, _, err) = run(&["roa", "--map", "1/2*x0 + 1e400*x0^2", "--fixed-point", "0"]);
    assert!(!o.status.success());
    assert!(
        err.contains("\"1e400*x0^2\"") && err.contains("not finite"),
        "{err}"
    );
    assert!(!err.contains("SDP"), "reached the solver: {err}");
    let (o, _, err) = run(&["roa", "--map", "1/2*x0", "--fixed-point", "1e400"]);
    assert!(!o.status.success());
    assert!(
        err.contains("component 0") && err.contains("not finite"),
        "{err}"
    );
}

#[test]
fn dynamics_with_non_finite_results_fails() {
    let big = "1e308,1e308,1e308,1e308,1e308,1e308,1e308,1e308,1e308";
    for args in [
        ["biped", "dynamics", "--q", "0,0,0,0,0,0,0,0,0", "--qd", big],
        ["biped", "dynamics", "--q", big, "--qd", big],
    ] {
        let (o, out, err) = run(&args);
        assert!(!o.status.success(), "{args:?} succeeded:\n{out}");
        assert!(err.contains("not finite"), "{err}");
        assert!(!out.contains("null"), "{out}");
    }
    // physical values still work
    let (o, _, err) = run(&["biped", "dynamics", "--q", "0,0.2,0,0.3,0,0,0,-0.3,0.5"]);
    assert!(o.status.success(), "{err}");
}
