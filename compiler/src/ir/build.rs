//! Building IR by hand: [`FnBuilder`] writes a flat [`Function`] statement by
//! statement.
//!
//! The front end produces IR through `sema::lower`; this builder is for
//! everything else that needs a function without source text: the tests of
//! every pass and back end (one builder, rather than one per test crate),
//! and tools that generate shaders programmatically. `push` adds an
//! expression *and* its `Stmt::Eval` to the block being built, so IR that
//! keeps the operands-before-users rule is the easy case; `expr_only` adds an
//! expression without one, for verifier tests that need malformed IR. The
//! builder checks nothing itself: run [`crate::valid::validate_function`] on
//! what it returns.

use crate::ir::{
    BinaryOp, Block, Builtin, Expr, ExprId, ExprKind, Function, Literal, Local, LocalId, Param,
    Span, Stmt, Type, UnaryOp,
};

/// Builds one flat IR function. Every expression gets its own one-byte span
/// (its index), so diagnostics about built IR point somewhere distinct.
pub struct FnBuilder {
    /// The function so far (its `body` is filled in by [`FnBuilder::finish`]).
    pub f: Function,
    /// Blocks being filled: the function body first, the innermost last.
    blocks: Vec<Block>,
    /// The module's param types, when given (for [`FnBuilder::declared_param`]).
    param_types: Vec<Type>,
}

impl FnBuilder {
    /// `fn name(args…) -> ret_ty`.
    pub fn new(name: &str, args: &[(&str, Type)], ret_ty: Type) -> Self {
        FnBuilder {
            f: Function {
                name: name.to_string(),
                args: args.iter().map(|(n, t)| (n.to_string(), *t)).collect(),
                locals: Vec::new(),
                exprs: Vec::new(),
                body: Vec::new(),
                result: ExprId(0),
                ret_ty,
                span: Span::default(),
            },
            blocks: vec![Vec::new()],
            param_types: Vec::new(),
        }
    }

    /// Records the module's params, so [`FnBuilder::declared_param`] knows
    /// their types.
    pub fn with_params(mut self, params: &[Param]) -> Self {
        self.param_types = params.iter().map(|p| p.ty).collect();
        self
    }

    /// An entry point's shape: `fn name(u: float, v: float) -> ret_ty`.
    pub fn entry(name: &str, ret_ty: Type) -> Self {
        Self::new(name, &[("u", Type::Float), ("v", Type::Float)], ret_ty)
    }

    /// The type of an expression already built (`Float` for an id not yet
    /// built, which the verifier then reports).
    pub fn ty(&self, id: ExprId) -> Type {
        self.f.exprs.get(id.index()).map_or(Type::Float, |e| e.ty)
    }

    /// Adds an expression without evaluating it anywhere.
    pub fn expr_only(&mut self, kind: ExprKind, ty: Type) -> ExprId {
        let id = ExprId(self.f.exprs.len() as u32);
        self.f.exprs.push(Expr {
            kind,
            ty,
            span: Span::new(id.index(), id.index() + 1),
            name: None,
        });
        id
    }

    /// Appends a statement to the block being built.
    pub fn stmt(&mut self, stmt: Stmt) {
        match self.blocks.last_mut() {
            Some(block) => block.push(stmt),
            None => self.f.body.push(stmt),
        }
    }

    /// Adds an expression and its `Stmt::Eval`.
    pub fn push(&mut self, kind: ExprKind, ty: Type) -> ExprId {
        let id = self.expr_only(kind, ty);
        self.stmt(Stmt::Eval(id));
        id
    }

    /// Gives an expression a source-level name (what the printer and the
    /// back ends use for it).
    pub fn named(&mut self, id: ExprId, name: &str) -> ExprId {
        if let Some(expr) = self.f.exprs.get_mut(id.index()) {
            expr.name = Some(name.to_string());
        }
        id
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

    /// Argument `n` of the function.
    pub fn arg(&mut self, n: u32) -> ExprId {
        let ty = self.f.args.get(n as usize).map_or(Type::Float, |a| a.1);
        self.push(ExprKind::Arg(n), ty)
    }

    /// An entry point's first argument.
    pub fn u(&mut self) -> ExprId {
        self.push(ExprKind::Arg(0), Type::Float)
    }

    /// An entry point's second argument.
    pub fn v(&mut self) -> ExprId {
        self.push(ExprKind::Arg(1), Type::Float)
    }

    /// Module param `index`, of type `ty`.
    pub fn param(&mut self, index: u32, ty: Type) -> ExprId {
        self.push(ExprKind::Param(index), ty)
    }

    /// Module param `index`, of the type [`FnBuilder::with_params`] gave it.
    pub fn declared_param(&mut self, index: u32) -> ExprId {
        let ty = self.param_types.get(index as usize).copied();
        self.param(index, ty.unwrap_or(Type::Float))
    }

    pub fn unary(&mut self, op: UnaryOp, x: ExprId) -> ExprId {
        let ty = self.ty(x);
        self.push(ExprKind::Unary(op, x), ty)
    }

    pub fn neg(&mut self, x: ExprId) -> ExprId {
        self.unary(UnaryOp::Neg, x)
    }

    pub fn not(&mut self, x: ExprId) -> ExprId {
        self.unary(UnaryOp::Not, x)
    }

    /// Arithmetic takes the operands' type; comparisons and logic give bool.
    pub fn binary(&mut self, op: BinaryOp, a: ExprId, b: ExprId) -> ExprId {
        let ty = if op.is_comparison() || matches!(op, BinaryOp::And | BinaryOp::Or) {
            Type::Bool
        } else {
            self.ty(a)
        };
        self.push(ExprKind::Binary(op, a, b), ty)
    }

    pub fn add(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.binary(BinaryOp::Add, a, b)
    }

    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.binary(BinaryOp::Sub, a, b)
    }

