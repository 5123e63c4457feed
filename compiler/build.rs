//! Generates the parser from `src/front/grammar.lalrpop` into `OUT_DIR`.
fn main() {
    println!("cargo:rerun-if-changed=src/front/grammar.lalrpop");
    if let Err(err) = lalrpop::process_src() {
        eprintln!("lalrpop failed: {err}");
        std::process::exit(1);
    }
}
