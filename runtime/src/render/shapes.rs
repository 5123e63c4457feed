//! The analytic preview shapes: plane, sphere, cylinder and torus.
//!
//! Each maps its surface parameters (s, t) ∈ [0, 1]² to the shader's
//! (u, v) = (s·tile_u, t·tile_v), so a tiling factor repeats the texture
//! without changing the geometry; `dpdu`/`dpdv` are derivatives with respect
//! to the shader's (u, v). World space is y-up and every shape's (u, v) frame
//! is right-handed with the outward normal: `dpdu × dpdv` points out. On the
//! closed shapes u runs around the y axis with its seam (u = 0) at the back
//! (−z), so the default camera (on +z) looks at the middle of the texture.

use std::f32::consts::{PI, TAU};

use glam::{DVec3, Vec2, Vec3};

use super::surface::{Mesh, Surface, SurfaceSample};

/// Which analytic shape to preview on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShapeKind {
    Plane,
    Sphere,
    Cylinder,
    Torus,
}

impl ShapeKind {
    pub const ALL: [ShapeKind; 4] = [
        ShapeKind::Plane,
        ShapeKind::Sphere,
        ShapeKind::Cylinder,
        ShapeKind::Torus,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Plane => "plane",
            ShapeKind::Sphere => "sphere",
            ShapeKind::Cylinder => "cylinder",
            ShapeKind::Torus => "torus",
        }
    }

    /// Texture repeats that keep one tile roughly square on the default
    /// shape (a sphere is twice as long around as from pole to pole).
    pub fn default_tiling(self) -> Vec2 {
        match self {
            ShapeKind::Plane => Vec2::new(1.0, 1.0),
            ShapeKind::Sphere => Vec2::new(2.0, 1.0),
            ShapeKind::Cylinder => Vec2::new(3.0, 1.0),
            ShapeKind::Torus => Vec2::new(4.0, 2.0),
        }
    }

    /// The default-sized shape with `tiling` (None: [`Self::default_tiling`]).
    pub fn build(self, tiling: Option<Vec2>) -> Shape {
        let tiling = tiling.unwrap_or_else(|| self.default_tiling());
        match self {
            ShapeKind::Plane => Shape::Plane(Plane { size: 1.0, tiling }),
            ShapeKind::Sphere => Shape::Sphere(Sphere {
                radius: 0.5,
                tiling,
            }),
            ShapeKind::Cylinder => Shape::Cylinder(Cylinder {
                radius: 0.5,
                height: 1.0,
                tiling,
            }),
            ShapeKind::Torus => Shape::Torus(Torus {
                major: 0.6,
                minor: 0.25,
                tiling,
            }),
        }
    }
}

/// Rescales a sample taken with respect to (s, t) to the shader's (u, v).
fn tiled(p: Vec3, n: Vec3, dpds: Vec3, dpdt: Vec3, s: f32, t: f32, tiling: Vec2) -> SurfaceSample {
    SurfaceSample {
        p,
        n,
        dpdu: dpds / tiling.x,
        dpdv: dpdt / tiling.y,
        uv: Vec2::new(s * tiling.x, t * tiling.y),
    }
}

