//! The ray caster behind `wrinkle preview`: primary rays against a
//! [`Surface`], the shader evaluated by the JIT in batches, Blinn bump
//! shading, supersampled.
//!
//! The image is cut into bands of [`BAND_ROWS`] rows that run in parallel
//! (rayon); each band is cut into blocks of about [`BATCH_SAMPLES`] samples.
//! A block traces all its rays first, gathers the hit (u, v)s, makes one
//! `eval_grad` (and one `eval_albedo`) call for the whole block, then shades
//! the hits: the JIT's SIMD kernels always see long batches, never single
//! pixels. Sample positions are stratified and jittered by a hash of the
//! pixel, so renders are deterministic.

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};

use glam::Vec3;
use rayon::prelude::*;
use wrinkle_compiler::ir::ParamValues;

use super::camera::Camera;
use super::env::Environment;
use super::shade::{
    Lighting, Material, ShadeContext, blinn_normal, linear_to_srgb8, shade, srgb_encode,
    srgb_unit_to_linear, unit_to_u8,
};
use super::surface::Surface;
use crate::jit::{Entry, JitError, JitShader};

/// Rows per parallel work item.
pub const BAND_ROWS: u32 = 8;
/// Target number of samples per JIT batch.
pub const BATCH_SAMPLES: u32 = 4096;
/// The largest side of an image, and the most pixels in one.
pub const MAX_SIDE: u32 = 16384;
pub const MAX_PIXELS: u64 = 1 << 28;
/// The most samples per pixel.
pub const MAX_SPP: u32 = 1024;

/// Linear albedo where the shader has no `albedo` function.
pub const DEFAULT_ALBEDO: Vec3 = Vec3::splat(0.5);

/// What the ray caster shows at each hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShadeMode {
    /// Lit with the geometric normal: the shape without bumps.
    Flat,
    /// Lit with Blinn's bumped normal.
    Bump,
    /// The bumped world-space normal as `0.5·n + 0.5` (no lighting).
    Normals,
    /// F as grey, normalised over the range visible in the image.
    Height,
}

impl ShadeMode {
    fn needs_grad(self) -> bool {
        !matches!(self, ShadeMode::Flat)
    }

    fn needs_albedo(self) -> bool {
        matches!(self, ShadeMode::Flat | ShadeMode::Bump)
    }

    /// Lit modes accumulate linear light and encode to sRGB; the others
    /// are data shown as is.
    fn is_lit(self) -> bool {
        matches!(self, ShadeMode::Flat | ShadeMode::Bump)
    }
}

/// What rays that miss the surface see.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Background {
    /// The environment itself.
    Environment,
    /// A solid colour, given as display (sRGB) values in [0, 1].
    Solid(Vec3),
}

/// An 8-bit sRGB image with coverage.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// Row-major RGB, 3 bytes a pixel.
    pub rgb: Vec<u8>,
    /// Fraction of each pixel's samples that hit the surface, ×255.
    pub coverage: Vec<u8>,
}

impl Image {
    /// A `width`×`height` image of one colour and no coverage.
    pub fn filled(width: u32, height: u32, color: [u8; 3]) -> Image {
        let n = width as usize * height as usize;
        Image {
            width,
            height,
            rgb: color.iter().copied().cycle().take(3 * n).collect(),
            coverage: vec![0; n],
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// Everything the ray caster looks at.
#[derive(Clone, Copy)]
pub struct Scene<'a> {
    pub surface: &'a dyn Surface,
    pub camera: Camera,
    pub lighting: &'a Lighting,
    pub material: Material,
    pub env: &'a Environment,
    pub background: Background,
}

/// The shader and its param values.
#[derive(Clone, Copy, Debug)]
pub struct ShaderRef<'a> {
    pub jit: &'a JitShader,
    pub params: &'a ParamValues,
}

/// Image size, samples per pixel, shader evaluations per pixel and mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    /// Rays per pixel: coverage and geometry are always this exact.
    pub spp: u32,
    /// Shader evaluations per pixel, 1..=spp (larger values mean spp). The
    /// samples of a pixel are split into this many groups in order; each
    /// group's first hit is evaluated and its (F, F_u, F_v, albedo) shades
    /// the whole group with each sample's own geometry (as MSAA does).
    pub shading_rate: u32,
    pub mode: ShadeMode,
}

