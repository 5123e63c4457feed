//! Wrinkle runtime: the Cranelift JIT host (and, from other modules, the software renderer).

pub mod jit;
