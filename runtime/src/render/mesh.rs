//! UV-mapped triangle meshes from OBJ files, as a [`Surface`].
//!
//! Loading (tobj, faces triangulated) requires texture coordinates: the
//! shader is a function of (u, v), so a mesh without them has nothing to
//! evaluate it on and is refused with [`MeshError::NoUvs`]. Normals come
//! from the file, or else from area-weighted face normals accumulated per
//! *position* (so UV seams do not crease the shading).
//!
//! Tangent frames come from MikkTSpace (the `mikktspace` crate). Besides the
//! unit tangent and bitangent directions it reports, per vertex, `fMagS` and
//! `fMagT`: the angle-weighted average over the vertex's triangles of
//! |∂P/∂s| and |∂P/∂t|, each computed from that triangle's UV Jacobian
//! (|vOs| / |2·UV area| in MikkTSpace's notation). So
//! `dpdu = tangent · fMagS` and `dpdv = bitangent · fMagT` are ∂P/∂u and
//! ∂P/∂v of the mesh's own parameterisation, projected onto the vertex's
//! tangent plane: a unit quad mapped to [0, 1]² gets dpdu = (1,0,0) and
//! dpdv = (0,1,0), and scaling the mesh by 2 doubles both. The bitangent is
//! MikkTSpace's own ∂P/∂t direction (not n × t), so sheared mappings keep
//! their shear and mirrored ones their handedness.
//!
//! [`Surface::intersect`] walks a bounding volume hierarchy (binned SAH,
//! built here) with Möller–Trumbore triangle tests and interpolates the
//! vertex attributes with the hit's barycentric coordinates.
//! [`Surface::tessellate`] returns the mesh split uniformly by edge midpoints
//! until it has about the requested number of vertices, so displacement has
//! enough of them.

use std::collections::HashMap;
use std::fmt;
use std::io::BufRead;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::surface::{Mesh, Surface, SurfaceSample};

/// Everything that can go wrong loading a mesh.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MeshError {
    /// The OBJ file could not be read or parsed.
    Obj(String),
    /// A model has faces without texture coordinates.
    NoUvs(String),
    /// The mesh has no triangles, or invalid numbers.
    Invalid(String),
    /// MikkTSpace could not build tangent frames.
    Tangents(String),
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::Obj(m) => write!(f, "cannot load mesh: {m}"),
            MeshError::NoUvs(m) => write!(f, "mesh has no texture coordinates: {m}"),
            MeshError::Invalid(m) => write!(f, "invalid mesh: {m}"),
            MeshError::Tangents(m) => write!(f, "cannot build tangent frames: {m}"),
        }
    }
}

impl std::error::Error for MeshError {}

/// The largest OBJ file read (about four million triangles).
pub const MAX_OBJ_BYTES: u64 = 256 << 20;

/// Subdivision stops before the mesh would exceed this many triangles.
pub const MAX_SUBDIVIDED_TRIANGLES: usize = 1 << 21;

/// A UV-mapped triangle mesh with per-vertex tangent frames and a BVH.
#[derive(Clone, Debug)]
pub struct MeshSurface {
    mesh: Mesh,
    bvh: Bvh,
    bounds: (Vec3, Vec3),
}

fn load_options() -> tobj::LoadOptions {
    tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    }
}

impl MeshSurface {
    /// Loads an OBJ file (materials are ignored) of at most
    /// [`MAX_OBJ_BYTES`].
    pub fn from_obj_path(path: &Path) -> Result<MeshSurface, MeshError> {
        use std::io::Read;
        let name = path.display().to_string();
        let file = std::fs::File::open(path).map_err(|e| MeshError::Obj(format!("{name}: {e}")))?;
        // Bounded, so a device or an endless pipe (`--mesh /dev/zero`, which
        // took 8 GB before aborting) is refused instead of read forever.
        let mut bytes = Vec::new();
        file.take(MAX_OBJ_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| MeshError::Obj(format!("{name}: {e}")))?;
        if bytes.len() as u64 > MAX_OBJ_BYTES {
            return Err(MeshError::Obj(format!(
                "{name}: larger than {} MiB, the most an OBJ mesh may be",
                MAX_OBJ_BYTES >> 20
            )));
        }
        Self::from_obj_reader(&mut std::io::Cursor::new(bytes), &name)
    }

