//! Baking a shader into texture maps (SPEC §9): a tangent-space normal map,
//! the height field and the albedo over a W×H grid of the unit square.
//!
//! # Sampling and encoding
//! Pixel (i, j) of a W×H map (row j from the top) samples
//! `u = (i + 0.5)/W`, `v = 1 − (j + 0.5)/H`, so +v points up the image.
//! - Normal: `n = normalize(−F_u, −F_v, S)` with `S` the plane's side
//!   ([`BakeOptions::scale`]); DirectX flips green (`n.y → −n.y`); each
//!   channel is `round(clamp(0.5·n + 0.5, 0, 1) · 255)`, half away from zero.
//!   The CPU normalizes and encodes in f64 from the JIT's f32 `F_u, F_v`, so
//!   each channel is the correctly rounded value of the formula; one
//!   consequence is that the DirectX green is exactly `255 − g` of the
//!   OpenGL green `g`, except where `n.y` is zero (both are then 128, the
//!   half-way 127.5 rounding up). A flat map is (128, 128, 255). A
//!   non-finite gradient (a NaN or infinite `F_u`/`F_v`) bakes as flat.
//! - Albedo: the shader's `albedo(u, v)` values stored as they are,
//!   `round(clamp(c, 0, 1) · 255)` per channel, with no transfer function
//!   applied. The language defines albedo as sRGB-encoded (docs/language.md
//!   §10), so the map is an ordinary sRGB texture, and [`write_albedo_png`]
//!   marks it so with an `sRGB` chunk. NaN bakes as 0.
//! - Height: [`write_height_png16`] stores `F` normalised to the baked
//!   range, `round((F − min)/(max − min) · 65535)` (0 everywhere when the
//!   field is flat; non-finite values clamp to 0 or 65535), and records the
//!   range in a `Comment` text chunk; [`write_height_exr`] stores the raw `F`
//!   as a single 32-bit float `Y` channel.
//!
//! # Evaluation
//! [`bake_cpu`] evaluates `height_grad` (and `albedo`) with the JIT in
//! bands of whole rows of at least [`BAND_PIXELS`] pixels, spread over
//! rayon's threads, and encodes each band right after evaluating it while
//! it is still in cache. [`bake_gpu`] runs the WGSL back end's `bake`
//! compute kernel (and a small albedo kernel appended to the same module)
//! through wgpu; its maps agree with the CPU's within one step per channel.

use std::fmt;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use wrinkle_compiler::back::wgsl::{self, ExportNames, Target};
use wrinkle_compiler::ir::{self, ParamValues};

use super::gpu::{Bound, Gpu, GpuError, Resource};
use crate::jit::{Entry, JitError, JitShader};
use crate::output::OutputError;

/// The largest width or height a bake accepts.
pub const MAX_SIDE: u32 = 16384;
/// The largest pixel count a bake accepts (2^28: 1 GiB of heights alone).
pub const MAX_PIXELS: u64 = 1 << 28;
/// The fewest pixels one JIT batch covers (whole rows, so wide maps use one
/// row per batch).
pub const BAND_PIXELS: usize = 4096;

/// Which way green points in a normal map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Convention {
    /// +Y is +v, green up (Blender, Unity, glTF).
    #[default]
    OpenGl,
    /// Green flipped (Unreal, DirectX engines).
    DirectX,
}

impl Convention {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Convention::OpenGl => "opengl",
            Convention::DirectX => "directx",
        }
    }
}

/// What to bake.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeOptions {
    pub width: u32,
    pub height: u32,
    /// The plane's side length in the units of F (`--scale`, default 1):
    /// the normal is `normalize(−F_u, −F_v, scale)`. Finite and > 0.
    pub scale: f32,
    pub convention: Convention,
    /// Also bake the albedo (the shader must define `albedo`).
    pub albedo: bool,
}

impl BakeOptions {
    /// A `width`×`height` bake with scale 1, OpenGL convention, no albedo.
    pub fn new(width: u32, height: u32) -> BakeOptions {
        BakeOptions {
            width,
            height,
            scale: 1.0,
            convention: Convention::OpenGl,
            albedo: false,
        }
    }