/// `atan2(y, x)` to within 2e-7 radians, several times faster than libm's
/// (every ray hit needs one or two). Odd minimax polynomial for atan on
/// [0, 1] and the usual octant reduction; `atan2(0, 0) = 0`.
#[inline]
pub fn fast_atan2(y: f32, x: f32) -> f32 {
    const C: [f32; 8] = [
        0.999_999_34,
        -0.333_298_6,
        0.199_465_66,
        -0.139_086_29,
        0.096_421_93,
        -0.055_912_25,
        0.021_862_89,
        -0.004_054_546,
    ];
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ax < ay { (ax, ay) } else { (ay, ax) };
    if hi == 0.0 || hi.is_nan() || lo.is_nan() {
        return if hi.is_nan() || lo.is_nan() {
            f32::NAN
        } else {
            0.0
        };
    }
    let a = if hi.is_infinite() {
        if lo.is_infinite() { 1.0 } else { 0.0 }
    } else {
        lo / hi
    };
    let s = a * a;
    let mut r = C[7];
    for &c in C[..7].iter().rev() {
        r = r * s + c;
    }
    let mut r = r * a;
    if ay > ax {
        r = std::f32::consts::FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 { -r } else { r }
}

/// u around the y axis: 0 at −z, 0.5 at +z, increasing towards +x at the front.
fn around_y(p: Vec3) -> f32 {
    let s = fast_atan2(-p.x, -p.z) * (1.0 / TAU);
    if s < 0.0 { s + 1.0 } else { s }
}

/// ∂P/∂s for a rotation about y by 2π·s: 2π·(z, 0, −x).
fn around_y_tangent(p: Vec3) -> Vec3 {
    TAU * Vec3::new(p.z, 0.0, -p.x)
}

/// A grid of `(res+1)²` samples from `sample(s, t)` with outward-facing triangles.
fn grid_mesh(resolution: u32, sample: impl Fn(f32, f32) -> SurfaceSample) -> Mesh {
    let res = resolution.clamp(1, 4096);
    let row = res + 1;
    let mut vertices = Vec::with_capacity((row * row) as usize);
    for j in 0..=res {
        let t = j as f32 / res as f32;
        for i in 0..=res {
            vertices.push(sample(i as f32 / res as f32, t));
        }
    }
    let mut triangles = Vec::with_capacity((2 * res * res) as usize);
    for j in 0..res {
        for i in 0..res {
            let a = j * row + i;
            let b = a + 1;
            let c = a + row + 1;
            let d = a + row;
            // Counter-clockwise seen from outside: s then t is right-handed.
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    Mesh {
        vertices,
        triangles,
    }
}

/// A square of side `size` in the xz plane, normal +y, centred at the
/// origin; u runs along +x and v along −z (away from the default camera).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub size: f32,
    pub tiling: Vec2,
}

impl Plane {
    /// The point at surface parameters (s, t) ∈ [0, 1]².
    pub fn sample(&self, s: f32, t: f32) -> SurfaceSample {
        let p = Vec3::new(self.size * (s - 0.5), 0.0, -self.size * (t - 0.5));
        tiled(
            p,
            Vec3::Y,
            Vec3::new(self.size, 0.0, 0.0),
            Vec3::new(0.0, 0.0, -self.size),
            s,
            t,
            self.tiling,
        )
    }
}

impl Surface for Plane {
    fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, SurfaceSample)> {
        if dir.y == 0.0 {
            return None;
        }
        let t = -origin.y / dir.y;
        if !(t > t_min && t < t_max) {
            return None;
        }
        let p = origin + t * dir;
        let half = 0.5 * self.size;
        if p.x.abs() > half || p.z.abs() > half {
            return None;
        }
        let s = p.x / self.size + 0.5;
        let tt = 0.5 - p.z / self.size;
        let mut sample = self.sample(s, tt);
        sample.p = Vec3::new(p.x, 0.0, p.z);
        Some((t, sample))
    }

    fn tessellate(&self, resolution: u32) -> Mesh {
        grid_mesh(resolution, |s, t| self.sample(s, t))
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        let half = 0.5 * self.size;
        (Vec3::new(-half, 0.0, -half), Vec3::new(half, 0.0, half))
    }
}

/// A sphere at the origin; v runs from the south pole (0) to the north (1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub radius: f32,
    pub tiling: Vec2,
}

impl Sphere {
    pub fn sample(&self, s: f32, t: f32) -> SurfaceSample {
        let phi = TAU * s;
        let lat = PI * (t - 0.5);
        // cos(±π/2) rounds to −4e-8: clamp so the poles are single points.
        let cos_lat = lat.cos().max(0.0);
        let n = Vec3::new(-cos_lat * phi.sin(), lat.sin(), -cos_lat * phi.cos());
        self.sample_at(self.radius * n, n, s, t)
    }

