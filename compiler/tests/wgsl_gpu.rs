//! Generated WGSL executed on a real Vulkan adapter (a GPU, or Mesa's
//! lavapipe on the CPU) through wgpu, compared value by value with the
//! reference: `height`, `height_grad`, `albedo` and `bump_normal` with
//! non-default params, the exact-semantics probes, and the bake kernel.
//! Without an adapter each test prints that it is skipped and passes,
//! unless `CI=true`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod wgsl_support;

use wgsl_support::gpu::{
    Bound, Gpu, PROBE_DPDU, PROBE_DPDV, PROBE_N, Resource, close, dispatch, floats, gpu, run_probe,
};
use wgsl_support::programs::{
    WavesParams, blinn_reference, semantic_probes, waves_albedo_reference, waves_module,
    waves_reference,
};
use wgsl_support::{interpret, interpret_all};
use wrinkle_compiler::back::wgsl::{self, Options, Target};
use wrinkle_compiler::ir::ParamValues;
use wrinkle_compiler::numeric;

fn non_default_waves() -> WavesParams {
    WavesParams {
        amp: 0.07,
        freq: 23.0,
        octaves: 5,
        center: [0.3, 0.6],
        tint: [0.9, 0.4, 0.2],
    }
}

fn grid(n: usize, lo: f32, hi: f32) -> Vec<[f32; 2]> {
    let step = (hi - lo) / (n - 1) as f32;
    (0..n * n)
        .map(|k| [lo + (k % n) as f32 * step, lo + (k / n) as f32 * step])
        .collect()
}

#[test]
fn exports_match_the_reference_on_the_gpu() {
    let Some(gpu) = gpu("exports_match_the_reference_on_the_gpu") else {
        return;
    };
    let module = waves_module();
    let p = non_default_waves();
    let params = ParamValues { values: p.values() };
    assert_ne!(
        params,
        ParamValues::defaults(&module),
        "params must not be the defaults"
    );
    let opts = Options {
        prefix: "w_".into(),
        group: 0,
        binding: 3,
        ..Options::default()
    };
    let points = grid(17, -0.5, 1.5);
    let results = run_probe(&gpu, &module, &opts, &params, &points);
    // F and its derivatives are sums of terms up to `amp / (k + 1)` (times
    // `freq` for the derivatives) that cancel: a one-ulp difference in a
    // phase (drivers may fuse a*b + c) moves the sum by that much relative
    // to the terms, not to the sum. So the tolerance is relative to the
    // terms' magnitude; albedo and the unit normal are bounded by 1.
    let weights: f32 = (0..p.octaves).map(|k| p.amp / (k as f32 + 1.0)).sum();
    let scales = [
        weights,
        weights,
        weights * p.freq,
        weights * p.freq,
        1.0,
        1.0,
        1.0,
        1.0,
        1.0,
        1.0,
    ];
    let mut worst = 0.0f32;
    for (point, got) in points.iter().zip(&results) {
        let [u, v] = *point;
        // The interpreter is the reference; the hand-written closed form
        // checks that the IR says what this test means.
        let i = interpret_all(&module, &params, u, v);
        let grad = [i[1], i[2], i[3]];
        let hand = waves_reference(u, v, &p);
        let hand_albedo = waves_albedo_reference(u, v, &p);
        for k in 0..3 {
            assert!(
                close(grad[k], hand[k]),
                "interpreter {grad:?} vs closed form {hand:?}"
            );
            assert!(
                close(i[4 + k], hand_albedo[k]),
                "interpreter albedo at ({u}, {v})"
            );
        }
        let normal = blinn_reference(PROBE_N, PROBE_DPDU, PROBE_DPDV, grad[1], grad[2]);
        let want = [
            i[0], i[1], i[2], i[3], i[4], i[5], i[6], normal[0], normal[1], normal[2],
        ];
        for (k, ((&g, &w), &scale)) in got.iter().zip(&want).zip(&scales).enumerate() {
            let ok = close(g, w) || (g - w).abs() <= 1e-5 * scale;
            assert!(ok, "value {k} at ({u}, {v}): GPU {g}, reference {w}");
            worst = worst.max((g - w).abs() / scale);
        }
        // Albedo's hash is exact, so albedo matches to SPEC tolerance outright.
        for k in 4..7 {
            assert!(close(got[k], want[k]), "albedo {k} at ({u}, {v})");
        }
    }
    eprintln!(
        "{} points, worst difference relative to the terms {worst:e}",
        points.len()
    );
}