    /// Checks the size (see [`check_size`]) and the scale.
    pub fn validate(&self) -> Result<(), BakeError> {
        check_size(self.width, self.height)?;
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(BakeError::Options(format!(
                "the scale must be a finite number > 0, got {}",
                self.scale
            )));
        }
        Ok(())
    }

    fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// Refuses an empty map, a side over [`MAX_SIDE`] or more than
/// [`MAX_PIXELS`] pixels, before anything is allocated.
pub fn check_size(width: u32, height: u32) -> Result<(), BakeError> {
    if width == 0 || height == 0 {
        return Err(BakeError::Size(format!(
            "{width}×{height} is empty: both sides must be at least 1"
        )));
    }
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(BakeError::Size(format!(
            "{width}×{height}: each side must be at most {MAX_SIDE}"
        )));
    }
    let pixels = u64::from(width) * u64::from(height);
    if pixels > MAX_PIXELS {
        return Err(BakeError::Size(format!(
            "{width}×{height} is {pixels} pixels, more than the limit of {MAX_PIXELS} (2^28)"
        )));
    }
    Ok(())
}

/// The baked maps, row-major from the top row (index `j * width + i`).
#[derive(Clone, Debug, PartialEq)]
pub struct BakedMaps {
    pub width: u32,
    pub height: u32,
    /// The raw `F` at each pixel.
    pub heights: Vec<f32>,
    /// The encoded tangent-space normal (R, G, B).
    pub normals: Vec<[u8; 3]>,
    /// The encoded albedo, when [`BakeOptions::albedo`] was set.
    pub albedo: Option<Vec<[u8; 3]>>,
}

impl BakedMaps {
    /// The smallest and largest finite height (`None` if there is none).
    pub fn height_range(&self) -> Option<(f32, f32)> {
        height_range(&self.heights)
    }
}

/// Everything that can go wrong baking or writing maps.
#[derive(Debug)]
pub enum BakeError {
    /// An empty or over-large map.
    Size(String),
    /// Another option out of range.
    Options(String),
    /// An albedo map was asked of a shader without `albedo`.
    MissingAlbedo,
    /// The JIT failed (params that do not fit the shader, …).
    Jit(JitError),
    /// The WGSL back end failed to build the kernel.
    Wgsl(String),
    /// The GPU path failed (no adapter, limits, driver).
    Gpu(GpuError),
    /// Encoding an image failed.
    Encode(String),
    /// A file could not be written.
    Io { path: PathBuf, message: String },
}

impl fmt::Display for BakeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BakeError::Size(m) => write!(f, "bad map size: {m}"),
            BakeError::Options(m) => f.write_str(m),
            BakeError::MissingAlbedo => f.write_str(
                "the shader has no `fn albedo(u: float, v: float) -> vec3`, so there is no albedo map to bake",
            ),
            BakeError::Jit(e) => write!(f, "{e}"),
            BakeError::Wgsl(m) => write!(f, "building the GPU bake kernel failed: {m}"),
            BakeError::Gpu(e) => write!(f, "{e}"),
            BakeError::Encode(m) => write!(f, "encoding failed: {m}"),
            BakeError::Io { path, message } => {
                write!(f, "cannot write {}: {message}", path.display())
            }
        }
    }
}

impl std::error::Error for BakeError {}

impl From<JitError> for BakeError {
    fn from(e: JitError) -> Self {
        BakeError::Jit(e)
    }
}

impl From<GpuError> for BakeError {
    fn from(e: GpuError) -> Self {
        BakeError::Gpu(e)
    }
}

pub use crate::jit::{pixel_u, pixel_v};

/// `round(clamp(c, 0, 1) · 255)`, half away from zero (NaN → 0). Computed in
/// f64, where `c · 255` is exact for every f32 `c`.
pub fn encode_unit(c: f64) -> u8 {
    // f64::clamp keeps NaN, and `NaN as u8` is 0. Rounded by hand: `round`
    // is a libm call, 2% of a 4096² bake; `y - trunc(y)` is exact.
    let y = c.clamp(0.0, 1.0) * 255.0;
    let whole = y as u8;
    whole + u8::from(y - f64::from(whole) >= 0.5)
}

