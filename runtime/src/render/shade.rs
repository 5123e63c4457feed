//! Shading: Blinn's bumped normal, Blinn-Phong lights, hemispherical
//! ambient and Fresnel-weighted environment reflections; sRGB conversions.
//!
//! All shading is in linear RGB; only the final pixel is encoded to sRGB.
//! The shader's `albedo` is taken as an sRGB colour (what an artist picks)
//! and decoded before lighting.

use std::sync::LazyLock;

use glam::Vec3;

use super::camera::Camera;
use super::env::Environment;

/// At most this many lights shade a preview.
pub const MAX_LIGHTS: usize = 3;

/// A directional light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Unit vector pointing towards the light.
    pub direction: Vec3,
    /// Linear RGB intensity.
    pub color: Vec3,
}

/// Lights plus an ambient term (a multiplier on the environment's
/// hemispherical light).
#[derive(Clone, Debug, PartialEq)]
pub struct Lighting {
    pub lights: Vec<Light>,
    pub ambient: f32,
}

impl Lighting {
    /// The default three-light rig, placed relative to the camera so every
    /// view is lit: a warm key from the upper left, a cool fill from the
    /// right and a rim light from behind.
    pub fn studio(camera: &Camera) -> Lighting {
        let back = -camera.forward;
        let dir =
            |r: f32, u: f32, b: f32| (r * camera.right + u * camera.up + b * back).normalize();
        Lighting {
            lights: vec![
                Light {
                    direction: dir(-0.75, 0.65, 0.55),
                    color: Vec3::new(1.0, 0.95, 0.88) * 0.85,
                },
                Light {
                    direction: dir(0.9, 0.15, 0.6),
                    color: Vec3::new(0.75, 0.82, 1.0) * 0.25,
                },
                Light {
                    direction: dir(0.3, 0.6, -1.0),
                    color: Vec3::splat(0.3),
                },
            ],
            ambient: 0.35,
        }
    }

    /// One white light from `direction` and no ambient light.
    pub fn single(direction: Vec3) -> Lighting {
        Lighting {
            lights: vec![Light {
                direction: direction.normalize(),
                color: Vec3::ONE,
            }],
            ambient: 0.0,
        }
    }
}

/// Surface response besides the albedo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Blinn-Phong highlight strength.
    pub specular: f32,
    /// Blinn-Phong exponent (an integer keeps it a few multiplications).
    pub shininess: i32,
    /// Multiplier on the Fresnel (Schlick, F0 = 0.04) environment reflection.
    pub reflectivity: f32,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            specular: 0.2,
            shininess: 40,
            reflectivity: 0.6,
        }
    }
}

impl Material {
    /// Lambert only: no highlight, no reflection (for measurements).
    pub fn matte() -> Material {
        Material {
            specular: 0.0,
            shininess: 1,
            reflectivity: 0.0,
        }
    }
}

/// Blinn's normal for height gradient (F_u, F_v) on a surface with unit
/// normal `n` and tangents `dpdu`, `dpdv`:
/// `N' = N − F_v (n × P_u) + F_u (n × P_v)` with `N = n·|P_u × P_v|`,
/// normalised. Degenerate results (a pole, NaN gradients) fall back to `n`.
#[inline]
pub fn blinn_normal(n: Vec3, dpdu: Vec3, dpdv: Vec3, fu: f32, fv: f32) -> Vec3 {
    let nn = n.normalize_or_zero();
    let big_n = nn * dpdu.cross(dpdv).length();
    let bumped = big_n - fv * nn.cross(dpdu) + fu * nn.cross(dpdv);
    let len2 = bumped.length_squared();
    if len2 > 0.0 && len2.is_finite() {
        bumped / len2.sqrt()
    } else {
        nn
    }
}

/// Everything constant across the hits of a render.
#[derive(Clone, Copy, Debug)]
pub struct ShadeContext<'a> {
    pub lighting: &'a Lighting,
    pub material: Material,
    pub env: &'a Environment,
}

