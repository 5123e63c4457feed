//! Control flow, ints, bools, conversions, params and vector plumbing: JIT vs
//! hand-written Rust versions of the same programs and vs the reference
//! interpreter.
//!
//! Covers uniform and divergent `if` (including the front end's
//! `if !done` early-return pattern), uniform and per-lane loops (empty,
//! reversed, clamped to 1024, overflowing differences, nested, inside a
//! divergent arm), every unary/binary op on every type, and params of every
//! type with non-default values.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod jit_support;

use jit_support::{COUNTS, FnBuilder, Rng, close, interp, module, param};
use wrinkle_compiler::ir::{
    BinaryOp as B, Builtin, ConstValue, Module, ParamValues, Type, UnaryOp,
};
use wrinkle_compiler::numeric;
use wrinkle_runtime::jit::{JitOptions, JitShader};

fn no_params() -> ParamValues {
    ParamValues { values: vec![] }
}

/// Evaluates `height` of `m` at mixed random points and compares with `want`.
fn check(m: &Module, params: &ParamValues, want: impl Fn(f32, f32) -> f32, what: &str) {
    for allow_fma in [true, false] {
        // Fast sin/cos with FMA, precise without: both kernels, both paths.
        let options = JitOptions {
            allow_fma,
            fast_math: allow_fma,
            ..JitOptions::PRECISE
        };
        let jit = JitShader::compile_with(m, options).unwrap();
        for n in COUNTS {
            let mut rng = Rng::new(n as u64 + 11);
            let u: Vec<f32> = (0..n).map(|_| rng.point()).collect();
            let v: Vec<f32> = (0..n).map(|_| rng.point()).collect();
            let mut out = vec![f32::NAN; n];
            jit.eval_height(params, &u, &v, &mut out).unwrap();
            let reference = interp(&m.height, params, &u, &v);
            for i in 0..n {
                let w = want(u[i], v[i]);
                assert!(
                    close(out[i], w),
                    "{what}: at u={:e} v={:e}: jit {:e}, want {:e}",
                    u[i],
                    v[i],
                    out[i],
                    w
                );
                assert!(
                    close(out[i], reference[i][0]),
                    "{what}: at u={:e} v={:e}: jit {:e}, interpreter {:e}",
                    u[i],
                    v[i],
                    out[i],
                    reference[i][0]
                );
            }
        }
    }
}

#[test]
fn divergent_if_else_stores() {
    let mut f = FnBuilder::entry("height", Type::Float);
    let x = f.local("x", Type::Float);
    let u = f.u();
    let v = f.v();
    let c = f.binary(B::Lt, u, v);
    f.if_else(
        c,
        |f| {
            let s = f.call(Builtin::Sin, &[u]);
            f.store(x, s);
        },
        |f| {
            let s = f.call(Builtin::Cos, &[v]);
            f.store(x, s);
        },
    );
    let r = f.load(x);
    let m = module(f.finish(r), vec![]);
    check(
        &m,
        &no_params(),
        |u, v| if u < v { u.sin() } else { v.cos() },
        "if/else",
    );
}

