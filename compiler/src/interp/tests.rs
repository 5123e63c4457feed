//! Interpreter tests: every builtin against hand-computed values, and the
//! semantics corners every back end must reproduce.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::f32::consts::{E, FRAC_PI_2, FRAC_PI_4, PI};

use super::*;
use crate::ir::build::FnBuilder;
use crate::ir::{ExprId, Literal, Local, Span, Stmt};
use crate::numeric;

use Value::{Float as F, Int as I, Vec2 as V2, Vec3 as V3, Vec4 as V4};

const NAN: f32 = f32::NAN;
const INF: f32 = f32::INFINITY;

/// Hand-computed `(operands, expected)` cases for each builtin; the match is
/// exhaustive so a new builtin cannot go untested.
fn cases(b: Builtin) -> Vec<(Vec<Value>, Value)> {
    match b {
        Builtin::Abs => vec![
            (vec![F(-2.5)], F(2.5)),
            (vec![V3([-1.0, 0.0, 2.0])], V3([1.0, 0.0, 2.0])),
            (vec![I(-7)], I(7)),
            (vec![I(i32::MIN)], I(i32::MIN)),
        ],
        Builtin::Sign => vec![
            (vec![F(-3.0)], F(-1.0)),
            (vec![F(0.0)], F(0.0)),
            (vec![F(-0.0)], F(0.0)),
            (vec![F(NAN)], F(0.0)),
            (vec![V2([2.0, -0.5])], V2([1.0, -1.0])),
            (vec![I(-9)], I(-1)),
            (vec![I(0)], I(0)),
        ],
        Builtin::Floor => vec![
            (vec![F(-1.5)], F(-2.0)),
            (vec![V2([2.7, -0.2])], V2([2.0, -1.0])),
        ],
        Builtin::Ceil => vec![
            (vec![F(-1.5)], F(-1.0)),
            (vec![V2([2.2, -0.2])], V2([3.0, -0.0])),
        ],
        Builtin::Round => vec![
            (vec![F(2.5)], F(3.0)),
            (vec![F(-2.5)], F(-3.0)),
            (vec![F(0.49999997)], F(0.0)),
            (vec![F(1.4999999)], F(1.0)),
            (vec![F(8388609.0)], F(8388609.0)),
            (vec![V3([0.5, -0.5, 1.49])], V3([1.0, -1.0, 1.0])),
        ],
        Builtin::Trunc => vec![
            (vec![F(-2.7)], F(-2.0)),
            (vec![V2([2.7, -0.2])], V2([2.0, -0.0])),
        ],
        Builtin::Fract => vec![
            (vec![F(-0.25)], F(0.75)),
            (vec![F(1.75)], F(0.75)),
            (vec![V2([-1.5, 2.25])], V2([0.5, 0.25])),
        ],
        Builtin::Min => vec![
            (vec![F(1.0), F(2.0)], F(1.0)),
            (vec![F(2.0), F(1.0)], F(1.0)),
            // `(b < a) ? b : a`: a NaN first operand is kept, a NaN second is not.
            (vec![F(NAN), F(1.0)], F(NAN)),
            (vec![F(1.0), F(NAN)], F(1.0)),
            (vec![V2([1.0, 5.0]), V2([3.0, -5.0])], V2([1.0, -5.0])),
            (vec![I(3), I(-4)], I(-4)),
        ],
        Builtin::Max => vec![
            (vec![F(1.0), F(2.0)], F(2.0)),
            (vec![F(NAN), F(1.0)], F(NAN)),
            (vec![F(1.0), F(NAN)], F(1.0)),
            (
                vec![V3([1.0, 5.0, 0.0]), V3([3.0, -5.0, 0.0])],
                V3([3.0, 5.0, 0.0]),
            ),
            (vec![I(3), I(-4)], I(3)),
        ],
        Builtin::Clamp => vec![
            (vec![F(5.0), F(0.0), F(1.0)], F(1.0)),
            (vec![F(-1.0), F(0.0), F(1.0)], F(0.0)),
            (vec![F(0.5), F(0.0), F(1.0)], F(0.5)),
            (
                vec![V2([-2.0, 2.0]), V2([-1.0, -1.0]), V2([1.0, 1.0])],
                V2([-1.0, 1.0]),
            ),
            (vec![I(7), I(0), I(5)], I(5)),
            (vec![I(-7), I(0), I(5)], I(0)),
        ],
        Builtin::Saturate => vec![
            (vec![F(1.5)], F(1.0)),
            (vec![F(-0.5)], F(0.0)),
            (vec![V4([-1.0, 0.25, 1.0, 7.0])], V4([0.0, 0.25, 1.0, 1.0])),
        ],
        Builtin::Mix => vec![
            (vec![F(1.0), F(3.0), F(0.25)], F(1.5)),
            (
                vec![V2([0.0, 10.0]), V2([10.0, 20.0]), V2([0.5, 0.1])],
                V2([5.0, 11.0]),
            ),
        ],
        Builtin::Step => vec![
            (vec![F(0.5), F(0.5)], F(1.0)),
            (vec![F(0.5), F(0.49)], F(0.0)),
            (vec![V2([0.0, 1.0]), V2([0.5, 0.5])], V2([1.0, 0.0])),
        ],
        Builtin::Smoothstep => vec![
            (vec![F(0.0), F(1.0), F(0.5)], F(0.5)),
            (vec![F(0.0), F(1.0), F(-1.0)], F(0.0)),
            (vec![F(0.0), F(1.0), F(2.0)], F(1.0)),
            (vec![F(0.0), F(2.0), F(0.5)], F(0.15625)),
            (
                vec![V2([0.0, 0.0]), V2([2.0, 1.0]), V2([0.5, 0.5])],
                V2([0.15625, 0.5]),
            ),
        ],
        Builtin::Fma => vec![
            (vec![F(2.0), F(3.0), F(4.0)], F(10.0)),
            (
                vec![
                    V3([1.0, 2.0, 3.0]),
                    V3([2.0, 2.0, 2.0]),
                    V3([0.5, 0.5, 0.5]),
                ],
                V3([2.5, 4.5, 6.5]),
            ),
        ],
        Builtin::Sqrt => vec![
            (vec![F(4.0)], F(2.0)),
            (vec![F(-1.0)], F(NAN)),
            (vec![V2([9.0, 16.0])], V2([3.0, 4.0])),
        ],
        Builtin::InverseSqrt => vec![
            (vec![F(4.0)], F(0.5)),
            (vec![F(0.0)], F(INF)),
            (vec![V2([16.0, 0.25])], V2([0.25, 2.0])),
        ],
        Builtin::Exp => vec![
            (vec![F(0.0)], F(1.0)),
            (vec![F(1.0)], F(E)),
            (vec![V2([0.0, -INF])], V2([1.0, 0.0])),
        ],
        Builtin::Exp2 => vec![
            (vec![F(3.0)], F(8.0)),
            (vec![V2([-1.0, 10.0])], V2([0.5, 1024.0])),
        ],
        Builtin::Log => vec![
            (vec![F(1.0)], F(0.0)),
            (vec![F(E)], F(1.0)),
            (vec![F(0.0)], F(-INF)),
            (vec![F(-1.0)], F(NAN)),
            (vec![V2([1.0, E * E])], V2([0.0, 2.0])),
        ],
        Builtin::Log2 => vec![
            (vec![F(8.0)], F(3.0)),
            (vec![V2([0.25, 1024.0])], V2([-2.0, 10.0])),
        ],
        Builtin::Pow => vec![
            (vec![F(2.0), F(10.0)], F(1024.0)),
            (vec![F(-2.0), F(3.0)], F(-8.0)),
            (vec![F(-2.0), F(0.5)], F(NAN)),
            (vec![F(0.0), F(2.0)], F(0.0)),
            (vec![F(5.0), F(0.0)], F(1.0)),
            (vec![F(NAN), F(0.0)], F(1.0)),
            (vec![V2([4.0, 9.0]), V2([0.5, 2.0])], V2([2.0, 81.0])),
        ],
        Builtin::Sin => vec![
            (vec![F(0.0)], F(0.0)),
            (vec![F(FRAC_PI_2)], F(1.0)),
            (vec![V2([PI / 6.0, -FRAC_PI_2])], V2([0.5, -1.0])),
        ],
        Builtin::Cos => vec![
            (vec![F(0.0)], F(1.0)),
            (vec![F(PI)], F(-1.0)),
            (vec![V2([PI / 3.0, 0.0])], V2([0.5, 1.0])),
        ],
        Builtin::Tan => vec![
            (vec![F(FRAC_PI_4)], F(1.0)),
            (vec![V2([0.0, -FRAC_PI_4])], V2([0.0, -1.0])),
        ],
        Builtin::Asin => vec![
            (vec![F(1.0)], F(FRAC_PI_2)),
            (vec![F(2.0)], F(NAN)),
            (vec![V2([0.5, 0.0])], V2([PI / 6.0, 0.0])),
        ],
        Builtin::Acos => vec![
            (vec![F(1.0)], F(0.0)),
            (vec![F(-1.0)], F(PI)),
            (vec![V2([0.5, 0.0])], V2([PI / 3.0, FRAC_PI_2])),
        ],
        Builtin::Atan => vec![
            (vec![F(1.0)], F(FRAC_PI_4)),
            (vec![V2([0.0, -INF])], V2([0.0, -FRAC_PI_2])),
        ],
        Builtin::Atan2 => vec![
            (vec![F(0.0), F(0.0)], F(0.0)),
            (vec![F(1.0), F(0.0)], F(FRAC_PI_2)),
            (vec![F(0.0), F(-1.0)], F(PI)),
            (
                vec![V2([1.0, -1.0]), V2([1.0, -1.0])],
                V2([FRAC_PI_4, -3.0 * FRAC_PI_4]),
            ),
        ],
        Builtin::Sinh => vec![
            (vec![F(0.0)], F(0.0)),
            (vec![V2([1.0, -1.0])], V2([1.175_201_2, -1.175_201_2])),
        ],
        Builtin::Cosh => vec![
            (vec![F(0.0)], F(1.0)),
            (vec![V2([1.0, -1.0])], V2([1.543_080_6, 1.543_080_6])),
        ],
        Builtin::Tanh => vec![
            (vec![F(0.0)], F(0.0)),
            (vec![V2([1.0, 100.0])], V2([0.761_594_2, 1.0])),
        ],
        Builtin::Radians => vec![
            (vec![F(180.0)], F(PI)),
            (vec![V2([90.0, -45.0])], V2([FRAC_PI_2, -FRAC_PI_4])),
        ],
        Builtin::Degrees => vec![
            (vec![F(PI)], F(180.0)),
            (vec![V2([FRAC_PI_2, -FRAC_PI_4])], V2([90.0, -45.0])),
        ],
        Builtin::Dot => vec![
            (vec![F(3.0), F(4.0)], F(12.0)),
            (vec![V2([1.0, 2.0]), V2([3.0, 4.0])], F(11.0)),
            (vec![V3([1.0, 2.0, 3.0]), V3([4.0, 5.0, 6.0])], F(32.0)),
            (
                vec![V4([1.0, 2.0, 3.0, 4.0]), V4([5.0, 6.0, 7.0, 8.0])],
                F(70.0),
            ),
        ],
        Builtin::Length => vec![
            (vec![F(-3.0)], F(3.0)),
            // A float's length is abs, so it does not overflow through x*x.
            (vec![F(-1e30)], F(1e30)),
            (vec![V2([3.0, 4.0])], F(5.0)),
            (vec![V4([1.0, 1.0, 1.0, 1.0])], F(2.0)),
        ],
        Builtin::Distance => vec![
            (vec![F(1.0), F(4.0)], F(3.0)),
            (vec![V3([1.0, 2.0, 3.0]), V3([4.0, 6.0, 3.0])], F(5.0)),
        ],
        Builtin::Normalize => vec![
            (vec![F(-3.0)], F(-1.0)),
            (vec![F(0.0)], F(0.0)),
            (vec![V2([3.0, 4.0])], V2([0.6, 0.8])),
            (vec![V3([0.0, 0.0, 0.0])], V3([0.0, 0.0, 0.0])),
            (vec![V4([0.0, -2.0, 0.0, 0.0])], V4([0.0, -1.0, 0.0, 0.0])),
        ],
        Builtin::Cross => vec![
            (
                vec![V3([1.0, 0.0, 0.0]), V3([0.0, 1.0, 0.0])],
                V3([0.0, 0.0, 1.0]),
            ),
            (
                vec![V3([1.0, 2.0, 3.0]), V3([4.0, 5.0, 6.0])],
                V3([-3.0, 6.0, -3.0]),
            ),
        ],
        // The hash has no closed form; its reference is numeric.rs's integer
        // hash of the lattice cell, which shows `floor` is applied per
        // component (negative coordinates included) and the channel order.
        Builtin::Hash => vec![
            (vec![F(0.5)], F(unit_hash(&[0], 0))),
            (vec![F(-0.5)], F(unit_hash(&[-1], 0))),
            (vec![V2([-0.5, 2.3])], F(unit_hash(&[-1, 2], 0))),
            (vec![V3([1.0, -2.0, 3.9])], F(unit_hash(&[1, -2, 3], 0))),
        ],
        Builtin::Hash2 => vec![
            (
                vec![V2([-0.5, 2.3])],
                V2([unit_hash(&[-1, 2], 0), unit_hash(&[-1, 2], 1)]),
            ),
            (
                vec![F(-7.25)],
                V2([unit_hash(&[-8], 0), unit_hash(&[-8], 1)]),
            ),
        ],
        Builtin::Hash3 => vec![
            (
                vec![V3([7.5, -0.001, 1e9])],
                V3([
                    unit_hash(&[7, -1, 1_000_000_000], 0),
                    unit_hash(&[7, -1, 1_000_000_000], 1),
                    unit_hash(&[7, -1, 1_000_000_000], 2),
                ]),
            ),
            (
                vec![F(3.0)],
                V3([unit_hash(&[3], 0), unit_hash(&[3], 1), unit_hash(&[3], 2)]),
            ),
        ],
    }
}

