//! True displacement mapping: tessellate a [`Surface`], move every vertex
//! along its normal by the shader's height, and rasterise the result.
//!
//! Unlike bump mapping, displacement changes the geometry, so visibility and
//! silhouettes are computed after moving the vertices (SPEC background:
//! P' = P + F n). The steps:
//!
//! 1. [`Surface::tessellate`] at a resolution taken from the image size (or
//!    the caller's `tess`).
//! 2. [`displace_mesh`]: one batched JIT call evaluates (F, F_u, F_v) at
//!    every vertex; P' = P + F·n.
//! 3. New normals from the displaced geometry ([`NormalMethod`]).
//! 4. [`raster::rasterize`]: z-buffered, perspective-correct, top-left fill
//!    rule, near-plane clipped; then each visible pixel is shaded once by
//!    the caller's `shade` closure (deferred shading, so overdraw costs no
//!    shading).
//!
//! Supersampling is the caller's business: render at a multiple of the
//! final size and filter down.

use std::fmt;

use glam::{Vec2, Vec3};
use rayon::prelude::*;
use wrinkle_compiler::ir::ParamValues;

use super::raster::{self, Frame, RasterError};
use super::surface::{Mesh, Surface, SurfaceSample};
use crate::jit::{Entry, JitError, JitShader};

/// A pinhole camera. Right-handed: the image's right is `forward × up`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSpec {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Full vertical field of view.
    pub fov_y_degrees: f32,
}

impl CameraSpec {
    /// Distance of the near clipping plane: geometry closer to the eye than
    /// this (along the view direction) is clipped away. A thousandth of the
    /// eye–target distance keeps f32 depth precise without cutting into
    /// anything a framed preview shows.
    pub fn near(&self) -> f32 {
        (self.target - self.eye).length() * 1e-3
    }
}

/// What the shading callback sees at one visible pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadeInput {
    /// The displaced surface point P'.
    pub p: Vec3,
    /// Unit normal of the displaced surface, interpolated from the displaced
    /// vertex normals; on the same side as the surface's outward normal (not
    /// flipped towards the viewer).
    pub n: Vec3,
    /// Unit vector from `p` towards the eye.
    pub view_dir: Vec3,
    /// The shader's (u, v) at this point.
    pub uv: Vec2,
    /// The shader's `albedo(u, v)` when it defines one (evaluated in batches
    /// per image row, so the callback need not call the JIT itself).
    pub albedo: Option<[f32; 3]>,
}

/// How displaced vertex normals are computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NormalMethod {
    /// From the analytic displaced tangents P'_u ≈ P_u + F_u n and
    /// P'_v ≈ P_v + F_v n (the F·n_u and F·n_v terms are dropped; they are
    /// small while |F| is small against the surface's radius of curvature).
    /// Their cross product expands to exactly Blinn's
    /// N' = N − F_v (n × P_u) + F_u (n × P_v), so displaced and bump-mapped
    /// shading agree. Vertices whose frame is degenerate (the poles of a
    /// sphere, where P_u = 0) fall back to [`NormalMethod::FaceAverage`].
    #[default]
    Analytic,
    /// Area-weighted average of the displaced triangles' normals around each
    /// vertex index (faceted at low tessellation, but exactly the geometry
    /// that is drawn).
    FaceAverage,
}

/// Everything that can go wrong rendering a displaced surface.
#[derive(Clone, Debug, PartialEq)]
pub enum DisplaceError {
    /// The JIT refused the evaluation (params, missing entry point).
    Jit(JitError),
    /// The image size or tessellation request is unusable.
    Size(String),
    /// The tessellated mesh is malformed (an index out of range).
    Mesh(String),
}

impl fmt::Display for DisplaceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DisplaceError::Jit(e) => write!(f, "displacement: {e}"),
            DisplaceError::Size(m) => write!(f, "displacement: {m}"),
            DisplaceError::Mesh(m) => write!(f, "displacement: bad tessellation: {m}"),
        }
    }
}

