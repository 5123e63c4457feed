//! Every builtin, scalar and vector forms, JIT vs a Rust `f32` reference and
//! vs the reference interpreter within SPEC §9 tolerance (hashes and int results bit-exact), at random
//! points including |u|, |v| up to 1000, for n = 0, 1, 5, 7 and 1000.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod jit_support;

use jit_support::{COUNTS, FnBuilder, Rng, close, interp, module};
use wrinkle_compiler::ir::{Builtin, ExprId, Module, ParamValues, Type};
use wrinkle_compiler::numeric;
use wrinkle_runtime::jit::{JitOptions, JitShader};

/// Scalar reference semantics (BRIEF "Semantics decisions").
fn reference(b: Builtin, x: &[f32]) -> f32 {
    use Builtin as F;
    let min = |a: f32, b: f32| if b < a { b } else { a };
    let max = |a: f32, b: f32| if b > a { b } else { a };
    let sat = |t: f32| min(max(t, 0.0), 1.0);
    match b {
        F::Abs => x[0].abs(),
        F::Sign => numeric::float_sign(x[0]),
        F::Floor => x[0].floor(),
        F::Ceil => x[0].ceil(),
        F::Round => x[0].round(),
        F::Trunc => x[0].trunc(),
        F::Fract => x[0] - x[0].floor(),
        F::Min => min(x[0], x[1]),
        F::Max => max(x[0], x[1]),
        F::Clamp => min(max(x[0], x[1]), x[2]),
        F::Saturate => sat(x[0]),
        F::Mix => x[0] + (x[1] - x[0]) * x[2],
        F::Step => {
            if x[1] >= x[0] {
                1.0
            } else {
                0.0
            }
        }
        F::Smoothstep => {
            let t = sat((x[2] - x[0]) / (x[1] - x[0]));
            t * t * (3.0 - 2.0 * t)
        }
        F::Fma => x[0] * x[1] + x[2],
        F::Sqrt => x[0].sqrt(),
        F::InverseSqrt => 1.0 / x[0].sqrt(),
        F::Exp => x[0].exp(),
        F::Exp2 => x[0].exp2(),
        F::Log => x[0].ln(),
        F::Log2 => x[0].log2(),
        F::Pow => x[0].powf(x[1]),
        F::Sin => x[0].sin(),
        F::Cos => x[0].cos(),
        F::Tan => x[0].tan(),
        F::Asin => x[0].asin(),
        F::Acos => x[0].acos(),
        F::Atan => x[0].atan(),
        F::Atan2 => x[0].atan2(x[1]),
        F::Sinh => x[0].sinh(),
        F::Cosh => x[0].cosh(),
        F::Tanh => x[0].tanh(),
        F::Radians => x[0] * (std::f64::consts::PI / 180.0) as f32,
        F::Degrees => x[0] * (180.0 / std::f64::consts::PI) as f32,
        F::Dot | F::Length | F::Distance | F::Normalize | F::Cross => {
            unreachable!("geometric builtins have vector references")
        }
        F::Hash | F::Hash2 | F::Hash3 => numeric::hash_point(x, 1)[0],
    }
}

/// Whether `b` applies componentwise (so its vector reference is the scalar
/// one per component).
fn componentwise(b: Builtin) -> bool {
    !matches!(
        b,
        Builtin::Dot
            | Builtin::Length
            | Builtin::Distance
            | Builtin::Normalize
            | Builtin::Cross
            | Builtin::Hash
            | Builtin::Hash2
            | Builtin::Hash3
    )
}

/// The scalar operands every test feeds: u, v, and w = u*0.5 - v.
fn operands(b: &mut FnBuilder, arity: usize) -> Vec<ExprId> {
    let u = b.u();
    let v = b.v();
    let half = b.float(0.5);
    let uh = b.mul(u, half);
    let w = b.sub(uh, v);
    [u, v, w][..arity].to_vec()
}

fn scalar_operands(u: f32, v: f32) -> [f32; 3] {
    [u, v, u * 0.5 - v]
}

