//! CPU (JIT) and GPU (WGSL bake kernel through wgpu) bakes agree within one
//! step per channel, heights to SPEC tolerance, for analytic shaders and the
//! examples, in both conventions, with params and albedo. Without a Vulkan
//! adapter each test prints that it is skipped and passes, unless `CI=true`,
//! where it fails.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod bake_support;

use bake_support::{example, module};
use wrinkle_compiler::ir::{ConstValue, Module, ParamValues};
use wrinkle_runtime::jit::JitShader;
use wrinkle_runtime::render::bake::{BakeOptions, BakedMaps, Convention, bake_cpu, bake_gpu_on};
use wrinkle_runtime::render::gpu::{Gpu, open_for_test};

fn gpu(test: &str) -> Option<Gpu> {
    open_for_test(test).unwrap_or_else(|e| panic!("{test}: {e}"))
}

/// Per channel within one step; heights within 1e-5 relative to `height_scale`.
fn assert_agree(cpu: &BakedMaps, gpu: &BakedMaps, height_scale: f32, what: &str) {
    assert_eq!((cpu.width, cpu.height), (gpu.width, gpu.height));
    let mut exact = 0;
    for (k, (a, b)) in cpu.normals.iter().zip(&gpu.normals).enumerate() {
        for c in 0..3 {
            assert!(
                a[c].abs_diff(b[c]) <= 1,
                "{what}: pixel {k} normal CPU {a:?} GPU {b:?}"
            );
        }
        exact += usize::from(a == b);
    }
    assert!(
        exact * 100 >= cpu.normals.len() * 95,
        "{what}: only {exact} of {} normals identical",
        cpu.normals.len()
    );
    for (k, (a, b)) in cpu.heights.iter().zip(&gpu.heights).enumerate() {
        let tolerance = (1e-5 * a.abs()).max(1e-5 * height_scale).max(1e-6);
        assert!(
            (a - b).abs() <= tolerance,
            "{what}: pixel {k} height CPU {a} GPU {b}"
        );
    }
    match (&cpu.albedo, &gpu.albedo) {
        (None, None) => {}
        (Some(a), Some(b)) => {
            for (k, (x, y)) in a.iter().zip(b).enumerate() {
                for c in 0..3 {
                    assert!(
                        x[c].abs_diff(y[c]) <= 1,
                        "{what}: pixel {k} albedo CPU {x:?} GPU {y:?}"
                    );
                }
            }
        }
        _ => panic!("{what}: albedo baked on one side only"),
    }
}

/// [`both`] for a source with default params.
fn both_source(gpu: &Gpu, source: &str, opts: &BakeOptions) -> (BakedMaps, BakedMaps) {
    let m = module(source);
    both(gpu, &m, &ParamValues::defaults(&m), opts)
}

fn both(gpu: &Gpu, m: &Module, params: &ParamValues, opts: &BakeOptions) -> (BakedMaps, BakedMaps) {
    let shader = JitShader::compile(m).unwrap();
    let cpu = bake_cpu(&shader, params, opts).unwrap();
    let on_gpu = bake_gpu_on(gpu, m, params, opts).unwrap();
    (cpu, on_gpu)
}

#[test]
fn analytic_shaders_agree_with_the_cpu() {
    let Some(gpu) = gpu("analytic_shaders_agree_with_the_cpu") else {
        return;
    };
    let shaders = [
        "fn height(u: float, v: float) -> float { return 0.1 * u * v; }",
        "fn height(u: float, v: float) -> float { return 0.05 * sin(6.2831853 * u); }",
        "fn height(u: float, v: float) -> float { let d = vec2(u, v) - 0.5; return 0.3 * dot(d, d); }",
        "fn height(u: float, v: float) -> float { return 0.0; }
         fn albedo(u: float, v: float) -> vec3 { return vec3(u, 1.5 * v - 0.2, 0.5); }",
    ];
    for source in shaders {
        let m = module(source);
        for convention in [Convention::OpenGl, Convention::DirectX] {
            let opts = BakeOptions {
                scale: 1.5,
                convention,
                albedo: m.albedo.is_some(),
                ..BakeOptions::new(37, 23)
            };
            let (cpu, on_gpu) = both(&gpu, &m, &ParamValues::defaults(&m), &opts);
            assert_agree(&cpu, &on_gpu, 0.1, source);
        }
    }
    // The flat shader is exactly flat on the GPU too.
    let flat = "fn height(u: float, v: float) -> float { return 0.25; }";
    let (_, on_gpu) = both_source(&gpu, flat, &BakeOptions::new(9, 9));
    assert!(on_gpu.normals.iter().all(|&n| n == [128, 128, 255]));
}

