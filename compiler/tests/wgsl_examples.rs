//! Every shipped `.bump` program (`examples/` and `tests/shaders/ok/`)
//! through the public API: compiled, lowered to every target, round-tripped
//! through naga, and run on a Vulkan adapter against the interpreter with
//! params moved off their defaults (the IEEE corner-case programs at every
//! value of their `pick` param, compared exactly in kind).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod wgsl_support;

use std::path::{Path, PathBuf};

use wgsl_support::gpu::{PROBE_DPDU, PROBE_DPDV, PROBE_N, close, gpu, run_probe};
use wgsl_support::programs::blinn_reference;
use wgsl_support::{check_all_targets, interpret_all};
use wrinkle_compiler::back::wgsl::Options;
use wrinkle_compiler::ir::{ConstValue, Module, ParamValues, Type};

/// Every `.bump` file meant to compile, with its name.
fn all_programs() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files: Vec<PathBuf> = Vec::new();
    for dir in ["examples", "tests/shaders/ok"] {
        if let Ok(entries) = std::fs::read_dir(root.join(dir)) {
            files.extend(
                entries
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "bump")),
            );
        }
    }
    files.sort();
    assert!(
        !files.is_empty(),
        "no .bump programs found under {}",
        root.display()
    );
    files
        .iter()
        .map(|path| {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read_to_string(path).unwrap())
        })
        .collect()
}

fn compile(name: &str, source: &str) -> Module {
    wrinkle_compiler::compile(source, name)
        .unwrap_or_else(|e| panic!("{name} does not compile:\n{}", e.render()))
        .module
}

#[test]
fn every_program_compiles_to_every_target() {
    for (name, source) in all_programs() {
        let module = compile(&name, &source);
        for opts in [
            Options {
                source_name: name.clone(),
                ..Options::default()
            },
            Options {
                prefix: "shader_".into(),
                group: 1,
                binding: 2,
                bake_kernel: true,
                source_name: name.clone(),
            },
        ] {
            let text = check_all_targets(&module, &opts);
            // SPEC §9's signatures, argument names included, each at the
            // start of a line (not just in the header comment).
            let p = &opts.prefix;
            let mut signatures = vec![
                format!("\nfn {p}height(uv: vec2<f32>) -> f32 {{"),
                format!("\nfn {p}height_grad(uv: vec2<f32>) -> vec3<f32> {{"),
                format!(
                    "\nfn {p}bump_normal(n: vec3<f32>, dpdu: vec3<f32>, dpdv: vec3<f32>, \
                     uv: vec2<f32>) -> vec3<f32> {{"
                ),
            ];
            if module.albedo.is_some() {
                signatures.push(format!("\nfn {p}albedo(uv: vec2<f32>) -> vec3<f32> {{"));
            }
            for signature in signatures {
                assert!(
                    text.contains(&signature),
                    "{name}: no `{}`",
                    signature.trim()
                );
            }
            assert!(text.contains(&name), "{name}: the header names the source");
        }
    }
}

/// Params moved inside their ranges (or by a little without one).
fn non_default(module: &Module) -> ParamValues {
    let mut values = ParamValues::defaults(module);
    for (param, value) in module.params.iter().zip(&mut values.values) {
        let shift = |x: f64| match param.range {
            Some((lo, hi)) => {
                let moved = x + 0.23 * (hi - lo);
                if moved > hi {
                    x - 0.23 * (hi - lo)
                } else {
                    moved
                }
            }
            None => x * 1.25 + 0.05,
        };
        *value = match (param.ty, &*value) {
            (Type::Int, ConstValue::Int(i)) => {
                let moved = shift(f64::from(*i)).round() as i32;
                ConstValue::Int(if moved == *i { i + 1 } else { moved })
            }
            (_, ConstValue::Float(c)) => {
                ConstValue::Float(c.iter().map(|&x| shift(f64::from(x)) as f32).collect())
            }
            (_, other) => other.clone(),
        };
    }
    values
}

