//! Verifier tests: a valid function passes; each rule has a failing case.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use super::*;
use crate::ir::build::FnBuilder;
use crate::ir::{ConstValue, Literal, Span};

/// Uses every expression kind and statement form, validly.
fn valid_function() -> Function {
    let mut fb = FnBuilder::entry("height", Type::Float);
    let acc = fb.local("acc", Type::Float);
    let i = fb.local("i", Type::Int);
    let u = fb.arg(0);
    let v = fb.arg(1);
    let freq = fb.push(ExprKind::Param(0), Type::Float);
    let p = fb.compose(&[u, v]);
    let half = fb.float(0.5);
    let halves = fb.push(ExprKind::Splat(half), Type::Vec2);
    let d = fb.binary(BinaryOp::Sub, p, halves);
    let len = fb.builtin(Builtin::Length, &[d], Type::Float);
    fb.named(len, "d");
    let yx = fb.push(ExprKind::Swizzle(p, vec![1, 0]), Type::Vec2);
    let y = fb.push(ExprKind::Extract(yx, 0), Type::Float);
    let s = fb.binary(BinaryOp::Mul, len, freq);
    let w = fb.builtin(Builtin::Sin, &[s], Type::Float);
    fb.store(acc, w);
    let zero = fb.int(0);
    let four = fb.int(4);
    fb.for_loop(i, zero, four, |fb| {
        let iv = fb.load(i);
        let fi = fb.push(ExprKind::Convert(iv), Type::Float);
        let a = fb.load(acc);
        let sum = fb.binary(BinaryOp::Add, a, fi);
        fb.store(acc, sum);
    });
    let c = fb.binary(BinaryOp::Lt, y, half);
    let t = fb.boolean(true);
    let both = fb.binary(BinaryOp::And, c, t);
    let not = fb.unary(UnaryOp::Not, both);
    fb.if_else(
        not,
        |fb| {
            let a = fb.load(acc);
            let n = fb.unary(UnaryOp::Neg, a);
            fb.store(acc, n);
        },
        |fb| {
            let a = fb.load(acc);
            let m = fb.builtin(Builtin::Min, &[a, y], Type::Float);
            fb.store(acc, m);
        },
    );
    let a = fb.load(acc);
    let sel = fb.push(
        ExprKind::Select {
            cond: c,
            accept: a,
            reject: y,
        },
        Type::Float,
    );
    let k = fb.int(-3);
    let ka = fb.builtin(Builtin::Abs, &[k], Type::Int);
    let kf = fb.push(ExprKind::Convert(ka), Type::Float);
    let r = fb.binary(BinaryOp::Add, sel, kf);
    fb.finish(r)
}

fn constant_function(name: &str, ty: Type) -> Function {
    let mut fb = FnBuilder::entry(name, ty);
    let x = fb.float(1.0);
    let r = if ty == Type::Float {
        x
    } else {
        fb.push(ExprKind::Splat(x), ty)
    };
    fb.finish(r)
}

fn valid_module() -> Module {
    Module {
        params: vec![Param {
            name: "freq".into(),
            ty: Type::Float,
            default: ConstValue::Float(vec![40.0]),
            range: Some((1.0, 200.0)),
            span: Span::default(),
        }],
        height: valid_function(),
        height_grad: constant_function("height_grad", Type::Vec3),
        albedo: Some(constant_function("albedo", Type::Vec3)),
    }
}

#[test]
fn valid_function_and_module_pass() {
    validate_function(&valid_function()).unwrap();
    validate_module(&valid_module()).unwrap();
    let mut m = valid_module();
    m.albedo = None;
    validate_module(&m).unwrap();
}

#[track_caller]
fn fails(f: &Function, rule: Rule, subject: Subject) {
    let err = validate_function(f).expect_err("should be rejected");
    assert_eq!((err.rule, err.subject), (rule, subject), "{err}");
    assert_eq!(err.function.as_deref(), Some(f.name.as_str()));
    assert!(!err.to_string().is_empty());
}

#[track_caller]
fn module_fails(m: &Module, rule: Rule) {
    let err = validate_module(m).expect_err("should be rejected");
    assert_eq!(err.rule, rule, "{err}");
}

/// A function `f(u, v) -> ty` whose result is built by `build` after `u` and `v`.
fn with(ty: Type, build: impl FnOnce(&mut FnBuilder, ExprId, ExprId) -> ExprId) -> Function {
    let mut fb = FnBuilder::entry("f", ty);
    let u = fb.arg(0);
    let v = fb.arg(1);
    let r = build(&mut fb, u, v);
    fb.finish(r)
}

