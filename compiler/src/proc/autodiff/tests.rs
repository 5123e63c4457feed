//! Tests of forward-mode differentiation: every builtin and operation against
//! central differences (f64) and closed forms, the zero-at-kinks guards, the
//! symbolic-zero and activity bookkeeping, and a property test on random
//! smooth expressions.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use super::*;
use crate::interp::{Interpreter, Value};
use crate::ir::{BinaryOp as B, Builtin, ConstValue, ExprKind, Function, ParamValues, Type};
use crate::proc::opt::{op_count, optimize};
use crate::proc::run_pipeline;
use crate::proc::test_util::{IrBuilder, IrBuilderExt, Val, check_ir, eval64, ripples, value_fbm};
use crate::valid::validate_function;
use proptest::prelude::*;

/// `height_grad` straight from the transform and after the whole pipeline,
/// both checked against the IR rules.
fn gradients(f: &Function) -> [Function; 2] {
    check_ir(f).unwrap_or_else(|e| panic!("test input breaks the IR rules: {e}"));
    validate_function(f).unwrap_or_else(|e| panic!("test input is invalid: {e}"));
    let raw = differentiate(f).unwrap();
    check_ir(&raw).unwrap_or_else(|e| panic!("autodiff output breaks the IR rules: {e}"));
    validate_function(&raw).unwrap_or_else(|e| panic!("autodiff output is invalid: {e}"));
    let (height, optimized) = run_pipeline(f.clone()).unwrap();
    validate_function(&height).unwrap_or_else(|e| panic!("optimised height is invalid: {e}"));
    check_ir(&optimized).unwrap_or_else(|e| panic!("optimised gradient breaks the IR rules: {e}"));
    validate_function(&optimized).unwrap_or_else(|e| panic!("optimised gradient is invalid: {e}"));
    assert_eq!(raw.name, "height_grad");
    assert_eq!(raw.ret_ty, Type::Vec3);
    [raw, optimized]
}

fn eval_grad(g: &Function, u: f64, v: f64) -> [f64; 3] {
    let r = eval64(g, &[u, v], &[]);
    let r = r.floats();
    [r[0], r[1], r[2]]
}

