//! Test helpers for the IR passes: the shared IR builder with a few extras, a reference evaluator
//! in f64 (so finite differences are accurate to ~1e-10 and derivative checks
//! test the math, not f32 rounding), and a structural checker of the IR rules
//! (single evaluation, operands first and in scope, operand types).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, dead_code)]

pub use crate::ir::build::FnBuilder;
use crate::ir::{
    BinaryOp, Block, Builtin, Expr, ExprId, ExprKind, Function, Literal, Stmt, Type, UnaryOp,
};
use crate::numeric;
use crate::proc::operands;

/// The builder of the pass tests: `height(u, v)`, returning whatever type
/// its result has (fixed by [`IrBuilderExt::finish_height`]).
pub type IrBuilder = FnBuilder;

/// Helpers the pass tests build with, on top of the shared builder.
pub trait IrBuilderExt {
    /// A builder for `height(u, v) -> float`.
    fn height() -> Self;
    /// `k * x + c` for scalars, from literals.
    fn affine(&mut self, x: ExprId, k: f32, c: f32) -> ExprId;
    /// Sum of the components of a vector weighted 1, 2, 3, 4 (a float stays).
    fn weighted_sum(&mut self, v: ExprId) -> ExprId;
    /// The function, its return type that of `result`.
    fn finish_height(self, result: ExprId) -> Function;
}

impl IrBuilderExt for FnBuilder {
    fn height() -> Self {
        FnBuilder::entry("height", Type::Float)
    }

    fn affine(&mut self, x: ExprId, k: f32, c: f32) -> ExprId {
        let k = self.float(k);
        let c = self.float(c);
        let kx = self.mul(k, x);
        self.add(kx, c)
    }

    fn weighted_sum(&mut self, v: ExprId) -> ExprId {
        let ty = self.ty(v);
        if !ty.is_vector() {
            return v;
        }
        let mut total = self.extract(v, 0);
        for k in 1..ty.width() {
            let c = self.extract(v, k as u8);
            let w = self.float((k + 1) as f32);
            let wc = self.mul(w, c);
            total = self.add(total, wc);
        }
        total
    }

    fn finish_height(self, result: ExprId) -> Function {
        let ty = self.ty(result);
        let mut f = self.finish(result);
        f.ret_ty = ty;
        f
    }
}

/// `amp · sin(d·freq) · exp(-3d)` with `d = length(vec2(u, v) - 0.5)`.
pub fn ripples() -> Function {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let freq = b.param(0, Type::Float);
    let amp = b.param(1, Type::Float);
    let p = b.compose(&[u, v]);
    let half = b.float(0.5);
    let h = b.splat(half, Type::Vec2);
    let q = b.sub(p, h);
    let d = b.call(Builtin::Length, &[q]);
    b.named(d, "d");
    let df = b.mul(d, freq);
    let s = b.call(Builtin::Sin, &[df]);
    let m3 = b.float(-3.0);
    let e = b.mul(m3, d);
    let x = b.call(Builtin::Exp, &[e]);
    let ring = b.mul(s, x);
    let r = b.mul(amp, ring);
    b.finish_height(r)
}

