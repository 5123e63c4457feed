//! The software renderer: preview, bake and displacement, driven by the JIT.
pub mod bake;
pub mod displace;
pub mod gpu;
pub mod mesh;
pub mod raster;
pub mod surface;
