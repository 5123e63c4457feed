//! `--mode displace` and `--mesh` through the whole preview pipeline
//! (options → JIT → displacement renderer or ray caster → image): positive
//! heights grow the silhouette, zero height keeps the ray-cast one, OBJ
//! meshes render in every mode, the compare strip holds all three panels.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod preview_support;

use std::path::PathBuf;

use glam::Vec3;
use preview_support::module;
use wrinkle_runtime::render::env::Environment;
use wrinkle_runtime::render::preview::{
    PreviewError, PreviewMode, PreviewOptions, displace_supersampling, preview_module,
};
use wrinkle_runtime::render::raycast::{Background, Image, NoProgress};
use wrinkle_runtime::render::shapes::ShapeKind;

const BUMPY: &str = "
fn height(u: float, v: float) -> float {
    return 0.04 + 0.02 * sin(u * 40.0) * sin(v * 20.0);
}";

const ZERO: &str = "fn height(u: float, v: float) -> float { return 0.0; }";

fn options(mode: PreviewMode, size: u32) -> PreviewOptions {
    PreviewOptions {
        mode,
        width: size,
        height: size,
        spp: 4,
        background: Background::Solid(Vec3::new(1.0, 0.0, 1.0)),
        ..PreviewOptions::default()
    }
}

fn render(source: &str, opts: &PreviewOptions) -> Result<Image, PreviewError> {
    let m = module(source);
    preview_module(&m, opts, &Environment::default(), &NoProgress, None).map(|p| p.image)
}

/// Covered area in pixels (coverage is the fraction of samples that hit).
fn area(image: &Image) -> f64 {
    image.coverage.iter().map(|&c| f64::from(c) / 255.0).sum()
}

fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/assets")
        .join(name)
}

#[test]
fn zero_height_displacement_matches_the_ray_cast_silhouette() {
    for shape in [ShapeKind::Sphere, ShapeKind::Torus] {
        let flat = render(
            ZERO,
            &PreviewOptions {
                shape,
                ..options(PreviewMode::Flat, 160)
            },
        )
        .unwrap();
        let displaced = render(
            ZERO,
            &PreviewOptions {
                shape,
                ..options(PreviewMode::Displace, 160)
            },
        )
        .unwrap();
        let (a, b) = (area(&flat), area(&displaced));
        assert!(a > 1000.0, "{shape:?}: {a}");
        // The tessellation is a polygonal approximation: within 1 %.
        assert!(
            (a - b).abs() / a < 0.01,
            "{shape:?}: flat {a} vs displaced {b}"
        );
    }
}

#[test]
fn positive_heights_grow_the_silhouette_but_bumps_do_not() {
    let flat = render(BUMPY, &options(PreviewMode::Flat, 160)).unwrap();
    let bump = render(BUMPY, &options(PreviewMode::Bump, 160)).unwrap();
    let displaced = render(BUMPY, &options(PreviewMode::Displace, 160)).unwrap();
    assert_eq!(flat.coverage, bump.coverage);
    // Radius 0.5 grows by 0.02 to 0.06: the disc by at least 8 %.
    assert!(
        area(&displaced) > 1.08 * area(&flat),
        "displaced {} vs flat {}",
        area(&displaced),
        area(&flat)
    );
    // Displaced shading is lit, not background, inside the silhouette.
    let centre = 3 * (80 * 160 + 80);
    assert_ne!(&displaced.rgb[centre..centre + 3], &[255, 0, 255]);
}

#[test]
fn the_compare_strip_shows_displacement_in_its_third_panel() {
    let opts = PreviewOptions {
        compare: true,
        ..options(PreviewMode::Bump, 96)
    };
    let strip = render(BUMPY, &opts).unwrap();
    assert_eq!((strip.width, strip.height), (3 * 96, 96));
    let panel_area = |k: usize| -> f64 {
        (0..96)
            .flat_map(|y| (0..96).map(move |x| y * 3 * 96 + k * 96 + x))
            .map(|i| f64::from(strip.coverage[i]) / 255.0)
            .sum()
    };
    let (flat, bump, displaced) = (panel_area(0), panel_area(1), panel_area(2));
    assert!((flat - bump).abs() < 1e-9, "{flat} vs {bump}");
    assert!(displaced > 1.05 * flat, "{displaced} vs {flat}");
}

#[test]
fn obj_meshes_render_in_every_mode() {
    let mut areas = Vec::new();
    for mode in [
        PreviewMode::Flat,
        PreviewMode::Bump,
        PreviewMode::Normals,
        PreviewMode::Height,
        PreviewMode::Displace,
    ] {
        let opts = PreviewOptions {
            mesh: Some(asset("cube.obj")),
            ..options(mode, 96)
        };
        let image = render(BUMPY, &opts).unwrap();
        assert!(
            area(&image) > 0.1 * 96.0 * 96.0,
            "{mode:?}: {}",
            area(&image)
        );
        areas.push(area(&image));
    }
    // The displaced cube is bigger than the ray-cast one.
    assert!(areas[4] > areas[0], "{areas:?}");
}

#[test]
fn bad_meshes_and_tessellations_are_errors() {
    let missing = PreviewOptions {
        mesh: Some(asset("missing.obj")),
        ..options(PreviewMode::Bump, 32)
    };
    let e = render(BUMPY, &missing).unwrap_err();
    assert!(matches!(e, PreviewError::Mesh(_)), "{e}");
    assert!(e.to_string().contains("missing.obj"), "{e}");
    let no_uvs = PreviewOptions {
        mesh: Some(asset("no_uvs.obj")),
        ..options(PreviewMode::Bump, 32)
    };
    assert!(matches!(
        render(BUMPY, &no_uvs).unwrap_err(),
        PreviewError::Mesh(_)
    ));
    // Over the rasteriser's 2^25 pixels: refused before compiling.
    let huge = options(PreviewMode::Displace, 8192);
    let e = preview_module(
        &module(BUMPY),
        &huge,
        &Environment::default(),
        &NoProgress,
        None,
    )
    .unwrap_err();
    assert!(matches!(e, PreviewError::Options(_)), "{e}");
    assert!(e.to_string().contains("too large"), "{e}");
    assert!(wrinkle_runtime::render::preview::check_options(&huge).is_err());
    for tess in [0, 1, 5000] {
        let opts = PreviewOptions {
            tess: Some(tess),
            ..options(PreviewMode::Displace, 32)
        };
        let e = render(BUMPY, &opts).unwrap_err();
        assert!(matches!(e, PreviewError::Options(_)), "{tess}: {e}");
        assert!(e.to_string().contains("--tess"), "{e}");
    }
}

#[test]
fn supersampling_shrinks_to_fit_the_rasteriser() {
    assert_eq!(displace_supersampling(512, 512, 1), 1);
    assert_eq!(displace_supersampling(512, 512, 4), 2);
    assert_eq!(displace_supersampling(512, 512, 16), 4);
    assert_eq!(displace_supersampling(512, 512, 5), 2);
    // 4096² at 4 spp would be 2^26 sub-pixels: one per pixel instead.
    assert_eq!(displace_supersampling(4096, 4096, 4), 1);
    assert_eq!(displace_supersampling(16384, 16, 4), 1);
}