fn eval_height(f: &Function, u: f64, v: f64) -> f64 {
    eval64(f, &[u, v], &[]).floats()[0]
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

/// Richardson-extrapolated central difference of `f` along one axis, or None
/// near a kink or jump (where differences at h and 2h disagree) or outside
/// the domain.
fn finite_difference(f: &Function, u: f64, v: f64, axis: usize) -> Option<f64> {
    let at = |t: f64| {
        let (du, dv) = if axis == 0 { (t, 0.0) } else { (0.0, t) };
        eval_height(f, u + du, v + dv)
    };
    let h = 1e-5;
    let fd = |h: f64| (at(h) - at(-h)) / (2.0 * h);
    let (d1, d2) = (fd(h), fd(2.0 * h));
    let scale = 1.0 + at(0.0).abs();
    if !(d1.is_finite() && d2.is_finite()) || (d1 - d2).abs() > 1e-6 * (scale + d1.abs()) {
        return None;
    }
    Some((4.0 * d1 - d2) / 3.0)
}

/// Points on a skewed grid over roughly [-1.2, 1.4]², exactly representable
/// in f32 so the f32 interpreter sees the same points.
fn grid() -> Vec<(f64, f64)> {
    let mut points = Vec::new();
    for i in 0..9 {
        for j in 0..9 {
            let u = (-1.17 + 0.2913 * f64::from(i)) as f32;
            let v = (-1.05 + 0.2771 * f64::from(j)) as f32;
            points.push((f64::from(u), f64::from(v)));
        }
    }
    points
}

/// `(F, F_u, F_v)` from the f32 reference interpreter.
fn interp_grad(interpreter: &mut Interpreter, u: f32, v: f32) -> [f32; 3] {
    let out = interpreter
        .eval(&[Value::Float(u), Value::Float(v)])
        .unwrap();
    let c = out.components();
    [c[0], c[1], c[2]]
}

/// Checks both gradients of `f` at `points` against `f` itself and central
/// differences; returns how many (point, axis) pairs were compared.
fn check_gradient(f: &Function, points: &[(f64, f64)]) -> usize {
    let grads = gradients(f);
    // Each gradient is compared with the height it belongs to: the optimiser
    // folds constant subexpressions in f32, as the shader would compute them,
    // so the optimised gradient is the derivative of the optimised height,
    // whose f64 value differs from the unoptimised one by those roundings
    // (pow(1 + c², 2.37) folded gave 2e-6 relative after an exp).
    let (optimized_height, _) = run_pipeline(f.clone()).unwrap();
    let heights = [f, &optimized_height];
    let no_params = ParamValues { values: Vec::new() };
    let mut interpreters: Vec<Interpreter> = grads
        .iter()
        .map(|g| Interpreter::new(g, &no_params).unwrap())
        .collect();
    let mut compared = 0;
    for &(u, v) in points {
        for (which, g) in grads.iter().enumerate() {
            let f = heights[which];
            let primal = eval_height(f, u, v);
            let unoptimized = eval_height(heights[0], u, v);
            assert!(
                (primal.is_nan() && unoptimized.is_nan()) || close(primal, unoptimized, 1e-5),
                "optimised height {primal} against {unoptimized} at ({u}, {v})"
            );
            let [value, du, dv] = eval_grad(g, u, v);
            // The same gradient in f32 through the reference interpreter:
            // the guards must hold there too.
            let (u32_, v32) = (u as f32, v as f32);
            let single = interp_grad(&mut interpreters[which], u32_, v32).map(f64::from);
            assert!(
                single[1].is_finite() && single[2].is_finite(),
                "non-finite f32 tangents {single:?} at ({u}, {v}) in gradient {which}"
            );
            if f64::from(u32_) == u && f64::from(v32) == v && value.is_finite() {
                let smooth = (0..2).all(|axis| finite_difference(f, u, v, axis).is_some());
                if smooth {
                    let scale = 1.0 + value.abs() + du.abs() + dv.abs();
                    for (k, x) in [value, du, dv].into_iter().enumerate() {
                        assert!(
                            (single[k] - x).abs() <= 1e-4 * scale,
                            "f32 interpreter and f64 differ in component {k} at ({u}, {v}): {} vs {x}",
                            single[k]
                        );
                    }
                }
            }
            assert!(
                (value.is_nan() && primal.is_nan()) || close(value, primal, 1e-6),
                "F mismatch at ({u}, {v}) in gradient {which}: {value} vs {primal}"
            );
            assert!(
                du.is_finite() && dv.is_finite(),
                "non-finite tangent ({du}, {dv}) at ({u}, {v}) in gradient {which}"
            );
            for (axis, d) in [du, dv].into_iter().enumerate() {
                if let Some(fd) = finite_difference(f, u, v, axis) {
                    let tol = 1e-6 * (1.0 + fd.abs() + primal.abs());
                    assert!(
                        (d - fd).abs() <= tol,
                        "d/d{} at ({u}, {v}) in gradient {which}: autodiff {d}, differences {fd}",
                        ["u", "v"][axis]
                    );
                    compared += 1;
                }
            }
        }
    }
    compared
}

// ---- operands -----------------------------------------------------------------

/// A float-like operand of `width` components varying with u and v; `seed`
/// picks the coefficients, and odd seeds add a nonlinear `u·v` term.
fn operand(b: &mut IrBuilder, u: ExprId, v: ExprId, width: usize, seed: usize) -> ExprId {
    let mut parts = Vec::new();
    for k in 0..width {
        let s = (seed * 7 + k * 3) as f32;
        let cu = 0.9 - 0.37 * (s % 5.0);
        let cv = -0.6 + 0.41 * (s % 4.0);
        let c = 0.23 * (s % 3.0) - 0.2;
        let pu = b.affine(u, cu, c);
        let kv = b.float(cv);
        let pv = b.mul(kv, v);
        let mut p = b.add(pu, pv);
        if seed % 2 == 1 {
            let uv = b.mul(u, v);
            let half = b.float(0.5);
            let t = b.mul(half, uv);
            p = b.add(p, t);
        }
        parts.push(p);
    }
    if width == 1 {
        parts[0]
    } else {
        b.compose(&parts)
    }
}

/// `operand` times `k` (to make piecewise functions jump inside the grid).
fn scaled_operand(
    b: &mut IrBuilder,
    u: ExprId,
    v: ExprId,
    width: usize,
    seed: usize,
    k: f32,
) -> ExprId {
    let x = operand(b, u, v, width, seed);
    let k = b.float(k);
    let k = if width == 1 {
        k
    } else {
        b.splat(k, Type::float_of_width(width).unwrap())
    };
    b.mul(x, k)
}

fn vec_ty(width: usize) -> Type {
    Type::float_of_width(width).unwrap()
}

/// A constant of `width` components.
fn constant(b: &mut IrBuilder, x: f32, width: usize) -> ExprId {
    let l = b.float(x);
    if width == 1 {
        l
    } else {
        b.splat(l, vec_ty(width))
    }
}

/// `height` applying `builtin` to operands of `width` components, reduced to
/// a float; None where the builtin does not take that width.
fn builtin_case(builtin: Builtin, width: usize, variant: usize) -> Option<Function> {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let x = |b: &mut IrBuilder, seed| operand(b, u, v, width, seed);
    let result = match builtin {
        Builtin::Abs
        | Builtin::Sin
        | Builtin::Cos
        | Builtin::Atan
        | Builtin::Sinh
        | Builtin::Cosh
        | Builtin::Tanh
        | Builtin::Radians
        | Builtin::Degrees
        | Builtin::Exp
        | Builtin::Exp2
        | Builtin::Fract
        | Builtin::Saturate => {
            let a = x(&mut b, 1 + variant);
            b.call(builtin, &[a])
        }
        Builtin::Tan => {
            // Stay away from the poles at ±pi/2.
            let a = x(&mut b, variant);
            let k = constant(&mut b, 0.5, width);
            let a = b.mul(a, k);
            b.call(builtin, &[a])
        }
        Builtin::Sign | Builtin::Floor | Builtin::Ceil | Builtin::Round | Builtin::Trunc => {
            let a = scaled_operand(&mut b, u, v, width, 1 + variant, 3.0);
            let r = b.call(builtin, &[a]);
            // Add a smooth part so the tangent is not all zeros.
            b.add(r, a)
        }
        Builtin::Sqrt | Builtin::InverseSqrt | Builtin::Log | Builtin::Log2 => {
            // Mixed signs: the negative half checks the guard (tangent 0).
            let a = x(&mut b, 2 + variant);
            let c = constant(&mut b, 0.6, width);
            let a = b.add(a, c);
            b.call(builtin, &[a])
        }
        Builtin::Asin | Builtin::Acos => {
            let a = x(&mut b, 3 + variant);
            b.call(builtin, &[a])
        }
        Builtin::Min | Builtin::Max | Builtin::Atan2 | Builtin::Step => {
            let a = x(&mut b, 1 + variant);
            let c = x(&mut b, 2 + variant);
            let r = b.call(builtin, &[a, c]);
            if builtin == Builtin::Step {
                b.add(r, c)
            } else {
                r
            }
        }
        Builtin::Pow => {
            let base = x(&mut b, 1 + variant);
            let exponent = match variant {
                0 => x(&mut b, 4),
                1 => constant(&mut b, 2.0, width),
                2 => constant(&mut b, 0.5, width),
                3 => constant(&mut b, -1.5, width),
                4 => constant(&mut b, 3.0, width),
                5 => constant(&mut b, 2.5, width),
                _ => constant(&mut b, -2.0, width),
            };
            b.call(builtin, &[base, exponent])
        }
        Builtin::Clamp => {
            let a = scaled_operand(&mut b, u, v, width, 1, 2.0);
            let (lo, hi) = if variant == 0 {
                (constant(&mut b, -0.3, width), constant(&mut b, 0.8, width))
            } else {
                (x(&mut b, 2), x(&mut b, 5))
            };
            b.call(builtin, &[a, lo, hi])
        }
        Builtin::Mix | Builtin::Fma => {
            let a = x(&mut b, 1 + variant);
            let c = x(&mut b, 2 + variant);
            let t = x(&mut b, 3 + variant);
            b.call(builtin, &[a, c, t])
        }
        Builtin::Smoothstep => {
            let (e0, e1) = if variant == 0 {
                (constant(&mut b, -0.4, width), constant(&mut b, 0.7, width))
            } else {
                let e0 = x(&mut b, 1);
                let d = x(&mut b, 2);
                let two = constant(&mut b, 2.0, width);
                let e1 = b.add(e0, two);
                let e1 = b.add(e1, d);
                (e0, e1)
            };
            let a = x(&mut b, 3);
            b.call(builtin, &[e0, e1, a])
        }
        Builtin::Dot | Builtin::Distance | Builtin::Cross => {
            if (builtin == Builtin::Cross && width != 3) || (builtin == Builtin::Dot && width == 1)
            {
                return None;
            }
            let a = x(&mut b, 1 + variant);
            let c = x(&mut b, 2 + variant);
            b.call(builtin, &[a, c])
        }
        Builtin::Length | Builtin::Normalize => {
            let a = x(&mut b, 1 + variant);
            b.call(builtin, &[a])
        }
        Builtin::Hash | Builtin::Hash2 | Builtin::Hash3 => {
            if width > 3 {
                return None;
            }
            let a = scaled_operand(&mut b, u, v, width, 1, 4.0);
            let h = b.call(builtin, &[a]);
            let h = b.weighted_sum(h);
            let smooth = b.weighted_sum(a);
            b.add(h, smooth)
        }
    };
    let result = b.weighted_sum(result);
    Some(b.finish_height(result))
}

/// How many variants `builtin_case` has for a builtin.
fn variants(builtin: Builtin) -> usize {
    match builtin {
        Builtin::Pow => 7,
        Builtin::Clamp | Builtin::Smoothstep => 2,
        _ => 1,
    }
}

#[test]
fn every_builtin_matches_finite_differences() {
    let points = grid();
    for &builtin in Builtin::ALL {
        let mut compared = 0;
        let mut cases = 0;
        for width in 1..=4 {
            for variant in 0..variants(builtin) {
                let Some(f) = builtin_case(builtin, width, variant) else {
                    continue;
                };
                cases += 1;
                compared += check_gradient(&f, &points);
            }
        }
        assert!(cases > 0, "no test case for {}", builtin.name());
        // Two gradients × two axes per point; domains and kinks skip some.
        let possible = cases * points.len() * 4;
        assert!(
            compared * 4 >= possible,
            "{}: only {compared} of {possible} comparisons made",
            builtin.name()
        );
    }
}

/// `height` = op applied to operands of `width`, reduced to a float.
fn binary_case(op: B, width: usize, constant_rhs: bool) -> Function {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let a = operand(&mut b, u, v, width, 1);
    let c = if constant_rhs {
        constant(&mut b, 0.7, width)
    } else {
        let c = operand(&mut b, u, v, width, 2);
        // Keep divisors mostly away from zero but let `%` wrap.
        let k = constant(&mut b, 1.5, width);
        b.add(c, k)
    };
    let r = b.binary(op, a, c);
    let r = b.weighted_sum(r);
    b.finish_height(r)
}

#[test]
fn arithmetic_matches_finite_differences() {
    let points = grid();
    for op in [B::Add, B::Sub, B::Mul, B::Div, B::Mod] {
        for width in 1..=4 {
            for constant_rhs in [false, true] {
                let f = binary_case(op, width, constant_rhs);
                let compared = check_gradient(&f, &points);
                assert!(
                    compared * 2 >= points.len() * 4,
                    "{op:?} width {width}: {compared}"
                );
            }
        }
    }
}

#[test]
fn vector_plumbing_matches_finite_differences() {
    // neg, splat, compose, extract, swizzle, select, convert in one function.
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let p = operand(&mut b, u, v, 3, 1);
    let q = b.neg(p);
    let sw = b.swizzle(q, &[2, 0, 1, 0]);
    let s = b.call(Builtin::Sin, &[u]);
    let sp = b.splat(s, Type::Vec4);
    let w = b.mul(sw, sp);
    let e = b.extract(w, 3);
    let c = b.binary(B::Lt, u, v);
    let x0 = b.extract(p, 0);
    let chosen = b.select(c, e, x0);
    let cell = b.convert(u, Type::Int);
    let back = b.convert(cell, Type::Float);
    let sum = b.add(chosen, back);
    let w2 = b.weighted_sum(w);
    let r = b.add(sum, w2);
    let f = b.finish_height(r);
    assert!(check_gradient(&f, &grid()) > 200);
}

// ---- closed forms -------------------------------------------------------------

fn assert_closed_form(f: &Function, expected: impl Fn(f64, f64) -> [f64; 3]) {
    for g in gradients(f) {
        for (u, v) in grid() {
            let got = eval_grad(&g, u, v);
            let want = expected(u, v);
            if want.iter().any(|x| !x.is_finite()) {
                continue;
            }
            for k in 0..3 {
                assert!(
                    close(got[k], want[k], 1e-6),
                    "component {k} at ({u}, {v}): {} vs {}",
                    got[k],
                    want[k]
                );
            }
        }
    }
}

#[test]
fn closed_forms() {
    // sin(u)·v
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let s = b.call(Builtin::Sin, &[u]);
    let r = b.mul(s, v);
    assert_closed_form(&b.finish_height(r), |u, v| {
        [u.sin() * v, u.cos() * v, u.sin()]
    });

    // length(vec2(u, v))
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let p = b.compose(&[u, v]);
    let r = b.call(Builtin::Length, &[p]);
    assert_closed_form(&b.finish_height(r), |u, v| {
        let r = u.hypot(v);
        [r, u / r, v / r]
    });

    // atan2(v, u)
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let r = b.call(Builtin::Atan2, &[v, u]);
    assert_closed_form(&b.finish_height(r), |u, v| {
        let r2 = u * u + v * v;
        [v.atan2(u), -v / r2, u / r2]
    });

    // pow(u, 3)·exp(v)
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let three = b.float(3.0);
    let p = b.call(Builtin::Pow, &[u, three]);
    let e = b.call(Builtin::Exp, &[v]);
    let r = b.mul(p, e);
    assert_closed_form(&b.finish_height(r), |u, v| {
        [
            u.powi(3) * v.exp(),
            3.0 * u * u * v.exp(),
            u.powi(3) * v.exp(),
        ]
    });

    // smoothstep(0, 1, u)
    let mut b = IrBuilder::height();
    let u = b.u();
    let zero = b.float(0.0);
    let one = b.float(1.0);
    let r = b.call(Builtin::Smoothstep, &[zero, one, u]);
    assert_closed_form(&b.finish_height(r), |u, _| {
        let t = u.clamp(0.0, 1.0);
        let d = if u > 0.0 && u < 1.0 {
            6.0 * u * (1.0 - u)
        } else {
            0.0
        };
        [t * t * (3.0 - 2.0 * t), d, 0.0]
    });

    // normalize(vec2(u, v)).x = u / r
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let p = b.compose(&[u, v]);
    let n = b.call(Builtin::Normalize, &[p]);
    let r = b.extract(n, 0);
    assert_closed_form(&b.finish_height(r), |u, v| {
        let r = u.hypot(v);
        [u / r, v * v / (r * r * r), -u * v / (r * r * r)]
    });
}

// ---- guards: 0, never NaN, where the derivative does not exist -------------------

/// `(F_u, F_v)` of `build`'s function at `(u, v)`, for both gradients.
fn tangents_at(f: &Function, u: f64, v: f64) -> Vec<[f64; 2]> {
    gradients(f)
        .iter()
        .map(|g| {
            let [_, du, dv] = eval_grad(g, u, v);
            [du, dv]
        })
        .collect()
}

fn unary_fn(builtin: Builtin) -> Function {
    let mut b = IrBuilder::height();
    let u = b.u();
    let r = b.call(builtin, &[u]);
    b.finish_height(r)
}

/// Exact tangents at a point, in f64 and through the f32 interpreter.
fn assert_tangents(f: &Function, u: f64, v: f64, expected: [f64; 2], what: &str) {
    for t in tangents_at(f, u, v) {
        assert!(
            t[0] == expected[0] && t[1] == expected[1],
            "{what} at ({u}, {v}): tangents {t:?}, expected {expected:?}"
        );
    }
    let no_params = ParamValues { values: Vec::new() };
    for g in gradients(f) {
        let mut interpreter = Interpreter::new(&g, &no_params).unwrap();
        let [_, du, dv] = interp_grad(&mut interpreter, u as f32, v as f32);
        assert!(
            f64::from(du) == expected[0] && f64::from(dv) == expected[1],
            "{what} at ({u}, {v}) in f32: tangents [{du}, {dv}], expected {expected:?}"
        );
    }
}

#[test]
fn kinks_and_poles_give_zero_tangents() {
    assert_tangents(&unary_fn(Builtin::Abs), 0.0, 0.3, [0.0, 0.0], "abs");
    assert_tangents(&unary_fn(Builtin::Sqrt), 0.0, 0.3, [0.0, 0.0], "sqrt");
    assert_tangents(&unary_fn(Builtin::Sqrt), -1.0, 0.3, [0.0, 0.0], "sqrt(-1)");
    assert_tangents(
        &unary_fn(Builtin::InverseSqrt),
        0.0,
        0.3,
        [0.0, 0.0],
        "inversesqrt",
    );
    assert_tangents(&unary_fn(Builtin::Log), 0.0, 0.3, [0.0, 0.0], "log");
    assert_tangents(&unary_fn(Builtin::Log2), -2.0, 0.3, [0.0, 0.0], "log2");
    assert_tangents(&unary_fn(Builtin::Asin), 1.0, 0.3, [0.0, 0.0], "asin(1)");
    assert_tangents(&unary_fn(Builtin::Acos), -1.0, 0.3, [0.0, 0.0], "acos(-1)");
    assert_tangents(&unary_fn(Builtin::Asin), 3.0, 0.3, [0.0, 0.0], "asin(3)");
    assert_tangents(&unary_fn(Builtin::Sign), 0.0, 0.3, [0.0, 0.0], "sign");
    assert_tangents(&unary_fn(Builtin::Floor), 1.0, 0.3, [0.0, 0.0], "floor");
    assert_tangents(&unary_fn(Builtin::Fract), 1.0, 0.3, [1.0, 0.0], "fract");
    assert_tangents(
        &unary_fn(Builtin::Normalize),
        0.0,
        0.3,
        [0.0, 0.0],
        "normalize(float)",
    );
    assert_tangents(
        &unary_fn(Builtin::Length),
        0.0,
        0.3,
        [0.0, 0.0],
        "length(float)",
    );

    let vec2_fn = |builtin: Builtin, component: Option<u8>| {
        let mut b = IrBuilder::height();
        let u = b.u();
        let v = b.v();
        let p = b.compose(&[u, v]);
        let r = b.call(builtin, &[p]);
        let r = match component {
            Some(k) => b.extract(r, k),
            None => r,
        };
        b.finish_height(r)
    };
    assert_tangents(
        &vec2_fn(Builtin::Length, None),
        0.0,
        0.0,
        [0.0, 0.0],
        "length(vec2(0))",
    );
    assert_tangents(
        &vec2_fn(Builtin::Normalize, Some(0)),
        0.0,
        0.0,
        [0.0, 0.0],
        "normalize(0).x",
    );
    assert_tangents(
        &vec2_fn(Builtin::Sqrt, Some(1)),
        0.5,
        0.0,
        [0.0, 0.0],
        "sqrt(vec2).y",
    );

    let two_arg = |build: &dyn Fn(&mut IrBuilder, ExprId, ExprId) -> ExprId| {
        let mut b = IrBuilder::height();
        let u = b.u();
        let v = b.v();
        let r = build(&mut b, u, v);
        b.finish_height(r)
    };
    let pow_const = |p: f32| {
        two_arg(&|b, u, _| {
            let p = b.float(p);
            b.call(Builtin::Pow, &[u, p])
        })
    };
    assert_tangents(&pow_const(0.5), 0.0, 0.3, [0.0, 0.0], "pow(0, 0.5)");
    assert_tangents(&pow_const(0.5), -1.0, 0.3, [0.0, 0.0], "pow(-1, 0.5)");
    assert_tangents(&pow_const(-1.0), 0.0, 0.3, [0.0, 0.0], "pow(0, -1)");
    assert_tangents(&pow_const(0.0), 0.0, 0.3, [0.0, 0.0], "pow(0, 0)");
    assert_tangents(&pow_const(2.0), 0.0, 0.3, [0.0, 0.0], "pow(0, 2)");
    assert_tangents(&pow_const(1.0), 0.0, 0.3, [1.0, 0.0], "pow(0, 1)");
    assert_tangents(&pow_const(3.0), -2.0, 0.3, [12.0, 0.0], "pow(-2, 3)");
    assert_tangents(&pow_const(2.5), 0.0, 0.3, [0.0, 0.0], "pow(0, 2.5)");
    let pow_uv = two_arg(&|b, u, v| b.call(Builtin::Pow, &[u, v]));
    assert_tangents(&pow_uv, 0.0, 0.5, [0.0, 0.0], "pow(u, v) at (0, 0.5)");
    assert_tangents(&pow_uv, 0.0, 0.0, [0.0, 0.0], "pow(u, v) at (0, 0)");
    assert_tangents(&pow_uv, -2.0, 2.0, [-4.0, 0.0], "pow(u, v) at (-2, 2)");
    assert_tangents(&pow_uv, -2.0, 0.5, [0.0, 0.0], "pow(u, v) at (-2, 0.5)");

    let atan2 = two_arg(&|b, u, v| b.call(Builtin::Atan2, &[v, u]));
    assert_tangents(&atan2, 0.0, 0.0, [0.0, 0.0], "atan2(0, 0)");
    let distance = two_arg(&|b, u, v| {
        let p = b.compose(&[u, v]);
        let zero = b.float(0.0);
        let o = b.splat(zero, Type::Vec2);
        b.call(Builtin::Distance, &[p, o])
    });
    assert_tangents(&distance, 0.0, 0.0, [0.0, 0.0], "distance(p, p)");
    let division = two_arg(&|b, u, v| b.div(u, v));
    assert_tangents(&division, 1.0, 0.0, [0.0, 0.0], "u / 0");
    let modulo = two_arg(&|b, u, v| b.binary(B::Mod, u, v));
    assert_tangents(&modulo, 1.0, 0.0, [0.0, 0.0], "u % 0");
    let flat_smoothstep = two_arg(&|b, u, _| {
        let e = b.float(0.5);
        b.call(Builtin::Smoothstep, &[e, e, u])
    });
    assert_tangents(
        &flat_smoothstep,
        0.5,
        0.0,
        [0.0, 0.0],
        "smoothstep(e, e, e)",
    );
    let moving_flat = two_arg(&|b, u, v| b.call(Builtin::Smoothstep, &[v, v, u]));
    assert_tangents(
        &moving_flat,
        0.5,
        0.5,
        [0.0, 0.0],
        "smoothstep(v, v, u) at u == v",
    );
}

#[test]
fn selections_take_the_tangent_of_what_they_return() {
    let two_arg = |builtin: Builtin| {
        let mut b = IrBuilder::height();
        let u = b.u();
        let v = b.v();
        let r = b.call(builtin, &[u, v]);
        b.finish_height(r)
    };
    // Ties: min(a, b) and max(a, b) return a, so its tangent (BRIEF).
    assert_tangents(&two_arg(Builtin::Min), 0.3, 0.3, [1.0, 0.0], "min tie");
    assert_tangents(&two_arg(Builtin::Max), 0.3, 0.3, [1.0, 0.0], "max tie");
    assert_tangents(&two_arg(Builtin::Min), 0.5, 0.3, [0.0, 1.0], "min");
    assert_tangents(&two_arg(Builtin::Max), 0.5, 0.3, [1.0, 0.0], "max");

    let clamp = |lo: Option<f32>, hi: Option<f32>| {
        // clamp(u, lo or v, hi or 2v)
        let mut b = IrBuilder::height();
        let u = b.u();
        let v = b.v();
        let lo = match lo {
            Some(x) => b.float(x),
            None => v,
        };
        let hi = match hi {
            Some(x) => b.float(x),
            None => {
                let two = b.float(2.0);
                b.mul(two, v)
            }
        };
        let r = b.call(Builtin::Clamp, &[u, lo, hi]);
        b.finish_height(r)
    };
    let fixed = clamp(Some(0.0), Some(1.0));
    assert_tangents(&fixed, 0.0, 0.0, [0.0, 0.0], "clamp at lo");
    assert_tangents(&fixed, 1.0, 0.0, [0.0, 0.0], "clamp at hi");
    assert_tangents(&fixed, 0.5, 0.0, [1.0, 0.0], "clamp inside");
    let moving = clamp(None, None);
    assert_tangents(&moving, 0.2, 0.2, [0.0, 1.0], "clamp(x, v, 2v) at x == lo");
    assert_tangents(&moving, 0.4, 0.2, [0.0, 2.0], "clamp(x, v, 2v) at x == hi");
    assert_tangents(&moving, 0.3, 0.2, [1.0, 0.0], "clamp(x, v, 2v) inside");
    assert_tangents(
        &moving,
        0.0,
        -0.2,
        [0.0, 2.0],
        "clamp with lo > hi returns hi",
    );
    assert_tangents(
        &unary_fn(Builtin::Saturate),
        0.0,
        0.0,
        [0.0, 0.0],
        "saturate(0)",
    );
    assert_tangents(
        &unary_fn(Builtin::Saturate),
        1.0,
        0.0,
        [0.0, 0.0],
        "saturate(1)",
    );
}

// ---- bookkeeping: symbolic zeros, activity, control flow -------------------------

/// The `(F, F_u, F_v)` compose at the end of a gradient.
fn result_parts(g: &Function) -> Vec<ExprId> {
    match &g.exprs[g.result.index()].kind {
        ExprKind::Compose(parts) => parts.clone(),
        other => panic!("result is not a compose: {other:?}"),
    }
}

fn is_zero_literal(g: &Function, id: ExprId) -> bool {
    matches!(g.exprs[id.index()].kind, ExprKind::Literal(crate::ir::Literal::Float(x)) if x == 0.0)
}

#[test]
fn constants_and_params_create_no_tangent_code() {
    let mut b = IrBuilder::height();
    let p = b.param(0, Type::Float);
    let two = b.float(2.0);
    let a = b.mul(p, two);
    let s = b.call(Builtin::Sin, &[a]);
    let i = b.int(3);
    let fi = b.convert(i, Type::Float);
    let r = b.add(s, fi);
    let f = b.finish_height(r);
    let g = differentiate(&f).unwrap();
    check_ir(&g).unwrap();
    let parts = result_parts(&g);
    assert!(is_zero_literal(&g, parts[1]) && is_zero_literal(&g, parts[2]));
    // The primal's four operations plus the result compose, nothing else.
    assert_eq!(op_count(&g), op_count(&f) + 1);
    let r = eval64(&g, &[0.1, 0.2], &[Val::F(vec![0.25])]);
    assert!(close(r.floats()[0], (0.5f64).sin() + 3.0, 1e-7));
}

#[test]
fn one_direction_only_emits_one_tangent() {
    // sin(u) * 2: one cos, one product with du = 1, one product with 2.
    let mut b = IrBuilder::height();
    let u = b.u();
    let s = b.call(Builtin::Sin, &[u]);
    let two = b.float(2.0);
    let r = b.mul(s, two);
    let f = b.finish_height(r);
    let g = differentiate(&f).unwrap();
    assert_eq!(op_count(&g), 2 + 3 + 1);
    let parts = result_parts(&g);
    assert!(is_zero_literal(&g, parts[2]));
    let mut o = g.clone();
    optimize(&mut o);
    // cos(u)·1 folds away.
    assert_eq!(op_count(&o), 2 + 2 + 1);
}

#[test]
fn locals_get_tangents_only_when_active() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let counter = b.local("i", Type::Int);
    let constant = b.local("k", Type::Float);
    let active = b.local("acc", Type::Float);
    let late = b.local("late", Type::Float);
    let one = b.float(1.0);
    b.store(constant, one);
    b.store(active, one);
    b.store(late, one);
    let start = b.int(0);
    let end = b.int(4);
    b.for_loop(counter, start, end, |b| {
        // late = acc (from the previous iteration) before acc changes: only
        // the second activity round sees that `late` is active.
        let previous = b.load(active);
        b.store(late, previous);
        let k = b.load(constant);
        let two = b.float(2.0);
        let k2 = b.mul(k, two);
        b.store(constant, k2);
        let acc = b.load(active);
        let i = b.load(counter);
        let fi = b.convert(i, Type::Float);
        let prod = b.mul(acc, u);
        let next = b.add(prod, fi);
        b.store(active, next);
    });
    let acc = b.load(active);
    let k = b.load(constant);
    let l = b.load(late);
    let s = b.add(acc, k);
    let r = b.add(s, l);
    let f = b.finish_height(r);
    let g = differentiate(&f).unwrap();
    let names: Vec<&str> = g.locals.iter().map(|l| l.name.as_str()).collect();
    assert!(
        names.contains(&"d_u_acc") && names.contains(&"d_v_acc"),
        "{names:?}"
    );
    assert!(names.contains(&"d_u_late"), "{names:?}");
    assert!(
        !names.iter().any(|n| n.ends_with("_k") || n.ends_with("_i")),
        "{names:?}"
    );
    // acc = u^4 + u^2 + 2u + 3 after 4 iterations; late = u^3 + u + 2 (acc after 3).
    assert!(check_gradient(&f, &grid()) >= grid().len() * 4);
    let [_, du, dv] = eval_grad(&g, 0.5, 0.1);
    let acc_du = 4.0 * 0.5f64.powi(3) + 2.0 * 0.5 + 2.0;
    let late_du = 3.0 * 0.25 + 1.0;
    assert!(close(du, acc_du + late_du, 1e-9), "{du}");
    assert_eq!(dv, 0.0);
}