#[test]
fn exact_semantics_hold_on_the_gpu() {
    let Some(gpu) = gpu("exact_semantics_hold_on_the_gpu") else {
        return;
    };
    for (index, probe) in semantic_probes().into_iter().enumerate() {
        let points = &probe.points;
        let results = run_probe(
            &gpu,
            &probe.module,
            &Options::default(),
            &ParamValues { values: Vec::new() },
            points,
        );
        let mut failures = Vec::new();
        for (point, got) in points.iter().zip(&results) {
            let hand = (probe.reference)(point[0], point[1]);
            let want = interpret_all(
                &probe.module,
                &ParamValues { values: Vec::new() },
                point[0],
                point[1],
            );
            for k in 0..7 {
                let (g, w) = (got[k], want[k]);
                let agree = hand[k] == w
                    || (hand[k].is_nan() && w.is_nan())
                    || (!probe.exact[k] && close(hand[k], w));
                if !agree {
                    failures.push(format!(
                        "probe {index} value {k} at ({:?}, {:?}): interpreter {w:?}, hand reference {:?}",
                        point[0], point[1], hand[k]
                    ));
                }
                let ok = if probe.exact[k] {
                    g == w || (g.is_nan() && w.is_nan())
                } else {
                    close(g, w)
                };
                if !ok {
                    failures.push(format!(
                        "probe {index} value {k} at ({:?}, {:?}): GPU {g:?}, reference {w:?}",
                        point[0], point[1]
                    ));
                }
            }
        }
        assert!(failures.is_empty(), "{}", failures.join("\n"));
    }
}

/// SPEC §9 on the CPU: `normalize(-F_u, -F_v, S)`, green flipped for
/// DirectX, `round(clamp(0.5 n + 0.5, 0, 1) * 255)`.
fn encode_normal(f_u: f32, f_v: f32, scale: f32, directx: bool) -> [u8; 4] {
    let n = [-f_u, -f_v, scale];
    let len = ((n[0] * n[0] + n[1] * n[1]) + n[2] * n[2]).sqrt();
    let mut n = if len > 0.0 {
        n.map(|x| x / len)
    } else {
        [0.0; 3]
    };
    if directx {
        n[1] = -n[1];
    }
    let c = n.map(|x| numeric::round_half_away((0.5 * x + 0.5).clamp(0.0, 1.0) * 255.0) as u8);
    [c[0], c[1], c[2], 255]
}

#[test]
fn bake_kernel_matches_the_cpu_formula() {
    let Some(gpu) = gpu("bake_kernel_matches_the_cpu_formula") else {
        return;
    };
    let module = waves_module();
    let p = non_default_waves();
    let params = ParamValues { values: p.values() };
    let opts = Options {
        bake_kernel: true,
        ..Options::default()
    };
    let bindings = wgsl::bake_bindings(&opts).unwrap();
    let shader = String::from_utf8(wgsl::write(&module, Target::Wgsl, &opts).unwrap()).unwrap();
    let params_bytes = wgsl::pack_params(&module.params, &params).unwrap();
    // Not multiples of the 8x8 workgroup, so the bounds check matters.
    let (width, height, scale) = (37u32, 23u32, 2.5f32);
    for directx in [false, true] {
        let config = wgsl::bake_config_bytes(width, height, scale, directx);
        let pixels = u64::from(width * height);
        let group = bindings.group;
        let resources = [
            Bound::new(group, opts.binding, Resource::Uniform(&params_bytes)),
            Bound::new(group, bindings.config, Resource::Uniform(&config)),
            Bound::new(group, bindings.heights, Resource::Output(pixels * 4)),
            Bound::new(group, bindings.normals, Resource::Output(pixels * 4)),
        ];
        let [wx, wy, _] = wgsl::BAKE_WORKGROUP_SIZE;
        let out = dispatch(
            &gpu,
            &shader,
            "bake",
            &resources,
            [width.div_ceil(wx), height.div_ceil(wy), 1],
        );
        let heights = floats(&out[0]);
        let normals = &out[1];
        let mut exact = 0;
        for j in 0..height {
            for i in 0..width {
                let pixel = (j * width + i) as usize;
                let u = (i as f32 + 0.5) / width as f32;
                let v = 1.0 - (j as f32 + 0.5) / height as f32;
                let [f, f_u, f_v] = interpret(&module.height_grad, &params, u, v)[..] else {
                    panic!("height_grad is no vec3");
                };
                assert!(
                    close(heights[pixel], f),
                    "height at ({i}, {j}): GPU {}, CPU {f}",
                    heights[pixel]
                );
                let want = encode_normal(f_u, f_v, scale, directx);
                let got = &normals[pixel * 4..pixel * 4 + 4];
                for c in 0..4 {
                    let difference = (i32::from(got[c]) - i32::from(want[c])).abs();
                    assert!(
                        difference <= 1,
                        "pixel ({i}, {j}) channel {c}: GPU {got:?}, CPU {want:?}"
                    );
                }
                exact += usize::from(got == want);
            }
        }
        let total = (width * height) as usize;
        assert!(
            exact * 100 >= total * 99,
            "only {exact} of {total} pixels match exactly"
        );
        // The map is not flat: the bumps reach the normals.
        assert!(normals.chunks(4).any(|px| px[0] < 100 || px[0] > 156));
    }
}

