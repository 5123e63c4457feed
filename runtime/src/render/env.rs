//! Environments for reflections and ambient light: a procedural sky over a
//! ground plane (the default), or an equirectangular image.
//!
//! Radiance is linear RGB. Equirectangular images are read as sRGB; their
//! middle column faces −z (where the default camera looks), the left and
//! right edges +z (behind it), +x is three quarters across; row 0 is
//! straight up.

use std::f32::consts::{PI, TAU};
use std::fmt;
use std::path::Path;

use glam::Vec3;

use super::shade::srgb_to_linear;

/// Why an environment image could not be used.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EnvError(pub String);

impl fmt::Display for EnvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for EnvError {}

/// The largest side accepted for an environment image.
pub const MAX_ENV_SIDE: u32 = 16384;

/// An equirectangular image in linear RGB.
#[derive(Clone, Debug, PartialEq)]
pub struct EquirectImage {
    pub width: u32,
    pub height: u32,
    /// Row-major, row 0 at the zenith.
    pub pixels: Vec<Vec3>,
}

impl EquirectImage {
    /// Wraps linear pixels; refuses mismatched or empty buffers.
    pub fn new(width: u32, height: u32, pixels: Vec<Vec3>) -> Result<Self, EnvError> {
        if width == 0 || height == 0 || pixels.len() != width as usize * height as usize {
            return Err(EnvError(format!(
                "an environment of {width}×{height} needs {} pixels, got {}",
                width as usize * height as usize,
                pixels.len()
            )));
        }
        Ok(EquirectImage {
            width,
            height,
            pixels,
        })
    }

    /// Reads an 8- or 16-bit PNG (or any format the `image` crate was built with).
    pub fn load(path: &Path) -> Result<Self, EnvError> {
        let fail = |e: &dyn fmt::Display| {
            EnvError(format!("cannot read environment {}: {e}", path.display()))
        };
        let reader = image::ImageReader::open(path)
            .map_err(|e| fail(&e))?
            .with_guessed_format()
            .map_err(|e| fail(&e))?;
        let (w, h) = reader.into_dimensions().map_err(|e| fail(&e))?;
        if w > MAX_ENV_SIDE || h > MAX_ENV_SIDE {
            return Err(EnvError(format!(
                "environment {} is {w}×{h}; the limit is {MAX_ENV_SIDE} per side",
                path.display()
            )));
        }
        let img = image::ImageReader::open(path)
            .map_err(|e| fail(&e))?
            .with_guessed_format()
            .map_err(|e| fail(&e))?
            .decode()
            .map_err(|e| fail(&e))?
            .to_rgb8();
        let pixels = img
            .pixels()
            .map(|p| {
                Vec3::new(
                    srgb_to_linear(p[0]),
                    srgb_to_linear(p[1]),
                    srgb_to_linear(p[2]),
                )
            })
            .collect();
        EquirectImage::new(img.width(), img.height(), pixels)
    }

    fn texel(&self, x: i64, y: i64) -> Vec3 {
        let w = i64::from(self.width);
        let h = i64::from(self.height);
        let x = x.rem_euclid(w);
        let y = y.clamp(0, h - 1);
        self.pixels[(y * w + x) as usize]
    }

    /// Bilinear lookup in direction `d` (unit).
    pub fn lookup(&self, d: Vec3) -> Vec3 {
        let u = 0.5 + d.x.atan2(-d.z) / TAU;
        let v = d.y.clamp(-1.0, 1.0).acos() / PI;
        let x = u * self.width as f32 - 0.5;
        let y = v * self.height as f32 - 0.5;
        let x0 = x.floor();
        let y0 = y.floor();
        let fx = x - x0;
        let fy = y - y0;
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = self.texel(x0, y0).lerp(self.texel(x0 + 1, y0), fx);
        let bottom = self.texel(x0, y0 + 1).lerp(self.texel(x0 + 1, y0 + 1), fx);
        top.lerp(bottom, fy)
    }

