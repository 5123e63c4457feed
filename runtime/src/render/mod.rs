//! The software renderer: preview, bake and displacement, driven by the JIT.
pub mod bake;
pub mod gpu;
pub mod surface;
