//! Reading a user-given file with a bound: the path must name a regular file (a FIFO, a
//! device such as `/dev/zero`, a directory or a socket is refused before it is opened, so a
//! FIFO cannot block the reader), and at most `limit` bytes are accepted — the file is read
//! through `Read::take(limit + 1)`, so an endless or growing file costs at most `limit + 1`
//! bytes of memory before it is refused.

use std::io::Read;
use std::path::Path;

/// Largest public key file read, in bytes (a key file is one line of 77 bytes).
pub const MAX_KEY_FILE_BYTES: u64 = 4096;

/// What a path names, when it is not a regular file (`None` for a regular file).
pub fn not_regular(t: &std::fs::FileType) -> Option<&'static str> {
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if t.is_char_device() {
            return Some("a character device");
        }
        if t.is_block_device() {
            return Some("a block device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// The bytes of the regular file at `path`, at most `limit` of them; every refusal names the
/// path and why (`cannot read PATH: it is a FIFO (named pipe), not a regular file`, `PATH is
/// larger than the limit of N bytes`).
pub fn read_file_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let shown = path.display();
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    if let Some(what) = not_regular(&meta.file_type()) {
        return Err(format!(
            "cannot read {shown}: it is {what}, not a regular file"
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    // The path may have been replaced between the check and the open.
    let meta = file
        .metadata()
        .map_err(|e| format!("cannot read {shown}: {e}"))?;
    if let Some(what) = not_regular(&meta.file_type()) {
        return Err(format!(
            "cannot read {shown}: it is {what}, not a regular file"
        ));
    }
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read {shown}: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!("{shown} is larger than the limit of {limit} bytes"));
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limit_and_limit_plus_one() {
        let dir =
            std::env::temp_dir().join(format!("safeswitch-kernel-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("f");
        std::fs::write(&p, vec![b'x'; 11]).unwrap();
        assert_eq!(read_file_bounded(&p, 11).unwrap().len(), 11);
        let e = read_file_bounded(&p, 10).unwrap_err();
        assert!(
            e.contains("larger than the limit of 10 bytes") && e.contains("f"),
            "{e}"
        );
        let e = read_file_bounded(&dir, 10).unwrap_err();
        assert!(e.contains("a directory"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
