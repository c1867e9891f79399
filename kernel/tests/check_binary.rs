//! `safeswitch-check`, the kernel's own binary, accepts the reference certificate and rejects
//! a tampered one with a non-zero exit.

use std::process::Command;

const CERT: &str = "../certificates/demo-three-gaits.json";
const KEY: &str = "../certificates/demo-three-gaits.pub";

#[test]
fn accepts_the_reference_certificate() {
    let o = Command::new(env!("CARGO_BIN_EXE_safeswitch-check"))
        .args([CERT, KEY])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.starts_with("VERIFIED") && out.contains("every switching signal"),
        "{out}"
    );
}

#[test]
fn rejects_a_tampered_certificate_and_bad_usage() {
    let mut bytes = std::fs::read(CERT).unwrap();
    let k = bytes.len() / 3;
    bytes[k] ^= 0x20;
    let path = std::env::temp_dir().join(format!("safeswitch-check-{}.json", std::process::id()));
    std::fs::write(&path, &bytes).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_safeswitch-check"))
        .arg(&path)
        .arg(KEY)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("REJECTED"));
    let o = Command::new(env!("CARGO_BIN_EXE_safeswitch-check"))
        .arg(CERT)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn help_prints_usage_and_exits_0() {
    for flag in ["--help", "-h"] {
        let o = Command::new(env!("CARGO_BIN_EXE_safeswitch-check"))
            .arg(flag)
            .output()
            .unwrap();
        let out = String::from_utf8_lossy(&o.stdout);
        assert_eq!(o.status.code(), Some(0), "{flag}: {out}");
        assert!(
            out.starts_with("usage: safeswitch-check CERT.json KEY.pub") && out.contains("exit 0"),
            "{out}"
        );
    }
}
