//! The README's figures are what the command beside them prints (issue 16, item 5): the three
//! leader blocks (curved, straight, curved with K = N = 0.5) are compared line by line with
//! `simulate --leader …`, and the demo `simulate` block and its negative controls with the
//! demo runs (each command takes about a second in release).

use std::process::Command;

/// The ```text block that follows the first line containing `marker`.
fn block_after(readme: &str, marker: &str) -> Vec<String> {
    let at = readme
        .find(marker)
        .unwrap_or_else(|| panic!("README has no {marker:?}"));
    let rest = &readme[at..];
    let start = rest.find("```text\n").expect("a text block follows") + "```text\n".len();
    let end = rest[start..].find("```").expect("the block ends") + start;
    rest[start..end].lines().map(str::to_string).collect()
}

fn readme() -> String {
    std::fs::read_to_string("README.md").unwrap()
}

/// `safeswitch ARGS…`'s standard output; the command must succeed.
fn run(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_safeswitch"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The README block after `marker` is the run's output from its line starting with `first`
/// on, line for line.
fn assert_block(marker: &str, first: &str, got: &str) {
    let want = block_after(&readme(), marker);
    assert!(want.len() >= 5, "{want:?}");
    assert!(want[0].starts_with(first), "{want:?}");
    let got: Vec<&str> = got.lines().collect();
    let at = got
        .iter()
        .position(|l| l.starts_with(first))
        .unwrap_or_else(|| panic!("no line starting {first:?} in {got:?}"));
    for (k, line) in want.iter().enumerate() {
        assert_eq!(
            got.get(at + k).copied(),
            Some(line.as_str()),
            "README line {k} of the block after {marker:?} differs from what the command prints"
        );
    }
}

/// A leader run on the biped certificate, its figures written to a temporary folder.
fn leader(extra: &[&str]) -> String {
    let figures = std::env::temp_dir().join(format!(
        "safeswitch-readme-{}-{}",
        std::process::id(),
        extra.join("-").replace(['/', ','], "_")
    ));
    let mut args = vec![
        "simulate",
        "--cert",
        "certificates/biped3d.json",
        "--pubkey",
        "certificates/biped3d.pub",
        "--figures",
        figures.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let got = run(&args);
    let _ = std::fs::remove_dir_all(&figures);
    got
}

#[test]
fn the_readme_curved_leader_block_is_what_simulate_prints() {
    let got = leader(&["--leader", "curve"]);
    assert_block("Curved leader (R = 8 m, 24 strides;", "G1 alone:", &got);
}

#[test]
fn the_readme_straight_leader_block_is_what_simulate_prints() {
    let got = leader(&["--leader", "straight"]);
    assert_block("Straight leader (`simulate --cert", "G1 alone:", &got);
}

#[test]
fn the_readme_stiff_gain_leader_block_is_what_simulate_prints() {
    let got = leader(&["--leader", "curve", "--leader-gains", "0.5,0.5"]);
    assert!(got.contains("gains K = 0.5 N/m, N = 0.5 N·s/m"), "{got}");
    assert_block("With the stiffer gains K = N = 0.5", "G1 alone:", &got);
}

/// `simulate` on a reference certificate of the demo kind, with its key.
fn simulate(cert: &str, extra: &[&str]) -> String {
    let cert_path = format!("certificates/{cert}.json");
    let key_path = format!("certificates/{cert}.pub");
    let mut args = vec!["simulate", "--cert", &cert_path, "--pubkey", &key_path];
    args.extend_from_slice(extra);
    run(&args)
}

/// The escape count line of a run.
fn escapes(got: &str) -> &str {
    got.lines()
        .find(|l| l.starts_with("escapes from ∩ int Bp: "))
        .unwrap_or_else(|| panic!("no escapes line in {got}"))
}

#[test]
fn the_readme_demo_simulate_block_is_what_simulate_prints() {
    // The README leaves out the lines that depend on the machine (the estimated and the
    // measured run time); every line it shows is printed, in its order.
    let want = block_after(&readme(), "On the reference certificate:\n");
    assert_eq!(want.len(), 5, "{want:?}");
    let got = simulate("demo-three-gaits", &[]);
    let mut lines = got.lines();
    for line in &want {
        assert!(
            lines.any(|l| l == line),
            "README line {line:?} is not printed (in this order) by simulate:\n{got}"
        );
    }
}

#[test]
fn the_readme_negative_controls_are_what_simulate_prints() {
    let text = readme();
    for figure in [
        "`--ignore-dwell` escapes in 2000 of 2000 runs",
        "adversarial disturbances of 500·δ escape in 993 of 1000 runs (400·δ in none",
        "`simulate --cert certificates/negative-fast-switching.json --runs 2000`",
    ] {
        assert!(text.contains(figure), "README no longer says {figure:?}");
    }
    let fast = "negative-fast-switching";
    let ignore = simulate(fast, &["--runs", "2000", "--ignore-dwell"]);
    assert!(
        escapes(&ignore).starts_with("escapes from ∩ int Bp: 2000 of 2000 runs"),
        "{ignore}"
    );
    let dwell = simulate(fast, &["--runs", "2000"]);
    assert_eq!(escapes(&dwell), "escapes from ∩ int Bp: 0 of 2000 runs");
    let adversarial = |d: &str| {
        simulate(
            "demo-three-gaits",
            &[
                "--disturbance",
                d,
                "--disturbance-kind",
                "adversarial",
                "--runs",
                "1000",
            ],
        )
    };
    let d500 = adversarial("500");
    assert!(
        escapes(&d500).starts_with("escapes from ∩ int Bp: 993 of 1000 runs"),
        "{d500}"
    );
    assert_eq!(
        escapes(&adversarial("400")),
        "escapes from ∩ int Bp: 0 of 1000 runs"
    );
}