fn bad_expr(
    ty: Type,
    kind: impl FnOnce(&mut FnBuilder, ExprId, ExprId) -> (ExprKind, Type),
) -> Function {
    with(ty, |fb, u, v| {
        let (kind, t) = kind(fb, u, v);
        fb.push(kind, t)
    })
}

/// The id the `bad_expr` expression gets after `pre` extra pushes.
fn last(f: &Function) -> Subject {
    Subject::Expr(ExprId(f.exprs.len() as u32 - 1))
}

#[test]
fn ids_must_be_in_range() {
    let f = bad_expr(Type::Float, |_, u, _| {
        (ExprKind::Binary(BinaryOp::Add, u, ExprId(99)), Type::Float)
    });
    fails(&f, Rule::IdInRange, last(&f));

    let f = bad_expr(Type::Float, |_, _, _| (ExprKind::Arg(2), Type::Float));
    fails(&f, Rule::IdInRange, last(&f));

    let f = bad_expr(Type::Float, |_, _, _| {
        (ExprKind::Load(LocalId(0)), Type::Float)
    });
    fails(&f, Rule::IdInRange, Subject::Local(LocalId(0)));

    let mut f = with(Type::Float, |_, u, _| u);
    f.body.push(Stmt::Eval(ExprId(50)));
    fails(&f, Rule::IdInRange, Subject::Expr(ExprId(50)));

    let mut f = with(Type::Float, |_, u, _| u);
    f.body.push(Stmt::Store {
        local: LocalId(3),
        value: ExprId(0),
    });
    fails(&f, Rule::IdInRange, Subject::Local(LocalId(3)));

    let mut f = with(Type::Float, |_, u, _| u);
    f.result = ExprId(7);
    fails(&f, Rule::IdInRange, Subject::Result);

    let mut m = valid_module();
    let mut fb = FnBuilder::entry("albedo", Type::Vec3);
    let p = fb.push(ExprKind::Param(5), Type::Float);
    let r = fb.push(ExprKind::Splat(p), Type::Vec3);
    m.albedo = Some(fb.finish(r));
    module_fails(&m, Rule::IdInRange);
}

#[test]
fn every_expression_is_evaluated_exactly_once() {
    let mut f = with(Type::Float, |_, u, _| u);
    f.body.push(Stmt::Eval(ExprId(0)));
    fails(&f, Rule::EvaluatedOnce, Subject::Expr(ExprId(0)));

    // Twice in different blocks counts too.
    let mut f = with(Type::Float, |fb, u, _| {
        let t = fb.boolean(true);
        fb.if_else(t, |fb| fb.stmt(Stmt::Eval(u)), |_| {});
        u
    });
    fails(&f, Rule::EvaluatedOnce, Subject::Expr(ExprId(0)));
    f.body.clear();
    fails(&f, Rule::Result, Subject::Result);

    let f = with(Type::Float, |fb, u, _| {
        fb.expr_only(ExprKind::Literal(Literal::Float(1.0)), Type::Float);
        u
    });
    fails(&f, Rule::Evaluated, Subject::Expr(ExprId(2)));
}

#[test]
fn operands_are_evaluated_before_use() {
    let f = with(Type::Float, |fb, u, _| {
        let later = fb.expr_only(ExprKind::Literal(Literal::Float(1.0)), Type::Float);
        let sum = fb.binary(BinaryOp::Add, u, later);
        fb.stmt(Stmt::Eval(later));
        sum
    });
    fails(&f, Rule::OperandBeforeUse, Subject::Expr(ExprId(3)));

    // An expression cannot use itself.
    let f = with(Type::Float, |fb, u, _| {
        let id = ExprId(2);
        let me = fb.push(ExprKind::Binary(BinaryOp::Add, u, id), Type::Float);
        assert_eq!(me, id);
        me
    });
    fails(&f, Rule::OperandBeforeUse, Subject::Expr(ExprId(2)));

    // Store and `if` operands too.
    let f = with(Type::Float, |fb, u, _| {
        let x = fb.local("x", Type::Float);
        fb.store(x, ExprId(3));
        fb.float(2.0);
        fb.float(3.0);
        u
    });
    fails(&f, Rule::OperandBeforeUse, Subject::Local(LocalId(0)));
}