    /// Loads OBJ text from a reader; `name` labels errors. `mtllib` lines are
    /// ignored.
    pub fn from_obj_reader(
        reader: &mut impl BufRead,
        name: &str,
    ) -> Result<MeshSurface, MeshError> {
        let (models, _materials) = tobj::load_obj_buf(reader, &load_options(), |_| {
            Ok((Vec::new(), HashMap::new()))
        })
        .map_err(|e| MeshError::Obj(format!("{name}: {e}")))?;
        Self::from_models(&models, name)
    }

    fn from_models(models: &[tobj::Model], name: &str) -> Result<MeshSurface, MeshError> {
        let mut positions = Vec::new();
        let mut uvs = Vec::new();
        let mut normals = Vec::new();
        let mut corners: Vec<Corner> = Vec::new();
        let mut all_have_normals = true;
        for model in models {
            let m = &model.mesh;
            if m.indices.is_empty() {
                continue;
            }
            // tobj names objects without an `o` line "unnamed_object".
            let label = if model.name.is_empty() || model.name == "unnamed_object" {
                name.to_string()
            } else {
                format!("{name} (object `{}`)", model.name)
            };
            if m.texcoords.is_empty() || m.texcoord_indices.len() != m.indices.len() {
                return Err(MeshError::NoUvs(format!(
                    "{label}: faces need `vt` coordinates (`f v/vt` or `f v/vt/vn`); \
                     the shader is evaluated at each point's (u, v)"
                )));
            }
            let has_normals = !m.normals.is_empty() && m.normal_indices.len() == m.indices.len();
            all_have_normals &= has_normals;
            let (p0, t0, n0) = (
                positions.len() as u32,
                uvs.len() as u32,
                normals.len() as u32,
            );
            positions.extend(
                m.positions
                    .chunks_exact(3)
                    .map(|c| Vec3::new(c[0], c[1], c[2])),
            );
            uvs.extend(m.texcoords.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])));
            normals.extend(
                m.normals
                    .chunks_exact(3)
                    .map(|c| Vec3::new(c[0], c[1], c[2])),
            );
            for k in 0..m.indices.len() {
                corners.push(Corner {
                    position: p0 + m.indices[k],
                    uv: t0 + m.texcoord_indices[k],
                    normal: has_normals.then(|| n0 + m.normal_indices[k]),
                });
            }
        }
        let normals = if all_have_normals {
            Some(normals)
        } else {
            None
        };
        Self::from_corners(&positions, &uvs, normals.as_deref(), &corners).map_err(|e| match e {
            MeshError::Invalid(m) => MeshError::Invalid(format!("{name}: {m}")),
            MeshError::Tangents(m) => MeshError::Tangents(format!("{name}: {m}")),
            other => other,
        })
    }

    /// Builds a mesh from indexed triangles: `triangles` index `positions`
    /// and `uvs` alike (one vertex per index), `normals` optional.
    pub fn from_triangles(
        positions: &[Vec3],
        uvs: &[Vec2],
        normals: Option<&[Vec3]>,
        triangles: &[[u32; 3]],
    ) -> Result<MeshSurface, MeshError> {
        let corners: Vec<Corner> = triangles
            .iter()
            .flatten()
            .map(|&i| Corner {
                position: i,
                uv: i,
                normal: normals.map(|_| i),
            })
            .collect();
        Self::from_corners(positions, uvs, normals, &corners)
    }

    /// Triangle corners (three per triangle) with separate position, uv and
    /// normal indices, as OBJ has them.
    fn from_corners(
        positions: &[Vec3],
        uvs: &[Vec2],
        normals: Option<&[Vec3]>,
        corners: &[Corner],
    ) -> Result<MeshSurface, MeshError> {
        if corners.len() < 3 {
            return Err(MeshError::Invalid("no triangles".into()));
        }
        let finite = |ok: bool, what: &str| {
            if ok {
                Ok(())
            } else {
                Err(MeshError::Invalid(format!("non-finite {what}")))
            }
        };
        finite(positions.iter().all(|p| p.is_finite()), "position")?;
        finite(uvs.iter().all(|t| t.is_finite()), "texture coordinate")?;
        finite(
            normals.is_none_or(|n| n.iter().all(|x| x.is_finite())),
            "normal",
        )?;
        let out_of_range = |index: u32, len: usize, what: &str| {
            if (index as usize) < len {
                Ok(())
            } else {
                Err(MeshError::Invalid(format!(
                    "{what} index {index} out of range ({len} given)"
                )))
            }
        };
        for c in corners {
            out_of_range(c.position, positions.len(), "position")?;
            out_of_range(c.uv, uvs.len(), "texture coordinate")?;
            if let (Some(i), Some(n)) = (c.normal, normals) {
                out_of_range(i, n.len(), "normal")?;
            }
        }
        let triangle_count = corners.len() / 3;
        let corners = &corners[..triangle_count * 3];

        // Smooth normals per position when the file has none.
        let normal_of = |c: &Corner, computed: &[Vec3]| -> Vec3 {
            match (c.normal, normals) {
                (Some(i), Some(n)) => n[i as usize].normalize_or_zero(),
                _ => computed[c.position as usize],
            }
        };
        let computed_normals = if normals.is_some() {
            Vec::new()
        } else {
            let mut sums = vec![Vec3::ZERO; positions.len()];
            for tri in corners.chunks_exact(3) {
                let [a, b, c] = [0, 1, 2].map(|k| positions[tri[k].position as usize]);
                let face = (b - a).cross(c - a);
                for corner in tri {
                    sums[corner.position as usize] += face;
                }
            }
            sums.into_iter().map(Vec3::normalize_or_zero).collect()
        };

        // One vertex per distinct (position, uv, normal) triple.
        let mut vertex_of: HashMap<Corner, u32> = HashMap::new();
        let mut vertices: Vec<SurfaceSample> = Vec::new();
        let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(triangle_count);
        for tri in corners.chunks_exact(3) {
            let mut ids = [0u32; 3];
            for (k, corner) in tri.iter().enumerate() {
                let next = vertices.len() as u32;
                let id = *vertex_of.entry(*corner).or_insert(next);
                if id == next {
                    vertices.push(SurfaceSample {
                        p: positions[corner.position as usize],
                        n: normal_of(corner, &computed_normals),
                        dpdu: Vec3::ZERO,
                        dpdv: Vec3::ZERO,
                        uv: uvs[corner.uv as usize],
                    });
                }
                ids[k] = id;
            }
            triangles.push(ids);
        }
        let mut mesh = Mesh {
            vertices,
            triangles,
        };
        tangent_frames(&mut mesh)?;
        Ok(Self::from_mesh(mesh))
    }

    /// Wraps a mesh whose vertices already carry their frames.
    fn from_mesh(mesh: Mesh) -> MeshSurface {
        let bvh = Bvh::build(&mesh);
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for v in &mesh.vertices {
            lo = lo.min(v.p);
            hi = hi.max(v.p);
        }
        MeshSurface {
            mesh,
            bvh,
            bounds: (lo, hi),
        }
    }

    /// The mesh at its own resolution.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
}

