//! Atomic writes. A single file is written under a temporary name in its folder, synced and
//! renamed ([`write_atomic`]). A folder of files that belong together (a surface folder, an
//! analysis folder) is an [`AtomicDir`]: it is locked against other runs when opened, before
//! any work is done; every file is staged under a temporary name; `commit` first removes
//! the old index files (surface.json, report.json: the files a reader trusts), renames the
//! data files, and renames the index files last. A run stopped at any point therefore leaves
//! either the old folder, or the new one, or data files without an index (which readers
//! refuse) — never a new figure beside an old report.
//!
//! Temporaries are named `.NAME.PID.tmp`. They are removed when a set is dropped, by
//! [`remove_all_temporaries`] (the binary calls it on SIGINT/SIGTERM), and, after a SIGKILL,
//! by the next run that opens the folder: it holds the folder's lock, so every temporary it
//! finds belongs to a run that is gone.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{Error, Result};

/// The lock file of a locked folder on systems where the folder itself cannot be locked.
pub const LOCK_FILE: &str = ".formcage.lock";

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |error| Error::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// Temporaries being written now, by every set and every [`write_atomic`] of the process,
/// so an interrupt can remove them.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

fn track(tmp: &Path) {
    live().push(tmp.to_path_buf());
}

fn untrack(tmp: &Path) {
    let mut l = live();
    if let Some(k) = l.iter().position(|p| p == tmp) {
        l.swap_remove(k);
    }
}

/// Removes every temporary this process is writing (for a signal handler: the process is
/// about to exit, so nothing will finish them). Returns how many were removed.
pub fn remove_all_temporaries() -> usize {
    let l = live();
    l.iter().filter(|p| std::fs::remove_file(p).is_ok()).count()
}

/// The temporary name a file is written under before its rename.
pub fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// True for a name [`temp_name`] makes (of any process).
fn is_temp_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('.').and_then(|n| n.strip_suffix(".tmp")) else {
        return false;
    };
    rest.rsplit_once('.')
        .is_some_and(|(base, pid)| !base.is_empty() && pid.parse::<u32>().is_ok())
}

/// Refuses an output path whose rename would replace something other than a regular file
/// (a device node, a FIFO, a socket, a folder) or a file this process read as an input
/// (under any name or hard link: `import part.dxf --out part.dxf`). A symbolic link is
/// replaced itself, not what it points to, and is allowed.
pub fn check_destination(path: &Path) -> Result<()> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(meta) => meta,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io_err(path)(e)),
    };
    let kind = meta.file_type();
    if kind.is_symlink() {
        return Ok(());
    }
    if !kind.is_file() {
        return Err(Error::Invalid(format!(
            "{} exists and is not a regular file (a device, pipe, socket or folder); \
             formcage replaces only regular files",
            path.display()
        )));
    }
    if crate::input::is_input(&meta) {
        return Err(Error::Invalid(format!(
            "{} is an input of this run; write the output elsewhere",
            path.display()
        )));
    }
    Ok(())
}

/// Writes `path` atomically with the bytes `fill` produces ([`check_destination`] first).
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    check_destination(path)?;
    let tmp = temp_name(path);
    track(&tmp);
    let res = write_synced(&tmp, fill).and_then(|()| std::fs::rename(&tmp, path));
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    untrack(&tmp);
    res.map_err(io_err(path))
}

fn write_synced(
    tmp: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let f = std::fs::File::create(tmp)?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
    fill(&mut w)?;
    let f = w.into_inner().map_err(|e| e.into_error())?;
    f.sync_all()
}