#[test]
fn every_program_matches_the_interpreter_on_the_gpu() {
    let Some(gpu) = gpu("every_program_matches_the_interpreter_on_the_gpu") else {
        return;
    };
    let n = 12;
    let points: Vec<[f32; 2]> = (0..n * n)
        .map(|k| {
            let step = 1.5 / (n - 1) as f32;
            [-0.25 + (k % n) as f32 * step, -0.25 + (k / n) as f32 * step]
        })
        .collect();
    let mut report = Vec::new();
    let programs = all_programs()
        .into_iter()
        .filter(|(name, _)| !IEEE_PROGRAMS.contains(&name.as_str()));
    for (name, source) in programs {
        let module = compile(&name, &source);
        let params = non_default(&module);
        let opts = Options::default();
        let results = run_probe(&gpu, &module, &opts, &params, &points);
        let reference: Vec<[f32; 10]> = points
            .iter()
            .map(|&[u, v]| {
                let i = interpret_all(&module, &params, u, v);
                let n = blinn_reference(PROBE_N, PROBE_DPDU, PROBE_DPDV, i[2], i[3]);
                [i[0], i[1], i[2], i[3], i[4], i[5], i[6], n[0], n[1], n[2]]
            })
            .collect();
        // A value is compared with SPEC's tolerance, widened to 1e-5 of the
        // largest magnitude its channel reaches on the grid: programs sum
        // many cancelling terms (noise octaves), and a one-ulp difference in
        // an input moves the sum relative to the terms, not to the result.
        let mut scales = [0.0f32; 10];
        for r in &reference {
            for (scale, x) in scales.iter_mut().zip(r) {
                if x.is_finite() {
                    *scale = scale.max(x.abs());
                }
            }
        }
        let mut worst = 0.0f32;
        let mut loose = 0;
        let mut outliers = Vec::new();
        for ((point, got), want) in points.iter().zip(&results).zip(&reference) {
            for k in 0..10 {
                let (g, w) = (got[k], want[k]);
                let scale = scales[k].max(1e-6);
                if !(close(g, w) || (g - w).abs() <= 1e-5 * scale) {
                    loose += 1;
                    if std::env::var_os("WRINKLE_SHOW_LOOSE").is_some() {
                        eprintln!("{name} value {k} at {point:?}: GPU {g}, interpreter {w}");
                    }
                    // Also catches NaN on one side only.
                    let near = (g - w).abs() <= 1e-3 * scale;
                    if !near {
                        outliers.push(format!(
                            "  value {k} at {point:?}: GPU {g}, interpreter {w}"
                        ));
                    }
                }
                if g.is_finite() && w.is_finite() {
                    worst = worst.max((g - w).abs() / scale);
                }
            }
        }
        let total = points.len() * 10;
        report.push(format!(
            "{name}: worst difference {worst:e} of the channel's range; {loose} of {total} values beyond 1e-5 of it, {} beyond 1e-3",
            outliers.len()
        ));
        // Domain warping (noise of noise) amplifies a one-ulp difference in
        // an input (drivers may fuse a*b + c) well past 1e-5 at a few points,
        // and a lattice boundary can flip under one ulp (floor, hash): allow
        // 2% of values a looser 1e-3, and a handful of isolated outliers.
        assert!(
            loose * 50 <= total,
            "{name}: {loose} of {total} values beyond 1e-5 of the range"
        );
        assert!(
            outliers.len() * 200 <= total,
            "{name}: {} of {total} values differ:\n{}",
            outliers.len(),
            outliers.join("\n")
        );
    }
    eprintln!("{}", report.join("\n"));
}

