//! Issue 13, "Help and messages": the top-level help explains the workflow and its defaults,
//! every flag of every subcommand is described, enumerated values are listed and checked by
//! clap, negative numbers are accepted where they are values and refused with a reason where
//! they are not, and `--leader-gains` is not ignored silently.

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

/// Option lines of clap's help that carry no description: an option line (first non-blank
/// character `-`) with nothing after its name and value, followed directly by another option
/// line, a blank line or the end (a line holding only `[default: …]` is not a description).
fn undescribed_flags(help: &str) -> Vec<String> {
    let lines: Vec<&str> = help.lines().collect();
    let is_option = |l: &str| l.trim_start().starts_with('-');
    let mut bad = vec![];
    for (i, l) in lines.iter().enumerate() {
        if !is_option(l) {
            continue;
        }
        // `  -h, --help  Print help`: the description follows two or more spaces
        let spec = l.trim_start();
        let inline = spec
            .split_once("  ")
            .is_some_and(|(_, rest)| !rest.trim().is_empty() && !rest.trim().starts_with('['));
        if inline {
            continue;
        }
        let next = lines.get(i + 1).map(|n| n.trim());
        let described = next.is_some_and(|n| {
            !n.is_empty() && !n.starts_with('-') && !n.starts_with('[') && !n.ends_with(':')
        });
        if !described {
            bad.push(spec.to_string());
        }
    }
    bad
}

#[test]
fn parser_finds_an_undescribed_flag() {
    let help = "Options:\n      --cert <CERT>\n          \n      --runs <RUNS>\n          [default: 10000]\n      --pubkey <P>\n          The key\n  -h, --help  Print help\n      --x <X>\n";
    assert_eq!(
        undescribed_flags(help),
        ["--cert <CERT>", "--runs <RUNS>", "--x <X>"]
    );
}

#[test]
fn every_flag_of_every_subcommand_is_described() {
    let (o, top, _) = run(&["--help"]);
    assert!(o.status.success());
    // the subcommands, as clap lists them, and biped's own
    let mut commands: Vec<Vec<String>> = vec![vec![]];
    let names = |help: &str| -> Vec<String> {
        help.split("Commands:")
            .nth(1)
            .unwrap_or("")
            .lines()
            .skip(1)
            .take_while(|l| l.starts_with("  "))
            .filter_map(|l| l.split_whitespace().next().map(str::to_string))
            .filter(|n| n != "help")
            .collect()
    };
    for c in names(&top) {
        commands.push(vec![c.clone()]);
        let (_, sub, _) = run(&[&c, "--help"]);
        for s in names(&sub) {
            commands.push(vec![c.clone(), s]);
        }
    }
    assert!(
        commands.len() >= 11,
        "subcommands not found in\n{top}\n{commands:?}"
    );
    let mut bad = vec![];
    for c in &commands {
        let mut args: Vec<&str> = c.iter().map(String::as_str).collect();
        args.push("--help");
        let (o, help, err) = run(&args);
        assert!(o.status.success(), "{args:?}: {err}");
        for flag in undescribed_flags(&help) {
            bad.push(format!("{}: {flag}", c.join(" ")));
        }
    }
    assert!(
        bad.is_empty(),
        "flags without a description:\n{}",
        bad.join("\n")
    );
}

#[test]
fn top_level_help_explains_the_workflow_and_its_defaults() {
    let (o, help, _) = run(&["--help"]);
    assert!(o.status.success());
    let at = |needle: &str| {
        help.find(needle)
            .unwrap_or_else(|| panic!("no {needle:?} in\n{help}"))
    };
    let (c, v, s) = (
        at("safeswitch certify --out"),
        at("safeswitch verify --cert"),
        at("safeswitch simulate --cert"),
    );
    assert!(c < v && v < s, "workflow out of order:\n{help}");
    // the defaults: no --library is the built-in biped; simulate's sizes per kind
    assert!(
        help.contains("Without --library: the built-in 3D biped"),
        "{help}"
    );
    assert!(help.contains("200 runs x 20 strides for a biped"), "{help}");
}

