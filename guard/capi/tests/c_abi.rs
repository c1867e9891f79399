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
    compile_and_run(&guard_dir().join("tests/c/guard_test.c"), name, link)
}

/// Compiles `source` with `link`, runs it, requires exit status 0, returns its stdout.
fn compile_and_run(source: &Path, name: &str, link: &[&str]) -> String {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let dir = guard_dir();
    let status = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1", "-I"])
        .arg(dir.join("include"))
        .arg(source)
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
    let stdout = build_and_run("guard_test_static", &[lib, "-lpthread", "-ldl", "-lm"]);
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

/// The README's C example (its only ```c block), linked as the README says, prints the runs the
/// README states.
#[test]
fn readme_example_runs_as_documented() {
    if !have_cc() {
        println!("skipped: no C compiler `cc` on PATH");
        return;
    }
    let readme = std::fs::read_to_string(guard_dir().join("../README.md")).expect("README.md");
    let section = &readme[readme.find("## The run-time guard").expect("guard section")..];
    assert!(
        section.contains("-lpthread -ldl -lm -o supervisor"),
        "README link line"
    );
    let start = section.find("```c\n").expect("a C block") + 5;
    let code = &section[start..start + section[start..].find("```").expect("block end")];
    assert!(code.lines().count() <= 12, "a short example");
    let source = Path::new(env!("CARGO_TARGET_TMPDIR")).join("supervisor.c");
    std::fs::write(&source, code).unwrap();
    let lib = library("libsafeswitch_guard_c.a");
    let stdout = compile_and_run(
        &source,
        "supervisor",
        &[lib.to_str().unwrap(), "-lpthread", "-ldl", "-lm"],
    );
    let runs: Vec<&str> = stdout
        .lines()
        .map(|l| l.rsplit(' ').next().unwrap())
        .collect();
    assert_eq!(runs, ["1", "1", "2", "2", "2", "0"], "{stdout}");
    assert!(section.contains("prints runs 1, 1, 2, 2, 2, 0"));
}

/// The header from C++ (`extern "C"`): a guard built, a stride granted, linked statically.
#[test]
fn header_works_from_cpp() {
    let have = Command::new("c++")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        println!("skipped: no C++ compiler `c++` on PATH");
        return;
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let source = dir.join("guard_test.cpp");
    std::fs::write(
        &source,
        "#include \"safeswitch_guard.h\"\n\
         int main() {\n\
           safeswitch_guard g;\n\
           if (safeswitch_guard_init(&g, 1, 3, 1, 2, 0) != SAFESWITCH_GUARD_OK) return 2;\n\
           if (safeswitch_guard_request(&g, 1) != SAFESWITCH_GUARD_GRANTED) return 3;\n\
           if (safeswitch_guard_request(&g, 0) != SAFESWITCH_GUARD_REFUSED) return 4;\n\
           return safeswitch_guard_current(&g) == 1 ? 0 : 5;\n\
         }\n",
    )
    .unwrap();
    let exe = dir.join("guard_test_cpp");
    let status = Command::new("c++")
        .args(["-std=c++17", "-Wall", "-Werror", "-I"])
        .arg(guard_dir().join("include"))
        .arg(&source)
        .arg(library("libsafeswitch_guard_c.a"))
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe)
        .status()
        .expect("run c++");
    assert!(status.success(), "c++ failed");
    let run = Command::new(&exe).status().expect("run the C++ test");
    assert_eq!(run.code(), Some(0));
}