#[test]
fn branches_are_differentiated_in_both_arms() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let x = b.local("x", Type::Float);
    let c = b.binary(B::Gt, u, v);
    b.if_else(
        c,
        |b| {
            let uu = b.mul(u, u);
            b.store(x, uu);
        },
        |b| {
            let s = b.call(Builtin::Sin, &[v]);
            b.store(x, s);
        },
    );
    let after = b.load(x);
    let r = b.mul(after, v);
    let f = b.finish_height(r);
    let grads = gradients(&f);
    for g in &grads {
        let [_, du, dv] = eval_grad(g, 0.7, 0.2);
        assert!(close(du, 2.0 * 0.7 * 0.2, 1e-12) && close(dv, 0.49, 1e-12));
        let [_, du, dv] = eval_grad(g, 0.1, 0.2);
        assert!(du == 0.0 && close(dv, 0.2f64.sin() + 0.2 * 0.2f64.cos(), 1e-12));
    }
}

#[test]
fn a_branch_storing_a_constant_resets_the_tangent() {
    // x = u; if u > 0 { x = 1 }: the tangent local must be stored 0 there.
    let mut b = IrBuilder::height();
    let u = b.u();
    let x = b.local("x", Type::Float);
    b.store(x, u);
    let zero = b.float(0.0);
    let c = b.binary(B::Gt, u, zero);
    b.if_else(
        c,
        |b| {
            let one = b.float(1.0);
            b.store(x, one);
        },
        |_| {},
    );
    let r = b.load(x);
    let f = b.finish_height(r);
    for g in gradients(&f) {
        assert_eq!(eval_grad(&g, 0.5, 0.0)[1], 0.0);
        assert_eq!(eval_grad(&g, -0.5, 0.0)[1], 1.0);
    }
}