/// Points for `b`: the general mix, plus a band where the function is
/// interesting (the unit interval for asin/acos, moderate values for exp).
fn points(b: Builtin, n: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut rng = Rng::new(seed ^ (b as u64) << 20);
    let narrow = matches!(
        b,
        Builtin::Asin
            | Builtin::Acos
            | Builtin::Pow
            | Builtin::Sinh
            | Builtin::Cosh
            | Builtin::Tanh
            | Builtin::Smoothstep
    );
    let mut u = Vec::with_capacity(n);
    let mut v = Vec::with_capacity(n);
    for i in 0..n {
        if narrow && i % 2 == 0 {
            u.push(rng.range(-1.2, 1.2) * if i % 4 == 0 { 1.0 } else { 8.0 });
            v.push(rng.range(-4.0, 4.0));
        } else {
            u.push(rng.point());
            v.push(rng.point());
        }
    }
    (u, v)
}

fn compile(m: &Module) -> Vec<JitShader> {
    // Every code path: with FMA where the host has it and without, precise
    // and fast sin/cos.
    let mut shaders = Vec::new();
    for allow_fma in [true, false] {
        for fast_math in [false, true] {
            let options = JitOptions {
                allow_fma,
                fast_math,
                ..JitOptions::PRECISE
            };
            shaders.push(JitShader::compile_with(m, options).expect("compile"));
        }
    }
    shaders
}

fn check_height(
    m: &Module,
    what: &str,
    seed: u64,
    b: Builtin,
    want: impl Fn(f32, f32) -> f32,
    exact: bool,
) {
    for jit in compile(m) {
        for n in COUNTS {
            let (u, v) = points(b, n, seed);
            let mut out = vec![0.0; n];
            jit.eval_height(&ParamValues { values: vec![] }, &u, &v, &mut out)
                .unwrap();
            let reference = interp(&m.height, &ParamValues { values: vec![] }, &u, &v);
            for i in 0..n {
                let w = want(u[i], v[i]);
                let same = |a: f32, b: f32| {
                    if exact {
                        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
                    } else {
                        close(a, b)
                    }
                };
                assert!(
                    same(reference[i][0], w),
                    "{what}: the interpreter gives {:e}, this test's reference {:e} at u={:e} v={:e}",
                    reference[i][0],
                    w,
                    u[i],
                    v[i]
                );
                let ok = same(out[i], w) && same(out[i], reference[i][0]);
                assert!(
                    ok,
                    "{what} (fma {}) at u={:e} v={:e}: jit {:e}, reference {:e}",
                    jit.uses_fma(),
                    u[i],
                    v[i],
                    out[i],
                    w
                );
            }
        }
    }
}

/// `height = b(u, v, w)` on floats.
#[test]
fn every_builtin_on_floats() {
    for &b in Builtin::ALL {
        if !componentwise(b) && !matches!(b, Builtin::Hash | Builtin::Length | Builtin::Normalize) {
            continue;
        }
        let mut f = FnBuilder::entry("height", Type::Float);
        let args = operands(&mut f, b.arity());
        let r = f.call(b, &args);
        let m = module(f.finish(r), vec![]);
        let want = |u: f32, v: f32| {
            let x = scalar_operands(u, v);
            match b {
                Builtin::Length => x[0].abs(),
                Builtin::Normalize => numeric::float_sign(x[0]),
                _ => reference(b, &x[..b.arity()]),
            }
        };
        check_height(&m, b.name(), 1, b, want, b == Builtin::Hash);
    }
}

/// pow with integer exponents (signed results for negative bases) and with
/// positive bases, where random operands would mostly give NaN.
#[test]
fn pow_integer_exponents_and_positive_bases() {
    for variant in 0..2 {
        let mut f = FnBuilder::entry("height", Type::Float);
        let u = f.u();
        let v = f.v();
        let (base, exp) = if variant == 0 {
            let r = f.call(Builtin::Round, &[v]);
            (u, r)
        } else {
            let a = f.call(Builtin::Abs, &[u]);
            (a, v)
        };
        let r = f.call(Builtin::Pow, &[base, exp]);
        let m = module(f.finish(r), vec![]);
        let want = move |u: f32, v: f32| {
            if variant == 0 {
                u.powf(v.round())
            } else {
                u.abs().powf(v)
            }
        };
        check_height(&m, "pow", 7 + variant, Builtin::Pow, want, false);
    }
}

