//! Writing an output file so that a failed run never leaves a partial one.
//!
//! SPEC §10: outputs are written atomically (a temporary file, then a
//! rename). That is right for a regular file, and wrong for everything
//! else a graphics programmer points `-o` at: renaming over `/dev/null` (as
//! root) replaces the device with a regular file, and renaming over a
//! symbolic link replaces the link instead of the file it names. So a path
//! that is not a regular file (a device, a FIFO) is written directly, and a
//! link is followed to its target, which is then replaced atomically.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why an output could not be written, as a sentence without the path
/// (callers name the path in their own error).
#[derive(Debug)]
pub enum OutputError<E> {
    /// The folder, the path or the file system refused.
    Io(String),
    /// `write` failed; the old file, if any, is untouched.
    Write(E),
}

impl<E: std::fmt::Display> std::fmt::Display for OutputError<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OutputError::Io(message) => f.write_str(message),
            OutputError::Write(e) => e.fmt(f),
        }
    }
}

/// The folder `path` is in: its parent, or `.` for a bare file name.
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Creates or replaces `path` with what `write` produces: through a
/// temporary file in the same folder and a rename when `path` is (or will
/// be) a regular file, so readers never see a partial file and a failure
/// leaves an existing file as it was; directly when it is a device or a
/// FIFO; at its target when it is a symbolic link.
pub fn write_atomically<E>(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), E>,
) -> Result<(), OutputError<E>> {
    let io = |e: std::io::Error| OutputError::Io(e.to_string());
    let target = resolve_links(path);
    let folder = folder_of(&target);
    if !folder.is_dir() {
        let why = if folder.exists() {
            "is not a folder"
        } else {
            "does not exist"
        };
        return Err(OutputError::Io(format!(
            "the folder {} {why}",
            folder.display()
        )));
    }
    if let Ok(meta) = std::fs::metadata(&target) {
        if meta.is_dir() {
            return Err(OutputError::Io(
                "it is a folder (name the output file)".into(),
            ));
        }
        if !meta.is_file() {
            // A device or a FIFO: nothing to replace, and nothing a reader
            // could see half-written that it would not see anyway.
            let file = File::options().write(true).open(&target).map_err(io)?;
            let mut buffered = BufWriter::new(file);
            write(&mut buffered).map_err(OutputError::Write)?;
            return buffered.flush().map_err(io);
        }
    }
    let Some(name) = target.file_name() else {
        return Err(OutputError::Io("the path names no file".into()));
    };
    static SERIAL: AtomicU64 = AtomicU64::new(0);
    let temp = folder.join(format!(
        ".{}.wrinkle-{}-{}.tmp",
        name.to_string_lossy(),
        std::process::id(),
        SERIAL.fetch_add(1, Ordering::Relaxed)
    ));
    let file = File::options()
        .write(true)
        .create_new(true)
        .open(&temp)
        .map_err(io)?;
    let mut buffered = BufWriter::with_capacity(1 << 20, file);
    let result = write(&mut buffered)
        .map_err(OutputError::Write)
        .and_then(|()| buffered.flush().map_err(io))
        .and_then(|()| std::fs::rename(&temp, &target).map_err(io));
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

/// `path` with symbolic links followed to the file they name (which may
/// not exist yet); `path` itself when it is no link or the link is broken
/// in a way that names no file.
fn resolve_links(path: &Path) -> PathBuf {
    let mut current = path.to_path_buf();
    // A bound, so a cycle of links ends (the write then fails on it).
    for _ in 0..40 {
        let Ok(meta) = std::fs::symlink_metadata(&current) else {
            return current;
        };
        if !meta.file_type().is_symlink() {
            return current;
        }
        let Ok(next) = std::fs::read_link(&current) else {
            return current;
        };
        current = match current.parent() {
            Some(folder) if next.is_relative() => folder.join(next),
            _ => next,
        };
    }
    current
}
