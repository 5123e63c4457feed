//! Property test: autodiff of random smooth programs, written as `.bump`
//! SOURCE TEXT and compiled by the whole pipeline, agrees with central
//! differences of an independent f64 evaluation of the same expression tree.
//!
//! Each generated program has up to three helper functions `gK(x, y)` (each
//! may call the earlier ones), up to four statements in `height` (a `let`, or
//! a `var` set by an `if` whose condition `u < T` / `v < T` stays at least
//! 0.05 away from the evaluation point), and a result expression. Every
//! operation is smooth where it is used: divisions are by `2 + b*b`, `exp`
//! takes `tanh(a)`, lengths are of vectors with a component >= 1,
//! `smoothstep` sees only `sin(a)` inside (-4, 4), so its edges are never hit.
//!
//! The f64 side is a direct tree walk (no Wrinkle code involved); its
//! derivatives are Richardson-extrapolated central differences. The program
//! runs in f32, so values and derivatives are compared with a tolerance
//! scaled by the magnitude of the numbers involved.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::cell::Cell;
use std::fmt::Write as _;

/// A smooth scalar expression over an environment of named floats.
#[derive(Clone, Debug)]
enum Expr {
    /// The environment entry `index % len` (u, v and earlier lets; or x, y).
    Var(u8),
    Const(f32),
    Add(Box<Expr>, Box<Expr>),
    Sub(Box<Expr>, Box<Expr>),
    Mul(Box<Expr>, Box<Expr>),
    /// `a / (2.0 + b * b)`.
    Div(Box<Expr>, Box<Expr>),
    Sin(Box<Expr>),
    Cos(Box<Expr>),
    /// `exp(tanh(a))`.
    Exp(Box<Expr>),
    /// `dot(vec2(a, b), vec2(c, d))`.
    Dot2(Box<Expr>, Box<Expr>, Box<Expr>, Box<Expr>),
    /// `length(vec2(a, 1.0 + b * b))`.
    Len2(Box<Expr>, Box<Expr>),
    /// `length(vec3(a, b, 1.0 + c * c))`.
    Len3(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `normalize(vec2(a, 1.0 + b * b)).y`.
    Norm2(Box<Expr>, Box<Expr>),
    /// `dot(vec3(a, b, c).zxy, vec3(1.0, 2.0, 3.0))`: a swizzle.
    Swz(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `mix(a, b, t)`.
    Mix(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `smoothstep(-4.0, 4.0, sin(a))`.
    Smooth(Box<Expr>),
    /// `gK(a, b)` for an earlier helper (`a + b` where there is none).
    Call(u8, Box<Expr>, Box<Expr>),
}

#[derive(Clone, Debug)]
enum Statement {
    Let(Expr),
    /// `var t = 0.0; if (v or u) < coordinate + offset { t = a; } else { t = b; }`.
    If {
        on_v: bool,
        offset: f32,
        then: Expr,
        other: Expr,
    },
}

#[derive(Clone, Debug)]
struct Program {
    helpers: Vec<Expr>,
    statements: Vec<Statement>,
    result: Expr,
    u: f32,
    v: f32,
}

fn float_literal(x: f32) -> String {
    let s = format!("{x:?}");
    if x < 0.0 { format!("({s})") } else { s }
}

/// Renders `e` as source; `env` names the environment, `helpers` is how
/// many helper functions may be called.
fn render(e: &Expr, env: &[String], helpers: usize) -> String {
    let r = |e: &Expr| render(e, env, helpers);
    match e {
        Expr::Var(i) => env[usize::from(*i) % env.len()].clone(),
        Expr::Const(c) => float_literal(*c),
        Expr::Add(a, b) => format!("({} + {})", r(a), r(b)),
        Expr::Sub(a, b) => format!("({} - {})", r(a), r(b)),
        Expr::Mul(a, b) => format!("({} * {})", r(a), r(b)),
        Expr::Div(a, b) => format!("({} / (2.0 + {1} * {1}))", r(a), r(b)),
        Expr::Sin(a) => format!("sin({})", r(a)),
        Expr::Cos(a) => format!("cos({})", r(a)),
        Expr::Exp(a) => format!("exp(tanh({}))", r(a)),
        Expr::Dot2(a, b, c, d) => {
            format!("dot(vec2({}, {}), vec2({}, {}))", r(a), r(b), r(c), r(d))
        }
        Expr::Len2(a, b) => format!("length(vec2({}, 1.0 + {1} * {1}))", r(a), r(b)),
        Expr::Len3(a, b, c) => format!("length(vec3({}, {}, 1.0 + {2} * {2}))", r(a), r(b), r(c)),
        Expr::Norm2(a, b) => format!("normalize(vec2({}, 1.0 + {1} * {1})).y", r(a), r(b)),
        Expr::Swz(a, b, c) => format!(
            "dot(vec3({}, {}, {}).zxy, vec3(1.0, 2.0, 3.0))",
            r(a),
            r(b),
            r(c)
        ),
        Expr::Mix(a, b, t) => format!("mix({}, {}, {})", r(a), r(b), r(t)),
        Expr::Smooth(a) => format!("smoothstep(-4.0, 4.0, sin({}))", r(a)),
        Expr::Call(k, a, b) => {
            if helpers == 0 {
                format!("({} + {})", r(a), r(b))
            } else {
                format!("g{}({}, {})", usize::from(*k) % helpers, r(a), r(b))
            }
        }
    }
}

/// The same tree in f64; `funcs` are the helper bodies callable from here.
/// `largest` records the largest magnitude of any intermediate value (how
/// much f32 rounding the program is exposed to).
fn eval(e: &Expr, env: &[f64], funcs: &[Expr], largest: &Cell<f64>) -> f64 {
    let x = eval_node(e, env, funcs, largest);
    largest.set(largest.get().max(x.abs()));
    x
}

fn eval_node(e: &Expr, env: &[f64], funcs: &[Expr], largest: &Cell<f64>) -> f64 {
    let r = |e: &Expr| eval(e, env, funcs, largest);
    let len = |c: &[f64]| c.iter().map(|x| x * x).sum::<f64>().sqrt();
    match e {
        Expr::Var(i) => env[usize::from(*i) % env.len()],
        Expr::Const(c) => f64::from(*c),
        Expr::Add(a, b) => r(a) + r(b),
        Expr::Sub(a, b) => r(a) - r(b),
        Expr::Mul(a, b) => r(a) * r(b),
        Expr::Div(a, b) => {
            let d = r(b);
            r(a) / (2.0 + d * d)
        }
        Expr::Sin(a) => r(a).sin(),
        Expr::Cos(a) => r(a).cos(),
        Expr::Exp(a) => r(a).tanh().exp(),
        Expr::Dot2(a, b, c, d) => r(a) * r(c) + r(b) * r(d),
        Expr::Len2(a, b) => {
            let y = r(b);
            len(&[r(a), 1.0 + y * y])
        }
        Expr::Len3(a, b, c) => {
            let z = r(c);
            len(&[r(a), r(b), 1.0 + z * z])
        }
        Expr::Norm2(a, b) => {
            let y = r(b);
            let p = [r(a), 1.0 + y * y];
            p[1] / len(&p)
        }
        Expr::Swz(a, b, c) => r(c) + 2.0 * r(a) + 3.0 * r(b),
        Expr::Mix(a, b, t) => {
            let a = r(a);
            a + (r(b) - a) * r(t)
        }
        Expr::Smooth(a) => {
            let t = ((r(a).sin() + 4.0) / 8.0).clamp(0.0, 1.0);
            t * t * (3.0 - 2.0 * t)
        }
        Expr::Call(k, a, b) => {
            if funcs.is_empty() {
                r(a) + r(b)
            } else {
                let k = usize::from(*k) % funcs.len();
                let args = [r(a), r(b)];
                eval(&funcs[k], &args, &funcs[..k], largest)
            }
        }
    }
}

impl Program {
    fn source(&self) -> String {
        let mut s = String::new();
        let xy = ["x".to_string(), "y".to_string()];
        for (k, body) in self.helpers.iter().enumerate() {
            writeln!(
                s,
                "fn g{k}(x: float, y: float) -> float {{\n    return {};\n}}",
                render(body, &xy, k)
            )
            .unwrap();
        }
        let helpers = self.helpers.len();
        let mut env = vec!["u".to_string(), "v".to_string()];
        writeln!(s, "fn height(u: float, v: float) -> float {{").unwrap();
        for (k, st) in self.statements.iter().enumerate() {
            let name = format!("t{k}");
            match st {
                Statement::Let(e) => {
                    writeln!(s, "    let {name} = {};", render(e, &env, helpers)).unwrap();
                }
                Statement::If {
                    on_v,
                    offset,
                    then,
                    other,
                } => {
                    let (var, at) = if *on_v { ("v", self.v) } else { ("u", self.u) };
                    let threshold = at + offset;
                    writeln!(s, "    var {name} = 0.0;").unwrap();
                    writeln!(
                        s,
                        "    if {var} < {} {{\n        {name} = {};\n    }} else {{\n        {name} = {};\n    }}",
                        float_literal(threshold),
                        render(then, &env, helpers),
                        render(other, &env, helpers)
                    )
                    .unwrap();
                }
            }
            env.push(name);
        }
        writeln!(s, "    return {};\n}}", render(&self.result, &env, helpers)).unwrap();
        s
    }

    fn eval(&self, u: f64, v: f64) -> f64 {
        self.eval_tracking(u, v, &Cell::new(0.0))
    }

    fn eval_tracking(&self, u: f64, v: f64, largest: &Cell<f64>) -> f64 {
        let mut env = vec![u, v];
        for st in &self.statements {
            let x = match st {
                Statement::Let(e) => eval(e, &env, &self.helpers, largest),
                Statement::If {
                    on_v,
                    offset,
                    then,
                    other,
                } => {
                    let at = if *on_v { self.v } else { self.u };
                    let threshold = f64::from(at + offset);
                    let coordinate = if *on_v { v } else { u };
                    if coordinate < threshold {
                        eval(then, &env, &self.helpers, largest)
                    } else {
                        eval(other, &env, &self.helpers, largest)
                    }
                }
            };
            env.push(x);
        }
        eval(&self.result, &env, &self.helpers, largest)
    }

    /// Richardson-extrapolated central difference along u or v.
    fn derivative(&self, along_u: bool) -> f64 {
        let (u, v) = (f64::from(self.u), f64::from(self.v));
        let at = |t: f64| {
            if along_u {
                self.eval(u + t, v)
            } else {
                self.eval(u, v + t)
            }
        };
        let central = |h: f64| (at(h) - at(-h)) / (2.0 * h);
        let h = 1e-4;
        (4.0 * central(h / 2.0) - central(h)) / 3.0
    }
}

fn expr_strategy() -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        3 => any::<u8>().prop_map(Expr::Var),
        1 => (-2.0f32..2.0).prop_map(|c| Expr::Const((c * 64.0).round() / 64.0)),
    ];
    leaf.prop_recursive(4, 24, 4, |inner| {
        let b = move || inner.clone().prop_map(Box::new);
        prop_oneof![
            (b(), b()).prop_map(|(a, c)| Expr::Add(a, c)),
            (b(), b()).prop_map(|(a, c)| Expr::Sub(a, c)),
            (b(), b()).prop_map(|(a, c)| Expr::Mul(a, c)),
            (b(), b()).prop_map(|(a, c)| Expr::Div(a, c)),
            b().prop_map(Expr::Sin),
            b().prop_map(Expr::Cos),
            b().prop_map(Expr::Exp),
            (b(), b(), b(), b()).prop_map(|(a, c, d, e)| Expr::Dot2(a, c, d, e)),
            (b(), b()).prop_map(|(a, c)| Expr::Len2(a, c)),
            (b(), b(), b()).prop_map(|(a, c, d)| Expr::Len3(a, c, d)),
            (b(), b()).prop_map(|(a, c)| Expr::Norm2(a, c)),
            (b(), b(), b()).prop_map(|(a, c, d)| Expr::Swz(a, c, d)),
            (b(), b(), b()).prop_map(|(a, c, d)| Expr::Mix(a, c, d)),
            b().prop_map(Expr::Smooth),
            (any::<u8>(), b(), b()).prop_map(|(k, a, c)| Expr::Call(k, a, c)),
        ]
    })
}

fn statement_strategy() -> impl Strategy<Value = Statement> {
    prop_oneof![
        expr_strategy().prop_map(Statement::Let),
        (
            any::<bool>(),
            0.05f32..0.6,
            any::<bool>(),
            expr_strategy(),
            expr_strategy()
        )
            .prop_map(|(on_v, offset, below, then, other)| Statement::If {
                on_v,
                offset: if below { -offset } else { offset },
                then,
                other,
            }),
    ]
}

fn program_strategy() -> impl Strategy<Value = Program> {
    (
        prop::collection::vec(expr_strategy(), 0..=3),
        prop::collection::vec(statement_strategy(), 0..=4),
        expr_strategy(),
        -1.0f32..1.0,
        -1.0f32..1.0,
    )
        .prop_map(|(helpers, statements, result, u, v)| Program {
            helpers,
            statements,
            result,
            u,
            v,
        })
}

/// The largest intermediate magnitude a compared program may reach.
const MAX_INTERMEDIATE: f64 = 64.0;

/// f32 rounding grows with the size of the numbers involved: compare with a
/// tolerance relative to `1 + |expected| + |scale|`. 2e-4 leaves room for
/// the ill-conditioned cases random nesting produces (e.g. `sin` of a large
/// argument near its extremum: 6e-5 was seen), while an error of 1e-3 in any
/// one operation is caught.
fn close(expected: f64, got: f64, scale: f64) -> bool {
    (expected - got).abs() <= 2e-4 * (1.0 + expected.abs() + scale.abs())
}

fn check(p: &Program) -> Result<(), TestCaseError> {
    let source = p.source();
    let compiled = wrinkle_compiler::compile(&source, "generated.bump")
        .map_err(|e| TestCaseError::fail(format!("does not compile:\n{}\n{source}", e.render())))?;
    let params = wrinkle_compiler::ir::ParamValues::defaults(&compiled.module);
    let [f, fu, fv] = wrinkle_compiler::eval_grad(&compiled.module, &params, p.u, p.v)
        .map_err(|e| TestCaseError::fail(format!("eval failed: {e}\n{source}")))?
        .map(f64::from);
    let largest = Cell::new(0.0);
    let want = p.eval_tracking(f64::from(p.u), f64::from(p.v), &largest);
    let (want_u, want_v) = (p.derivative(true), p.derivative(false));
    prop_assume!(want.is_finite() && want_u.is_finite() && want_v.is_finite());
    // Intermediates beyond this make f32 itself the error (`cos(1076)` is
    // off by 1e-4 in f32): such programs test rounding, not autodiff.
    prop_assume!(largest.get() <= MAX_INTERMEDIATE);
    let context = || {
        format!(
            "at ({}, {}): got ({f}, {fu}, {fv}), f64 ({want}, {want_u}, {want_v})\n{source}",
            p.u, p.v
        )
    };
    prop_assert!(close(want, f, 0.0), "F differs {}", context());
    prop_assert!(close(want_u, fu, want), "F_u differs {}", context());
    prop_assert!(close(want_v, fv, want), "F_v differs {}", context());
    Ok(())
}

/// 256 cases (`PROPTEST_CASES` overrides) from a fixed seed, so a run is
/// reproducible; `PROPTEST_RNG_SEED` picks another seed.
fn config() -> ProptestConfig {
    let mut config = ProptestConfig::default();
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        config.rng_seed = RngSeed::Fixed(0x5eed_b0b5);
    }
    config
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn autodiff_matches_f64_central_differences(p in program_strategy()) {
        check(&p)?;
    }
}