fn unit_hash(cell: &[i32], channel: usize) -> f32 {
    numeric::hash_to_unit(numeric::lattice_hash(cell, channel))
}

/// Equal as f32 within a few ulps (exact values then compare exactly), NaN
/// matching NaN, ints and bools exactly.
fn close(found: Value, expected: Value) -> bool {
    if found.ty() != expected.ty() {
        return false;
    }
    match (found, expected) {
        (Value::Bool(a), Value::Bool(b)) => a == b,
        (Value::Int(a), Value::Int(b)) => a == b,
        _ => found
            .components()
            .iter()
            .zip(expected.components())
            .all(|(a, b)| {
                (a.is_nan() && b.is_nan())
                    || a == b
                    || (a - b).abs() <= 4.0 * f32::EPSILON * b.abs().max(f32::MIN_POSITIVE)
            }),
    }
}

#[test]
fn every_builtin_on_scalars_and_vectors() {
    for &b in Builtin::ALL {
        let cases = cases(b);
        // `cross` is defined on vec3 only.
        assert!(
            b == Builtin::Cross
                || cases
                    .iter()
                    .any(|(args, _)| matches!(args[0].ty(), Type::Float | Type::Int)),
            "{} needs a scalar case",
            b.name()
        );
        if b != Builtin::Hash {
            assert!(
                cases.iter().any(|(args, _)| args[0].ty().is_vector()),
                "{} needs a vector case",
                b.name()
            );
        }
        for (args, expected) in cases {
            assert_eq!(args.len(), b.arity(), "{}", b.name());
            let found = eval_builtin(b, &args, expected.ty())
                .unwrap_or_else(|e| panic!("{}{args:?}: {e}", b.name()));
            assert!(
                close(found, expected),
                "{}{args:?} = {found:?}, expected {expected:?}",
                b.name()
            );
        }
    }
}

