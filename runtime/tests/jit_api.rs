//! The safe `JitShader` API: length and param checks as typed errors, any
//! point count, the threaded grid helper, compile times and invalid IR.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod jit_support;

use jit_support::{FnBuilder, module, param};
use wrinkle_compiler::ir::{Builtin, ConstValue, ExprId, Module, ParamValues, Type};
use wrinkle_runtime::jit::{Entry, JitError, JitOptions, JitShader, pixel_u, pixel_v};

/// height = sin(u * k) + v; height_grad = (height, k*cos(u*k), 1); albedo = (u, v, k).
fn sample_module() -> Module {
    let mut h = FnBuilder::entry("height", Type::Float);
    let u = h.u();
    let v = h.v();
    let k = h.param(0, Type::Float);
    let uk = h.mul(u, k);
    let s = h.call(Builtin::Sin, &[uk]);
    let r = h.add(s, v);
    let height = h.finish(r);

    let mut g = FnBuilder::entry("height_grad", Type::Vec3);
    let u = g.u();
    let v = g.v();
    let k = g.param(0, Type::Float);
    let uk = g.mul(u, k);
    let s = g.call(Builtin::Sin, &[uk]);
    let f = g.add(s, v);
    let c = g.call(Builtin::Cos, &[uk]);
    let du = g.mul(k, c);
    let one = g.float(1.0);
    let r = g.compose(&[f, du, one]);
    let grad = g.finish(r);

    let mut a = FnBuilder::entry("albedo", Type::Vec3);
    let u = a.u();
    let v = a.v();
    let k = a.param(0, Type::Float);
    let r = a.compose(&[u, v, k]);
    let albedo = a.finish(r);

    let mut m = module(
        height,
        vec![param("k", Type::Float, ConstValue::Float(vec![3.0]))],
    );
    m.height_grad = grad;
    m.albedo = Some(albedo);
    m
}

fn k(x: f32) -> ParamValues {
    ParamValues {
        values: vec![ConstValue::Float(vec![x])],
    }
}

#[test]
fn shader_is_send_and_sync() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<JitShader>();
}

#[test]
fn any_point_count_matches_per_point_results() {
    let m = sample_module();
    let jit = JitShader::compile(&m).unwrap();
    let params = k(2.5);
    let n = 37;
    let u: Vec<f32> = (0..n).map(|i| i as f32 * 0.37 - 5.0).collect();
    let v: Vec<f32> = (0..n).map(|i| i as f32 * -0.11).collect();
    let mut all = vec![0.0; n];
    jit.eval_height(&params, &u, &v, &mut all).unwrap();
    for count in 0..n {
        let mut out = vec![f32::NAN; count];
        jit.eval_height(&params, &u[..count], &v[..count], &mut out)
            .unwrap();
        assert_eq!(out, all[..count], "n = {count}");
    }
    for i in 0..n {
        let want = (u[i] * 2.5).sin() + v[i];
        assert!((all[i] - want).abs() <= 1e-5 * want.abs().max(0.1), "{i}");
    }
}

#[test]
fn albedo_and_grad_outputs() {
    let jit = JitShader::compile(&sample_module()).unwrap();
    let u = [0.25f32, 0.5, 0.75, 1.0, 1.25];
    let v = [1.0f32, 2.0, 3.0, 4.0, 5.0];
    let (mut r, mut g, mut b) = ([0.0; 5], [0.0; 5], [0.0; 5]);
    jit.eval_albedo(&k(7.0), &u, &v, &mut r, &mut g, &mut b)
        .unwrap();
    assert_eq!(r, u);
    assert_eq!(g, v);
    assert_eq!(b, [7.0; 5]);
    let (mut f, mut du, mut dv) = ([0.0; 5], [0.0; 5], [0.0; 5]);
    jit.eval_grad(&k(2.0), &u, &v, &mut f, &mut du, &mut dv)
        .unwrap();
    for i in 0..5 {
        assert!((du[i] - 2.0 * (2.0 * u[i]).cos()).abs() < 1e-6);
        assert_eq!(dv[i], 1.0);
    }
}

