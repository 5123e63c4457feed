//! Back ends: lowering the flat IR to target code.

// Not yet converted to checked access (issue 7): both back ends are being
// edited on other branches; their indices are into IR arenas the verifier
// has checked and into fixed-arity operand lists.
#[allow(clippy::indexing_slicing)]
pub mod clif;
pub mod wgsl;
