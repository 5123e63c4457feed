//! Whole programs through the front end: every `tests/shaders/ok/*.bump`,
//! every `examples/*.bump`, and small programs exercising each prelude
//! family, evaluated by the JIT and by the reference interpreter, which must
//! agree within SPEC §9 tolerance for height, height_grad and albedo.
//!
//! One allowance: at rare ill-conditioned points (domain-warped noise, where
//! the interpreter's own output moves by more than the tolerance when u or
//! v moves by 1 to 8 ulps) a value may differ by up to twice that spread.
//! Last-ulp differences between inline and libm transcendentals (glibc's
//! `sinf` is itself not correctly rounded in ~1% of cases) cannot be avoided
//! there.
//!
//! Both JIT flavours are checked: the default (precise `sin`/`cos`, at most
//! 1% of a program's values ill-conditioned) and the renderer's
//! [`JitOptions::FAST`] (f32 `sin`/`cos` within 1.6 ulp; the marble's
//! triple domain warp has 1.6% of its values at such points, so the limit
//! there is 3%). Outside those points both are within SPEC §9 tolerance.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod jit_support;

use std::path::{Path, PathBuf};

use jit_support::ulp::nudge;
use jit_support::{Rng, close, interp};
use wrinkle_compiler::ir::{ConstValue, Function, Module, ParamValues};
use wrinkle_runtime::jit::{Entry, JitOptions, JitShader};

/// Programs covering the prelude (perlin, simplex, value noise, worley,
/// fractals, patterns) and language features the examples may not use.
const PROGRAMS: &[(&str, &str)] = &[
    (
        "perlin_simplex_value",
        "fn height(u: float, v: float) -> float {
            let p = vec2(u, v) * 6.0;
            return perlin(p) + 0.5 * simplex(p + 3.1) + 0.25 * value_noise(p * 2.0)
                + 0.1 * perlin(vec3(u, v, u * v) * 4.0) + 0.1 * simplex(vec3(p, 1.5));
        }",
    ),
    (
        "worley_periodic",
        "param period: vec2 = vec2(4.0, 4.0);
        fn height(u: float, v: float) -> float {
            let f = worley(vec2(u, v) * 8.0);
            let g = worley(vec2(u, v) * 4.0, period);
            return f.y - f.x + 0.3 * g.x + 0.1 * perlin(vec2(u, v) * 4.0, period);
        }
        fn albedo(u: float, v: float) -> vec3 {
            let w = worley(vec3(u, v, 0.5) * 5.0);
            return vec3(w.x, w.y, hash(vec2(u, v) * 10.0));
        }",
    ),
    (
        "fractals",
        "param octaves: int = 5 in 1..8;
        param gain: float = 0.5;
        fn height(u: float, v: float) -> float {
            let p = vec2(u, v) * 3.0;
            return fbm(p, octaves) + 0.5 * ridged(p, 4) + 0.25 * turbulence(p, 3)
                + 0.1 * fbm(vec3(p, 0.3), 3, 2.1, gain);
        }",
    ),
    (
        "early_returns_and_loops",
        "param n: int = 6;
        fn bands(x: float) -> float {
            if x < 0.0 { return -x; }
            var acc = 0.0;
            for i in 0..n {
                if float(i) > x * 10.0 { return acc; }
                acc += sin(x * float(i + 1)) / float(i + 1);
            }
            return acc;
        }
        fn height(u: float, v: float) -> float {
            var s = 0.0;
            for k in int(floor(u * 4.0))..int(floor(v * 4.0)) {
                s += 0.1 * float(k % 3);
            }
            return bands(u - 0.3) + s + (u > v ? pow(u, 3.0) : atan2(v, u));
        }",
    ),
    (
        "math_soup",
        "fn height(u: float, v: float) -> float {
            let a = vec3(u, v, 1.0 - u);
            let n = normalize(cross(a, vec3(0.3, 0.5, 0.7)));
            let t = smoothstep(0.2, 0.8, u) * mix(exp(-3.0 * v), log(1.0 + u * u), 0.3);
            return dot(n, a) + t + tanh(u - v) + sinh(0.5 * v) - cosh(0.2 * u)
                + asin(clamp(u - v, -1.0, 1.0)) + acos(saturate(v)) + sqrt(abs(u))
                + inversesqrt(1.0 + v * v) + exp2(-u) + log2(2.0 + v) + tan(0.3 * u)
                + fract(u * 3.7) + step(0.5, v) + round(u * 3.0) + trunc(v * 2.5)
                + ceil(u) + sign(v - 0.5) + mod(u * 7.0, 1.3) + degrees(radians(v))
                + length(vec4(u, v, 1.0, 2.0)) + distance(vec2(u, v), vec2(0.5))
                + hash3(a * 10.0).y + hash2(vec2(u, v) * 7.0).x + fma(u, v, 1.0)
                + max(u, v) * min(u, v) + float(int(u * 10.0) / 3);
        }",
    ),
    (
        "patterns",
        "fn height(u: float, v: float) -> float {
            let p = rotate(vec2(u, v), 0.3) * 4.0;
            let b = brick(p, vec2(1.0, 0.5), 0.05);
            let h = hex_edge(vec2(u, v) * 6.0);
            let t = tile(vec2(u, v) * 3.0, vec2(1.0));
            return b + 0.5 * h + smin(t.x, t.y, 0.2) + smax(u, v, 0.1)
                + voronoi(vec2(u, v) * 5.0).x + voronoi_edge(vec2(u, v) * 5.0).x;
        }",
    ),
];