/// A function of no arguments returning `b(args...)`, the operands built from
/// literals, so each builtin also runs through validation and the interpreter.
fn builtin_function(b: Builtin, args: &[Value], ty: Type) -> Function {
    let mut fb = FnBuilder::new("f", &[], ty);
    let operands: Vec<ExprId> = args.iter().map(|v| literal(&mut fb, *v)).collect();
    let r = fb.builtin(b, &operands, ty);
    fb.finish(r)
}

fn literal(fb: &mut FnBuilder, v: Value) -> ExprId {
    match v {
        Value::Bool(x) => fb.boolean(x),
        Value::Int(x) => fb.int(x),
        Value::Float(x) => fb.float(x),
        _ => {
            let parts: Vec<ExprId> = v.components().iter().map(|x| fb.float(*x)).collect();
            fb.compose(&parts)
        }
    }
}

#[test]
fn every_builtin_through_the_interpreter() {
    let no_params = ParamValues { values: vec![] };
    for &b in Builtin::ALL {
        for (args, expected) in cases(b) {
            let f = builtin_function(b, &args, expected.ty());
            let found = eval(&f, &no_params, &[]).unwrap_or_else(|e| panic!("{}: {e}", b.name()));
            assert!(close(found, expected), "{}{args:?} = {found:?}", b.name());
        }
    }
}

