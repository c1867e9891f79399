//! The binary links no system BLAS/LAPACK: clarabel's dense routines come from `lapack-faer`.

#[test]
fn binary_has_no_blas_or_lapack_library() {
    let exe = env!("CARGO_BIN_EXE_safeswitch");
    let out = std::process::Command::new("ldd")
        .arg(exe)
        .output()
        .expect("ldd must be available on Linux to run this test");
    let text = String::from_utf8_lossy(&out.stdout).to_lowercase();
    assert!(
        out.status.success(),
        "ldd failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("libc.so"), "unexpected ldd output: {text}");
    for lib in ["blas", "lapack", "gfortran", "mkl"] {
        assert!(
            !text.contains(lib),
            "the binary links a {lib} library:\n{text}"
        );
    }
}
