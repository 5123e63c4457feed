//! A z-buffered triangle rasteriser for displaced meshes.
//!
//! Triangles are transformed to the camera's clip space, clipped against
//! the near plane (and a guard band twice the viewport's size, so snapped
//! coordinates stay small), snapped to 1/256 pixel and scan-converted with
//! exact integer edge functions and the top-left fill rule: a pixel centre
//! on an edge shared by two triangles belongs to exactly one of them, so a
//! closed mesh has neither cracks nor double hits. Triangles are two-sided
//! (no back-face culling; the z-buffer decides).
//!
//! Attributes are interpolated perspective-correctly: the rasteriser keeps,
//! per pixel, the nearest triangle and the barycentric coordinates of the
//! pixel in the *original* (unclipped) triangle, so [`Visibility::sample`]
//! interpolates the mesh's own vertex attributes. Bands of rows are
//! rasterised in parallel; each band owns its slice of the buffers.

use std::fmt;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::displace::CameraSpec;
use super::surface::{Mesh, SurfaceSample};

/// Sub-pixel precision of snapped vertex coordinates (8 bits).
const SUBPIXEL: i64 = 256;
/// Clip-space guard band: |x/w|, |y/w| ≤ GUARD after clipping.
const GUARD: f32 = 2.0;
/// Rows per parallel band.
const BAND_ROWS: usize = 16;
/// Largest accepted image side and pixel count.
pub const MAX_SIDE: u32 = 16384;
pub const MAX_PIXELS: u64 = 1 << 25;

/// Everything that can go wrong rasterising.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RasterError {
    /// The image size or camera is unusable.
    Size(String),
    /// A triangle indexes past the vertices.
    Mesh(String),
}

impl fmt::Display for RasterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RasterError::Size(m) => write!(f, "raster: {m}"),
            RasterError::Mesh(m) => write!(f, "raster: bad mesh: {m}"),
        }
    }
}

impl std::error::Error for RasterError {}

/// A shaded image, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Linear RGB per pixel; black where nothing was drawn.
    pub color: Vec<[f32; 3]>,
    /// View-space depth (distance along the view direction) per pixel;
    /// `f32::INFINITY` where nothing was drawn.
    pub depth: Vec<f32>,
}

impl Frame {
    /// Whether any triangle covers pixel (x, y).
    pub fn is_covered(&self, x: u32, y: u32) -> bool {
        self.depth
            .get(y as usize * self.width as usize + x as usize)
            .is_some_and(|d| d.is_finite())
    }

    /// The number of covered pixels.
    pub fn covered(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }

    /// The colour of pixel (x, y) (black outside the image).
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 3] {
        self.color
            .get(y as usize * self.width as usize + x as usize)
            .copied()
            .unwrap_or([0.0; 3])
    }
}

/// Checks an image size against [`MAX_SIDE`] and [`MAX_PIXELS`].
pub fn check_size(size: (u32, u32)) -> Result<(), RasterError> {
    let (w, h) = size;
    if w == 0 || h == 0 {
        return Err(RasterError::Size(format!("image size {w}x{h} is empty")));
    }
    if w > MAX_SIDE || h > MAX_SIDE || u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(RasterError::Size(format!(
            "image size {w}x{h} is too large (at most {MAX_SIDE} per side and {MAX_PIXELS} pixels)"
        )));
    }
    Ok(())
}

/// The camera as an orthonormal basis and projection scales.
#[derive(Clone, Copy, Debug)]
pub struct View {
    eye: Vec3,
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    /// 1 / (tan(fov/2) · aspect) and 1 / tan(fov/2).
    scale_x: f32,
    scale_y: f32,
    near: f32,
    width: f32,
    height: f32,
}

impl View {
    pub fn new(camera: &CameraSpec, size: (u32, u32)) -> Result<View, RasterError> {
        check_size(size)?;
        let forward = (camera.target - camera.eye).normalize_or_zero();
        let right = forward.cross(camera.up).normalize_or_zero();
        if forward == Vec3::ZERO || right == Vec3::ZERO || !forward.is_finite() {
            return Err(RasterError::Size(
                "camera: eye equals target, or up is parallel to the view direction".into(),
            ));
        }
        let fov = camera.fov_y_degrees;
        if !(fov > 0.0 && fov < 179.0) {
            return Err(RasterError::Size(format!(
                "camera: field of view {fov}° is outside (0°, 179°)"
            )));
        }
        let tan_half = (fov.to_radians() * 0.5).tan();
        let aspect = size.0 as f32 / size.1 as f32;
        Ok(View {
            eye: camera.eye,
            right,
            up: right.cross(forward),
            forward,
            scale_x: 1.0 / (tan_half * aspect),
            scale_y: 1.0 / tan_half,
            near: camera.near(),
            width: size.0 as f32,
            height: size.1 as f32,
        })
    }

