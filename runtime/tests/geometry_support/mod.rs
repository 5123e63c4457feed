//! Shared helpers for the geometry tests: small analytic test surfaces
//! (a UV sphere and a plane), shader compilation, and pixel-ray geometry.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};
use wrinkle_compiler::ir::{ConstValue, ParamValues};
use wrinkle_runtime::jit::JitShader;
use wrinkle_runtime::render::displace::CameraSpec;
use wrinkle_runtime::render::surface::{Mesh, Surface, SurfaceSample};

/// A sphere of radius `r` at the origin: u is longitude, v runs from the
/// south pole (v = 0) to the north pole (v = 1).
pub struct TestSphere {
    pub r: f32,
}

impl TestSphere {
    pub fn sample(&self, u: f32, v: f32) -> SurfaceSample {
        let (phi, theta) = (TAU * u, PI * (1.0 - v));
        let (sp, cp) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        let n = Vec3::new(cp * st, sp * st, ct);
        SurfaceSample {
            p: self.r * n,
            n,
            dpdu: TAU * self.r * Vec3::new(-sp * st, cp * st, 0.0),
            dpdv: -PI * self.r * Vec3::new(cp * ct, sp * ct, -st),
            uv: Vec2::new(u, v),
        }
    }
}

/// A regular grid of `nu` × `nv` quads over [0,1]², two triangles each.
pub fn grid(nu: u32, nv: u32, sample: impl Fn(f32, f32) -> SurfaceSample) -> Mesh {
    let mut vertices = Vec::new();
    for j in 0..=nv {
        for i in 0..=nu {
            vertices.push(sample(i as f32 / nu as f32, j as f32 / nv as f32));
        }
    }
    let id = |i: u32, j: u32| j * (nu + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh {
        vertices,
        triangles,
    }
}

impl Surface for TestSphere {
    fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, SurfaceSample)> {
        let a = dir.dot(dir);
        let b = origin.dot(dir);
        let c = origin.dot(origin) - self.r * self.r;
        let disc = b * b - a * c;
        if disc < 0.0 {
            return None;
        }
        let s = disc.sqrt();
        let t = [(-b - s) / a, (-b + s) / a]
            .into_iter()
            .find(|t| *t > t_min && *t < t_max)?;
        let n = (origin + t * dir).normalize();
        let u = n.y.atan2(n.x).rem_euclid(TAU) / TAU;
        let v = 1.0 - n.z.clamp(-1.0, 1.0).acos() / PI;
        Some((t, self.sample(u, v)))
    }

    fn tessellate(&self, resolution: u32) -> Mesh {
        let nu = resolution.max(3);
        grid(nu, (nu / 2).max(2), |u, v| self.sample(u, v))
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        (Vec3::splat(-self.r), Vec3::splat(self.r))
    }
}

/// The square [-s, s]² in the z = 0 plane, u along x, v along y.
pub struct TestPlane {
    pub half: f32,
}

impl TestPlane {
    pub fn sample(&self, u: f32, v: f32) -> SurfaceSample {
        let s = self.half;
        SurfaceSample {
            p: Vec3::new(s * (2.0 * u - 1.0), s * (2.0 * v - 1.0), 0.0),
            n: Vec3::Z,
            dpdu: Vec3::new(2.0 * s, 0.0, 0.0),
            dpdv: Vec3::new(0.0, 2.0 * s, 0.0),
            uv: Vec2::new(u, v),
        }
    }
}

impl Surface for TestPlane {
    fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, SurfaceSample)> {
        if dir.z == 0.0 {
            return None;
        }
        let t = -origin.z / dir.z;
        if !(t > t_min && t < t_max) {
            return None;
        }
        let p = origin + t * dir;
        let s = self.half;
        if p.x.abs() > s || p.y.abs() > s {
            return None;
        }
        Some((t, self.sample((p.x / s + 1.0) * 0.5, (p.y / s + 1.0) * 0.5)))
    }

    fn tessellate(&self, resolution: u32) -> Mesh {
        let n = resolution.max(1);
        grid(n, n, |u, v| self.sample(u, v))
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        (
            Vec3::new(-self.half, -self.half, 0.0),
            Vec3::new(self.half, self.half, 0.0),
        )
    }
}

/// Compiles `source` and returns the JIT and its default params.
pub fn shader(source: &str) -> (JitShader, ParamValues) {
    let compiled = wrinkle_compiler::compile(source, "test.bump").unwrap_or_else(|e| panic!("{e}"));
    let params = ParamValues::defaults(&compiled.module);
    (JitShader::compile(&compiled.module).unwrap(), params)
}

/// `height = h + k * sin(u * 40)` with params `h` and `k`.
pub const HEIGHT_HK: &str = "param h: float = 0.0;\nparam k: float = 0.0;\n\
    fn height(u: float, v: float) -> float { return h + k * sin(u * 40.0); }\n";

pub fn params_hk(h: f32, k: f32) -> ParamValues {
    ParamValues {
        values: vec![ConstValue::Float(vec![h]), ConstValue::Float(vec![k])],
    }
}

/// The world-space ray through the centre of pixel (x, y), matching the
/// rasteriser's projection (y down, square pixels).
pub fn pixel_ray(camera: &CameraSpec, size: (u32, u32), x: u32, y: u32) -> Vec3 {
    let forward = (camera.target - camera.eye).normalize();
    let right = forward.cross(camera.up).normalize();
    let up = right.cross(forward);
    let tan_half = (camera.fov_y_degrees.to_radians() * 0.5).tan();
    let aspect = size.0 as f32 / size.1 as f32;
    let nx = (x as f32 + 0.5) / size.0 as f32 * 2.0 - 1.0;
    let ny = 1.0 - (y as f32 + 0.5) / size.1 as f32 * 2.0;
    (forward + right * (nx * tan_half * aspect) + up * (ny * tan_half)).normalize()
}

/// The area in pixels of the disc a sphere of radius `r` at distance `d`
/// projects to, for a square image of side `side` pixels, looking at its
/// centre.
pub fn sphere_disc_area(r: f32, d: f32, fov_y_degrees: f32, side: u32) -> f64 {
    let alpha = (f64::from(r) / f64::from(d)).asin();
    let tan_half = (f64::from(fov_y_degrees).to_radians() * 0.5).tan();
    let radius = alpha.tan() / tan_half * f64::from(side) * 0.5;
    std::f64::consts::PI * radius * radius
}
