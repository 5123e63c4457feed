//! `wrinkle preview` as a library: options, compile → JIT → render, the
//! labelled compare strip, PNG encoding and atomic writes.
//!
//! The command line (and `watch`) fill a [`PreviewOptions`] and call
//! [`preview_source`] or [`preview_module`]; everything here returns typed
//! errors carrying a message, ready to print.

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use glam::{Vec2, Vec3};
use rayon::prelude::*;
use wrinkle_compiler::ir::{Module, ParamValues};
use wrinkle_compiler::params;

use super::camera::{self, Camera, ViewOptions};
use super::displace::{self, CameraSpec, DisplaceError, ShadeInput};
use super::env::Environment;
use super::mesh::{MeshError, MeshSurface};
use super::raster;
use super::raycast::{
    self, Background, DEFAULT_ALBEDO, Image, Progress, RenderError, RenderSettings, Scene,
    ShadeMode, ShaderRef,
};
use super::shade::{
    Lighting, Material, ShadeContext, linear_to_srgb8, shade, srgb_unit_to_linear, unit_to_u8,
};
use super::shapes::{Shape, ShapeKind};
use super::surface::Surface;
use super::text::Canvas;
use crate::jit::{Entry, JitError, JitOptions, JitShader};

/// What `--mode` shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PreviewMode {
    Bump,
    Flat,
    Normals,
    Height,
    /// True displacement: tessellated, displaced, z-buffered (`displace.rs`).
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
    /// A UV-mapped OBJ mesh to render instead of `shape` (its own UVs;
    /// `tiling` does not apply).
    pub mesh: Option<PathBuf>,
    /// Displacement tessellation: vertices along each parameter direction
    /// (None: from the image size, see [`displace::tessellation_resolution`]).
    pub tess: Option<u32>,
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
            mesh: None,
            tess: None,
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
    /// The OBJ mesh could not be loaded.
    Mesh(MeshError),
    /// The displacement renderer refused the scene.
    Displace(DisplaceError),
    /// Reading an input or writing an output.
    Io(String),
}

impl fmt::Display for PreviewError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PreviewError::Compile(m) => f.write_str(m),
            PreviewError::Param(m) | PreviewError::Options(m) | PreviewError::Io(m) => {
                write!(f, "error: {m}")
            }
            PreviewError::Jit(e) => write!(f, "error: {e}"),
            PreviewError::Render(e) => write!(f, "error: {e}"),
            PreviewError::Mesh(e) => write!(f, "error: {e}"),
            PreviewError::Displace(e) => write!(f, "error: {e}"),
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

