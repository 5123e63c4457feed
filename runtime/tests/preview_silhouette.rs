//! Geometry through the whole ray caster: the sphere's silhouette is the
//! analytic disc, bump mapping never moves it, supersampled coverage agrees.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod preview_support;

use glam::{Vec2, Vec3};
use preview_support::{foreground_mask, fully_covered, render};
use wrinkle_runtime::render::camera::Camera;
use wrinkle_runtime::render::raycast::{Image, ShadeMode};
use wrinkle_runtime::render::shade::{Lighting, Material};
use wrinkle_runtime::render::shapes::Sphere;

const ROCKY: &str = "
fn height(u: float, v: float) -> float {
    return 0.03 * fbm(vec2(u, v) * 8.0, 5);
}";

fn sphere() -> Sphere {
    Sphere {
        radius: 0.5,
        tiling: Vec2::new(2.0, 1.0),
    }
}

/// Camera on +z looking at the origin.
fn camera(distance: f32) -> Camera {
    Camera::look_at(Vec3::new(0.0, 0.0, distance), Vec3::ZERO, 30.0, 1.0)
}

/// The rocky unit-diameter sphere seen from `distance` on +z, under studio
/// lights, `size`² pixels at `spp` samples in `mode`.
fn rocky_sphere(distance: f32, mode: ShadeMode, size: u32, spp: u32) -> Image {
    let cam = camera(distance);
    let lighting = Lighting::studio(&cam);
    render(
        ROCKY,
        &sphere(),
        cam,
        &lighting,
        Material::default(),
        mode,
        size,
        spp,
    )
}

/// Area in pixels of the sphere's image: a cone of half-angle asin(r/d)
/// around the view axis cuts the image plane in a disc of radius tan(α).
fn analytic_disc_area(radius: f32, distance: f32, cam: &Camera, size: u32) -> f64 {
    let alpha = f64::from(radius / distance).asin();
    let r_px = alpha.tan() / f64::from(cam.tan_half_fov) * f64::from(size) / 2.0;
    std::f64::consts::PI * r_px * r_px
}

#[test]
fn sphere_silhouette_is_the_analytic_disc() {
    let size = 512;
    let image = rocky_sphere(2.2, ShadeMode::Flat, size, 1);
    let area = foreground_mask(&image).iter().filter(|&&m| m).count() as f64;
    let want = analytic_disc_area(0.5, 2.2, &camera(2.2), size);
    let err = (area - want).abs() / want;
    assert!(
        want > 0.3 * f64::from(size * size),
        "the disc should fill much of the view: {want}"
    );
    assert!(
        err < 0.01,
        "silhouette {area} px vs analytic {want:.1} px ({:.3}%)",
        100.0 * err
    );
}

#[test]
fn supersampled_coverage_matches_the_disc_closely() {
    let size = 256;
    let image = rocky_sphere(2.0, ShadeMode::Flat, size, 16);
    let covered: f64 = image.coverage.iter().map(|&c| f64::from(c) / 255.0).sum();
    let want = analytic_disc_area(0.5, 2.0, &camera(2.0), size);
    let err = (covered - want).abs() / want;
    assert!(err < 0.003, "coverage {covered:.1} vs analytic {want:.1}");
}

#[test]
fn bump_mapping_leaves_the_silhouette_alone() {
    let flat = rocky_sphere(2.0, ShadeMode::Flat, 192, 4);
    let bump = rocky_sphere(2.0, ShadeMode::Bump, 192, 4);
    assert_eq!(flat.coverage, bump.coverage);
    assert_eq!(fully_covered(&flat), fully_covered(&bump));
    // Pure background pixels are the same set too.
    let bg = |img: &Image| -> Vec<bool> { img.coverage.iter().map(|&c| c == 0).collect() };
    assert_eq!(bg(&flat), bg(&bump));
    // ...while the bumps do change the shading inside it.
    assert_ne!(flat.rgb, bump.rgb);
}
