//! Back ends: lowering the flat IR to target code.

pub mod clif;
pub mod wgsl;