/// Special operands (zeros, infinities, NaN, subnormals, huge values) of
/// every float builtin, binary ones over all pairs (C99 semantics for pow
/// and atan2); the sign of zero results must match too.
#[test]
fn special_values() {
    let specials = [
        0.0f32,
        -0.0,
        1.0,
        -1.0,
        2.0,
        -2.0,
        0.5,
        -0.5,
        3.0,
        -3.0,
        2.5,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        1e-40,
        -1e-40,
        1e30,
        16777217.0,
    ];
    let mut u = Vec::new();
    let mut v = Vec::new();
    for &a in &specials {
        for &b in &specials {
            u.push(a);
            v.push(b);
        }
    }
    let float_builtins: Vec<Builtin> = Builtin::ALL
        .iter()
        .copied()
        .filter(|&b| componentwise(b) && b.arity() <= 2)
        .collect();
    for b in float_builtins {
        let mut f = FnBuilder::entry("height", Type::Float);
        let x = f.u();
        let y = f.v();
        let args = if b.arity() == 2 { vec![x, y] } else { vec![x] };
        let r = f.call(b, &args);
        let m = module(f.finish(r), vec![]);
        for jit in compile(&m) {
            let mut out = vec![0.0; u.len()];
            jit.eval_height(&ParamValues { values: vec![] }, &u, &v, &mut out)
                .unwrap();
            let reference_values = interp(&m.height, &ParamValues { values: vec![] }, &u, &v);
            for i in 0..u.len() {
                let trig = matches!(b, Builtin::Sin | Builtin::Cos | Builtin::Tan);
                if trig && u[i].abs() > 1e6 {
                    // Documented: trig reduction is exact only below ~1.6e6.
                    continue;
                }
                let want = reference(b, &[u[i], v[i]][..b.arity()]);
                let from_interp = reference_values[i][0];
                assert!(
                    want.to_bits() == from_interp.to_bits()
                        || (want.is_nan() && from_interp.is_nan()),
                    "{}: this test's reference {want:e} vs interpreter {from_interp:e}",
                    b.name()
                );
                let same_zero_sign = want != 0.0 || out[i].to_bits() == want.to_bits();
                assert!(
                    close(out[i], want) && same_zero_sign,
                    "{}({:e}, {:e}): jit {:e}, reference {:e}",
                    b.name(),
                    u[i],
                    v[i],
                    out[i],
                    want
                );
            }
        }
    }
}

/// Vector forms: operands `vecN(u, v, u+v, u-v)`, `vecN(v, 0.5, u*v, u)` and
/// `vecN(u*0.5-v, 2, -u, v/4)`, results returned through albedo's vec3.
#[test]
fn every_builtin_on_vectors() {
    for &b in Builtin::ALL {
        for width in 2..=4usize {
            if b == Builtin::Cross && width != 3 {
                continue;
            }
            if matches!(b, Builtin::Hash | Builtin::Hash2 | Builtin::Hash3) && width == 4 {
                continue;
            }
            check_vector(b, width, 0);
            if b.arity() > 0 && width == 4 && componentwise(b) {
                check_vector(b, width, 3);
            }
        }
    }
}

fn vector_operands(u: f32, v: f32) -> [[f32; 4]; 3] {
    [
        [u, v, u + v, u - v],
        [v, 0.5, u * v, u],
        [u * 0.5 - v, 2.0, -u, v * 0.25],
    ]
}

