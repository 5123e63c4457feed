//! Compiles `shaders/*.bump` into OUT_DIR: `ripples.wgsl` and
//! `ripples_params.rs` (the WGSL as a string and the typed params struct).

fn main() {
    wrinkle_build::build("shaders");
}
