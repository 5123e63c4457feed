//! Helpers shared by the bake tests: compiling source text, the closed-form
//! encoding of SPEC §9 in f64, and per-pixel comparison within one step.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use wrinkle_compiler::ir::{Module, ParamValues};
use wrinkle_runtime::jit::JitShader;
use wrinkle_runtime::render::bake::{
    BakeOptions, BakedMaps, Convention, bake_cpu, pixel_u, pixel_v,
};

pub fn module(source: &str) -> Module {
    match wrinkle_compiler::compile(source, "test.bump") {
        Ok(compiled) => compiled.module,
        Err(e) => panic!("test shader does not compile:\n{}", e.render()),
    }
}

pub fn example(name: &str) -> Module {
    let path = format!("{}/../examples/{name}", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("example exists");
    module(&source)
}

pub fn bake(source: &str, opts: &BakeOptions) -> BakedMaps {
    let m = module(source);
    let shader = JitShader::compile(&m).expect("JIT compiles");
    bake_cpu(&shader, &ParamValues::defaults(&m), opts).expect("bake succeeds")
}

/// SPEC §9 in f64 from an exact gradient: `round(clamp(0.5 n + 0.5) * 255)`.
pub fn closed_form_normal(f_u: f64, f_v: f64, scale: f64, convention: Convention) -> [u8; 3] {
    let length = (f_u * f_u + f_v * f_v + scale * scale).sqrt();
    let mut n = [-f_u / length, -f_v / length, scale / length];
    if convention == Convention::DirectX {
        n[1] = -n[1];
    }
    n.map(|c| ((0.5 * c + 0.5).clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Every pixel of `maps.normals` within one step of `expected(u, v)` per
/// channel; returns how many match exactly.
pub fn assert_normals_within_one(
    maps: &BakedMaps,
    expected: impl Fn(f64, f64) -> [u8; 3],
) -> usize {
    let (w, h) = (maps.width, maps.height);
    let mut exact = 0;
    for j in 0..h {
        for i in 0..w {
            let u = f64::from(pixel_u(i, w));
            let v = f64::from(pixel_v(j, h));
            let want = expected(u, v);
            let got = maps.normals[(j * w + i) as usize];
            for c in 0..3 {
                let step = (i32::from(got[c]) - i32::from(want[c])).abs();
                assert!(
                    step <= 1,
                    "pixel ({i}, {j}) at u={u}, v={v}: baked {got:?}, closed form {want:?}"
                );
            }
            exact += usize::from(got == want);
        }
    }
    exact
}