fn remove_temporaries(dir: &Path, depth: usize) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        if is_dir && depth > 0 {
            remove_temporaries(&e.path(), depth - 1);
        } else if !is_dir && is_temp_name(&e.file_name().to_string_lossy()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Creates `dir` (and its parents) if needed; returns the topmost folder it created, if
/// any, so a failed run can remove what it made.
fn create_dirs(dir: &Path) -> std::io::Result<Option<PathBuf>> {
    let mut missing = None;
    let mut d = Some(dir);
    while let Some(p) = d {
        if p.as_os_str().is_empty() || p.exists() {
            break;
        }
        missing = Some(p.to_path_buf());
        d = p.parent();
    }
    std::fs::create_dir_all(dir)?;
    Ok(missing)
}

/// What writes one file of [`AtomicDir::stage_parallel`] (on a thread of its own).
pub type Fill<'a> = Box<dyn FnOnce(&mut dyn Write) -> std::io::Result<()> + Send + 'a>;

/// Locks the existing folder `dir` against other formcage runs: flock on the folder's
/// own handle (released when the process ends, however it ends), or where a folder cannot
/// be opened as a file, on [`LOCK_FILE`] in it. Returns the locked file and whether it is
/// the lock file (which the caller removes when done). A folder locked already is an
/// error saying it is in use.
fn lock_folder(dir: &Path) -> Result<(std::fs::File, bool)> {
    match std::fs::File::open(dir) {
        Ok(f) if cfg!(unix) => take_lock(f, dir, dir).map(|f| (f, false)),
        _ => lock_in(dir, LOCK_FILE).map(|f| (f, true)),
    }
}

/// Locks the file `name` in the folder `dir` (created if missing, and left there: removing
/// it would let a third run lock a new file while a second still holds the old one), with
/// the error of [`lock_folder`] where another run holds it.
pub fn lock_in(dir: &Path, name: &str) -> Result<std::fs::File> {
    let p = dir.join(name);
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&p)
        .map_err(io_err(&p))?;
    take_lock(f, &p, dir)
}

/// flock on `file` (at `path`), or the error that `dir` is in use.
fn take_lock(file: std::fs::File, path: &Path, dir: &Path) -> Result<std::fs::File> {
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(Error::Invalid(format!(
            "{} is in use by another formcage run (wait for it, or write elsewhere)",
            dir.display()
        ))),
        Err(std::fs::TryLockError::Error(e)) => Err(io_err(path)(e)),
    }
}

/// A set of files that appear together or not at all, in one locked folder.
pub struct AtomicDir {
    dir: PathBuf,
    /// (temporary, final path, is an index file)
    staged: Vec<(PathBuf, PathBuf, bool)>,
    /// Old files of this kind of folder that the new set must not leave behind.
    stale: Vec<PathBuf>,
    committed: bool,
    /// The folder this set created (removed again if nothing is committed).
    created: Option<PathBuf>,
    /// Sub-folders made for staged names (removed again, when empty, if nothing is
    /// committed).
    made: Vec<PathBuf>,
    /// Held for the set's life: another run into the same folder is refused.
    lock: Option<std::fs::File>,
    /// The lock is [`LOCK_FILE`] (removed at the end), not the folder's own handle.
    lock_file: bool,
}

impl AtomicDir {
    /// Creates the folder if needed, takes its lock (a second run into the same folder
    /// gets an error saying it is in use), checks that it can be written, and removes the
    /// temporaries of runs that were killed. Call it before the work whose results it
    /// will hold, so an unusable destination is found first.
    pub fn new(dir: &Path) -> Result<AtomicDir> {
        if dir.exists() && !dir.is_dir() {
            return Err(Error::Invalid(format!(
                "{} exists and is not a folder",
                dir.display()
            )));
        }
        let created = create_dirs(dir).map_err(io_err(dir))?;
        let mut set = AtomicDir {
            dir: dir.to_path_buf(),
            staged: Vec::new(),
            stale: Vec::new(),
            committed: false,
            created,
            made: Vec::new(),
            lock: None,
            lock_file: false,
        };
        let (lock, lock_file) = lock_folder(dir)?;
        set.lock_file = lock_file;
        set.lock = Some(lock);
        // The lock is ours, so every temporary here (and in the folders up to two levels
        // down, where sets stage "before/..." and "chosen/NAME/..." files) is left over
        // from a run that died.
        remove_temporaries(dir, 2);
        // A folder that cannot take a small file now would fail after all the work.
        set.stage(".formcage.probe", |w| w.write_all(&[0u8; 4096]))?;
        let (tmp, _, _) = set.staged.pop().expect("staged the probe");
        let _ = std::fs::remove_file(&tmp);
        untrack(&tmp);
        Ok(set)
    }