/// Linear radiance leaving a point with shading normal `n` and geometric
/// normal `n_geo` (both facing the viewer's side), hit along `dir`.
#[inline]
pub fn shade(ctx: &ShadeContext<'_>, n: Vec3, n_geo: Vec3, dir: Vec3, albedo: Vec3) -> Vec3 {
    let view = -dir;
    let mut diffuse = ctx.env.ambient(n) * ctx.lighting.ambient;
    let mut highlight = Vec3::ZERO;
    let m = ctx.material;
    for light in ctx.lighting.lights.iter().take(MAX_LIGHTS) {
        let l = light.direction;
        let ndl = n.dot(l);
        // A light behind the geometric surface casts no light on it,
        // whatever the bumped normal says.
        if ndl <= 0.0 || n_geo.dot(l) <= 0.0 {
            continue;
        }
        diffuse += ndl * light.color;
        if m.specular > 0.0 {
            let h = (l + view).normalize_or_zero();
            let ndh = n.dot(h).max(0.0);
            highlight += m.specular * pow_int(ndh, m.shininess) * light.color;
        }
    }
    let mut color = albedo * diffuse + highlight;
    if m.reflectivity > 0.0 {
        let cos = n.dot(view).clamp(0.0, 1.0);
        let k = 1.0 - cos;
        let k2 = k * k;
        let fresnel = 0.04 + 0.96 * k2 * k2 * k;
        let mut r = dir - 2.0 * n.dot(dir) * n;
        // Bumps can tilt a reflection under the surface: mirror it back up.
        let below = r.dot(n_geo);
        if below < 0.0 {
            r -= 2.0 * below * n_geo;
        }
        color += m.reflectivity * fresnel * ctx.env.radiance(r);
    }
    color
}

/// `x^k` for k ≥ 0 by squaring (inline; `powi` is a libcall).
#[inline]
fn pow_int(x: f32, k: i32) -> f32 {
    let mut base = x;
    let mut k = k.max(0) as u32;
    let mut acc = 1.0;
    while k > 0 {
        if k & 1 == 1 {
            acc *= base;
        }
        base *= base;
        k >>= 1;
    }
    acc
}

static SRGB8_TO_LINEAR: LazyLock<[f32; 256]> = LazyLock::new(|| {
    let mut t = [0.0; 256];
    for (i, x) in t.iter_mut().enumerate() {
        *x = srgb_decode(i as f32 / 255.0);
    }
    t
});

const ENCODE_STEPS: usize = 16384;

static LINEAR_TO_SRGB8: LazyLock<Vec<u8>> = LazyLock::new(|| {
    (0..ENCODE_STEPS)
        .map(|i| unit_to_u8(srgb_encode(i as f32 / (ENCODE_STEPS - 1) as f32)))
        .collect()
});

const DECODE_STEPS: usize = 4096;

static SRGB_TO_LINEAR_F: LazyLock<Vec<f32>> = LazyLock::new(|| {
    (0..=DECODE_STEPS)
        .map(|i| srgb_decode(i as f32 / DECODE_STEPS as f32))
        .collect()
});

/// The exact sRGB transfer function, display value → linear.
pub fn srgb_decode(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The exact sRGB transfer function, linear → display value.
pub fn srgb_encode(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// An 8-bit sRGB channel as linear.
#[inline]
pub fn srgb_to_linear(c: u8) -> f32 {
    SRGB8_TO_LINEAR[c as usize]
}

/// A display value in [0, 1] (clamped, NaN → 0) as linear, by table.
#[inline]
pub fn srgb_unit_to_linear(c: f32) -> f32 {
    let x = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) } * DECODE_STEPS as f32;
    let i = (x as usize).min(DECODE_STEPS - 1);
    let f = x - i as f32;
    let t = &*SRGB_TO_LINEAR_F;
    t[i] + (t[i + 1] - t[i]) * f
}

/// A linear value as an 8-bit sRGB channel (clamped, NaN → 0), by table.
#[inline]
pub fn linear_to_srgb8(x: f32) -> u8 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    LINEAR_TO_SRGB8[(x * (ENCODE_STEPS - 1) as f32 + 0.5) as usize]
}

/// A value in [0, 1] (clamped, NaN → 0) as an 8-bit channel: `round(c·255)`.
#[inline]
pub fn unit_to_u8(c: f32) -> u8 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    (c * 255.0 + 0.5) as u8
}