/// The programs about IEEE corner cases, compared pick by pick in
/// [`ieee_corner_cases_match_the_interpreter_on_the_gpu`] instead of at one
/// non-default pick; with them the hashes, whose last pick hashes cells
/// beyond i32 (all cell −2³¹, converted in WGSL only when in range).
const IEEE_PROGRAMS: [&str; 4] = [
    "nonfinite.bump",
    "signed_zero.bump",
    "conversions.bump",
    "builtins_hash.bump",
];

/// Where lavapipe computes a different height than IEEE arithmetic in
/// program order, as Vulkan allows without the SignedZeroInfNanPreserve
/// execution mode (naga does not request it) and docs/language.md says:
/// `0.0 - x` is folded to `-x` and `x + 0.0` to `x` (so +0 becomes -0,
/// seen here through `1/x`), and a sum of large cancelling terms is
/// reassociated (`float(big) - 16777216.0 + float(big + 2) - 16777218.0`
/// gives 4, not 2). Only the height (probe values 0 and 1) may differ there,
/// and every such difference is printed; the derivatives must still match.
const GPU_REASSOCIATES: [(&str, i32); 3] = [
    ("signed_zero.bump", 0),
    ("signed_zero.bump", 1),
    ("conversions.bump", 3),
];

/// The programs about IEEE corner cases, every `pick` of each: constants
/// that evaluate to NaN or ±inf (which WGSL cannot fold, so the back end
/// computes them at run time), signed zeros, and conversions of NaN. Every
/// probe value must match the interpreter in kind: NaN for NaN, the same
/// infinity, the same sign of a zero, finite values within SPEC's tolerance.
#[test]
fn ieee_corner_cases_match_the_interpreter_on_the_gpu() {
    let Some(gpu) = gpu("ieee_corner_cases_match_the_interpreter_on_the_gpu") else {
        return;
    };
    let points = [
        [0.3137f32, 0.7261],
        [0.8213, 0.2119],
        [-0.4411, 1.6127],
        [0.0, -0.0],
    ];
    let sources: Vec<(String, String)> = all_programs()
        .into_iter()
        .filter(|(name, _)| IEEE_PROGRAMS.contains(&name.as_str()))
        .collect();
    assert_eq!(sources.len(), IEEE_PROGRAMS.len(), "IEEE programs missing");
    let mut failures = Vec::new();
    let mut checked = 0;
    for (name, source) in &sources {
        let module = compile(name, source);
        let pick = module
            .params
            .iter()
            .position(|p| p.name == "pick")
            .unwrap_or_else(|| panic!("{name} has no `pick` param"));
        let (lo, hi) = module.params[pick].range.unwrap();
        for k in lo as i32..=hi as i32 {
            let mut params = ParamValues::defaults(&module);
            params.values[pick] = ConstValue::Int(k);
            let results = run_probe(&gpu, &module, &Options::default(), &params, &points);
            let deviates = GPU_REASSOCIATES.contains(&(name.as_str(), k));
            for (point, got) in points.iter().zip(&results) {
                let i = interpret_all(&module, &params, point[0], point[1]);
                let n = blinn_reference(PROBE_N, PROBE_DPDU, PROBE_DPDV, i[2], i[3]);
                let want = [i[0], i[1], i[2], i[3], i[4], i[5], i[6], n[0], n[1], n[2]];
                for (c, (&g, &w)) in got.iter().zip(&want).enumerate() {
                    let same_zero =
                        !(g == 0.0 && w == 0.0) || g.is_sign_negative() == w.is_sign_negative();
                    let agrees = close(g, w) && same_zero;
                    let message = format!(
                        "{name} pick={k} value {c} at {point:?}: GPU {g:?}, interpreter {w:?}"
                    );
                    if deviates && c < 2 {
                        if !agrees {
                            eprintln!("known lavapipe deviation: {message}");
                        }
                        continue;
                    }
                    checked += 1;
                    if !agrees {
                        failures.push(message);
                    }
                }
            }
        }
    }
    eprintln!("IEEE corner cases: {checked} values compared exactly in kind");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