/// `if u > 0 { return 1 } if v > 0 { if u < -1 { return 2 } } return 3 + u`
/// lowered as the front end does, with a `done` flag.
#[test]
fn early_return_pattern() {
    let mut f = FnBuilder::entry("height", Type::Float);
    let done = f.local("done", Type::Bool);
    let ret = f.local("ret", Type::Float);
    let fals = f.boolean(false);
    f.store(done, fals);
    let zero = f.float(0.0);
    f.store(ret, zero);
    let u = f.u();
    let v = f.v();
    let c1 = f.binary(B::Gt, u, zero);
    f.if_else(
        c1,
        |f| {
            let one = f.float(1.0);
            f.store(ret, one);
            let t = f.boolean(true);
            f.store(done, t);
        },
        |_| {},
    );
    let d = f.load(done);
    let nd = f.unary(UnaryOp::Not, d);
    f.if_else(
        nd,
        |f| {
            let c2 = f.binary(B::Gt, v, zero);
            f.if_else(
                c2,
                |f| {
                    let m1 = f.float(-1.0);
                    let c3 = f.binary(B::Lt, u, m1);
                    f.if_else(
                        c3,
                        |f| {
                            let two = f.float(2.0);
                            f.store(ret, two);
                            let t = f.boolean(true);
                            f.store(done, t);
                        },
                        |_| {},
                    );
                },
                |_| {},
            );
        },
        |_| {},
    );
    let d = f.load(done);
    let nd = f.unary(UnaryOp::Not, d);
    f.if_else(
        nd,
        |f| {
            let three = f.float(3.0);
            let s = f.add(three, u);
            f.store(ret, s);
            let t = f.boolean(true);
            f.store(done, t);
        },
        |_| {},
    );
    let r = f.load(ret);
    let m = module(f.finish(r), vec![]);
    let want = |u: f32, v: f32| {
        if u > 0.0 {
            1.0
        } else if v > 0.0 && u < -1.0 {
            2.0
        } else {
            3.0 + u
        }
    };
    check(&m, &no_params(), want, "early return");
}

/// `if flag { x = u } else if k > 2 { x = v } else { x = u * v }` on params.
#[test]
fn uniform_if_on_params() {
    let mut f = FnBuilder::entry("height", Type::Float);
    let x = f.local("x", Type::Float);
    let flag = f.param(0, Type::Bool);
    let k = f.param(1, Type::Int);
    let u = f.u();
    let v = f.v();
    f.if_else(
        flag,
        |f| f.store(x, u),
        |f| {
            let two = f.int(2);
            let c = f.binary(B::Gt, k, two);
            f.if_else(
                c,
                |f| f.store(x, v),
                |f| {
                    let p = f.mul(u, v);
                    f.store(x, p);
                },
            );
        },
    );
    let r = f.load(x);
    let params = vec![
        param("flag", Type::Bool, ConstValue::Bool(true)),
        param("k", Type::Int, ConstValue::Int(0)),
    ];
    let m = module(f.finish(r), params);
    for (flag, k) in [(true, 0), (false, 3), (false, 2), (false, -5)] {
        let values = ParamValues {
            values: vec![ConstValue::Bool(flag), ConstValue::Int(k)],
        };
        check(
            &m,
            &values,
            |u, v| {
                if flag {
                    u
                } else if k > 2 {
                    v
                } else {
                    u * v
                }
            },
            "uniform if",
        );
    }
}

/// `acc = 0; for i in a..b { acc += float(i) * 0.5 + u }` for uniform bounds
/// from params (empty, reversed, normal, clamped to 1024).
#[test]
fn uniform_loops() {
    let mut f = FnBuilder::entry("height", Type::Float);
    let acc = f.local("acc", Type::Float);
    let i = f.local("i", Type::Int);
    let zero = f.float(0.0);
    f.store(acc, zero);
    let a = f.param(0, Type::Int);
    let b = f.param(1, Type::Int);
    let u = f.u();
    f.for_loop(i, a, b, |f| {
        let iv = f.load(i);
        let fi = f.convert(iv, Type::Float);
        let half = f.float(0.5);
        let t = f.mul(fi, half);
        let t = f.add(t, u);
        let cur = f.load(acc);
        let s = f.add(cur, t);
        f.store(acc, s);
    });
    let r = f.load(acc);
    let params = vec![
        param("a", Type::Int, ConstValue::Int(0)),
        param("b", Type::Int, ConstValue::Int(4)),
    ];
    let m = module(f.finish(r), params);
    for (a, b) in [
        (0, 4),
        (3, 3),
        (5, -2),
        (-7, 100),
        (0, 5000),
        (i32::MIN, i32::MAX),
        (i32::MAX - 2, i32::MAX),
    ] {
        let values = ParamValues {
            values: vec![ConstValue::Int(a), ConstValue::Int(b)],
        };
        let trips = (b as i64 - a as i64).clamp(0, 1024);
        check(
            &m,
            &values,
            |u, _| {
                let mut acc = 0.0f32;
                for k in 0..trips {
                    let i = (a as i64 + k) as i32;
                    acc += i as f32 * 0.5 + u;
                }
                acc
            },
            &format!("uniform loop {a}..{b}"),
        );
    }
}

