//! Wrinkle runtime: the Cranelift JIT host and the software renderer.
pub mod jit;
pub mod render;
