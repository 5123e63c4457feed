//! Tests of the optimisation passes: what is folded and what deliberately is
//! not, CSE across stores and scopes, dead code, compaction order, and that
//! values never change.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use super::*;
use crate::ir::{BinaryOp as B, Builtin, ExprKind, Function, Literal, Type};
use crate::proc::test_util::{IrBuilder, IrBuilderExt, Val, check_ir, eval64, ripples, value_fbm};

fn optimized(f: &Function) -> Function {
    check_ir(f).unwrap();
    let g = try_optimize(f).unwrap();
    check_ir(&g).unwrap_or_else(|e| panic!("optimised function breaks the IR rules: {e}"));
    crate::valid::validate_function(&g)
        .unwrap_or_else(|e| panic!("optimised function is invalid: {e}"));
    // Compaction numbers expressions in evaluation order.
    let mut order = Vec::new();
    fn walk(block: &crate::ir::Block, order: &mut Vec<u32>) {
        for s in block {
            match s {
                Stmt::Eval(id) => order.push(id.0),
                Stmt::If { accept, reject, .. } => {
                    walk(accept, order);
                    walk(reject, order);
                }
                Stmt::Loop { body, .. } => walk(body, order),
                Stmt::Store { .. } => {}
            }
        }
    }
    walk(&g.body, &mut order);
    assert_eq!(order, (0..g.exprs.len() as u32).collect::<Vec<_>>());
    g
}

fn value(f: &Function, u: f64, v: f64) -> Vec<f64> {
    eval64(f, &[u, v], &[Val::F(vec![40.0]), Val::F(vec![0.01])])
        .floats()
        .to_vec()
}

fn assert_same_values(a: &Function, b: &Function) {
    for i in 0..7 {
        for j in 0..7 {
            let (u, v) = (-1.1 + 0.37 * f64::from(i), -0.9 + 0.33 * f64::from(j));
            let (x, y) = (value(a, u, v), value(b, u, v));
            for (p, q) in x.iter().zip(&y) {
                assert!(
                    (p.is_nan() && q.is_nan()) || (p - q).abs() <= 1e-6 * (1.0 + p.abs()),
                    "value changed at ({u}, {v}): {x:?} vs {y:?}"
                );
            }
        }
    }
}

fn kind_of_result(g: &Function) -> &ExprKind {
    &g.exprs[g.result.index()].kind
}

#[test]
fn folds_constant_arithmetic_and_conversions() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let two = b.float(2.0);
    let three = b.float(3.0);
    let five = b.add(two, three);
    let seven = b.int(7);
    let minus_two = b.int(-2);
    let q = b.binary(B::Div, seven, minus_two); // floored: -4
    let qf = b.convert(q, Type::Float);
    let k = b.mul(five, qf); // -20
    let r = b.mul(k, u);
    let f = b.finish_height(r);
    let g = optimized(&f);
    assert_eq!(op_count(&g), 1);
    match kind_of_result(&g) {
        ExprKind::Binary(B::Mul, a, _) => {
            assert_eq!(
                g.exprs[a.index()].kind,
                ExprKind::Literal(Literal::Float(-20.0))
            );
        }
        other => panic!("{other:?}"),
    }
    assert_same_values(&f, &g);
}

#[test]
fn folds_vector_constants_and_shares_them() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let one = b.float(1.0);
    let two = b.float(2.0);
    let a = b.compose(&[one, two]);
    let s = b.splat(two, Type::Vec2);
    let c = b.mul(a, s); // (2, 4)
    let d = b.compose(&[two, two]); // splat 2 again
    let e = b.add(c, d); // (4, 6)
    let p = b.splat(u, Type::Vec2);
    let r = b.mul(p, e);
    let r = b.call(Builtin::Dot, &[r, r]);
    let f = b.finish_height(r);
    let g = optimized(&f);
    // splat(u), mul, dot; compose(4, 6) is a constant.
    assert_eq!(op_count(&g), 3, "{:#?}", g.body);
    assert!(
        g.exprs
            .iter()
            .any(|e| matches!(&e.kind, ExprKind::Compose(p) if p.len() == 2))
    );
    assert_same_values(&f, &g);
}