#[test]
fn builtins_reject_wrong_operands() {
    assert!(matches!(
        eval_builtin(Builtin::Sin, &[I(1)], Type::Int),
        Err(InterpError::Operands { op: "sin", .. })
    ));
    assert!(eval_builtin(Builtin::Min, &[F(1.0), V2([1.0, 2.0])], Type::Float).is_err());
    assert!(
        eval_builtin(
            Builtin::Cross,
            &[V2([1.0, 2.0]), V2([1.0, 2.0])],
            Type::Vec2
        )
        .is_err()
    );
    assert!(eval_builtin(Builtin::Clamp, &[F(1.0), F(2.0)], Type::Float).is_err());
    assert!(matches!(
        eval_builtin(Builtin::Dot, &[V2([1.0, 2.0]), V2([1.0, 2.0])], Type::Vec2),
        Err(InterpError::ResultType { .. })
    ));
    assert!(eval_builtin(Builtin::Hash, &[V4([0.0; 4])], Type::Float).is_err());
}

fn no_params() -> ParamValues {
    ParamValues { values: vec![] }
}

/// `op(a, b)` of two literals through the whole interpreter.
fn binary(op: BinaryOp, a: Value, b: Value) -> Value {
    let mut fb = FnBuilder::new("f", &[], Type::Bool);
    let x = literal(&mut fb, a);
    let y = literal(&mut fb, b);
    let r = fb.binary(op, x, y);
    fb.f.ret_ty = fb.f.ty(r);
    let f = fb.finish(r);
    eval(&f, &no_params(), &[]).unwrap()
}

#[test]
fn floored_division_and_modulo() {
    assert_eq!(binary(BinaryOp::Div, I(-7), I(2)), I(-4));
    assert_eq!(binary(BinaryOp::Mod, I(-7), I(2)), I(1));
    assert_eq!(binary(BinaryOp::Div, I(7), I(-2)), I(-4));
    assert_eq!(binary(BinaryOp::Mod, I(7), I(-2)), I(-1));
    assert_eq!(binary(BinaryOp::Div, I(-8), I(2)), I(-4));
    assert_eq!(binary(BinaryOp::Div, I(7), I(0)), I(0));
    assert_eq!(binary(BinaryOp::Mod, I(7), I(0)), I(0));
    assert_eq!(binary(BinaryOp::Mod, F(-0.25), F(1.0)), F(0.75));
    assert_eq!(binary(BinaryOp::Mod, F(-7.5), F(2.0)), F(0.5));
    assert_eq!(binary(BinaryOp::Mod, F(7.5), F(-2.0)), F(-0.5));
    assert_eq!(
        binary(BinaryOp::Mod, V2([-1.25, 3.5]), V2([1.0, 2.0])),
        V2([0.75, 1.5])
    );
    assert_eq!(binary(BinaryOp::Div, F(1.0), F(0.0)), F(INF));
}

#[test]
fn int_arithmetic_wraps() {
    assert_eq!(binary(BinaryOp::Add, I(i32::MAX), I(1)), I(i32::MIN));
    assert_eq!(binary(BinaryOp::Sub, I(i32::MIN), I(1)), I(i32::MAX));
    assert_eq!(binary(BinaryOp::Mul, I(i32::MAX), I(2)), I(-2));
    assert_eq!(binary(BinaryOp::Div, I(i32::MIN), I(-1)), I(i32::MIN));
    assert_eq!(binary(BinaryOp::Mod, I(i32::MIN), I(-1)), I(0));
    assert_eq!(eval_unary(UnaryOp::Neg, I(i32::MIN)).unwrap(), I(i32::MIN));
    assert_eq!(
        eval_unary(UnaryOp::Neg, F(0.0))
            .unwrap()
            .as_float()
            .unwrap()
            .to_bits(),
        (-0.0f32).to_bits()
    );
}

#[test]
fn comparisons_and_logic() {
    assert_eq!(binary(BinaryOp::Lt, I(-1), I(0)), Value::Bool(true));
    assert_eq!(binary(BinaryOp::Ge, F(NAN), F(0.0)), Value::Bool(false));
    assert_eq!(binary(BinaryOp::Ne, F(NAN), F(NAN)), Value::Bool(true));
    assert_eq!(
        binary(BinaryOp::Eq, Value::Bool(true), Value::Bool(true)),
        Value::Bool(true)
    );
    assert_eq!(
        binary(BinaryOp::And, Value::Bool(true), Value::Bool(false)),
        Value::Bool(false)
    );
    assert_eq!(
        binary(BinaryOp::Or, Value::Bool(true), Value::Bool(false)),
        Value::Bool(true)
    );
    assert!(eval_binary(BinaryOp::Lt, V2([0.0; 2]), V2([0.0; 2])).is_err());
    assert!(eval_binary(BinaryOp::Add, Value::Bool(true), Value::Bool(true)).is_err());
    assert_eq!(
        eval_unary(UnaryOp::Not, Value::Bool(false)).unwrap(),
        Value::Bool(true)
    );
}