    /// The final path of `name` in the folder.
    pub fn path_of(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Stages the data file `name` with the bytes `fill` writes.
    pub fn stage(
        &mut self,
        name: &str,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<PathBuf> {
        self.stage_as(name, false, fill)
    }

    /// Stages an index file: the file readers trust to say the folder is complete
    /// (surface.json, report.json). Index files are removed first and renamed last.
    pub fn stage_index(
        &mut self,
        name: &str,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<PathBuf> {
        self.stage_as(name, true, fill)
    }

    fn stage_as(
        &mut self,
        name: &str,
        index: bool,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<PathBuf> {
        let (tmp, path) = self.prepare(name)?;
        if let Err(e) = write_synced(&tmp, fill) {
            let _ = std::fs::remove_file(&tmp);
            untrack(&tmp);
            return Err(Error::Io { path, error: e });
        }
        self.staged.push((tmp, path.clone(), index));
        Ok(path)
    }

    /// The temporary and final path of `name`, its folder made and the temporary tracked.
    fn prepare(&mut self, name: &str) -> Result<(PathBuf, PathBuf)> {
        let path = self.dir.join(name);
        check_destination(&path)?;
        // A name may have one folder ("before/report.json"): made here, inside the lock.
        if let Some(sub) = path.parent().filter(|p| *p != self.dir) {
            if !sub.is_dir() {
                std::fs::create_dir_all(sub).map_err(io_err(sub))?;
                self.made.push(sub.to_path_buf());
            }
        }
        let tmp = temp_name(&path);
        track(&tmp);
        Ok((tmp, path))
    }

    /// Stages several data files at once, each written (and synced) by its own thread:
    /// a surface folder's .npy and its two heightmaps overlap their encoding, writing and
    /// syncing instead of queueing behind each other. The files are staged in the order
    /// given, as by that many calls of [`AtomicDir::stage`]; if any fails, none of them
    /// is staged and the first failure (in that order) is returned.
    pub fn stage_parallel(&mut self, files: Vec<(String, Fill<'_>)>) -> Result<Vec<PathBuf>> {
        let mut targets: Vec<(PathBuf, PathBuf)> = Vec::with_capacity(files.len());
        let mut fills = Vec::with_capacity(files.len());
        for (name, fill) in files {
            match self.prepare(&name) {
                Ok(t) => targets.push(t),
                Err(e) => {
                    for (tmp, _) in &targets {
                        untrack(tmp);
                    }
                    return Err(e);
                }
            }
            fills.push(fill);
        }
        let results: Vec<std::io::Result<()>> = std::thread::scope(|scope| {
            let mut jobs = targets.iter().map(|(tmp, _)| tmp.as_path()).zip(fills);
            // The first file on this thread, the others on threads of their own.
            let first = jobs.next();
            let handles: Vec<_> = jobs
                .map(|(tmp, fill)| scope.spawn(move || write_synced(tmp, fill)))
                .collect();
            let mut results: Vec<_> = first
                .map(|(tmp, fill)| write_synced(tmp, fill))
                .into_iter()
                .collect();
            for h in handles {
                results.push(h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
            }
            results
        });
        if let Some(k) = results.iter().position(|r| r.is_err()) {
            for (tmp, _) in &targets {
                let _ = std::fs::remove_file(tmp);
                untrack(tmp);
            }
            let error = results.into_iter().nth(k).and_then(|r| r.err());
            return Err(Error::Io {
                path: targets.swap_remove(k).1,
                error: error.expect("the failed file's error"),
            });
        }
        Ok(targets
            .into_iter()
            .map(|(tmp, path)| {
                self.staged.push((tmp, path.clone(), false));
                path
            })
            .collect())
    }

    /// Files of this kind of folder (in `prefix`: "" or "before/") from an earlier run that
    /// `commit` removes unless the new set writes them too (pose_4.png when the new
    /// analysis draws three poses).
    pub fn replaces(&mut self, prefix: &str, keep: impl Fn(&str) -> bool) {
        if let Ok(rd) = std::fs::read_dir(self.dir.join(prefix)) {
            for e in rd.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if keep(&name) {
                    self.stale.push(e.path());
                }
            }
        }
    }

    /// Puts the staged files in place: the old index files go first, then the data files
    /// are renamed, then the index files. Returns the paths written, in staging order.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        // Checked again (something may have appeared since staging), before anything moves.
        for (_, path, _) in &self.staged {
            check_destination(path)?;
        }
        for (_, path, index) in &self.staged {
            if *index {
                match std::fs::remove_file(path) {
                    Ok(()) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(io_err(path)(e)),
                }
            }
        }
        for stale in &self.stale {
            if !self.staged.iter().any(|(_, p, _)| p == stale) {
                let _ = std::fs::remove_file(stale);
            }
        }
        for pass_index in [false, true] {
            for (tmp, path, index) in &self.staged {
                if *index == pass_index {
                    std::fs::rename(tmp, path).map_err(io_err(path))?;
                    untrack(tmp);
                }
            }
        }
        self.committed = true;
        Ok(self.staged.iter().map(|(_, p, _)| p.clone()).collect())
    }
}

impl Drop for AtomicDir {
    fn drop(&mut self) {
        if !self.committed {
            // What was not renamed is still a temporary (a failed rename leaves the rest).
            for (tmp, _, _) in &self.staged {
                let _ = std::fs::remove_file(tmp);
                untrack(tmp);
            }
        }
        if self.lock.take().is_some() && self.lock_file {
            let _ = std::fs::remove_file(self.dir.join(LOCK_FILE));
        }
        if !self.committed {
            for sub in self.made.iter().rev() {
                let _ = std::fs::remove_dir(sub);
            }
            if let Some(top) = &self.created {
                // Only folders this set made, and only if they are empty.
                let mut d = Some(self.dir.as_path());
                while let Some(p) = d {
                    if std::fs::remove_dir(p).is_err() || p == top {
                        break;
                    }
                    d = p.parent();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_names_are_recognised() {
        let t = temp_name(Path::new("/x/surface.npy"));
        assert!(is_temp_name(&t.file_name().unwrap().to_string_lossy()));
        assert!(!is_temp_name("surface.npy"));
        assert!(!is_temp_name(".hidden.tmp"));
        assert!(!is_temp_name(".a.b.tmp"));
        assert!(is_temp_name(".surface.npy.123.tmp"));
    }

    #[test]
    fn a_second_set_on_one_folder_is_refused_until_the_first_ends() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let a = AtomicDir::new(&out).unwrap();
        let e = AtomicDir::new(&out).err().unwrap();
        assert!(e.to_string().contains("in use"), "{e}");
        drop(a);
        assert!(!out.exists(), "an uncommitted new folder is removed");
        let mut b = AtomicDir::new(&out).unwrap();
        b.stage("x", |w| w.write_all(b"1")).unwrap();
        b.commit().unwrap();
        assert_eq!(std::fs::read(out.join("x")).unwrap(), b"1");
        assert!(!out.join(LOCK_FILE).exists());
    }

    #[test]
    fn stale_temporaries_and_files_are_removed() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path();
        std::fs::write(out.join(".surface.npy.999999.tmp"), b"left by a kill").unwrap();
        std::fs::write(out.join("pose_4.png"), b"old").unwrap();
        std::fs::write(out.join("report.json"), b"old").unwrap();
        let mut set = AtomicDir::new(out).unwrap();
        assert!(!out.join(".surface.npy.999999.tmp").exists());
        set.replaces("", |n| n.starts_with("pose_"));
        set.stage("pose_1.png", |w| w.write_all(b"new")).unwrap();
        set.stage_index("report.json", |w| w.write_all(b"new"))
            .unwrap();
        set.commit().unwrap();
        assert!(!out.join("pose_4.png").exists());
        assert_eq!(std::fs::read(out.join("report.json")).unwrap(), b"new");
    }
}