    /// The sample at `p` on the sphere with unit normal `n` and parameters (s, t).
    fn sample_at(&self, p: Vec3, n: Vec3, s: f32, t: f32) -> SurfaceSample {
        self.sample_at_rho(p, n, (p.x * p.x + p.z * p.z).sqrt(), s, t)
    }

    /// As `sample_at`, with ρ = distance of `p` from the y axis given.
    #[inline]
    fn sample_at_rho(&self, p: Vec3, n: Vec3, rho: f32, s: f32, t: f32) -> SurfaceSample {
        let r = self.radius;
        // ∂P/∂t = π·(−x·y/ρ, ρ, −z·y/ρ); at a pole use the limit along s.
        let dpdt = if rho > 1e-7 * r {
            PI * Vec3::new(-p.x * p.y / rho, rho, -p.z * p.y / rho)
        } else {
            let phi = TAU * s;
            PI * r * n.y.signum() * Vec3::new(phi.sin(), 0.0, phi.cos())
        };
        tiled(p, n, around_y_tangent(p), dpdt, s, t, self.tiling)
    }
}

impl Surface for Sphere {
    fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, SurfaceSample)> {
        let r = self.radius;
        // Solve in f64: the rays start far from the sphere.
        let o = origin.as_dvec3();
        let d = dir.as_dvec3();
        let a = d.length_squared();
        let b = o.dot(d);
        let c = o.length_squared() - f64::from(r) * f64::from(r);
        let disc = b * b - a * c;
        if disc < 0.0 || a == 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let inv_a = 1.0 / a;
        let near = (-b - root) * inv_a;
        let far = (-b + root) * inv_a;
        let t = [near, far]
            .into_iter()
            .find(|&t| t > f64::from(t_min) && t < f64::from(t_max))?;
        // On the sphere up to rounding: scaling by 1/r is as good as a normalize.
        let n = ((o + t * d) * (1.0 / f64::from(r))).as_vec3();
        let p = n * r;
        let rho_n = (n.x * n.x + n.z * n.z).sqrt();
        let s = around_y(p);
        // asin(n.y) without the libm call.
        let tt = fast_atan2(n.y, rho_n) * (1.0 / PI) + 0.5;
        Some((t as f32, self.sample_at_rho(p, n, rho_n * r, s, tt)))
    }

    fn tessellate(&self, resolution: u32) -> Mesh {
        grid_mesh(resolution, |s, t| self.sample(s, t))
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        (Vec3::splat(-self.radius), Vec3::splat(self.radius))
    }
}

/// An open cylinder around the y axis, centred at the origin; v runs up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    pub radius: f32,
    pub height: f32,
    pub tiling: Vec2,
}

impl Cylinder {
    pub fn sample(&self, s: f32, t: f32) -> SurfaceSample {
        let phi = TAU * s;
        let n = Vec3::new(-phi.sin(), 0.0, -phi.cos());
        let p = Vec3::new(
            self.radius * n.x,
            self.height * (t - 0.5),
            self.radius * n.z,
        );
        tiled(
            p,
            n,
            around_y_tangent(p),
            Vec3::new(0.0, self.height, 0.0),
            s,
            t,
            self.tiling,
        )
    }
}

impl Surface for Cylinder {
    fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, SurfaceSample)> {
        let o = origin.as_dvec3();
        let d = dir.as_dvec3();
        let r = f64::from(self.radius);
        let half = 0.5 * f64::from(self.height);
        let a = d.x * d.x + d.z * d.z;
        if a == 0.0 {
            return None;
        }
        let b = o.x * d.x + o.z * d.z;
        let c = o.x * o.x + o.z * o.z - r * r;
        let disc = b * b - a * c;
        if disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        // The far root is the inside of the open tube, seen through an end.
        for t in [(-b - root) / a, (-b + root) / a] {
            if !(t > f64::from(t_min) && t < f64::from(t_max)) {
                continue;
            }
            let p = o + t * d;
            if p.y.abs() > half {
                continue;
            }
            let radial = DVec3::new(p.x, 0.0, p.z).normalize().as_vec3();
            let p = Vec3::new(self.radius * radial.x, p.y as f32, self.radius * radial.z);
            let s = around_y(p);
            let tt = p.y / self.height + 0.5;
            let sample = tiled(
                p,
                radial,
                around_y_tangent(p),
                Vec3::new(0.0, self.height, 0.0),
                s,
                tt,
                self.tiling,
            );
            return Some((t as f32, sample));
        }
        None
    }

    fn tessellate(&self, resolution: u32) -> Mesh {
        grid_mesh(resolution, |s, t| self.sample(s, t))
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        let half = 0.5 * self.height;
        (
            Vec3::new(-self.radius, -half, -self.radius),
            Vec3::new(self.radius, half, self.radius),
        )
    }
}

