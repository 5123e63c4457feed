//! Front end: lexer, parser, AST, semantic analysis, lowering to IR.
pub mod ast;
pub mod lexer;
pub mod parser;
pub mod sema;

lalrpop_util::lalrpop_mod!(
    #[allow(clippy::all, clippy::pedantic, unused)]
    grammar,
    "/front/grammar.rs"
);
