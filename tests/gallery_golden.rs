//! Golden images: a few gallery renders (`docs/gallery/*.png`, made by
//! `scripts/gallery.sh` with the preview's defaults at 256×256) are
//! re-rendered through the library and compared with a tolerance, so a
//! change to the shapes, camera, shading, sampling or the JIT that moves the
//! pictures is noticed. Small numeric drift (a JIT approximation within the
//! SPEC's 1e-5) passes; regenerate with `scripts/gallery.sh NAME` when a
//! change is intended.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use wrinkle_runtime::render::env::Environment;
use wrinkle_runtime::render::preview::{PreviewOptions, preview_source};
use wrinkle_runtime::render::raycast::NoProgress;

const SIZE: u32 = 256;

fn check(name: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read(root.join("examples").join(format!("{name}.bump"))).unwrap();
    let opts = PreviewOptions {
        width: SIZE,
        height: SIZE,
        ..PreviewOptions::default()
    };
    let image = preview_source(
        &source,
        name,
        &opts,
        &Environment::default(),
        &NoProgress,
        None,
    )
    .unwrap()
    .image;
    let golden = image::open(root.join("docs/gallery").join(format!("{name}.png")))
        .unwrap()
        .to_rgb8();
    assert_eq!(golden.dimensions(), (SIZE, SIZE), "{name}: golden size");
    if let Err(why) = compare(&image.rgb, golden.as_raw()) {
        panic!(
            "{name}: differs from docs/gallery/{name}.png: {why} \
             (run scripts/gallery.sh {name} if the change is intended)"
        );
    }
}

/// Passes when the mean channel difference is at most half a level and at
/// most one channel in a thousand is off by more than 8 levels.
fn compare(rendered: &[u8], golden: &[u8]) -> Result<(), String> {
    if rendered.len() != golden.len() {
        return Err(format!("{} vs {} channels", rendered.len(), golden.len()));
    }
    let mut total = 0u64;
    let mut far = 0usize;
    for (a, b) in rendered.iter().zip(golden) {
        let d = a.abs_diff(*b);
        total += u64::from(d);
        if d > 8 {
            far += 1;
        }
    }
    let channels = rendered.len();
    let mean = total as f64 / channels as f64;
    if mean <= 0.5 && far * 1000 <= channels {
        Ok(())
    } else {
        Err(format!(
            "mean |Δ| {mean:.3} levels, {far} of {channels} channels off by more than 8"
        ))
    }
}

#[test]
fn bricks_matches_its_gallery_image() {
    check("bricks");
}

#[test]
fn golf_ball_matches_its_gallery_image() {
    check("golf_ball");
}

#[test]
fn rock_matches_its_gallery_image() {
    check("rock");
}

#[test]
fn the_comparison_catches_a_different_picture() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bricks = image::open(root.join("docs/gallery/bricks.png"))
        .unwrap()
        .to_rgb8();
    let rock = image::open(root.join("docs/gallery/rock.png"))
        .unwrap()
        .to_rgb8();
    assert!(compare(bricks.as_raw(), bricks.as_raw()).is_ok());
    assert!(compare(bricks.as_raw(), rock.as_raw()).is_err());
    // A one-level shift of every channel is too much on average...
    let shifted: Vec<u8> = bricks
        .as_raw()
        .iter()
        .map(|&c| c.saturating_add(1))
        .collect();
    assert!(compare(&shifted, bricks.as_raw()).is_err());
    // ...while a few far-off channels (one in 2000) alone pass.
    let mut spotted = bricks.as_raw().clone();
    for c in spotted.iter_mut().step_by(2000) {
        *c = c.wrapping_add(128);
    }
    assert!(compare(&spotted, bricks.as_raw()).is_ok());
}
