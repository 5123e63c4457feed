//! Accuracy of every vector transcendental against f64, over dense ranges.
//!
//! Error is measured in f32 ulps of the f64 reference (`ulp(r)` = the f32
//! spacing at |r|, at least 2^-149). Bounds asserted (both FMA and non-FMA
//! code):
//! - `exp exp2 log log2 sinh cosh tanh asin acos atan atan2 pow`: ≤ 4 ulp;
//! - `sin cos` for |x| ≤ 64: ≤ 4 ulp or 2^-26 absolute; for |x| up to 1e6
//!   (`sin(1000·x)` for |x| ≤ 1000): ≤ 4 ulp or 1.5e-7 absolute (reduction
//!   error near the zeros);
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

fn shader(b: Builtin, allow_fma: bool, paired: bool) -> JitShader {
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
    JitShader::compile_with(&m, JitOptions { allow_fma }).unwrap()
}

/// Runs a case and returns the worst error in ulps (after forgiving the
/// absolute tolerance) and the worst absolute error, panicking with the
/// worst point if over the bound.
fn run(c: &Case, allow_fma: bool) -> (f64, f64) {
    let mut worst = run_one(c, allow_fma, false);
    if matches!(c.builtin, Builtin::Sin | Builtin::Cos) {
        let paired = run_one(c, allow_fma, true);
        worst = (worst.0.max(paired.0), worst.1.max(paired.1));
    }
    worst
}

fn run_one(c: &Case, allow_fma: bool, paired: bool) -> (f64, f64) {
    let jit = shader(c.builtin, allow_fma, paired);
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
        "{}{} on [{}, {}] (fma {}): {:.2} ulp at x={:e} y={:e}: jit {:e}, f64 {:e}",
        c.builtin.name(),
        if paired { " (paired)" } else { "" },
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
    let mut cs = vec![
        case(F::Sin, -64.0, 64.0, CR, 2f64.powi(-26)),
        case(F::Cos, -64.0, 64.0, CR, 2f64.powi(-26)),
        case(F::Sin, -1e4, 1e4, CR, 1.5e-7),
        case(F::Cos, -1e4, 1e4, CR, 1.5e-7),
        case(F::Sin, -1e6, 1e6, CR, 1.5e-7),
        case(F::Cos, -1e6, 1e6, CR, 1.5e-7),
        case(F::Sin, -1e-3, 1e-3, CR, 0.0),
        case(F::Tan, -64.0, 64.0, 4.0, 1e-7),
        case(F::Tan, -1e-3, 1e-3, 4.0, 0.0),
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
        let jit = shader(b, true, true);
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