/// The encoded tangent-space normal for the gradient `(f_u, f_v)` (see the
/// module docs).
pub fn encode_normal(f_u: f32, f_v: f32, scale: f32, convention: Convention) -> [u8; 3] {
    let x = -f64::from(f_u);
    let y = -f64::from(f_v);
    let z = f64::from(scale);
    if !(x.is_finite() && y.is_finite()) {
        return [128, 128, 255];
    }
    let length = ((x * x + y * y) + z * z).sqrt();
    // SPEC: normalize(0) = 0 (only reachable with a zero scale).
    let (x, y, z) = if length > 0.0 {
        (x / length, y / length, z / length)
    } else {
        (0.0, 0.0, 0.0)
    };
    let y = match convention {
        Convention::OpenGl => y,
        Convention::DirectX => -y,
    };
    [
        encode_unit(0.5 * x + 0.5),
        encode_unit(0.5 * y + 0.5),
        encode_unit(0.5 * z + 0.5),
    ]
}

/// The smallest and largest finite value (`None` when there is none).
pub fn height_range(heights: &[f32]) -> Option<(f32, f32)> {
    let (min, max) = heights
        .par_iter()
        .copied()
        .filter(|h| h.is_finite())
        .fold(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |(lo, hi), h| (lo.min(h), hi.max(h)),
        )
        .reduce(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |(a, b), (c, d)| (a.min(c), b.max(d)),
        );
    (min <= max).then_some((min, max))
}

/// Per-thread buffers for one band.
struct Scratch {
    u: Vec<f32>,
    v: Vec<f32>,
    du: Vec<f32>,
    dv: Vec<f32>,
    rgb: [Vec<f32>; 3],
}

/// One band of rows: its first row and its slices of the outputs.
struct Band<'a> {
    first_row: u32,
    heights: &'a mut [f32],
    normals: &'a mut [[u8; 3]],
    albedo: Option<&'a mut [[u8; 3]]>,
}

/// [`bake_cpu_with_progress`] without progress reports.
pub fn bake_cpu(
    shader: &JitShader,
    params: &ParamValues,
    opts: &BakeOptions,
) -> Result<BakedMaps, BakeError> {
    bake_cpu_with_progress(shader, params, opts, &|_| {})
}

