//! Front end: lexer, parser, AST, semantic analysis, lowering to IR.
#[allow(clippy::all, unused)]
mod grammar {
    include!(concat!(env!("OUT_DIR"), "/grammar.rs"));
}
