//! Fuzz target over the whole pipeline from raw bytes: check (UTF-8, size,
//! parse, sema, lowering, autodiff) with diagnostics rendered, WGSL
//! generation with naga validation, JIT compilation, and a tiny evaluation
//! of a few points by the interpreter and the JIT. Nothing may panic; every
//! refusal must be a typed error.
//!
//! Run: `RUSTC_BOOTSTRAP=1 cargo fuzz run pipeline -- -max_total_time=600`
//! (see docs/robustness.md for seeding the corpus).

#![no_main]

use libfuzzer_sys::fuzz_target;
use wrinkle_compiler::back::wgsl::{self, Options, Target};
use wrinkle_compiler::ir::ParamValues;
use wrinkle_runtime::jit::JitShader;

/// A few points, including negative and non-unit coordinates.
const US: [f32; 4] = [0.25, -0.75, 0.5, 3.5];
const VS: [f32; 4] = [0.5, 0.125, -2.0, 0.0];

fuzz_target!(|data: &[u8]| {
    let compiled = match wrinkle_compiler::compile_bytes(data, "fuzz.bump") {
        Ok(c) => c,
        Err(e) => {
            // Rendering walks spans into the source: it must not panic either.
            let _ = e.render();
            return;
        }
    };
    let module = &compiled.module;
    // A program that checked must lower: a back-end error here is a bug
    // (typed, so it is reported by failing the run rather than aborting).
    if let Err(e) = wgsl::write(module, Target::Wgsl, &Options::default()) {
        panic!("WGSL back end refused a checked program: {e}");
    }
    let params = ParamValues::defaults(module);
    for (&u, &v) in US.iter().zip(&VS).take(2) {
        let _ = wrinkle_compiler::eval_grad(module, &params, u, v);
    }
    match JitShader::compile(module) {
        Ok(jit) => {
            let n = US.len();
            let (mut f, mut du, mut dv) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let _ = jit.eval_grad(&params, &US, &VS, &mut f, &mut du, &mut dv);
        }
        Err(e) => panic!("JIT refused a checked program: {e}"),
    }
});