/// Bakes on the CPU with the JIT. `progress(rows)` is called from the worker
/// threads each time `rows` more rows are done.
pub fn bake_cpu_with_progress(
    shader: &JitShader,
    params: &ParamValues,
    opts: &BakeOptions,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<BakedMaps, BakeError> {
    opts.validate()?;
    if opts.albedo && !shader.has_entry(Entry::Albedo) {
        return Err(BakeError::MissingAlbedo);
    }
    // Params are checked once here rather than failing in every band.
    shader.param_words(params)?;
    let width = opts.width as usize;
    let pixels = opts.pixels();
    let rows_per_band = BAND_PIXELS.div_ceil(width).max(1);
    let band_pixels = rows_per_band * width;
    let mut heights = vec![0.0f32; pixels];
    let mut normals = vec![[0u8; 3]; pixels];
    let mut albedo = opts.albedo.then(|| vec![[0u8; 3]; pixels]);
    let u_row: Vec<f32> = (0..opts.width).map(|i| pixel_u(i, opts.width)).collect();

    let mut albedo_chunks = albedo
        .as_mut()
        .map(|a| a.chunks_mut(band_pixels).map(Some).collect::<Vec<_>>())
        .unwrap_or_default();
    let bands: Vec<Band<'_>> = heights
        .chunks_mut(band_pixels)
        .zip(normals.chunks_mut(band_pixels))
        .enumerate()
        .map(|(k, (heights, normals))| Band {
            first_row: (k * rows_per_band) as u32,
            heights,
            normals,
            albedo: albedo_chunks.get_mut(k).and_then(Option::take),
        })
        .collect();

    bands.into_par_iter().try_for_each_init(
        || Scratch {
            u: Vec::with_capacity(band_pixels),
            v: Vec::with_capacity(band_pixels),
            du: vec![0.0; band_pixels],
            dv: vec![0.0; band_pixels],
            rgb: [
                vec![0.0; band_pixels],
                vec![0.0; band_pixels],
                vec![0.0; band_pixels],
            ],
        },
        |scratch, band| bake_band(shader, params, opts, &u_row, scratch, band, progress),
    )?;
    Ok(BakedMaps {
        width: opts.width,
        height: opts.height,
        heights,
        normals,
        albedo,
    })
}

fn bake_band(
    shader: &JitShader,
    params: &ParamValues,
    opts: &BakeOptions,
    u_row: &[f32],
    scratch: &mut Scratch,
    band: Band<'_>,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<(), BakeError> {
    let n = band.heights.len();
    let rows = (n / u_row.len()) as u32;
    scratch.u.clear();
    scratch.v.clear();
    for j in band.first_row..band.first_row + rows {
        scratch.u.extend_from_slice(u_row);
        let v = pixel_v(j, opts.height);
        scratch.v.extend(std::iter::repeat_n(v, u_row.len()));
    }
    let (du, dv) = (&mut scratch.du[..n], &mut scratch.dv[..n]);
    shader.eval_grad(params, &scratch.u, &scratch.v, band.heights, du, dv)?;
    for ((normal, &f_u), &f_v) in band.normals.iter_mut().zip(du.iter()).zip(dv.iter()) {
        *normal = encode_normal(f_u, f_v, opts.scale, opts.convention);
    }
    if let Some(albedo) = band.albedo {
        let [r, g, b] = &mut scratch.rgb;
        let (r, g, b) = (&mut r[..n], &mut g[..n], &mut b[..n]);
        shader.eval_albedo(params, &scratch.u, &scratch.v, r, g, b)?;
        for (k, pixel) in albedo.iter_mut().enumerate() {
            *pixel = [
                encode_unit(f64::from(r[k])),
                encode_unit(f64::from(g[k])),
                encode_unit(f64::from(b[k])),
            ];
        }
    }
    progress(rows);
    Ok(())
}

/// Bakes on a GPU adapter (or lavapipe) with the WGSL `bake` kernel.
pub fn bake_gpu(
    module: &ir::Module,
    params: &ParamValues,
    opts: &BakeOptions,
) -> Result<BakedMaps, BakeError> {
    opts.validate()?;
    let gpu = Gpu::open()?;
    bake_gpu_on(&gpu, module, params, opts)
}

/// The albedo kernel appended to the generated module: the same pixel
/// centres as `bake`, `round(clamp(c, 0, 1) · 255)` per channel (half away
/// from zero, NaN → 0) packed RGBA8 with red in the low byte.
fn albedo_kernel(names: &ExportNames, group: u32, binding: u32) -> String {
    format!(
        "
@group({group}) @binding({binding}) var<storage, read_write> bake_albedo_rgba: array<u32>;

fn bake_albedo_channel(c: f32) -> u32 {{
    let unit = select(select(c, 0.0, c < 0.0), 1.0, c > 1.0);
    let x = unit * 255.0;
    let t = trunc(x);
    let r = select(t, t + 1.0, x - t >= 0.5);
    return select(u32(r), 0u, !(r >= 0.0));
}}

@compute @workgroup_size({wx}, {wy}, 1)
fn bake_albedo(@builtin(global_invocation_id) id: vec3<u32>) {{
    let width = {config}.width;
    let height = {config}.height;
    if id.x >= width || id.y >= height {{
        return;
    }}
    let u = (f32(id.x) + 0.5) / f32(width);
    let v = (f32(height - id.y) - 0.5) / f32(height);
    let c = {albedo}(vec2<f32>(u, v));
    bake_albedo_rgba[id.y * width + id.x] = bake_albedo_channel(c.x)
        | (bake_albedo_channel(c.y) << 8u)
        | (bake_albedo_channel(c.z) << 16u)
        | 0xff000000u;
}}
",
        wx = wgsl::BAKE_WORKGROUP_SIZE[0],
        wy = wgsl::BAKE_WORKGROUP_SIZE[1],
        config = names.bake_config,
        albedo = names.albedo,
    )
}

/// [`bake_gpu`] on an adapter already opened.
pub fn bake_gpu_on(
    gpu: &Gpu,
    module: &ir::Module,
    params: &ParamValues,
    opts: &BakeOptions,
) -> Result<BakedMaps, BakeError> {
    opts.validate()?;
    if opts.albedo && module.albedo.is_none() {
        return Err(BakeError::MissingAlbedo);
    }
    let wgsl_opts = wgsl::Options {
        bake_kernel: true,
        source_name: "bake".into(),
        ..wgsl::Options::default()
    };
    let wgsl_error = |e: wgsl::WgslError| BakeError::Wgsl(e.to_string());
    let bindings = wgsl::bake_bindings(&wgsl_opts).map_err(wgsl_error)?;
    let bytes = wgsl::write(module, Target::Wgsl, &wgsl_opts).map_err(wgsl_error)?;
    let mut shader = String::from_utf8(bytes)
        .map_err(|e| BakeError::Wgsl(format!("the WGSL is not UTF-8: {e}")))?;
    let names = ExportNames::new(&wgsl_opts.prefix);
    let albedo_binding = bindings.normals + 1;
    let mut entry_points = vec![names.bake.as_str()];
    if opts.albedo {
        shader.push_str(&albedo_kernel(&names, bindings.group, albedo_binding));
        entry_points.push("bake_albedo");
    }
    let params_bytes = wgsl::pack_params(&module.params, params).map_err(wgsl_error)?;
    let config = wgsl::bake_config_bytes(
        opts.width,
        opts.height,
        opts.scale,
        opts.convention == Convention::DirectX,
    );
    let map_bytes = opts.pixels() as u64 * 4;
    let group = bindings.group;
    let mut resources = Vec::new();
    if !module.params.is_empty() {
        resources.push(Bound::new(
            wgsl_opts.group,
            wgsl_opts.binding,
            Resource::Uniform(&params_bytes),
        ));
    }
    resources.push(Bound::new(
        group,
        bindings.config,
        Resource::Uniform(&config),
    ));
    resources.push(Bound::new(
        group,
        bindings.heights,
        Resource::Output(map_bytes),
    ));
    resources.push(Bound::new(
        group,
        bindings.normals,
        Resource::Output(map_bytes),
    ));
    if opts.albedo {
        resources.push(Bound::new(
            group,
            albedo_binding,
            Resource::Output(map_bytes),
        ));
    }
    let [wx, wy, _] = wgsl::BAKE_WORKGROUP_SIZE;
    let workgroups = [opts.width.div_ceil(wx), opts.height.div_ceil(wy), 1];
    let outputs = gpu.run(&shader, &entry_points, &resources, workgroups)?;
    let words = |bytes: &[u8]| -> Vec<u32> {
        bytes
            .chunks_exact(4)
            .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
            .collect()
    };
    let rgb = |word: u32| {
        let [r, g, b, _] = word.to_le_bytes();
        [r, g, b]
    };
    let mut outputs = outputs.into_iter();
    let mut next = || {
        outputs
            .next()
            .ok_or_else(|| GpuError::Run("an output buffer is missing".into()))
    };
    let heights: Vec<f32> = words(&next()?).into_iter().map(f32::from_bits).collect();
    let normals: Vec<[u8; 3]> = words(&next()?).into_iter().map(rgb).collect();
    let albedo = if opts.albedo {
        Some(words(&next()?).into_iter().map(rgb).collect())
    } else {
        None
    };
    if heights.len() != opts.pixels() || normals.len() != opts.pixels() {
        return Err(GpuError::Run("an output buffer has the wrong size".into()).into());
    }
    Ok(BakedMaps {
        width: opts.width,
        height: opts.height,
        heights,
        normals,
        albedo,
    })
}

fn encode_error(e: impl fmt::Display) -> BakeError {
    BakeError::Encode(e.to_string())
}

/// How hard the PNG encoder works: fdeflate's fast mode with a fixed `Up`
/// filter, a good trade for smooth maps (see the bake benchmark).
fn png_encoder<W: Write>(out: W, width: u32, height: u32) -> png::Encoder<'static, W> {
    let mut encoder = png::Encoder::new(out, width, height);
    encoder.set_compression(png::Compression::Fastest);
    encoder
}