/// A torus around the y axis: `major` is the distance from the centre to
/// the middle of the tube, `minor` the tube's radius. u runs around the y
/// axis, v around the tube starting on the outer equator and going up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torus {
    pub major: f32,
    pub minor: f32,
    pub tiling: Vec2,
}

impl Torus {
    pub fn sample(&self, s: f32, t: f32) -> SurfaceSample {
        let phi = TAU * s;
        let theta = TAU * t;
        let radial = Vec3::new(-phi.sin(), 0.0, -phi.cos());
        let n = theta.cos() * radial + theta.sin() * Vec3::Y;
        let p = self.major * radial + self.minor * n;
        self.sample_at(p, radial, theta, s, t)
    }

    fn sample_at(&self, p: Vec3, radial: Vec3, theta: f32, s: f32, t: f32) -> SurfaceSample {
        let (sin_t, cos_t) = theta.sin_cos();
        let n = cos_t * radial + sin_t * Vec3::Y;
        let dpdt = TAU * self.minor * (-sin_t * radial + cos_t * Vec3::Y);
        tiled(p, n, around_y_tangent(p), dpdt, s, t, self.tiling)
    }
}

impl Surface for Torus {
    fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, SurfaceSample)> {
        let big = f64::from(self.major);
        let small = f64::from(self.minor);
        let d = dir.as_dvec3().normalize_or_zero();
        if d == DVec3::ZERO {
            return None;
        }
        let scale = dir.as_dvec3().length();
        let o = origin.as_dvec3();
        // Start on the bounding sphere: the quartic is far better
        // conditioned near the torus than at the camera.
        let bound = big + small;
        let b = o.dot(d);
        let disc = b * b - (o.length_squared() - bound * bound);
        if disc < 0.0 {
            return None;
        }
        let enter = (-b - disc.sqrt()).max(0.0);
        let o = o + enter * d;
        let k = o.length_squared() + big * big - small * small;
        let pd = o.dot(d);
        let four_r2 = 4.0 * big * big;
        let c3 = 4.0 * pd;
        let c2 = 4.0 * pd * pd + 2.0 * k - four_r2 * (d.x * d.x + d.z * d.z);
        let c1 = 4.0 * pd * k - 2.0 * four_r2 * (o.x * d.x + o.z * d.z);
        let c0 = k * k - four_r2 * (o.x * o.x + o.z * o.z);
        let mut roots = solve_quartic(c3, c2, c1, c0);
        roots.sort_by(f64::total_cmp);
        let lo = f64::from(t_min) * scale - enter;
        let hi = f64::from(t_max) * scale - enter;
        let t = roots.into_iter().find(|&t| t > lo && t < hi)?;
        let hit = o + t * d;
        let rho = (hit.x * hit.x + hit.z * hit.z).sqrt();
        let radial = if rho > 0.0 {
            DVec3::new(hit.x / rho, 0.0, hit.z / rho)
        } else {
            DVec3::new(0.0, 0.0, -1.0)
        };
        let theta = f64::from(fast_atan2(hit.y as f32, (rho - big) as f32));
        let theta = if theta < 0.0 {
            theta + std::f64::consts::TAU
        } else {
            theta
        };
        let tt = (theta / std::f64::consts::TAU) as f32;
        let radial = radial.as_vec3();
        // Snap onto the exact surface so frames are consistent.
        let n = (theta.cos() as f32) * radial + (theta.sin() as f32) * Vec3::Y;
        let p = self.major * radial + self.minor * n;
        let s = around_y(p);
        let t_ray = ((t + enter) / scale) as f32;
        Some((t_ray, self.sample_at(p, radial, theta as f32, s, tt)))
    }

    fn tessellate(&self, resolution: u32) -> Mesh {
        grid_mesh(resolution, |s, t| self.sample(s, t))
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        let outer = self.major + self.minor;
        (
            Vec3::new(-outer, -self.minor, -outer),
            Vec3::new(outer, self.minor, outer),
        )
    }
}