impl RenderSettings {
    /// Every sample evaluated (the exact, slowest setting).
    pub fn new(width: u32, height: u32, spp: u32, mode: ShadeMode) -> Self {
        RenderSettings {
            width,
            height,
            spp,
            shading_rate: spp,
            mode,
        }
    }
}

/// Why a render failed.
#[derive(Clone, Debug, PartialEq)]
pub enum RenderError {
    /// The size or sample count is out of range (checked before allocating).
    Size(String),
    /// The JIT refused a call.
    Jit(JitError),
    /// The caller's stop flag was raised.
    Cancelled,
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RenderError::Size(m) => f.write_str(m),
            RenderError::Jit(e) => write!(f, "{e}"),
            RenderError::Cancelled => f.write_str("the render was cancelled"),
        }
    }
}

impl std::error::Error for RenderError {}

impl From<JitError> for RenderError {
    fn from(e: JitError) -> Self {
        RenderError::Jit(e)
    }
}

/// Refuses sizes that are empty or absurd, before anything is allocated.
pub fn check_size(width: u32, height: u32) -> Result<(), RenderError> {
    if width == 0 || height == 0 {
        return Err(RenderError::Size(format!(
            "image size {width}×{height}: both sides must be at least 1"
        )));
    }
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(RenderError::Size(format!(
            "image size {width}×{height} is too large: at most {MAX_SIDE} pixels per side"
        )));
    }
    let pixels = u64::from(width) * u64::from(height);
    if pixels > MAX_PIXELS {
        return Err(RenderError::Size(format!(
            "image size {width}×{height} is too large: {pixels} pixels, at most {MAX_PIXELS} (2^28)"
        )));
    }
    Ok(())
}

/// Refuses a sample count outside 1..=[`MAX_SPP`].
pub fn check_spp(spp: u32) -> Result<(), RenderError> {
    if spp == 0 || spp > MAX_SPP {
        return Err(RenderError::Size(format!(
            "{spp} samples per pixel: use 1 to {MAX_SPP}"
        )));
    }
    Ok(())
}

/// Receives progress: `begin` once with the number of steps, `advance` as
/// steps finish (from any thread), `end` when done.
pub trait Progress: Sync {
    fn begin(&self, _what: &str, _total: u64) {}
    fn advance(&self, _steps: u64) {}
    fn end(&self) {}
}

/// Progress that goes nowhere.
pub struct NoProgress;

impl Progress for NoProgress {}

/// A 32-bit mix of the pixel and sample index (for jitter).
#[inline]
fn hash3(x: u32, y: u32, s: u32) -> u32 {
    let mut h =
        x.wrapping_mul(0x8da6_b343) ^ y.wrapping_mul(0xd816_3841) ^ s.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^ (h >> 16)
}

