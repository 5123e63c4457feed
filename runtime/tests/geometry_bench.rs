//! Timings of the displacement pipeline and the mesh BVH (ignored by
//! default; run with
//! `cargo test --release -p wrinkle-runtime --test geometry_bench -- --ignored --nocapture`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod geometry_support;

use std::time::Instant;

use geometry_support::*;
use glam::{Vec2, Vec3};
use wrinkle_runtime::render::displace::{
    CameraSpec, NormalMethod, ShadeInput, displace_mesh, render_mesh,
};
use wrinkle_runtime::render::mesh::MeshSurface;
use wrinkle_runtime::render::surface::Surface;

const RIPPLES: &str = "param freq: float = 40.0;\nparam amp: float = 0.03;\n\
    fn height(u: float, v: float) -> float {\n\
        let d = length(vec2(u, v) - 0.5);\n\
        return amp * sin(d * freq) * exp(-3.0 * d);\n\
    }\n";

/// CPU seconds used by this process so far, all threads (utime + stime
/// from /proc/self/stat, in clock ticks of 10 ms): on a loaded machine wall
/// time says little, CPU time still measures the work.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are the
    // 14th and 15th fields overall.
    let rest = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |k: usize| {
        fields
            .get(k)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}

fn lambert(s: &ShadeInput) -> [f32; 3] {
    let light = Vec3::new(0.4, -0.5, 0.8).normalize();
    let d = s.n.dot(light).max(0.0) * 0.9 + 0.1;
    [d; 3]
}

#[test]
#[ignore]
fn displaced_sphere_timings() {
    let (shader, params) = shader(RIPPLES);
    let camera = CameraSpec {
        eye: Vec3::new(2.2, -1.6, 1.1),
        target: Vec3::ZERO,
        up: Vec3::Z,
        fov_y_degrees: 50.0,
    };
    let sphere = TestSphere { r: 1.0 };
    for (side, tess) in [(512u32, 512u32), (1024, 1024)] {
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let mesh = sphere.tessellate(tess);
        let (t1, c1) = (Instant::now(), cpu_seconds());
        let displaced = displace_mesh(&mesh, &shader, &params, NormalMethod::Analytic).unwrap();
        let (t2, c2) = (Instant::now(), cpu_seconds());
        let frame = render_mesh(&displaced, None, &camera, (side, side), &lambert).unwrap();
        let (t3, c3) = (Instant::now(), cpu_seconds());
        println!(
            "{side}x{side}, tess {tess} ({} vertices, {} triangles), {} pixels covered; \
             wall / CPU ms: tessellate {:.0} / {:.0}, displace {:.0} / {:.0}, raster+shade {:.0} / {:.0}",
            mesh.vertices.len(),
            mesh.triangles.len(),
            frame.covered(),
            (t1 - t0).as_secs_f64() * 1e3,
            (c1 - c0) * 1e3,
            (t2 - t1).as_secs_f64() * 1e3,
            (c2 - c1) * 1e3,
            (t3 - t2).as_secs_f64() * 1e3,
            (c3 - c2) * 1e3,
        );
    }
}

#[test]
#[ignore]
fn mesh_bvh_timings() {
    let base = TestSphere { r: 1.0 }.tessellate(512);
    let positions: Vec<Vec3> = base.vertices.iter().map(|v| v.p).collect();
    let uvs: Vec<Vec2> = base.vertices.iter().map(|v| v.uv).collect();
    let (t0, c0) = (Instant::now(), cpu_seconds());
    let surface = MeshSurface::from_triangles(&positions, &uvs, None, &base.triangles).unwrap();
    let (t1, c1) = (Instant::now(), cpu_seconds());
    // Camera rays (coherent, like a preview's): 1000 × 1000 through a
    // 50° pinhole at distance 3; the sphere covers about a third of them.
    let camera = CameraSpec {
        eye: Vec3::new(2.2, -1.6, 1.1),
        target: Vec3::ZERO,
        up: Vec3::Z,
        fov_y_degrees: 50.0,
    };
    let side = 1000u32;
    let rays = side * side;
    let mut hits = 0u32;
    for y in 0..side {
        for x in 0..side {
            let dir = pixel_ray(&camera, (side, side), x, y);
            if surface
                .intersect(camera.eye, dir, 0.0, f32::INFINITY)
                .is_some()
            {
                hits += 1;
            }
        }
    }
    let (t2, c2) = (Instant::now(), cpu_seconds());
    println!(
        "{} triangles: frames + BVH {:.0} ms wall / {:.0} ms CPU; {rays} rays ({hits} hits) \
         {:.0} ms wall / {:.0} ms CPU on one thread = {:.2} Mrays/s per core",
        surface.mesh().triangles.len(),
        (t1 - t0).as_secs_f64() * 1e3,
        (c1 - c0) * 1e3,
        (t2 - t1).as_secs_f64() * 1e3,
        (c2 - c1) * 1e3,
        f64::from(rays) / (c2 - c1).max(1e-3) / 1e6
    );
}
