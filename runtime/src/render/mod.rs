//! The software renderer: preview, bake and displacement, driven by the JIT.
pub mod bake;
pub mod camera;
pub mod displace;
pub mod env;
pub mod gpu;
pub mod mesh;
pub mod preview;
pub mod raster;
pub mod raycast;
pub mod shade;
pub mod shapes;
pub mod surface;
pub mod text;
pub mod watch;