/// The real roots of `x³ + a x² + b x + c` (one or three).
fn solve_cubic(a: f64, b: f64, c: f64) -> Vec<f64> {
    let a3 = a / 3.0;
    let p = b - a * a3;
    let q = 2.0 * a3 * a3 * a3 - a3 * b + c;
    let half_q = q / 2.0;
    let third_p = p / 3.0;
    let disc = half_q * half_q + third_p * third_p * third_p;
    let mut roots = if disc > 0.0 {
        let s = disc.sqrt();
        vec![(-half_q + s).cbrt() + (-half_q - s).cbrt() - a3]
    } else if third_p == 0.0 {
        vec![-a3]
    } else {
        // Three real roots: the trigonometric form.
        let m = 2.0 * (-third_p).sqrt();
        let arg = (3.0 * q / (p * m)).clamp(-1.0, 1.0);
        let theta = arg.acos() / 3.0;
        (0..3)
            .map(|k| m * (theta - std::f64::consts::TAU * f64::from(k) / 3.0).cos() - a3)
            .collect()
    };
    for x in &mut roots {
        *x = newton(
            *x,
            |x| ((x + a) * x + b) * x + c,
            |x| (3.0 * x + 2.0 * a) * x + b,
        );
    }
    roots
}

/// Two Newton steps, kept only when they improve the residual.
fn newton(mut x: f64, f: impl Fn(f64) -> f64, df: impl Fn(f64) -> f64) -> f64 {
    for _ in 0..2 {
        let d = df(x);
        if d == 0.0 {
            break;
        }
        let next = x - f(x) / d;
        if next.is_finite() && f(next).abs() <= f(x).abs() {
            x = next;
        } else {
            break;
        }
    }
    x
}

/// The real roots of `x⁴ + a x³ + b x² + c x + d` (Ferrari's method, each
/// root polished by Newton steps).
fn solve_quartic(a: f64, b: f64, c: f64, d: f64) -> Vec<f64> {
    let a4 = a / 4.0;
    // Depressed: y⁴ + p y² + q y + r with x = y − a/4.
    let p = b - 6.0 * a4 * a4;
    let q = c - 2.0 * b * a4 + 8.0 * a4 * a4 * a4;
    let r = d - c * a4 + b * a4 * a4 - 3.0 * a4 * a4 * a4 * a4;
    let mut ys = Vec::with_capacity(4);
    let push_quadratic = |bq: f64, cq: f64, out: &mut Vec<f64>| {
        let disc = bq * bq - 4.0 * cq;
        if disc >= 0.0 {
            let s = disc.sqrt();
            out.push((-bq + s) / 2.0);
            out.push((-bq - s) / 2.0);
        }
    };
    let scale = p.abs().max(r.abs().sqrt()).max(1e-300);
    if q.abs() < 1e-14 * scale * scale.sqrt() {
        // Biquadratic: z = y², z² + p z + r = 0.
        let mut zs = Vec::new();
        push_quadratic(p, r, &mut zs);
        for z in zs {
            if z >= 0.0 {
                ys.push(z.sqrt());
                ys.push(-z.sqrt());
            }
        }
    } else {
        // Resolvent: m³ + p m² + (p²/4 − r) m − q²/8 = 0 has a root m > 0.
        let m = solve_cubic(p, p * p / 4.0 - r, -q * q / 8.0)
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max);
        if m > 0.0 {
            let s = (2.0 * m).sqrt();
            let offset = s * q / (4.0 * m);
            push_quadratic(-s, p / 2.0 + m + offset, &mut ys);
            push_quadratic(s, p / 2.0 + m - offset, &mut ys);
        }
    }
    let f = |x: f64| (((x + a) * x + b) * x + c) * x + d;
    let df = |x: f64| ((4.0 * x + 3.0 * a) * x + 2.0 * b) * x + c;
    ys.into_iter().map(|y| newton(y - a4, f, df)).collect()
}

