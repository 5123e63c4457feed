//! A proptest generator of random well-typed `.bump` programs that uses every
//! construct of the language: all builtins and the prelude's noise, vectors,
//! constructors and swizzles, ints and bools, `?:`, `if`/`else`, `for` loops
//! with runtime bounds, `var` assignment (whole and per component), consts,
//! params with ranges, user functions with overloads, early returns and an
//! optional `albedo`.
//!
//! The tree is typed when it is generated; names are resolved when it is
//! rendered: a `Var(ty, k)` becomes the `k % n`-th visible name of type `ty`
//! (a literal when there is none), so every subtree shrinks to something
//! that still type-checks. `tests/autodiff_props.rs` keeps its own smaller,
//! smooth-only generator because it needs an f64 mirror of every node; this
//! one has no mirror: the interpreter is the oracle and the other back ends
//! are compared with it (`tests/differential.rs`).

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use proptest::strategy::Union;
use std::fmt::Write as _;

/// The language's types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Ty {
    F,
    I,
    B,
    V2,
    V3,
    V4,
}

impl Ty {
    pub const ALL: [Ty; 6] = [Ty::F, Ty::I, Ty::B, Ty::V2, Ty::V3, Ty::V4];
    const FLOATS: [Ty; 4] = [Ty::F, Ty::V2, Ty::V3, Ty::V4];
    const VECTORS: [Ty; 3] = [Ty::V2, Ty::V3, Ty::V4];

    pub fn name(self) -> &'static str {
        match self {
            Ty::F => "float",
            Ty::I => "int",
            Ty::B => "bool",
            Ty::V2 => "vec2",
            Ty::V3 => "vec3",
            Ty::V4 => "vec4",
        }
    }

    pub fn width(self) -> usize {
        match self {
            Ty::V2 => 2,
            Ty::V3 => 3,
            Ty::V4 => 4,
            _ => 1,
        }
    }

    fn float_of_width(width: usize) -> Ty {
        match width {
            2 => Ty::V2,
            3 => Ty::V3,
            4 => Ty::V4,
            _ => Ty::F,
        }
    }

    fn index(self) -> usize {
        Ty::ALL.iter().position(|&t| t == self).unwrap()
    }
}