/// Value noise summed over octaves in a loop, with locals, hashes, floor,
/// fract, the smooth polynomial and nested mixes (the prelude's shape).
pub fn value_fbm() -> Function {
    let mut b = IrBuilder::height();
    let u = b.u();
    let v = b.v();
    let counter = b.local("octave", Type::Int);
    let total = b.local("total", Type::Float);
    let scale = b.local("scale", Type::Float);
    let amp = b.local("amp", Type::Float);
    let zero = b.float(0.0);
    let one = b.float(1.0);
    let four = b.float(4.0);
    b.store(total, zero);
    b.store(scale, four);
    b.store(amp, one);
    let start = b.int(0);
    let end = b.int(4);
    let uv = b.compose(&[u, v]);
    b.for_loop(counter, start, end, |b| {
        let s = b.load(scale);
        let sv = b.splat(s, Type::Vec2);
        let p = b.mul(uv, sv);
        let cell = b.call(Builtin::Floor, &[p]);
        let f = b.call(Builtin::Fract, &[p]);
        let three = b.float(3.0);
        let two = b.float(2.0);
        let three_v = b.splat(three, Type::Vec2);
        let two_v = b.splat(two, Type::Vec2);
        let ff = b.mul(f, f);
        let tf = b.mul(two_v, f);
        let k = b.sub(three_v, tf);
        let w = b.mul(ff, k);
        let corner = |b: &mut IrBuilder, dx: f32, dy: f32| {
            let dx = b.float(dx);
            let dy = b.float(dy);
            let o = b.compose(&[dx, dy]);
            let c = b.add(cell, o);
            b.call(Builtin::Hash, &[c])
        };
        let a = corner(b, 0.0, 0.0);
        let bb = corner(b, 1.0, 0.0);
        let c = corner(b, 0.0, 1.0);
        let d = corner(b, 1.0, 1.0);
        let wx = b.extract(w, 0);
        let wy = b.extract(w, 1);
        let bottom = b.call(Builtin::Mix, &[a, bb, wx]);
        let top = b.call(Builtin::Mix, &[c, d, wx]);
        let n = b.call(Builtin::Mix, &[bottom, top, wy]);
        let am = b.load(amp);
        let t = b.load(total);
        let contribution = b.mul(am, n);
        let t2 = b.add(t, contribution);
        b.store(total, t2);
        let half = b.float(0.5);
        let am2 = b.mul(am, half);
        b.store(amp, am2);
        let two = b.float(2.0);
        let s2 = b.mul(s, two);
        b.store(scale, s2);
    });
    let r = b.load(total);
    b.finish_height(r)
}

/// A value of the f64 reference evaluator.
#[derive(Clone, Debug, PartialEq)]
pub enum Val {
    B(bool),
    I(i32),
    F(Vec<f64>),
}

impl Val {
    pub fn floats(&self) -> &[f64] {
        match self {
            Val::F(v) => v,
            other => panic!("expected a float value, found {other:?}"),
        }
    }

    fn zero(ty: Type) -> Val {
        match ty {
            Type::Bool => Val::B(false),
            Type::Int => Val::I(0),
            _ => Val::F(vec![0.0; ty.width()]),
        }
    }
}

/// Evaluates `f` at `args` in f64 arithmetic (SPEC/BRIEF semantics otherwise).
pub fn eval64(f: &Function, args: &[f64], params: &[Val]) -> Val {
    let mut ev = Eval64 {
        f,
        args,
        params,
        values: vec![None; f.exprs.len()],
        locals: f.locals.iter().map(|l| Val::zero(l.ty)).collect(),
    };
    ev.block(&f.body);
    ev.values[f.result.index()]
        .clone()
        .expect("result not evaluated")
}

struct Eval64<'a> {
    f: &'a Function,
    args: &'a [f64],
    params: &'a [Val],
    values: Vec<Option<Val>>,
    locals: Vec<Val>,
}

fn zip(a: &[f64], b: &[f64], op: impl Fn(f64, f64) -> f64) -> Vec<f64> {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| op(*x, *y)).collect()
}