/// Checks result components `first..first+3` (vec4 results take two runs).
fn check_vector(b: Builtin, width: usize, first: usize) {
    let mut f = FnBuilder::entry("albedo", Type::Vec3);
    let u = f.u();
    let v = f.v();
    let upv = f.add(u, v);
    let umv = f.sub(u, v);
    let half = f.float(0.5);
    let uv = f.mul(u, v);
    let uh = f.mul(u, half);
    let w0 = f.sub(uh, v);
    let two = f.float(2.0);
    let neg_u = f.unary(wrinkle_compiler::ir::UnaryOp::Neg, u);
    let quarter = f.float(0.25);
    let vq = f.mul(v, quarter);
    let rows = [[u, v, upv, umv], [v, half, uv, u], [w0, two, neg_u, vq]];
    let args: Vec<ExprId> = (0..b.arity())
        .map(|k| f.compose(&rows[k][..width]))
        .collect();
    let r = f.call(b, &args);
    let rty = f.ty(r);
    let zero = f.float(0.0);
    let comps: Vec<ExprId> = (first..first + 3)
        .map(|c| {
            if c < rty.width() {
                if rty.width() == 1 {
                    r
                } else {
                    f.extract(r, c as u8)
                }
            } else {
                zero
            }
        })
        .collect();
    let result = f.compose(&comps);
    let m = jit_support::albedo_module(f.finish(result));
    let exact = matches!(b, Builtin::Hash | Builtin::Hash2 | Builtin::Hash3);
    for jit in compile(&m) {
        for n in COUNTS {
            let (us, vs) = points(b, n, 3);
            let mut out = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
            let [o0, o1, o2] = &mut out;
            jit.eval_albedo(&ParamValues { values: vec![] }, &us, &vs, o0, o1, o2)
                .unwrap();
            let reference = interp(
                m.albedo.as_ref().unwrap(),
                &ParamValues { values: vec![] },
                &us,
                &vs,
            );
            for i in 0..n {
                let ops = vector_operands(us[i], vs[i]);
                let want = vector_reference(b, width, &ops);
                let packed: Vec<f32> = (first..first + 3)
                    .map(|c| want.get(c).copied().unwrap_or(0.0))
                    .collect();
                for c in 0..3 {
                    let got = out[c][i];
                    let same = |a: f32, b: f32| {
                        if exact {
                            a.to_bits() == b.to_bits()
                        } else {
                            close(a, b)
                        }
                    };
                    let ok = same(got, packed[c]) && same(got, reference[i][c]);
                    assert!(
                        ok,
                        "{}(vec{width}) component {c} at u={:e} v={:e}: jit {:e}, reference {:e}",
                        b.name(),
                        us[i],
                        vs[i],
                        got,
                        packed[c]
                    );
                }
            }
        }
    }
}

fn vector_reference(b: Builtin, width: usize, ops: &[[f32; 4]; 3]) -> Vec<f32> {
    let a = &ops[0][..width];
    let c = &ops[1][..width];
    let dot = |x: &[f32], y: &[f32]| {
        let mut s = x[0] * y[0];
        for k in 1..x.len() {
            s += x[k] * y[k];
        }
        s
    };
    match b {
        Builtin::Dot => vec![dot(a, c)],
        Builtin::Length => vec![dot(a, a).sqrt()],
        Builtin::Distance => {
            let d: Vec<f32> = a.iter().zip(c).map(|(x, y)| x - y).collect();
            vec![dot(&d, &d).sqrt()]
        }
        Builtin::Normalize => {
            let len = dot(a, a).sqrt();
            a.iter()
                .map(|x| if len > 0.0 { x / len } else { 0.0 })
                .collect()
        }
        Builtin::Cross => vec![
            a[1] * c[2] - a[2] * c[1],
            a[2] * c[0] - a[0] * c[2],
            a[0] * c[1] - a[1] * c[0],
        ],
        Builtin::Hash => numeric::hash_point(a, 1),
        Builtin::Hash2 => numeric::hash_point(a, 2),
        Builtin::Hash3 => numeric::hash_point(a, 3),
        _ => (0..width)
            .map(|k| {
                let x: Vec<f32> = (0..b.arity()).map(|j| ops[j][k]).collect();
                reference(b, &x)
            })
            .collect(),
    }
}