#[test]
fn tangent_names_follow_the_primal() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let s = b.call(Builtin::Sin, &[u]);
    b.named(s, "wave");
    let p = b.mul(s, v);
    b.named(p, "product");
    let f = b.finish_height(p);
    let g = differentiate(&f).unwrap();
    let has = |name: &str| g.exprs.iter().any(|e| e.name.as_deref() == Some(name));
    // A factored tangent names its factor, an explicit pair each direction.
    assert!(has("wave") && has("d_wave"));
    assert!(has("d_u_product") && has("d_v_product"));
}

#[test]
fn bad_signatures_and_malformed_input_are_errors() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let p = b.compose(&[u, u]);
    let f = b.finish_height(p);
    assert!(matches!(
        differentiate(&f),
        Err(AutodiffError::Signature(_))
    ));

    let mut b = IrBuilder::height();
    let u = b.u();
    let r = b.add(u, u);
    let mut f = b.finish_height(r);
    f.body.swap(0, 1);
    assert!(matches!(
        differentiate(&f),
        Err(AutodiffError::Malformed(_))
    ));

    let mut b = IrBuilder::height();
    let u = b.u();
    let mut f = b.finish_height(u);
    f.exprs[0].kind = ExprKind::Builtin(Builtin::Pow, vec![ExprId(0)]);
    f.body.insert(0, Stmt::Eval(ExprId(0)));
    assert!(differentiate(&f).is_err());
    f.result = ExprId(99);
    assert!(differentiate(&f).is_err());
}

