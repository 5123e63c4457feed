//! Accuracy of every vector transcendental against f64, over dense ranges.
//!
//! Error is measured in f32 ulps of the f64 reference (`ulp(r)` = the f32
//! spacing at |r|, at least 2^-149). Bounds asserted (both FMA and non-FMA
//! code):
//! - `exp exp2 log log2 sinh cosh tanh asin acos atan atan2 pow`: ≤ 4 ulp;
//! - `sin cos`, fast f32 kernels (`JitOptions::fast_math`, the renderer's):
//!   ≤ 2 ulp with no absolute slack, on dense ranges up to |x| = 1e9
//!   (`sin(1000·x)` for |x| ≤ 1e6) and right next to multiples of π/2
//!   (measured 1.56); precise f64 kernels (the default): ≤ 0.5001 ulp, or
//!   2^-26 absolute for |x| ≤ 64 and 1.5e-7 beyond (near the zeros);
//! - `exp`, fast f32 kernel: ≤ 2 ulp (subnormal results included);
//! - `tan`: ≤ 4 ulp or 1e-7·max(1, |tan|²) (the derivative amplifies the
//!   reduction error near the poles).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod jit_support;

use jit_support::{FnBuilder, module};
use wrinkle_compiler::ir::{Builtin, ExprId, ParamValues, Type};
use wrinkle_runtime::jit::{JitOptions, JitShader};

fn ulp_f32(r: f64) -> f64 {
    let a = r.abs();
    if !a.is_finite() {
        return f64::INFINITY;
    }
    let min = 2f64.powi(-149);
    if a < 2f64.powi(-126) {
        return min;
    }
    let e = a.log2().floor();
    2f64.powf(e - 23.0).max(min)
}

fn reference(b: Builtin, x: f64, y: f64) -> f64 {
    match b {
        Builtin::Sin => x.sin(),
        Builtin::Cos => x.cos(),
        Builtin::Tan => x.tan(),
        Builtin::Asin => x.asin(),
        Builtin::Acos => x.acos(),
        Builtin::Atan => x.atan(),
        Builtin::Atan2 => x.atan2(y),
        Builtin::Exp => x.exp(),
        Builtin::Exp2 => x.exp2(),
        Builtin::Log => x.ln(),
        Builtin::Log2 => x.log2(),
        Builtin::Pow => x.powf(y),
        Builtin::Sinh => x.sinh(),
        Builtin::Cosh => x.cosh(),
        Builtin::Tanh => x.tanh(),
        _ => unreachable!(),
    }
}

#[derive(Clone, Copy)]
struct Case {
    builtin: Builtin,
    lo: f32,
    hi: f32,
    /// Second operand range (atan2, pow), sampled on a coarse grid.
    second: Option<(f32, f32)>,
    ulps: f64,
    /// Absolute error also accepted (0: none).
    abs: f64,
}

fn case(builtin: Builtin, lo: f32, hi: f32, ulps: f64, abs: f64) -> Case {
    Case {
        builtin,
        lo,
        hi,
        second: None,
        ulps,
        abs,
    }
}

fn shader(b: Builtin, options: JitOptions, paired: bool) -> JitShader {
    let mut f = FnBuilder::entry("height", Type::Float);
    let u = f.u();
    let v = f.v();
    let args: Vec<ExprId> = if b.arity() == 2 { vec![u, v] } else { vec![u] };
    // The partner of a sin or cos of the same operand routes both through
    // the shared sin/cos kernel, so the paired cases test that kernel.
    if paired {
        match b {
            Builtin::Sin => {
                f.call(Builtin::Cos, &args);
            }
            Builtin::Cos => {
                f.call(Builtin::Sin, &args);
            }
            _ => {}
        }
    }
    let r = f.call(b, &args);
    let m = module(f.finish(r), vec![]);
    JitShader::compile_with(&m, options).unwrap()
}