impl From<DisplaceError> for PreviewError {
    fn from(e: DisplaceError) -> Self {
        match e {
            DisplaceError::Jit(e) => PreviewError::Jit(e),
            e => PreviewError::Displace(e),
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
    if opts.mode == PreviewMode::Displace || opts.compare {
        // The rasteriser's limit is lower than the ray caster's.
        raster::check_size((opts.width, opts.height))
            .map_err(|e| PreviewError::Options(format!("--mode displace: {e}")))?;
    }
    if let Some(n) = opts.tess {
        displace::tessellation_resolution((opts.width, opts.height), Some(n))
            .map_err(|e| PreviewError::Options(e.to_string()))?;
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

/// What a preview shows: one of the analytic shapes, or an OBJ mesh.
#[derive(Clone, Debug)]
pub enum Subject {
    Shape(Shape),
    Mesh(Box<MeshSurface>),
}

impl Subject {
    /// The mesh `opts.mesh` names (loaded now), else `opts.shape`.
    pub fn from_options(opts: &PreviewOptions) -> Result<Subject, PreviewError> {
        match &opts.mesh {
            Some(path) => MeshSurface::from_obj_path(path)
                .map(|m| Subject::Mesh(Box::new(m)))
                .map_err(PreviewError::Mesh),
            None => Ok(Subject::Shape(opts.shape.build(opts.tiling))),
        }
    }

    pub fn surface(&self) -> &dyn Surface {
        match self {
            Subject::Shape(s) => s,
            Subject::Mesh(m) => m.as_ref(),
        }
    }

    /// The camera `opts` asks for, framing the subject (a mesh by its
    /// bounding box, with the generic default elevation).
    pub fn camera(&self, opts: &PreviewOptions) -> Camera {
        match self {
            Subject::Shape(s) => camera_for(s, opts),
            Subject::Mesh(m) => camera::frame(
                m.bounds(),
                None,
                &opts.view,
                opts.width as f32 / opts.height as f32,
            ),
        }
    }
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
    // Before compiling: a bad mesh path is reported at once.
    let subject = Subject::from_options(opts)?;
    let t0 = Instant::now();
    // Every mode shades from height_grad (displacement included) and albedo.
    let jit = JitShader::compile_entries(
        module,
        JitOptions::FAST,
        &[Entry::HeightGrad, Entry::Albedo],
    )?;
    let jit_time = t0.elapsed();
    let t1 = Instant::now();
    let shader = ShaderRef {
        jit: &jit,
        params: &values,
    };
    let image = render_subject(&shader, &subject, opts, env, progress, stop)?;
    Ok(Preview {
        image,
        timings: Timings {
            front_end: Duration::ZERO,
            jit: jit_time,
            render: t1.elapsed(),
        },
    })
}

/// Renders with an already compiled shader (one image, or the strip),
/// loading the subject (shape or mesh) `opts` names.
pub fn render_preview(
    shader: &ShaderRef<'_>,
    opts: &PreviewOptions,
    env: &Environment,
    progress: &dyn Progress,
    stop: Option<&AtomicBool>,
) -> Result<Image, PreviewError> {
    let subject = Subject::from_options(opts)?;
    render_subject(shader, &subject, opts, env, progress, stop)
}

/// Renders `subject` with an already compiled shader (one image, or the strip).
pub fn render_subject(
    shader: &ShaderRef<'_>,
    subject: &Subject,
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
            let mut image = render_mode(shader, subject, opts, mode, env, progress, stop)?;
            let label = mode.name();
            let scale = (opts.width.min(opts.height) / 200).clamp(1, 6);
            Canvas {
                rgb: &mut image.rgb,
                width: image.width,
                height: image.height,
            }
            .label(label, scale, 2 * scale);
            images.push(image);
        }
        Ok(side_by_side(&images))
    } else {
        render_mode(shader, subject, opts, opts.mode, env, progress, stop)
    }
}

fn render_mode(
    shader: &ShaderRef<'_>,
    subject: &Subject,
    opts: &PreviewOptions,
    mode: PreviewMode,
    env: &Environment,
    progress: &dyn Progress,
    stop: Option<&AtomicBool>,
) -> Result<Image, PreviewError> {
    let camera = subject.camera(opts);
    let lighting = Lighting::studio(&camera);
    let scene = Scene {
        surface: subject.surface(),
        camera,
        lighting: &lighting,
        material: opts.material,
        env,
        background: opts.background,
    };
    let Some(shade_mode) = mode.shade_mode() else {
        return render_displaced(shader, &scene, opts, progress, stop);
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

/// Supersampling factor per axis for the displacement renderer: about
/// √spp (it rasterises one sample per pixel centre, so `spp` becomes a k×k
/// grid of sub-pixels), reduced until the big image fits the rasteriser.
pub fn displace_supersampling(width: u32, height: u32, spp: u32) -> u32 {
    let mut k = ((spp.max(1) as f32).sqrt().round() as u32).max(1);
    while k > 1
        && (u64::from(width) * u64::from(k) > u64::from(raster::MAX_SIDE)
            || u64::from(height) * u64::from(k) > u64::from(raster::MAX_SIDE)
            || u64::from(width) * u64::from(height) * u64::from(k * k) > raster::MAX_PIXELS)
    {
        k -= 1;
    }
    k
}

/// True displacement with the preview's camera, lights and environment:
/// the steps of [`displace::render_displaced`] at k× the size (see
/// [`displace_supersampling`]), each visible sub-pixel shaded with the
/// displaced surface's own normal, misses showing the background, then a
/// k×k box filter in linear light.
fn render_displaced(
    shader: &ShaderRef<'_>,
    scene: &Scene<'_>,
    opts: &PreviewOptions,
    progress: &dyn Progress,
    stop: Option<&AtomicBool>,
) -> Result<Image, PreviewError> {
    if stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed)) {
        return Err(PreviewError::Render(RenderError::Cancelled));
    }
    let (width, height) = (opts.width, opts.height);
    let k = displace_supersampling(width, height, opts.spp);
    let (big_w, big_h) = (width * k, height * k);
    let resolution = displace::tessellation_resolution((width, height), opts.tess)?;
    let cam = scene.camera;
    let spec = CameraSpec {
        eye: cam.eye,
        target: cam.eye + cam.forward,
        up: cam.up,
        fov_y_degrees: 2.0 * cam.tan_half_fov.atan().to_degrees(),
    };
    let ctx = ShadeContext {
        lighting: scene.lighting,
        material: scene.material,
        env: scene.env,
    };
    let shade_pixel = |input: &ShadeInput| -> [f32; 3] {
        let dir = -input.view_dir;
        // The displaced normal is both the shading and the geometric normal;
        // seen from behind, shade the other side (as the ray caster does).
        let n = if input.n.dot(dir) > 0.0 {
            -input.n
        } else {
            input.n
        };
        let albedo = input.albedo.map_or(DEFAULT_ALBEDO, |c| {
            Vec3::new(
                srgb_unit_to_linear(c[0]),
                srgb_unit_to_linear(c[1]),
                srgb_unit_to_linear(c[2]),
            )
        });
        shade(&ctx, n, n, dir, albedo).to_array()
    };
    // Three steps (displace, rasterise and shade, filter), so the progress
    // bar can show during long ones and a stop request is seen between them.
    let cancelled = || stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed));
    progress.begin("displacing", 3);
    raster::check_size((big_w, big_h)).map_err(DisplaceError::from)?;
    let mesh = scene.surface.tessellate(resolution);
    let displaced = displace::displace_mesh(
        &mesh,
        shader.jit,
        shader.params,
        displace::NormalMethod::Analytic,
    )?;
    drop(mesh);
    progress.advance(1);
    if cancelled() {
        progress.end();
        return Err(PreviewError::Render(RenderError::Cancelled));
    }
    let frame = displace::render_mesh(
        &displaced,
        Some((shader.jit, shader.params)),
        &spec,
        (big_w, big_h),
        &shade_pixel,
    )?;
    progress.advance(1);
    let n_pixels = width as usize * height as usize;
    let mut rgb = vec![0u8; 3 * n_pixels];
    let mut coverage = vec![0u8; n_pixels];
    let inv = 1.0 / (k * k) as f32;
    let (inv_w, inv_h) = (1.0 / big_w as f32, 1.0 / big_h as f32);
    // Rows in parallel: misses evaluate the environment per sub-pixel.
    rgb.par_chunks_mut(3 * width as usize)
        .zip(coverage.par_chunks_mut(width as usize))
        .enumerate()
        .for_each(|(y, (row_rgb, row_cov))| {
            let y = y as u32;
            for x in 0..width {
                let mut sum = Vec3::ZERO;
                let mut hits = 0u32;
                for sy in 0..k {
                    for sx in 0..k {
                        let (bx, by) = (x * k + sx, y * k + sy);
                        if frame.is_covered(bx, by) {
                            sum += Vec3::from_array(frame.pixel(bx, by));
                            hits += 1;
                        } else {
                            let dir =
                                cam.ray_dir((bx as f32 + 0.5) * inv_w, (by as f32 + 0.5) * inv_h);
                            sum += raycast::background_color(scene, dir, true);
                        }
                    }
                }
                let c = sum * inv;
                let i = x as usize;
                row_rgb[3 * i..3 * i + 3].copy_from_slice(&[
                    linear_to_srgb8(c.x),
                    linear_to_srgb8(c.y),
                    linear_to_srgb8(c.z),
                ]);
                row_cov[i] = unit_to_u8(hits as f32 * inv);
            }
        });
    progress.advance(1);
    progress.end();
    Ok(Image {
        width,
        height,
        rgb,
        coverage,
    })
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
/// a rename, so readers never see a partial file
/// ([`crate::output::write_atomically`]).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), PreviewError> {
    crate::output::write_atomically(path, |out| out.write_all(bytes))
        .map_err(|e| PreviewError::Io(format!("cannot write {}: {e}", path.display())))
}
