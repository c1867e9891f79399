//! `safeswitch biped gaits|map|dynamics`: what the README promises, and bad input refused.

#![allow(clippy::needless_range_loop)] // matrix checks read best with indices

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_safeswitch"))
}

fn run(args: &[&str]) -> (bool, String, String) {
    let o = bin().args(args).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn gaits_prints_every_gait_with_its_checks() {
    let (ok, out, err) = run(&["biped", "gaits", "--json"]);
    assert!(ok, "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let gaits = v.as_array().unwrap();
    let names: Vec<&str> = gaits.iter().map(|g| g["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["G0", "G1", "G2"]);
    for g in gaits {
        assert!(g["residual"].as_f64().unwrap() < 1e-10);
        assert!(g["spectral_radius"].as_f64().unwrap() < 1.0);
        assert!(g["min_normal_force"].as_f64().unwrap() > 0.0);
        assert!(g["max_friction_ratio"].as_f64().unwrap() < 0.6);
        assert!(g["speed"].as_f64().unwrap() > 0.3);
        assert!(
            g["spectral_radius"].as_f64().unwrap()
                < g["open_loop_spectral_radius"].as_f64().unwrap()
        );
        assert!(g["worst_roll_ratio"].as_f64().unwrap() <= 1.0);
    }
    assert!(gaits[0]["heading_change_deg"].as_f64().unwrap() < -1.0);
    assert!(gaits[2]["heading_change_deg"].as_f64().unwrap() > 1.0);
    let (ok, table, _) = run(&["biped", "gaits"]);
    assert!(ok);
    for needle in [
        "fixed point",
        "eigenvalues",
        "heading change",
        "with the event controller",
        "peak |τ| / limit",
        "|τ_q3|/(b·F_N)",
        "friction ratio",
        "lowest over the middle 60 %",
        "every physical limit kept",
    ] {
        assert!(table.contains(needle), "no `{needle}` in\n{table}");
    }
}

#[test]
fn map_prints_rho_and_refuses_bad_input() {
    let (ok, out, err) = run(&["biped", "gaits", "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let z = &v[1]["fixed_point"];
    let zs = format!("{},{}", z[0].as_f64().unwrap(), z[1].as_f64().unwrap());
    let (ok, out, err) = run(&["biped", "map", "--gait", "G1", "--z", &zs]);
    assert!(ok, "{out}\n{err}");
    let m: serde_json::Value = serde_json::from_str(&out).unwrap();
    for i in 0..2 {
        let d = m["rho"][i].as_f64().unwrap() - z[i].as_f64().unwrap();
        assert!(d.abs() < 1e-9, "ρ(z*) ≠ z*: {m}");
    }
    let (ok, out, _) = run(&["biped", "map", "--gait", "G1", "--z", &zs, "--force=20,0"]);
    assert!(ok);
    let pushed: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(pushed["rho"][1].as_f64().unwrap() > m["rho"][1].as_f64().unwrap());
    // a fall is reported as such, with a non-zero exit
    let (ok, out, err) = run(&["biped", "map", "--gait", "G1", "--z=0,0.2"]);
    assert!(
        !ok && out.contains("\"fell\"") && err.contains("fell"),
        "{out}\n{err}"
    );
    for bad in [
        vec!["biped", "map", "--gait", "G9", "--z=0,1"],
        vec!["biped", "map", "--gait", "G1", "--z=nan,1"],
        vec!["biped", "map", "--gait", "G1", "--z=1"],
        vec!["biped", "map", "--gait", "G1", "--z=0,1", "--force=1,inf"],
    ] {
        let (ok, _, err) = run(&bad);
        assert!(!ok, "{bad:?} accepted");
        assert!(err.starts_with("error:"), "{bad:?}: {err}");
    }
}

#[test]
fn dynamics_prints_a_symmetric_mass_matrix_in_joint_order() {
    let q = "0.1,0.2,-0.05,0.3,-0.1,0.02,0.04,-0.3,0.5";
    let (ok, out, err) = run(&["biped", "dynamics", "--q", q, "--qd", "0.5,1,0,0,0,0,0,0,0"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["joints"][0], "stance_ankle_yaw");
    assert_eq!(v["joints"].as_array().unwrap().len(), 9);
    let d = v["mass_matrix"].as_array().unwrap();
    for i in 0..9 {
        assert!(d[i][i].as_f64().unwrap() > 0.0);
        for j in 0..9 {
            assert_eq!(d[i][j], d[j][i], "D not symmetric at ({i},{j})");
        }
    }
    // the bias includes the velocity terms: it differs from gravity alone
    let (b, g) = (&v["bias"], &v["gravity_torques"]);
    assert!((0..9).any(|i| (b[i].as_f64().unwrap() - g[i].as_f64().unwrap()).abs() > 1e-6));
    let (ok, _, err) = run(&["biped", "dynamics", "--q", "0,0,0"]);
    assert!(!ok && err.contains("9 values"), "{err}");
    let (ok, _, err) = run(&["biped", "dynamics", "--q", "0,0,0,0,0,0,0,0,x"]);
    assert!(!ok && err.contains("not a number"), "{err}");
}

#[test]
fn simulate_runs_the_biped_certificate_on_the_true_maps() {
    let (ok, out, err) = run(&[
        "simulate",
        "--cert",
        "certificates/biped3d.json",
        "--pubkey",
        "certificates/biped3d.pub",
        "--runs",
        "24",
        "--strides",
        "10",
    ]);
    assert!(ok, "{out}\n{err}");
    assert!(out.contains("TRUE stride maps"), "{out}");
    assert!(out.contains("escapes from ∩ int Bp: 0 of 24 runs"), "{out}");
    assert!(out.contains("runs breaking ADT: 0"), "{out}");
    // the leader experiment: the certified supervisor keeps every state in the basins with an
    // admissible signal, G1 alone drifts
    let dir = std::env::temp_dir().join(format!("safeswitch-leader-cli-{}", std::process::id()));
    let (ok, out, err) = run(&[
        "simulate",
        "--cert",
        "certificates/biped3d.json",
        "--pubkey",
        "certificates/biped3d.pub",
        "--leader",
        "curve",
        "--figures",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{out}\n{err}");
    let line = |label: &str| {
        out.lines()
            .find(|l| l.starts_with(label))
            .unwrap_or_else(|| panic!("no `{label}` line in\n{out}"))
            .to_string()
    };
    let lateral = |l: &str| -> f64 {
        let i = l.find("final lateral error ").unwrap() + "final lateral error ".len();
        l[i..].split(' ').next().unwrap().parse().unwrap()
    };
    let single = lateral(&line("G1 alone"));
    let supervised = lateral(&line("certified supervisor"));
    // on the curve, G1 alone ends metres off the path; the supervisor follows it
    assert!(
        single.abs() > 1.0,
        "G1 alone did not leave the curve: {single}"
    );
    assert!(
        supervised.abs() < 0.5 * single.abs(),
        "{supervised} vs {single}"
    );
    let verdict = out
        .lines()
        .skip_while(|l| !l.starts_with("certified supervisor"))
        .nth(1)
        .unwrap();
    assert!(
        verdict.contains("satisfied") && verdict.contains("∩p Bp: yes"),
        "{verdict}"
    );
    for f in [
        "leader-curve-path.svg",
        "leader-curve-signal.svg",
        "leader-curve-basins.svg",
    ] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(
            text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
            "{f}"
        );
    }
    // a polynomial certificate has no leader
    let (ok, _, err) = run(&[
        "simulate",
        "--cert",
        "certificates/demo-three-gaits.json",
        "--leader",
        "straight",
    ]);
    assert!(!ok && err.contains("biped certificates only"), "{err}");
}
