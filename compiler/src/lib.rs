//! The Wrinkle compiler: `.bump` source → typed IR → (autodiff) → back ends.
//!
//! Phases live in folders after naga's layout: `front/` (lexer, parser, AST,
//! semantic analysis and lowering to IR), `ir/` (the IR and its printer),
//! `valid/` (the IR verifier), `proc/` (IR→IR passes: autodiff, folding),
//! `interp/` (the reference interpreter), `back/` (WGSL via naga, Cranelift).
//! The crate does no I/O: callers hand it source text and get values back.

pub mod back;
pub mod diag;
pub mod front;
pub mod ir;
pub mod numeric;
