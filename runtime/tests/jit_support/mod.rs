//! Shared helpers for the JIT tests: a small IR builder, deterministic random
//! points, and the SPEC §9 tolerance check.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub mod ulp;

use wrinkle_compiler::interp::{Interpreter, Value};
use wrinkle_compiler::ir::{
    BinaryOp, Block, Builtin, ConstValue, Expr, ExprId, ExprKind, Function, Literal, Local,
    LocalId, Module, Param, ParamValues, Span, Stmt, Type,
};

/// Builds a flat IR function; every `push` adds the expression and its `Eval`.
pub struct FnBuilder {
    pub f: Function,
    blocks: Vec<Block>,
}

impl FnBuilder {
    /// `name(u: float, v: float) -> ret_ty`.
    pub fn entry(name: &str, ret_ty: Type) -> Self {
        FnBuilder {
            f: Function {
                name: name.to_string(),
                args: vec![("u".into(), Type::Float), ("v".into(), Type::Float)],
                locals: Vec::new(),
                exprs: Vec::new(),
                body: Vec::new(),
                result: ExprId(0),
                ret_ty,
                span: Span::default(),
            },
            blocks: vec![Vec::new()],
        }
    }

    pub fn push(&mut self, kind: ExprKind, ty: Type) -> ExprId {
        self.f.exprs.push(Expr {
            kind,
            ty,
            span: Span::default(),
            name: None,
        });
        let id = ExprId(self.f.exprs.len() as u32 - 1);
        self.stmt(Stmt::Eval(id));
        id
    }

    pub fn stmt(&mut self, stmt: Stmt) {
        self.blocks.last_mut().unwrap().push(stmt);
    }

    pub fn ty(&self, id: ExprId) -> Type {
        self.f.ty(id)
    }

    pub fn u(&mut self) -> ExprId {
        self.push(ExprKind::Arg(0), Type::Float)
    }
    pub fn v(&mut self) -> ExprId {
        self.push(ExprKind::Arg(1), Type::Float)
    }
    pub fn float(&mut self, x: f32) -> ExprId {
        self.push(ExprKind::Literal(Literal::Float(x)), Type::Float)
    }
    pub fn int(&mut self, x: i32) -> ExprId {
        self.push(ExprKind::Literal(Literal::Int(x)), Type::Int)
    }
    pub fn boolean(&mut self, x: bool) -> ExprId {
        self.push(ExprKind::Literal(Literal::Bool(x)), Type::Bool)
    }
    pub fn param(&mut self, index: u32, ty: Type) -> ExprId {
        self.push(ExprKind::Param(index), ty)
    }

    pub fn bin(&mut self, op: BinaryOp, a: ExprId, b: ExprId) -> ExprId {
        let ty = if op.is_comparison() {
            Type::Bool
        } else {
            self.ty(a)
        };
        self.push(ExprKind::Binary(op, a, b), ty)
    }
    pub fn add(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.bin(BinaryOp::Add, a, b)
    }
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.bin(BinaryOp::Sub, a, b)
    }
    pub fn mul(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.bin(BinaryOp::Mul, a, b)
    }
    pub fn un(&mut self, op: wrinkle_compiler::ir::UnaryOp, a: ExprId) -> ExprId {
        let ty = self.ty(a);
        self.push(ExprKind::Unary(op, a), ty)
    }
    pub fn select(&mut self, c: ExprId, a: ExprId, b: ExprId) -> ExprId {
        let ty = self.ty(a);
        self.push(
            ExprKind::Select {
                cond: c,
                accept: a,
                reject: b,
            },
            ty,
        )
    }
    pub fn splat(&mut self, x: ExprId, ty: Type) -> ExprId {
        self.push(ExprKind::Splat(x), ty)
    }
    pub fn compose(&mut self, items: &[ExprId]) -> ExprId {
        let ty = Type::float_of_width(items.len()).unwrap();
        self.push(ExprKind::Compose(items.to_vec()), ty)
    }
    pub fn extract(&mut self, v: ExprId, i: u8) -> ExprId {
        self.push(ExprKind::Extract(v, i), Type::Float)
    }
    pub fn swizzle(&mut self, v: ExprId, idx: &[u8]) -> ExprId {
        let ty = Type::float_of_width(idx.len()).unwrap();
        self.push(ExprKind::Swizzle(v, idx.to_vec()), ty)
    }
    pub fn convert(&mut self, x: ExprId, to: Type) -> ExprId {
        self.push(ExprKind::Convert(x), to)
    }

    /// A builtin call with its result type inferred from the operands.
    pub fn call(&mut self, b: Builtin, args: &[ExprId]) -> ExprId {
        let first = self.ty(args[0]);
        let ty = match b {
            Builtin::Dot | Builtin::Length | Builtin::Distance | Builtin::Hash => Type::Float,
            Builtin::Hash2 => Type::Vec2,
            Builtin::Hash3 => Type::Vec3,
            Builtin::Step => self.ty(args[1]),
            _ => first,
        };
        self.push(ExprKind::Builtin(b, args.to_vec()), ty)
    }

    pub fn local(&mut self, name: &str, ty: Type) -> LocalId {
        self.f.locals.push(Local {
            name: name.to_string(),
            ty,
            span: Span::default(),
        });
        LocalId(self.f.locals.len() as u32 - 1)
    }
    pub fn store(&mut self, local: LocalId, value: ExprId) {
        self.stmt(Stmt::Store { local, value });
    }
    pub fn load(&mut self, local: LocalId) -> ExprId {
        let ty = self.f.locals[local.index()].ty;
        self.push(ExprKind::Load(local), ty)
    }

    pub fn if_else(
        &mut self,
        cond: ExprId,
        accept: impl FnOnce(&mut Self),
        reject: impl FnOnce(&mut Self),
    ) {
        self.blocks.push(Vec::new());
        accept(self);
        let a = self.blocks.pop().unwrap();
        self.blocks.push(Vec::new());
        reject(self);
        let r = self.blocks.pop().unwrap();
        self.stmt(Stmt::If {
            cond,
            accept: a,
            reject: r,
            span: Span::default(),
        });
    }

    pub fn for_loop(
        &mut self,
        counter: LocalId,
        start: ExprId,
        end: ExprId,
        body: impl FnOnce(&mut Self),
    ) {
        self.blocks.push(Vec::new());
        body(self);
        let b = self.blocks.pop().unwrap();
        self.stmt(Stmt::Loop {
            counter,
            start,
            end,
            body: b,
            span: Span::default(),
        });
    }

    pub fn finish(mut self, result: ExprId) -> Function {
        assert_eq!(self.blocks.len(), 1, "unclosed block");
        self.f.body = self.blocks.pop().unwrap();
        self.f.result = result;
        self.f
    }
}

