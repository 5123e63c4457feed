//! Shading through the whole ray caster: a known slope lit from either side,
//! the normals and height modes, determinism.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod preview_support;

use glam::{Vec2, Vec3};
use preview_support::{fully_covered, mean_linear, render, render_settings};
use wrinkle_runtime::render::camera::Camera;
use wrinkle_runtime::render::raycast::{RenderSettings, ShadeMode};
use wrinkle_runtime::render::shade::{Lighting, Material};
use wrinkle_runtime::render::shapes::{Plane, ShapeKind, Sphere};

/// The albedo ramp spreads the pixels over many 8-bit levels, so rounding
/// averages out of the mean brightness.
const SLOPE: &str = "fn height(u: float, v: float) -> float { return 0.05 * u; }
fn albedo(u: float, v: float) -> vec3 { return vec3(0.15 + 0.8 * fract(7.0 * u + 3.0 * v)); }";
const FLAT: &str = "fn height(u: float, v: float) -> float { return 0.0; }";
const FLAT_RAMP: &str = "fn height(u: float, v: float) -> float { return 0.0; }
fn albedo(u: float, v: float) -> vec3 { return vec3(0.15 + 0.8 * fract(7.0 * u + 3.0 * v)); }";

fn plane() -> Plane {
    Plane {
        size: 1.0,
        tiling: Vec2::ONE,
    }
}

/// Straight down onto the plane, which fills the middle of the view.
fn top_camera() -> Camera {
    Camera::look_at(Vec3::new(0.0, 3.0, 0.0), Vec3::ZERO, 15.0, 1.0)
}

/// Mean linear brightness of the fully covered pixels.
fn brightness(source: &str, mode: ShadeMode, light: Vec3) -> f64 {
    let image = render(
        source,
        &plane(),
        top_camera(),
        &Lighting::single(light),
        Material::matte(),
        mode,
        96,
        4,
    );
    mean_linear(&image, &fully_covered(&image), 0)
}

#[test]
fn a_slope_is_darker_facing_away_from_the_light_and_brighter_facing_it() {
    // F = 0.05·u on the unit plane: N' = normalize(−0.05, 1, 0) (tilted
    // towards −u, i.e. −x). Light at 45° from +x or −x.
    let from_plus_u = Vec3::new(1.0, 1.0, 0.0);
    let from_minus_u = Vec3::new(-1.0, 1.0, 0.0);
    let flat = brightness(SLOPE, ShadeMode::Flat, from_plus_u);
    let away = brightness(SLOPE, ShadeMode::Bump, from_plus_u);
    let towards = brightness(SLOPE, ShadeMode::Bump, from_minus_u);
    let len = (1.0f64 + 0.05 * 0.05).sqrt();
    let want_away = 0.95 / len;
    let want_towards = 1.05 / len;
    assert!(
        (away / flat - want_away).abs() < 0.003,
        "lit from +u: {away} vs flat {flat}, ratio {} want {want_away}",
        away / flat
    );
    assert!(
        (towards / flat - want_towards).abs() < 0.003,
        "lit from −u: {towards} vs flat {flat}, ratio {} want {want_towards}",
        towards / flat
    );
    // Without the slope, bump mode is flat mode.
    let level = brightness(FLAT_RAMP, ShadeMode::Bump, from_plus_u);
    assert!((level / flat - 1.0).abs() < 0.002, "{level} vs {flat}");
}

#[test]
fn normals_of_a_flat_shader_are_uniform_and_geometric() {
    let image = render(
        FLAT,
        &plane(),
        top_camera(),
        &Lighting::single(Vec3::Y),
        Material::default(),
        ShadeMode::Normals,
        64,
        4,
    );
    let mask = fully_covered(&image);
    let colours: Vec<&[u8]> = image
        .rgb
        .chunks(3)
        .zip(&mask)
        .filter(|(_, m)| **m)
        .map(|(p, _)| p)
        .collect();
    assert!(colours.len() > 1000);
    // Up (+y) is (0.5, 1.0, 0.5).
    assert!(
        colours.iter().all(|p| *p == [128, 255, 128]),
        "{:?}",
        colours[0]
    );
}

