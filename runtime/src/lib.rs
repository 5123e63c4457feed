//! Wrinkle runtime: the Cranelift JIT host and the software renderer.
//!
//! [`jit::JitShader`] compiles a shader from `wrinkle-compiler` to native
//! SIMD code and evaluates `F`, `(F, F_u, F_v)` or the albedo over batches
//! of points or whole pixel grids; see its example. [`render`] is the CPU
//! preview renderer built on it.
pub mod jit;
pub mod output;
pub mod render;