// ---- size of the optimised gradient -------------------------------------------

#[test]
fn optimised_gradients_stay_small() {
    for (name, f) in [("ripples", ripples()), ("value_fbm", value_fbm())] {
        let (h, g) = run_pipeline(f.clone()).unwrap();
        check_ir(&h).unwrap();
        check_ir(&g).unwrap();
        let raw = differentiate(&h).unwrap();
        let (primal, grad) = (op_count(&h), op_count(&g));
        assert!(
            grad < 3 * primal,
            "{name}: gradient has {grad} ops for {primal} primal ops (raw {})",
            op_count(&raw)
        );
        assert!(
            grad <= op_count(&raw),
            "{name}: optimisation grew the gradient"
        );
    }
    assert!(check_gradient(&value_fbm(), &grid()) > grid().len() * 2);
    let params = [Val::F(vec![40.0]), Val::F(vec![0.01])];
    let (_, g) = run_pipeline(ripples()).unwrap();
    let r = eval64(&g, &[0.8, 0.1], &params);
    let d = (0.3f64).hypot(0.4);
    let dd_du = 0.3 / d;
    let ring_d = 0.01 * ((40.0 * d).cos() * 40.0 - 3.0 * (40.0 * d).sin()) * (-3.0 * d).exp();
    assert!(
        close(r.floats()[1], ring_d * dd_du, 1e-6),
        "{:?}",
        r.floats()
    );
}

