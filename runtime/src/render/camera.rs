//! A pinhole camera, and the default framing of a shape from its bounds.
//!
//! The orbit convention: azimuth 0° puts the camera on the +z side looking
//! towards −z, positive azimuths swing it towards +x; elevation 0° is level,
//! 90° looks straight down. Distances are from the centre of the bounds.

use glam::Vec3;

use super::shapes::ShapeKind;

/// A pinhole camera. Image coordinates run x right and y down over [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit vectors spanning the image plane (y up in the world).
    pub right: Vec3,
    pub up: Vec3,
    /// `tan(vertical field of view / 2)`.
    pub tan_half_fov: f32,
    /// Width over height.
    pub aspect: f32,
}

impl Camera {
    /// A camera at `eye` looking at `target`; `fov_deg` is the vertical field of view.
    pub fn look_at(eye: Vec3, target: Vec3, fov_deg: f32, aspect: f32) -> Camera {
        let forward = (target - eye).normalize_or(Vec3::NEG_Z);
        // Looking straight up or down, "up" in the image is world −z / +z.
        let world_up = if forward.cross(Vec3::Y).length_squared() < 1e-8 {
            if forward.y < 0.0 {
                Vec3::NEG_Z
            } else {
                Vec3::Z
            }
        } else {
            Vec3::Y
        };
        let right = forward.cross(world_up).normalize();
        let up = right.cross(forward);
        Camera {
            eye,
            forward,
            right,
            up,
            tan_half_fov: (0.5 * fov_deg.to_radians()).tan(),
            aspect,
        }
    }

    /// A camera orbiting `target` at `distance` (see the module docs for angles).
    pub fn orbit(
        target: Vec3,
        distance: f32,
        azimuth_deg: f32,
        elevation_deg: f32,
        fov_deg: f32,
        aspect: f32,
    ) -> Camera {
        let (sa, ca) = azimuth_deg.to_radians().sin_cos();
        let (se, ce) = elevation_deg.to_radians().sin_cos();
        let eye = target + distance * Vec3::new(ce * sa, se, ce * ca);
        Camera::look_at(eye, target, fov_deg, aspect)
    }

    /// The unit direction of the ray through image point (x, y) ∈ [0, 1]².
    #[inline]
    pub fn ray_dir(&self, x: f32, y: f32) -> Vec3 {
        let sx = (2.0 * x - 1.0) * self.tan_half_fov * self.aspect;
        let sy = (1.0 - 2.0 * y) * self.tan_half_fov;
        (self.forward + sx * self.right + sy * self.up).normalize()
    }

    /// Projects a world point to image coordinates (None behind the camera).
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let d = p - self.eye;
        let z = d.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let sx = d.dot(self.right) / (z * self.tan_half_fov * self.aspect);
        let sy = d.dot(self.up) / (z * self.tan_half_fov);
        Some((0.5 * (sx + 1.0), 0.5 * (1.0 - sy)))
    }
}

/// How to place the camera; `None` fields take the shape's defaults.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViewOptions {
    pub azimuth_deg: Option<f32>,
    pub elevation_deg: Option<f32>,
    /// From the centre of the bounds, in world units.
    pub distance: Option<f32>,
    /// Vertical field of view in degrees (default 30).
    pub fov_deg: Option<f32>,
}

pub const DEFAULT_FOV_DEG: f32 = 30.0;

/// The default elevation for a shape: a plane is seen from above, a torus
/// from high enough to see its hole.
pub fn default_elevation(kind: ShapeKind) -> f32 {
    match kind {
        ShapeKind::Plane => 55.0,
        ShapeKind::Sphere => 15.0,
        ShapeKind::Cylinder => 20.0,
        ShapeKind::Torus => 35.0,
    }
}

/// The distance at which a sphere of `radius` just fits the narrower field
/// of view, with a small margin.
pub fn fitting_distance(radius: f32, fov_deg: f32, aspect: f32) -> f32 {
    let half_v = 0.5 * fov_deg.to_radians();
    let half_h = (half_v.tan() * aspect).atan();
    let half = half_v.min(half_h).max(1e-3);
    1.12 * radius / half.sin()
}

/// A camera framing `bounds` (from [`super::surface::Surface::bounds`]):
/// the box's circumscribed sphere fills the view.
pub fn frame(
    bounds: (Vec3, Vec3),
    kind: Option<ShapeKind>,
    view: &ViewOptions,
    aspect: f32,
) -> Camera {
    let (lo, hi) = bounds;
    frame_sphere(
        0.5 * (lo + hi),
        0.5 * (hi - lo).length(),
        kind,
        view,
        aspect,
    )
}

/// A camera framing a sphere (a tighter fit than a box, where known).
pub fn frame_sphere(
    centre: Vec3,
    radius: f32,
    kind: Option<ShapeKind>,
    view: &ViewOptions,
    aspect: f32,
) -> Camera {
    let radius = radius.max(1e-6);
    let fov = view.fov_deg.unwrap_or(DEFAULT_FOV_DEG).clamp(1.0, 170.0);
    let distance = view
        .distance
        .unwrap_or_else(|| fitting_distance(radius, fov, aspect));
    let elevation = view
        .elevation_deg
        .unwrap_or_else(|| kind.map_or(20.0, default_elevation));
    Camera::orbit(
        centre,
        distance,
        view.azimuth_deg.unwrap_or(0.0),
        elevation,
        fov,
        aspect,
    )
}