/// Per-lane bounds: `for i in int(u)..int(v) { acc += 1 + float(i % 3) }`,
/// including saturated ends whose difference overflows i32.
#[test]
fn per_lane_loops() {
    let mut f = FnBuilder::entry("height", Type::Float);
    let acc = f.local("acc", Type::Float);
    let i = f.local("i", Type::Int);
    let zero = f.float(0.0);
    f.store(acc, zero);
    let u = f.u();
    let v = f.v();
    let a = f.convert(u, Type::Int);
    let b = f.convert(v, Type::Int);
    f.for_loop(i, a, b, |f| {
        let iv = f.load(i);
        let three = f.int(3);
        let r = f.binary(B::Mod, iv, three);
        let fr = f.convert(r, Type::Float);
        let one = f.float(1.0);
        let t = f.add(one, fr);
        let cur = f.load(acc);
        let s = f.add(cur, t);
        f.store(acc, s);
    });
    let r = f.load(acc);
    let m = module(f.finish(r), vec![]);
    let want = |u: f32, v: f32| {
        let (a, b) = (u as i32, v as i32);
        let trips = (b as i64 - a as i64).clamp(0, 1024);
        let mut acc = 0.0f32;
        for k in 0..trips {
            let i = (a as i64 + k) as i32;
            acc += 1.0 + numeric::int_mod(i, 3) as f32;
        }
        acc
    };
    check(&m, &no_params(), want, "per-lane loop");
    // Saturated bounds in some lanes only.
    let jit = JitShader::compile(&m).unwrap();
    let u = [-1e10f32, 0.0, 3.0, 1e10, -1e10, f32::NAN, -5.0, 2.0];
    let v = [1e10f32, 1e10, 1.0, -1e10, 0.0, 4.0, -5.0, 900.0];
    let mut out = [0.0f32; 8];
    jit.eval_height(&no_params(), &u, &v, &mut out).unwrap();
    for k in 0..8 {
        assert!(
            close(out[k], want(u[k], v[k])),
            "lane {k}: {} vs {}",
            out[k],
            want(u[k], v[k])
        );
    }
}