/// One triangle corner's indices into the OBJ's separate arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Corner {
    position: u32,
    uv: u32,
    normal: Option<u32>,
}

/// MikkTSpace's view of the mesh; it reports a frame per triangle corner,
/// which is averaged into the corner's vertex.
struct TangentInput<'a> {
    mesh: &'a Mesh,
    /// The triangles MikkTSpace sees: those without coincident corners.
    /// It handles the others with a scan over all corners each (quadratic
    /// for a sphere's pole fans), and they have no tangent plane anyway.
    faces: Vec<[u32; 3]>,
    dpdu: Vec<Vec3>,
    dpdv: Vec<Vec3>,
    reports: Vec<u32>,
}

impl mikktspace::Geometry for TangentInput<'_> {
    fn num_faces(&self) -> usize {
        self.faces.len()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.vertex(face, vert).p.to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.vertex(face, vert).n.to_array()
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.vertex(face, vert).uv.to_array()
    }

    fn set_tangent(
        &mut self,
        tangent: [f32; 3],
        bi_tangent: [f32; 3],
        f_mag_s: f32,
        f_mag_t: f32,
        _bi_tangent_preserves_orientation: bool,
        face: usize,
        vert: usize,
    ) {
        let Some(&index) = self.faces.get(face).and_then(|t| t.get(vert)) else {
            return;
        };
        let i = index as usize;
        self.dpdu[i] += Vec3::from_array(tangent) * f_mag_s;
        self.dpdv[i] += Vec3::from_array(bi_tangent) * f_mag_t;
        self.reports[i] += 1;
    }
}