    pub fn mul(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.binary(BinaryOp::Mul, a, b)
    }

    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.binary(BinaryOp::Div, a, b)
    }

    /// A builtin call with an explicit result type.
    pub fn builtin(&mut self, builtin: Builtin, operands: &[ExprId], ty: Type) -> ExprId {
        self.push(ExprKind::Builtin(builtin, operands.to_vec()), ty)
    }

    /// A builtin call whose result type follows from its operands: scalar
    /// for the reductions, the hash's width for hashes, the last operand's
    /// type for `step` and `smoothstep` (the value being stepped), otherwise
    /// the first operand's.
    pub fn call(&mut self, builtin: Builtin, operands: &[ExprId]) -> ExprId {
        let first = operands.first().map_or(Type::Float, |&x| self.ty(x));
        let ty = match builtin {
            Builtin::Dot | Builtin::Length | Builtin::Distance | Builtin::Hash => Type::Float,
            Builtin::Hash2 => Type::Vec2,
            Builtin::Hash3 => Type::Vec3,
            Builtin::Step | Builtin::Smoothstep => operands.last().map_or(first, |&x| self.ty(x)),
            _ => first,
        };
        self.builtin(builtin, operands, ty)
    }

    /// `cond ? accept : reject`.
    pub fn select(&mut self, cond: ExprId, accept: ExprId, reject: ExprId) -> ExprId {
        let ty = self.ty(accept);
        self.push(
            ExprKind::Select {
                cond,
                accept,
                reject,
            },
            ty,
        )
    }

    /// A scalar repeated into vector type `ty`.
    pub fn splat(&mut self, x: ExprId, ty: Type) -> ExprId {
        self.push(ExprKind::Splat(x), ty)
    }

    /// A float vector from 2 to 4 scalars (any other count is typed `Float`,
    /// which the verifier rejects).
    pub fn compose(&mut self, parts: &[ExprId]) -> ExprId {
        let ty = Type::float_of_width(parts.len()).unwrap_or(Type::Float);
        self.push(ExprKind::Compose(parts.to_vec()), ty)
    }

    /// Component `k` of a float vector.
    pub fn extract(&mut self, v: ExprId, k: u8) -> ExprId {
        self.push(ExprKind::Extract(v, k), Type::Float)
    }

    pub fn swizzle(&mut self, v: ExprId, components: &[u8]) -> ExprId {
        let ty = Type::float_of_width(components.len()).unwrap_or(Type::Float);
        self.push(ExprKind::Swizzle(v, components.to_vec()), ty)
    }

    /// A conversion (`float(i)`, `int(x)`, …) to `to`.
    pub fn convert(&mut self, x: ExprId, to: Type) -> ExprId {
        self.push(ExprKind::Convert(x), to)
    }

    /// A new local variable (a `var` or a loop counter).
    pub fn local(&mut self, name: &str, ty: Type) -> LocalId {
        self.f.locals.push(Local {
            name: name.to_string(),
            ty,
            span: Span::default(),
        });
        LocalId(self.f.locals.len() as u32 - 1)
    }

    pub fn load(&mut self, local: LocalId) -> ExprId {
        let ty = self
            .f
            .locals
            .get(local.index())
            .map_or(Type::Float, |l| l.ty);
        self.push(ExprKind::Load(local), ty)
    }

    pub fn store(&mut self, local: LocalId, value: ExprId) {
        self.stmt(Stmt::Store { local, value });
    }

    /// The statements `build` adds, as a block of their own.
    fn block(&mut self, build: impl FnOnce(&mut Self)) -> Block {
        self.blocks.push(Vec::new());
        build(self);
        self.blocks.pop().unwrap_or_default()
    }

    /// `if cond { accept } else { reject }`.
    pub fn if_else(
        &mut self,
        cond: ExprId,
        accept: impl FnOnce(&mut Self),
        reject: impl FnOnce(&mut Self),
    ) {
        let accept = self.block(accept);
        let reject = self.block(reject);
        self.stmt(Stmt::If {
            cond,
            accept,
            reject,
            span: Span::default(),
        });
    }

    /// `for counter in start..end { body }`.
    pub fn for_loop(
        &mut self,
        counter: LocalId,
        start: ExprId,
        end: ExprId,
        body: impl FnOnce(&mut Self),
    ) {
        let body = self.block(body);
        self.stmt(Stmt::Loop {
            counter,
            start,
            end,
            body,
            span: Span::default(),
        });
    }

    /// `for name in start..end { body(counter) }`, with a new `int` counter.
    pub fn for_range(
        &mut self,
        name: &str,
        start: ExprId,
        end: ExprId,
        body: impl FnOnce(&mut Self, LocalId),
    ) {
        let counter = self.local(name, Type::Int);
        self.for_loop(counter, start, end, |b| body(b, counter));
    }

    /// The function, returning `result`.
    pub fn finish(mut self, result: ExprId) -> Function {
        // Blocks only nest inside `block`, so the body is the one left.
        let mut body = std::mem::take(&mut self.f.body);
        body.extend(self.blocks.drain(..).flatten());
        self.f.body = body;
        self.f.result = result;
        self.f
    }
}
