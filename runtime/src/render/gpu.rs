//! The GPU path of `bake --gpu`: the compute host is the `wrinkle-gpu`
//! crate (shared with the tests that run generated WGSL), re-exported here.

pub use wrinkle_gpu::{Bound, Gpu, GpuError, Resource, open_for_test};