impl TangentInput<'_> {
    fn vertex(&self, face: usize, vert: usize) -> SurfaceSample {
        self.faces
            .get(face)
            .and_then(|t| t.get(vert))
            .and_then(|&i| self.mesh.vertices.get(i as usize))
            .copied()
            .unwrap_or(SurfaceSample {
                p: Vec3::ZERO,
                n: Vec3::Z,
                dpdu: Vec3::ZERO,
                dpdv: Vec3::ZERO,
                uv: Vec2::ZERO,
            })
    }
}

/// Fills every vertex's `dpdu`/`dpdv` from MikkTSpace.
fn tangent_frames(mesh: &mut Mesh) -> Result<(), MeshError> {
    let count = mesh.vertices.len();
    let faces: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize].p);
            a != b && b != c && a != c
        })
        .copied()
        .collect();
    if faces.is_empty() {
        return Err(MeshError::Invalid(
            "every triangle is degenerate (coincident corners)".into(),
        ));
    }
    let mut input = TangentInput {
        mesh,
        faces,
        dpdu: vec![Vec3::ZERO; count],
        dpdv: vec![Vec3::ZERO; count],
        reports: vec![0; count],
    };
    if !mikktspace::generate_tangents(&mut input) {
        return Err(MeshError::Tangents(
            "MikkTSpace rejected the mesh (no usable triangles)".into(),
        ));
    }
    let TangentInput {
        dpdu,
        dpdv,
        reports,
        ..
    } = input;
    for (i, vertex) in mesh.vertices.iter_mut().enumerate() {
        let k = reports[i].max(1) as f32;
        let (du, dv) = (dpdu[i] / k, dpdv[i] / k);
        if du.length_squared() > 0.0
            && dv.length_squared() > 0.0
            && du.is_finite()
            && dv.is_finite()
        {
            vertex.dpdu = du;
            vertex.dpdv = dv;
        } else {
            // Degenerate UVs here (zero UV area): any unit frame in the
            // tangent plane keeps bump normals finite.
            let n = if vertex.n == Vec3::ZERO {
                Vec3::Z
            } else {
                vertex.n
            };
            let t = n.any_orthonormal_vector();
            vertex.dpdu = t;
            vertex.dpdv = n.cross(t);
        }
    }
    Ok(())
}

impl Surface for MeshSurface {
    fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, SurfaceSample)> {
        let (t, triangle, b1, b2) = self.bvh.intersect(origin, dir, t_min, t_max)?;
        let [i0, i1, i2] = *self.mesh.triangles.get(triangle as usize)?;
        let v = &self.mesh.vertices;
        let (a, b, c) = (
            v.get(i0 as usize)?,
            v.get(i1 as usize)?,
            v.get(i2 as usize)?,
        );
        let b0 = 1.0 - b1 - b2;
        let n = (a.n * b0 + b.n * b1 + c.n * b2).normalize_or_zero();
        Some((
            t,
            SurfaceSample {
                p: a.p * b0 + b.p * b1 + c.p * b2,
                n: if n == Vec3::ZERO { a.n } else { n },
                dpdu: a.dpdu * b0 + b.dpdu * b1 + c.dpdu * b2,
                dpdv: a.dpdv * b0 + b.dpdv * b1 + c.dpdv * b2,
                uv: a.uv * b0 + b.uv * b1 + c.uv * b2,
            },
        ))
    }

    fn tessellate(&self, resolution: u32) -> Mesh {
        let target = 2 * (resolution as usize).pow(2);
        let mut mesh = self.mesh.clone();
        while mesh.triangles.len() < target && mesh.triangles.len() * 4 <= MAX_SUBDIVIDED_TRIANGLES
        {
            mesh = subdivide(&mesh);
        }
        mesh
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }
}

