//! OBJ meshes: loading, MikkTSpace frames scaled to the UV mapping, the BVH
//! against brute force, and displacement of a loaded mesh.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod geometry_support;

use std::io::Cursor;
use std::path::PathBuf;

use geometry_support::*;
use glam::{Vec2, Vec3};
use wrinkle_runtime::render::displace::{CameraSpec, ShadeInput, render_displaced};
use wrinkle_runtime::render::mesh::{MeshError, MeshSurface, intersect_brute_force};
use wrinkle_runtime::render::surface::Surface;

fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets")
        .join(name)
}

fn obj(text: &str) -> Result<MeshSurface, MeshError> {
    MeshSurface::from_obj_reader(&mut Cursor::new(text.as_bytes()), "inline.obj")
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

#[test]
fn a_unit_quad_mapped_to_the_unit_square_has_the_axes_as_tangents() {
    let quad = MeshSurface::from_obj_path(&asset("quad.obj")).unwrap();
    let mesh = quad.mesh();
    assert_eq!(mesh.vertices.len(), 4);
    assert_eq!(mesh.triangles.len(), 2);
    for v in &mesh.vertices {
        assert!(close(v.dpdu, Vec3::X), "dpdu {}", v.dpdu);
        assert!(close(v.dpdv, Vec3::Y), "dpdv {}", v.dpdv);
        assert!(close(v.n, Vec3::Z));
        assert!((v.p.truncate() - v.uv).length() < 1e-6);
    }
}

#[test]
fn tangents_scale_with_the_mesh_and_follow_the_mapping() {
    // A 2 × 3 rectangle mapped to [0,1]²: dpdu = (2,0,0), dpdv = (0,3,0).
    let stretched = obj("v 0 0 0\nv 2 0 0\nv 2 3 0\nv 0 3 0\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n")
    .unwrap();
    for v in &stretched.mesh().vertices {
        assert!(close(v.dpdu, Vec3::new(2.0, 0.0, 0.0)), "{}", v.dpdu);
        assert!(close(v.dpdv, Vec3::new(0.0, 3.0, 0.0)), "{}", v.dpdv);
        // No normals in the file: computed from the faces.
        assert!(close(v.n, Vec3::Z));
    }
    // The texture turned by 90°: u runs along +y, v along −x.
    let turned = obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
         vt 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3 4/4\n")
    .unwrap();
    for v in &turned.mesh().vertices {
        assert!(close(v.dpdu, Vec3::Y), "{}", v.dpdu);
        assert!(close(v.dpdv, -Vec3::X), "{}", v.dpdv);
    }
    // Mirrored (u runs along −x): the frame keeps its left-handedness.
    let mirrored = obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
         vt 1 0\nvt 0 0\nvt 0 1\nvt 1 1\nf 1/1 2/2 3/3 4/4\n")
    .unwrap();
    for v in &mirrored.mesh().vertices {
        assert!(close(v.dpdu, -Vec3::X), "{}", v.dpdu);
        assert!(close(v.dpdv, Vec3::Y), "{}", v.dpdv);
    }
}

#[test]
fn cube_faces_get_their_own_charts() {
    // cube.obj: [-1,1]³, each face its own [0,1]² chart with u × v outward,
    // and a `mtllib` naming a file that does not exist (ignored).
    let cube = MeshSurface::from_obj_path(&asset("cube.obj")).unwrap();
    let mesh = cube.mesh();
    assert_eq!(mesh.triangles.len(), 12);
    assert_eq!(mesh.vertices.len(), 24);
    for v in &mesh.vertices {
        // Side 2 over a unit chart: |dpdu| = |dpdv| = 2, orthogonal to n.
        assert!((v.dpdu.length() - 2.0).abs() < 1e-5);
        assert!((v.dpdv.length() - 2.0).abs() < 1e-5);
        assert!(v.dpdu.dot(v.n).abs() < 1e-5 && v.dpdv.dot(v.n).abs() < 1e-5);
        assert!(close(v.dpdu.cross(v.dpdv) / 4.0, v.n));
        // The outward normal of the face the vertex lies on.
        assert!(close(v.n * v.p.dot(v.n), v.n));
    }
    let (lo, hi) = cube.bounds();
    assert!(close(lo, Vec3::splat(-1.0)) && close(hi, Vec3::splat(1.0)));
}

#[test]
fn an_obj_without_uvs_is_a_clear_error() {
    let err = MeshSurface::from_obj_path(&asset("no_uvs.obj")).unwrap_err();
    let message = err.to_string();
    println!("{message}");
    assert!(matches!(err, MeshError::NoUvs(_)));
    assert!(
        message.contains("no_uvs.obj") && message.contains("vt"),
        "{message}"
    );
    let missing = MeshSurface::from_obj_path(&asset("does_not_exist.obj")).unwrap_err();
    assert!(matches!(missing, MeshError::Obj(_)));
    assert!(missing.to_string().contains("does_not_exist.obj"));
    assert!(matches!(obj("v 0 0 0\nf 1 x 2\n"), Err(MeshError::Obj(_))));
    assert!(matches!(obj("# nothing\n"), Err(MeshError::Invalid(_))));
}

/// A mesh path that never ends (a device) is refused after a bounded read;
/// `--mesh /dev/zero` read 8 GB before aborting.
#[cfg(unix)]
#[test]
fn an_endless_mesh_file_is_refused_after_a_bounded_read() {
    let err = MeshSurface::from_obj_path(std::path::Path::new("/dev/zero")).unwrap_err();
    assert!(matches!(err, MeshError::Obj(_)));
    assert!(err.to_string().contains("larger than 256 MiB"), "{err}");
}

#[test]
fn a_ray_hit_interpolates_the_frame_and_uv() {
    let quad = MeshSurface::from_obj_path(&asset("quad.obj")).unwrap();
    let origin = Vec3::new(0.3, 0.6, 2.0);
    let (t, s) = quad
        .intersect(origin, -Vec3::Z, 0.0, f32::INFINITY)
        .unwrap();
    assert!((t - 2.0).abs() < 1e-6);
    assert!((s.uv - Vec2::new(0.3, 0.6)).length() < 1e-6);
    assert!(close(s.p, Vec3::new(0.3, 0.6, 0.0)));
    assert!(close(s.n, Vec3::Z) && close(s.dpdu, Vec3::X) && close(s.dpdv, Vec3::Y));
    // Outside the quad, beyond t_max, or behind the origin: no hit.
    assert!(
        quad.intersect(Vec3::new(1.5, 0.5, 2.0), -Vec3::Z, 0.0, f32::INFINITY)
            .is_none()
    );
    assert!(quad.intersect(origin, -Vec3::Z, 0.0, 1.5).is_none());
    assert!(
        quad.intersect(origin, Vec3::Z, 0.0, f32::INFINITY)
            .is_none()
    );
}

/// A sphere mesh from the test sphere's tessellation, jittered so the BVH
/// sees irregular triangles.
fn lumpy_sphere(resolution: u32) -> MeshSurface {
    let mesh = TestSphere { r: 1.0 }.tessellate(resolution);
    let mut rng = Rng(7);
    let positions: Vec<Vec3> = mesh
        .vertices
        .iter()
        .map(|v| v.p * (1.0 + 0.1 * rng.unit()))
        .collect();
    let uvs: Vec<Vec2> = mesh.vertices.iter().map(|v| v.uv).collect();
    MeshSurface::from_triangles(&positions, &uvs, None, &mesh.triangles).unwrap()
}

struct Rng(u64);

impl Rng {
    /// Uniform in [0, 1) (SplitMix64).
    fn unit(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }

    fn vec(&mut self, scale: f32) -> Vec3 {
        Vec3::new(self.unit() - 0.5, self.unit() - 0.5, self.unit() - 0.5) * 2.0 * scale
    }
}

#[test]
fn bvh_hits_agree_with_brute_force_on_random_rays() {
    let mut rng = Rng(42);
    for surface in [
        lumpy_sphere(96),
        MeshSurface::from_obj_path(&asset("cube.obj")).unwrap(),
    ] {
        let mesh = surface.mesh();
        let (mut hits, mut misses) = (0, 0);
        for k in 0..3000 {
            let origin = rng.vec(2.5);
            // Half the rays aim near the mesh, half anywhere; some start inside.
            let dir = if k % 2 == 0 {
                (rng.vec(0.8) - origin).normalize()
            } else {
                rng.vec(1.0).normalize()
            };
            let t_min = if k % 7 == 0 { 0.5 } else { 0.0 };
            let want = intersect_brute_force(mesh, origin, dir, t_min, f32::INFINITY);
            let got = surface.intersect(origin, dir, t_min, f32::INFINITY);
            match (want, got) {
                (None, None) => misses += 1,
                (Some((tw, _)), Some((tg, sample))) => {
                    assert!((tw - tg).abs() <= 1e-6 * tw.max(1.0), "t {tw} vs {tg}");
                    assert!((sample.p - (origin + tg * dir)).length() < 1e-4);
                    hits += 1;
                }
                (w, g) => panic!("ray {k}: brute force {w:?}, BVH {:?}", g.map(|h| h.0)),
            }
        }
        println!(
            "{} triangles: {hits} hits, {misses} misses agree",
            mesh.triangles.len()
        );
        assert!(hits > 500 && misses > 200);
    }
}

#[test]
fn a_displaced_mesh_grows_its_silhouette() {
    let (shader, _) = shader(HEIGHT_HK);
    let cube = MeshSurface::from_obj_path(&asset("cube.obj")).unwrap();
    let camera = CameraSpec {
        eye: Vec3::new(4.0, 3.0, 2.5),
        target: Vec3::ZERO,
        up: Vec3::Z,
        fov_y_degrees: 40.0,
    };
    let white = |_: &ShadeInput| [1.0; 3];
    let render = |h: f32| {
        render_displaced(
            &cube,
            &shader,
            &params_hk(h, 0.0),
            &camera,
            (96, 96),
            Some(16),
            &white,
        )
        .unwrap()
    };
    let flat = render(0.0);
    let grown = render(0.2);
    println!(
        "cube: {} pixels, displaced by 0.2: {}",
        flat.covered(),
        grown.covered()
    );
    assert!(flat.covered() > 1500);
    // Faces move outwards by 0.2 on a cube of side 2: up to 1.2² larger,
    // less the cracks that open along the hard edges (each face has its own
    // vertices and moves along its own normal).
    let ratio = grown.covered() as f64 / flat.covered() as f64;
    assert!(ratio > 1.15 && ratio < 1.45, "{ratio}");
}