    /// Clip-space (x, y, w): w is the view depth, x/w and y/w are in [-1, 1]
    /// on screen.
    fn clip(&self, p: Vec3) -> Vec3 {
        let d = p - self.eye;
        Vec3::new(
            d.dot(self.right) * self.scale_x,
            d.dot(self.up) * self.scale_y,
            d.dot(self.forward),
        )
    }

    /// Screen position in pixels (y down) of an unclipped point in front of
    /// the near plane; `None` behind it.
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        let c = self.clip(p);
        (c.z >= self.near).then(|| self.screen(c))
    }

    fn screen(&self, c: Vec3) -> Vec2 {
        Vec2::new(
            (c.x / c.z + 1.0) * 0.5 * self.width,
            (1.0 - c.y / c.z) * 0.5 * self.height,
        )
    }
}

/// A polygon vertex during clipping: clip-space position and barycentric
/// coordinates in the original triangle.
#[derive(Clone, Copy, Debug)]
struct ClipVertex {
    clip: Vec3,
    bary: Vec3,
}

/// At most 3 + one vertex per clipping plane.
const MAX_POLY: usize = 8;

#[derive(Clone, Copy)]
struct Polygon {
    vertices: [ClipVertex; MAX_POLY],
    len: usize,
}

impl Polygon {
    fn push(&mut self, v: ClipVertex) {
        if self.len < MAX_POLY {
            self.vertices[self.len] = v;
            self.len += 1;
        }
    }
}

/// Signed distances to the clipping planes (inside ≥ 0).
fn plane_distance(plane: usize, c: Vec3, near: f32) -> f32 {
    match plane {
        0 => c.z - near,
        1 => GUARD * c.z - c.x,
        2 => GUARD * c.z + c.x,
        3 => GUARD * c.z - c.y,
        _ => GUARD * c.z + c.y,
    }
}

const PLANES: usize = 5;

/// Sutherland–Hodgman against every plane the triangle crosses.
fn clip_polygon(input: Polygon, near: f32) -> Polygon {
    let mut poly = input;
    for plane in 0..PLANES {
        let inside = |v: &ClipVertex| plane_distance(plane, v.clip, near) >= 0.0;
        if poly.vertices[..poly.len].iter().all(inside) {
            continue;
        }
        let mut out = Polygon {
            vertices: poly.vertices,
            len: 0,
        };
        for k in 0..poly.len {
            let a = poly.vertices[k];
            let b = poly.vertices[(k + 1) % poly.len];
            let da = plane_distance(plane, a.clip, near);
            let db = plane_distance(plane, b.clip, near);
            if da >= 0.0 {
                out.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                out.push(ClipVertex {
                    clip: a.clip + (b.clip - a.clip) * t,
                    bary: a.bary + (b.bary - a.bary) * t,
                });
            }
        }
        poly = out;
        if poly.len < 3 {
            return Polygon { len: 0, ..poly };
        }
    }
    poly
}

/// A triangle ready for scan conversion.
#[derive(Clone, Debug)]
struct ScreenTriangle {
    triangle: u32,
    /// Snapped vertex positions, oriented so the signed area is positive.
    /// (i32 is enough: the guard band bounds them by 1.5 · MAX_SIDE · 256.)
    x: [i32; 3],
    y: [i32; 3],
    area: i64,
    inv_w: [f32; 3],
    corners: Corners,
    /// Inclusive pixel bounds, clamped to the image.
    x0: u32,
    x1: u32,
    y0: u32,
    y1: u32,
}

/// Where a screen triangle's corners lie in the original triangle.
#[derive(Clone, Debug)]
enum Corners {
    /// The original corners, the last two swapped to orient it clockwise.
    Original { swapped: bool },
    /// A piece of a clipped triangle: barycentric coordinates of each
    /// corner (boxed: clipping is rare, and the common case stays small).
    Clipped(Box<[Vec3; 3]>),
}