#[test]
fn conversions() {
    assert_eq!(eval_convert(F(NAN), Type::Int).unwrap(), I(0));
    assert_eq!(eval_convert(F(1e20), Type::Int).unwrap(), I(i32::MAX));
    assert_eq!(eval_convert(F(-1e20), Type::Int).unwrap(), I(i32::MIN));
    assert_eq!(eval_convert(F(-2.7), Type::Int).unwrap(), I(-2));
    assert_eq!(eval_convert(F(2.7), Type::Int).unwrap(), I(2));
    // Nearest: 2^24 + 1 is not representable and rounds to even.
    assert_eq!(
        eval_convert(I(16_777_217), Type::Float).unwrap(),
        F(16_777_216.0)
    );
    assert_eq!(
        eval_convert(Value::Bool(true), Type::Float).unwrap(),
        F(1.0)
    );
    assert_eq!(eval_convert(Value::Bool(false), Type::Int).unwrap(), I(0));
    assert!(eval_convert(V2([0.0; 2]), Type::Int).is_err());
    assert!(eval_convert(I(1), Type::Bool).is_err());

    // And through the interpreter.
    for (x, want) in [(NAN, 0), (1e20, i32::MAX), (-1e20, i32::MIN)] {
        let mut fb = FnBuilder::new("f", &[], Type::Int);
        let a = fb.float(x);
        let r = fb.push(ExprKind::Convert(a), Type::Int);
        let f = fb.finish(r);
        assert_eq!(eval(&f, &no_params(), &[]).unwrap(), I(want));
    }
}

/// `for i in start..end { acc += i; n += 1 }` returning `(n, acc, last i)`.
fn loop_function(start: i32, end: i32) -> Function {
    let mut fb = FnBuilder::new("f", &[], Type::Vec3);
    let i = fb.local("i", Type::Int);
    let n = fb.local("n", Type::Int);
    let acc = fb.local("acc", Type::Float);
    let last = fb.local("last", Type::Int);
    let s = fb.int(start);
    let e = fb.int(end);
    fb.for_loop(i, s, e, |fb| {
        let one = fb.int(1);
        let nv = fb.load(n);
        let n1 = fb.binary(BinaryOp::Add, nv, one);
        fb.store(n, n1);
        let iv = fb.load(i);
        let fi = fb.push(ExprKind::Convert(iv), Type::Float);
        let av = fb.load(acc);
        let a1 = fb.binary(BinaryOp::Add, av, fi);
        fb.store(acc, a1);
        fb.store(last, iv);
    });
    let nv = fb.load(n);
    let nf = fb.push(ExprKind::Convert(nv), Type::Float);
    let av = fb.load(acc);
    let lv = fb.load(last);
    let lf = fb.push(ExprKind::Convert(lv), Type::Float);
    let r = fb.compose(&[nf, av, lf]);
    fb.finish(r)
}

fn run_loop(start: i32, end: i32) -> [f32; 3] {
    match eval(&loop_function(start, end), &no_params(), &[]).unwrap() {
        Value::Vec3(v) => v,
        other => panic!("{other:?}"),
    }
}

#[test]
fn loop_ranges() {
    assert_eq!(run_loop(0, 4), [4.0, 6.0, 3.0]);
    assert_eq!(run_loop(-3, 0), [3.0, -6.0, -1.0]);
    // Empty and reversed ranges run nothing (locals keep their zero).
    assert_eq!(run_loop(5, 5), [0.0, 0.0, 0.0]);
    assert_eq!(run_loop(5, 2), [0.0, 0.0, 0.0]);
    assert_eq!(run_loop(i32::MAX, i32::MIN), [0.0, 0.0, 0.0]);
    // Clamped to 1024 iterations: i = 0..1023.
    assert_eq!(run_loop(0, 5000), [1024.0, 523_776.0, 1023.0]);
    // The difference would overflow i32; it is computed in i64.
    let [n, _, last] = run_loop(i32::MIN, i32::MAX);
    assert_eq!(n, 1024.0);
    assert_eq!(last, (i32::MIN + 1023) as f32);
    // The last possible counter value is end - 1 = i32::MAX - 1.
    let [n, _, last] = run_loop(i32::MAX - 2, i32::MAX);
    assert_eq!((n, last), (2.0, (i32::MAX - 1) as f32));
}

#[test]
fn nested_loops_reset_the_inner_counter() {
    // for i in 0..3 { for j in i..3 { n += 1 } } → 3 + 2 + 1
    let mut fb = FnBuilder::new("f", &[], Type::Int);
    let i = fb.local("i", Type::Int);
    let j = fb.local("j", Type::Int);
    let n = fb.local("n", Type::Int);
    let zero = fb.int(0);
    let three = fb.int(3);
    fb.for_loop(i, zero, three, |fb| {
        let iv = fb.load(i);
        fb.for_loop(j, iv, three, |fb| {
            let one = fb.int(1);
            let nv = fb.load(n);
            let n1 = fb.binary(BinaryOp::Add, nv, one);
            fb.store(n, n1);
        });
    });
    let r = fb.load(n);
    let f = fb.finish(r);
    assert_eq!(eval(&f, &no_params(), &[]).unwrap(), I(6));
}

