//! Preview speed on the examples (ignored by default; run with
//! `cargo test --release -p wrinkle-runtime --test preview_bench -- --ignored --nocapture`).
//! Prints the JIT's cost per point for each entry point on one thread and
//! the whole 1024×1024, 4 spp sphere render with its phases.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::Instant;

use wrinkle_compiler::ir::ParamValues;
use wrinkle_runtime::jit::JitShader;
use wrinkle_runtime::render::env::Environment;
use wrinkle_runtime::render::preview::{PreviewOptions, preview_module};
use wrinkle_runtime::render::raycast::NoProgress;

fn example(name: &str) -> wrinkle_compiler::ir::Module {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples")
        .join(name);
    let src = std::fs::read_to_string(&path).unwrap();
    wrinkle_compiler::compile(&src, name).unwrap().module
}

#[test]
#[ignore]
fn jit_cost_per_point() {
    for name in [
        "rock.bump",
        "ripples.bump",
        "bricks.bump",
        "cobblestones.bump",
        "marble.bump",
        "hex_tiles.bump",
    ] {
        let m = example(name);
        let params = ParamValues::defaults(&m);
        let jit = JitShader::compile(&m).unwrap();
        let n = 1 << 15;
        let u: Vec<f32> = (0..n).map(|i| (i % 181) as f32 / 181.0).collect();
        let v: Vec<f32> = (0..n).map(|i| (i / 181) as f32 / 181.0).collect();
        let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let t = Instant::now();
        for chunk in 0..n / 4096 {
            let r = chunk * 4096..(chunk + 1) * 4096;
            jit.eval_grad(
                &params,
                &u[r.clone()],
                &v[r.clone()],
                &mut a[r.clone()],
                &mut b[r.clone()],
                &mut c[r],
            )
            .unwrap();
        }
        let grad = t.elapsed().as_secs_f64() / n as f64;
        let albedo = if m.albedo.is_some() {
            let t = Instant::now();
            jit.eval_albedo(&params, &u, &v, &mut a, &mut b, &mut c)
                .unwrap();
            Some(t.elapsed().as_secs_f64() / n as f64)
        } else {
            None
        };
        eprintln!(
            "{name}: height_grad {:.2} µs/point, albedo {} (one thread; compile {:.0} ms)",
            grad * 1e6,
            albedo.map_or("-".to_string(), |s| format!("{:.2} µs/point", s * 1e6)),
            jit.compile_time().total.as_secs_f64() * 1e3
        );
    }
}

#[test]
#[ignore]
fn rock_sphere_1024() {
    let m = example("rock.bump");
    let env = Environment::default();
    for rate in [None, Some(1)] {
        let opts = PreviewOptions {
            width: 1024,
            height: 1024,
            spp: 4,
            shading_rate: rate,
            ..PreviewOptions::default()
        };
        let t = Instant::now();
        let p = preview_module(&m, &opts, &env, &NoProgress, None).unwrap();
        eprintln!(
            "rock 1024² 4 spp, shading rate {rate:?}: {} ({:.0} ms in all, {} threads)",
            p.timings,
            t.elapsed().as_secs_f64() * 1e3,
            rayon::current_num_threads()
        );
    }
}