fn write_png<W: Write>(
    mut encoder: png::Encoder<'static, W>,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) -> Result<(), BakeError> {
    encoder.set_color(color);
    encoder.set_depth(depth);
    let mut writer = encoder.write_header().map_err(encode_error)?;
    writer.write_image_data(data).map_err(encode_error)?;
    writer.finish().map_err(encode_error)
}

/// Writes 8-bit RGB pixels (a normal map: plain data, no colour chunk) as a PNG.
pub fn write_rgb_png<W: Write>(
    out: W,
    width: u32,
    height: u32,
    pixels: &[[u8; 3]],
) -> Result<(), BakeError> {
    check_length(width, height, pixels.len())?;
    write_rgb8(png_encoder(out, width, height), pixels)
}

/// Writes an albedo map: 8-bit RGB marked sRGB (the language's albedo is
/// sRGB-encoded).
pub fn write_albedo_png<W: Write>(
    out: W,
    width: u32,
    height: u32,
    pixels: &[[u8; 3]],
) -> Result<(), BakeError> {
    check_length(width, height, pixels.len())?;
    let mut encoder = png_encoder(out, width, height);
    encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    write_rgb8(encoder, pixels)
}

fn write_rgb8<W: Write>(
    mut encoder: png::Encoder<'static, W>,
    pixels: &[[u8; 3]],
) -> Result<(), BakeError> {
    encoder
        .add_text_chunk("Software".into(), "wrinkle".into())
        .map_err(encode_error)?;
    write_png(
        encoder,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        pixels.as_flattened(),
    )
}

