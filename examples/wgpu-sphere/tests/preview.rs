//! The `--match-preview` look against the CPU preview: the same shader and
//! params rendered by wgpu (lavapipe in CI) and by `wrinkle preview`'s ray
//! caster (`wrinkle_runtime::render::preview`, with the options of
//! `matching::PREVIEW_ARGS`: bump mode, one sample per pixel, tiling 1,1,
//! the clear colour as background) agree within 1.5 levels per channel on
//! average and within 8 levels on 99% of the pixels, while a 10% change of
//! one param fails that tolerance. Without an adapter the test prints that
//! it is skipped and passes, unless `CI=true`.

use glam::Vec3;
use wgpu_sphere::{BACKGROUND, Look, RipplesParams, render_look};
use wrinkle_runtime::render::env::Environment;
use wrinkle_runtime::render::preview::{self, PreviewMode, PreviewOptions};
use wrinkle_runtime::render::raycast::{Background, NoProgress};

const SIZE: u32 = 256;
const SOURCE: &str = include_str!("../shaders/ripples.bump");

mod support;

use support::{set_runtime_dir, skip};

/// The CPU preview of ripples.bump with `params` (`NAME=VALUE`), RGB.
fn cpu_preview(params: &[&str]) -> Vec<u8> {
    let options = PreviewOptions {
        mode: PreviewMode::Bump,
        width: SIZE,
        height: SIZE,
        spp: 1,
        tiling: Some(glam::Vec2::ONE),
        background: Background::Solid(Vec3::from_array(
            [BACKGROUND[0], BACKGROUND[1], BACKGROUND[2]].map(|c| f32::from(c) / 255.0),
        )),
        params: params.iter().map(|p| p.to_string()).collect(),
        ..PreviewOptions::default()
    };
    let rendered = preview::preview_source(
        SOURCE.as_bytes(),
        "ripples.bump",
        &options,
        &Environment::default(),
        &NoProgress,
        None,
    )
    .unwrap_or_else(|e| panic!("the CPU preview failed: {e}"));
    assert_eq!((rendered.image.width, rendered.image.height), (SIZE, SIZE));
    rendered.image.rgb
}

/// Mean absolute difference per channel (in 8-bit levels), the fraction
/// of pixels whose channels all differ by at most 8 levels, and the
/// largest difference.
fn compare(gpu: &image::RgbaImage, cpu: &[u8]) -> ([f64; 3], f64, u32) {
    let mut sum = [0u64; 3];
    let mut close = 0u64;
    let mut largest = 0;
    for (g, c) in gpu.pixels().zip(cpu.chunks(3)) {
        let mut worst = 0;
        for k in 0..3 {
            let d = (i32::from(g.0[k]) - i32::from(c[k])).unsigned_abs();
            sum[k] += u64::from(d);
            worst = worst.max(d);
        }
        largest = largest.max(worst);
        if worst <= 8 {
            close += 1;
        }
    }
    let n = f64::from(SIZE * SIZE);
    (sum.map(|s| s as f64 / n), close as f64 / n, largest)
}

fn within_tolerance((mean, close, _): ([f64; 3], f64, u32)) -> bool {
    mean.iter().all(|&m| m <= 1.5) && close >= 0.99
}

#[test]
fn the_gpu_image_agrees_with_the_cpu_preview() {
    set_runtime_dir();
    let params = RipplesParams {
        freq: 40.0,
        amp: 0.04,
        ..Default::default()
    };
    let gpu = match render_look(&params, SIZE, Look::MatchPreview) {
        Ok(image) => image,
        Err(e) => return skip("the_gpu_image_agrees_with_the_cpu_preview", &e),
    };
    assert_eq!(gpu.dimensions(), (SIZE, SIZE));

    let same = compare(&gpu, &cpu_preview(&["freq=40", "amp=0.04"]));
    eprintln!(
        "same shader and params: mean |Δ| per channel {:.3?} levels, {:.4}% of pixels within 8, largest {}",
        same.0,
        100.0 * same.1,
        same.2
    );
    assert!(
        within_tolerance(same),
        "the GPU and CPU images differ: {same:?}"
    );

    // The sphere is really there (and lit) in both: a quarter of the
    // image or more is not the background.
    let on_sphere = gpu.pixels().filter(|p| p.0 != BACKGROUND).count();
    assert!(
        on_sphere * 4 > (SIZE * SIZE) as usize,
        "only {on_sphere} sphere pixels"
    );

    // The tolerance tells shaders apart: 10% more ripples fails it.
    let other = compare(&gpu, &cpu_preview(&["freq=44", "amp=0.04"]));
    eprintln!(
        "freq 44 on the CPU: mean |Δ| per channel {:.3?} levels, {:.4}% of pixels within 8, largest {}",
        other.0,
        100.0 * other.1,
        other.2
    );
    assert!(
        !within_tolerance(other),
        "a different freq passes the tolerance: {other:?}"
    );
}