#[test]
fn values_from_ended_blocks_are_not_visible() {
    let f = with(Type::Float, |fb, u, _| {
        let t = fb.boolean(true);
        let mut inner = ExprId(0);
        fb.if_else(t, |fb| inner = fb.float(1.0), |_| {});
        fb.binary(BinaryOp::Add, u, inner)
    });
    fails(&f, Rule::OperandVisible, Subject::Expr(ExprId(4)));

    // A value from the `then` arm is not visible in the `else` arm.
    let f = with(Type::Float, |fb, u, _| {
        let t = fb.boolean(true);
        let inner = ExprId(3);
        fb.if_else(
            t,
            |fb| assert_eq!(fb.float(1.0), inner),
            |fb| {
                fb.binary(BinaryOp::Add, u, inner);
            },
        );
        u
    });
    fails(&f, Rule::OperandVisible, Subject::Expr(ExprId(4)));

    let f = with(Type::Float, |fb, u, _| {
        let i = fb.local("i", Type::Int);
        let a = fb.int(0);
        let b = fb.int(2);
        let mut inner = ExprId(0);
        fb.for_loop(i, a, b, |fb| inner = fb.float(1.0));
        fb.binary(BinaryOp::Add, u, inner)
    });
    fails(&f, Rule::OperandVisible, Subject::Expr(ExprId(5)));

    // The result must be visible at the end of the top-level body.
    let f = with(Type::Float, |fb, _, _| {
        let t = fb.boolean(true);
        let mut inner = ExprId(0);
        fb.if_else(t, |fb| inner = fb.float(1.0), |_| {});
        inner
    });
    fails(&f, Rule::Result, Subject::Result);

    // But enclosing-block values are visible inside nested blocks.
    let f = with(Type::Float, |fb, u, v| {
        let t = fb.boolean(true);
        fb.if_else(
            t,
            |fb| {
                fb.if_else(
                    t,
                    |fb| {
                        fb.binary(BinaryOp::Add, u, v);
                    },
                    |_| {},
                )
            },
            |_| {},
        );
        u
    });
    validate_function(&f).unwrap();
}