#[test]
fn generated_source_compiles_and_mirrors_its_tree() {
    // A fixed program: the renderer and the f64 walker agree with a hand
    // computation, so the property above tests Wrinkle, not the harness.
    let p = Program {
        helpers: vec![Expr::Mul(Box::new(Expr::Var(0)), Box::new(Expr::Var(1)))],
        statements: vec![
            Statement::Let(Expr::Call(
                0,
                Box::new(Expr::Var(0)),
                Box::new(Expr::Const(3.0)),
            )),
            Statement::If {
                on_v: true,
                offset: 0.25,
                then: Expr::Sin(Box::new(Expr::Var(1))),
                other: Expr::Const(-1.0),
            },
        ],
        result: Expr::Add(Box::new(Expr::Var(2)), Box::new(Expr::Var(3))),
        u: 0.5,
        v: 0.25,
    };
    // t0 = 3u, t1 = sin(v) (v < 0.5): F = 3u + sin(v).
    let want = 1.5 + 0.25f64.sin();
    assert!((p.eval(0.5, 0.25) - want).abs() < 1e-12);
    assert!((p.derivative(true) - 3.0).abs() < 1e-8);
    assert!((p.derivative(false) - 0.25f64.cos()).abs() < 1e-8);
    check(&p).unwrap();
}