/// `var x = 0; if u > 0.5 { x = u * 2 } else { x = -u; if v > 0 { x = x + 10 } }; return x + v`
fn branchy() -> Function {
    let mut fb = FnBuilder::entry("height", Type::Float);
    let x = fb.local("x", Type::Float);
    let u = fb.arg(0);
    let v = fb.arg(1);
    let half = fb.float(0.5);
    let c = fb.binary(BinaryOp::Gt, u, half);
    fb.if_else(
        c,
        |fb| {
            let two = fb.float(2.0);
            let d = fb.binary(BinaryOp::Mul, u, two);
            fb.named(d, "doubled");
            fb.store(x, d);
        },
        |fb| {
            let n = fb.unary(UnaryOp::Neg, u);
            fb.store(x, n);
            let zero = fb.float(0.0);
            let c2 = fb.binary(BinaryOp::Gt, v, zero);
            fb.if_else(
                c2,
                |fb| {
                    let xv = fb.load(x);
                    let ten = fb.float(10.0);
                    let s = fb.binary(BinaryOp::Add, xv, ten);
                    fb.store(x, s);
                },
                |_| {},
            );
        },
    );
    let xv = fb.load(x);
    let r = fb.binary(BinaryOp::Add, xv, v);
    fb.finish(r)
}

#[test]
fn if_else_with_stores_to_locals() {
    let f = branchy();
    let mut it = Interpreter::new(&f, &no_params()).unwrap();
    assert_eq!(it.eval(&[F(0.75), F(1.0)]).unwrap(), F(2.5));
    assert_eq!(it.eval(&[F(0.25), F(1.0)]).unwrap(), F(-0.25 + 10.0 + 1.0));
    assert_eq!(it.eval(&[F(0.25), F(-1.0)]).unwrap(), F(-1.25));
    // Reuse does not leak state from one call into the next.
    assert_eq!(it.eval(&[F(0.75), F(1.0)]).unwrap(), F(2.5));
}

#[test]
fn select_swizzle_extract_splat() {
    let mut fb = FnBuilder::entry("f", Type::Vec4);
    let u = fb.arg(0);
    let v = fb.arg(1);
    let p = fb.compose(&[u, v]);
    let yx = fb.push(ExprKind::Swizzle(p, vec![1, 0, 1]), Type::Vec3);
    let z = fb.push(ExprKind::Extract(yx, 2), Type::Float);
    let c = fb.binary(BinaryOp::Lt, u, v);
    let s = fb.push(
        ExprKind::Select {
            cond: c,
            accept: u,
            reject: z,
        },
        Type::Float,
    );
    let sp = fb.push(ExprKind::Splat(s), Type::Vec4);
    let q = fb.compose(&[u, v, z, s]);
    let r = fb.binary(BinaryOp::Add, sp, q);
    let f = fb.finish(r);
    assert_eq!(
        eval(&f, &no_params(), &[F(1.0), F(2.0)]).unwrap(),
        V4([2.0, 3.0, 3.0, 2.0])
    );
    assert_eq!(
        eval(&f, &no_params(), &[F(3.0), F(2.0)]).unwrap(),
        V4([5.0, 4.0, 4.0, 4.0])
    );
}

#[test]
fn params_are_read_and_checked() {
    let mut fb = FnBuilder::entry("height", Type::Float);
    let u = fb.arg(0);
    let freq = fb.push(ExprKind::Param(1), Type::Float);
    let r = fb.binary(BinaryOp::Mul, u, freq);
    let f = fb.finish(r);
    let params = ParamValues {
        values: vec![ConstValue::Int(3), ConstValue::Float(vec![40.0])],
    };
    assert_eq!(eval(&f, &params, &[F(0.5), F(0.0)]).unwrap(), F(20.0));

    let wrong = ParamValues {
        values: vec![ConstValue::Int(3), ConstValue::Int(40)],
    };
    assert!(matches!(
        eval(&f, &wrong, &[F(0.5), F(0.0)]),
        Err(InterpError::Param { index: 1, .. })
    ));
    let short = ParamValues {
        values: vec![ConstValue::Int(3)],
    };
    assert!(matches!(
        Interpreter::new(&f, &short),
        Err(InterpError::Param { index: 1, .. })
    ));
    let bad_width = ParamValues {
        values: vec![ConstValue::Float(vec![]), ConstValue::Float(vec![1.0])],
    };
    assert!(matches!(
        Interpreter::new(&f, &bad_width),
        Err(InterpError::Param { index: 0, .. })
    ));
}

#[test]
fn arguments_are_checked() {
    let f = branchy();
    let mut it = Interpreter::new(&f, &no_params()).unwrap();
    assert_eq!(
        it.eval(&[F(1.0)]),
        Err(InterpError::ArgCount {
            expected: 2,
            found: 1
        })
    );
    assert_eq!(
        it.eval(&[F(1.0), I(1)]),
        Err(InterpError::ArgType {
            index: 1,
            expected: Type::Float,
            found: Type::Int
        })
    );
}

#[test]
fn malformed_ir_is_an_error_not_a_panic() {
    let mut f = branchy();
    f.result = ExprId(9999);
    assert!(matches!(
        Interpreter::new(&f, &no_params()),
        Err(InterpError::Invalid(_))
    ));

    let mut f = branchy();
    f.locals.push(Local {
        name: "extra".into(),
        ty: Type::Float,
        span: Span::default(),
    });
    f.exprs[0].kind = ExprKind::Literal(Literal::Int(3));
    assert!(matches!(
        Interpreter::new(&f, &no_params()),
        Err(InterpError::Invalid(_))
    ));
}

