//! `safeswitch-check` on hostile files: an endless device, a FIFO nobody writes to, a
//! directory and a file one byte over the envelope limit are all refused at once, by name,
//! without reading more than the limit (and without blocking on the FIFO).

use safeswitch_kernel::MAX_ENVELOPE_BYTES;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const KEY: &str = "../certificates/demo-three-gaits.pub";
const CERT: &str = "../certificates/demo-three-gaits.json";

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "safeswitch-check-hostile-{}-{name}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `safeswitch-check CERT KEY` under a 2 GB address-space limit (so an unbounded read
/// fails instead of eating the machine) and a 20 s watchdog (so a blocking open fails the
/// test instead of hanging it). Returns the output and the time taken.
fn check(cert: &Path, key: &Path) -> (Output, Duration) {
    let child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 2000000 2>/dev/null; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_safeswitch-check"))
        .arg(cert)
        .arg(key)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let t = Instant::now();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(Duration::from_secs(20)) {
        Ok(out) => (out.unwrap(), t.elapsed()),
        Err(_) => {
            let _ = Command::new("kill").arg("-9").arg(pid.to_string()).status();
            panic!(
                "safeswitch-check {} {} did not finish within 20 s",
                cert.display(),
                key.display()
            );
        }
    }
}

fn refused(cert: &Path, key: &Path, needles: &[&str]) {
    let (o, took) = check(cert, key);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    for n in needles {
        assert!(stderr.contains(n), "message lacks {n:?}: {stderr}");
    }
    assert!(took < Duration::from_secs(5), "took {took:?}: {stderr}");
}

#[test]
fn dev_zero_is_refused_by_name_at_once() {
    refused(
        Path::new("/dev/zero"),
        Path::new(KEY),
        &["/dev/zero", "character device", "not a regular file"],
    );
    refused(
        Path::new(CERT),
        Path::new("/dev/zero"),
        &["/dev/zero", "not a regular file"],
    );
}

#[test]
fn a_directory_is_refused_by_name() {
    let dir = scratch("dir");
    refused(
        &dir,
        Path::new(KEY),
        &[
            &dir.display().to_string(),
            "a directory, not a regular file",
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn one_byte_over_the_envelope_limit_is_refused_by_name() {
    let dir = scratch("big");
    let p = dir.join("big.json");
    let f = std::fs::File::create(&p).unwrap();
    f.set_len(MAX_ENVELOPE_BYTES as u64 + 1).unwrap(); // sparse: costs no disk
    drop(f);
    refused(
        &p,
        Path::new(KEY),
        &[
            &p.display().to_string(),
            &format!("larger than the limit of {MAX_ENVELOPE_BYTES} bytes"),
        ],
    );
    // exactly at the limit it is read (and then rejected as not JSON)
    let f = std::fs::OpenOptions::new().write(true).open(&p).unwrap();
    f.set_len(MAX_ENVELOPE_BYTES as u64).unwrap();
    drop(f);
    refused(&p, Path::new(KEY), &["not JSON"]);
    // a key file over its 4 KiB limit
    let k = dir.join("big.pub");
    std::fs::write(&k, vec![b'a'; 4097]).unwrap();
    refused(
        Path::new(CERT),
        &k,
        &["big.pub", "larger than the limit of 4096 bytes"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_fifo_is_refused_without_blocking() {
    let dir = scratch("fifo");
    let fifo = dir.join("cert.fifo");
    match Command::new("mkfifo").arg(&fifo).status() {
        Ok(s) if s.success() => {}
        other => {
            println!("skipped: mkfifo is not available here ({other:?})");
            return;
        }
    }
    refused(&fifo, Path::new(KEY), &["cert.fifo", "FIFO"]);
    refused(Path::new(CERT), &fifo, &["cert.fifo", "FIFO"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