fn sign64(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn min64(a: f64, b: f64) -> f64 {
    if b < a { b } else { a }
}

fn max64(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

fn dot64(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Eval64<'_> {
    fn get(&self, id: ExprId) -> Val {
        self.values[id.index()]
            .clone()
            .unwrap_or_else(|| panic!("expression {} read before evaluation", id.0))
    }

    fn fl(&self, id: ExprId) -> Vec<f64> {
        self.get(id).floats().to_vec()
    }

    fn block(&mut self, block: &Block) {
        for s in block {
            match s {
                Stmt::Eval(id) => {
                    let v = self.expr(&self.f.exprs[id.index()]);
                    self.values[id.index()] = Some(v);
                }
                Stmt::Store { local, value } => self.locals[local.index()] = self.get(*value),
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    ..
                } => {
                    if self.get(*cond) == Val::B(true) {
                        self.block(accept)
                    } else {
                        self.block(reject)
                    }
                }
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    ..
                } => {
                    let (Val::I(a), Val::I(b)) = (self.get(*start), self.get(*end)) else {
                        panic!("loop bounds must be ints")
                    };
                    let n = (i64::from(b) - i64::from(a)).clamp(0, 1024);
                    for k in 0..n {
                        self.locals[counter.index()] = Val::I((i64::from(a) + k) as i32);
                        self.block(body);
                    }
                }
            }
        }
    }

    fn expr(&self, e: &Expr) -> Val {
        match &e.kind {
            ExprKind::Literal(Literal::Bool(b)) => Val::B(*b),
            ExprKind::Literal(Literal::Int(i)) => Val::I(*i),
            ExprKind::Literal(Literal::Float(x)) => Val::F(vec![f64::from(*x)]),
            ExprKind::Arg(n) => Val::F(vec![self.args[*n as usize]]),
            ExprKind::Param(n) => self.params[*n as usize].clone(),
            ExprKind::Load(l) => self.locals[l.index()].clone(),
            ExprKind::Unary(UnaryOp::Neg, a) => match self.get(*a) {
                Val::I(i) => Val::I(i.wrapping_neg()),
                Val::F(v) => Val::F(v.iter().map(|x| -x).collect()),
                Val::B(_) => panic!("neg of bool"),
            },
            ExprKind::Unary(UnaryOp::Not, a) => match self.get(*a) {
                Val::B(b) => Val::B(!b),
                _ => panic!("not of non-bool"),
            },
            ExprKind::Binary(op, a, b) => binary64(*op, self.get(*a), self.get(*b)),
            ExprKind::Select {
                cond,
                accept,
                reject,
            } => {
                if self.get(*cond) == Val::B(true) {
                    self.get(*accept)
                } else {
                    self.get(*reject)
                }
            }
            ExprKind::Splat(s) => Val::F(vec![self.fl(*s)[0]; e.ty.width()]),
            ExprKind::Compose(parts) => Val::F(parts.iter().map(|p| self.fl(*p)[0]).collect()),
            ExprKind::Extract(v, k) => Val::F(vec![self.fl(*v)[usize::from(*k)]]),
            ExprKind::Swizzle(v, idx) => {
                let v = self.fl(*v);
                Val::F(idx.iter().map(|i| v[usize::from(*i)]).collect())
            }
            ExprKind::Convert(a) => match (self.get(*a), e.ty) {
                (Val::I(i), Type::Float) => Val::F(vec![f64::from(i)]),
                (Val::F(v), Type::Int) => Val::I(numeric::float_to_int(v[0] as f32)),
                (Val::B(b), Type::Int) => Val::I(i32::from(b)),
                (Val::B(b), Type::Float) => Val::F(vec![f64::from(u8::from(b))]),
                (v, t) => panic!("bad conversion of {v:?} to {t}"),
            },
            ExprKind::Builtin(b, args) => {
                let vals: Vec<Val> = args.iter().map(|a| self.get(*a)).collect();
                builtin64(*b, &vals, e.ty)
            }
        }
    }
}