#[test]
fn deep_nesting_does_not_overflow_the_stack() {
    // 100k nested `if true { ... }` blocks, each storing into a local.
    let mut f = FnBuilder::new("f", &[], Type::Int);
    let x = f.local("x", Type::Int);
    let t = f.boolean(true);
    let one = f.int(1);
    let mut body: Vec<Stmt> = vec![Stmt::Store {
        local: x,
        value: one,
    }];
    for _ in 0..100_000 {
        body = vec![Stmt::If {
            cond: t,
            accept: body,
            reject: vec![],
            span: Span::default(),
        }];
    }
    f.stmt(body.remove(0));
    let r = f.load(x);
    let func = f.finish(r);
    assert_eq!(eval(&func, &no_params(), &[]).unwrap(), I(1));
    // Dropping 100k nested Vecs recurses in the std destructor; forget it
    // so this test measures the interpreter, not `Drop`.
    std::mem::forget(func);
}

#[test]
fn values_round_trip_through_constants() {
    for v in [
        I(-3),
        Value::Bool(true),
        F(1.5),
        V2([1.0, 2.0]),
        V3([0.0; 3]),
        V4([1.0, 2.0, 3.0, 4.0]),
    ] {
        assert_eq!(Value::from_const(&v.to_const()), Some(v));
        assert_eq!(Value::zero(v.ty()).ty(), v.ty());
    }
    assert_eq!(Value::from_const(&ConstValue::Float(vec![0.0; 5])), None);
    assert_eq!(V3([1.0, 2.0, 3.0]).components(), &[1.0, 2.0, 3.0]);
    assert!(I(1).components().is_empty());
    assert_eq!(V2([1.0, -0.5]).to_string(), "vec2(1.0, -0.5)");
}

/// Throughput check: `cargo test --release -p wrinkle-compiler throughput -- --ignored --nocapture`.
#[test]
#[ignore]
fn throughput() {
    let f = branchy();
    let mut it = Interpreter::new(&f, &no_params()).unwrap();
    let start = std::time::Instant::now();
    let mut sum = 0.0;
    for k in 0..1_000_000 {
        sum += it
            .eval(&[F(k as f32 * 1e-6), F(0.5)])
            .unwrap()
            .as_float()
            .unwrap();
    }
    let per_call = start.elapsed() / 1_000_000;
    eprintln!(
        "{} expressions: {per_call:?} per call (sum {sum})",
        f.exprs.len()
    );
    assert!(sum.is_finite());
}

/// `round` must equal BRIEF's back-end formula
/// `t = trunc(x); if abs(x - t) >= 0.5 { t + sign(x) } else { t }` on every
/// f32 (sampled across all bit patterns, plus the neighbourhood of halves).
#[test]
fn round_matches_the_back_end_formula() {
    let formula = |x: f32| {
        let t = x.trunc();
        if (x - t).abs() >= 0.5 {
            t + numeric::float_sign(x)
        } else {
            t
        }
    };
    let check = |x: f32| {
        let found = eval_builtin(Builtin::Round, &[F(x)], Type::Float).unwrap();
        let want = formula(x);
        let found = found.as_float().unwrap();
        assert!(
            found.to_bits() == want.to_bits() || (found.is_nan() && want.is_nan()),
            "round({x:?}) = {found:?}, formula {want:?}"
        );
    };
    for bits in (0..=u32::MAX).step_by(8191) {
        check(f32::from_bits(bits));
    }
    for k in -2000..2000 {
        let half = k as f32 + 0.5;
        for x in [half, half.next_up(), half.next_down()] {
            check(x);
        }
    }
}

/// Throughput on the example shaders' gradients (the programs tests use):
/// `cargo test --release -p wrinkle-compiler examples_throughput -- --ignored --nocapture`.
#[test]
#[ignore]
fn examples_throughput() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "bump") {
            continue;
        }
        let source = std::fs::read_to_string(&path).unwrap();
        let compiled = crate::compile(&source, &path.to_string_lossy()).unwrap();
        let params = ParamValues::defaults(&compiled.module);
        let f = &compiled.module.height_grad;
        let mut it = Interpreter::new(f, &params).unwrap();
        let points = 10_000u32;
        let start = std::time::Instant::now();
        for k in 0..points {
            let (u, v) = ((k % 100) as f32 / 100.0, (k / 100) as f32 / 100.0);
            it.eval(&[F(u), F(v)]).unwrap();
        }
        eprintln!(
            "{}: {} expressions, {:?} per point",
            path.display(),
            f.exprs.len(),
            start.elapsed() / points
        );
    }
}