/// A loop inside a divergent arm, a divergent `if` inside a loop, and
/// nested per-lane loops whose inner bound depends on the outer counter.
#[test]
fn nested_control_flow() {
    let mut f = FnBuilder::entry("height", Type::Float);
    let acc = f.local("acc", Type::Float);
    let i = f.local("i", Type::Int);
    let j = f.local("j", Type::Int);
    let zero = f.float(0.0);
    f.store(acc, zero);
    let u = f.u();
    let v = f.v();
    let c = f.binary(B::Gt, u, zero);
    f.if_else(
        c,
        |f| {
            let z = f.int(0);
            let n = f.int(3);
            f.for_loop(i, z, n, |f| {
                let cur = f.load(acc);
                let s = f.add(cur, u);
                f.store(acc, s);
            });
        },
        |f| {
            let z = f.int(0);
            let five = f.float(5.0);
            let vc = f.call(Builtin::Abs, &[v]);
            let vc = f.call(Builtin::Min, &[vc, five]);
            let n = f.convert(vc, Type::Int);
            f.for_loop(i, z, n, |f| {
                let iv = f.load(i);
                let uc = f.call(Builtin::Abs, &[u]);
                let seven = f.float(7.0);
                let uc = f.call(Builtin::Min, &[uc, seven]);
                let m = f.convert(uc, Type::Int);
                f.for_loop(j, iv, m, |f| {
                    let jv = f.load(j);
                    let two = f.int(2);
                    let r = f.binary(B::Mod, jv, two);
                    let zi = f.int(0);
                    let even = f.binary(B::Eq, r, zi);
                    f.if_else(
                        even,
                        |f| {
                            let cur = f.load(acc);
                            let one = f.float(1.0);
                            let s = f.add(cur, one);
                            f.store(acc, s);
                        },
                        |f| {
                            let cur = f.load(acc);
                            let half = f.float(0.5);
                            let s = f.mul(cur, half);
                            f.store(acc, s);
                        },
                    );
                });
            });
        },
    );
    let r = f.load(acc);
    let m = module(f.finish(r), vec![]);
    let want = |u: f32, v: f32| {
        let mut acc = 0.0f32;
        if u > 0.0 {
            for _ in 0..3 {
                acc += u;
            }
        } else {
            let vc = v.abs();
            let n = (if 5.0 < vc { 5.0 } else { vc }) as i32;
            for i in 0..n.max(0) {
                let uc = u.abs();
                let m = (if 7.0 < uc { 7.0 } else { uc }) as i32;
                for j in i..m.max(i) {
                    if j % 2 == 0 {
                        acc += 1.0;
                    } else {
                        acc *= 0.5;
                    }
                }
            }
        }
        acc
    };
    check(&m, &no_params(), want, "nested");
}