impl Corners {
    /// Barycentric coordinates in the original triangle of the point with
    /// weights `w` on this triangle's corners.
    fn original(&self, w: [f32; 3]) -> [f32; 3] {
        match self {
            Corners::Original { swapped: false } => w,
            Corners::Original { swapped: true } => [w[0], w[2], w[1]],
            Corners::Clipped(b) => (b[0] * w[0] + b[1] * w[1] + b[2] * w[2]).to_array(),
        }
    }
}

/// Rounds to the nearest 1/256 pixel. (`f32::round` is a libm call on
/// baseline x86-64; this is two instructions.)
fn snap(x: f32) -> i64 {
    let s = x * SUBPIXEL as f32;
    (s + 0.5f32.copysign(s)) as i64
}

/// Twice the signed area of (a, b, p); positive when the three turn
/// clockwise on screen (y down).
fn orient(ax: i64, ay: i64, bx: i64, by: i64, px: i64, py: i64) -> i64 {
    (bx - ax) * (py - ay) - (by - ay) * (px - ax)
}

/// Top-left rule for clockwise-on-screen triangles: a top edge is
/// horizontal going right, a left edge goes up.
fn is_top_left(ax: i64, ay: i64, bx: i64, by: i64) -> bool {
    let (dx, dy) = (bx - ax, by - ay);
    dy < 0 || (dy == 0 && dx > 0)
}

/// First pixel index whose centre is at or after the snapped coordinate.
fn first_pixel(coord: i64) -> i64 {
    -(-(coord - SUBPIXEL / 2)).div_euclid(SUBPIXEL)
}

/// Last pixel index whose centre is at or before the snapped coordinate.
fn last_pixel(coord: i64) -> i64 {
    (coord - SUBPIXEL / 2).div_euclid(SUBPIXEL)
}

fn setup_triangles(
    view: &View,
    mesh: &Mesh,
    triangle: u32,
    indices: [u32; 3],
    out: &mut Vec<ScreenTriangle>,
) {
    let corners = indices.map(|i| mesh.vertices[i as usize].p);
    let clips = corners.map(|p| view.clip(p));
    if clips.iter().any(|c| !c.is_finite()) {
        return;
    }
    // Entirely outside one plane: nothing to draw.
    if (0..PLANES).any(|plane| {
        clips
            .iter()
            .all(|c| plane_distance(plane, *c, view.near) < 0.0)
    }) {
        return;
    }
    let identity = [Vec3::X, Vec3::Y, Vec3::Z];
    let mut poly = Polygon {
        vertices: [ClipVertex {
            clip: Vec3::ZERO,
            bary: Vec3::ZERO,
        }; MAX_POLY],
        len: 0,
    };
    for k in 0..3 {
        poly.push(ClipVertex {
            clip: clips[k],
            bary: identity[k],
        });
    }
    let clipped = (0..PLANES).any(|plane| {
        clips
            .iter()
            .any(|c| plane_distance(plane, *c, view.near) < 0.0)
    });
    let poly = if clipped {
        clip_polygon(poly, view.near)
    } else {
        poly
    };
    if poly.len < 3 {
        return;
    }
    let mut snapped = [(0i64, 0i64, 0.0f32); MAX_POLY];
    for (out, v) in snapped.iter_mut().zip(&poly.vertices[..poly.len]) {
        let s = view.screen(v.clip);
        *out = (snap(s.x), snap(s.y), 1.0 / v.clip.z);
    }
    // A fan: its inner edges are shared exactly, so the fill rule keeps them
    // crack-free too.
    for k in 1..poly.len - 1 {
        let mut ids = [0, k, k + 1];
        let [a, b, c] = ids.map(|i| snapped[i]);
        let mut area = orient(a.0, a.1, b.0, b.1, c.0, c.1);
        if area == 0 {
            continue;
        }
        if area < 0 {
            ids.swap(1, 2);
            area = -area;
        }
        let x = ids.map(|i| snapped[i].0 as i32);
        let y = ids.map(|i| snapped[i].1 as i32);
        let lo = |c: [i32; 3]| i64::from(c[0].min(c[1]).min(c[2]));
        let hi = |c: [i32; 3]| i64::from(c[0].max(c[1]).max(c[2]));
        let px0 = first_pixel(lo(x)).max(0);
        let px1 = last_pixel(hi(x)).min(view.width as i64 - 1);
        let py0 = first_pixel(lo(y)).max(0);
        let py1 = last_pixel(hi(y)).min(view.height as i64 - 1);
        if px0 > px1 || py0 > py1 {
            continue;
        }
        out.push(ScreenTriangle {
            triangle,
            x,
            y,
            area,
            inv_w: ids.map(|i| snapped[i].2),
            corners: if clipped {
                Corners::Clipped(Box::new(ids.map(|i| poly.vertices[i].bary)))
            } else {
                Corners::Original {
                    swapped: ids[1] == 2,
                }
            },
            x0: px0 as u32,
            x1: px1 as u32,
            y0: py0 as u32,
            y1: py1 as u32,
        });
    }
}

