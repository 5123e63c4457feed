//! Dropping a `JitShader` frees its machine code. Its own test binary, so
//! no other test maps or frees JIT code while the mappings are counted.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod jit_support;

use jit_support::{FnBuilder, module, param};
use wrinkle_compiler::ir::{Builtin, ConstValue, Module, ParamValues, Type};
use wrinkle_runtime::jit::JitShader;

fn sample_module() -> Module {
    let mut h = FnBuilder::entry("height", Type::Float);
    let u = h.u();
    let k = h.param(0, Type::Float);
    let uk = h.mul(u, k);
    let s = h.call(Builtin::Sin, &[uk]);
    module(
        h.finish(s),
        vec![param("k", Type::Float, ConstValue::Float(vec![3.0]))],
    )
}

fn k(x: f32) -> ParamValues {
    ParamValues {
        values: vec![ConstValue::Float(vec![x])],
    }
}

/// Bytes of anonymous executable mappings (Linux): only JIT code lives there.
fn jit_code_bytes() -> Option<usize> {
    let maps = std::fs::read_to_string("/proc/self/maps").ok()?;
    let mut total = 0;
    for line in maps.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        let (Some(range), Some(perms)) = (fields.first(), fields.get(1)) else {
            continue;
        };
        if !perms.contains('x') || fields.len() > 5 {
            continue;
        }
        let (lo, hi) = range.split_once('-')?;
        let lo = usize::from_str_radix(lo, 16).ok()?;
        let hi = usize::from_str_radix(hi, 16).ok()?;
        total += hi - lo;
    }
    Some(total)
}

#[test]
fn dropping_shaders_frees_their_code() {
    let m = sample_module();
    let Some(before) = jit_code_bytes() else {
        return;
    };
    let kept = JitShader::compile(&m).unwrap();
    let with_one = jit_code_bytes().unwrap();
    assert!(with_one > before, "a live shader maps executable memory");
    for _ in 0..200 {
        let jit = JitShader::compile(&m).unwrap();
        let mut out = [0.0f32; 4];
        jit.eval_height(&k(1.0), &[0.0; 4], &[0.0; 4], &mut out)
            .unwrap();
    }
    let after = jit_code_bytes().unwrap();
    assert_eq!(
        after, with_one,
        "executable mappings grew over 200 compile/drop cycles"
    );
    drop(kept);
    assert_eq!(jit_code_bytes().unwrap(), before);
}