#[test]
fn length_and_param_errors_are_typed() {
    let jit = JitShader::compile(&sample_module()).unwrap();
    let u = [0.0f32; 8];
    let mut out = [0.0f32; 8];
    // u and v disagree.
    let e = jit.eval_height(&k(1.0), &u, &u[..7], &mut out).unwrap_err();
    assert!(matches!(e, JitError::Length(_)), "{e}");
    // Output too short / too long.
    let e = jit.eval_height(&k(1.0), &u, &u, &mut out[..3]).unwrap_err();
    assert!(matches!(e, JitError::Length(_)), "{e}");
    let (mut a, mut b, mut c) = ([0.0f32; 8], [0.0f32; 9], [0.0f32; 8]);
    let e = jit
        .eval_grad(&k(1.0), &u, &u, &mut a, &mut b, &mut c)
        .unwrap_err();
    assert!(matches!(e, JitError::Length(_)), "{e}");
    // Wrong number of outputs through the general entry.
    let e = jit
        .eval(Entry::HeightGrad, &k(1.0), &u, &u, &mut [&mut a[..]])
        .unwrap_err();
    assert!(matches!(e, JitError::Length(_)), "{e}");
    // Params: missing, wrong type, wrong width.
    for bad in [
        ParamValues { values: vec![] },
        ParamValues {
            values: vec![ConstValue::Int(1)],
        },
        ParamValues {
            values: vec![ConstValue::Float(vec![1.0, 2.0])],
        },
        ParamValues {
            values: vec![ConstValue::Float(vec![1.0]), ConstValue::Bool(true)],
        },
    ] {
        let e = jit.eval_height(&bad, &u, &u, &mut out).unwrap_err();
        assert!(matches!(e, JitError::Params(_)), "{e}");
    }
    // No albedo.
    let mut m = sample_module();
    m.albedo = None;
    let jit = JitShader::compile(&m).unwrap();
    assert!(!jit.has_entry(Entry::Albedo));
    let (mut r, mut g, mut b) = ([0.0f32; 8], [0.0f32; 8], [0.0f32; 8]);
    let e = jit
        .eval_albedo(&k(1.0), &u, &u, &mut r, &mut g, &mut b)
        .unwrap_err();
    assert_eq!(e, JitError::MissingEntry("albedo"));
    assert!(jit.compile_time().albedo.is_none());
}

/// `compile_entries` compiles only what it is asked for: the others are a
/// `MissingEntry`, and what is compiled evaluates as with `compile`.
#[test]
fn only_the_requested_entries_are_compiled() {
    let m = sample_module();
    let full = JitShader::compile(&m).unwrap();
    let jit = JitShader::compile_entries(&m, JitOptions::FAST, &[Entry::HeightGrad]).unwrap();
    assert!(jit.has_entry(Entry::HeightGrad));
    assert!(!jit.has_entry(Entry::Height));
    assert!(!jit.has_entry(Entry::Albedo));
    let u: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect();
    let mut out = vec![0.0f32; 9];
    let e = jit.eval_height(&k(3.0), &u, &u, &mut out).unwrap_err();
    assert_eq!(e, JitError::MissingEntry("height"));
    let (mut r, mut g, mut b) = (vec![0.0f32; 9], vec![0.0f32; 9], vec![0.0f32; 9]);
    let e = jit
        .eval_albedo(&k(3.0), &u, &u, &mut r, &mut g, &mut b)
        .unwrap_err();
    assert_eq!(e, JitError::MissingEntry("albedo"));
    let (mut f, mut du, mut dv) = (vec![0.0f32; 9], vec![0.0f32; 9], vec![0.0f32; 9]);
    jit.eval_grad(&k(3.0), &u, &u, &mut f, &mut du, &mut dv)
        .unwrap();
    let (mut f2, mut du2, mut dv2) = (vec![0.0f32; 9], vec![0.0f32; 9], vec![0.0f32; 9]);
    full.eval_grad(&k(3.0), &u, &u, &mut f2, &mut du2, &mut dv2)
        .unwrap();
    for i in 0..9 {
        // Fast sin/cos against the precise default: a few ulps at most.
        assert!((f[i] - f2[i]).abs() <= 1e-6 * f2[i].abs().max(1.0));
        assert!((du[i] - du2[i]).abs() <= 1e-6 * du2[i].abs().max(1.0));
        assert_eq!(dv[i], dv2[i]);
    }
    assert!(jit.compile_time().height.is_zero());
}