/// Every int operation, bit-exact: the result comes back as
/// `(float(r / 65536), float(r % 65536))`, both exact in f32.
#[test]
fn int_operations_exact() {
    type IntOp = (&'static str, fn(i32, i32) -> i32);
    let ops: [IntOp; 14] = [
        ("add", |a, b| a.wrapping_add(b)),
        ("sub", |a, b| a.wrapping_sub(b)),
        ("mul", |a, b| a.wrapping_mul(b)),
        ("div", numeric::int_div),
        ("mod", numeric::int_mod),
        ("neg", |a, _| a.wrapping_neg()),
        ("abs", |a, _| a.wrapping_abs()),
        ("sign", |a, _| a.signum()),
        ("min", |a, b| if b < a { b } else { a }),
        ("max", |a, b| if b > a { b } else { a }),
        ("clamp", |a, b| {
            let m = if -3 > a { -3 } else { a };
            if b < m { b } else { m }
        }),
        ("cmp", |a, b| {
            (a < b) as i32
                + 2 * (a <= b) as i32
                + 4 * (a > b) as i32
                + 8 * (a >= b) as i32
                + 16 * (a == b) as i32
                + 32 * (a != b) as i32
        }),
        ("bool", |a, b| {
            let (x, y) = (a > 0, b > 0);
            (x && y) as i32
                + 2 * (x || y) as i32
                + 4 * (!x) as i32
                + 8 * (x == y) as i32
                + 16 * (x != y) as i32
        }),
        ("select", |a, b| if a > b { a } else { b.wrapping_mul(3) }),
    ];
    let ints = [
        0,
        1,
        -1,
        2,
        -2,
        3,
        -3,
        7,
        -7,
        65536,
        -65537,
        i32::MAX,
        i32::MIN,
        i32::MIN + 1,
        123_456_789,
        -987_654_321,
    ];
    let mut u = Vec::new();
    let mut v = Vec::new();
    for &a in &ints {
        for &b in &ints {
            // Exactly representable floats that convert back to a and b
            // (saturating at the ends).
            u.push(a as f32);
            v.push(b as f32);
        }
    }
    for (name, op) in ops {
        let mut f = FnBuilder::entry("height_grad", Type::Vec3);
        let uu = f.u();
        let vv = f.v();
        let a = f.convert(uu, Type::Int);
        let b = f.convert(vv, Type::Int);
        let r = match name {
            "add" => f.binary(B::Add, a, b),
            "sub" => f.binary(B::Sub, a, b),
            "mul" => f.binary(B::Mul, a, b),
            "div" => f.binary(B::Div, a, b),
            "mod" => f.binary(B::Mod, a, b),
            "neg" => f.unary(UnaryOp::Neg, a),
            "abs" => f.call(Builtin::Abs, &[a]),
            "sign" => f.call(Builtin::Sign, &[a]),
            "min" => f.call(Builtin::Min, &[a, b]),
            "max" => f.call(Builtin::Max, &[a, b]),
            "clamp" => {
                let lo = f.int(-3);
                f.call(Builtin::Clamp, &[a, lo, b])
            }
            "cmp" => {
                let mut total = f.int(0);
                for (k, op) in [B::Lt, B::Le, B::Gt, B::Ge, B::Eq, B::Ne]
                    .into_iter()
                    .enumerate()
                {
                    let c = f.binary(op, a, b);
                    let ci = f.convert(c, Type::Int);
                    let w = f.int(1 << k);
                    let t = f.binary(B::Mul, ci, w);
                    total = f.binary(B::Add, total, t);
                }
                total
            }
            "bool" => {
                let z = f.int(0);
                let x = f.binary(B::Gt, a, z);
                let y = f.binary(B::Gt, b, z);
                let nx = f.unary(UnaryOp::Not, x);
                let results = [
                    f.binary(B::And, x, y),
                    f.binary(B::Or, x, y),
                    nx,
                    f.binary(B::Eq, x, y),
                    f.binary(B::Ne, x, y),
                ];
                let mut total = f.int(0);
                for (k, c) in results.into_iter().enumerate() {
                    let ci = f.convert(c, Type::Int);
                    let w = f.int(1 << k);
                    let t = f.binary(B::Mul, ci, w);
                    total = f.binary(B::Add, total, t);
                }
                total
            }
            "select" => {
                let c = f.binary(B::Gt, a, b);
                let three = f.int(3);
                let b3 = f.binary(B::Mul, b, three);
                f.select(c, a, b3)
            }
            _ => unreachable!(),
        };
        let k = f.int(65536);
        let hi = f.binary(B::Div, r, k);
        let lo = f.binary(B::Mod, r, k);
        let hif = f.convert(hi, Type::Float);
        let lof = f.convert(lo, Type::Float);
        let zero = f.float(0.0);
        let out = f.compose(&[hif, lof, zero]);
        let m = jit_support::grad_module(f.finish(out));
        let jit = JitShader::compile(&m).unwrap();
        let n = u.len();
        let (mut o0, mut o1, mut o2) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        jit.eval_grad(&no_params(), &u, &v, &mut o0, &mut o1, &mut o2)
            .unwrap();
        for i in 0..n {
            let (a, b) = (u[i] as i32, v[i] as i32);
            let want = op(a, b);
            let got_hi = o0[i] as i32;
            let got_lo = o1[i] as i32;
            let got = got_hi.wrapping_mul(65536).wrapping_add(got_lo);
            assert_eq!(
                (got_hi, got_lo),
                (numeric::int_div(want, 65536), numeric::int_mod(want, 65536)),
                "{name}({a}, {b}): jit {got}, want {want}"
            );
        }
    }
}

/// Conversions: `int(x)` saturating with NaN → 0, `float(i)`, bools.
#[test]
fn conversions() {
    let mut f = FnBuilder::entry("height_grad", Type::Vec3);
    let u = f.u();
    let v = f.v();
    let i = f.convert(u, Type::Int);
    let k = f.int(1000);
    let hi = f.binary(B::Div, i, k);
    let lo = f.binary(B::Mod, i, k);
    let hif = f.convert(hi, Type::Float);
    let lof = f.convert(lo, Type::Float);
    let c = f.binary(B::Lt, u, v);
    let ci = f.convert(c, Type::Int);
    let cf = f.convert(c, Type::Float);
    let cif = f.convert(ci, Type::Float);
    let two = f.float(2.0);
    let t = f.mul(cf, two);
    let bits = f.add(t, cif);
    let out = f.compose(&[hif, lof, bits]);
    let m = jit_support::grad_module(f.finish(out));
    let jit = JitShader::compile(&m).unwrap();
    let u = [
        0.0f32,
        -0.0,
        1.9,
        -1.9,
        2.5e9,
        -2.5e9,
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        123_456.7,
        -0.99,
    ];
    let v = [1.0f32; 11];
    let n = u.len();
    let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    jit.eval_grad(&no_params(), &u, &v, &mut a, &mut b, &mut c)
        .unwrap();
    for k in 0..n {
        let i = u[k] as i32;
        assert_eq!(a[k], numeric::int_div(i, 1000) as f32, "int({})", u[k]);
        assert_eq!(b[k], numeric::int_mod(i, 1000) as f32, "int({})", u[k]);
        let lt = (u[k] < v[k]) as i32 as f32;
        assert_eq!(c[k], 3.0 * lt, "bool conversions at {}", u[k]);
    }
}

/// Float `%`, comparisons (including NaN), negation, select on vectors.
#[test]
fn float_operations() {
    type FloatOp = (&'static str, fn(f32, f32) -> f32);
    let cases: [FloatOp; 6] = [
        ("mod", numeric::float_mod),
        ("div", |a, b| a / b),
        ("neg", |a, _| -a),
        ("cmp", |a, b| {
            ((a < b) as i32
                + 2 * (a <= b) as i32
                + 4 * (a > b) as i32
                + 8 * (a >= b) as i32
                + 16 * (a == b) as i32
                + 32 * (a != b) as i32) as f32
        }),
        ("select", |a, b| if a > b { a - b } else { a * b }),
        ("ne_nan", |a, b| {
            let x = a / b; // 0/0 gives NaN
            ((x != x) as i32) as f32
        }),
    ];
    for (name, want) in cases {
        let mut f = FnBuilder::entry("height", Type::Float);
        let a = f.u();
        let b = f.v();
        let r = match name {
            "mod" => f.binary(B::Mod, a, b),
            "div" => f.binary(B::Div, a, b),
            "neg" => f.unary(UnaryOp::Neg, a),
            "cmp" => {
                let mut total = f.float(0.0);
                for (k, op) in [B::Lt, B::Le, B::Gt, B::Ge, B::Eq, B::Ne]
                    .into_iter()
                    .enumerate()
                {
                    let c = f.binary(op, a, b);
                    let cf = f.convert(c, Type::Float);
                    let w = f.float((1 << k) as f32);
                    let t = f.mul(cf, w);
                    total = f.add(total, t);
                }
                total
            }
            "select" => {
                // On vec2 to exercise per-component select.
                let va = f.compose(&[a, b]);
                let vb = f.compose(&[b, a]);
                let c = f.binary(B::Gt, a, b);
                let d = f.sub(va, vb);
                let p = f.mul(va, vb);
                let s = f.select(c, d, p);
                f.extract(s, 0)
            }
            "ne_nan" => {
                let x = f.binary(B::Div, a, b);
                let c = f.binary(B::Ne, x, x);
                f.convert(c, Type::Float)
            }
            _ => unreachable!(),
        };
        let m = module(f.finish(r), vec![]);
        check(&m, &no_params(), want, name);
        // Zeros and NaN explicitly.
        let jit = JitShader::compile(&m).unwrap();
        let u = [0.0f32, -0.0, f32::NAN, 1.0, -3.5, 0.0];
        let v = [0.0f32, 2.0, 1.0, f32::NAN, 0.0, -0.0];
        let mut out = [0.0f32; 6];
        jit.eval_height(&no_params(), &u, &v, &mut out).unwrap();
        for k in 0..6 {
            assert!(
                close(out[k], want(u[k], v[k])),
                "{name}({}, {}): {} vs {}",
                u[k],
                v[k],
                out[k],
                want(u[k], v[k])
            );
        }
    }
}

/// Params of every type with non-default values, plus swizzles, extracts and
/// splats of them.
#[test]
fn params_of_every_type() {
    let params = vec![
        param("a", Type::Float, ConstValue::Float(vec![1.0])),
        param("n", Type::Int, ConstValue::Int(2)),
        param("b", Type::Bool, ConstValue::Bool(false)),
        param("p", Type::Vec2, ConstValue::Float(vec![0.1, 0.2])),
        param("q", Type::Vec3, ConstValue::Float(vec![1.0, 2.0, 3.0])),
        param("r", Type::Vec4, ConstValue::Float(vec![4.0, 5.0, 6.0, 7.0])),
    ];
    let mut f = FnBuilder::entry("height", Type::Float);
    let u = f.u();
    let v = f.v();
    let a = f.param(0, Type::Float);
    let n = f.param(1, Type::Int);
    let b = f.param(2, Type::Bool);
    let p = f.param(3, Type::Vec2);
    let q = f.param(4, Type::Vec3);
    let r = f.param(5, Type::Vec4);
    // t = a*u + float(n)*v + (b ? 100 : 0) + dot(p.yx, (u, v)) + q.z*r.w
    //     + sum(r.wzy * splat(v)) + length(q.xy)
    let au = f.mul(a, u);
    let nf = f.convert(n, Type::Float);
    let nv = f.mul(nf, v);
    let hundred = f.float(100.0);
    let zero = f.float(0.0);
    let bsel = f.select(b, hundred, zero);
    let pyx = f.swizzle(p, &[1, 0]);
    let uv = f.compose(&[u, v]);
    let d = f.call(Builtin::Dot, &[pyx, uv]);
    let qz = f.extract(q, 2);
    let rw = f.extract(r, 3);
    let qr = f.mul(qz, rw);
    let rwzy = f.swizzle(r, &[3, 2, 1]);
    let sv = f.splat(v, Type::Vec3);
    let prod = f.mul(rwzy, sv);
    let one = f.float(1.0);
    let ones = f.splat(one, Type::Vec3);
    let sum = f.call(Builtin::Dot, &[prod, ones]);
    let qxy = f.swizzle(q, &[0, 1]);
    let len = f.call(Builtin::Length, &[qxy]);
    let mut t = f.add(au, nv);
    for x in [bsel, d, qr, sum, len] {
        t = f.add(t, x);
    }
    let m = module(f.finish(t), params);
    let values = ParamValues {
        values: vec![
            ConstValue::Float(vec![-2.5]),
            ConstValue::Int(-3),
            ConstValue::Bool(true),
            ConstValue::Float(vec![0.25, -0.75]),
            ConstValue::Float(vec![3.0, 4.0, 0.5]),
            ConstValue::Float(vec![9.0, 1.5, -2.0, 8.0]),
        ],
    };
    let want = |u: f32, v: f32| {
        let mut t = -2.5 * u + (-3.0) * v;
        t += 100.0;
        t += -0.75 * u + 0.25 * v;
        t += 0.5 * 8.0;
        t += ((8.0 * v) * 1.0 + (-2.0 * v) * 1.0) + (1.5 * v) * 1.0;
        t += (3.0f32 * 3.0 + 4.0 * 4.0).sqrt();
        t
    };
    check(&m, &values, want, "params");
    // Defaults too.
    let defaults = ParamValues::defaults(&m);
    let want_default = |u: f32, v: f32| {
        let mut t = 1.0 * u + 2.0 * v;
        t += 0.0;
        t += 0.2 * u + 0.1 * v;
        t += 3.0 * 7.0;
        t += ((7.0 * v) * 1.0 + (6.0 * v) * 1.0) + (5.0 * v) * 1.0;
        t += (1.0f32 * 1.0 + 2.0 * 2.0).sqrt();
        t
    };
    check(&m, &defaults, want_default, "params (defaults)");
}