/// The nearest triangle per pixel, with the pixel's barycentric coordinates
/// in it (before shading).
#[derive(Clone, Debug, PartialEq)]
pub struct Visibility {
    pub width: u32,
    pub height: u32,
    /// View depth per pixel, `f32::INFINITY` where nothing was drawn.
    pub depth: Vec<f32>,
    hits: Vec<Hit>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Hit {
    triangle: u32,
    bary: [f32; 3],
}

const NO_TRIANGLE: u32 = u32::MAX;

impl Visibility {
    /// The triangle covering pixel `index` (row-major) and the barycentric
    /// coordinates of the pixel centre in it.
    pub fn hit(&self, index: usize) -> Option<(u32, [f32; 3])> {
        self.hits
            .get(index)
            .filter(|h| h.triangle != NO_TRIANGLE)
            .map(|h| (h.triangle, h.bary))
    }

    /// The surface sample at pixel `index`: `mesh`'s vertex attributes
    /// interpolated (position, unit normal, tangents, uv).
    pub fn sample(&self, mesh: &Mesh, index: usize) -> Option<SurfaceSample> {
        let (triangle, [b0, b1, b2]) = self.hit(index)?;
        let [i0, i1, i2] = *mesh.triangles.get(triangle as usize)?;
        let (a, b, c) = (
            mesh.vertices.get(i0 as usize)?,
            mesh.vertices.get(i1 as usize)?,
            mesh.vertices.get(i2 as usize)?,
        );
        let n = (a.n * b0 + b.n * b1 + c.n * b2).normalize_or_zero();
        Some(SurfaceSample {
            p: a.p * b0 + b.p * b1 + c.p * b2,
            n: if n == Vec3::ZERO { a.n } else { n },
            dpdu: a.dpdu * b0 + b.dpdu * b1 + c.dpdu * b2,
            dpdv: a.dpdv * b0 + b.dpdv * b1 + c.dpdv * b2,
            uv: a.uv * b0 + b.uv * b1 + c.uv * b2,
        })
    }