#[inline]
fn unit(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Sample `s` of `spp` inside pixel (x, y), as an offset in [0,1)².
/// One sample is the pixel centre; a square count is a jittered grid;
/// other counts are jittered Latin-hypercube strata.
#[inline]
fn sample_offset(x: u32, y: u32, s: u32, spp: u32, grid: u32) -> (f32, f32) {
    if spp == 1 {
        return (0.5, 0.5);
    }
    let h = hash3(x, y, s);
    let jx = unit(h);
    let jy = unit(h.wrapping_mul(0x9e37_79b9) ^ 0x5bd1_e995);
    if grid * grid == spp {
        let inv = 1.0 / grid as f32;
        (
            ((s % grid) as f32 + jx) * inv,
            ((s / grid) as f32 + jy) * inv,
        )
    } else {
        // Rows are a fixed permutation of the columns (a stride coprime
        // with spp), so both axes are stratified.
        let stride = coprime_stride(spp);
        let n = spp as f32;
        let row = (s as u64 * stride as u64 % spp as u64) as f32;
        ((s as f32 + jx) / n, (row + jy) / n)
    }
}

/// A stride near spp·0.618 that is coprime with spp.
fn coprime_stride(spp: u32) -> u32 {
    fn gcd(a: u32, b: u32) -> u32 {
        if b == 0 { a } else { gcd(b, a % b) }
    }
    let mut k = ((spp as f32 * 0.618) as u32).max(1);
    while gcd(k, spp) != 1 {
        k += 1;
    }
    k
}

/// One ray that hit, waiting for the shader's values.
#[derive(Clone, Copy)]
struct Hit {
    /// Pixel index within the block.
    pixel: u32,
    /// Which shader evaluation of the block shades it.
    eval: u32,
    n: Vec3,
    dpdu: Vec3,
    dpdv: Vec3,
    dir: Vec3,
}

/// Per-worker buffers, reused across blocks.
#[derive(Default)]
struct Scratch {
    hits: Vec<Hit>,
    /// The evaluation index of each shading group of the current pixel.
    group_eval: Vec<u32>,
    u: Vec<f32>,
    v: Vec<f32>,
    f: Vec<f32>,
    du: Vec<f32>,
    dv: Vec<f32>,
    r: Vec<f32>,
    g: Vec<f32>,
    b: Vec<f32>,
    /// Per pixel of the block: summed colour (linear or display), summed F,
    /// and hits.
    sum: Vec<Vec3>,
    f_sum: Vec<f32>,
    count: Vec<u32>,
}

/// What a band hands back besides its pixels: the height range it saw and,
/// in height mode, each pixel's mean F (NaN where nothing was hit).
struct BandResult {
    f_min: f32,
    f_max: f32,
    f_mean: Vec<f32>,
}

/// What a ray along `dir` that misses the surface sees: linear radiance
/// when `lit` (lit modes average in linear light), display values otherwise.
pub fn background_color(scene: &Scene<'_>, dir: Vec3, lit: bool) -> Vec3 {
    match scene.background {
        Background::Solid(c) => {
            if lit {
                Vec3::new(
                    srgb_unit_to_linear(c.x),
                    srgb_unit_to_linear(c.y),
                    srgb_unit_to_linear(c.z),
                )
            } else {
                c
            }
        }
        Background::Environment => {
            let r = scene.env.radiance(dir);
            if lit {
                r
            } else {
                Vec3::new(srgb_encode(r.x), srgb_encode(r.y), srgb_encode(r.z))
            }
        }
    }
}

/// Renders `scene` with `shader`. `stop` is polled between blocks.
pub fn render(
    shader: &ShaderRef<'_>,
    scene: &Scene<'_>,
    settings: &RenderSettings,
    progress: &dyn Progress,
    stop: Option<&AtomicBool>,
) -> Result<Image, RenderError> {
    let RenderSettings {
        width,
        height,
        spp,
        shading_rate,
        mode,
    } = *settings;
    let groups = shading_rate.clamp(1, spp.max(1));
    check_size(width, height)?;
    check_spp(spp)?;
    // Fail fast on bad params rather than once per block.
    shader.jit.param_words(shader.params)?;
    let has_albedo = shader.jit.has_entry(Entry::Albedo);
    let grid = (spp as f32).sqrt().round() as u32;
    let block_w = (BATCH_SAMPLES / (BAND_ROWS * spp)).clamp(8, width.max(8));
    let blocks_per_band = width.div_ceil(block_w);
    let bands = height.div_ceil(BAND_ROWS);
    progress.begin("rendering", u64::from(bands) * u64::from(blocks_per_band));

    let ctx = ShadeContext {
        lighting: scene.lighting,
        material: scene.material,
        env: scene.env,
    };
    let lit = mode.is_lit();
    let background = |dir: Vec3| background_color(scene, dir, lit);

    let n_pixels = width as usize * height as usize;
    let mut rgb = vec![0u8; 3 * n_pixels];
    let mut coverage = vec![0u8; n_pixels];
    let band_px = (width * BAND_ROWS) as usize;
    let inv_spp = 1.0 / spp as f32;
    let camera = &scene.camera;
    let (inv_width, inv_height) = (1.0 / width as f32, 1.0 / height as f32);

    let results: Vec<BandResult> = rgb
        .par_chunks_mut(3 * band_px)
        .zip(coverage.par_chunks_mut(band_px))
        .enumerate()
        .map_init(Scratch::default, |scratch, (band, (band_rgb, band_cov))| {
            let y0 = band as u32 * BAND_ROWS;
            let rows = (band_cov.len() / width as usize) as u32;
            let mut result = BandResult {
                f_min: f32::INFINITY,
                f_max: f32::NEG_INFINITY,
                f_mean: if mode == ShadeMode::Height {
                    vec![f32::NAN; band_cov.len()]
                } else {
                    Vec::new()
                },
            };
            for block in 0..blocks_per_band {
                if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                    return Err(RenderError::Cancelled);
                }
                let x0 = block * block_w;
                let bw = block_w.min(width - x0);
                let block_px = (bw * rows) as usize;
                let s = &mut *scratch;
                s.hits.clear();
                s.u.clear();
                s.v.clear();
                s.sum.clear();
                s.sum.resize(block_px, Vec3::ZERO);
                s.f_sum.clear();
                s.f_sum.resize(block_px, 0.0);
                s.count.clear();
                s.count.resize(block_px, 0);

                // 1. Trace every sample of the block.
                for ly in 0..rows {
                    let y = y0 + ly;
                    for lx in 0..bw {
                        let x = x0 + lx;
                        let pixel = ly * bw + lx;
                        s.group_eval.clear();
                        s.group_eval.resize(groups as usize, u32::MAX);
                        for k in 0..spp {
                            let (ox, oy) = sample_offset(x, y, k, spp, grid);
                            let dir = camera
                                .ray_dir((x as f32 + ox) * inv_width, (y as f32 + oy) * inv_height);
                            match scene
                                .surface
                                .intersect(camera.eye, dir, 1e-5, f32::INFINITY)
                            {
                                Some((_, hit)) => {
                                    let group = (k * groups / spp) as usize;
                                    if s.group_eval[group] == u32::MAX {
                                        s.group_eval[group] = s.u.len() as u32;
                                        s.u.push(hit.uv.x);
                                        s.v.push(hit.uv.y);
                                    }
                                    s.hits.push(Hit {
                                        pixel,
                                        eval: s.group_eval[group],
                                        n: hit.n,
                                        dpdu: hit.dpdu,
                                        dpdv: hit.dpdv,
                                        dir,
                                    });
                                }
                                None => s.sum[pixel as usize] += background(dir),
                            }
                        }
                    }
                }

                // 2. One batch per entry point.
                let n = s.u.len();
                if n > 0 && mode.needs_grad() {
                    s.f.resize(n, 0.0);
                    s.du.resize(n, 0.0);
                    s.dv.resize(n, 0.0);
                    shader.jit.eval_grad(
                        shader.params,
                        &s.u,
                        &s.v,
                        &mut s.f[..n],
                        &mut s.du[..n],
                        &mut s.dv[..n],
                    )?;
                }
                let use_albedo = n > 0 && has_albedo && mode.needs_albedo();
                if use_albedo {
                    s.r.resize(n, 0.0);
                    s.g.resize(n, 0.0);
                    s.b.resize(n, 0.0);
                    shader.jit.eval_albedo(
                        shader.params,
                        &s.u,
                        &s.v,
                        &mut s.r[..n],
                        &mut s.g[..n],
                        &mut s.b[..n],
                    )?;
                }

                // 3. Shade.
                for hit in &s.hits {
                    let p = hit.pixel as usize;
                    let i = hit.eval as usize;
                    s.count[p] += 1;
                    match mode {
                        ShadeMode::Flat | ShadeMode::Bump => {
                            let mut n_geo = hit.n;
                            let mut n = if mode == ShadeMode::Bump {
                                blinn_normal(hit.n, hit.dpdu, hit.dpdv, s.du[i], s.dv[i])
                            } else {
                                hit.n
                            };
                            // Seen from behind (the inside of a tube, the
                            // underside of the plane): shade the other side.
                            if n_geo.dot(hit.dir) > 0.0 {
                                n_geo = -n_geo;
                                n = -n;
                            }
                            let albedo = if use_albedo {
                                Vec3::new(
                                    srgb_unit_to_linear(s.r[i]),
                                    srgb_unit_to_linear(s.g[i]),
                                    srgb_unit_to_linear(s.b[i]),
                                )
                            } else {
                                DEFAULT_ALBEDO
                            };
                            s.sum[p] += shade(&ctx, n, n_geo, hit.dir, albedo);
                        }
                        ShadeMode::Normals => {
                            let n = blinn_normal(hit.n, hit.dpdu, hit.dpdv, s.du[i], s.dv[i]);
                            s.sum[p] += 0.5 * n + Vec3::splat(0.5);
                        }
                        ShadeMode::Height => {
                            let f = s.f[i];
                            if f.is_finite() {
                                s.f_sum[p] += f;
                                result.f_min = result.f_min.min(f);
                                result.f_max = result.f_max.max(f);
                            }
                        }
                    }
                }

                // 4. Resolve the block's pixels into the band.
                for ly in 0..rows {
                    for lx in 0..bw {
                        let p = (ly * bw + lx) as usize;
                        let out = (ly * width + x0 + lx) as usize;
                        let count = s.count[p];
                        let c = s.sum[p] * inv_spp;
                        let px = if lit {
                            [
                                linear_to_srgb8(c.x),
                                linear_to_srgb8(c.y),
                                linear_to_srgb8(c.z),
                            ]
                        } else {
                            [unit_to_u8(c.x), unit_to_u8(c.y), unit_to_u8(c.z)]
                        };
                        band_rgb[3 * out..3 * out + 3].copy_from_slice(&px);
                        band_cov[out] = unit_to_u8(count as f32 * inv_spp);
                        if mode == ShadeMode::Height && count > 0 {
                            result.f_mean[out] = s.f_sum[p] / count as f32;
                        }
                    }
                }
                progress.advance(1);
            }
            Ok(result)
        })
        .collect::<Result<_, RenderError>>()?;

    if mode == ShadeMode::Height {
        // Grey by F over the visible range, over the (already weighted) background.
        let lo = results
            .iter()
            .map(|r| r.f_min)
            .fold(f32::INFINITY, f32::min);
        let hi = results
            .iter()
            .map(|r| r.f_max)
            .fold(f32::NEG_INFINITY, f32::max);
        let span = hi - lo;
        rgb.par_chunks_mut(3 * band_px)
            .zip(coverage.par_chunks(band_px))
            .zip(results.par_iter())
            .for_each(|((band_rgb, band_cov), result)| {
                for (i, &f) in result.f_mean.iter().enumerate() {
                    if f.is_nan() {
                        continue;
                    }
                    let grey = if span > 0.0 { (f - lo) / span } else { 0.5 };
                    let weight = f32::from(band_cov[i]) / 255.0;
                    let add = weight * grey * 255.0;
                    for c in &mut band_rgb[3 * i..3 * i + 3] {
                        *c = (f32::from(*c) + add).round().clamp(0.0, 255.0) as u8;
                    }
                }
            });
    }
    progress.end();
    Ok(Image {
        width,
        height,
        rgb,
        coverage,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_stratified() {
        for spp in [2u32, 3, 4, 5, 9, 16] {
            let grid = (spp as f32).sqrt().round() as u32;
            let pts: Vec<(f32, f32)> = (0..spp)
                .map(|k| sample_offset(7, 3, k, spp, grid))
                .collect();
            assert!(
                pts.iter()
                    .all(|&(x, y)| (0.0..1.0).contains(&x) && (0.0..1.0).contains(&y))
            );
            if grid * grid == spp {
                // One sample per grid cell.
                let mut cells: Vec<(u32, u32)> = pts
                    .iter()
                    .map(|&(x, y)| ((x * grid as f32) as u32, (y * grid as f32) as u32))
                    .collect();
                cells.sort_unstable();
                cells.dedup();
                assert_eq!(cells.len() as u32, spp);
            } else {
                // One sample per row and per column stratum.
                for axis in 0..2 {
                    let mut strata: Vec<u32> = pts
                        .iter()
                        .map(|&(x, y)| ((if axis == 0 { x } else { y }) * spp as f32) as u32)
                        .collect();
                    strata.sort_unstable();
                    strata.dedup();
                    assert_eq!(strata.len() as u32, spp, "spp {spp} axis {axis}");
                }
            }
        }
    }

    #[test]
    fn absurd_sizes_are_refused() {
        assert!(check_size(16384, 16384).is_ok());
        assert!(check_size(16385, 1).is_err());
        assert!(check_size(0, 10).is_err());
        assert!(check_spp(0).is_err());
        assert!(check_spp(4).is_ok());
    }
}
