//! Back ends: each lowers the flat IR of [`crate::ir`] to a target representation.

pub mod clif;
pub mod wgsl;
