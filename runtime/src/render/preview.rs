//! `wrinkle preview` as a library: options, compile → JIT → render, the
//! labelled compare strip, PNG encoding and atomic writes.
//!
//! The command line (and `watch`) fill a [`PreviewOptions`] and call
//! [`preview_source`] or [`preview_module`]; everything here returns typed
//! errors carrying a message, ready to print.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use glam::Vec2;
use wrinkle_compiler::ir::{Module, ParamValues};
use wrinkle_compiler::params;

use super::camera::{self, Camera, ViewOptions};
use super::env::Environment;
use super::raycast::{
    self, Background, Image, Progress, RenderError, RenderSettings, Scene, ShadeMode, ShaderRef,
};
use super::shade::{Lighting, Material};
use super::shapes::{Shape, ShapeKind};
use super::text::Canvas;
use crate::jit::{JitError, JitShader};

/// What `--mode` shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PreviewMode {
    Bump,
    Flat,
    Normals,
    Height,
    /// True displacement (the displacement renderer).
    Displace,
}

impl PreviewMode {
    pub fn name(self) -> &'static str {
        match self {
            PreviewMode::Bump => "bump",
            PreviewMode::Flat => "flat",
            PreviewMode::Normals => "normals",
            PreviewMode::Height => "height",
            PreviewMode::Displace => "displace",
        }
    }

    fn shade_mode(self) -> Option<ShadeMode> {
        match self {
            PreviewMode::Bump => Some(ShadeMode::Bump),
            PreviewMode::Flat => Some(ShadeMode::Flat),
            PreviewMode::Normals => Some(ShadeMode::Normals),
            PreviewMode::Height => Some(ShadeMode::Height),
            PreviewMode::Displace => None,
        }
    }
}

/// Everything `wrinkle preview` can be told.
#[derive(Clone, Debug, PartialEq)]
pub struct PreviewOptions {
    pub shape: ShapeKind,
    /// Texture repeats over the shape (None: the shape's default).
    pub tiling: Option<Vec2>,
    pub mode: PreviewMode,
    /// Size of the image (of each panel with `compare`).
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// Shader evaluations per pixel (None: one per sample, exact); see
    /// [`RenderSettings::shading_rate`].
    pub shading_rate: Option<u32>,
    pub view: ViewOptions,
    /// `NAME=VALUE` assignments, applied over the defaults in order.
    pub params: Vec<String>,
    pub background: Background,
    pub material: Material,
    /// A labelled flat | bump | displace strip instead of one image.
    pub compare: bool,
}

impl Default for PreviewOptions {
    fn default() -> Self {
        PreviewOptions {
            shape: ShapeKind::Sphere,
            tiling: None,
            mode: PreviewMode::Bump,
            width: 512,
            height: 512,
            spp: 4,
            shading_rate: None,
            view: ViewOptions::default(),
            params: Vec::new(),
            background: Background::Environment,
            material: Material::default(),
            compare: false,
        }
    }
}

/// Why a preview failed; the message is ready to print.
#[derive(Clone, Debug, PartialEq)]
pub enum PreviewError {
    /// Diagnostics from the compiler, rendered.
    Compile(String),
    /// A bad `--param`.
    Param(String),
    /// A size, sample count or view out of range.
    Options(String),
    Jit(JitError),
    Render(RenderError),
    /// A feature that has not landed yet.
    NotAvailable(String),
    /// Reading an input or writing an output.
    Io(String),
}

impl fmt::Display for PreviewError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PreviewError::Compile(m) => f.write_str(m),
            PreviewError::Param(m)
            | PreviewError::Options(m)
            | PreviewError::NotAvailable(m)
            | PreviewError::Io(m) => write!(f, "error: {m}"),
            PreviewError::Jit(e) => write!(f, "error: {e}"),
            PreviewError::Render(e) => write!(f, "error: {e}"),
        }
    }
}

impl std::error::Error for PreviewError {}

impl From<RenderError> for PreviewError {
    fn from(e: RenderError) -> Self {
        match e {
            RenderError::Size(m) => PreviewError::Options(m),
            e => PreviewError::Render(e),
        }
    }
}

impl From<JitError> for PreviewError {
    fn from(e: JitError) -> Self {
        PreviewError::Jit(e)
    }
}

/// Where the time went.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timings {
    pub front_end: Duration,
    pub jit: Duration,
    pub render: Duration,
}

impl fmt::Display for Timings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "front end {:.1} ms, JIT {:.1} ms, render {:.1} ms",
            self.front_end.as_secs_f64() * 1e3,
            self.jit.as_secs_f64() * 1e3,
            self.render.as_secs_f64() * 1e3
        )
    }
}