/// Runs a case and returns the worst error in ulps (after forgiving the
/// absolute tolerance) and the worst absolute error, panicking with the
/// worst point if over the bound. `sin`/`cos` (alone and paired), `tan`
/// and `exp` run with the fast f32 kernels and the precise f64 ones
/// (correctly rounded up to the kernels' own error).
fn run(c: &Case, allow_fma: bool) -> (f64, f64) {
    let fast = JitOptions {
        allow_fma,
        fast_math: true,
        ..JitOptions::PRECISE
    };
    let precise = JitOptions {
        allow_fma,
        fast_math: false,
        ..JitOptions::PRECISE
    };
    // (fast case, precise case): the cases give sin/cos's fast bound and
    // exp's precise one.
    let (fast_case, precise_case) = match c.builtin {
        Builtin::Sin | Builtin::Cos => (*c, precise_trig(c)),
        // tan has the precise kernel in both flavours.
        Builtin::Tan => (precise_trig(c), precise_trig(c)),
        Builtin::Exp => (Case { ulps: 2.0, ..*c }, *c),
        _ => return run_one(c, precise, false),
    };
    let paired_too = matches!(c.builtin, Builtin::Sin | Builtin::Cos);
    let mut worst = (0.0f64, 0.0f64);
    for paired in [false, true] {
        if paired && !paired_too {
            continue;
        }
        for (case, options) in [(&fast_case, fast), (&precise_case, precise)] {
            let w = run_one(case, options, paired);
            worst = (worst.0.max(w.0), worst.1.max(w.1));
        }
    }
    worst
}

/// The precise kernels' bound for a `sin`/`cos`/`tan` case (the case's own
/// bound is the fast flavour's): 0.5 ulp plus the f64
/// kernels' own error, with a tiny absolute slack near the zeros.
fn precise_trig(c: &Case) -> Case {
    let abs = if c.hi <= 64.0 { 2f64.powi(-26) } else { 1.5e-7 };
    Case {
        ulps: 0.5001,
        abs,
        ..*c
    }
}

fn run_one(c: &Case, options: JitOptions, paired: bool) -> (f64, f64) {
    let jit = shader(c.builtin, options, paired);
    const N: usize = 1 << 20;
    let mut u = Vec::with_capacity(N);
    let mut v = Vec::with_capacity(N);
    let seconds: Vec<f32> = match c.second {
        None => vec![0.0],
        Some((lo, hi)) => (0..64).map(|k| lo + (hi - lo) * k as f32 / 63.0).collect(),
    };
    let per = N / seconds.len();
    for &s in &seconds {
        for i in 0..per {
            let t = i as f64 / (per - 1) as f64;
            u.push((c.lo as f64 + (c.hi as f64 - c.lo as f64) * t) as f32);
            v.push(s);
        }
    }
    let mut out = vec![0.0; u.len()];
    jit.eval_height(&ParamValues { values: vec![] }, &u, &v, &mut out)
        .unwrap();
    let mut worst = (0.0f64, 0usize);
    let mut worst_abs = 0.0f64;
    for i in 0..u.len() {
        let r = reference(c.builtin, u[i] as f64, v[i] as f64);
        let got = out[i] as f64;
        if r.is_nan() {
            assert!(
                got.is_nan(),
                "{}({}, {}) = {got}, want NaN",
                c.builtin.name(),
                u[i],
                v[i]
            );
            continue;
        }
        if r.abs() > f32::MAX as f64 {
            // Overflow in f32: must be the infinity of that sign (or MAX
            // when the rounding boundary is within an ulp).
            assert!(
                got.is_infinite() || got.abs() >= f32::MAX as f64,
                "{} overflow at {}",
                c.builtin.name(),
                u[i]
            );
            continue;
        }
        let err = (got - r).abs();
        worst_abs = worst_abs.max(err);
        let mut bound_abs = c.abs;
        if c.builtin == Builtin::Tan {
            bound_abs *= (r * r).max(1.0);
        }
        if err <= bound_abs {
            continue;
        }
        let ulps = err / ulp_f32(r);
        if ulps > worst.0 {
            worst = (ulps, i);
        }
    }
    let i = worst.1;
    assert!(
        worst.0 <= c.ulps,
        "{}{}{} on [{}, {}] (fma {}): {:.2} ulp at x={:e} y={:e}: jit {:e}, f64 {:e}",
        c.builtin.name(),
        if paired { " (paired)" } else { "" },
        if options.fast_math { " (fast)" } else { "" },
        c.lo,
        c.hi,
        jit.uses_fma(),
        worst.0,
        u[i],
        v[i],
        out[i],
        reference(c.builtin, u[i] as f64, v[i] as f64)
    );
    (worst.0, worst_abs)
}