fn binary64(op: BinaryOp, a: Val, b: Val) -> Val {
    use BinaryOp as B;
    match (a, b) {
        (Val::F(x), Val::F(y)) => match op {
            B::Add => Val::F(zip(&x, &y, |a, b| a + b)),
            B::Sub => Val::F(zip(&x, &y, |a, b| a - b)),
            B::Mul => Val::F(zip(&x, &y, |a, b| a * b)),
            B::Div => Val::F(zip(&x, &y, |a, b| a / b)),
            B::Mod => Val::F(zip(&x, &y, |a, b| a - b * (a / b).floor())),
            B::Eq => Val::B(x[0] == y[0]),
            B::Ne => Val::B(x[0] != y[0]),
            B::Lt => Val::B(x[0] < y[0]),
            B::Le => Val::B(x[0] <= y[0]),
            B::Gt => Val::B(x[0] > y[0]),
            B::Ge => Val::B(x[0] >= y[0]),
            B::And | B::Or => panic!("logic on floats"),
        },
        (Val::I(x), Val::I(y)) => match op {
            B::Add => Val::I(x.wrapping_add(y)),
            B::Sub => Val::I(x.wrapping_sub(y)),
            B::Mul => Val::I(x.wrapping_mul(y)),
            B::Div => Val::I(numeric::int_div(x, y)),
            B::Mod => Val::I(numeric::int_mod(x, y)),
            B::Eq => Val::B(x == y),
            B::Ne => Val::B(x != y),
            B::Lt => Val::B(x < y),
            B::Le => Val::B(x <= y),
            B::Gt => Val::B(x > y),
            B::Ge => Val::B(x >= y),
            B::And | B::Or => panic!("logic on ints"),
        },
        (Val::B(x), Val::B(y)) => match op {
            B::Eq => Val::B(x == y),
            B::Ne => Val::B(x != y),
            B::And => Val::B(x && y),
            B::Or => Val::B(x || y),
            _ => panic!("arithmetic on bools"),
        },
        (a, b) => panic!("mismatched operands {a:?} {b:?}"),
    }
}

fn builtin64(b: Builtin, args: &[Val], ty: Type) -> Val {
    use std::f64::consts::PI;
    if let [Val::I(x), rest @ ..] = args {
        let ints: Vec<i32> = std::iter::once(*x)
            .chain(rest.iter().map(|v| match v {
                Val::I(i) => *i,
                _ => panic!("mixed int builtin"),
            }))
            .collect();
        return Val::I(match (b, ints.as_slice()) {
            (Builtin::Abs, [x]) => x.wrapping_abs(),
            (Builtin::Sign, [x]) => x.signum(),
            (Builtin::Min, [a, b]) => *if b < a { b } else { a },
            (Builtin::Max, [a, b]) => *if b > a { b } else { a },
            (Builtin::Clamp, [x, lo, hi]) => {
                let m = if lo > x { *lo } else { *x };
                if *hi < m { *hi } else { m }
            }
            _ => panic!("int {b:?}"),
        });
    }
    let f: Vec<&[f64]> = args.iter().map(Val::floats).collect();
    let map1 = |op: fn(f64) -> f64| Val::F(f[0].iter().map(|x| op(*x)).collect());
    let map2 = |op: fn(f64, f64) -> f64| Val::F(zip(f[0], f[1], op));
    let map3 = |op: fn(f64, f64, f64) -> f64| {
        Val::F(
            (0..f[0].len())
                .map(|k| op(f[0][k], f[1][k], f[2][k]))
                .collect(),
        )
    };
    match b {
        Builtin::Abs => map1(f64::abs),
        Builtin::Sign => map1(sign64),
        Builtin::Floor => map1(f64::floor),
        Builtin::Ceil => map1(f64::ceil),
        Builtin::Round => map1(f64::round),
        Builtin::Trunc => map1(f64::trunc),
        Builtin::Fract => map1(|x| x - x.floor()),
        Builtin::Min => map2(min64),
        Builtin::Max => map2(max64),
        Builtin::Clamp => map3(|x, lo, hi| min64(max64(x, lo), hi)),
        Builtin::Saturate => map1(|x| min64(max64(x, 0.0), 1.0)),
        Builtin::Mix => map3(|a, b, t| a + (b - a) * t),
        Builtin::Step => map2(|e, x| if x >= e { 1.0 } else { 0.0 }),
        Builtin::Smoothstep => map3(|e0, e1, x| {
            let t = min64(max64((x - e0) / (e1 - e0), 0.0), 1.0);
            t * t * (3.0 - 2.0 * t)
        }),
        Builtin::Fma => map3(|a, b, c| a * b + c),
        Builtin::Sqrt => map1(f64::sqrt),
        Builtin::InverseSqrt => map1(|x| 1.0 / x.sqrt()),
        Builtin::Exp => map1(f64::exp),
        Builtin::Exp2 => map1(f64::exp2),
        Builtin::Log => map1(f64::ln),
        Builtin::Log2 => map1(f64::log2),
        Builtin::Pow => map2(f64::powf),
        Builtin::Sin => map1(f64::sin),
        Builtin::Cos => map1(f64::cos),
        Builtin::Tan => map1(f64::tan),
        Builtin::Asin => map1(f64::asin),
        Builtin::Acos => map1(f64::acos),
        Builtin::Atan => map1(f64::atan),
        Builtin::Atan2 => map2(f64::atan2),
        Builtin::Sinh => map1(f64::sinh),
        Builtin::Cosh => map1(f64::cosh),
        Builtin::Tanh => map1(f64::tanh),
        Builtin::Radians => map1(|x| x * (PI / 180.0)),
        Builtin::Degrees => map1(|x| x * (180.0 / PI)),
        Builtin::Dot => Val::F(vec![dot64(f[0], f[1])]),
        Builtin::Length => Val::F(vec![dot64(f[0], f[0]).sqrt()]),
        Builtin::Distance => {
            let d = zip(f[0], f[1], |a, b| a - b);
            Val::F(vec![dot64(&d, &d).sqrt()])
        }
        Builtin::Normalize => {
            if f[0].len() == 1 {
                return map1(sign64);
            }
            let len = dot64(f[0], f[0]).sqrt();
            Val::F(
                f[0].iter()
                    .map(|x| if len > 0.0 { x / len } else { 0.0 })
                    .collect(),
            )
        }
        Builtin::Cross => {
            let (a, b) = (f[0], f[1]);
            Val::F(vec![
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ])
        }
        Builtin::Hash | Builtin::Hash2 | Builtin::Hash3 => {
            let p: Vec<f32> = f[0].iter().map(|x| *x as f32).collect();
            Val::F(
                numeric::hash_point(&p, ty.width())
                    .into_iter()
                    .map(f64::from)
                    .collect(),
            )
        }
    }
}

