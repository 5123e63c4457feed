//! True displacement: silhouettes after displacement, coverage against the
//! analytic disc, displaced normals, the z-buffer, near-plane clipping and
//! perspective-correct interpolation.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod geometry_support;

use geometry_support::*;
use glam::{Vec2, Vec3};
use wrinkle_runtime::render::displace::{
    CameraSpec, DisplaceError, NormalMethod, ShadeInput, displace_mesh, render_displaced,
    render_mesh,
};
use wrinkle_runtime::render::raster::{Frame, rasterize};
use wrinkle_runtime::render::surface::{Mesh, Surface, SurfaceSample};

fn sphere_camera() -> CameraSpec {
    CameraSpec {
        eye: Vec3::new(2.2, -1.6, 1.1),
        target: Vec3::ZERO,
        up: Vec3::Z,
        fov_y_degrees: 50.0,
    }
}

fn white(_: &ShadeInput) -> [f32; 3] {
    [1.0; 3]
}

fn normal_colour(s: &ShadeInput) -> [f32; 3] {
    s.n.to_array()
}

fn render_sphere(h: f32, k: f32, size: u32) -> Frame {
    let (shader, _) = shader(HEIGHT_HK);
    let camera = sphere_camera();
    render_displaced(
        &TestSphere { r: 1.0 },
        &shader,
        &params_hk(h, k),
        &camera,
        (size, size),
        None,
        &white,
    )
    .unwrap()
}

#[test]
fn undisplaced_sphere_covers_the_analytic_disc() {
    let camera = sphere_camera();
    let frame = render_sphere(0.0, 0.0, 256);
    let want = sphere_disc_area(1.0, camera.eye.length(), camera.fov_y_degrees, 256);
    let got = frame.covered() as f64;
    let error = (got - want).abs() / want;
    println!("F = 0: {got} pixels covered, analytic disc {want:.1}, error {error:.5}");
    assert!(error < 0.01, "{got} vs {want}");
}

#[test]
fn constant_height_grows_the_silhouette_to_the_bigger_sphere() {
    let camera = sphere_camera();
    let flat = render_sphere(0.0, 0.0, 256).covered();
    let grown = render_sphere(0.1, 0.0, 256).covered() as f64;
    let want = sphere_disc_area(1.1, camera.eye.length(), camera.fov_y_degrees, 256);
    let error = (grown - want).abs() / want;
    println!("F = 0.1: {grown} pixels covered, analytic disc {want:.1}, error {error:.5}");
    assert!(grown > flat as f64 * 1.15);
    assert!(error < 0.01, "{grown} vs {want}");
}

#[test]
fn positive_bumps_enlarge_the_silhouette_and_change_its_outline() {
    let flat = render_sphere(0.0, 0.0, 192);
    // F = 0.06 + 0.06 sin(40u) ≥ 0: ridges along the longitude.
    let bumpy = render_sphere(0.06, 0.06, 192);
    assert!(bumpy.covered() > flat.covered());
    // Every pixel the plain sphere covers stays covered (F ≥ 0), and some
    // outside it are added.
    let mut added = 0;
    for y in 0..192 {
        for x in 0..192 {
            if flat.is_covered(x, y) {
                assert!(bumpy.is_covered(x, y), "({x}, {y}) lost");
            } else if bumpy.is_covered(x, y) {
                added += 1;
            }
        }
    }
    assert!(added > 100, "{added}");
}

#[test]
fn bumps_rise_above_a_plane_edge_seen_at_a_grazing_angle() {
    let (shader, _) = shader(HEIGHT_HK);
    let camera = CameraSpec {
        eye: Vec3::new(0.0, -3.0, 0.4),
        target: Vec3::ZERO,
        up: Vec3::Z,
        fov_y_degrees: 40.0,
    };
    let plane = TestPlane { half: 1.0 };
    let size = (200, 120);
    let render = |h: f32, k: f32| {
        render_displaced(
            &plane,
            &shader,
            &params_hk(h, k),
            &camera,
            size,
            Some(128),
            &white,
        )
        .unwrap()
    };
    let flat = render(0.0, 0.0);
    let bumpy = render(0.1, 0.1);
    assert!(flat.covered() > 500);
    assert!(bumpy.covered() > flat.covered());
    // The topmost covered row: the far edge, raised by the bumps.
    let top = |f: &Frame| (0..f.height).find(|&y| (0..f.width).any(|x| f.is_covered(x, y)));
    let (flat_top, bumpy_top) = (top(&flat).unwrap(), top(&bumpy).unwrap());
    println!("plane edge: flat top row {flat_top}, displaced top row {bumpy_top}");
    assert!(bumpy_top + 3 <= flat_top);
}