/// A `(F, 0, 0)` height_grad placeholder for modules built around `height`.
pub fn trivial_grad() -> Function {
    let mut b = FnBuilder::entry("height_grad", Type::Vec3);
    let z = b.float(0.0);
    let r = b.compose(&[z, z, z]);
    b.finish(r)
}

/// `height = 0`, for modules that test another entry point.
pub fn zero_height() -> Function {
    let mut b = FnBuilder::entry("height", Type::Float);
    let z = b.float(0.0);
    b.finish(z)
}

/// A module testing `height_grad` (height is 0).
pub fn grad_module(height_grad: Function) -> Module {
    Module {
        params: Vec::new(),
        height: zero_height(),
        height_grad,
        albedo: None,
    }
}

/// A module testing `albedo` (height is 0, height_grad a placeholder).
pub fn albedo_module(albedo: Function) -> Module {
    Module {
        params: Vec::new(),
        height: zero_height(),
        height_grad: trivial_grad(),
        albedo: Some(albedo),
    }
}

/// A module whose `height` is `height` (and whose other entry points are
/// placeholders unless given).
pub fn module(height: Function, params: Vec<Param>) -> Module {
    Module {
        params,
        height,
        height_grad: trivial_grad(),
        albedo: None,
    }
}

pub fn param(name: &str, ty: Type, default: ConstValue) -> Param {
    Param {
        name: name.into(),
        ty,
        default,
        range: None,
        span: Span::default(),
    }
}

/// Deterministic xorshift points.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        let t = (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        lo + (hi - lo) * t
    }
    /// A mix of scales: mostly small, some up to ±1000, some exact integers
    /// and halves (where floor/round/hash change).
    pub fn point(&mut self) -> f32 {
        match self.next_u64() % 8 {
            0 => self.range(-1000.0, 1000.0),
            1 => (self.range(-50.0, 50.0)).round(),
            2 => (self.range(-50.0, 50.0)).round() + 0.5,
            3 => self.range(-10.0, 10.0),
            4 => 0.0,
            _ => self.range(-2.0, 2.0),
        }
    }
}

/// SPEC §9: 1e-5 relative or 1e-6 absolute, whichever is larger; NaN matches
/// NaN and infinities must match exactly.
pub fn close(got: f32, want: f32) -> bool {
    if want.is_nan() || got.is_nan() {
        return want.is_nan() && got.is_nan();
    }
    if want.is_infinite() || got.is_infinite() {
        return got == want;
    }
    (got - want).abs() <= (1e-5 * want.abs()).max(1e-6)
}

/// The point counts every comparison runs at (0, tails, and a long batch).
pub const COUNTS: [usize; 5] = [0, 1, 5, 7, 1000];

/// The reference interpreter's result components at each point.
pub fn interp(function: &Function, params: &ParamValues, u: &[f32], v: &[f32]) -> Vec<Vec<f32>> {
    let mut it = Interpreter::new(function, params).expect("interpreter accepts the function");
    u.iter()
        .zip(v)
        .map(|(&u, &v)| {
            it.eval(&[Value::Float(u), Value::Float(v)])
                .expect("interpreter evaluates")
                .components()
                .to_vec()
        })
        .collect()
}
