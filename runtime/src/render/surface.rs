//! The contract between shapes, meshes and the renderers.
//!
//! A [`Surface`] is anything with a (u, v) parameterisation the shader can be
//! evaluated on: the analytic shapes and UV-mapped triangle meshes. Ray
//! casting (bump, flat, normals, height modes) uses [`Surface::intersect`];
//! true displacement tessellates with [`Surface::tessellate`] and rasterises.

use glam::{Vec2, Vec3};

/// A point of a surface with its local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceSample {
    /// Position P(u, v).
    pub p: Vec3,
    /// Unit geometric normal, facing outwards.
    pub n: Vec3,
    /// ∂P/∂u and ∂P/∂v (for meshes, the MikkTSpace tangent frame scaled to
    /// the UV mapping).
    pub dpdu: Vec3,
    pub dpdv: Vec3,
    /// The shader's (u, v).
    pub uv: Vec2,
}

/// Triangles over surface samples, for displacement.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<SurfaceSample>,
    pub triangles: Vec<[u32; 3]>,
}

pub trait Surface: Send + Sync {
    /// The nearest hit with `t` in `(t_min, t_max)` along `origin + t·dir`.
    fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, SurfaceSample)>;

    /// A triangle mesh with about `resolution` vertices along each parameter
    /// direction (meshes may return themselves, subdivided as they see fit).
    fn tessellate(&self, resolution: u32) -> Mesh;

    /// Axis-aligned bounds, for framing the default camera.
    fn bounds(&self) -> (Vec3, Vec3);
}
