//! `wrinkle`: the command line (SPEC §10).
//!
//! Exit status: 0 on success, 1 on any user error (diagnostics, bad
//! arguments, unwritable outputs), 2 for command-line syntax errors (clap).

mod cli;
mod cmd_bake;
mod cmd_preview;

fn main() {
    let code = cli::run();
    std::process::exit(code);
}