/// Checks the IR rules the passes must keep: every expression evaluated
/// exactly once, operands evaluated before and visible, types consistent.
pub fn check_ir(f: &Function) -> Result<(), String> {
    let mut checker = Checker {
        f,
        evaluated: vec![false; f.exprs.len()],
        visible: vec![false; f.exprs.len()],
    };
    checker.block(&f.body)?;
    if !checker
        .visible
        .get(f.result.index())
        .copied()
        .unwrap_or(false)
    {
        return Err("result not evaluated at top level".into());
    }
    if f.ty(f.result) != f.ret_ty {
        return Err("result type differs from the return type".into());
    }
    Ok(())
}

struct Checker<'a> {
    f: &'a Function,
    evaluated: Vec<bool>,
    visible: Vec<bool>,
}

impl Checker<'_> {
    fn seen(&self, id: ExprId, what: &str) -> Result<Type, String> {
        if self.visible.get(id.index()).copied().unwrap_or(false) {
            Ok(self.f.ty(id))
        } else {
            Err(format!("{what}: expression {} not visible", id.0))
        }
    }

    fn block(&mut self, block: &Block) -> Result<(), String> {
        let mut introduced = Vec::new();
        for s in block {
            match s {
                Stmt::Eval(id) => {
                    let e = self
                        .f
                        .expr(*id)
                        .ok_or(format!("expression {} out of range", id.0))?;
                    if self.evaluated[id.index()] {
                        return Err(format!("expression {} evaluated twice", id.0));
                    }
                    for o in operands(&e.kind) {
                        self.seen(o, &format!("operand of {}", id.0))?;
                    }
                    self.types(e)
                        .map_err(|m| format!("expression {}: {m}", id.0))?;
                    self.evaluated[id.index()] = true;
                    self.visible[id.index()] = true;
                    introduced.push(*id);
                }
                Stmt::Store { local, value } => {
                    let t = self.seen(*value, "stored value")?;
                    let l = self.f.local(*local).ok_or("local out of range")?;
                    if l.ty != t {
                        return Err(format!("store of {t} into {} local", l.ty));
                    }
                }
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    ..
                } => {
                    if self.seen(*cond, "if condition")? != Type::Bool {
                        return Err("if condition is not bool".into());
                    }
                    self.block(accept)?;
                    self.block(reject)?;
                }
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    ..
                } => {
                    if self.seen(*start, "loop start")? != Type::Int
                        || self.seen(*end, "loop end")? != Type::Int
                    {
                        return Err("loop bounds are not int".into());
                    }
                    if self.f.local(*counter).map(|l| l.ty) != Some(Type::Int) {
                        return Err("loop counter is not an int local".into());
                    }
                    self.block(body)?;
                }
            }
        }
        for id in introduced {
            self.visible[id.index()] = false;
        }
        // Top-level values stay visible for the result check.
        if std::ptr::eq(block, &self.f.body) {
            for s in block {
                if let Stmt::Eval(id) = s {
                    self.visible[id.index()] = true;
                }
            }
        }
        Ok(())
    }

    fn types(&self, e: &Expr) -> Result<(), String> {
        let ty = |id: &ExprId| self.f.ty(*id);
        match &e.kind {
            ExprKind::Literal(l) if l.ty() != e.ty => Err("literal type".into()),
            ExprKind::Binary(op, a, b) => {
                if ty(a) != ty(b) {
                    return Err(format!("binary {op:?} on {} and {}", ty(a), ty(b)));
                }
                let expected = if op.is_comparison() {
                    Type::Bool
                } else {
                    ty(a)
                };
                if op.is_comparison() && ty(a).is_vector() {
                    return Err("vector comparison".into());
                }
                if e.ty != expected {
                    return Err("binary result type".into());
                }
                Ok(())
            }
            ExprKind::Unary(_, a) if ty(a) != e.ty => Err("unary type".into()),
            ExprKind::Select {
                cond,
                accept,
                reject,
            } => {
                if ty(cond) != Type::Bool || ty(accept) != e.ty || ty(reject) != e.ty {
                    Err("select types".into())
                } else {
                    Ok(())
                }
            }
            ExprKind::Splat(s) if ty(s) != Type::Float || !e.ty.is_vector() => {
                Err("splat types".into())
            }
            ExprKind::Compose(parts)
                if parts.len() != e.ty.width()
                    || !e.ty.is_vector()
                    || parts.iter().any(|p| ty(p) != Type::Float) =>
            {
                Err("compose types".into())
            }
            ExprKind::Extract(v, k)
                if !ty(v).is_vector()
                    || usize::from(*k) >= ty(v).width()
                    || e.ty != Type::Float =>
            {
                Err("extract types".into())
            }
            ExprKind::Swizzle(v, idx)
                if !ty(v).is_vector()
                    || idx.iter().any(|i| usize::from(*i) >= ty(v).width())
                    || Some(e.ty) != Type::float_of_width(idx.len()) =>
            {
                Err("swizzle types".into())
            }
            ExprKind::Builtin(b, args) => {
                if args.len() != b.arity() {
                    return Err("builtin arity".into());
                }
                let componentwise = !matches!(
                    b,
                    Builtin::Dot
                        | Builtin::Length
                        | Builtin::Distance
                        | Builtin::Normalize
                        | Builtin::Cross
                        | Builtin::Hash
                        | Builtin::Hash2
                        | Builtin::Hash3
                );
                if componentwise && args.iter().any(|a| ty(a) != e.ty) {
                    return Err(format!("{} operand types", b.name()));
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }
}