fn cases() -> Vec<Case> {
    use Builtin as F;
    // Correctly rounded up to the f64 kernels' own error (~1e-5 ulp).
    const CR: f64 = 0.5001;
    // f32 minimax polynomials after an (almost) exact reduction.
    const TRIG: f64 = 2.0;
    let mut cs = vec![
        case(F::Sin, -64.0, 64.0, TRIG, 0.0),
        case(F::Cos, -64.0, 64.0, TRIG, 0.0),
        case(F::Sin, -1e4, 1e4, TRIG, 0.0),
        case(F::Cos, -1e4, 1e4, TRIG, 0.0),
        case(F::Sin, -1e6, 1e6, TRIG, 0.0),
        case(F::Cos, -1e6, 1e6, TRIG, 0.0),
        case(F::Sin, -1e-3, 1e-3, TRIG, 0.0),
        case(F::Sin, -1.4e5, 1.4e5, TRIG, 0.0),
        case(F::Cos, -1.4e5, 1.4e5, TRIG, 0.0),
        case(F::Sin, -1e9, 1e9, TRIG, 0.0),
        case(F::Cos, -1e9, 1e9, TRIG, 0.0),
        case(F::Tan, -64.0, 64.0, 4.0, 1e-7),
        case(F::Tan, -1e-3, 1e-3, 4.0, 0.0),
        // sin/cos's reductions, exact to 2³² (Cephes' own was 65 ulp off at
        // 1.04e6).
        case(F::Tan, -1e4, 1e4, 4.0, 1e-7),
        case(F::Tan, -1e7, 1e7, 4.0, 1e-7),
        case(F::Tan, -1e9, 1e9, 4.0, 1e-7),
        case(F::Asin, -1.0, 1.0, 4.0, 0.0),
        case(F::Acos, -1.0, 1.0, 4.0, 0.0),
        case(F::Atan, -100.0, 100.0, 4.0, 0.0),
        case(F::Atan, -1e-3, 1e-3, 4.0, 0.0),
        case(F::Exp, -103.0, 88.7, CR, 0.0),
        case(F::Exp, -1.0, 1.0, CR, 0.0),
        case(F::Exp2, -149.0, 127.9, CR, 0.0),
        case(F::Log, 1e-38, 1e3, CR, 0.0),
        case(F::Log, 0.5, 2.0, CR, 0.0),
        case(F::Log, 1e-44, 1e-38, CR, 0.0),
        case(F::Log2, 1e-6, 1e6, CR, 0.0),
        case(F::Log2, 0.5, 2.0, CR, 0.0),
        case(F::Sinh, -89.0, 89.0, 4.0, 0.0),
        case(F::Sinh, -1.5, 1.5, 4.0, 0.0),
        case(F::Cosh, -89.0, 89.0, 4.0, 0.0),
        case(F::Tanh, -10.0, 10.0, 4.0, 0.0),
        case(F::Tanh, -1.0, 1.0, 4.0, 0.0),
    ];
    cs.push(Case {
        second: Some((-10.0, 10.0)),
        ..case(F::Atan2, -10.0, 10.0, 4.0, 0.0)
    });
    cs.push(Case {
        second: Some((-30.0, 30.0)),
        ..case(F::Pow, 0.0, 20.0, CR, 0.0)
    });
    cs.push(Case {
        second: Some((-3.0, 3.0)),
        ..case(F::Pow, -50.0, 50.0, CR, 0.0)
    });
    cs
}

#[test]
fn transcendentals_within_ulp_bounds() {
    for allow_fma in [true, false] {
        for c in cases() {
            let (worst, worst_abs) = run(&c, allow_fma);
            eprintln!(
                "{:>6} [{:>9e}, {:>9e}] fma={allow_fma}: max {worst:.2} ulp beyond {:e} abs; max abs error {worst_abs:.2e}",
                c.builtin.name(),
                c.lo,
                c.hi,
                c.abs
            );
        }
    }
}

