//! File input with a bound, file output that never leaves a partial file behind, and the
//! check that an output directory is writable before any work starts.

use safeswitch_kernel::read::not_regular;
use std::io::{Read, Write};
use std::path::Path;

/// Largest certificate read: the kernel's envelope limit.
pub const MAX_CERTIFICATE_BYTES: u64 = safeswitch_kernel::MAX_ENVELOPE_BYTES as u64;
/// Largest key file (public or secret) read; a key file is one line of about 80 bytes.
pub const MAX_KEY_BYTES: u64 = safeswitch_kernel::MAX_KEY_FILE_BYTES;
/// Largest library TOML, gait TOML or URDF read.
pub const MAX_MODEL_BYTES: u64 = 16 * 1024 * 1024;
/// Largest sample-cache entry read.
pub const MAX_CACHE_BYTES: u64 = 64 * 1024 * 1024;

/// User-given text (a name from a library or certificate, a file path) made safe to print:
/// every character the kernel refuses in certificates (control characters — newline, ESC,
/// DEL —, U+2028/U+2029, bidirectional overrides and isolates) is written as its escape
/// (`\n`, `\u{1b}`, …) with `char::escape_debug`, so the text cannot start a new line or
/// send a terminal sequence.
pub fn shown(s: &str) -> String {
    safeswitch_kernel::body::escape_forbidden(s)
}

/// [`shown`] of a path's display form.
pub fn shown_path(p: &Path) -> String {
    shown(&p.display().to_string())
}

/// Reads the regular file at `path`, at most `limit` bytes: a FIFO, a device (`/dev/zero`), a
/// directory or a socket is refused before it is opened (so a FIFO cannot block), and the
/// file is read through `Read::take(limit + 1)`, so more than `limit` bytes are refused after
/// reading at most one byte too many. Errors keep their `ErrorKind` (`NotFound`, …); the
/// refusals are `InvalidInput` saying what the path is (`it is a FIFO (named pipe), not a
/// regular file`, `larger than the limit of N bytes`); callers name the path.
pub fn read_bounded(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    let refuse = |what: String| std::io::Error::new(std::io::ErrorKind::InvalidInput, what);
    if let Some(what) = not_regular(&std::fs::metadata(path)?.file_type()) {
        return Err(refuse(format!("it is {what}, not a regular file")));
    }
    let file = std::fs::File::open(path)?;
    // The path may have been replaced between the check and the open.
    if let Some(what) = not_regular(&file.metadata()?.file_type()) {
        return Err(refuse(format!("it is {what}, not a regular file")));
    }
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(refuse(format!(
            "it is larger than the limit of {limit} bytes"
        )));
    }
    Ok(bytes)
}

/// A cache entry's bytes ([`read_bounded`] at [`MAX_CACHE_BYTES`]): `Ok(None)` when there is
/// no such file, `Err(why)` naming the file when it cannot be read.
pub fn read_cache_entry(path: &Path) -> Result<Option<Vec<u8>>, String> {
    match read_bounded(path, MAX_CACHE_BYTES) {
        Ok(b) => Ok(Some(b)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: cannot be read: {e}", shown_path(path))),
    }
}

/// [`read_bounded`] as UTF-8 text (`InvalidData` if it is not).
pub fn read_bounded_text(path: &Path, limit: u64) -> std::io::Result<String> {
    String::from_utf8(read_bounded(path, limit)?)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
}

/// Checks, before any work, that `out` can be written: its directory exists, is a directory,
/// and a file can be created in it (one is created and removed again). The message names the
/// directory.
pub fn check_output_dir(out: &Path) -> Result<(), String> {
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let d = shown_path(&dir);
    if out.file_name().is_none() {
        return Err(format!(
            "cannot write {}: it names no file",
            shown_path(out)
        ));
    }
    match std::fs::metadata(&dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(format!(
                "cannot write {}: the directory {d} does not exist",
                shown_path(out)
            ));
        }
        Err(e) => return Err(format!("cannot use the directory {d}: {e}")),
        Ok(m) if !m.is_dir() => {
            return Err(format!(
                "cannot write {}: {d} is not a directory",
                shown_path(out)
            ));
        }
        Ok(_) => {}
    }
    let probe = dir.join(format!(".safeswitch-write-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(f) => {
            drop(f);
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(format!(
            "cannot write {}: the directory {d} is not writable ({e})",
            shown_path(out)
        )),
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, flushed to
/// disk, then renamed over the target. On error the temporary file is removed and the target
/// is untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Hex SHA-256 of the parts, each prefixed by its length (so `["ab", "c"]` and `["a", "bc"]`
/// differ).
pub fn sha256_hex(parts: &[&[u8]]) -> String {
    use sha2::Digest;
    let mut h = sha2::Sha256::new();
    for p in parts {
        h.update((p.len() as u64).to_le_bytes());
        h.update(p);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_read_refuses_limit_plus_one_and_non_files() {
        let dir = std::env::temp_dir().join(format!("safeswitch-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("f.toml");
        std::fs::write(&p, vec![b'x'; 101]).unwrap();
        assert_eq!(read_bounded(&p, 101).unwrap().len(), 101);
        let e = read_bounded(&p, 100).unwrap_err().to_string();
        assert!(e.contains("larger than the limit of 100 bytes"), "{e}");
        let e = read_bounded(&dir, 100).unwrap_err().to_string();
        assert!(e.contains("a directory, not a regular file"), "{e}");
        let e = read_bounded(Path::new("/dev/zero"), 100)
            .unwrap_err()
            .to_string();
        assert!(e.contains("character device, not a regular file"), "{e}");
        assert_eq!(
            read_bounded(&dir.join("missing"), 1).unwrap_err().kind(),
            std::io::ErrorKind::NotFound
        );
        assert!(check_output_dir(&p).is_ok());
        let e = check_output_dir(&dir.join("no/such/out.json")).unwrap_err();
        assert!(e.contains("no/such") && e.contains("does not exist"), "{e}");
        let e = check_output_dir(&p.join("out.json")).unwrap_err();
        assert!(e.contains("is not a directory"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