#[test]
fn enumerated_values_are_listed_and_checked_by_clap() {
    let (_, help, _) = run(&["simulate", "--help"]);
    assert!(
        help.contains("[possible values: random, constant, adversarial, all]"),
        "{help}"
    );
    assert!(
        help.contains("[possible values: straight, curve]"),
        "{help}"
    );
    for (flag, value, listed) in [
        ("--leader", "sideways", "straight, curve"),
        (
            "--disturbance-kind",
            "gentle",
            "random, constant, adversarial",
        ),
    ] {
        let (o, out, err) = run(&[
            "simulate",
            "--cert",
            "certificates/demo-three-gaits.json",
            flag,
            value,
        ]);
        assert!(!o.status.success());
        assert!(
            err.contains(&format!("invalid value '{value}' for '{flag}"))
                && err.contains(&format!("[possible values: {listed}")),
            "{err}"
        );
        // refused by the parser, before the certificate is read
        assert!(!out.contains("VERIFIED"), "{out}");
    }
}

#[test]
fn negative_values_are_values_where_valid() {
    // a fixed point with a negative component (the demo's G0-right, shifted): x0 ↦ x0² + 0.56·x0
    // − 0.0141 and x1 ↦ x1/2 + 0.595 fix (−0.03, 1.19)
    let (o, out, err) = run(&[
        "roa",
        "--map",
        "x0^2 + 0.56*x0 - 0.0141; 1/2*x1 + 0.595",
        "--fixed-point",
        "-0.03,1.19",
    ]);
    assert!(o.status.success(), "{out}{err}");
    assert!(out.contains("fixed point z*: (-3/100, 119/100)"), "{out}");
    assert!(out.contains("kernel: ACCEPTED"), "{out}");
    // a negative P is a value too — and then refused as what it is, not as an argument
    let (o, _, err) = run(&[
        "roa",
        "--map",
        "1/2*x0 + x0^2",
        "--fixed-point",
        "0",
        "--lyapunov",
        "-1",
    ]);
    assert!(!o.status.success());
    assert!(!err.contains("unexpected argument"), "{err}");
    assert!(
        err.contains("P is not symmetric positive definite"),
        "{err}"
    );
}

#[test]
fn negative_values_are_refused_with_a_reason_where_invalid() {
    for (args, what) in [
        (
            &["--disturbance", "-1"][..],
            "'--disturbance <F>': must be a finite number ≥ 0",
        ),
        (
            &["--seed", "-3"][..],
            "'--seed <SEED>': must be a whole number from 0",
        ),
        (
            &["--runs", "-2"][..],
            "'--runs <RUNS>': must be a whole number ≥ 1",
        ),
        (
            &["--strides", "0"][..],
            "'--strides <STRIDES>': must be a whole number ≥ 1",
        ),
    ] {
        let mut a = vec!["simulate", "--cert", "certificates/demo-three-gaits.json"];
        a.extend_from_slice(args);
        let (o, out, err) = run(&a);
        assert!(!o.status.success(), "{a:?} accepted: {out}");
        assert!(!err.contains("unexpected argument"), "{a:?}: {err}");
        assert!(err.contains(what), "{a:?}: {err}");
    }
    let (o, _, err) = run(&["certify", "--out", "x.json", "--lyapunov", "-1"]);
    assert!(!o.status.success());
    assert!(
        err.contains("invalid value '-1' for '--lyapunov") && err.contains("possible values"),
        "{err}"
    );
}

#[test]
fn leader_gains_are_not_ignored() {
    // without --leader (the only place they apply)
    let (o, out, err) = run(&[
        "simulate",
        "--cert",
        "certificates/demo-three-gaits.json",
        "--leader-gains",
        "0.5,0.5",
    ]);
    assert!(!o.status.success(), "ignored: {out}");
    assert!(err.contains("--leader <LEADER>"), "{err}");
    // with --leader on a polynomial certificate
    let (o, _, err) = run(&[
        "simulate",
        "--cert",
        "certificates/demo-three-gaits.json",
        "--leader",
        "straight",
        "--leader-gains",
        "0.5,0.5",
    ]);
    assert!(!o.status.success());
    assert!(err.contains("biped certificates only"), "{err}");
}
