//! Front end: lexer, parser, AST, semantic analysis, lowering to IR.
pub mod ast;
pub mod lexer;
pub mod parser;
pub mod sema;

// The generated tables assert their own internal invariants with `panic!`;
// those are lalrpop's, unreachable from any input, so the lints are lifted here only.
lalrpop_util::lalrpop_mod!(
    #[allow(
        clippy::all,
        clippy::pedantic,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        unused
    )]
    grammar,
    "/front/grammar.rs"
);