/// A finished preview.
#[derive(Clone, Debug)]
pub struct Preview {
    pub image: Image,
    pub timings: Timings,
}

/// Checks sizes and counts before any work (the compare strip is three
/// panels wide).
pub fn check_options(opts: &PreviewOptions) -> Result<(), PreviewError> {
    let strip_width = if opts.compare {
        opts.width.checked_mul(3).ok_or_else(|| {
            PreviewError::Options(format!(
                "a compare strip of {}-pixel panels is too wide",
                opts.width
            ))
        })?
    } else {
        opts.width
    };
    raycast::check_size(strip_width, opts.height)?;
    raycast::check_spp(opts.spp)?;
    if let Some(rate) = opts.shading_rate
        && !(1..=opts.spp).contains(&rate)
    {
        return Err(PreviewError::Options(format!(
            "shading rate {rate}: use 1 to the sample count ({})",
            opts.spp
        )));
    }
    if let Some(t) = opts.tiling
        && !(t.x.is_finite()
            && t.y.is_finite()
            && t.x > 0.0
            && t.y > 0.0
            && t.x <= 1e6
            && t.y <= 1e6)
    {
        return Err(PreviewError::Options(format!(
            "tiling {},{}: both factors must be positive and finite",
            t.x, t.y
        )));
    }
    let view = &opts.view;
    let finite = |x: Option<f32>| x.is_none_or(f32::is_finite);
    if !(finite(view.azimuth_deg) && finite(view.elevation_deg)) {
        return Err(PreviewError::Options("camera angles must be finite".into()));
    }
    if let Some(d) = view.distance
        && !(d.is_finite() && d > 0.0)
    {
        return Err(PreviewError::Options(format!(
            "camera distance {d}: must be positive"
        )));
    }
    if let Some(fov) = view.fov_deg
        && !(fov.is_finite() && (1.0..=170.0).contains(&fov))
    {
        return Err(PreviewError::Options(format!(
            "field of view {fov}°: use 1 to 170 degrees"
        )));
    }
    Ok(())
}

/// The module's defaults with `assignments` applied.
pub fn param_values(module: &Module, assignments: &[String]) -> Result<ParamValues, PreviewError> {
    let mut values = ParamValues::defaults(module);
    for a in assignments {
        params::apply_assignment(module, &mut values, a)
            .map_err(|e| PreviewError::Param(e.to_string()))?;
    }
    Ok(values)
}

/// The camera `opts` asks for, framing `shape`.
pub fn camera_for(shape: &Shape, opts: &PreviewOptions) -> Camera {
    let (centre, radius) = shape.bounding_sphere();
    camera::frame_sphere(
        centre,
        radius,
        Some(opts.shape),
        &opts.view,
        opts.width as f32 / opts.height as f32,
    )
}

/// Compiles `bytes` and renders the preview.
pub fn preview_source(
    bytes: &[u8],
    file_name: &str,
    opts: &PreviewOptions,
    env: &Environment,
    progress: &dyn Progress,
    stop: Option<&AtomicBool>,
) -> Result<Preview, PreviewError> {
    check_options(opts)?;
    let t0 = Instant::now();
    let compiled = wrinkle_compiler::compile_bytes(bytes, file_name)
        .map_err(|e| PreviewError::Compile(e.render()))?;
    let front_end = t0.elapsed();
    let mut preview = preview_module(&compiled.module, opts, env, progress, stop)?;
    preview.timings.front_end = front_end;
    Ok(preview)
}

/// JIT-compiles `module` and renders the preview.
pub fn preview_module(
    module: &Module,
    opts: &PreviewOptions,
    env: &Environment,
    progress: &dyn Progress,
    stop: Option<&AtomicBool>,
) -> Result<Preview, PreviewError> {
    check_options(opts)?;
    let values = param_values(module, &opts.params)?;
    if opts.mode == PreviewMode::Displace && !opts.compare {
        // Before compiling: say so at once.
        displace_unavailable()?;
    }
    let t0 = Instant::now();
    let jit = JitShader::compile(module)?;
    let jit_time = t0.elapsed();
    let t1 = Instant::now();
    let shader = ShaderRef {
        jit: &jit,
        params: &values,
    };
    let image = render_preview(&shader, opts, env, progress, stop)?;
    Ok(Preview {
        image,
        timings: Timings {
            front_end: Duration::ZERO,
            jit: jit_time,
            render: t1.elapsed(),
        },
    })
}

