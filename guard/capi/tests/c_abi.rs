//! Compiles `guard/tests/c/guard_test.c` against the header and the built C library (static and
//! shared) with the system C compiler, runs it, and requires exit status 0 — the program checks
//! grants and refusals on known sequences and every error code. Skipped, with the reason
//! printed, when there is no `cc`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn guard_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn have_cc() -> bool {
    Command::new("cc")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// `libsafeswitch_guard_c.<ext>` as cargo built it for this test: next to the test executable
/// (`target/<profile>/deps/`), or one level up after a plain `cargo build`.
fn library(file: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("test executable has a directory");
    [deps.to_path_buf(), deps.join("..")]
        .iter()
        .map(|d| d.join(file))
        .find(|p| p.is_file())
        .unwrap_or_else(|| panic!("{file} not found beside {}", exe.display()))
}

/// Compiles the C test with `link` (the library and flags), runs it, returns its stdout.
fn build_and_run(name: &str, link: &[&str]) -> String {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let dir = guard_dir();
    let status = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1", "-I"])
        .arg(dir.join("include"))
        .arg(dir.join("tests/c/guard_test.c"))
        .args(link)
        .arg("-o")
        .arg(&out)
        .status()
        .expect("run cc");
    assert!(status.success(), "cc failed for {name}");
    let run = Command::new(&out).output().expect("run the C test");
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        run.status.success(),
        "{name} exited with {:?}:\n{stdout}{}",
        run.status,
        String::from_utf8_lossy(&run.stderr)
    );
    stdout
}

fn checks_passed(stdout: &str) -> usize {
    stdout
        .strip_prefix("guard_test: all ")
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("unexpected output: {stdout:?}"))
}

#[test]
fn c_program_passes_against_the_static_library() {
    if !have_cc() {
        println!("skipped: no C compiler `cc` on PATH");
        return;
    }
    let lib = library("libsafeswitch_guard_c.a");
    let lib = lib.to_str().expect("utf-8 path");
    let stdout = build_and_run(
        "guard_test_static",
        &[lib, "-lpthread", "-ldl", "-lm", "-lrt", "-lutil", "-lgcc_s"],
    );
    assert!(checks_passed(&stdout) >= 90, "{stdout}");
}

#[test]
fn c_program_passes_against_the_shared_library() {
    if !have_cc() {
        println!("skipped: no C compiler `cc` on PATH");
        return;
    }
    let lib = library("libsafeswitch_guard_c.so");
    let dir = lib
        .parent()
        .expect("library directory")
        .to_str()
        .expect("utf-8 path");
    let stdout = build_and_run(
        "guard_test_shared",
        &[
            &format!("-L{dir}"),
            &format!("-Wl,-rpath,{dir}"),
            "-lsafeswitch_guard_c",
        ],
    );
    assert!(checks_passed(&stdout) >= 90, "{stdout}");
}