    /// The number of covered pixels.
    pub fn covered(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }
}

/// Rasterises `mesh` seen by `camera` into a `size` (width, height) image.
pub fn rasterize(
    mesh: &Mesh,
    camera: &CameraSpec,
    size: (u32, u32),
) -> Result<Visibility, RasterError> {
    let view = View::new(camera, size)?;
    let count = mesh.vertices.len();
    if let Some(i) = mesh
        .triangles
        .iter()
        .flatten()
        .find(|&&i| i as usize >= count)
    {
        return Err(RasterError::Mesh(format!(
            "vertex index {i} with {count} vertices"
        )));
    }
    // Triangle ids are u32 with one value reserved for "none".
    if mesh.triangles.len() >= NO_TRIANGLE as usize {
        return Err(RasterError::Mesh("too many triangles".into()));
    }

    const SETUP_CHUNK: usize = 4096;
    // Kept in chunks (no copy into one vector); bins address them by
    // (chunk, index), in triangle order so equal depths resolve the same
    // way every time.
    let screen: Vec<Vec<ScreenTriangle>> = mesh
        .triangles
        .par_chunks(SETUP_CHUNK)
        .enumerate()
        .map(|(chunk, triangles)| {
            let mut out = Vec::with_capacity(triangles.len());
            for (k, tri) in triangles.iter().enumerate() {
                let index = (chunk * SETUP_CHUNK + k) as u32;
                setup_triangles(&view, mesh, index, *tri, &mut out);
            }
            out
        })
        .collect();

    let (width, height) = (size.0 as usize, size.1 as usize);
    let bands = height.div_ceil(BAND_ROWS);
    let mut bins: Vec<Vec<(u32, u32)>> = vec![Vec::new(); bands];
    for (c, chunk) in screen.iter().enumerate() {
        for (k, t) in chunk.iter().enumerate() {
            for bin in &mut bins[t.y0 as usize / BAND_ROWS..=t.y1 as usize / BAND_ROWS] {
                bin.push((c as u32, k as u32));
            }
        }
    }

    let mut depth = vec![f32::INFINITY; width * height];
    let mut hits = vec![
        Hit {
            triangle: NO_TRIANGLE,
            bary: [0.0; 3],
        };
        width * height
    ];
    depth
        .par_chunks_mut(BAND_ROWS * width)
        .zip(hits.par_chunks_mut(BAND_ROWS * width))
        .zip(bins.par_iter())
        .enumerate()
        .for_each(|(band, ((depth, hits), bin))| {
            let first_row = band * BAND_ROWS;
            let rows = depth.len() / width;
            for &(c, k) in bin {
                let t = &screen[c as usize][k as usize];
                let y0 = (t.y0 as usize).max(first_row);
                let y1 = (t.y1 as usize).min(first_row + rows - 1);
                for row in y0..=y1 {
                    let line = (row - first_row) * width;
                    scan_row(
                        t,
                        row,
                        &mut depth[line..line + width],
                        &mut hits[line..line + width],
                    );
                }
            }
        });
    Ok(Visibility {
        width: size.0,
        height: size.1,
        depth,
        hits,
    })
}

/// Scan-converts one row of a triangle into the row's depth and hit buffers.
fn scan_row(t: &ScreenTriangle, row: usize, depth: &mut [f32], hits: &mut [Hit]) {
    let [x0, x1, x2] = t.x.map(i64::from);
    let [y0, y1, y2] = t.y.map(i64::from);
    let py = row as i64 * SUBPIXEL + SUBPIXEL / 2;
    let px = t.x0 as i64 * SUBPIXEL + SUBPIXEL / 2;
    // Edge k is opposite vertex k; its function is vertex k's weight.
    let edges = [(x1, y1, x2, y2), (x2, y2, x0, y0), (x0, y0, x1, y1)];
    let mut e = edges.map(|(ax, ay, bx, by)| orient(ax, ay, bx, by, px, py));
    let step = edges.map(|(_, ay, _, by)| -(by - ay) * SUBPIXEL);
    let top_left = edges.map(|(ax, ay, bx, by)| is_top_left(ax, ay, bx, by));
    let inv_area = 1.0 / t.area as f64;
    for column in t.x0 as usize..=t.x1 as usize {
        let inside = (0..3).all(|k| e[k] > 0 || (e[k] == 0 && top_left[k]));
        if inside {
            let l = e.map(|x| (x as f64 * inv_area) as f32);
            let q = l[0] * t.inv_w[0] + l[1] * t.inv_w[1] + l[2] * t.inv_w[2];
            let z = 1.0 / q;
            if z < depth[column] {
                depth[column] = z;
                let w = [
                    l[0] * t.inv_w[0] * z,
                    l[1] * t.inv_w[1] * z,
                    l[2] * t.inv_w[2] * z,
                ];
                hits[column] = Hit {
                    triangle: t.triangle,
                    bary: t.corners.original(w),
                };
            }
        }
        for k in 0..3 {
            e[k] += step[k];
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn vertex(p: Vec3) -> SurfaceSample {
        SurfaceSample {
            p,
            n: Vec3::Z,
            dpdu: Vec3::X,
            dpdv: Vec3::Y,
            uv: Vec2::new(p.x, p.y),
        }
    }

    fn camera() -> CameraSpec {
        CameraSpec {
            eye: Vec3::new(0.0, 0.0, 4.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_degrees: 40.0,
        }
    }

    /// Counts, per pixel, how many triangles cover it (no z-test).
    fn coverage_counts(mesh: &Mesh, size: (u32, u32)) -> Vec<u32> {
        let view = View::new(&camera(), size).unwrap();
        let mut screen = Vec::new();
        for (k, tri) in mesh.triangles.iter().enumerate() {
            setup_triangles(&view, mesh, k as u32, *tri, &mut screen);
        }
        let (w, h) = (size.0 as usize, size.1 as usize);
        let mut counts = vec![0u32; w * h];
        for t in &screen {
            for row in t.y0 as usize..=t.y1 as usize {
                let mut depth = vec![f32::INFINITY; w];
                let mut hits = vec![
                    Hit {
                        triangle: NO_TRIANGLE,
                        bary: [0.0; 3]
                    };
                    w
                ];
                scan_row(t, row, &mut depth, &mut hits);
                for (x, d) in depth.iter().enumerate() {
                    if d.is_finite() {
                        counts[row * w + x] += 1;
                    }
                }
            }
        }
        counts
    }

    #[test]
    fn a_fan_covers_every_pixel_once() {
        // A disc as a 37-triangle fan with vertices off the pixel grid: the
        // shared edges must neither crack nor double-count.
        let mut vertices = vec![vertex(Vec3::new(0.013, -0.007, 0.0))];
        let spokes = 37;
        for k in 0..spokes {
            let a = k as f32 / spokes as f32 * std::f32::consts::TAU + 0.1;
            vertices.push(vertex(Vec3::new(a.cos(), a.sin(), 0.0)));
        }
        let triangles = (0..spokes)
            .map(|k| [0, 1 + k, 1 + (k + 1) % spokes])
            .collect();
        let mesh = Mesh {
            vertices,
            triangles,
        };
        let counts = coverage_counts(&mesh, (97, 83));
        assert!(counts.iter().all(|&c| c <= 1), "a pixel was drawn twice");
        // The disc's interior has no holes: scan the middle row.
        let w = 97;
        let row = &counts[41 * w..42 * w];
        let first = row.iter().position(|&c| c == 1).unwrap();
        let last = row.iter().rposition(|&c| c == 1).unwrap();
        assert!(row[first..=last].iter().all(|&c| c == 1));
        assert!(last - first > 30);
    }

    #[test]
    fn pixel_centres_on_shared_edges_belong_to_one_triangle() {
        // A grid of quads whose edges pass exactly through pixel centres.
        let camera = camera();
        let size = (64u32, 64u32);
        let view = View::new(&camera, size).unwrap();
        // Unproject pixel (x, y) centre to the z = 0 plane.
        let tan_half = (camera.fov_y_degrees.to_radians() * 0.5).tan();
        let to_world = |sx: f32, sy: f32| {
            let nx = sx / 32.0 - 1.0;
            let ny = 1.0 - sy / 32.0;
            Vec3::new(nx * tan_half * 4.0, ny * tan_half * 4.0, 0.0)
        };
        let mut vertices = Vec::new();
        let grid = 5;
        for j in 0..=grid {
            for i in 0..=grid {
                vertices.push(vertex(to_world(
                    8.5 + 10.0 * i as f32,
                    8.5 + 10.0 * j as f32,
                )));
            }
        }
        let mut triangles = Vec::new();
        let id = |i: u32, j: u32| j * (grid + 1) + i;
        for j in 0..grid {
            for i in 0..grid {
                triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let mesh = Mesh {
            vertices,
            triangles,
        };
        let projected = view.project(mesh.vertices[7].p).unwrap();
        assert!((projected - Vec2::new(18.5, 18.5)).length() < 1e-3);
        let counts = coverage_counts(&mesh, size);
        assert!(counts.iter().all(|&c| c <= 1));
        // Rows and columns 8..58 (half-open: the top-left rule keeps the
        // top and left borders and drops the bottom and right ones).
        let covered = counts.iter().filter(|&&c| c == 1).count();
        assert_eq!(covered, 50 * 50);
        assert_eq!(counts[8 * 64 + 8], 1);
        assert_eq!(counts[58 * 64 + 58], 0);
    }

    #[test]
    fn pixel_rounding_helpers() {
        assert_eq!(first_pixel(128), 0);
        assert_eq!(first_pixel(129), 1);
        assert_eq!(first_pixel(-300), -1);
        assert_eq!(last_pixel(127), -1);
        assert_eq!(last_pixel(128), 0);
        assert_eq!(last_pixel(383), 0);
        assert_eq!(last_pixel(384), 1);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let mesh = Mesh {
            vertices: vec![vertex(Vec3::ZERO)],
            triangles: vec![[0, 0, 1]],
        };
        assert!(matches!(
            rasterize(&mesh, &camera(), (8, 8)),
            Err(RasterError::Mesh(_))
        ));
        let empty = Mesh::default();
        assert!(rasterize(&empty, &camera(), (0, 8)).is_err());
        assert!(rasterize(&empty, &camera(), (MAX_SIDE + 1, 1)).is_err());
        let mut bad = camera();
        bad.up = Vec3::Z;
        assert!(rasterize(&empty, &bad, (8, 8)).is_err());
        bad = camera();
        bad.fov_y_degrees = 0.0;
        assert!(rasterize(&empty, &bad, (8, 8)).is_err());
        assert_eq!(rasterize(&empty, &camera(), (8, 8)).unwrap().covered(), 0);
    }
}