    /// Mean radiance of the upper and lower hemispheres (solid-angle weighted).
    fn hemisphere_means(&self) -> (Vec3, Vec3) {
        let mut sky = (Vec3::ZERO, 0.0f64);
        let mut ground = (Vec3::ZERO, 0.0f64);
        for y in 0..self.height {
            let theta = PI * (y as f32 + 0.5) / self.height as f32;
            let weight = theta.sin();
            let row = &self.pixels[(y * self.width) as usize..((y + 1) * self.width) as usize];
            let sum: Vec3 = row.iter().copied().sum::<Vec3>() * weight;
            let slot = if theta < 0.5 * PI {
                &mut sky
            } else {
                &mut ground
            };
            slot.0 += sum;
            slot.1 += f64::from(weight) * f64::from(self.width);
        }
        let mean = |(s, w): (Vec3, f64)| if w > 0.0 { s / w as f32 } else { Vec3::ZERO };
        let sky_mean = mean(sky);
        let ground_mean = if ground.1 > 0.0 {
            mean(ground)
        } else {
            sky_mean
        };
        (sky_mean, ground_mean)
    }
}

/// The default environment: a blue sky fading to a hazy horizon over a
/// warm grey ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sky {
    pub zenith: Vec3,
    pub horizon: Vec3,
    pub ground_horizon: Vec3,
    pub nadir: Vec3,
}

impl Default for Sky {
    fn default() -> Self {
        Sky {
            zenith: Vec3::new(0.18, 0.32, 0.70),
            horizon: Vec3::new(0.75, 0.80, 0.90),
            ground_horizon: Vec3::new(0.30, 0.27, 0.24),
            nadir: Vec3::new(0.10, 0.09, 0.08),
        }
    }
}

impl Sky {
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let y = d.y;
        if y >= 0.0 {
            // 1 − (1 − y)³: the haze hugs the horizon.
            let k = 1.0 - y;
            self.horizon.lerp(self.zenith, 1.0 - k * k * k)
        } else {
            let k = 1.0 + y;
            let ground = self.ground_horizon.lerp(self.nadir, 1.0 - k * k);
            // A thin blend band hides the step at the horizon.
            let blend = (-y * 40.0).min(1.0);
            self.horizon.lerp(ground, blend)
        }
    }
}

/// Where reflections and ambient light come from.
#[derive(Clone, Debug, PartialEq)]
pub struct Environment {
    source: EnvSource,
    /// Mean upper and lower hemisphere radiance, for ambient light.
    sky_mean: Vec3,
    ground_mean: Vec3,
}

#[derive(Clone, Debug, PartialEq)]
enum EnvSource {
    Sky(Sky),
    Image(EquirectImage),
}

impl Default for Environment {
    fn default() -> Self {
        Environment::sky(Sky::default())
    }
}

impl Environment {
    pub fn sky(sky: Sky) -> Self {
        // Numerically integrate the hemispheres once (cheap: 2×256 samples).
        let band = |lo: f32, hi: f32| {
            let steps = 256;
            let mut sum = Vec3::ZERO;
            let mut weight = 0.0;
            for i in 0..steps {
                let y = lo + (hi - lo) * (i as f32 + 0.5) / steps as f32;
                // Uniform in y is uniform in solid angle.
                sum += sky.radiance(Vec3::new((1.0 - y * y).max(0.0).sqrt(), y, 0.0));
                weight += 1.0;
            }
            sum / weight
        };
        Environment {
            source: EnvSource::Sky(sky),
            sky_mean: band(0.0, 1.0),
            ground_mean: band(-1.0, 0.0),
        }
    }

    pub fn image(image: EquirectImage) -> Self {
        let (sky_mean, ground_mean) = image.hemisphere_means();
        Environment {
            source: EnvSource::Image(image),
            sky_mean,
            ground_mean,
        }
    }

    /// Radiance arriving from direction `d` (unit).
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        match &self.source {
            EnvSource::Sky(s) => s.radiance(d),
            EnvSource::Image(img) => img.lookup(d),
        }
    }

    /// Hemispherical ambient light for unit normal `n`: a blend of the mean
    /// sky and ground radiance by how much `n` faces up.
    #[inline]
    pub fn ambient(&self, n: Vec3) -> Vec3 {
        self.ground_mean
            .lerp(self.sky_mean, (0.5 + 0.5 * n.y).clamp(0.0, 1.0))
    }
}
