//! The software renderer: preview, bake and displacement, driven by the JIT.
pub mod camera;
pub mod env;
pub mod preview;
pub mod raycast;
pub mod shade;
pub mod shapes;
pub mod surface;
pub mod text;
pub mod watch;