/// Renders with an already compiled shader (one image, or the strip).
pub fn render_preview(
    shader: &ShaderRef<'_>,
    opts: &PreviewOptions,
    env: &Environment,
    progress: &dyn Progress,
    stop: Option<&AtomicBool>,
) -> Result<Image, PreviewError> {
    check_options(opts)?;
    if opts.compare {
        let panels = [PreviewMode::Flat, PreviewMode::Bump, PreviewMode::Displace];
        let mut images = Vec::with_capacity(panels.len());
        for mode in panels {
            let mut image = match render_mode(shader, opts, mode, env, progress, stop) {
                Ok(image) => image,
                Err(PreviewError::NotAvailable(_)) => {
                    Image::filled(opts.width, opts.height, [64, 64, 64])
                }
                Err(e) => return Err(e),
            };
            let label = if mode == PreviewMode::Displace && displace_unavailable().is_err() {
                "displace: not yet available".to_string()
            } else {
                mode.name().to_string()
            };
            let scale = (opts.width.min(opts.height) / 200).clamp(1, 6);
            Canvas {
                rgb: &mut image.rgb,
                width: image.width,
                height: image.height,
            }
            .label(&label, scale, 2 * scale);
            images.push(image);
        }
        Ok(side_by_side(&images))
    } else {
        render_mode(shader, opts, opts.mode, env, progress, stop)
    }
}

fn render_mode(
    shader: &ShaderRef<'_>,
    opts: &PreviewOptions,
    mode: PreviewMode,
    env: &Environment,
    progress: &dyn Progress,
    stop: Option<&AtomicBool>,
) -> Result<Image, PreviewError> {
    let shape = opts.shape.build(opts.tiling);
    let camera = camera_for(&shape, opts);
    let lighting = Lighting::studio(&camera);
    let scene = Scene {
        surface: &shape,
        camera,
        lighting: &lighting,
        material: opts.material,
        env,
        background: opts.background,
    };
    let Some(shade_mode) = mode.shade_mode() else {
        return render_displaced(shader, &scene, opts);
    };
    let settings = RenderSettings {
        width: opts.width,
        height: opts.height,
        spp: opts.spp,
        shading_rate: opts.shading_rate.unwrap_or(opts.spp),
        mode: shade_mode,
    };
    Ok(raycast::render(shader, &scene, &settings, progress, stop)?)
}

/// The hook for the displacement renderer (`render/displace.rs`, another
/// helper's): until it lands, `--mode displace` is refused.
fn render_displaced(
    _shader: &ShaderRef<'_>,
    _scene: &Scene<'_>,
    _opts: &PreviewOptions,
) -> Result<Image, PreviewError> {
    displace_unavailable().map(|()| Image::filled(1, 1, [0, 0, 0]))
}

fn displace_unavailable() -> Result<(), PreviewError> {
    Err(PreviewError::NotAvailable(
        "--mode displace is not yet available (the displacement renderer has not landed)".into(),
    ))
}

/// Images of one height, left to right.
pub fn side_by_side(images: &[Image]) -> Image {
    let height = images.iter().map(|i| i.height).max().unwrap_or(0);
    let width: u32 = images.iter().map(|i| i.width).sum();
    let mut out = Image::filled(width, height, [0, 0, 0]);
    let mut x0 = 0usize;
    for img in images {
        for y in 0..img.height as usize {
            let src = 3 * y * img.width as usize;
            let dst = 3 * (y * width as usize + x0);
            let n = 3 * img.width as usize;
            out.rgb[dst..dst + n].copy_from_slice(&img.rgb[src..src + n]);
            let (cs, cd) = (y * img.width as usize, y * width as usize + x0);
            out.coverage[cd..cd + img.width as usize]
                .copy_from_slice(&img.coverage[cs..cs + img.width as usize]);
        }
        x0 += img.width as usize;
    }
    out
}

/// The image as an RGB PNG (fast compression: previews are rewritten often).
pub fn encode_png(image: &Image) -> Result<Vec<u8>, PreviewError> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Adaptive)
        .write_image(
            &image.rgb,
            image.width,
            image.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| PreviewError::Io(format!("cannot encode PNG: {e}")))?;
    Ok(bytes)
}

/// Writes `bytes` to `path` through a temporary file in the same folder and
/// a rename, so readers never see a partial file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), PreviewError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(PreviewError::Io(format!(
            "cannot write {}: the folder {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp: PathBuf = dir.join(format!(".{name}.wrinkle-{}.tmp", std::process::id()));
    let result = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(PreviewError::Io(format!(
            "cannot write {}: {e}",
            path.display()
        )));
    }
    Ok(())
}
