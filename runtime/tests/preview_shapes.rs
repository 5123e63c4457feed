//! The analytic shapes: intersections land on the surface at the right
//! (u, v), frames are right-handed with the outward normal, tangents are the
//! derivatives of the parameterisation, tessellations face outwards.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use glam::{Vec2, Vec3};
use wrinkle_runtime::render::shapes::{Shape, ShapeKind};
use wrinkle_runtime::render::surface::Surface;

fn shapes() -> Vec<Shape> {
    ShapeKind::ALL
        .iter()
        .map(|k| k.build(Some(Vec2::new(3.0, 2.0))))
        .collect()
}

/// Parameters away from seams and poles.
fn params() -> Vec<(f32, f32)> {
    let mut out = Vec::new();
    for i in 1..10 {
        for j in 1..10 {
            out.push((i as f32 / 10.0 + 0.013, j as f32 / 10.0 - 0.021));
        }
    }
    out
}

#[test]
fn frames_are_right_handed_and_tangents_are_derivatives() {
    for shape in shapes() {
        for (s, t) in params() {
            let a = shape.sample(s, t);
            assert!((a.n.length() - 1.0).abs() < 1e-5);
            let cross = a.dpdu.cross(a.dpdv);
            assert!(
                cross.normalize().dot(a.n) > 0.999,
                "{:?} at {s},{t}: dpdu×dpdv {cross} vs n {}",
                shape.kind(),
                a.n
            );
            // dpdu is ∂P/∂u with u = s·tile_u.
            let h = 1e-3;
            let fd_u = (shape.sample(s + h, t).p - shape.sample(s - h, t).p) / (2.0 * h * 3.0);
            let fd_v = (shape.sample(s, t + h).p - shape.sample(s, t - h).p) / (2.0 * h * 2.0);
            assert!(
                (fd_u - a.dpdu).length() < 2e-3 * a.dpdu.length().max(1.0),
                "{:?} dpdu {} fd {fd_u}",
                shape.kind(),
                a.dpdu
            );
            assert!(
                (fd_v - a.dpdv).length() < 2e-3 * a.dpdv.length().max(1.0),
                "{:?} dpdv {} fd {fd_v}",
                shape.kind(),
                a.dpdv
            );
            assert!((a.uv - Vec2::new(3.0 * s, 2.0 * t)).length() < 1e-5);
        }
    }
}

#[test]
fn rays_along_the_normal_hit_the_sampled_point() {
    for shape in shapes() {
        for (s, t) in params() {
            let a = shape.sample(s, t);
            // Just outside: from further away a torus's inner points hide
            // behind the far side of the ring.
            let origin = a.p + 0.1 * a.n;
            let hit = shape.intersect(origin, -a.n, 1e-4, f32::INFINITY);
            let (dist, b) = hit.unwrap_or_else(|| panic!("{:?} missed at {s},{t}", shape.kind()));
            assert!((dist - 0.1).abs() < 1e-4, "{:?} t {dist}", shape.kind());
            assert!(
                (b.p - a.p).length() < 1e-4,
                "{:?} {} vs {}",
                shape.kind(),
                b.p,
                a.p
            );
            assert!(
                (b.uv - a.uv).length() < 1e-3,
                "{:?} uv {} vs {}",
                shape.kind(),
                b.uv,
                a.uv
            );
            assert!((b.n - a.n).length() < 1e-3);
            assert!((b.dpdu - a.dpdu).length() < 1e-3 * a.dpdu.length().max(1.0));
            assert!((b.dpdv - a.dpdv).length() < 1e-3 * a.dpdv.length().max(1.0));
        }
    }
}

#[test]
fn misses_and_ranges() {
    for shape in shapes() {
        let (lo, hi) = shape.bounds();
        let above = Vec3::new(0.0, hi.y + 10.0, 0.0);
        // Pointing away from everything.
        assert!(
            shape
                .intersect(above, Vec3::Y, 0.0, f32::INFINITY)
                .is_none()
        );
        // A t_max short of the surface.
        let from_side = Vec3::new(hi.x + 10.0, 0.5 * (lo.y + hi.y) + 0.01, 0.013);
        let dir = Vec3::NEG_X;
        if let Some((t, _)) = shape.intersect(from_side, dir, 0.0, f32::INFINITY) {
            assert!(shape.intersect(from_side, dir, 0.0, t * 0.99).is_none());
            // Starting just past the first hit finds a later one or none.
            if let Some((t2, _)) = shape.intersect(from_side, dir, t * 1.0001, f32::INFINITY) {
                assert!(t2 > t);
            }
        }
    }
}

#[test]
fn torus_hits_through_the_hole_and_grazing() {
    let torus = ShapeKind::Torus.build(None);
    // Straight down through the hole: a miss.
    assert!(
        torus
            .intersect(Vec3::new(0.0, 5.0, 0.0), Vec3::NEG_Y, 0.0, f32::INFINITY)
            .is_none()
    );
    // Straight down onto the top of the tube (major 0.6, minor 0.25).
    let (t, s) = torus
        .intersect(Vec3::new(0.6, 5.0, 0.0), Vec3::NEG_Y, 0.0, f32::INFINITY)
        .unwrap();
    assert!((t - 4.75).abs() < 1e-4, "{t}");
    assert!((s.n - Vec3::Y).length() < 1e-4);
    // Along the x axis: outer wall at 0.85.
    let (t, _) = torus
        .intersect(Vec3::new(5.0, 0.0, 0.0), Vec3::NEG_X, 0.0, f32::INFINITY)
        .unwrap();
    assert!((t - 4.15).abs() < 1e-4, "{t}");
    // From far away (the conditioning case).
    let (t, _) = torus
        .intersect(Vec3::new(0.0, 0.0, 1000.0), Vec3::NEG_Z, 0.0, f32::INFINITY)
        .unwrap();
    assert!((t - 999.15).abs() < 1e-2, "{t}");
}

#[test]
fn tessellations_face_outwards_and_keep_the_uv_range() {
    for shape in shapes() {
        let mesh = shape.tessellate(16);
        assert_eq!(mesh.vertices.len(), 17 * 17);
        assert_eq!(mesh.triangles.len(), 2 * 16 * 16);
        let mut outward = 0;
        for tri in &mesh.triangles {
            let [a, b, c] = tri.map(|i| mesh.vertices[i as usize]);
            let face = (b.p - a.p).cross(c.p - a.p);
            if face.length() < 1e-9 {
                continue; // collapsed at a pole
            }
            let n = a.n + b.n + c.n;
            if face.dot(n) > 0.0 {
                outward += 1;
            }
        }
        let non_degenerate = mesh
            .triangles
            .iter()
            .filter(|tri| {
                let [a, b, c] = tri.map(|i| mesh.vertices[i as usize].p);
                (b - a).cross(c - a).length() >= 1e-9
            })
            .count();
        assert_eq!(outward, non_degenerate, "{:?}", shape.kind());
        let max_uv = mesh.vertices.iter().fold(Vec2::ZERO, |m, v| m.max(v.uv));
        assert!((max_uv - Vec2::new(3.0, 2.0)).length() < 1e-5);
    }
}