#[test]
fn normals_mode_on_a_sphere_shows_the_geometric_normal() {
    let sphere = Sphere {
        radius: 0.5,
        tiling: Vec2::new(2.0, 1.0),
    };
    let cam = Camera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 30.0, 1.0);
    let size = 64;
    let image = render(
        FLAT,
        &sphere,
        cam,
        &Lighting::single(Vec3::Y),
        Material::default(),
        ShadeMode::Normals,
        size,
        1,
    );
    // The centre pixel sees the point facing the camera: n = +z.
    let c = image.pixel(size / 2, size / 2);
    assert!(
        c[0].abs_diff(128) <= 3 && c[1].abs_diff(128) <= 3 && c[2] >= 253,
        "{c:?}"
    );
}

#[test]
fn height_mode_spans_the_visible_range() {
    let ramp = "fn height(u: float, v: float) -> float { return 3.0 * u - 1.0; }";
    let image = render(
        ramp,
        &plane(),
        top_camera(),
        &Lighting::single(Vec3::Y),
        Material::default(),
        ShadeMode::Height,
        96,
        1,
    );
    let mask = fully_covered(&image);
    let row = 48u32;
    let greys: Vec<u8> = (0..96)
        .filter(|&x| mask[(row * 96 + x) as usize])
        .map(|x| image.pixel(x, row)[0])
        .collect();
    assert!(
        greys.windows(2).all(|w| w[0] <= w[1]),
        "grey rises with u: {greys:?}"
    );
    assert!(
        *greys.first().unwrap() <= 3 && *greys.last().unwrap() >= 252,
        "{greys:?}"
    );
}

#[test]
fn renders_are_deterministic_across_thread_counts() {
    let source = "
fn height(u: float, v: float) -> float { return 0.02 * perlin(vec2(u, v) * 10.0); }
fn albedo(u: float, v: float) -> vec3 { return vec3(u, v, 0.5); }";
    let shape = ShapeKind::Torus.build(None);
    let cam = Camera::orbit(Vec3::ZERO, 3.5, 20.0, 35.0, 30.0, 1.0);
    let lighting = Lighting::studio(&cam);
    let go = || {
        render(
            source,
            &shape,
            cam,
            &lighting,
            Material::default(),
            ShadeMode::Bump,
            80,
            5,
        )
    };
    let a = go();
    let b = go();
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(go);
    assert_eq!(a, b);
    assert_eq!(a, single);
    assert!(a.coverage.contains(&255) && a.coverage.contains(&0));
}

#[test]
fn a_lower_shading_rate_keeps_coverage_and_uniform_shading() {
    let shape = ShapeKind::Sphere.build(None);
    let cam = Camera::orbit(Vec3::ZERO, 2.5, 0.0, 15.0, 30.0, 1.0);
    let lighting = Lighting::studio(&cam);
    let bumpy =
        "fn height(u: float, v: float) -> float { return 0.02 * sin(u * 60.0) * sin(v * 40.0); }";
    let go = |source: &str, rate: u32| {
        let settings = RenderSettings {
            shading_rate: rate,
            ..RenderSettings::new(64, 64, 4, ShadeMode::Bump)
        };
        render_settings(
            source,
            &shape,
            cam,
            &lighting,
            Material::default(),
            settings,
        )
    };
    // A constant shader: nothing to gain from more evaluations.
    assert_eq!(go(FLAT, 4), go(FLAT, 1));
    // A bumpy one: the same silhouette, slightly different shading.
    let exact = go(bumpy, 4);
    let cheap = go(bumpy, 1);
    assert_eq!(exact.coverage, cheap.coverage);
    assert_ne!(exact.rgb, cheap.rgb);
    let diff: f64 = exact
        .rgb
        .iter()
        .zip(&cheap.rgb)
        .map(|(a, b)| f64::from(a.abs_diff(*b)))
        .sum::<f64>()
        / exact.rgb.len() as f64;
    assert!(diff < 12.0, "mean channel difference {diff}");
}