fn check_length(width: u32, height: u32, len: usize) -> Result<(), BakeError> {
    if width as usize * height as usize != len {
        return Err(BakeError::Encode(format!(
            "{len} pixels for a {width}×{height} image"
        )));
    }
    Ok(())
}

/// The 16-bit level of `h` in the range `min..max` (see the module docs).
pub fn height_level(h: f32, min: f32, max: f32) -> u16 {
    if h.is_nan() || max <= min {
        return 0;
    }
    let t = (f64::from(h) - f64::from(min)) / (f64::from(max) - f64::from(min));
    (t.clamp(0.0, 1.0) * 65535.0).round() as u16
}

/// Writes the heights as a 16-bit greyscale PNG normalised to their finite
/// range, which it returns (`None` when no height is finite) and records in
/// a `Comment` text chunk as `height range: MIN..MAX`.
pub fn write_height_png16<W: Write>(
    out: W,
    width: u32,
    height: u32,
    heights: &[f32],
) -> Result<Option<(f32, f32)>, BakeError> {
    check_length(width, height, heights.len())?;
    let range = height_range(heights);
    let (min, max) = range.unwrap_or((0.0, 0.0));
    let mut bytes = vec![0u8; heights.len() * 2];
    bytes
        .par_chunks_mut(2 * BAND_PIXELS)
        .zip(heights.par_chunks(BAND_PIXELS))
        .for_each(|(out, heights)| {
            for (pair, &h) in out.chunks_exact_mut(2).zip(heights) {
                // PNG samples are big-endian.
                pair.copy_from_slice(&height_level(h, min, max).to_be_bytes());
            }
        });
    let mut encoder = png_encoder(out, width, height);
    encoder
        .add_text_chunk("Software".into(), "wrinkle".into())
        .map_err(encode_error)?;
    if let Some((min, max)) = range {
        encoder
            .add_text_chunk("Comment".into(), format!("height range: {min}..{max}"))
            .map_err(encode_error)?;
    }
    write_png(
        encoder,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &bytes,
    )?;
    Ok(range)
}

/// Writes the raw heights as a single-channel (`Y`) 32-bit float OpenEXR
/// image, losslessly compressed.
pub fn write_height_exr<W: Write + Seek>(
    out: W,
    width: u32,
    height: u32,
    heights: &[f32],
) -> Result<(), BakeError> {
    use exr::prelude::*;
    check_length(width, height, heights.len())?;
    let channel = AnyChannel::new("Y", FlatSamples::F32(heights.to_vec()));
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![channel]));
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::named("height"),
        Encoding::FAST_LOSSLESS,
        channels,
    );
    Image::from_layer(layer)
        .write()
        .to_buffered(out)
        .map_err(encode_error)
}

/// Creates `path` atomically ([`crate::output::write_atomically`]): `write`
/// fills a temporary file in the same folder, which is renamed over `path`
/// only when everything succeeded, so a failed run never leaves a truncated
/// file (and leaves an existing file as it was). A missing folder is an
/// error naming it.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> Result<(), BakeError>,
) -> Result<(), BakeError> {
    crate::output::write_atomically(path, write).map_err(|e| match e {
        OutputError::Io(message) => BakeError::Io {
            path: path.to_path_buf(),
            message,
        },
        OutputError::Write(e) => e,
    })
}
