//! Helpers shared by the preview tests: compiling small shaders, building
//! scenes and measuring images.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use glam::Vec3;
use wrinkle_compiler::ir::{Module, ParamValues};
use wrinkle_runtime::jit::JitShader;
use wrinkle_runtime::render::camera::Camera;
use wrinkle_runtime::render::env::Environment;
use wrinkle_runtime::render::raycast::{
    self, Background, Image, NoProgress, RenderSettings, Scene, ShadeMode, ShaderRef,
};
use wrinkle_runtime::render::shade::{Lighting, Material};
use wrinkle_runtime::render::surface::Surface;

/// Compiles `.bump` source, panicking with the diagnostics.
pub fn module(source: &str) -> Module {
    match wrinkle_compiler::compile(source, "test.bump") {
        Ok(c) => c.module,
        Err(e) => panic!("{}", e.render()),
    }
}

pub fn jit(source: &str) -> (JitShader, ParamValues) {
    let m = module(source);
    let params = ParamValues::defaults(&m);
    (JitShader::compile(&m).unwrap(), params)
}

/// A magenta no surface should produce.
pub const MAGENTA: Vec3 = Vec3::new(1.0, 0.0, 1.0);

/// Renders `surface` against a solid magenta background.
#[allow(clippy::too_many_arguments)]
pub fn render(
    source: &str,
    surface: &dyn Surface,
    camera: Camera,
    lighting: &Lighting,
    material: Material,
    mode: ShadeMode,
    size: u32,
    spp: u32,
) -> Image {
    let settings = RenderSettings::new(size, size, spp, mode);
    render_settings(source, surface, camera, lighting, material, settings)
}

/// As [`render`], with explicit settings.
pub fn render_settings(
    source: &str,
    surface: &dyn Surface,
    camera: Camera,
    lighting: &Lighting,
    material: Material,
    settings: RenderSettings,
) -> Image {
    let (jit, params) = jit(source);
    let env = Environment::default();
    let scene = Scene {
        surface,
        camera,
        lighting,
        material,
        env: &env,
        background: Background::Solid(MAGENTA),
    };
    let shader = ShaderRef {
        jit: &jit,
        params: &params,
    };
    raycast::render(&shader, &scene, &settings, &NoProgress, None).unwrap()
}

/// Pixels that are not the background colour.
pub fn foreground_mask(image: &Image) -> Vec<bool> {
    image.rgb.chunks(3).map(|p| p != [255, 0, 255]).collect()
}

/// Pixels every sample of which hit the surface.
pub fn fully_covered(image: &Image) -> Vec<bool> {
    image.coverage.iter().map(|&c| c == 255).collect()
}

/// Mean linear value of channel `c` over the pixels in `mask`.
pub fn mean_linear(image: &Image, mask: &[bool], c: usize) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for (px, &m) in image.rgb.chunks(3).zip(mask) {
        if m {
            sum += f64::from(wrinkle_runtime::render::shade::srgb_to_linear(px[c]));
            n += 1;
        }
    }
    assert!(n > 0, "no pixels in the mask");
    sum / n as f64
}