/// An expression; its type is fixed by where the generator put it.
#[derive(Clone, Debug)]
pub enum E {
    /// The `k % n`-th visible name of this type.
    Var(Ty, u8),
    F(f32),
    I(i32),
    B(bool),
    Neg(Box<E>),
    Not(Box<E>),
    /// `(a OP b)`: arithmetic, logic, or a comparison.
    Bin(&'static str, Box<E>, Box<E>),
    Select(Box<E>, Box<E>, Box<E>),
    /// Signature `sig` of the catalog the tree was generated with.
    Call(usize, Vec<E>),
    Ctor(Ty, Vec<E>),
    /// Components (each `% width` of `from`), `.rgba` instead of `.xyzw`.
    Swizzle(Ty, Vec<u8>, bool, Box<E>),
    /// `float(x)` or `int(x)`.
    Convert(Ty, Box<E>),
}

/// A statement. Names are made when rendering.
#[derive(Clone, Debug)]
pub enum S {
    Let(Ty, bool, E),
    Var(Ty, E),
    /// `m OP e` on the `k`-th visible `var` of this type (a new `var` when none).
    Assign(Ty, u8, &'static str, E),
    /// `m.c OP e` on the `k`-th visible vector `var` of this width.
    AssignComponent(Ty, u8, u8, &'static str, E),
    If(E, Vec<S>, Vec<S>),
    For(E, E, Vec<S>),
    /// Ends the enclosing block (statements after it are not rendered).
    Return(E),
}

/// A callable: builtin, prelude function or user helper, as a template with
/// `{0}`, `{1}`, … for the arguments.
#[derive(Clone, Debug)]
pub struct Sig {
    pub template: String,
    pub params: Vec<Ty>,
    pub ret: Ty,
    /// How often the generator picks it relative to plain builtins.
    pub weight: u32,
}

fn sig(template: impl Into<String>, params: &[Ty], ret: Ty) -> Sig {
    Sig {
        template: template.into(),
        params: params.to_vec(),
        ret,
        weight: 2,
    }
}

/// Every builtin, in every overload, plus the prelude's noise (octave counts
/// are runtime ints clamped to a small range so evaluation stays cheap).
pub fn builtin_catalog() -> Vec<Sig> {
    let mut out = Vec::new();
    let unary = [
        "floor",
        "ceil",
        "round",
        "trunc",
        "fract",
        "saturate",
        "sqrt",
        "inversesqrt",
        "exp",
        "exp2",
        "log",
        "log2",
        "sin",
        "cos",
        "tan",
        "asin",
        "acos",
        "atan",
        "sinh",
        "cosh",
        "tanh",
        "radians",
        "degrees",
    ];
    for t in Ty::FLOATS {
        for name in unary {
            out.push(sig(format!("{name}({{0}})"), &[t], t));
        }
        for name in ["abs", "sign"] {
            out.push(sig(format!("{name}({{0}})"), &[t], t));
        }
        for name in ["min", "max", "mod", "step", "pow", "atan2"] {
            out.push(sig(format!("{name}({{0}}, {{1}})"), &[t, t], t));
        }
        for name in ["clamp", "mix", "smoothstep", "fma"] {
            out.push(sig(format!("{name}({{0}}, {{1}}, {{2}})"), &[t, t, t], t));
        }
        out.push(sig("dot({0}, {1})", &[t, t], Ty::F));
        out.push(sig("length({0})", &[t], Ty::F));
        out.push(sig("distance({0}, {1})", &[t, t], Ty::F));
        out.push(sig("normalize({0})", &[t], t));
    }
    for t in Ty::VECTORS {
        // A scalar standing for a vector argument (splatted).
        out.push(sig("mix({0}, {1}, {2})", &[t, t, Ty::F], t));
        out.push(sig("clamp({0}, {1}, {2})", &[t, Ty::F, Ty::F], t));
        out.push(sig("step({0}, {1})", &[Ty::F, t], t));
        out.push(sig("pow({0}, {1})", &[t, Ty::F], t));
        out.push(sig("smoothstep({0}, {1}, {2})", &[Ty::F, Ty::F, t], t));
    }
    for name in ["abs", "sign"] {
        out.push(sig(format!("{name}({{0}})"), &[Ty::I], Ty::I));
    }
    for name in ["min", "max", "mod"] {
        out.push(sig(format!("{name}({{0}}, {{1}})"), &[Ty::I, Ty::I], Ty::I));
    }
    out.push(sig("clamp({0}, {1}, {2})", &[Ty::I, Ty::I, Ty::I], Ty::I));
    out.push(sig("cross({0}, {1})", &[Ty::V3, Ty::V3], Ty::V3));
    for t in [Ty::F, Ty::V2, Ty::V3] {
        out.push(sig("hash({0})", &[t], Ty::F));
        out.push(sig("hash2({0})", &[t], Ty::V2));
        out.push(sig("hash3({0})", &[t], Ty::V3));
    }
    let mut prelude = Vec::new();
    for t in [Ty::V2, Ty::V3] {
        prelude.push(sig("perlin({0})", &[t], Ty::F));
        prelude.push(sig("perlin({0}, floor({1}) + 1.0)", &[t, t], Ty::F));
        prelude.push(sig("simplex({0})", &[t], Ty::F));
        prelude.push(sig("value_noise({0})", &[t], Ty::F));
        prelude.push(sig("worley({0})", &[t], Ty::V2));
        prelude.push(sig("fbm({0}, clamp({1}, 0, 3))", &[t, Ty::I], Ty::F));
        prelude.push(sig("ridged({0}, clamp({1}, 0, 2))", &[t, Ty::I], Ty::F));
        prelude.push(sig("turbulence({0}, clamp({1}, 0, 2))", &[t, Ty::I], Ty::F));
    }
    prelude.push(sig(
        "fbm({0}, clamp({1}, 0, 2), {2}, {3})",
        &[Ty::V2, Ty::I, Ty::F, Ty::F],
        Ty::F,
    ));
    for mut s in prelude {
        s.weight = 1;
        out.push(s);
    }
    out
}

/// A user function: `fn NAME(a0: T0, …) -> R { body; return result; }`.
#[derive(Clone, Debug)]
pub struct Helper {
    pub params: Vec<Ty>,
    pub ret: Ty,
    pub body: Vec<S>,
    pub result: E,
}

/// A param: type, default components, optional range.
#[derive(Clone, Debug)]
pub struct ParamDecl {
    pub ty: Ty,
    pub default: Vec<f32>,
    pub range: Option<(f32, f32)>,
}

/// A whole program plus where to evaluate it.
#[derive(Clone, Debug)]
pub struct Program {
    pub params: Vec<ParamDecl>,
    /// `const cK: T = …;` values (floats and ints).
    pub consts: Vec<(Ty, Vec<f32>)>,
    pub helpers: Vec<Helper>,
    pub body: Vec<S>,
    pub result: E,
    pub albedo: Option<E>,
    pub points: Vec<(f32, f32)>,
    /// Non-default param values (components per param, in range).
    pub param_sets: Vec<Vec<Vec<f32>>>,
}

// ---------------------------------------------------------------- strategies

fn float_literal() -> impl Strategy<Value = f32> {
    prop_oneof![
        3 => (-256i32..=256).prop_map(|k| k as f32 / 64.0),
        1 => prop::sample::select(vec![0.0f32, 1.0, -1.0, 0.5, 2.0, 3.0, 10.0, 0.001, 100.0, 2.5]),
    ]
}

fn int_literal() -> impl Strategy<Value = i32> {
    prop_oneof![
        8 => -8i32..=8,
        1 => prop::sample::select(vec![i32::MAX, i32::MIN, 1000, -1000, 65536]),
    ]
}

fn leaf(ty: Ty) -> BoxedStrategy<E> {
    let var = any::<u8>().prop_map(move |k| E::Var(ty, k));
    match ty {
        Ty::F => prop_oneof![3 => var, 1 => float_literal().prop_map(E::F)].boxed(),
        Ty::I => prop_oneof![3 => var, 1 => int_literal().prop_map(E::I)].boxed(),
        Ty::B => prop_oneof![1 => var, 1 => any::<bool>().prop_map(E::B)].boxed(),
        _ => prop_oneof![
            3 => var,
            1 => float_literal().prop_map(move |x| E::Ctor(ty, vec![E::F(x)])),
        ]
        .boxed(),
    }
}

/// Expression strategies per type and depth, built bottom-up so every
/// level shares the strategies below it.
#[derive(Clone)]
pub struct ExprGen {
    /// `levels[d][ty.index()]`.
    levels: Vec<Vec<BoxedStrategy<E>>>,
}

impl ExprGen {
    pub fn new(catalog: &[Sig], depth: usize) -> Self {
        let mut levels: Vec<Vec<BoxedStrategy<E>>> =
            vec![Ty::ALL.iter().map(|&t| leaf(t)).collect()];
        for _ in 0..depth {
            let below = levels.last().unwrap().clone();
            let sub = |t: Ty| below[t.index()].clone();
            let boxed = |t: Ty| sub(t).prop_map(Box::new);
            let mut level = Vec::new();
            for ty in Ty::ALL {
                let mut options: Vec<(u32, BoxedStrategy<E>)> = vec![(6, leaf(ty))];
                let arith = |ops: &[&'static str]| prop::sample::select(ops.to_vec());
                match ty {
                    Ty::B => {
                        options.push((2, boxed(Ty::B).prop_map(E::Not).boxed()));
                        options.push((
                            3,
                            (
                                arith(&["<", "<=", ">", ">=", "==", "!="]),
                                boxed(Ty::F),
                                boxed(Ty::F),
                            )
                                .prop_map(|(o, a, b)| E::Bin(o, a, b))
                                .boxed(),
                        ));
                        options.push((
                            2,
                            (
                                arith(&["<", "<=", ">", ">=", "==", "!="]),
                                boxed(Ty::I),
                                boxed(Ty::I),
                            )
                                .prop_map(|(o, a, b)| E::Bin(o, a, b))
                                .boxed(),
                        ));
                        options.push((
                            2,
                            (arith(&["&&", "||", "==", "!="]), boxed(Ty::B), boxed(Ty::B))
                                .prop_map(|(o, a, b)| E::Bin(o, a, b))
                                .boxed(),
                        ));
                    }
                    _ => {
                        if ty != Ty::B {
                            options.push((2, boxed(ty).prop_map(E::Neg).boxed()));
                            options.push((
                                6,
                                (arith(&["+", "-", "*", "/", "%"]), boxed(ty), boxed(ty))
                                    .prop_map(|(o, a, b)| E::Bin(o, a, b))
                                    .boxed(),
                            ));
                        }
                        if ty.width() > 1 {
                            // A scalar on either side of a vector.
                            options.push((
                                2,
                                (
                                    arith(&["+", "-", "*", "/", "%"]),
                                    boxed(Ty::F),
                                    boxed(ty),
                                    any::<bool>(),
                                )
                                    .prop_map(|(o, s, v, left)| {
                                        if left {
                                            E::Bin(o, s, v)
                                        } else {
                                            E::Bin(o, v, s)
                                        }
                                    })
                                    .boxed(),
                            ));
                        }
                    }
                }
                options.push((
                    2,
                    (boxed(Ty::B), boxed(ty), boxed(ty))
                        .prop_map(|(c, a, b)| E::Select(c, a, b))
                        .boxed(),
                ));
                match ty {
                    Ty::F => {
                        options.push((1, boxed(Ty::I).prop_map(|x| E::Convert(Ty::F, x)).boxed()));
                        options.push((1, boxed(Ty::B).prop_map(|x| E::Convert(Ty::F, x)).boxed()));
                    }
                    Ty::I => {
                        options.push((2, boxed(Ty::F).prop_map(|x| E::Convert(Ty::I, x)).boxed()));
                        options.push((1, boxed(Ty::B).prop_map(|x| E::Convert(Ty::I, x)).boxed()));
                    }
                    _ => {}
                }
                if ty == Ty::F || ty.width() > 1 {
                    for from in Ty::VECTORS {
                        options.push((
                            1,
                            (
                                prop::collection::vec(any::<u8>(), ty.width()),
                                any::<bool>(),
                                boxed(from),
                            )
                                .prop_map(move |(c, rgba, x)| E::Swizzle(from, c, rgba, x))
                                .boxed(),
                        ));
                    }
                }
                if ty.width() > 1 {
                    let shapes: Vec<Vec<Ty>> = match ty {
                        Ty::V2 => vec![vec![Ty::F], vec![Ty::F, Ty::F]],
                        Ty::V3 => vec![
                            vec![Ty::F],
                            vec![Ty::F, Ty::F, Ty::F],
                            vec![Ty::V2, Ty::F],
                            vec![Ty::F, Ty::V2],
                        ],
                        _ => vec![
                            vec![Ty::F],
                            vec![Ty::F, Ty::F, Ty::F, Ty::F],
                            vec![Ty::V3, Ty::F],
                            vec![Ty::V2, Ty::V2],
                            vec![Ty::F, Ty::V3],
                            vec![Ty::V2, Ty::F, Ty::F],
                        ],
                    };
                    for shape in shapes {
                        let parts: Vec<BoxedStrategy<E>> = shape.iter().map(|&t| sub(t)).collect();
                        options.push((2, parts.prop_map(move |a| E::Ctor(ty, a)).boxed()));
                    }
                }
                let calls: Vec<(u32, BoxedStrategy<E>)> = catalog
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.ret == ty)
                    .map(|(k, s)| {
                        let args: Vec<BoxedStrategy<E>> =
                            s.params.iter().map(|&t| sub(t)).collect();
                        (s.weight, args.prop_map(move |a| E::Call(k, a)).boxed())
                    })
                    .collect();
                if !calls.is_empty() {
                    options.push((8, Union::new_weighted(calls).boxed()));
                }
                level.push(Union::new_weighted(options).boxed());
            }
            levels.push(level);
        }
        ExprGen { levels }
    }

    pub fn expr(&self, ty: Ty) -> BoxedStrategy<E> {
        self.levels.last().unwrap()[ty.index()].clone()
    }
}

fn value_ty() -> impl Strategy<Value = Ty> {
    prop::sample::select(vec![
        Ty::F,
        Ty::F,
        Ty::F,
        Ty::I,
        Ty::B,
        Ty::V2,
        Ty::V3,
        Ty::V4,
    ])
}

/// Statements of a function returning `ret`; `depth` levels of nesting,
/// `loops` whether a `for` may appear (never directly inside another: two
/// runtime-bounded loops already count 1024² in the cost estimate).
fn block(g: &ExprGen, ret: Ty, depth: usize, loops: bool) -> BoxedStrategy<Vec<S>> {
    let any_assign = |g: &ExprGen| {
        value_ty().prop_flat_map({
            let g = g.clone();
            move |t| {
                let ops: Vec<&'static str> = match t {
                    Ty::B => vec!["="],
                    _ => vec!["=", "+=", "-=", "*=", "/="],
                };
                (any::<u8>(), prop::sample::select(ops), g.expr(t))
                    .prop_map(move |(k, o, e)| S::Assign(t, k, o, e))
            }
        })
    };
    let simple = prop_oneof![
        4 => (value_ty(), any::<bool>()).prop_flat_map({
            let g = g.clone();
            move |(t, typed)| g.expr(t).prop_map(move |e| S::Let(t, typed, e))
        }),
        3 => value_ty().prop_flat_map({
            let g = g.clone();
            move |t| g.expr(t).prop_map(move |e| S::Var(t, e))
        }),
        3 => any_assign(g),
        2 => (prop::sample::select(Ty::VECTORS.to_vec()), any::<u8>(), any::<u8>(),
              prop::sample::select(vec!["=", "+=", "-=", "*=", "/="]), g.expr(Ty::F))
            .prop_map(|(t, k, c, o, e)| S::AssignComponent(t, k, c, o, e)),
    ]
    .boxed();
    if depth == 0 {
        return prop::collection::vec(simple, 0..=3).boxed();
    }
    let inner = block(g, ret, depth - 1, loops);
    let inner_no_loops = block(g, ret, depth - 1, false);
    let with_return =
        (inner.clone(), prop::option::weighted(0.2, g.expr(ret))).prop_map(|(mut b, r)| {
            b.extend(r.map(S::Return));
            b
        });
    let mut options: Vec<(u32, BoxedStrategy<S>)> = vec![
        (6, simple),
        (
            2,
            (g.expr(Ty::B), with_return.clone(), with_return)
                .prop_map(|(c, a, b)| S::If(c, a, b))
                .boxed(),
        ),
    ];
    if loops {
        options.push((
            2,
            (g.expr(Ty::I), g.expr(Ty::I), inner_no_loops)
                .prop_map(|(a, b, body)| S::For(a, b, body))
                .boxed(),
        ));
    }
    prop::collection::vec(Union::new_weighted(options), 0..=4).boxed()
}

fn param_decl() -> impl Strategy<Value = ParamDecl> {
    (
        prop::sample::select(vec![Ty::F, Ty::F, Ty::I, Ty::V2, Ty::V3, Ty::V4]),
        prop::collection::vec(float_literal(), 4),
        prop::option::of((0.0f32..3.0, 0.0f32..3.0)),
    )
        .prop_map(|(ty, comps, range)| {
            let mut default: Vec<f32> = comps.into_iter().take(ty.width()).collect();
            if ty == Ty::I {
                default = vec![default[0].round().clamp(-8.0, 8.0)];
            }
            let range = range.map(|(below, above)| {
                let lo = default.iter().copied().fold(f32::INFINITY, f32::min);
                let hi = default.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                ((lo - below).floor(), (hi + above).ceil())
            });
            ParamDecl { ty, default, range }
        })
}

/// The generator: `max_helpers` user functions, expression depth `depth`.
pub fn program(depth: usize) -> impl Strategy<Value = Program> {
    let helper_sigs = prop::collection::vec(
        (prop::collection::vec(value_ty(), 1..=3), value_ty()),
        0..=3,
    );
    (helper_sigs, prop::collection::vec(param_decl(), 0..=3)).prop_flat_map(
        move |(sigs, params)| {
            let base = builtin_catalog();
            let names = helper_names(&sigs);
            let mut helpers: Vec<BoxedStrategy<Helper>> = Vec::new();
            let mut catalog = base.clone();
            for (k, (ps, ret)) in sigs.iter().enumerate() {
                // Helper k may call helpers 0..k (no recursion).
                let g = ExprGen::new(&catalog, depth.min(2));
                let (params, ret) = (ps.clone(), *ret);
                helpers.push(
                    (block(&g, ret, 1, true), g.expr(ret))
                        .prop_map(move |(body, result)| Helper {
                            params: params.clone(),
                            ret,
                            body,
                            result,
                        })
                        .boxed(),
                );
                let args: Vec<String> = (0..ps.len()).map(|i| format!("{{{i}}}")).collect();
                let mut s = sig(format!("{}({})", names[k], args.join(", ")), ps, ret);
                s.weight = 6;
                catalog.push(s);
            }
            let g = ExprGen::new(&catalog, depth);
            let consts = prop::collection::vec(
                (
                    prop::sample::select(vec![Ty::F, Ty::I, Ty::V2, Ty::V3]),
                    prop::collection::vec(float_literal(), 4),
                ),
                0..=2,
            )
            .prop_map(|cs| {
                cs.into_iter()
                    .map(|(t, c)| {
                        let mut c: Vec<f32> = c.into_iter().take(t.width()).collect();
                        if t == Ty::I {
                            c = vec![c[0].round()];
                        }
                        (t, c)
                    })
                    .collect::<Vec<_>>()
            });
            let p2 = params.clone();
            let param_sets = prop::collection::vec(
                prop::collection::vec(prop::collection::vec(0.0f32..1.0, 4), params.len()),
                1..=2,
            )
            .prop_map(move |sets| {
                sets.into_iter()
                    .map(|set| {
                        set.into_iter()
                            .zip(&p2)
                            .map(|(fractions, p)| {
                                let (lo, hi) = p.range.unwrap_or((-3.0, 3.0));
                                let mut c: Vec<f32> = fractions
                                    .into_iter()
                                    .take(p.ty.width())
                                    .map(|t| lo + (hi - lo) * t)
                                    .collect();
                                if p.ty == Ty::I {
                                    c = vec![c[0].round().clamp(lo, hi)];
                                }
                                c
                            })
                            .collect()
                    })
                    .collect()
            });
            (
                Just(params),
                consts,
                helpers,
                block(&g, Ty::F, 2, true),
                g.expr(Ty::F),
                prop::option::of(g.expr(Ty::V3)),
                prop::collection::vec((-2.0f32..2.0, -2.0f32..2.0), 4..=6),
                param_sets,
            )
                .prop_map(
                    |(params, consts, helpers, body, result, albedo, points, param_sets)| Program {
                        params,
                        consts,
                        helpers,
                        body,
                        result,
                        albedo,
                        points,
                        param_sets,
                    },
                )
        },
    )
}

/// `hK` names; two helpers share a name (an overload) when their parameter
/// types differ.
fn helper_names(sigs: &[(Vec<Ty>, Ty)]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for (k, (ps, _)) in sigs.iter().enumerate() {
        let pair = k - k % 2;
        let clash = (pair..k).any(|j| sigs[j].0 == *ps);
        names.push(if clash {
            format!("h{k}")
        } else {
            format!("h{pair}")
        });
    }
    names
}

// ---------------------------------------------------------------- rendering

/// Visible names, innermost scope last: (name, type, mutable).
#[derive(Default)]
struct Scope {
    frames: Vec<Vec<(String, Ty, bool)>>,
    counter: usize,
}

impl Scope {
    fn fresh(&mut self, prefix: &str) -> String {
        self.counter += 1;
        format!("{prefix}{}", self.counter)
    }