#[test]
fn only_exact_identities_are_applied() {
    // Each case: (build, folds?)
    type Build = fn(&mut IrBuilder, ExprId) -> ExprId;
    let cases: Vec<(&str, Build, bool)> = vec![
        (
            "x * 1",
            |b, x| {
                let k = b.float(1.0);
                b.mul(x, k)
            },
            true,
        ),
        (
            "1 * x",
            |b, x| {
                let k = b.float(1.0);
                b.mul(k, x)
            },
            true,
        ),
        (
            "x / 1",
            |b, x| {
                let k = b.float(1.0);
                b.div(x, k)
            },
            true,
        ),
        (
            "x - 0",
            |b, x| {
                let k = b.float(0.0);
                b.sub(x, k)
            },
            true,
        ),
        (
            "x + -0",
            |b, x| {
                let k = b.float(-0.0);
                b.add(x, k)
            },
            true,
        ),
        (
            "pow(x, 1)",
            |b, x| {
                let k = b.float(1.0);
                b.call(Builtin::Pow, &[x, k])
            },
            true,
        ),
        (
            "--x",
            |b, x| {
                let n = b.neg(x);
                b.neg(n)
            },
            true,
        ),
        ("min(x, x)", |b, x| b.call(Builtin::Min, &[x, x]), true),
        (
            "x + 0 (wrong for -0)",
            |b, x| {
                let k = b.float(0.0);
                b.add(x, k)
            },
            false,
        ),
        (
            "x * 0 (wrong for inf, NaN)",
            |b, x| {
                let k = b.float(0.0);
                b.mul(x, k)
            },
            false,
        ),
        ("x - x (wrong for inf, NaN)", |b, x| b.sub(x, x), false),
        ("x / x", |b, x| b.div(x, x), false),
    ];
    for (name, build, folds) in cases {
        let mut b = IrBuilder::height();
        let u = b.u();
        let r = build(&mut b, u);
        let f = b.finish_height(r);
        let g = optimized(&f);
        assert_eq!(op_count(&g) == 0, folds, "{name}: {:?}", g.exprs);
        for x in [-0.0, 0.0, 1.5, f64::INFINITY, f64::NAN] {
            let (p, q) = (eval64(&f, &[x, 0.0], &[]), eval64(&g, &[x, 0.0], &[]));
            let (p, q) = (p.floats()[0], q.floats()[0]);
            assert!(
                p.to_bits() == q.to_bits() || (p.is_nan() && q.is_nan()),
                "{name} at {x}: {p} vs {q}"
            );
        }
    }
}

#[test]
fn rewrites_negation_forms() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let nv = b.neg(v);
    let a = b.add(u, nv); // u - v
    let m1 = b.float(-1.0);
    let c = b.mul(a, m1); // -(u - v)
    let d = b.sub(u, c); // u + (u - v)
    let f = b.finish_height(d);
    let g = optimized(&f);
    assert_eq!(op_count(&g), 2, "{:?}", g.exprs);
    assert_same_values(&f, &g);
}

#[test]
fn non_finite_results_are_not_folded() {
    let mut b = IrBuilder::height();
    let one = b.float(1.0);
    let zero = b.float(0.0);
    let inf = b.div(one, zero);
    let u = b.u();
    let r = b.mul(inf, u);
    let f = b.finish_height(r);
    let g = optimized(&f);
    assert!(g.exprs.iter().all(|e| match e.kind {
        ExprKind::Literal(Literal::Float(x)) => x.is_finite(),
        _ => true,
    }));
    assert_eq!(op_count(&g), 2);
}

#[test]
fn cse_merges_pure_expressions() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let a = b.call(Builtin::Sin, &[u]);
    let u2 = b.u();
    let c = b.call(Builtin::Sin, &[u2]);
    let s1 = b.add(a, v);
    let s2 = b.add(v, c); // commuted
    let l1 = b.binary(B::Lt, u, v);
    let l2 = b.binary(B::Gt, v, u); // the same comparison
    let x = b.select(l1, s1, u);
    let y = b.select(l2, s2, u);
    let r = b.mul(x, y);
    let f = b.finish_height(r);
    let g = optimized(&f);
    // sin, add, lt, select, mul
    assert_eq!(op_count(&g), 5);
    assert_same_values(&f, &g);
}

#[test]
fn loads_separated_by_stores_are_not_merged() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let x = b.local("x", Type::Float);
    b.store(x, u);
    let first = b.load(x);
    let again = b.load(x); // same value: merged
    let two = b.float(2.0);
    let doubled = b.mul(first, two);
    b.store(x, doubled);
    let after = b.load(x); // after a store: distinct
    let counter = b.local("i", Type::Int);
    let start = b.int(0);
    let end = b.int(3);
    b.for_loop(counter, start, end, |b| {
        let inside = b.load(x); // changes every iteration
        let next = b.add(inside, again);
        b.store(x, next);
    });
    let last = b.load(x);
    let s = b.add(first, again);
    let s = b.add(s, after);
    let s = b.add(s, last);
    let f = b.finish_height(s);
    let g = optimized(&f);
    let loads = g
        .exprs
        .iter()
        .filter(|e| matches!(e.kind, ExprKind::Load(_)))
        .count();
    assert_eq!(loads, 4, "{:#?}", g.body);
    assert_same_values(&f, &g);
    // u + u + 2u + (2u + 3u) = 9u
    assert_eq!(value(&g, 1.0, 0.0), vec![9.0]);
}