/// Found by an audit: the GPU computed `v = 1 - (j + 0.5)/H` in f32 (two
/// roundings, 1-2 ulps off in 40% of rows), which moved discontinuities a
/// pixel; and it normalized the normal in f32, so gradients whose squares
/// overflow, tiny gradients with a tiny scale and non-finite gradients gave
/// (128, 128, 128) where the CPU gives the direction or a flat normal.
#[test]
fn pixel_centres_and_extreme_gradients_match_the_cpu() {
    let Some(gpu) = gpu("pixel_centres_and_extreme_gradients_match_the_cpu") else {
        return;
    };
    // The sample points themselves, bit for bit (heights are u and v).
    for (w, h) in [(1, 1000), (1000, 1), (7, 5)] {
        for source in [
            "fn height(u: float, v: float) -> float { return v; }",
            "fn height(u: float, v: float) -> float { return u; }",
        ] {
            let (cpu, on_gpu) = both_source(&gpu, source, &BakeOptions::new(w, h));
            for (k, (a, b)) in cpu.heights.iter().zip(&on_gpu.heights).enumerate() {
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "{w}x{h} {source}: pixel {k}: {a} vs {b}"
                );
            }
        }
    }
    let step = "fn height(u: float, v: float) -> float { return step(v, 0.1); }";
    let (cpu, on_gpu) = both_source(&gpu, step, &BakeOptions::new(1, 5));
    assert_eq!(cpu.heights, on_gpu.heights);
    let extreme = [
        (
            "fn height(u: float, v: float) -> float { return u * 3.0e19; }",
            1.0,
        ),
        (
            "fn height(u: float, v: float) -> float { return v * 1.0e38 * 10.0; }",
            1.0,
        ),
        (
            "fn height(u: float, v: float) -> float { return v * (u - u) / (u - u); }",
            1.0,
        ),
        (
            "fn height(u: float, v: float) -> float { return u * 1.0e-30; }",
            1.0e-30,
        ),
    ];
    for (source, scale) in extreme {
        let m = module(source);
        let opts = BakeOptions {
            scale,
            ..BakeOptions::new(5, 3)
        };
        let (cpu, on_gpu) = both(&gpu, &m, &ParamValues::defaults(&m), &opts);
        for (k, (a, b)) in cpu.normals.iter().zip(&on_gpu.normals).enumerate() {
            for c in 0..3 {
                assert!(
                    a[c].abs_diff(b[c]) <= 1,
                    "{source}: pixel {k} normal CPU {a:?} GPU {b:?}"
                );
            }
        }
    }
}

#[test]
fn examples_agree_with_the_cpu() {
    let Some(gpu) = gpu("examples_agree_with_the_cpu") else {
        return;
    };
    for name in ["ripples.bump", "rock.bump", "bricks.bump"] {
        let m = example(name);
        let opts = BakeOptions {
            albedo: m.albedo.is_some(),
            ..BakeOptions::new(72, 40)
        };
        let (cpu, on_gpu) = both(&gpu, &m, &ParamValues::defaults(&m), &opts);
        let scale = cpu.heights.iter().fold(0.0f32, |m, h| m.max(h.abs()));
        assert_agree(&cpu, &on_gpu, scale, name);
        assert!(
            cpu.normals.iter().any(|n| n[0] < 110 || n[0] > 146),
            "{name} is not flat"
        );
    }
}

#[test]
fn params_reach_the_gpu() {
    let Some(gpu) = gpu("params_reach_the_gpu") else {
        return;
    };
    let m = module(
        "param amp: float = 0.0;
         param tilt: vec2 = vec2(0.0, 0.0);
         fn height(u: float, v: float) -> float { return amp * sin(9.0 * u) + tilt.x * u + tilt.y * v; }",
    );
    let params = ParamValues {
        values: vec![
            ConstValue::Float(vec![0.07]),
            ConstValue::Float(vec![0.2, -0.3]),
        ],
    };
    let (cpu, on_gpu) = both(&gpu, &m, &params, &BakeOptions::new(31, 17));
    assert_agree(&cpu, &on_gpu, 0.5, "params");
    assert!(
        on_gpu.normals.iter().all(|n| n[1] > 128),
        "tilt.y < 0 leans green up"
    );
}
