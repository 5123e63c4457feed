//! Out-of-line math helpers (`JitOptions::inline_math`): a kernel that calls
//! its transcendentals gives the same bits as one that expands them in
//! place, for every program under `tests/shaders/ok/` and every example, in
//! both flavours, with and without FMA; the examples themselves stay fully
//! inline under the default budget; and a program far beyond the budget
//! calls helpers and agrees with the interpreter.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod jit_support;

use std::path::{Path, PathBuf};

use jit_support::{Rng, close, interp};
use wrinkle_compiler::ir::{Module, ParamValues};
use wrinkle_runtime::jit::{Entry, JitOptions, JitShader};

fn programs() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut paths = Vec::new();
    for dir in ["tests/shaders/ok", "examples"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "bump") {
                paths.push(path);
            }
        }
    }
    paths.sort();
    assert!(paths.len() > 20, "found only {} programs", paths.len());
    paths
}

fn compile_file(path: &Path) -> wrinkle_compiler::Compiled {
    let source = std::fs::read_to_string(path).unwrap();
    wrinkle_compiler::compile(&source, &path.display().to_string())
        .unwrap_or_else(|_| panic!("{} does not compile", path.display()))
}

/// Points in [0, 1)², then some far out (|u|, |v| up to 1000), 37 in all
/// (not a multiple of 4, so the padded tail runs too).
fn points(seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut rng = Rng::new(seed);
    (0..37)
        .map(|i| {
            if i < 25 {
                (rng.range(0.0, 1.0), rng.range(0.0, 1.0))
            } else {
                (rng.point(), rng.point())
            }
        })
        .unzip()
}

/// Every output of every entry `jit` has, at `(u, v)`, as bits.
fn outputs(jit: &JitShader, params: &ParamValues, u: &[f32], v: &[f32]) -> Vec<Vec<u32>> {
    let n = u.len();
    let mut all = Vec::new();
    let mut height = vec![0.0; n];
    jit.eval_height(params, u, v, &mut height).unwrap();
    all.push(height);
    let (mut f, mut f_u, mut f_v) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    jit.eval_grad(params, u, v, &mut f, &mut f_u, &mut f_v)
        .unwrap();
    all.extend([f, f_u, f_v]);
    if jit.has_entry(Entry::Albedo) {
        let (mut r, mut g, mut b) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        jit.eval_albedo(params, u, v, &mut r, &mut g, &mut b)
            .unwrap();
        all.extend([r, g, b]);
    }
    // NaNs compare by kind, not payload.
    all.into_iter()
        .map(|xs| {
            xs.into_iter()
                .map(|x| if x.is_nan() { u32::MAX } else { x.to_bits() })
                .collect()
        })
        .collect()
}

#[test]
fn outlined_math_gives_the_same_bits_as_inline_math() {
    let mut outlined_programs = 0;
    for (k, path) in programs().iter().enumerate() {
        let compiled = compile_file(path);
        let params = compiled.default_params();
        let (u, v) = points(k as u64 + 1);
        for base in [JitOptions::FAST, JitOptions::PRECISE] {
            for allow_fma in [true, false] {
                let options = JitOptions { allow_fma, ..base };
                let inline = JitShader::compile_with(&compiled.module, options).unwrap();
                let called = JitShader::compile_with(
                    &compiled.module,
                    JitOptions {
                        inline_math: 0,
                        ..options
                    },
                )
                .unwrap();
                assert_eq!(
                    inline.compile_time().math_helpers,
                    0,
                    "{} calls math helpers under the default budget",
                    path.display()
                );
                outlined_programs += usize::from(called.compile_time().math_helpers > 0);
                assert_eq!(
                    outputs(&inline, &params, &u, &v),
                    outputs(&called, &params, &u, &v),
                    "{} ({options:?}): outlined math changed a value",
                    path.display()
                );
            }
        }
    }
    // Most programs use some transcendental (every perlin does).
    assert!(
        outlined_programs > 40,
        "only {outlined_programs} compiles called helpers"
    );
}

/// `f0 = sin`, `fₖ(x) = fₖ₋₁(1.01x) + fₖ₋₁(1.02x + 0.5)`: 2^levels distinct
/// sines after inlining (and as many cosines in the gradient).
fn doubling_program(levels: usize) -> String {
    let mut source =
        String::from("fn f0(x: float) -> float { return sin(x) + 0.5 * exp(-x * x); }\n");
    for k in 1..=levels {
        source.push_str(&format!(
            "fn f{k}(x: float) -> float {{ return f{j}(x * 1.01) + f{j}(x * 1.02 + 0.5); }}\n",
            j = k - 1
        ));
    }
    source.push_str(&format!(
        "fn height(u: float, v: float) -> float {{ return f{levels}(u + 0.7 * v); }}\n"
    ));
    source
}

#[test]
fn a_program_far_past_the_inline_budget_calls_helpers_and_agrees_with_the_interpreter() {
    // 2^10 sines and exponentials: ~100,000 instructions of math inline,
    // five times the budget.
    let source = doubling_program(10);
    let compiled = wrinkle_compiler::compile(&source, "doubling.bump").unwrap();
    let module: &Module = &compiled.module;
    let params = compiled.default_params();
    let (u, v) = points(99);
    for options in [JitOptions::PRECISE, JitOptions::FAST] {
        let jit = JitShader::compile_with(module, options).unwrap();
        // exp, and sin with cos: the fast flavour shares one (sin, cos)
        // helper between height and height_grad; the precise one has a sin
        // alone for height.
        let want = if options.fast_math { 2 } else { 3 };
        assert_eq!(jit.compile_time().math_helpers, want, "{options:?}");
        let n = u.len();
        let (mut f, mut f_u, mut f_v) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        jit.eval_grad(&params, &u, &v, &mut f, &mut f_u, &mut f_v)
            .unwrap();
        let reference = interp(&module.height_grad, &params, &u, &v);
        for i in 0..n {
            // Sums of a thousand terms: compared relative to their scale.
            let scale = reference[i].iter().fold(1.0f32, |m, x| m.max(x.abs()));
            for (c, got) in [f[i], f_u[i], f_v[i]].into_iter().enumerate() {
                let want = reference[i][c];
                assert!(
                    close(got, want) || (got - want).abs() <= 1e-4 * scale,
                    "{options:?} at ({}, {}) component {c}: jit {got}, interpreter {want}",
                    u[i],
                    v[i]
                );
            }
        }
    }
}