#[test]
fn if_arms_do_not_leak_into_each_other() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let x = b.local("x", Type::Float);
    b.store(x, u);
    let c = b.binary(B::Lt, u, v);
    b.if_else(
        c,
        |b| {
            let s = b.call(Builtin::Sin, &[u]);
            b.store(x, s);
        },
        |b| {
            // Must not reuse the other arm's sin, nor the pre-if load.
            let s = b.call(Builtin::Sin, &[u]);
            let l = b.load(x);
            let t = b.add(s, l);
            b.store(x, t);
        },
    );
    let after = b.load(x);
    let s = b.call(Builtin::Sin, &[u]);
    let r = b.add(after, s);
    let f = b.finish_height(r);
    let g = optimized(&f);
    assert_same_values(&f, &g);
    let sins = g
        .exprs
        .iter()
        .filter(|e| matches!(e.kind, ExprKind::Builtin(Builtin::Sin, _)))
        .count();
    assert_eq!(sins, 3);
}

#[test]
fn dead_code_is_removed() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let unused = b.local("unused", Type::Float);
    let counter = b.local("i", Type::Int);
    let s = b.call(Builtin::Sin, &[v]);
    b.store(unused, s); // never loaded
    let _dead = b.call(Builtin::Cos, &[u]);
    let c = b.binary(B::Lt, u, v);
    b.if_else(
        c,
        |b| {
            let _ = b.call(Builtin::Exp, &[u]);
        },
        |_| {},
    );
    let start = b.int(0);
    let end = b.int(8);
    b.for_loop(counter, start, end, |b| {
        let _ = b.call(Builtin::Tan, &[u]);
    });
    let r = b.mul(u, u);
    let f = b.finish_height(r);
    let g = optimized(&f);
    assert_eq!(op_count(&g), 1);
    assert!(g.locals.is_empty());
    assert_eq!(g.body.len(), 2, "{:#?}", g.body);
}

#[test]
fn constant_control_flow_is_resolved() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let x = b.local("x", Type::Float);
    b.store(x, u);
    let t = b.boolean(true);
    let f_ = b.boolean(false);
    let c = b.binary(B::Or, f_, t);
    b.if_else(
        c,
        |b| {
            let uu = b.mul(u, u);
            b.store(x, uu);
        },
        |b| {
            let e = b.call(Builtin::Exp, &[u]);
            b.store(x, e);
        },
    );
    let counter = b.local("i", Type::Int);
    let start = b.int(5);
    let end = b.int(2);
    b.for_loop(counter, start, end, |b| {
        let l = b.load(x);
        let l2 = b.add(l, l);
        b.store(x, l2);
    });
    let r = b.load(x);
    let f = b.finish_height(r);
    let g = optimized(&f);
    assert!(
        g.body
            .iter()
            .all(|s| matches!(s, Stmt::Eval(_) | Stmt::Store { .. }))
    );
    assert!(
        !g.exprs
            .iter()
            .any(|e| matches!(e.kind, ExprKind::Builtin(Builtin::Exp, _)))
    );
    assert_same_values(&f, &g);
}

#[test]
fn selects_and_booleans_simplify() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let t = b.boolean(true);
    let c = b.binary(B::Lt, u, v);
    let c2 = b.binary(B::And, c, t);
    let same = b.select(c2, u, u);
    let picked = b.select(c2, same, v);
    let f = b.finish_height(picked);
    let g = optimized(&f);
    // lt, select
    assert_eq!(op_count(&g), 2);
    assert_same_values(&f, &g);
}

#[test]
fn realistic_functions_keep_their_values() {
    for f in [ripples(), value_fbm()] {
        let g = optimized(&f);
        assert!(op_count(&g) <= op_count(&f));
        assert_same_values(&f, &g);
        // A second run finds nothing more to do.
        let h = optimized(&g);
        assert_eq!(h, g);
    }
}

#[test]
fn malformed_functions_are_left_alone() {
    let mut b = IrBuilder::height();
    let u = b.u();
    let s = b.call(Builtin::Sin, &[u]);
    let r = b.add(s, s);
    let mut f = b.finish_height(r);
    f.body.swap(1, 2);
    let before = f.clone();
    assert!(try_optimize(&f).is_err());
    optimize(&mut f);
    assert_eq!(f, before);
    f.result = ExprId(42);
    assert!(try_optimize(&f).is_err());
}