#[test]
fn typing_rules() {
    use Type::{Bool, Float, Int, Vec2, Vec3, Vec4};
    type Case = Box<dyn Fn(&mut FnBuilder, ExprId, ExprId) -> (ExprKind, Type)>;
    let int = |fb: &mut FnBuilder| fb.int(1);
    let vec2 = |fb: &mut FnBuilder, u, v| fb.compose(&[u, v]);
    let cases: Vec<(&str, Case)> = vec![
        (
            "literal type",
            Box::new(|_, _, _| (ExprKind::Literal(Literal::Int(1)), Float)),
        ),
        ("arg type", Box::new(|_, _, _| (ExprKind::Arg(0), Int))),
        (
            "neg of bool",
            Box::new(|fb, _, _| (ExprKind::Unary(UnaryOp::Neg, fb.boolean(true)), Bool)),
        ),
        (
            "neg result type",
            Box::new(|_, u, _| (ExprKind::Unary(UnaryOp::Neg, u), Int)),
        ),
        (
            "not of float",
            Box::new(|_, u, _| (ExprKind::Unary(UnaryOp::Not, u), Bool)),
        ),
        (
            "binary operands differ",
            Box::new(move |fb, u, v| (ExprKind::Binary(BinaryOp::Add, u, vec2(fb, u, v)), Float)),
        ),
        (
            "comparison of vectors",
            Box::new(move |fb, u, v| {
                let p = vec2(fb, u, v);
                (ExprKind::Binary(BinaryOp::Lt, p, p), Bool)
            }),
        ),
        (
            "comparison not bool",
            Box::new(|_, u, v| (ExprKind::Binary(BinaryOp::Lt, u, v), Float)),
        ),
        (
            "ordering of bools",
            Box::new(|fb, _, _| {
                let t = fb.boolean(true);
                (ExprKind::Binary(BinaryOp::Lt, t, t), Bool)
            }),
        ),
        (
            "and of floats",
            Box::new(|_, u, v| (ExprKind::Binary(BinaryOp::And, u, v), Bool)),
        ),
        (
            "arithmetic on bool",
            Box::new(|fb, _, _| {
                let t = fb.boolean(true);
                (ExprKind::Binary(BinaryOp::Add, t, t), Bool)
            }),
        ),
        (
            "arithmetic result type",
            Box::new(|_, u, v| (ExprKind::Binary(BinaryOp::Mul, u, v), Vec2)),
        ),
        (
            "select cond not bool",
            Box::new(|_, u, v| {
                (
                    ExprKind::Select {
                        cond: u,
                        accept: u,
                        reject: v,
                    },
                    Float,
                )
            }),
        ),
        (
            "select arms differ",
            Box::new(move |fb, u, v| {
                let c = fb.binary(BinaryOp::Lt, u, v);
                let p = vec2(fb, u, v);
                (
                    ExprKind::Select {
                        cond: c,
                        accept: u,
                        reject: p,
                    },
                    Float,
                )
            }),
        ),
        (
            "splat of int",
            Box::new(move |fb, _, _| (ExprKind::Splat(int(fb)), Vec2)),
        ),
        (
            "splat to float",
            Box::new(|_, u, _| (ExprKind::Splat(u), Float)),
        ),
        (
            "compose count",
            Box::new(|_, u, v| (ExprKind::Compose(vec![u, v]), Vec3)),
        ),
        (
            "compose to float",
            Box::new(|_, u, _| (ExprKind::Compose(vec![u]), Float)),
        ),
        (
            "compose of a vector",
            Box::new(move |fb, u, v| (ExprKind::Compose(vec![vec2(fb, u, v), u]), Vec3)),
        ),
        (
            "compose of an int",
            Box::new(move |fb, u, _| (ExprKind::Compose(vec![int(fb), u]), Vec2)),
        ),
        (
            "extract out of range",
            Box::new(move |fb, u, v| (ExprKind::Extract(vec2(fb, u, v), 2), Float)),
        ),
        (
            "extract of scalar",
            Box::new(|_, u, _| (ExprKind::Extract(u, 0), Float)),
        ),
        (
            "swizzle of one",
            Box::new(move |fb, u, v| (ExprKind::Swizzle(vec2(fb, u, v), vec![0]), Float)),
        ),
        (
            "swizzle of five",
            Box::new(move |fb, u, v| (ExprKind::Swizzle(vec2(fb, u, v), vec![0; 5]), Vec4)),
        ),
        (
            "swizzle index",
            Box::new(move |fb, u, v| (ExprKind::Swizzle(vec2(fb, u, v), vec![0, 2]), Vec2)),
        ),
        (
            "swizzle result type",
            Box::new(move |fb, u, v| (ExprKind::Swizzle(vec2(fb, u, v), vec![0, 1]), Vec3)),
        ),
        (
            "convert vector",
            Box::new(move |fb, u, v| (ExprKind::Convert(vec2(fb, u, v)), Int)),
        ),
        (
            "convert to bool",
            Box::new(|_, u, _| (ExprKind::Convert(u), Bool)),
        ),
        (
            "builtin arity",
            Box::new(|_, u, _| (ExprKind::Builtin(Builtin::Min, vec![u]), Float)),
        ),
        (
            "sin of int",
            Box::new(move |fb, _, _| (ExprKind::Builtin(Builtin::Sin, vec![int(fb)]), Int)),
        ),
        (
            "builtin operands differ",
            Box::new(move |fb, u, v| {
                (
                    ExprKind::Builtin(Builtin::Max, vec![u, vec2(fb, u, v)]),
                    Float,
                )
            }),
        ),
        (
            "builtin result type",
            Box::new(|_, u, _| (ExprKind::Builtin(Builtin::Sqrt, vec![u]), Vec2)),
        ),
        (
            "dot result type",
            Box::new(move |fb, u, v| {
                let p = vec2(fb, u, v);
                (ExprKind::Builtin(Builtin::Dot, vec![p, p]), Vec2)
            }),
        ),
        (
            "cross of vec2",
            Box::new(move |fb, u, v| {
                let p = vec2(fb, u, v);
                (ExprKind::Builtin(Builtin::Cross, vec![p, p]), Vec2)
            }),
        ),
        (
            "hash of vec4",
            Box::new(|fb, u, v| {
                (
                    ExprKind::Builtin(Builtin::Hash, vec![fb.compose(&[u, v, u, v])]),
                    Float,
                )
            }),
        ),
        (
            "hash2 result type",
            Box::new(|_, u, _| (ExprKind::Builtin(Builtin::Hash2, vec![u]), Float)),
        ),
        (
            "mix of ints",
            Box::new(move |fb, _, _| {
                let i = int(fb);
                (ExprKind::Builtin(Builtin::Mix, vec![i, i, i]), Int)
            }),
        ),
    ];
    for (what, case) in cases {
        let f = bad_expr(Float, |fb, u, v| case(fb, u, v));
        let err = validate_function(&f).expect_err(what);
        assert_eq!(err.rule, Rule::Typing, "{what}: {err}");
        assert_eq!(err.subject, last(&f), "{what}: {err}");
    }
}