/// Splits every triangle into four at its edge midpoints. Shared edges get
/// one midpoint, so the result stays watertight wherever the input was;
/// midpoints interpolate every attribute linearly (normal renormalised).
pub fn subdivide(mesh: &Mesh) -> Mesh {
    let mut vertices = mesh.vertices.clone();
    let mut midpoint_of: HashMap<(u32, u32), u32> = HashMap::new();
    let mut midpoint = |a: u32, b: u32, vertices: &mut Vec<SurfaceSample>| -> u32 {
        let key = (a.min(b), a.max(b));
        *midpoint_of.entry(key).or_insert_with(|| {
            let (x, y) = (vertices[a as usize], vertices[b as usize]);
            let n = (x.n + y.n).normalize_or_zero();
            vertices.push(SurfaceSample {
                p: (x.p + y.p) * 0.5,
                n: if n == Vec3::ZERO { x.n } else { n },
                dpdu: (x.dpdu + y.dpdu) * 0.5,
                dpdv: (x.dpdv + y.dpdv) * 0.5,
                uv: (x.uv + y.uv) * 0.5,
            });
            vertices.len() as u32 - 1
        })
    };
    let mut triangles = Vec::with_capacity(mesh.triangles.len() * 4);
    for &[a, b, c] in &mesh.triangles {
        if [a, b, c].iter().any(|&i| i as usize >= mesh.vertices.len()) {
            continue;
        }
        let ab = midpoint(a, b, &mut vertices);
        let bc = midpoint(b, c, &mut vertices);
        let ca = midpoint(c, a, &mut vertices);
        triangles.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    Mesh {
        vertices,
        triangles,
    }
}

/// A BVH node: a leaf when `count > 0` (triangles `first..first+count` of
/// the BVH's order), else an inner node whose children are `first` and
/// `first + 1`.
#[derive(Clone, Copy, Debug)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    first: u32,
    count: u32,
}

/// A triangle prepared for Möller–Trumbore.
#[derive(Clone, Copy, Debug)]
struct Prepared {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
    triangle: u32,
}

/// Bounding volume hierarchy over a mesh's triangles.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    triangles: Vec<Prepared>,
}

const SAH_BINS: usize = 16;
const MAX_LEAF: usize = 4;
/// Relative cost of a triangle test against a box test.
const TRIANGLE_COST: f32 = 2.0;

fn surface_area(lo: Vec3, hi: Vec3) -> f32 {
    let d = (hi - lo).max(Vec3::ZERO);
    2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
}

