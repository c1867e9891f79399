//! The README's leader figures are what the command beside them prints (issue 16, item 5):
//! the curved-leader block is compared line by line with `simulate --leader curve`.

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

#[test]
fn the_readme_curved_leader_block_is_what_simulate_prints() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let want = block_after(&readme, "Curved leader (R = 8 m, 24 strides;");
    assert!(want.len() >= 5, "{want:?}");
    let figures = std::env::temp_dir().join(format!("safeswitch-readme-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_safeswitch"))
        .args([
            "simulate",
            "--cert",
            "certificates/biped3d.json",
            "--pubkey",
            "certificates/biped3d.pub",
            "--leader",
            "curve",
            "--figures",
        ])
        .arg(&figures)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&figures);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = String::from_utf8(out.stdout).unwrap();
    let got: Vec<&str> = got.lines().collect();
    let first = got
        .iter()
        .position(|l| l.starts_with("G1 alone:"))
        .unwrap_or_else(|| panic!("no run lines in {got:?}"));
    for (k, line) in want.iter().enumerate() {
        assert_eq!(
            got.get(first + k).copied(),
            Some(line.as_str()),
            "README line {k} of the curved-leader block differs from what simulate prints"
        );
    }
}