#[test]
fn grid_matches_pointwise_evaluation() {
    let jit = JitShader::compile(&sample_module()).unwrap();
    let params = k(11.0);
    for (w, h) in [(1, 1), (3, 2), (17, 9), (64, 33), (0, 5), (5, 0)] {
        let n = w * h;
        let (mut f, mut du, mut dv) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        jit.eval_grad_grid(&params, w, h, &mut f, &mut du, &mut dv)
            .unwrap();
        let mut u = Vec::with_capacity(n);
        let mut v = Vec::with_capacity(n);
        for j in 0..h {
            for i in 0..w {
                u.push(((i as f64 + 0.5) / w as f64) as f32);
                v.push((1.0 - (j as f64 + 0.5) / h as f64) as f32);
            }
        }
        let (mut f2, mut du2, mut dv2) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        jit.eval_grad(&params, &u, &v, &mut f2, &mut du2, &mut dv2)
            .unwrap();
        assert_eq!(f, f2, "{w}x{h}");
        assert_eq!(du, du2, "{w}x{h}");
        assert_eq!(dv, dv2, "{w}x{h}");
    }
    // Pixel (0, 0) is the top-left: v near 1.
    let (mut f, mut du, mut dv) = (vec![0.0; 4], vec![0.0; 4], vec![0.0; 4]);
    jit.eval_grad_grid(&params, 2, 2, &mut f, &mut du, &mut dv)
        .unwrap();
    let want = (0.25f32 * 11.0).sin() + 0.75;
    assert!((f[0] - want).abs() < 1e-6, "{} vs {want}", f[0]);
    let (mut f, mut du, mut dv) = (vec![0.0; 5], vec![0.0; 6], vec![0.0; 6]);
    let e = jit
        .eval_grad_grid(&params, 3, 2, &mut f, &mut du, &mut dv)
        .unwrap_err();
    assert!(matches!(e, JitError::Length(_)), "{e}");
}

#[test]
fn compile_times_are_reported() {
    let jit = JitShader::compile(&sample_module()).unwrap();
    let t = jit.compile_time();
    assert!(t.height.as_nanos() > 0 && t.height_grad.as_nanos() > 0);
    let albedo = t.albedo.expect("albedo compiled");
    // The kernels compile on threads of their own, so the total covers the
    // slowest one, not the sum.
    assert!(t.total >= t.height.max(t.height_grad).max(albedo));
    assert_eq!(t.large_kernels, 0);
}

/// A long straight-line kernel (3,000 terms, over 40,000 Cranelift
/// instructions for `height_grad`) goes to the single-pass register
/// allocator, whose time is linear in the kernel (the backtracking one took
/// seconds on such programs), and its code is as right as the other's:
/// every operation here is exactly rounded on both sides, so the JIT and
/// the interpreter agree to the bit.
#[test]
fn very_large_kernels_compile_single_pass_and_agree() {
    let body: Vec<String> = (1..=1000)
        .map(|i| format!("sqrt(x * x + {i}.0) - floor(x * {i}.0)"))
        .collect();
    let source = format!(
        "fn f(x: float) -> float {{ return {}; }}
         fn height(u: float, v: float) -> float {{ return f(u) + f(v + 0.5) * f(u - v); }}",
        body.join(" + ")
    );
    let shader = wrinkle_compiler::compile(&source, "large.bump")
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let jit =
        JitShader::compile_entries(&shader.module, JitOptions::default(), &[Entry::HeightGrad])
            .unwrap();
    assert_eq!(
        jit.compile_time().large_kernels,
        1,
        "{:?}",
        jit.compile_time()
    );
    let params = shader.default_params();
    let u = [0.1f32, -3.5, 1000.0, 0.731, 0.0];
    let v = [0.2f32, 7.25, -999.0, 0.118, 0.0];
    let (mut f, mut fu, mut fv) = ([0.0; 5], [0.0; 5], [0.0; 5]);
    jit.eval_grad(&params, &u, &v, &mut f, &mut fu, &mut fv)
        .unwrap();
    for i in 0..u.len() {
        let want = shader.eval_grad(&params, u[i], v[i]).unwrap();
        let got = [f[i], fu[i], fv[i]];
        assert_eq!(
            got.map(f32::to_bits),
            want.map(f32::to_bits),
            "{i}: {got:?} vs {want:?}"
        );
    }
}