impl Bvh {
    /// Builds with binned SAH splits on triangle centroids.
    pub fn build(mesh: &Mesh) -> Bvh {
        let mut items: Vec<(Prepared, Vec3, Vec3, Vec3)> = mesh
            .triangles
            .iter()
            .enumerate()
            .filter_map(|(k, tri)| {
                let [a, b, c] = tri.map(|i| mesh.vertices.get(i as usize).map(|s| s.p));
                let (a, b, c) = (a?, b?, c?);
                let lo = a.min(b).min(c);
                let hi = a.max(b).max(c);
                Some((
                    Prepared {
                        v0: a,
                        e1: b - a,
                        e2: c - a,
                        triangle: k as u32,
                    },
                    lo,
                    hi,
                    (lo + hi) * 0.5,
                ))
            })
            .collect();
        if items.is_empty() {
            return Bvh::default();
        }
        let mut nodes = vec![Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            first: 0,
            count: 0,
        }];
        // (node index, start, end) still to be split; an explicit stack, so
        // a degenerate distribution cannot overflow the call stack.
        let mut work = vec![(0usize, 0usize, items.len())];
        while let Some((node, start, end)) = work.pop() {
            let slice = &mut items[start..end];
            let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            let (mut clo, mut chi) = (lo, hi);
            for (_, tlo, thi, c) in slice.iter() {
                lo = lo.min(*tlo);
                hi = hi.max(*thi);
                clo = clo.min(*c);
                chi = chi.max(*c);
            }
            nodes[node].lo = lo;
            nodes[node].hi = hi;
            let leaf = |nodes: &mut Vec<Node>| {
                nodes[node].first = start as u32;
                nodes[node].count = (end - start) as u32;
            };
            let count = end - start;
            if count <= MAX_LEAF {
                leaf(&mut nodes);
                continue;
            }
            let extent = chi - clo;
            let axis = if extent.x >= extent.y && extent.x >= extent.z {
                0
            } else if extent.y >= extent.z {
                1
            } else {
                2
            };
            let (a_lo, a_extent) = (clo[axis], extent[axis]);
            if a_extent.is_nan() || a_extent <= 0.0 {
                leaf(&mut nodes);
                continue;
            }
            let bin_of = |c: Vec3| -> usize {
                (((c[axis] - a_lo) / a_extent * SAH_BINS as f32) as usize).min(SAH_BINS - 1)
            };
            let mut bins = [(
                0usize,
                Vec3::splat(f32::INFINITY),
                Vec3::splat(f32::NEG_INFINITY),
            ); SAH_BINS];
            for (_, tlo, thi, c) in slice.iter() {
                let b = &mut bins[bin_of(*c)];
                b.0 += 1;
                b.1 = b.1.min(*tlo);
                b.2 = b.2.max(*thi);
            }
            // Sweep: cost of splitting after bin k.
            let mut best = (f32::INFINITY, 0usize);
            let mut left_area = [0.0f32; SAH_BINS];
            let mut left_count = [0usize; SAH_BINS];
            let (mut l_lo, mut l_hi, mut l_n) = (
                Vec3::splat(f32::INFINITY),
                Vec3::splat(f32::NEG_INFINITY),
                0,
            );
            for k in 0..SAH_BINS {
                l_lo = l_lo.min(bins[k].1);
                l_hi = l_hi.max(bins[k].2);
                l_n += bins[k].0;
                left_area[k] = surface_area(l_lo, l_hi);
                left_count[k] = l_n;
            }
            let (mut r_lo, mut r_hi, mut r_n) = (
                Vec3::splat(f32::INFINITY),
                Vec3::splat(f32::NEG_INFINITY),
                0,
            );
            for k in (1..SAH_BINS).rev() {
                r_lo = r_lo.min(bins[k].1);
                r_hi = r_hi.max(bins[k].2);
                r_n += bins[k].0;
                let left = left_count[k - 1];
                if left == 0 || r_n == 0 {
                    continue;
                }
                let cost = left_area[k - 1] * left as f32 + surface_area(r_lo, r_hi) * r_n as f32;
                if cost < best.0 {
                    best = (cost, k);
                }
            }
            let parent_area = surface_area(lo, hi).max(f32::MIN_POSITIVE);
            let leaf_cost = count as f32 * TRIANGLE_COST;
            let split_cost = 1.0 + TRIANGLE_COST * best.0 / parent_area;
            if best.0.is_infinite() || (split_cost >= leaf_cost && count <= 4 * MAX_LEAF) {
                leaf(&mut nodes);
                continue;
            }
            let mut mid = 0;
            for k in 0..slice.len() {
                if bin_of(slice[k].3) < best.1 {
                    slice.swap(k, mid);
                    mid += 1;
                }
            }
            let left = nodes.len();
            nodes.push(Node {
                lo: Vec3::ZERO,
                hi: Vec3::ZERO,
                first: 0,
                count: 0,
            });
            nodes.push(nodes[left]);
            nodes[node].first = left as u32;
            work.push((left, start, start + mid));
            work.push((left + 1, start + mid, end));
        }
        Bvh {
            nodes,
            triangles: items.into_iter().map(|(p, ..)| p).collect(),
        }
    }

    /// The nearest hit in `(t_min, t_max)`: (t, triangle index, barycentric
    /// weights of the triangle's second and third vertices).
    pub fn intersect(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, u32, f32, f32)> {
        self.traverse(origin, dir, t_min, t_max, &mut 0)
    }

    /// [`Bvh::intersect`], counting the nodes visited (for tests of the
    /// tree's quality).
    fn traverse(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
        visits: &mut u32,
    ) -> Option<(f32, u32, f32, f32)> {
        if self.nodes.is_empty() || !origin.is_finite() || !dir.is_finite() {
            return None;
        }
        let inv_dir = dir.recip();
        let mut best: Option<(f32, u32, f32, f32)> = None;
        let mut limit = t_max;
        // (node, entry distance): a node whose box is entered beyond the
        // nearest hit so far is skipped without another box test.
        let mut stack: Vec<(u32, f32)> = Vec::with_capacity(64);
        let root = &self.nodes[0];
        if let Some(enter) = slab(root.lo, root.hi, origin, inv_dir, t_min, limit) {
            stack.push((0, enter));
        }
        while let Some((index, enter)) = stack.pop() {
            if enter > limit {
                continue;
            }
            *visits += 1;
            let node = &self.nodes[index as usize];
            if node.count > 0 {
                let first = node.first as usize;
                for tri in &self.triangles[first..first + node.count as usize] {
                    if let Some((t, b1, b2)) = moller_trumbore(tri, origin, dir, t_min, limit) {
                        limit = t;
                        best = Some((t, tri.triangle, b1, b2));
                    }
                }
                continue;
            }
            // Visit the nearer child first (pushed last).
            let (l, r) = (node.first, node.first + 1);
            let tl = slab_node(&self.nodes[l as usize], origin, inv_dir, t_min, limit);
            let tr = slab_node(&self.nodes[r as usize], origin, inv_dir, t_min, limit);
            match (tl, tr) {
                (Some(a), Some(b)) if a <= b => stack.extend([(r, b), (l, a)]),
                (Some(a), Some(b)) => stack.extend([(l, a), (r, b)]),
                (Some(a), None) => stack.push((l, a)),
                (None, Some(b)) => stack.push((r, b)),
                (None, None) => {}
            }
        }
        best
    }
}