fn shader_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for dir in ["tests/shaders/ok", "examples"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.extension().is_some_and(|e| e == "bump") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// Points: a 16×16 grid of pixel centres, random points in [-2, 3]², and
/// some far out (|u|, |v| up to 1000).
fn points() -> (Vec<f32>, Vec<f32>) {
    let mut u = Vec::new();
    let mut v = Vec::new();
    for j in 0..16 {
        for i in 0..16 {
            u.push((i as f32 + 0.5) / 16.0);
            v.push(1.0 - (j as f32 + 0.5) / 16.0);
        }
    }
    let mut rng = Rng::new(99);
    for k in 0..301 {
        if k % 5 == 0 {
            u.push(rng.range(-1000.0, 1000.0));
            v.push(rng.range(-1000.0, 1000.0));
        } else {
            u.push(rng.range(-2.0, 3.0));
            v.push(rng.range(-2.0, 3.0));
        }
    }
    (u, v)
}

/// Outcome of comparing one entry point.
#[derive(Default)]
struct Comparison {
    values: usize,
    /// Values outside tolerance where the interpreter itself moves as much
    /// when u or v moves by 1 to 8 ulps (ill-conditioned points, e.g. in
    /// domain-warped noise: the last-ulp differences between inline and
    /// libm transcendentals get amplified there).
    ill_conditioned: Vec<String>,
    /// Fast-flavour values off by more than SPEC §9's tolerance but within
    /// 1e-4 of the output's scale (its RMS over the test points). Steep
    /// many-octave shaders far from the origin get there without being
    /// ill-conditioned in u: the rock with its varied params (16 octaves
    /// of noise at `p = 14·u + 400`, where an ulp of p is 3e-5, so no nudge
    /// of u moves the interpreter at all) has F_v = 2.7329 at a point
    /// where the fast `sin`/`cos` (≤ 1.6 ulp) of its 64 gradients leave
    /// 7.5e-5, 1.3e-5 of its scale 5.9. A normal map resolves 4e-3.
    within_scale: Vec<String>,
    /// Real disagreements.
    bad: Vec<String>,
}

/// Compares one entry point with the interpreter.
fn compare(
    name: &str,
    jit: &JitShader,
    entry: Entry,
    function: &Function,
    params: &ParamValues,
    fast: bool,
) -> Comparison {
    let (u, v) = points();
    let n = u.len();
    let width = JitShader::outputs(entry);
    let mut outs: Vec<Vec<f32>> = vec![vec![0.0; n]; width];
    {
        let mut slices: Vec<&mut [f32]> = outs.iter_mut().map(|o| &mut o[..]).collect();
        jit.eval(entry, params, &u, &v, &mut slices).unwrap();
    }
    let reference = interp(function, params, &u, &v);
    let scale: Vec<f32> = (0..width)
        .map(|c| {
            let finite: Vec<f64> = reference
                .iter()
                .map(|r| f64::from(r[c]))
                .filter(|x| x.is_finite())
                .collect();
            let mean_square =
                finite.iter().map(|x| x * x).sum::<f64>() / finite.len().max(1) as f64;
            mean_square.sqrt() as f32
        })
        .collect();
    let mut result = Comparison {
        values: n * width,
        ..Comparison::default()
    };
    for i in 0..n {
        for c in 0..width {
            let (got, want) = (outs[c][i], reference[i][c]);
            if close(got, want) {
                continue;
            }
            // How far does the interpreter itself move for input moves of 1
            // to 8 ulps? An error of an ulp or two in an inner value larger
            // than u (the phase of marble's bands, tens of radians) is worth
            // several ulps of u: marble's F_v at (-0.411, -0.2266) moves by
            // 2.2e-7 for 2 ulps of v but by 7.8e-6 for 8, and the fast
            // flavour lands 2.9e-6 from the interpreter there.
            const NUDGES: [(i32, i32); 12] = [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (2, 0),
                (0, 2),
                (4, 0),
                (-4, 0),
                (0, 4),
                (0, -4),
                (8, 0),
                (0, 8),
            ];
            let mut spread = 0.0f32;
            for (du, dv) in NUDGES {
                let p = interp(function, params, &[nudge(u[i], du)], &[nudge(v[i], dv)]);
                spread = spread.max((p[0][c] - want).abs());
            }
            let line = format!(
                "{name} {} [{c}] at ({:e}, {:e}): jit {:e}, interpreter {:e} (its spread {:e})",
                entry.name(),
                u[i],
                v[i],
                got,
                want,
                spread
            );
            if (got - want).abs() <= 2.0 * spread && got.is_finite() {
                result.ill_conditioned.push(line);
            } else if fast && (got - want).abs() <= 1e-4 * scale[c] {
                result
                    .within_scale
                    .push(format!("{line}, scale {:e}", scale[c]));
            } else {
                result.bad.push(line);
            }
        }
    }
    result
}

/// Non-default param values: 70% of the way through a declared range,
/// otherwise a nudge of the default.
fn varied_params(module: &Module) -> ParamValues {
    let values = module
        .params
        .iter()
        .map(|p| {
            let pick = |x: f64| match p.range {
                Some((lo, hi)) => lo + 0.7 * (hi - lo),
                None => x * 1.25 + 0.1,
            };
            match &p.default {
                ConstValue::Bool(b) => ConstValue::Bool(!b),
                ConstValue::Int(i) => ConstValue::Int(match p.range {
                    Some(_) => pick(*i as f64).round() as i32,
                    None => i + 1,
                }),
                ConstValue::Float(c) => {
                    ConstValue::Float(c.iter().map(|&x| pick(x as f64) as f32).collect())
                }
            }
        })
        .collect();
    ParamValues { values }
}

fn check_module(name: &str, module: &Module, options: JitOptions) -> Comparison {
    let jit = JitShader::compile_with(module, options).unwrap_or_else(|e| panic!("{name}: {e}"));
    let t = jit.compile_time();
    eprintln!(
        "{name}{}: {} + {} + {} IR exprs, compiled in {:.1} ms (height {:.1}, grad {:.1}, albedo {:.1})",
        if options.fast_math { " (fast)" } else { "" },
        module.height.exprs.len(),
        module.height_grad.exprs.len(),
        module.albedo.as_ref().map_or(0, |a| a.exprs.len()),
        t.total.as_secs_f64() * 1e3,
        t.height.as_secs_f64() * 1e3,
        t.height_grad.as_secs_f64() * 1e3,
        t.albedo.map_or(0.0, |a| a.as_secs_f64() * 1e3)
    );
    let mut all = Comparison::default();
    let mut more = Vec::new();
    for params in [ParamValues::defaults(module), varied_params(module)] {
        let fast = options.fast_math;
        more.push(compare(
            name,
            &jit,
            Entry::Height,
            &module.height,
            &params,
            fast,
        ));
        more.push(compare(
            name,
            &jit,
            Entry::HeightGrad,
            &module.height_grad,
            &params,
            fast,
        ));
        if let Some(albedo) = &module.albedo {
            more.push(compare(name, &jit, Entry::Albedo, albedo, &params, fast));
        }
    }
    for c in more {
        all.values += c.values;
        all.ill_conditioned.extend(c.ill_conditioned);
        all.within_scale.extend(c.within_scale);
        all.bad.extend(c.bad);
    }
    for line in &all.ill_conditioned {
        eprintln!("  ill-conditioned: {line}");
    }
    for line in &all.within_scale {
        eprintln!("  within 1e-4 of scale: {line}");
    }
    all
}

/// Every value within SPEC §9 tolerance, except at points where the
/// interpreter itself is that sensitive to a 1-8 ulp move of (u, v), and
/// (fast flavour) within 1e-4 of the output's scale; both must stay rare
/// (at most `percent` of a program's values each).
fn report(name: &str, c: &Comparison, percent: usize) {
    let shown: Vec<&String> = c.bad.iter().take(20).collect();
    assert!(
        c.bad.is_empty(),
        "{name}: {} disagreements, first ones:\n{shown:#?}",
        c.bad.len()
    );
    assert!(
        c.ill_conditioned.len() * 100 <= c.values * percent,
        "{name}: {} of {} values only agree to the function's conditioning",
        c.ill_conditioned.len(),
        c.values
    );
    assert!(
        c.within_scale.len() * 100 <= c.values * percent,
        "{name}: {} of {} values only agree to 1e-4 of their scale",
        c.within_scale.len(),
        c.values
    );
}

/// The JIT flavours checked, each with its limit on ill-conditioned values
/// (percent).
const FLAVOURS: [(JitOptions, usize); 2] = [(JitOptions::PRECISE, 1), (JitOptions::FAST, 3)];

#[test]
fn shader_files_agree_with_the_interpreter() {
    let files = shader_files();
    assert!(!files.is_empty(), "no .bump files found");
    for path in files {
        let source = std::fs::read_to_string(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let compiled = wrinkle_compiler::compile(&source, &name)
            .unwrap_or_else(|e| panic!("{name} does not compile:\n{}", e.render()));
        for (options, percent) in FLAVOURS {
            report(
                &name,
                &check_module(&name, &compiled.module, options),
                percent,
            );
        }
    }
}

#[test]
fn prelude_programs_agree_with_the_interpreter() {
    for (name, source) in PROGRAMS {
        let compiled = wrinkle_compiler::compile(source, name)
            .unwrap_or_else(|e| panic!("{name} does not compile:\n{}", e.render()));
        for (options, percent) in FLAVOURS {
            report(
                name,
                &check_module(name, &compiled.module, options),
                percent,
            );
        }
    }
}
