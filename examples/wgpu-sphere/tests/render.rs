//! The example renders on a real Vulkan adapter (lavapipe in CI): the
//! background stays the clear colour, the unbumped sphere's centre has the
//! Lambert shade the fragment shader computes by hand, and the ripples
//! visibly change the shading; `--match-preview` draws the library's
//! [`Look::MatchPreview`] image. Without an adapter the tests print that
//! they are skipped and pass, unless `CI=true`.

use wgpu_sphere::{
    AMBIENT, BACKGROUND, LIGHT_DIRECTION, Look, RenderError, RipplesParams, render, render_look,
};

mod support;

use support::{set_runtime_dir, skip};

/// Runs the example binary writing a PNG with `args`; `None` (reported as
/// skipped) when it finds no Vulkan adapter (exit status 2).
fn run_binary(test: &str, args: &[&str]) -> Option<image::RgbaImage> {
    set_runtime_dir();
    let dir = std::env::temp_dir().join(format!("wgpu-sphere-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("sphere.png");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_wgpu-sphere"))
        .arg(&out)
        .args(args)
        .output()
        .unwrap();
    if run.status.code() == Some(2) {
        let stderr = String::from_utf8_lossy(&run.stderr);
        skip(test, &RenderError::NoAdapter(stderr.trim().to_string()));
        return None;
    }
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let image = image::open(&out).expect("a PNG").to_rgba8();
    std::fs::remove_dir_all(&dir).unwrap();
    Some(image)
}

#[test]
fn renders_a_bump_mapped_sphere() {
    set_runtime_dir();
    let size = 128;
    let bumped = match render(&RipplesParams::default(), size) {
        Ok(image) => image,
        Err(e) => return skip("renders_a_bump_mapped_sphere", &e),
    };
    let flat = render(
        &RipplesParams {
            amp: 0.0,
            ..Default::default()
        },
        size,
    )
    .expect("a second render");
    assert_eq!(bumped.dimensions(), (size, size));

    for (x, y) in [(0, 0), (size - 1, 0), (0, size - 1), (size - 1, size - 1)] {
        assert_eq!(bumped.get_pixel(x, y).0, BACKGROUND, "corner ({x}, {y})");
    }
    // The centre faces the camera: n = (0, 0, 1) and uv = (0.5, 0.5), where
    // the albedo is 0.9. (Only unbumped: the ripples are a cone at the
    // centre, so a pixel next to it is already tilted.)
    let diffuse = LIGHT_DIRECTION[2];
    let expected = 0.9 * (AMBIENT + (1.0 - AMBIENT) * diffuse) * 255.0;
    let centre = flat.get_pixel(size / 2, size / 2).0;
    for c in &centre[..3] {
        assert!(
            (f32::from(*c) - expected).abs() <= 3.0,
            "centre {centre:?}, expected about {expected}"
        );
    }
    // The ripples change the shading over much of the sphere.
    let mut changed = 0;
    let mut on_sphere = 0;
    for (a, b) in bumped.pixels().zip(flat.pixels()) {
        if b.0 != BACKGROUND {
            on_sphere += 1;
            if (i32::from(a.0[0]) - i32::from(b.0[0])).abs() > 8 {
                changed += 1;
            }
        }
    }
    let area = on_sphere as f32 / (size * size) as f32;
    // A disc of radius 0.9 (in clip units) covers 0.9² π / 4 of the image.
    assert!(
        (area - 0.81 * std::f32::consts::PI / 4.0).abs() < 0.03,
        "sphere covers {area}"
    );
    assert!(
        changed * 5 > on_sphere,
        "only {changed} of {on_sphere} sphere pixels changed by the bumps"
    );
}

#[test]
fn the_binary_writes_a_png() {
    let args = ["--size", "64", "--freq", "80"];
    let Some(image) = run_binary("the_binary_writes_a_png", &args) else {
        return;
    };
    assert_eq!(image.dimensions(), (64, 64));
    assert_eq!(image.get_pixel(0, 0).0, BACKGROUND);
}

#[test]
fn the_binary_draws_the_preview_look_on_request() {
    let args = ["--size", "64", "--match-preview"];
    let Some(written) = run_binary("the_binary_draws_the_preview_look_on_request", &args) else {
        return;
    };
    let expected = render_look(&RipplesParams::default(), 64, Look::MatchPreview).unwrap();
    let demo = render(&RipplesParams::default(), 64).unwrap();
    assert!(written == expected, "the PNG is not the MatchPreview image");
    assert!(written != demo, "--match-preview drew the demo look");
}
