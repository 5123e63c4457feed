//! Generates the parser from `src/front/grammar.lalrpop`.
fn main() {
    println!("cargo:rerun-if-changed=src/front/grammar.lalrpop");
    if let Err(err) = lalrpop::Configuration::new()
        .use_cargo_dir_conventions()
        .process_file("src/front/grammar.lalrpop")
    {
        eprintln!("lalrpop failed: {err}");
        std::process::exit(1);
    }
}