impl std::error::Error for DisplaceError {}

impl From<JitError> for DisplaceError {
    fn from(e: JitError) -> Self {
        DisplaceError::Jit(e)
    }
}

impl From<RasterError> for DisplaceError {
    fn from(e: RasterError) -> Self {
        match e {
            RasterError::Size(m) => DisplaceError::Size(m),
            RasterError::Mesh(m) => DisplaceError::Mesh(m),
        }
    }
}

/// The largest tessellation resolution accepted (vertices per parameter
/// direction): 4096² vertices is already about a gigabyte of samples.
pub const MAX_TESS: u32 = 4096;

/// The automatic resolution never goes beyond this (a million vertices).
pub const AUTO_TESS_LIMIT: u32 = 1024;

/// The tessellation resolution used for an image: `tess` when given
/// (checked against [`MAX_TESS`]), else about one vertex per pixel along the
/// larger image side, capped at [`AUTO_TESS_LIMIT`].
pub fn tessellation_resolution(size: (u32, u32), tess: Option<u32>) -> Result<u32, DisplaceError> {
    match tess {
        Some(n) if n < 2 => Err(DisplaceError::Size(format!(
            "--tess {n} is too small (at least 2)"
        ))),
        Some(n) if n > MAX_TESS => Err(DisplaceError::Size(format!(
            "--tess {n} is too large (at most {MAX_TESS})"
        ))),
        Some(n) => Ok(n),
        None => Ok(size.0.max(size.1).clamp(8, AUTO_TESS_LIMIT)),
    }
}

/// Renders `surface` displaced by `shader`'s height: tessellates it (see
/// [`tessellation_resolution`]), displaces with [`NormalMethod::Analytic`]
/// normals, rasterises at `size` (width, height) and shades every covered
/// pixel with `shade`. Uncovered pixels are black with infinite depth in
/// the returned [`Frame`].
pub fn render_displaced(
    surface: &dyn Surface,
    shader: &JitShader,
    params: &ParamValues,
    camera: &CameraSpec,
    size: (u32, u32),
    tess: Option<u32>,
    shade: &(dyn Fn(&ShadeInput) -> [f32; 3] + Sync),
) -> Result<Frame, DisplaceError> {
    raster::check_size(size)?;
    let resolution = tessellation_resolution(size, tess)?;
    let mesh = surface.tessellate(resolution);
    let displaced = displace_mesh(&mesh, shader, params, NormalMethod::Analytic)?;
    render_mesh(&displaced, Some((shader, params)), camera, size, shade)
}

/// Rasterises an already displaced (or undisplaced) mesh and shades it; the
/// albedo comes from `albedo_source` when its shader defines one.
pub fn render_mesh(
    mesh: &Mesh,
    albedo_source: Option<(&JitShader, &ParamValues)>,
    camera: &CameraSpec,
    size: (u32, u32),
    shade: &(dyn Fn(&ShadeInput) -> [f32; 3] + Sync),
) -> Result<Frame, DisplaceError> {
    let visibility = raster::rasterize(mesh, camera, size)?;
    let albedo = albedo_source.filter(|(shader, _)| shader.has_entry(Entry::Albedo));
    let (width, height) = (size.0 as usize, size.1 as usize);
    let mut color = vec![[0.0f32; 3]; width * height];
    color.par_chunks_mut(width).enumerate().try_for_each(
        |(row, out)| -> Result<(), DisplaceError> {
            let mut inputs: Vec<(usize, ShadeInput)> = Vec::new();
            for (column, _) in out.iter().enumerate() {
                let index = row * width + column;
                if let Some(sample) = visibility.sample(mesh, index) {
                    let view_dir = (camera.eye - sample.p).normalize_or_zero();
                    inputs.push((
                        column,
                        ShadeInput {
                            p: sample.p,
                            n: sample.n,
                            view_dir,
                            uv: sample.uv,
                            albedo: None,
                        },
                    ));
                }
            }
            if let Some((shader, params)) = albedo {
                let us: Vec<f32> = inputs.iter().map(|(_, s)| s.uv.x).collect();
                let vs: Vec<f32> = inputs.iter().map(|(_, s)| s.uv.y).collect();
                let mut r = vec![0.0; us.len()];
                let mut g = vec![0.0; us.len()];
                let mut b = vec![0.0; us.len()];
                shader.eval_albedo(params, &us, &vs, &mut r, &mut g, &mut b)?;
                for (k, (_, input)) in inputs.iter_mut().enumerate() {
                    input.albedo = Some([r[k], g[k], b[k]]);
                }
            }
            for (column, input) in &inputs {
                out[*column] = shade(input);
            }
            Ok(())
        },
    )?;
    Ok(Frame {
        width: size.0,
        height: size.1,
        color,
        depth: visibility.depth,
    })
}

