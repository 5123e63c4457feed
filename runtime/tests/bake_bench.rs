//! Bake timings (ignored by default; run with
//! `cargo test --release -p wrinkle-runtime --test bake_bench -- --ignored --nocapture`):
//! JIT throughput of `height` and `height_grad` for examples/rock.bump on
//! one thread and on all, the bake itself, and PNG encoding of a 4096²
//! normal map with each compression setting.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod bake_support;

use std::time::Instant;

use bake_support::example;
use wrinkle_compiler::ir::ParamValues;
use wrinkle_runtime::jit::JitShader;
use wrinkle_runtime::render::bake::{BakeOptions, bake_cpu, write_height_png16, write_rgb_png};

#[test]
#[ignore]
fn rock_throughput() {
    let m = example("rock.bump");
    let t = Instant::now();
    let shader = JitShader::compile(&m).unwrap();
    eprintln!("JIT compile: {:.3} s", t.elapsed().as_secs_f64());
    let params = ParamValues::defaults(&m);
    let n = 1 << 16;
    let u: Vec<f32> = (0..n).map(|k| (k % 256) as f32 / 256.0).collect();
    let v: Vec<f32> = (0..n).map(|k| (k / 256) as f32 / 256.0).collect();
    let (mut f, mut du, mut dv) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let t = Instant::now();
    shader.eval_height(&params, &u, &v, &mut f).unwrap();
    let height = n as f64 / t.elapsed().as_secs_f64() / 1e6;
    let t = Instant::now();
    shader
        .eval_grad(&params, &u, &v, &mut f, &mut du, &mut dv)
        .unwrap();
    let grad = n as f64 / t.elapsed().as_secs_f64() / 1e6;
    eprintln!("one thread: height {height:.2} M points/s, height_grad {grad:.2} M points/s");
    let side = 1024;
    let t = Instant::now();
    let maps = bake_cpu(&shader, &params, &BakeOptions::new(side, side)).unwrap();
    let secs = t.elapsed().as_secs_f64();
    eprintln!(
        "bake {side}²: {secs:.3} s on {} threads = {:.2} M pixels/s; 4096² would take {:.1} s",
        rayon::current_num_threads(),
        f64::from(side * side) / secs / 1e6,
        secs * 16.0
    );
    let t = Instant::now();
    let mut out = Vec::new();
    write_rgb_png(&mut out, side, side, &maps.normals).unwrap();
    eprintln!(
        "normal PNG {side}²: {:.3} s, {} bytes",
        t.elapsed().as_secs_f64(),
        out.len()
    );
}

#[test]
#[ignore]
fn png_encoding_4096() {
    // A smooth but varied field: the normal map of overlapping sines.
    let side = 4096u32;
    let pixels: Vec<[u8; 3]> = (0..side * side)
        .map(|k| {
            let (i, j) = ((k % side) as f32, (k / side) as f32);
            let a = (i * 0.013).sin() * (j * 0.021).cos() + 0.3 * (i * 0.11 + j * 0.07).sin();
            let b = (i * 0.017).cos() * (j * 0.009).sin();
            [
                (128.0 + 90.0 * a) as u8,
                (128.0 + 90.0 * b) as u8,
                (230.0 + 20.0 * a * b) as u8,
            ]
        })
        .collect();
    let t = Instant::now();
    let mut out = Vec::with_capacity(64 << 20);
    write_rgb_png(&mut out, side, side, &pixels).unwrap();
    eprintln!(
        "normal PNG 4096² (the bake's setting): {:.3} s, {:.1} MB",
        t.elapsed().as_secs_f64(),
        out.len() as f64 / 1e6
    );
    for (name, compression, filter) in [
        (
            "fdeflate + Up",
            png::DeflateCompression::FdeflateUltraFast,
            png::Filter::Up,
        ),
        (
            "fdeflate + Adaptive",
            png::DeflateCompression::FdeflateUltraFast,
            png::Filter::Adaptive,
        ),
        (
            "fdeflate + Paeth",
            png::DeflateCompression::FdeflateUltraFast,
            png::Filter::Paeth,
        ),
        (
            "zlib level 1 + Up",
            png::DeflateCompression::Level(1),
            png::Filter::Up,
        ),
        (
            "stored",
            png::DeflateCompression::NoCompression,
            png::Filter::NoFilter,
        ),
    ] {
        let t = Instant::now();
        let mut out = Vec::with_capacity(64 << 20);
        let mut encoder = png::Encoder::new(&mut out, side, side);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_deflate_compression(compression);
        encoder.set_filter(filter);
        let mut writer = encoder.write_header().unwrap();
        writer.write_image_data(pixels.as_flattened()).unwrap();
        writer.finish().unwrap();
        eprintln!(
            "  {name}: {:.3} s, {:.1} MB",
            t.elapsed().as_secs_f64(),
            out.len() as f64 / 1e6
        );
    }
    let heights: Vec<f32> = pixels.iter().map(|p| f32::from(p[0]) * 0.001).collect();
    let t = Instant::now();
    let mut out = Vec::new();
    write_height_png16(&mut out, side, side, &heights).unwrap();
    eprintln!(
        "height PNG 4096²: {:.3} s, {:.1} MB",
        t.elapsed().as_secs_f64(),
        out.len() as f64 / 1e6
    );
}