/// Any of the analytic shapes, as one type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    Plane(Plane),
    Sphere(Sphere),
    Cylinder(Cylinder),
    Torus(Torus),
}

impl Shape {
    pub fn kind(&self) -> ShapeKind {
        match self {
            Shape::Plane(_) => ShapeKind::Plane,
            Shape::Sphere(_) => ShapeKind::Sphere,
            Shape::Cylinder(_) => ShapeKind::Cylinder,
            Shape::Torus(_) => ShapeKind::Torus,
        }
    }

    pub fn as_surface(&self) -> &dyn Surface {
        match self {
            Shape::Plane(s) => s,
            Shape::Sphere(s) => s,
            Shape::Cylinder(s) => s,
            Shape::Torus(s) => s,
        }
    }

    /// The smallest sphere around the shape: centre and radius.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        let r = match self {
            Shape::Plane(x) => std::f32::consts::FRAC_1_SQRT_2 * x.size,
            Shape::Sphere(x) => x.radius,
            Shape::Cylinder(x) => x.radius.hypot(0.5 * x.height),
            Shape::Torus(x) => x.major + x.minor,
        };
        (Vec3::ZERO, r)
    }

    /// The sample at surface parameters (s, t) ∈ [0, 1]² (before tiling).
    pub fn sample(&self, s: f32, t: f32) -> SurfaceSample {
        match self {
            Shape::Plane(x) => x.sample(s, t),
            Shape::Sphere(x) => x.sample(s, t),
            Shape::Cylinder(x) => x.sample(s, t),
            Shape::Torus(x) => x.sample(s, t),
        }
    }
}

impl Surface for Shape {
    fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, SurfaceSample)> {
        self.as_surface().intersect(origin, dir, t_min, t_max)
    }

    fn tessellate(&self, resolution: u32) -> Mesh {
        self.as_surface().tessellate(resolution)
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        self.as_surface().bounds()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_matches_libm() {
        let mut worst = 0.0f64;
        for i in -200..=200 {
            for j in -200..=200 {
                let (y, x) = (i as f32 * 0.037, j as f32 * 0.041);
                let err = (f64::from(fast_atan2(y, x)) - f64::from(y).atan2(f64::from(x))).abs();
                worst = worst.max(err);
            }
        }
        assert!(worst < 4e-7, "{worst}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
        assert!((fast_atan2(1.0, f32::INFINITY)).abs() < 1e-7);
        assert!((fast_atan2(f32::INFINITY, 1.0) - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!(fast_atan2(f32::NAN, 1.0).is_nan());
    }

    #[test]
    fn quartic_roots_of_a_known_product() {
        // (x−1)(x−2)(x+3)(x−0.5) = x⁴ − 0.5x³ − 7x² + 9.5x − 3
        let mut roots = solve_quartic(-0.5, -7.0, 9.5, -3.0);
        roots.sort_by(f64::total_cmp);
        let want = [-3.0, 0.5, 1.0, 2.0];
        assert_eq!(roots.len(), 4, "{roots:?}");
        for (r, w) in roots.iter().zip(want) {
            assert!((r - w).abs() < 1e-9, "{roots:?}");
        }
    }

    #[test]
    fn quartic_without_real_roots() {
        // (x² + 1)(x² + 4)
        assert!(solve_quartic(0.0, 5.0, 0.0, 4.0).is_empty());
    }
}