// ---- random smooth expressions ------------------------------------------------------

#[derive(Clone, Debug)]
enum Smooth {
    U,
    V,
    Const(f32),
    Add(Box<Smooth>, Box<Smooth>),
    Sub(Box<Smooth>, Box<Smooth>),
    Mul(Box<Smooth>, Box<Smooth>),
    /// a / (1 + b²)
    DivPositive(Box<Smooth>, Box<Smooth>),
    Sin(Box<Smooth>),
    Cos(Box<Smooth>),
    Tanh(Box<Smooth>),
    Atan(Box<Smooth>),
    /// exp(sin(a))
    ExpSin(Box<Smooth>),
    /// sqrt(a² + 1)
    SqrtPositive(Box<Smooth>),
    /// pow(1 + a², c)
    PowPositive(Box<Smooth>, f32),
    Mix(Box<Smooth>, Box<Smooth>, Box<Smooth>),
    Fma(Box<Smooth>, Box<Smooth>, Box<Smooth>),
    /// length(vec3(a, b, 1))
    Length3(Box<Smooth>, Box<Smooth>),
    /// dot(vec2(a, b), vec2(b, c))
    Dot2(Box<Smooth>, Box<Smooth>, Box<Smooth>),
    /// normalize(vec3(a, b, 1)).y
    NormalizeY(Box<Smooth>, Box<Smooth>),
    /// cross(vec3(a, b, 1), vec3(b, 1, a)).z
    CrossZ(Box<Smooth>, Box<Smooth>),
}