    fn declare(&mut self, name: String, ty: Ty, mutable: bool) {
        self.frames.last_mut().unwrap().push((name, ty, mutable));
    }

    fn pick(&self, ty: Ty, k: u8, mutable: bool) -> Option<String> {
        let found: Vec<&String> = self
            .frames
            .iter()
            .flatten()
            .filter(|(_, t, m)| *t == ty && (*m || !mutable))
            .map(|(n, _, _)| n)
            .collect();
        if found.is_empty() {
            None
        } else {
            Some(found[usize::from(k) % found.len()].clone())
        }
    }
}

fn float_text(x: f32) -> String {
    let s = format!("{x:?}");
    if x < 0.0 || s.starts_with('-') {
        format!("({s})")
    } else {
        s
    }
}

fn int_text(i: i32) -> String {
    if i == i32::MIN {
        "(-2147483647 - 1)".into()
    } else if i < 0 {
        format!("({i})")
    } else {
        i.to_string()
    }
}

fn literal_of(ty: Ty, comps: &[f32]) -> String {
    match ty {
        Ty::I => int_text(comps[0] as i32),
        Ty::B => "false".into(),
        Ty::F => float_text(comps[0]),
        _ => {
            let c: Vec<String> = comps.iter().map(|&x| float_text(x)).collect();
            format!("{}({})", ty.name(), c.join(", "))
        }
    }
}

struct Renderer<'a> {
    catalog: &'a [Sig],
    scope: Scope,
    out: String,
}

impl Renderer<'_> {
    fn expr(&self, e: &E) -> String {
        match e {
            E::Var(ty, k) => self
                .scope
                .pick(*ty, *k, false)
                .unwrap_or_else(|| literal_of(*ty, &[0.25, 0.5, 0.75, 1.0][..ty.width()])),
            E::F(x) => float_text(*x),
            E::I(i) => int_text(*i),
            E::B(b) => b.to_string(),
            E::Neg(a) => format!("(-{})", self.expr(a)),
            E::Not(a) => format!("(!{})", self.expr(a)),
            E::Bin(o, a, b) => format!("({} {o} {})", self.expr(a), self.expr(b)),
            E::Select(c, a, b) => {
                format!("({} ? {} : {})", self.expr(c), self.expr(a), self.expr(b))
            }
            E::Call(k, args) => {
                let mut t = self.catalog[*k].template.clone();
                for (i, a) in args.iter().enumerate() {
                    t = t.replace(&format!("{{{i}}}"), &self.expr(a));
                }
                t
            }
            E::Ctor(ty, args) => {
                let a: Vec<String> = args.iter().map(|a| self.expr(a)).collect();
                format!("{}({})", ty.name(), a.join(", "))
            }
            E::Swizzle(from, comps, rgba, x) => {
                let set = if *rgba {
                    ['r', 'g', 'b', 'a']
                } else {
                    ['x', 'y', 'z', 'w']
                };
                let s: String = comps
                    .iter()
                    .map(|&c| set[usize::from(c) % from.width()])
                    .collect();
                format!("{}.{s}", self.expr(x))
            }
            E::Convert(ty, x) => format!("{}({})", ty.name(), self.expr(x)),
        }
    }