fn slab_node(node: &Node, origin: Vec3, inv_dir: Vec3, t_min: f32, t_max: f32) -> Option<f32> {
    slab(node.lo, node.hi, origin, inv_dir, t_min, t_max)
}

/// Ray–box entry distance, if the ray meets the box within `[t_min, t_max]`.
/// `f32::min`/`max` ignore the NaN of 0 · ∞ (a ray in a slab's plane).
fn slab(lo: Vec3, hi: Vec3, origin: Vec3, inv_dir: Vec3, t_min: f32, t_max: f32) -> Option<f32> {
    let a = (lo - origin) * inv_dir;
    let b = (hi - origin) * inv_dir;
    let mut enter = t_min;
    let mut exit = t_max;
    for k in 0..3 {
        enter = enter.max(a[k].min(b[k]));
        exit = exit.min(a[k].max(b[k]));
    }
    (enter <= exit).then_some(enter)
}

/// Möller–Trumbore: (t, b1, b2) with t in (t_min, t_max).
fn moller_trumbore(
    tri: &Prepared,
    origin: Vec3,
    dir: Vec3,
    t_min: f32,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    let p = dir.cross(tri.e2);
    let det = tri.e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - tri.v0;
    let b1 = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let q = s.cross(tri.e1);
    let b2 = dir.dot(q) * inv;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = tri.e2.dot(q) * inv;
    (t > t_min && t < t_max).then_some((t, b1, b2))
}