/// A direct tree-walking evaluator built on the public `Value` operations,
/// independent of the tape: jumps, loops and lane handling are checked by
/// comparing the two bit for bit.
fn tree_eval(f: &Function, params: &ParamValues, args: &[Value]) -> Value {
    fn block(
        f: &Function,
        params: &ParamValues,
        args: &[Value],
        stmts: &[Stmt],
        values: &mut [Option<Value>],
        locals: &mut [Value],
    ) {
        for stmt in stmts {
            match stmt {
                Stmt::Eval(id) => {
                    let e = &f.exprs[id.index()];
                    let v = |x: &ExprId| values[x.index()].unwrap();
                    let out = match &e.kind {
                        ExprKind::Literal(l) => Value::from_literal(*l),
                        ExprKind::Arg(n) => args[*n as usize],
                        ExprKind::Param(n) => {
                            Value::from_const(&params.values[*n as usize]).unwrap()
                        }
                        ExprKind::Load(l) => locals[l.index()],
                        ExprKind::Unary(op, x) => eval_unary(*op, v(x)).unwrap(),
                        ExprKind::Binary(op, a, b) => eval_binary(*op, v(a), v(b)).unwrap(),
                        ExprKind::Select {
                            cond,
                            accept,
                            reject,
                        } => {
                            if v(cond).as_bool().unwrap() {
                                v(accept)
                            } else {
                                v(reject)
                            }
                        }
                        ExprKind::Splat(x) => {
                            let s = v(x).as_float().unwrap();
                            Value::from_components(&vec![s; e.ty.width()]).unwrap()
                        }
                        ExprKind::Compose(parts) => {
                            let c: Vec<f32> =
                                parts.iter().map(|p| v(p).as_float().unwrap()).collect();
                            Value::from_components(&c).unwrap()
                        }
                        ExprKind::Extract(x, i) => F(v(x).components()[*i as usize]),
                        ExprKind::Swizzle(x, idx) => {
                            let src = v(x);
                            let c: Vec<f32> =
                                idx.iter().map(|i| src.components()[*i as usize]).collect();
                            Value::from_components(&c).unwrap()
                        }
                        ExprKind::Convert(x) => eval_convert(v(x), e.ty).unwrap(),
                        ExprKind::Builtin(b, ops) => {
                            let a: Vec<Value> = ops.iter().map(v).collect();
                            eval_builtin(*b, &a, e.ty).unwrap()
                        }
                    };
                    values[id.index()] = Some(out);
                }
                Stmt::Store { local, value } => {
                    locals[local.index()] = values[value.index()].unwrap()
                }
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    ..
                } => {
                    let taken = if values[cond.index()].unwrap().as_bool().unwrap() {
                        accept
                    } else {
                        reject
                    };
                    block(f, params, args, taken, values, locals);
                }
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    ..
                } => {
                    let a = i64::from(values[start.index()].unwrap().as_int().unwrap());
                    let b = i64::from(values[end.index()].unwrap().as_int().unwrap());
                    for k in 0..(b - a).clamp(0, 1024) {
                        locals[counter.index()] = I((a + k) as i32);
                        block(f, params, args, body, values, locals);
                    }
                }
            }
        }
    }
    let mut values = vec![None; f.exprs.len()];
    let mut locals: Vec<Value> = f.locals.iter().map(|l| Value::zero(l.ty)).collect();
    block(f, params, args, &f.body, &mut values, &mut locals);
    values[f.result.index()].unwrap()
}

fn same_bits(a: Value, b: Value) -> bool {
    a.ty() == b.ty()
        && match (a, b) {
            (Value::Bool(x), Value::Bool(y)) => x == y,
            (Value::Int(x), Value::Int(y)) => x == y,
            _ => a
                .components()
                .iter()
                .zip(b.components())
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan())),
        }
}

#[test]
fn tape_agrees_with_a_tree_walk_on_hand_built_functions() {
    let f = branchy();
    let mut it = Interpreter::new(&f, &no_params()).unwrap();
    for (u, v) in [
        (0.75, 1.0),
        (0.25, 1.0),
        (0.25, -1.0),
        (0.5, 0.0),
        (NAN, 2.0),
    ] {
        let args = [F(u), F(v)];
        assert!(same_bits(
            it.eval(&args).unwrap(),
            tree_eval(&f, &no_params(), &args)
        ));
    }
    for (a, b) in [(0, 4), (5, 2), (-3, 0), (0, 5000), (i32::MIN, i32::MAX)] {
        let f = loop_function(a, b);
        let found = eval(&f, &no_params(), &[]).unwrap();
        assert!(
            same_bits(found, tree_eval(&f, &no_params(), &[])),
            "{a}..{b}"
        );
    }
}

/// The example shaders exercise the whole prelude (noise, loops, branches,
/// vectors) through the real front end and autodiff.
#[test]
fn tape_agrees_with_a_tree_walk_on_the_examples() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples");
    let mut checked = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "bump") {
            continue;
        }
        let source = std::fs::read_to_string(&path).unwrap();
        let compiled = crate::compile(&source, &path.to_string_lossy()).unwrap();
        let params = ParamValues::defaults(&compiled.module);
        for f in compiled.module.functions() {
            let mut it = Interpreter::new(f, &params).unwrap();
            for k in 0..24 {
                let args = [F(k as f32 * 0.173 - 1.3), F(0.61 - k as f32 * 0.097)];
                let found = it.eval(&args).unwrap();
                let want = tree_eval(f, &params, &args);
                assert!(
                    same_bits(found, want),
                    "{} {} at {args:?}: {found:?} vs {want:?}",
                    path.display(),
                    f.name
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 24 * 6, "only {checked} evaluations");
}

/// `saw_non_finite` reports a NaN that never reaches the result
/// (`u != pow(u, u)` is a finite 1 for u < 0, through a NaN).
#[test]
fn a_non_finite_intermediate_is_reported() {
    let mut fb = FnBuilder::entry("height", Type::Float);
    let u = fb.arg(0);
    let p = fb.builtin(Builtin::Pow, &[u, u], Type::Float);
    let ne = fb.binary(BinaryOp::Ne, u, p);
    let r = fb.push(ExprKind::Convert(ne), Type::Float);
    let f = fb.finish(r);
    let no_params = ParamValues { values: vec![] };
    let mut it = Interpreter::new(&f, &no_params).unwrap();
    assert_eq!(it.eval(&[F(-0.5), F(0.0)]).unwrap(), F(1.0));
    assert!(it.saw_non_finite());
    let mut fresh = Interpreter::new(&f, &no_params).unwrap();
    assert_eq!(fresh.eval(&[F(1.0), F(0.0)]).unwrap(), F(0.0));
    assert!(!fresh.saw_non_finite());
}