    fn line(&mut self, indent: usize, text: &str) {
        writeln!(self.out, "{}{text}", "    ".repeat(indent)).unwrap();
    }

    fn block(&mut self, stmts: &[S], indent: usize) {
        for s in stmts {
            match s {
                S::Let(ty, typed, e) => {
                    let name = self.scope.fresh("t");
                    let text = self.expr(e);
                    let annotation = if *typed {
                        format!(": {}", ty.name())
                    } else {
                        String::new()
                    };
                    self.line(indent, &format!("let {name}{annotation} = {text};"));
                    self.scope.declare(name, *ty, false);
                }
                S::Var(ty, e) => self.declare_var(*ty, e, indent),
                S::Assign(ty, k, op, e) => match self.scope.pick(*ty, *k, true) {
                    Some(name) => {
                        let text = self.expr(e);
                        self.line(indent, &format!("{name} {op} {text};"));
                    }
                    None => self.declare_var(*ty, e, indent),
                },
                S::AssignComponent(ty, k, c, op, e) => {
                    if let Some(name) = self.scope.pick(*ty, *k, true) {
                        let comp = ['x', 'y', 'z', 'w'][usize::from(*c) % ty.width()];
                        let text = self.expr(e);
                        self.line(indent, &format!("{name}.{comp} {op} {text};"));
                    }
                }
                S::If(c, a, b) => {
                    let text = self.expr(c);
                    self.line(indent, &format!("if {text} {{"));
                    self.nested(a, indent + 1);
                    if b.is_empty() {
                        self.line(indent, "}");
                    } else {
                        self.line(indent, "} else {");
                        self.nested(b, indent + 1);
                        self.line(indent, "}");
                    }
                }
                S::For(lo, hi, body) => {
                    let (lo, hi) = (self.expr(lo), self.expr(hi));
                    let name = self.scope.fresh("i");
                    // Floored `%` keeps the runtime bounds in 0..4 and 0..6.
                    self.line(indent, &format!("for {name} in ({lo} % 4)..({hi} % 6) {{"));
                    self.scope.frames.push(vec![(name, Ty::I, false)]);
                    self.block(body, indent + 1);
                    self.scope.frames.pop();
                    self.line(indent, "}");
                }
                S::Return(e) => {
                    let text = self.expr(e);
                    self.line(indent, &format!("return {text};"));
                    return;
                }
            }
        }
    }

