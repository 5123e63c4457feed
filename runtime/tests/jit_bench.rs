//! Throughput and compile-time measurements (ignored by default; run with
//! `cargo test --release -p wrinkle-runtime --test jit_bench -- --ignored --nocapture`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod jit_support;

use std::hint::black_box;
use std::time::Instant;

use jit_support::{FnBuilder, module};
use wrinkle_compiler::ir::{BinaryOp, Builtin, ExprId, ParamValues, Type};
use wrinkle_runtime::jit::JitShader;

/// `sum_{k=1..8} sin(u * k + v)`: eight sines per point.
fn sin_heavy() -> wrinkle_compiler::ir::Module {
    let mut f = FnBuilder::entry("height", Type::Float);
    let u = f.u();
    let v = f.v();
    let mut acc: Option<ExprId> = None;
    for k in 1..=8 {
        let kf = f.float(k as f32);
        let uk = f.mul(u, kf);
        let arg = f.add(uk, v);
        let s = f.call(Builtin::Sin, &[arg]);
        acc = Some(match acc {
            None => s,
            Some(a) => f.binary(BinaryOp::Add, a, s),
        });
    }
    module(f.finish(acc.unwrap()), vec![])
}

#[test]
#[ignore]
fn sin_throughput() {
    let m = sin_heavy();
    let jit = JitShader::compile(&m).unwrap();
    let n = 1 << 16;
    let u: Vec<f32> = (0..n).map(|i| i as f32 * 1e-3).collect();
    let v: Vec<f32> = (0..n).map(|i| (i % 97) as f32 * 0.01).collect();
    let mut out = vec![0.0; n];
    let params = ParamValues { values: vec![] };
    let rounds = 200;
    jit.eval_height(&params, &u, &v, &mut out).unwrap();
    let t = Instant::now();
    for _ in 0..rounds {
        jit.eval_height(&params, &u, &v, black_box(&mut out))
            .unwrap();
    }
    let secs = t.elapsed().as_secs_f64();
    let points = (n * rounds) as f64;
    eprintln!(
        "JIT (fma {}): {:.1} M points/s = {:.0} M sin/s (one thread)",
        jit.uses_fma(),
        points / secs / 1e6,
        8.0 * points / secs / 1e6
    );
    let t = Instant::now();
    let mut check = 0.0f32;
    for _ in 0..rounds / 10 {
        for i in 0..n {
            let mut s = 0.0f32;
            for k in 1..=8 {
                s += (u[i] * k as f32 + v[i]).sin();
            }
            out[i] = s;
        }
        check += black_box(&out)[n / 2];
    }
    let secs = t.elapsed().as_secs_f64();
    let points = (n * (rounds / 10)) as f64;
    eprintln!(
        "Rust f32::sin loop: {:.1} M points/s = {:.0} M sin/s ({check})",
        points / secs / 1e6,
        8.0 * points / secs / 1e6
    );
    // Grid across threads.
    let (w, h) = (1024, 1024);
    let mut grad = sin_heavy();
    grad.height_grad = {
        let mut g = FnBuilder::entry("height_grad", Type::Vec3);
        let u = g.u();
        let v = g.v();
        let mut acc: Option<ExprId> = None;
        for k in 1..=8 {
            let kf = g.float(k as f32);
            let uk = g.mul(u, kf);
            let arg = g.add(uk, v);
            let s = g.call(Builtin::Sin, &[arg]);
            acc = Some(match acc {
                None => s,
                Some(a) => g.binary(BinaryOp::Add, a, s),
            });
        }
        let a = acc.unwrap();
        let r = g.compose(&[a, a, a]);
        g.finish(r)
    };
    let jit = JitShader::compile(&grad).unwrap();
    let (mut f0, mut f1, mut f2) = (vec![0.0; w * h], vec![0.0; w * h], vec![0.0; w * h]);
    jit.eval_grad_grid(&params, w, h, &mut f0, &mut f1, &mut f2)
        .unwrap();
    let t = Instant::now();
    for _ in 0..10 {
        jit.eval_grad_grid(&params, w, h, &mut f0, &mut f1, &mut f2)
            .unwrap();
    }
    let secs = t.elapsed().as_secs_f64() / 10.0;
    eprintln!(
        "grid {w}x{h} on {} threads: {:.1} ms, {:.1} M points/s",
        rayon::current_num_threads(),
        secs * 1e3,
        (w * h) as f64 / secs / 1e6
    );
}

#[test]
#[ignore]
fn compile_time_per_instruction() {
    for terms in [8, 64, 512, 4096] {
        let mut f = FnBuilder::entry("height", Type::Float);
        let u = f.u();
        let v = f.v();
        let mut acc = f.float(0.0);
        for k in 0..terms {
            let kf = f.float(k as f32 * 0.1);
            let uk = f.mul(u, kf);
            let arg = f.add(uk, v);
            let s = f.call(
                if k % 2 == 0 {
                    Builtin::Sin
                } else {
                    Builtin::Exp
                },
                &[arg],
            );
            acc = f.binary(BinaryOp::Add, acc, s);
        }
        let exprs = f.f.exprs.len();
        let m = module(f.finish(acc), vec![]);
        let jit = JitShader::compile(&m).unwrap();
        let t = jit.compile_time().height;
        eprintln!(
            "{exprs} IR exprs: height compiled in {:.2} ms ({:.1} µs per IR expr)",
            t.as_secs_f64() * 1e3,
            t.as_secs_f64() * 1e6 / exprs as f64
        );
    }
}

/// The examples: JIT grid throughput (all threads) vs the interpreter.
#[test]
#[ignore]
fn example_throughput() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    files.sort();
    for path in files {
        let src = std::fs::read_to_string(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let m = wrinkle_compiler::compile(&src, &name).unwrap().module;
        let jit = JitShader::compile(&m).unwrap();
        let params = ParamValues::defaults(&m);
        let (w, h) = (256, 256);
        let (mut f, mut du, mut dv) = (vec![0.0; w * h], vec![0.0; w * h], vec![0.0; w * h]);
        let t = Instant::now();
        jit.eval_grad_grid(&params, w, h, &mut f, &mut du, &mut dv)
            .unwrap();
        let jit_s = t.elapsed().as_secs_f64();
        let mut it = wrinkle_compiler::interp::Interpreter::new(&m.height_grad, &params).unwrap();
        let t = Instant::now();
        let samples = 2000;
        for i in 0..samples {
            let u = (i % 256) as f32 / 256.0;
            let v = (i / 256) as f32 / 256.0;
            let r = it
                .eval(&[
                    wrinkle_compiler::interp::Value::Float(u),
                    wrinkle_compiler::interp::Value::Float(v),
                ])
                .unwrap();
            black_box(r);
        }
        let interp_s = t.elapsed().as_secs_f64() / samples as f64 * (w * h) as f64;
        eprintln!(
            "{name}: height_grad {w}x{h}: JIT {:.1} ms ({:.2} M points/s, {} threads), interpreter ~{:.0} ms one thread; compile {:.1} ms",
            jit_s * 1e3,
            (w * h) as f64 / jit_s / 1e6,
            rayon::current_num_threads(),
            interp_s * 1e3,
            jit.compile_time().total.as_secs_f64() * 1e3
        );
    }
}