fn smooth_strategy() -> impl Strategy<Value = Smooth> {
    let leaf = prop_oneof![
        Just(Smooth::U),
        Just(Smooth::V),
        (-2.0f32..2.0).prop_map(Smooth::Const),
    ];
    leaf.prop_recursive(5, 40, 3, |inner| {
        let b = || inner.clone().prop_map(Box::new);
        prop_oneof![
            (b(), b()).prop_map(|(x, y)| Smooth::Add(x, y)),
            (b(), b()).prop_map(|(x, y)| Smooth::Sub(x, y)),
            (b(), b()).prop_map(|(x, y)| Smooth::Mul(x, y)),
            (b(), b()).prop_map(|(x, y)| Smooth::DivPositive(x, y)),
            b().prop_map(Smooth::Sin),
            b().prop_map(Smooth::Cos),
            b().prop_map(Smooth::Tanh),
            b().prop_map(Smooth::Atan),
            b().prop_map(Smooth::ExpSin),
            b().prop_map(Smooth::SqrtPositive),
            (b(), -1.5f32..2.5).prop_map(|(x, c)| Smooth::PowPositive(x, c)),
            (b(), b(), b()).prop_map(|(x, y, z)| Smooth::Mix(x, y, z)),
            (b(), b(), b()).prop_map(|(x, y, z)| Smooth::Fma(x, y, z)),
            (b(), b()).prop_map(|(x, y)| Smooth::Length3(x, y)),
            (b(), b(), b()).prop_map(|(x, y, z)| Smooth::Dot2(x, y, z)),
            (b(), b()).prop_map(|(x, y)| Smooth::NormalizeY(x, y)),
            (b(), b()).prop_map(|(x, y)| Smooth::CrossZ(x, y)),
        ]
    })
}

fn build_smooth(b: &mut IrBuilder, e: &Smooth, u: ExprId, v: ExprId) -> ExprId {
    let go = |b: &mut IrBuilder, e: &Smooth| build_smooth(b, e, u, v);
    match e {
        Smooth::U => u,
        Smooth::V => v,
        Smooth::Const(c) => b.float(*c),
        Smooth::Add(x, y) => {
            let (x, y) = (go(b, x), go(b, y));
            b.add(x, y)
        }
        Smooth::Sub(x, y) => {
            let (x, y) = (go(b, x), go(b, y));
            b.sub(x, y)
        }
        Smooth::Mul(x, y) => {
            let (x, y) = (go(b, x), go(b, y));
            b.mul(x, y)
        }
        Smooth::DivPositive(x, y) => {
            let (x, y) = (go(b, x), go(b, y));
            let yy = b.mul(y, y);
            let one = b.float(1.0);
            let d = b.add(one, yy);
            b.div(x, d)
        }
        Smooth::Sin(x) => {
            let x = go(b, x);
            b.call(Builtin::Sin, &[x])
        }
        Smooth::Cos(x) => {
            let x = go(b, x);
            b.call(Builtin::Cos, &[x])
        }
        Smooth::Tanh(x) => {
            let x = go(b, x);
            b.call(Builtin::Tanh, &[x])
        }
        Smooth::Atan(x) => {
            let x = go(b, x);
            b.call(Builtin::Atan, &[x])
        }
        Smooth::ExpSin(x) => {
            let x = go(b, x);
            let s = b.call(Builtin::Sin, &[x]);
            b.call(Builtin::Exp, &[s])
        }
        Smooth::SqrtPositive(x) => {
            let x = go(b, x);
            let xx = b.mul(x, x);
            let one = b.float(1.0);
            let s = b.add(xx, one);
            b.call(Builtin::Sqrt, &[s])
        }
        Smooth::PowPositive(x, c) => {
            let x = go(b, x);
            let xx = b.mul(x, x);
            let one = b.float(1.0);
            let s = b.add(one, xx);
            let c = b.float(*c);
            b.call(Builtin::Pow, &[s, c])
        }
        Smooth::Mix(x, y, z) => {
            let (x, y, z) = (go(b, x), go(b, y), go(b, z));
            b.call(Builtin::Mix, &[x, y, z])
        }
        Smooth::Fma(x, y, z) => {
            let (x, y, z) = (go(b, x), go(b, y), go(b, z));
            b.call(Builtin::Fma, &[x, y, z])
        }
        Smooth::Length3(x, y) => {
            let (x, y) = (go(b, x), go(b, y));
            let one = b.float(1.0);
            let p = b.compose(&[x, y, one]);
            b.call(Builtin::Length, &[p])
        }
        Smooth::Dot2(x, y, z) => {
            let (x, y, z) = (go(b, x), go(b, y), go(b, z));
            let p = b.compose(&[x, y]);
            let q = b.compose(&[y, z]);
            b.call(Builtin::Dot, &[p, q])
        }
        Smooth::NormalizeY(x, y) => {
            let (x, y) = (go(b, x), go(b, y));
            let one = b.float(1.0);
            let p = b.compose(&[x, y, one]);
            let n = b.call(Builtin::Normalize, &[p]);
            b.extract(n, 1)
        }
        Smooth::CrossZ(x, y) => {
            let (x, y) = (go(b, x), go(b, y));
            let one = b.float(1.0);
            let p = b.compose(&[x, y, one]);
            let q = b.compose(&[y, one, x]);
            let c = b.call(Builtin::Cross, &[p, q]);
            b.extract(c, 2)
        }
    }
}