/// A kernel whose frame is larger than a thread's stack (1,500 sin·cos
/// terms spill over 256 KiB of vectors; 5,000 took 3 MB and crashed the
/// renderer's rayon workers, whose stacks are 2 MiB) runs on a thread of its
/// own sized for it: called from a thread with a 192 KiB stack, and over a
/// grid on a rayon pool of such threads, it gives the interpreter's values.
#[test]
fn kernels_with_frames_larger_than_the_callers_stack_run() {
    let body: Vec<String> = (1..=1500)
        .map(|k| format!("sin(u * {k}.5 + v) * cos(v * {k}.25)"))
        .collect();
    let source = format!(
        "fn height(u: float, v: float) -> float {{ return {}; }}",
        body.join(" + ")
    );
    let shader = wrinkle_compiler::compile(&source, "frames.bump")
        .unwrap_or_else(|e| panic!("{}", e.render()));
    // All math inline, as in the programs that crashed: calling it out of
    // line (the default past 20,000 instructions of it) spills less.
    let options = JitOptions {
        inline_math: usize::MAX,
        ..JitOptions::FAST
    };
    let jit = JitShader::compile_entries(&shader.module, options, &[Entry::HeightGrad]).unwrap();
    let frame = jit.stack_frame_bytes(Entry::HeightGrad).unwrap();
    const SMALL_STACK: usize = 192 * 1024;
    assert!(frame > 256 * 1024, "the frame is only {frame} bytes");
    let params = shader.default_params();
    let check = |u: f32, v: f32, got: [f32; 3]| {
        let want = shader.eval_grad(&params, u, v).unwrap();
        for (g, w) in got.iter().zip(want) {
            // 1,500 terms of a few ulps each, derivatives up to ~1e6.
            assert!(
                (g - w).abs() <= 1e-3 * w.abs().max(100.0),
                "({u}, {v}): {got:?} vs {want:?}"
            );
        }
    };
    let u = [0.1f32, -3.5, 0.731, 0.0, 0.25];
    let v = [0.2f32, 7.25, 0.118, 0.0, 0.5];
    let (mut f, mut fu, mut fv) = ([0.0; 5], [0.0; 5], [0.0; 5]);
    std::thread::scope(|scope| {
        std::thread::Builder::new()
            .stack_size(SMALL_STACK)
            .spawn_scoped(scope, || {
                jit.eval_grad(&params, &u, &v, &mut f, &mut fu, &mut fv)
            })
            .unwrap()
            .join()
            .unwrap()
    })
    .unwrap();
    for i in 0..u.len() {
        check(u[i], v[i], [f[i], fu[i], fv[i]]);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .stack_size(SMALL_STACK)
        .build()
        .unwrap();
    let (w, h) = (8, 4);
    let (mut f, mut fu, mut fv) = (vec![0.0; w * h], vec![0.0; w * h], vec![0.0; w * h]);
    pool.install(|| jit.eval_grad_grid(&params, w, h, &mut f, &mut fu, &mut fv))
        .unwrap();
    for j in 0..h {
        for i in 0..w {
            let (u, v) = (pixel_u(i as u32, w as u32), pixel_v(j as u32, h as u32));
            let k = j * w + i;
            check(u, v, [f[k], fu[k], fv[k]]);
        }
    }
}

/// Past 256 optional branches a kernel computes the cold wide reduction of
/// an unbounded `sin` without a branch (both reductions, one select): 400
/// fast `sin`s, small and beyond the fast reduction's range (131072 < |x| <
/// 2³², where the wide reduction is exact), agree with the interpreter to
/// the fast flavour's few ulps per term.
#[test]
fn sines_past_the_branch_budget_reduce_the_same_way() {
    let body: Vec<String> = (1..=400).map(|i| format!("sin(u * {i}.0 + v)")).collect();
    let source = format!(
        "fn height(u: float, v: float) -> float {{ return {}; }}",
        body.join(" + ")
    );
    let shader = wrinkle_compiler::compile(&source, "sines.bump")
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let jit =
        JitShader::compile_entries(&shader.module, JitOptions::FAST, &[Entry::Height]).unwrap();
    let params = shader.default_params();
    let u = [0.1f32, -3.5, 1000.0, 400.0, 2.0e5, -7.5e6, 0.0, 1.0e7];
    let v = [0.2f32, 7.25, -999.0, 1.0e5, 0.0, 3.0, 2.0e6, 0.5];
    let mut f = [0.0f32; 8];
    jit.eval_height(&params, &u, &v, &mut f).unwrap();
    for i in 0..u.len() {
        let want = shader.eval_grad(&params, u[i], v[i]).unwrap()[0];
        // 400 terms, each within a few ulps of 1.
        assert!((f[i] - want).abs() <= 2e-4, "{i}: {} vs {want}", f[i]);
    }
}

#[test]
fn invalid_ir_is_an_error_not_a_panic() {
    // Result refers to an expression that does not exist.
    let mut m = sample_module();
    m.height.result = ExprId(999);
    assert!(matches!(
        JitShader::compile(&m),
        Err(JitError::Lowering { .. })
    ));
    // An expression used without its Eval.
    let mut m = sample_module();
    m.height.body.clear();
    assert!(matches!(
        JitShader::compile(&m),
        Err(JitError::Lowering { .. })
    ));
    // height returning the wrong type.
    let mut m = sample_module();
    m.height = m.height_grad.clone();
    assert!(matches!(
        JitShader::compile(&m),
        Err(JitError::Lowering { .. })
    ));
}
