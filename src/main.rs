//! `wrinkle`: the command line (SPEC §10).
//!
//! Exit status: 0 on success (and for `--help`, `--version`), 1 on any
//! error: diagnostics, bad arguments, command-line syntax (SPEC §8 says
//! every error exits with 1, so clap's usual 2 is not used), unwritable
//! outputs.

mod cli;
mod cmd_bake;
mod cmd_preview;

fn main() {
    // Every stage that recurses over a program's nesting runs on a stack
    // sized for the deepest program the limits allow.
    let code = wrinkle_compiler::stack::on_deep_stack(cli::run);
    std::process::exit(code);
}