/// How often each transcendental is bit-identical to the interpreter (Rust's
/// `f32` methods, i.e. the platform libm), over random arguments; and SPEC §9
/// agreement for all of them.
#[test]
fn agreement_with_the_interpreter() {
    use wrinkle_compiler::interp::{Interpreter, Value};
    let cases: [(Builtin, f32, f32); 15] = [
        (Builtin::Sin, -10.0, 10.0),
        (Builtin::Cos, -10.0, 10.0),
        (Builtin::Tan, -1.5, 1.5),
        (Builtin::Asin, -1.0, 1.0),
        (Builtin::Acos, -1.0, 1.0),
        (Builtin::Atan, -10.0, 10.0),
        (Builtin::Atan2, -10.0, 10.0),
        (Builtin::Exp, -20.0, 20.0),
        (Builtin::Exp2, -20.0, 20.0),
        (Builtin::Log, 0.0, 100.0),
        (Builtin::Log2, 0.0, 100.0),
        (Builtin::Pow, 0.0, 10.0),
        (Builtin::Sinh, -5.0, 5.0),
        (Builtin::Cosh, -5.0, 5.0),
        (Builtin::Tanh, -5.0, 5.0),
    ];
    let mut rng = jit_support::Rng::new(5);
    for (b, lo, hi) in cases {
        let jit = shader(b, JitOptions::default(), true);
        let n = 20_000;
        let u: Vec<f32> = (0..n).map(|_| rng.range(lo, hi)).collect();
        let v: Vec<f32> = (0..n).map(|_| rng.range(-5.0, 5.0)).collect();
        let mut out = vec![0.0; n];
        jit.eval_height(&ParamValues { values: vec![] }, &u, &v, &mut out)
            .unwrap();
        let mut f = FnBuilder::entry("height", Type::Float);
        let x = f.u();
        let y = f.v();
        let args = if b.arity() == 2 { vec![x, y] } else { vec![x] };
        let r = f.call(b, &args);
        let function = f.finish(r);
        let mut it = Interpreter::new(&function, &ParamValues { values: vec![] }).unwrap();
        let mut same = 0;
        for i in 0..n {
            let want = it
                .eval(&[Value::Float(u[i]), Value::Float(v[i])])
                .unwrap()
                .components()[0];
            assert!(
                jit_support::close(out[i], want),
                "{}({}, {}): jit {:e}, interpreter {:e}",
                b.name(),
                u[i],
                v[i],
                out[i],
                want
            );
            if out[i].to_bits() == want.to_bits() {
                same += 1;
            }
        }
        eprintln!(
            "{:>6}: {:.2}% bit-identical to the interpreter",
            b.name(),
            100.0 * same as f64 / n as f64
        );
    }
}

/// `sin`/`cos` right next to multiples of π/2, where the result is tiny and
/// any reduction error is large relative to it: the f32 values nearest
/// `k·π/2` and their neighbours, for k on both sides of the f32/f64
/// reduction switch, measured in ulps of the result with no absolute slack.
#[test]
fn sin_cos_next_to_multiples_of_half_pi() {
    let mut xs = Vec::new();
    let mut k = 1.0f64;
    while k < 2e9 {
        let nearest = (k * std::f64::consts::FRAC_PI_2) as f32;
        for step in -3i32..=3 {
            let x = f32::from_bits((nearest.to_bits() as i32 + step) as u32);
            xs.push(x);
            xs.push(-x);
        }
        k = (k * 1.0007).ceil();
    }
    for allow_fma in [true, false] {
        for b in [Builtin::Sin, Builtin::Cos] {
            for (paired, fast_math) in [(false, false), (false, true), (true, false), (true, true)]
            {
                let options = JitOptions {
                    allow_fma,
                    fast_math,
                    ..JitOptions::PRECISE
                };
                let jit = shader(b, options, paired);
                let zeros = vec![0.0; xs.len()];
                let mut out = vec![0.0; xs.len()];
                jit.eval_height(&ParamValues { values: vec![] }, &xs, &zeros, &mut out)
                    .unwrap();
                let mut worst = (0.0f64, 0usize);
                for (i, (&x, &got)) in xs.iter().zip(&out).enumerate() {
                    let r = reference(b, x as f64, 0.0);
                    let ulps = (got as f64 - r).abs() / ulp_f32(r);
                    if ulps > worst.0 {
                        worst = (ulps, i);
                    }
                }
                let x = xs[worst.1];
                eprintln!(
                    "{} next to k·π/2 (fma={allow_fma}, paired={paired}, fast={fast_math}): max {:.2} ulp at x={x:e} ({} points)",
                    b.name(),
                    worst.0,
                    xs.len()
                );
                assert!(
                    worst.0 <= 2.0,
                    "{}({x:e}) = {:e}, f64 {:e}",
                    b.name(),
                    out[worst.1],
                    reference(b, x as f64, 0.0)
                );
            }
        }
    }
}
