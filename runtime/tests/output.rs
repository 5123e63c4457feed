//! `output::write_atomically` on what `-o` may name besides a new regular
//! file: an existing file (replaced whole, or kept on failure), a symbolic
//! link (its target is replaced, the link stays), a FIFO or a device
//! (written directly, never replaced by a regular file: as root, a rename
//! over `/dev/null` replaced the device; a FIFO stands for devices here, so
//! that a regression cannot break the machine running the test).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::{Read, Write};
use std::path::Path;

use files_support::entries as names;
use wrinkle_runtime::output::{OutputError, write_atomically};

mod files_support;

fn temp_dir(name: &str) -> std::path::PathBuf {
    files_support::temp_dir("output", name)
}

fn put(path: &Path, bytes: &'static [u8]) -> Result<(), OutputError<std::io::Error>> {
    write_atomically(path, |out| out.write_all(bytes))
}

#[test]
fn regular_files_are_replaced_whole_or_not_at_all() {
    let dir = temp_dir("regular");
    let file = dir.join("out.wgsl");
    put(&file, b"first").unwrap();
    put(&file, b"second").unwrap();
    assert_eq!(std::fs::read(&file).unwrap(), b"second");
    let failed = write_atomically(&file, |out| {
        out.write_all(b"half").unwrap();
        Err("the encoder failed")
    });
    assert!(matches!(
        failed,
        Err(OutputError::Write("the encoder failed"))
    ));
    assert_eq!(std::fs::read(&file).unwrap(), b"second");
    assert_eq!(names(&dir), ["out.wgsl"], "no temporary is left behind");
    let Err(OutputError::Io(why)) = put(&dir.join("missing/out.wgsl"), b"x") else {
        panic!("a missing folder is an error");
    };
    assert!(why.contains("does not exist"), "{why}");
    let Err(OutputError::Io(why)) = put(&dir, b"x") else {
        panic!("a folder is an error");
    };
    assert!(why.contains("is a folder"), "{why}");
}

#[cfg(unix)]
#[test]
fn a_symbolic_link_is_followed_and_kept() {
    let dir = temp_dir("link");
    std::fs::create_dir(dir.join("real")).unwrap();
    std::fs::write(dir.join("real/shader.wgsl"), b"old").unwrap();
    std::os::unix::fs::symlink("real/shader.wgsl", dir.join("link.wgsl")).unwrap();
    put(&dir.join("link.wgsl"), b"new").unwrap();
    let link = std::fs::symlink_metadata(dir.join("link.wgsl")).unwrap();
    assert!(link.file_type().is_symlink(), "the link was replaced");
    assert_eq!(std::fs::read(dir.join("real/shader.wgsl")).unwrap(), b"new");
    assert_eq!(names(&dir.join("real")), ["shader.wgsl"]);
    // A link to a file not there yet creates it.
    std::os::unix::fs::symlink("real/later.wgsl", dir.join("later.wgsl")).unwrap();
    put(&dir.join("later.wgsl"), b"made").unwrap();
    assert_eq!(std::fs::read(dir.join("real/later.wgsl")).unwrap(), b"made");
}

#[cfg(unix)]
#[test]
fn a_fifo_is_written_directly_and_stays_a_fifo() {
    use std::os::unix::fs::FileTypeExt;
    let dir = temp_dir("fifo");
    let fifo = dir.join("pipe");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipped: mkfifo is not available");
        return;
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut got = Vec::new();
            std::fs::File::open(fifo)
                .unwrap()
                .read_to_end(&mut got)
                .unwrap();
            got
        })
    };
    put(&fifo, b"through the pipe").unwrap();
    assert_eq!(reader.join().unwrap(), b"through the pipe");
    let meta = std::fs::symlink_metadata(&fifo).unwrap();
    assert!(meta.file_type().is_fifo(), "the FIFO was replaced");
    assert_eq!(names(&dir), ["pipe"]);
}
