//! Running the `wrinkle` binary from the integration tests: one copy of the
//! spawn-feed-collect code for `cli.rs`, `cli_preview.rs`, `bake_cli.rs`
//! and `hostile.rs` (each includes it with `#[path]`).
#![allow(dead_code)]

use std::io::Write;
use std::process::{Command, Output, Stdio};

/// Runs `wrinkle args…` in the package root with `stdin` as its standard
/// input (closed at once when `None`) and collects its output.
pub fn wrinkle_bytes(args: &[&str], stdin: Option<&[u8]>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wrinkle"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let mut input = child.stdin.take().expect("a piped stdin");
    if let Some(bytes) = stdin {
        // The binary may exit before reading (a bad argument): ignore a
        // broken pipe.
        let _ = input.write_all(bytes);
    }
    drop(input);
    child.wait_with_output().expect("the binary finishes")
}

/// [`wrinkle_bytes`] with text input.
pub fn wrinkle(args: &[&str], stdin: Option<&str>) -> Output {
    wrinkle_bytes(args, stdin.map(str::as_bytes))
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