/// Moves every vertex of `mesh` to P' = P + F·n, with F evaluated by the JIT
/// at the vertices' (u, v) in one batch, and recomputes normals and tangents
/// from the displaced geometry. The returned vertices carry P', the new unit
/// normal, and the displaced tangents P'_u ≈ P_u + F_u n, P'_v ≈ P_v + F_v n.
pub fn displace_mesh(
    mesh: &Mesh,
    shader: &JitShader,
    params: &ParamValues,
    method: NormalMethod,
) -> Result<Mesh, DisplaceError> {
    check_indices(mesh)?;
    let count = mesh.vertices.len();
    let us: Vec<f32> = mesh.vertices.iter().map(|s| s.uv.x).collect();
    let vs: Vec<f32> = mesh.vertices.iter().map(|s| s.uv.y).collect();
    let mut f = vec![0.0f32; count];
    let mut fu = vec![0.0f32; count];
    let mut fv = vec![0.0f32; count];
    // Chunks keep both cores busy; each chunk is one batched kernel call.
    const CHUNK: usize = 1 << 14;
    us.par_chunks(CHUNK)
        .zip(vs.par_chunks(CHUNK))
        .zip(f.par_chunks_mut(CHUNK))
        .zip(fu.par_chunks_mut(CHUNK))
        .zip(fv.par_chunks_mut(CHUNK))
        .try_for_each(|((((u, v), f), fu), fv)| shader.eval_grad(params, u, v, f, fu, fv))?;
    Ok(displace_with_heights(mesh, &f, &fu, &fv, method))
}

/// [`displace_mesh`] with the heights already evaluated (`f`, `fu`, `fv`
/// hold F, F_u, F_v per vertex). Non-finite heights count as 0 so a NaN in
/// the shader cannot throw a vertex to infinity.
pub fn displace_with_heights(
    mesh: &Mesh,
    f: &[f32],
    fu: &[f32],
    fv: &[f32],
    method: NormalMethod,
) -> Mesh {
    let finite = |x: f32| if x.is_finite() { x } else { 0.0 };
    let mut vertices: Vec<SurfaceSample> = mesh
        .vertices
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let (h, hu, hv) = (
                finite(f.get(i).copied().unwrap_or(0.0)),
                finite(fu.get(i).copied().unwrap_or(0.0)),
                finite(fv.get(i).copied().unwrap_or(0.0)),
            );
            let n = s.n.normalize_or_zero();
            SurfaceSample {
                p: s.p + h * n,
                n,
                dpdu: s.dpdu + hu * n,
                dpdv: s.dpdv + hv * n,
                uv: s.uv,
            }
        })
        .collect();
    let analytic: Vec<Option<Vec3>> = match method {
        NormalMethod::FaceAverage => vec![None; vertices.len()],
        NormalMethod::Analytic => mesh
            .vertices
            .par_iter()
            .zip(vertices.par_iter())
            .map(|(original, displaced)| analytic_normal(original, displaced))
            .collect(),
    };
    let face_normals = if analytic.iter().any(Option::is_none) {
        face_average_normals(&mesh.vertices, &vertices, &mesh.triangles)
    } else {
        Vec::new()
    };
    for (i, vertex) in vertices.iter_mut().enumerate() {
        let from_faces = face_normals.get(i).copied().filter(|n| *n != Vec3::ZERO);
        // Last resort: keep the undisplaced normal.
        vertex.n = analytic[i].or(from_faces).unwrap_or(vertex.n);
    }
    Mesh {
        vertices,
        triangles: mesh.triangles.clone(),
    }
}

