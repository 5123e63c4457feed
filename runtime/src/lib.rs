//! Wrinkle runtime: the Cranelift JIT host and the software renderer.
pub mod render;
