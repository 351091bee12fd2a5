//! Reading input files with limits: only regular files (a FIFO would block forever, a
//! device such as /dev/zero would never end), and no larger than a stated size, checked
//! before anything is read and again while reading (a file that grows meanwhile).

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// The largest text input people write (a part, a gripper, a manifest): 64 MiB, about
/// two million vertices of a part file.
pub const MAX_TEXT_BYTES: u64 = 64 << 20;

/// The largest report.json `verify --report` reads: 4 GiB, far beyond what `analyze`
/// writes (cage outlines are stored once and simplified: a few MiB for 100 basins of a
/// 10,000-vertex part), so that any report formcage wrote is read, given the memory.
pub const MAX_REPORT_BYTES: u64 = 4 << 30;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |error| Error::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// A file as the inputs' memory knows it: device, inode, size and modification time in
/// nanoseconds. The size and time keep a new file that reuses a deleted input's inode
/// from passing for it.
type FileId = (u64, u64, u64, i64);

/// The files this process has read as inputs: outputs must not replace them
/// ([`is_input`]).
static READ: std::sync::Mutex<Vec<FileId>> = std::sync::Mutex::new(Vec::new());

#[cfg(unix)]
fn file_id(meta: &std::fs::Metadata) -> Option<FileId> {
    use std::os::unix::fs::MetadataExt;
    let mtime = meta.mtime().saturating_mul(1_000_000_000) + meta.mtime_nsec();
    Some((meta.dev(), meta.ino(), meta.size(), mtime))
}

#[cfg(not(unix))]
fn file_id(_meta: &std::fs::Metadata) -> Option<FileId> {
    None
}

/// Whether inputs are remembered ([`track_inputs`]).
static TRACKING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(true);

/// Turns the memory of inputs on (the default: a command is one run) or off (a
/// long-lived process such as the Python module, where a file read once may be an output
/// of a later call) and forgets what was read.
pub fn track_inputs(on: bool) {
    TRACKING.store(on, std::sync::atomic::Ordering::Relaxed);
    READ.lock().unwrap_or_else(|e| e.into_inner()).clear();
}

fn remember_input(meta: &std::fs::Metadata) {
    if !TRACKING.load(std::sync::atomic::Ordering::Relaxed) {
        return;
    }
    if let Some(id) = file_id(meta) {
        let mut read = READ.lock().unwrap_or_else(|e| e.into_inner());
        if !read.contains(&id) {
            read.push(id);
        }
    }
}

/// Whether the file with this metadata (its own, not a link's target) is one this
/// process read as an input: the same file, under any name or hard link.
pub fn is_input(meta: &std::fs::Metadata) -> bool {
    file_id(meta).is_some_and(|id| READ.lock().unwrap_or_else(|e| e.into_inner()).contains(&id))
}

/// Reads at most `max` bytes of the regular file `path`; refuses anything else. The file
/// is remembered as an input, which no output of the process may replace.
pub fn read_bytes(path: &Path, max: u64) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(io(path))?;
    let refuse = |message: String| Error::Format {
        path: path.to_path_buf(),
        message,
    };
    if meta.is_dir() {
        return Err(refuse("is a folder, not a file".into()));
    }
    if !meta.is_file() {
        return Err(refuse(
            "is not a regular file (a pipe, socket or device is not read)".into(),
        ));
    }
    let too_big = |len: u64| {
        refuse(format!(
            "is {} MiB; this input is limited to {} MiB",
            len.div_ceil(1 << 20),
            max >> 20
        ))
    };
    if meta.len() > max {
        return Err(too_big(meta.len()));
    }
    remember_input(&meta);
    let f = std::fs::File::open(path).map_err(io(path))?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.take(max + 1).read_to_end(&mut bytes).map_err(io(path))?;
    if bytes.len() as u64 > max {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Reads a UTF-8 text input of at most [`MAX_TEXT_BYTES`].
pub fn read_text(path: &Path) -> Result<String> {
    read_text_within(path, MAX_TEXT_BYTES)
}

/// Reads a UTF-8 text input of at most `max` bytes.
pub fn read_text_within(path: &Path, max: u64) -> Result<String> {
    let bytes = read_bytes(path, max)?;
    String::from_utf8(bytes).map_err(|e| Error::Format {
        path: path.to_path_buf(),
        message: format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_regular_and_large_files_are_refused() {
        let e = read_text(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        let d = tempfile::tempdir().unwrap();
        let e = read_text(d.path()).unwrap_err().to_string();
        assert!(e.contains("folder"), "{e}");
        let p = d.path().join("big");
        std::fs::write(&p, vec![b' '; 2 << 20]).unwrap();
        let e = read_bytes(&p, 1 << 20).unwrap_err().to_string();
        assert!(
            e.contains("is 2 MiB") && e.contains("limited to 1 MiB"),
            "{e}"
        );
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert!(read_text(&p).unwrap_err().to_string().contains("UTF-8"));
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("fifo");
        // mkfifo is part of coreutils, on every machine this runs on.
        let made = std::process::Command::new("mkfifo").arg(&p).status();
        assert!(made.is_ok_and(|s| s.success()), "mkfifo failed");
        let e = read_text(&p).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
    }
}