/// The displaced normal at one vertex from the analytic tangents:
/// `normalize(P'_u × P'_v)`, oriented like the original normal.
///
/// Where one tangent collapses (a sphere's pole: P_u = 0) the cross product
/// is meaningless; there the normal is tilted by F's slope along the
/// remaining tangent instead, `n − F_v P_v / |P_v|²` (the same first-order
/// formula, restricted to the direction that still carries information).
/// `None` when neither works (both tangents collapsed or parallel, or no
/// normal): the caller falls back to face normals.
fn analytic_normal(original: &SurfaceSample, displaced: &SurfaceSample) -> Option<Vec3> {
    let n = original.n.normalize_or_zero();
    if n == Vec3::ZERO {
        return None;
    }
    let (pu, pv) = (original.dpdu, original.dpdv);
    let frame = pu.cross(pv);
    let (lu, lv) = (pu.length_squared(), pv.length_squared());
    let scale = lu + lv;
    let usable = |v: Vec3| (v != Vec3::ZERO && v.is_finite()).then_some(v);
    if frame.length() > 1e-4 * scale {
        let sign = if frame.dot(n) < 0.0 { -1.0 } else { 1.0 };
        return usable((sign * displaced.dpdu.cross(displaced.dpdv)).normalize_or_zero());
    }
    // F_u and F_v as displace_with_heights folded them into the tangents.
    let (fu, fv) = ((displaced.dpdu - pu).dot(n), (displaced.dpdv - pv).dot(n));
    let (u_ok, v_ok) = (lu > 1e-6 * scale, lv > 1e-6 * scale);
    let slope = match (u_ok, v_ok) {
        (true, false) => fu * pu / lu,
        (false, true) => fv * pv / lv,
        _ => return None,
    };
    usable((n - (slope - slope.dot(n) * n)).normalize_or_zero())
}

/// Area-weighted vertex normals of the displaced triangles. Each triangle's
/// orientation is taken from the undisplaced geometry (its normal should
/// agree with the vertices' outward normals), so the result does not depend
/// on the tessellation's winding convention.
fn face_average_normals(
    original: &[SurfaceSample],
    displaced: &[SurfaceSample],
    triangles: &[[u32; 3]],
) -> Vec<Vec3> {
    let mut sums = vec![Vec3::ZERO; displaced.len()];
    for tri in triangles {
        let [a, b, c] = tri.map(|i| i as usize);
        let (Some(oa), Some(ob), Some(oc)) = (original.get(a), original.get(b), original.get(c))
        else {
            continue;
        };
        let outward = oa.n + ob.n + oc.n;
        let mut orientation = (ob.p - oa.p).cross(oc.p - oa.p);
        if orientation.length_squared() == 0.0 {
            orientation = outward;
        }
        let sign = if orientation.dot(outward) < 0.0 {
            -1.0
        } else {
            1.0
        };
        let (pa, pb, pc) = (displaced[a].p, displaced[b].p, displaced[c].p);
        // |cross| is twice the area: the sum is area-weighted.
        let normal = sign * (pb - pa).cross(pc - pa);
        sums[a] += normal;
        sums[b] += normal;
        sums[c] += normal;
    }
    sums.into_iter().map(Vec3::normalize_or_zero).collect()
}