/// `log` and `log2` are polynomials (`log.rs`), within 2 ulp of the exact
/// logarithm everywhere, near 1 too, where the targets' builtins are only
/// bounded absolutely (2^-21 in Vulkan: 1e-4 relative once a modulo
/// amplified it on lavapipe), with C's values at 0, below 0 and at inf.
/// Subnormal inputs are left out: a GPU may flush them to 0.
#[test]
fn logarithms_are_accurate_on_the_gpu() {
    let Some(gpu) = gpu("logarithms_are_accurate_on_the_gpu") else {
        return;
    };
    let source = "fn height(u: float, v: float) -> float { return log(u); }\n\
                  fn albedo(u: float, v: float) -> vec3 { return vec3(log2(u), log(vec2(v, u)).x, log2(vec3(v)).z); }\n";
    let module = wrinkle_compiler::compile(source, "logs.bump")
        .unwrap()
        .module;
    let mut xs: Vec<f32> = Vec::new();
    for k in -2000..=2000 {
        xs.push(1.0 + k as f32 * 2f32.powi(-18));
    }
    for k in 0..2000 {
        // Log-uniform over [2^-120, 2^120].
        xs.push(2f32.powf(-120.0 + 240.0 * k as f32 / 1999.0));
    }
    xs.extend([
        0.975_424,
        0.5,
        2.0,
        std::f32::consts::SQRT_2,
        f32::from_bits(std::f32::consts::SQRT_2.to_bits() + 1),
        f32::MIN_POSITIVE,
        f32::MAX,
    ]);
    let specials = [0.0f32, -0.0, -1.0, f32::INFINITY];
    let exact = |x: f64| [x.ln(), x.log2(), x.ln(), x.log2()];
    assert_accurate_on_the_gpu(&gpu, &module, "log/log2", &xs, &specials, exact, 2.0);
}

/// `sinh` and `tanh` are within a few ulps of the exact value everywhere,
/// near 0 too, where the targets' builtins (inherited from `exp`) cancel:
/// lavapipe's `tanh(-0.0109)` was ~1e-5 off relatively, which a floored
/// modulo amplified past SPEC's tolerance (differential run, seed 4242).
#[test]
fn hyperbolic_functions_are_accurate_on_the_gpu() {
    let Some(gpu) = gpu("hyperbolic_functions_are_accurate_on_the_gpu") else {
        return;
    };
    let source = "fn height(u: float, v: float) -> float { return tanh(u); }\n\
                  fn albedo(u: float, v: float) -> vec3 { return vec3(sinh(u), tanh(vec2(v, u)).x, sinh(vec3(v)).z); }\n";
    let module = wrinkle_compiler::compile(source, "hyperbolic.bump")
        .unwrap()
        .module;
    let mut xs: Vec<f32> = Vec::new();
    for k in -3000..=3000 {
        xs.push(k as f32 * 1e-3);
    }
    for k in 0..1000 {
        // Log-uniform over [2^-100, 2^3], both signs.
        let x = 2f32.powf(-100.0 + 103.0 * k as f32 / 999.0);
        xs.extend([x, -x]);
    }
    xs.extend([
        0.625,
        -0.625,
        1.0,
        -1.0,
        0.0109159,
        -0.010_915_996,
        9.0,
        -20.0,
        80.0,
    ]);
    let specials = [0.0f32, -0.0];
    let exact = |x: f64| [x.tanh(), x.sinh(), x.tanh(), x.sinh()];
    assert_accurate_on_the_gpu(&gpu, &module, "sinh/tanh", &xs, &specials, exact, 4.0);
}

/// Runs `module` at `(x, x)` for every x of `xs` and `specials` and checks
/// its height and albedo (four values per point) against `exact`: within
/// `max_ulps` of a finite value (in ulps of the value's own magnitude; a GPU
/// need not keep the sign of a zero), the same infinity or NaN otherwise.
fn assert_accurate_on_the_gpu(
    gpu: &Gpu,
    module: &wrinkle_compiler::ir::Module,
    what: &str,
    xs: &[f32],
    specials: &[f32],
    exact: impl Fn(f64) -> [f64; 4],
    max_ulps: f64,
) {
    let points: Vec<[f32; 2]> = xs.iter().chain(specials).map(|&x| [x, x]).collect();
    let results = run_probe(
        gpu,
        module,
        &Options::default(),
        &ParamValues { values: Vec::new() },
        &points,
    );
    let mut worst = 0.0f64;
    let mut failures = Vec::new();
    for (point, got) in points.iter().zip(&results) {
        let x = f64::from(point[0]);
        let values = [got[0], got[4], got[5], got[6]];
        for (g, w) in values.into_iter().zip(exact(x)) {
            let ok = if w.is_finite() {
                let ulp = f64::from(f32::EPSILON) * w.abs().max(f64::from(f32::MIN_POSITIVE));
                let err = (f64::from(g) - w).abs() / ulp;
                worst = worst.max(err);
                err <= max_ulps
            } else {
                (w.is_nan() && g.is_nan()) || f64::from(g) == w
            };
            if !ok {
                failures.push(format!("{what} of {x:e}: GPU {g:e}, exact {w:e}"));
            }
        }
    }
    eprintln!(
        "GPU {what}: worst {worst:.2} ulp over {} points",
        points.len()
    );
    assert!(
        failures.is_empty(),
        "{}",
        failures
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}