/// A case the property test below once shrank to: `pow(1 + c², 2.37)` folds
/// in f32, and the exp after it turns that rounding into 2e-6 of the
/// derivative, so the optimised gradient only matches the optimised height.
#[test]
fn a_gradient_with_folded_constants_matches_its_own_height() {
    let e = Smooth::ExpSin(Box::new(Smooth::Mix(
        Box::new(Smooth::PowPositive(
            Box::new(Smooth::Const(-1.528755)),
            2.3708336,
        )),
        Box::new(Smooth::V),
        Box::new(Smooth::V),
    )));
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let r = build_smooth(&mut b, &e, u, v);
    let f = b.finish_height(r);
    let points = [(0.1, -0.7011), (0.1, -0.5), (0.25, 0.3), (0.0, 1.0)];
    assert_eq!(check_gradient(&f, &points), 16);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn random_smooth_expressions_match_finite_differences(
        e in smooth_strategy(),
        points in proptest::collection::vec((-1.5f64..1.5, -1.5f64..1.5), 4),
    ) {
        let mut b = IrBuilder::height();
        let u = b.u();
        let v = b.v();
        let r = build_smooth(&mut b, &e, u, v);
        let f = b.finish_height(r);
        check_gradient(&f, &points);
    }
}

// ---- through the front end and the prelude ---------------------------------------

fn param_vals(values: &ParamValues) -> Vec<Val> {
    values
        .values
        .iter()
        .map(|v| match v {
            ConstValue::Bool(b) => Val::B(*b),
            ConstValue::Int(i) => Val::I(*i),
            ConstValue::Float(c) => Val::F(c.iter().map(|x| f64::from(*x)).collect()),
        })
        .collect()
}

/// Height functions written in the language, over the prelude's noise.
const PROGRAMS: &[(&str, &str)] = &[
    (
        "ripples",
        "param freq: float = 40.0 in 1.0..200.0;\n\
         param amp: float = 0.01;\n\
         fn ring(d: float) -> float { return sin(d * freq) * exp(-3.0 * d); }\n\
         fn height(u: float, v: float) -> float {\n\
             let d = length(vec2(u, v) - 0.5);\n\
             return amp * ring(d);\n\
         }",
    ),
    (
        "perlin",
        "fn height(u: float, v: float) -> float { return perlin(vec2(u, v) * 4.0); }",
    ),
    (
        "simplex",
        "fn height(u: float, v: float) -> float { return simplex(vec3(u, v, 0.5) * 3.0); }",
    ),
    (
        "value",
        "fn height(u: float, v: float) -> float { return value_noise(vec2(u, v) * 5.0); }",
    ),
    (
        "fbm",
        "fn height(u: float, v: float) -> float { return fbm(vec2(u, v) * 3.0, 5); }",
    ),
    (
        "ridged",
        "fn height(u: float, v: float) -> float { return ridged(vec2(u, v) * 3.0, 4); }",
    ),
    (
        "worley",
        "fn height(u: float, v: float) -> float { let w = worley(vec2(u, v) * 4.0); return w.y - w.x; }",
    ),
    (
        "bricks",
        "fn height(u: float, v: float) -> float { return brick(vec2(u, v), vec2(0.25, 0.1), 0.02); }",
    ),
];

#[test]
fn prelude_programs_differentiate_correctly_and_compactly() {
    let points: Vec<(f64, f64)> = grid()
        .into_iter()
        .map(|(u, v)| (0.5 + 0.37 * u, 0.5 + 0.41 * v))
        .collect();
    for (name, source) in PROGRAMS {
        let compiled = crate::compile(source, "test.bump")
            .unwrap_or_else(|e| panic!("{name} does not compile:\n{}", e.render()));
        let module = &compiled.module;
        let (height, grad) = (&module.height, &module.height_grad);
        let defaults = ParamValues::defaults(module);
        let params = param_vals(&defaults);
        let (primal_ops, grad_ops) = (op_count(height), op_count(grad));
        println!("{name}: height {primal_ops} ops, height_grad {grad_ops} ops");
        assert!(
            grad_ops < 3 * primal_ops,
            "{name}: {grad_ops} gradient ops for {primal_ops} primal ops"
        );
        let mut interpreter = Interpreter::new(grad, &defaults).unwrap();
        let mut compared = 0;
        for &(u, v) in &points {
            let r = eval64(grad, &[u, v], &params);
            let r = r.floats();
            let single = interp_grad(&mut interpreter, u as f32, v as f32);
            assert!(
                single.iter().all(|x| x.is_finite()),
                "{name}: {single:?} at ({u}, {v})"
            );
            for axis in 0..2 {
                let at = |t: f64| {
                    let (du, dv) = if axis == 0 { (t, 0.0) } else { (0.0, t) };
                    eval64(height, &[u + du, v + dv], &params).floats()[0]
                };
                let h = 1e-5;
                let d1 = (at(h) - at(-h)) / (2.0 * h);
                let d2 = (at(2.0 * h) - at(-2.0 * h)) / (4.0 * h);
                if (d1 - d2).abs() > 1e-6 * (1.0 + d1.abs()) {
                    continue;
                }
                let fd = (4.0 * d1 - d2) / 3.0;
                let ad = r[1 + axis];
                assert!(
                    (ad - fd).abs() <= 1e-5 * (1.0 + fd.abs()),
                    "{name}: d/d{} at ({u}, {v}): autodiff {ad}, differences {fd}",
                    ["u", "v"][axis]
                );
                let ad32 = f64::from(single[1 + axis]);
                assert!(
                    (ad32 - fd).abs() <= 2e-3 * (1.0 + fd.abs()),
                    "{name}: f32 d/d{} at ({u}, {v}): {ad32}, differences {fd}",
                    ["u", "v"][axis]
                );
                compared += 1;
            }
        }
        assert!(
            compared * 2 >= points.len() * 2,
            "{name}: only {compared} comparisons"
        );
    }
}

#[test]
fn large_and_deeply_nested_functions_are_handled() {
    // A long chain with an if nested 200 deep around part of it: linear time,
    // no deep recursion per expression.
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let x = b.local("x", Type::Float);
    b.store(x, u);
    fn nest(b: &mut IrBuilder, depth: usize, x: LocalId, u: ExprId, v: ExprId) {
        if depth == 0 {
            let mut acc = b.load(x);
            for k in 0..20_000 {
                let k = b.float(1.0 + (k % 7) as f32 * 1e-3);
                let s = b.mul(acc, k);
                let t = b.call(Builtin::Sin, &[s]);
                acc = b.add(t, v);
            }
            b.store(x, acc);
            return;
        }
        let c = b.binary(B::Lt, u, v);
        b.if_else(c, |b| nest(b, depth - 1, x, u, v), |_| {});
    }
    nest(&mut b, 200, x, u, v);
    let r = b.load(x);
    let f = b.finish_height(r);
    let start = std::time::Instant::now();
    let (h, g) = run_pipeline(f).unwrap();
    validate_function(&h).unwrap();
    validate_function(&g).unwrap();
    assert!(op_count(&g) < 3 * op_count(&h));
    assert!(start.elapsed().as_secs() < 60, "took {:?}", start.elapsed());
}