fn check_indices(mesh: &Mesh) -> Result<(), DisplaceError> {
    let count = mesh.vertices.len();
    match mesh
        .triangles
        .iter()
        .flatten()
        .find(|&&i| i as usize >= count)
    {
        Some(i) => Err(DisplaceError::Mesh(format!(
            "vertex index {i} with {count} vertices"
        ))),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane_vertex(u: f32, v: f32) -> SurfaceSample {
        SurfaceSample {
            p: Vec3::new(u, v, 0.0),
            n: Vec3::Z,
            dpdu: Vec3::X,
            dpdv: Vec3::Y,
            uv: Vec2::new(u, v),
        }
    }

    fn plane_mesh() -> Mesh {
        Mesh {
            vertices: vec![
                plane_vertex(0.0, 0.0),
                plane_vertex(1.0, 0.0),
                plane_vertex(1.0, 1.0),
                plane_vertex(0.0, 1.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn a_ramp_tilts_the_normal_like_blinn() {
        // F = a·u on the unit plane: P' = (u, v, a u), N' ∝ (−a, 0, 1).
        let a = 0.5;
        let mesh = plane_mesh();
        let f: Vec<f32> = mesh.vertices.iter().map(|s| a * s.uv.x).collect();
        let fu = vec![a; 4];
        let fv = vec![0.0; 4];
        for method in [NormalMethod::Analytic, NormalMethod::FaceAverage] {
            let out = displace_with_heights(&mesh, &f, &fu, &fv, method);
            let want = Vec3::new(-a, 0.0, 1.0).normalize();
            for s in &out.vertices {
                assert!((s.n - want).length() < 1e-6, "{method:?}: {:?}", s.n);
                assert!((s.p.z - a * s.uv.x).abs() < 1e-7);
            }
        }
    }

    #[test]
    fn left_handed_frames_keep_the_outward_side() {
        let mut mesh = plane_mesh();
        for s in &mut mesh.vertices {
            s.dpdv = -Vec3::Y;
        }
        let out = displace_with_heights(
            &mesh,
            &[0.0; 4],
            &[0.0; 4],
            &[0.0; 4],
            NormalMethod::Analytic,
        );
        assert!(out.vertices.iter().all(|s| (s.n - Vec3::Z).length() < 1e-6));
    }

    #[test]
    fn a_collapsed_tangent_uses_the_remaining_slope() {
        // P_u = 0 at vertex 0 (a pole): the normal tilts by F_v along P_v.
        let mut mesh = plane_mesh();
        mesh.vertices[0].dpdu = Vec3::ZERO;
        let fv = [0.5, 0.0, 0.0, 0.0];
        let out = displace_with_heights(&mesh, &[0.1; 4], &[0.0; 4], &fv, NormalMethod::Analytic);
        let want = Vec3::new(0.0, -0.5, 1.0).normalize();
        assert!(
            (out.vertices[0].n - want).length() < 1e-6,
            "{}",
            out.vertices[0].n
        );
        // Both collapsed: the displaced faces decide.
        mesh.vertices[0].dpdv = Vec3::ZERO;
        let out = displace_with_heights(&mesh, &[0.1; 4], &[0.0; 4], &fv, NormalMethod::Analytic);
        assert!((out.vertices[0].n - Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn non_finite_heights_do_not_move_vertices() {
        let mesh = plane_mesh();
        let nan = [f32::NAN; 4];
        let out = displace_with_heights(&mesh, &nan, &nan, &nan, NormalMethod::Analytic);
        assert_eq!(out.vertices[2].p, Vec3::new(1.0, 1.0, 0.0));
        assert!(out.vertices.iter().all(|s| s.n.is_finite()));
    }

    #[test]
    fn tessellation_resolution_limits() {
        assert_eq!(tessellation_resolution((640, 480), None), Ok(640));
        assert_eq!(
            tessellation_resolution((4000, 10), None),
            Ok(AUTO_TESS_LIMIT)
        );
        assert_eq!(tessellation_resolution((1, 1), None), Ok(8));
        assert_eq!(tessellation_resolution((1, 1), Some(64)), Ok(64));
        assert!(tessellation_resolution((1, 1), Some(1)).is_err());
        assert!(tessellation_resolution((1, 1), Some(MAX_TESS + 1)).is_err());
    }
}