/// Brute-force nearest hit over every triangle (for tests and checks).
pub fn intersect_brute_force(
    mesh: &Mesh,
    origin: Vec3,
    dir: Vec3,
    t_min: f32,
    t_max: f32,
) -> Option<(f32, u32)> {
    let mut best: Option<(f32, u32)> = None;
    let mut limit = t_max;
    for (k, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| mesh.vertices.get(i as usize).map(|s| s.p));
        let (Some(a), Some(b), Some(c)) = (a, b, c) else {
            continue;
        };
        let prepared = Prepared {
            v0: a,
            e1: b - a,
            e2: c - a,
            triangle: k as u32,
        };
        if let Some((t, ..)) = moller_trumbore(&prepared, origin, dir, t_min, limit) {
            limit = t;
            best = Some((t, k as u32));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn subdivision_shares_midpoints() {
        let quad = MeshSurface::from_triangles(
            &[Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            &[Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            None,
            &[[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let once = subdivide(quad.mesh());
        assert_eq!(once.triangles.len(), 8);
        // 4 corners + 5 edges (the diagonal is shared).
        assert_eq!(once.vertices.len(), 9);
        let twice = subdivide(&once);
        assert_eq!(twice.vertices.len(), 25);
        for v in &twice.vertices {
            assert!((v.p.truncate() - v.uv).length() < 1e-6);
            assert_eq!(v.dpdu, Vec3::X);
        }
    }

    #[test]
    fn tessellate_reaches_the_resolution() {
        let quad = MeshSurface::from_triangles(
            &[Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            &[Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            None,
            &[[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let mesh = quad.tessellate(16);
        assert!(mesh.triangles.len() >= 2 * 16 * 16);
        assert!(mesh.triangles.len() < 8 * 16 * 16);
        assert_eq!(quad.tessellate(1).triangles.len(), 2);
    }

    #[test]
    fn bad_indices_and_numbers_are_errors() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let t = [Vec2::ZERO, Vec2::X, Vec2::Y];
        assert!(matches!(
            MeshSurface::from_triangles(&p, &t, None, &[[0, 1, 3]]),
            Err(MeshError::Invalid(_))
        ));
        assert!(matches!(
            MeshSurface::from_triangles(&p, &t, None, &[]),
            Err(MeshError::Invalid(_))
        ));
        let nan = [Vec3::ZERO, Vec3::X, Vec3::new(f32::NAN, 0.0, 0.0)];
        assert!(matches!(
            MeshSurface::from_triangles(&nan, &t, None, &[[0, 1, 2]]),
            Err(MeshError::Invalid(_))
        ));
    }

    #[test]
    fn the_bvh_visits_few_nodes() {
        // A 128 × 64 UV sphere grid (16k triangles): rays from outside at
        // its centre should touch a few dozen nodes, not thousands.
        let (nu, nv) = (128u32, 64u32);
        let mut positions = Vec::new();
        let mut uvs = Vec::new();
        for j in 0..=nv {
            for i in 0..=nu {
                let (u, v) = (i as f32 / nu as f32, j as f32 / nv as f32);
                let (phi, theta) = (std::f32::consts::TAU * u, std::f32::consts::PI * v);
                positions.push(Vec3::new(
                    phi.cos() * theta.sin(),
                    phi.sin() * theta.sin(),
                    theta.cos(),
                ));
                uvs.push(Vec2::new(u, v));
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
        let surface = MeshSurface::from_triangles(&positions, &uvs, None, &triangles).unwrap();
        let rays = 500;
        let mut visits = 0;
        for k in 0..rays {
            let a = k as f32 * 0.618;
            let origin = Vec3::new(3.0 * a.cos(), 3.0 * a.sin(), (k as f32 * 0.37).sin());
            let hit =
                surface
                    .bvh
                    .traverse(origin, -origin.normalize(), 0.0, f32::INFINITY, &mut visits);
            assert!(hit.is_some());
        }
        let mean = visits as f32 / rays as f32;
        assert!(
            mean < 80.0,
            "{mean} nodes per ray over {} nodes",
            surface.bvh.nodes.len()
        );
    }

    #[test]
    fn degenerate_uvs_get_a_finite_frame() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let t = [Vec2::ZERO; 3];
        let m = MeshSurface::from_triangles(&p, &t, None, &[[0, 1, 2]]).unwrap();
        for v in &m.mesh().vertices {
            assert!(v.dpdu.is_finite() && v.dpdv.is_finite());
            assert!(v.dpdu.cross(v.dpdv).dot(v.n) > 0.5);
        }
    }
}