#[test]
fn statement_typing_rules() {
    // Load typed unlike its local.
    let f = with(Type::Float, |fb, u, _| {
        let x = fb.local("x", Type::Int);
        fb.push(ExprKind::Load(x), Type::Float);
        u
    });
    fails(&f, Rule::Typing, Subject::Expr(ExprId(2)));

    // Store of a float into an int local.
    let f = with(Type::Float, |fb, u, _| {
        let x = fb.local("x", Type::Int);
        fb.store(x, u);
        u
    });
    fails(&f, Rule::Typing, Subject::Local(LocalId(0)));

    // A float loop counter.
    let f = with(Type::Float, |fb, u, _| {
        let i = fb.local("i", Type::Float);
        let a = fb.int(0);
        let b = fb.int(2);
        fb.for_loop(i, a, b, |_| {});
        u
    });
    fails(&f, Rule::Typing, Subject::Local(LocalId(0)));

    // A float loop bound.
    let f = with(Type::Float, |fb, u, v| {
        let i = fb.local("i", Type::Int);
        let a = fb.int(0);
        fb.for_loop(i, a, v, |_| {});
        u
    });
    fails(&f, Rule::Typing, Subject::Expr(ExprId(1)));

    // A loop bound evaluated later.
    let f = with(Type::Float, |fb, u, _| {
        let i = fb.local("i", Type::Int);
        let a = fb.int(0);
        fb.for_loop(i, a, ExprId(3), |_| {});
        fb.int(5);
        u
    });
    fails(&f, Rule::OperandBeforeUse, Subject::Local(LocalId(0)));

    // A float `if` condition.
    let f = with(Type::Float, |fb, u, _| {
        fb.if_else(u, |_| {}, |_| {});
        u
    });
    fails(&f, Rule::Typing, Subject::Expr(ExprId(0)));
}

#[test]
fn result_type_must_match() {
    let f = with(Type::Vec3, |_, u, _| u);
    fails(&f, Rule::Result, Subject::Result);
}

#[test]
fn module_rules() {
    let mut m = valid_module();
    m.height = constant_function("height", Type::Vec3);
    module_fails(&m, Rule::Signature);

    let mut m = valid_module();
    m.height_grad = constant_function("height_grad", Type::Float);
    module_fails(&m, Rule::Signature);

    let mut m = valid_module();
    m.albedo = Some(constant_function("albedo", Type::Float));
    module_fails(&m, Rule::Signature);

    let mut m = valid_module();
    m.height.args.pop();
    module_fails(&m, Rule::Signature);

    // Param default of another type / width.
    let mut m = valid_module();
    m.params[0].default = ConstValue::Float(vec![1.0, 2.0]);
    let err = validate_module(&m).unwrap_err();
    assert_eq!(
        (err.rule, err.subject, err.function),
        (Rule::Signature, Subject::Param(0), None)
    );
    m.params[0].default = ConstValue::Int(4);
    module_fails(&m, Rule::Signature);

    // A param read at a type other than its own: fine alone, not in the module.
    let mut m = valid_module();
    m.params[0].ty = Type::Int;
    m.params[0].default = ConstValue::Int(40);
    validate_function(&m.height).unwrap();
    let err = validate_module(&m).unwrap_err();
    assert_eq!(err.rule, Rule::Typing, "{err}");
    assert_eq!(err.function.as_deref(), Some("height"));
}

#[test]
fn deep_nesting_does_not_overflow_the_stack() {
    let mut fb = FnBuilder::new("f", &[], Type::Bool);
    let t = fb.boolean(true);
    let mut body: Vec<Stmt> = vec![];
    for _ in 0..100_000 {
        body = vec![Stmt::If {
            cond: t,
            accept: body,
            reject: vec![],
            span: Span::default(),
        }];
    }
    fb.stmt(body.remove(0));
    let f = fb.finish(t);
    validate_function(&f).unwrap();
    std::mem::forget(f);
}