#[test]
fn constant_height_keeps_sphere_normals_radial() {
    let (shader, _) = shader(HEIGHT_HK);
    let camera = sphere_camera();
    let frame = render_displaced(
        &TestSphere { r: 1.0 },
        &shader,
        &params_hk(0.2, 0.0),
        &camera,
        (96, 96),
        None,
        &|s: &ShadeInput| {
            // How far the normal is from radial, and whether P' is on the
            // bigger sphere.
            [
                (s.n - s.p.normalize()).length(),
                (s.p.length() - 1.2).abs(),
                s.view_dir.dot((camera.eye - s.p).normalize()),
            ]
        },
    )
    .unwrap();
    let mut checked = 0;
    for y in 0..96 {
        for x in 0..96 {
            if frame.is_covered(x, y) {
                let [dn, dr, view] = frame.pixel(x, y);
                assert!(dn < 2e-3, "normal off by {dn} at ({x}, {y})");
                assert!(dr < 3e-3, "radius off by {dr}");
                assert!((view - 1.0).abs() < 1e-5);
                checked += 1;
            }
        }
    }
    assert!(checked > 1000);
}

#[test]
fn a_ramp_tilts_the_displaced_plane_normal() {
    // F = 0.25·u on the plane [-1,1]² (P_u = (2,0,0)): N' ∝ (−0.25, 0, 2).
    let (shader, params) = shader("fn height(u: float, v: float) -> float { return 0.25 * u; }");
    let camera = CameraSpec {
        eye: Vec3::new(0.0, 0.0, 3.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y_degrees: 45.0,
    };
    let want = Vec3::new(-0.25, 0.0, 2.0).normalize();
    let frame = render_displaced(
        &TestPlane { half: 1.0 },
        &shader,
        &params,
        &camera,
        (64, 64),
        Some(16),
        &normal_colour,
    )
    .unwrap();
    assert!(frame.covered() > 1000);
    for (k, d) in frame.depth.iter().enumerate() {
        if d.is_finite() {
            let n = Vec3::from_array(frame.color[k]);
            assert!((n - want).length() < 1e-5, "{n}");
        }
    }
    // The face-average normals agree on a plane.
    let mesh = TestPlane { half: 1.0 }.tessellate(8);
    let faces = displace_mesh(&mesh, &shader, &params, NormalMethod::FaceAverage).unwrap();
    assert!(faces.vertices.iter().all(|s| (s.n - want).length() < 1e-5));
}

fn quad(z: f32, x0: f32, x1: f32, marker: f32) -> Mesh {
    let v = |x: f32, y: f32| SurfaceSample {
        p: Vec3::new(x, y, z),
        n: Vec3::Z,
        dpdu: Vec3::X,
        dpdv: Vec3::Y,
        uv: Vec2::new(marker, 0.0),
    };
    Mesh {
        vertices: vec![v(x0, -1.0), v(x1, -1.0), v(x1, 1.0), v(x0, 1.0)],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
    }
}

fn concat(a: &Mesh, b: &Mesh) -> Mesh {
    let mut out = a.clone();
    let offset = a.vertices.len() as u32;
    out.vertices.extend_from_slice(&b.vertices);
    out.triangles
        .extend(b.triangles.iter().map(|t| t.map(|i| i + offset)));
    out
}

#[test]
fn the_nearer_of_two_overlapping_quads_wins() {
    let camera = CameraSpec {
        eye: Vec3::new(0.0, 0.0, 5.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y_degrees: 45.0,
    };
    // `near` spans x in [-1, 0.5] at z = 0.5, `far` x in [-0.5, 1] at z = 0.
    let near = quad(0.5, -1.0, 0.5, 1.0);
    let far = quad(0.0, -0.5, 1.0, 2.0);
    let marker = |s: &ShadeInput| [s.uv.x, s.p.z, 0.0];
    let size = (80u32, 80u32);
    for mesh in [concat(&near, &far), concat(&far, &near)] {
        let frame = render_mesh(&mesh, None, &camera, size, &marker).unwrap();
        let centre = frame.pixel(40, 40);
        assert!(
            (centre[0] - 1.0).abs() < 1e-4,
            "the nearer quad must win in the overlap"
        );
        assert!((centre[1] - 0.5).abs() < 1e-6);
        // Depth is the view distance to the nearer quad.
        assert!((frame.depth[40 * 80 + 40] - 4.5).abs() < 1e-3);
        // Only the far quad covers the right edge of the overlap region.
        let right = (0..80).rev().find(|&x| frame.is_covered(x, 40)).unwrap();
        assert!((frame.pixel(right, 40)[0] - 2.0).abs() < 1e-4);
        let left = (0..80).find(|&x| frame.is_covered(x, 40)).unwrap();
        assert!((frame.pixel(left, 40)[0] - 1.0).abs() < 1e-4);
    }
}

#[test]
fn geometry_behind_the_eye_is_clipped_at_the_near_plane() {
    // A floor reaching far behind and in front of an eye looking along it.
    let floor = TestPlane { half: 50.0 };
    let mesh = floor.tessellate(4);
    let camera = CameraSpec {
        eye: Vec3::new(0.0, 0.0, 1.0),
        target: Vec3::new(0.0, 10.0, 1.0),
        up: Vec3::Z,
        fov_y_degrees: 60.0,
    };
    let size = (64u32, 48u32);
    let visibility = rasterize(&mesh, &camera, size).unwrap();
    // The floor fills the bottom half (below the horizon) and nothing above.
    for y in 0..48usize {
        for x in 0..64usize {
            let covered = visibility.depth[y * 64 + x].is_finite();
            if y >= 25 {
                assert!(covered, "({x}, {y}) not covered");
            }
            if y < 23 {
                assert!(!covered, "({x}, {y}) covered above the horizon");
            }
        }
    }
    // Depths are positive and increase towards the horizon.
    let d_bottom = visibility.depth[47 * 64 + 32];
    let d_mid = visibility.depth[30 * 64 + 32];
    assert!(d_bottom > 0.0 && d_mid > d_bottom);
    // The view depth of the floor below a pixel row is 1 / tan(angle down).
    let angle = ((47.5f32 - 24.0) / 24.0 * 30f32.to_radians().tan()).atan();
    assert!((d_bottom - 1.0 / angle.tan()).abs() < 1e-3, "{d_bottom}");
}

#[test]
fn interpolation_is_perspective_correct() {
    // A tilted plane as two big triangles: raster uv must equal the uv of the
    // ray hit through each pixel centre.
    let plane = TestPlane { half: 1.0 };
    let mesh = plane.tessellate(1);
    let camera = CameraSpec {
        eye: Vec3::new(0.3, -2.0, 1.2),
        target: Vec3::new(0.0, 0.2, 0.0),
        up: Vec3::Z,
        fov_y_degrees: 60.0,
    };
    let size = (120u32, 90u32);
    let visibility = rasterize(&mesh, &camera, size).unwrap();
    let mut checked = 0;
    let mut worst = 0.0f32;
    for y in 0..size.1 {
        for x in 0..size.0 {
            let index = (y * size.0 + x) as usize;
            let Some(sample) = visibility.sample(&mesh, index) else {
                continue;
            };
            let dir = pixel_ray(&camera, size, x, y);
            let (t, hit) = plane
                .intersect(camera.eye, dir, 0.0, f32::INFINITY)
                .unwrap();
            worst = worst.max((sample.uv - hit.uv).length());
            let depth = t * dir.dot((camera.target - camera.eye).normalize());
            assert!((visibility.depth[index] - depth).abs() < 1e-3 * depth);
            checked += 1;
        }
    }
    println!("perspective-correct uv: worst error {worst:e} over {checked} pixels");
    assert!(checked > 2000);
    assert!(worst < 1e-4, "{worst}");
}

#[test]
fn albedo_is_evaluated_for_the_shading_callback() {
    let (shader, params) = shader(
        "fn height(u: float, v: float) -> float { return 0.0; }\n\
         fn albedo(u: float, v: float) -> vec3 { return vec3(u, v, 0.5); }",
    );
    let camera = CameraSpec {
        eye: Vec3::new(0.0, 0.0, 3.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y_degrees: 45.0,
    };
    let frame = render_displaced(
        &TestPlane { half: 1.0 },
        &shader,
        &params,
        &camera,
        (32, 32),
        Some(8),
        &|s: &ShadeInput| {
            let a = s.albedo.unwrap();
            [a[0] - s.uv.x, a[1] - s.uv.y, a[2]]
        },
    )
    .unwrap();
    assert!(frame.covered() > 500);
    for (k, d) in frame.depth.iter().enumerate() {
        if d.is_finite() {
            let [du, dv, b] = frame.color[k];
            assert!(du.abs() < 1e-6 && dv.abs() < 1e-6 && b == 0.5);
        }
    }
}

#[test]
fn bad_params_and_sizes_are_errors() {
    let (shader, _) = shader(HEIGHT_HK);
    let sphere = TestSphere { r: 1.0 };
    let camera = sphere_camera();
    let wrong = wrinkle_compiler::ir::ParamValues { values: vec![] };
    let run = |params, size, tess| {
        render_displaced(&sphere, &shader, params, &camera, size, tess, &white)
    };
    assert!(matches!(
        run(&wrong, (8, 8), None),
        Err(DisplaceError::Jit(_))
    ));
    let ok = params_hk(0.0, 0.0);
    assert!(matches!(
        run(&ok, (0, 8), None),
        Err(DisplaceError::Size(_))
    ));
    assert!(matches!(
        run(&ok, (8, 8), Some(0)),
        Err(DisplaceError::Size(_))
    ));
    assert!(matches!(
        run(&ok, (8, 8), Some(1 << 20)),
        Err(DisplaceError::Size(_))
    ));
}