    fn declare_var(&mut self, ty: Ty, e: &E, indent: usize) {
        let name = self.scope.fresh("m");
        let text = self.expr(e);
        self.line(indent, &format!("var {name}: {} = {text};", ty.name()));
        self.scope.declare(name, ty, true);
    }

    fn nested(&mut self, stmts: &[S], indent: usize) {
        self.scope.frames.push(Vec::new());
        self.block(stmts, indent);
        self.scope.frames.pop();
    }
}

impl Program {
    /// The catalog the trees index into (builtins, prelude, then helpers).
    pub fn catalog(&self) -> Vec<Sig> {
        let mut catalog = builtin_catalog();
        let sigs: Vec<(Vec<Ty>, Ty)> = self
            .helpers
            .iter()
            .map(|h| (h.params.clone(), h.ret))
            .collect();
        let names = helper_names(&sigs);
        for (h, name) in self.helpers.iter().zip(&names) {
            let args: Vec<String> = (0..h.params.len()).map(|i| format!("{{{i}}}")).collect();
            catalog.push(sig(
                format!("{name}({})", args.join(", ")),
                &h.params,
                h.ret,
            ));
        }
        catalog
    }

    pub fn source(&self) -> String {
        let catalog = self.catalog();
        let sigs: Vec<(Vec<Ty>, Ty)> = self
            .helpers
            .iter()
            .map(|h| (h.params.clone(), h.ret))
            .collect();
        let names = helper_names(&sigs);
        let mut r = Renderer {
            catalog: &catalog,
            scope: Scope::default(),
            out: String::new(),
        };
        r.scope.frames.push(Vec::new());
        for (k, p) in self.params.iter().enumerate() {
            let range = match p.range {
                Some((lo, hi)) => format!(" in {}..{}", lo as i32, hi as i32),
                None => String::new(),
            };
            let name = format!("q{k}");
            r.line(
                0,
                &format!(
                    "param {name}: {} = {}{range};",
                    p.ty.name(),
                    literal_of(p.ty, &p.default)
                ),
            );
            r.scope.declare(name, p.ty, false);
        }
        for (k, (ty, c)) in self.consts.iter().enumerate() {
            let name = format!("c{k}");
            r.line(
                0,
                &format!("const {name}: {} = {};", ty.name(), literal_of(*ty, c)),
            );
            r.scope.declare(name, *ty, false);
        }
        let globals = r.scope.frames[0].clone();
        for (k, h) in self.helpers.iter().enumerate() {
            // A helper sees consts and params, its arguments, and only the
            // helpers before it (the catalog is cut to those).
            let visible = &catalog[..catalog.len() - self.helpers.len() + k];
            let mut hr = Renderer {
                catalog: visible,
                scope: Scope::default(),
                out: String::new(),
            };
            hr.scope.frames.push(globals.clone());
            let mut args = Vec::new();
            for (i, &t) in h.params.iter().enumerate() {
                hr.scope.declare(format!("a{i}"), t, false);
                args.push(format!("a{i}: {}", t.name()));
            }
            hr.line(
                0,
                &format!(
                    "fn {}({}) -> {} {{",
                    names[k],
                    args.join(", "),
                    h.ret.name()
                ),
            );
            hr.nested(&h.body, 1);
            let result = hr.expr(&h.result);
            hr.line(1, &format!("return {result};"));
            hr.line(0, "}");
            r.out.push_str(&hr.out);
        }
        r.line(0, "fn height(u: float, v: float) -> float {");
        r.scope
            .frames
            .push(vec![("u".into(), Ty::F, false), ("v".into(), Ty::F, false)]);
        r.nested(&self.body, 1);
        let result = r.expr(&self.result);
        r.line(1, &format!("return {result};"));
        r.line(0, "}");
        r.scope.frames.pop();
        if let Some(a) = &self.albedo {
            r.scope
                .frames
                .push(vec![("u".into(), Ty::F, false), ("v".into(), Ty::F, false)]);
            let text = r.expr(a);
            r.line(0, "fn albedo(u: float, v: float) -> vec3 {");
            r.line(1, &format!("return {text};"));
            r.line(0, "}");
        }
        r.out
    }

    /// `NAME=VALUE` assignments of param set `k` (the CLI's syntax).
    pub fn assignments(&self, k: usize) -> Vec<String> {
        self.param_sets[k]
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let text: Vec<String> = if self.params[i].ty == Ty::I {
                    vec![(c[0] as i32).to_string()]
                } else {
                    c.iter().map(|x| format!("{x:?}")).collect()
                };
                format!("q{i}={}", text.join(","))
            })
            .collect()
    }
}
