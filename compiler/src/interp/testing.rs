//! A small IR builder for tests (until the front end produces IR).
//!
//! `push` adds an expression *and* its `Stmt::Eval` to the block being built,
//! so valid IR is the easy case; `expr_only` adds an expression without an
//! `Eval`, for verifier tests that need malformed IR.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::ir::{
    BinaryOp, Block, Builtin, Expr, ExprId, ExprKind, Function, Literal, Local, LocalId, Span,
    Stmt, Type, UnaryOp,
};

pub(crate) struct FnBuilder {
    pub f: Function,
    /// Blocks being built; the last is current, the first the function body.
    blocks: Vec<Block>,
}

impl FnBuilder {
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
        }
    }

    /// `(u: float, v: float) -> ret_ty`.
    pub fn entry(name: &str, ret_ty: Type) -> Self {
        Self::new(name, &[("u", Type::Float), ("v", Type::Float)], ret_ty)
    }

    pub fn local(&mut self, name: &str, ty: Type) -> LocalId {
        self.f.locals.push(Local {
            name: name.to_string(),
            ty,
            span: Span::default(),
        });
        LocalId(self.f.locals.len() as u32 - 1)
    }

    pub fn expr_only(&mut self, kind: ExprKind, ty: Type) -> ExprId {
        self.f.exprs.push(Expr {
            kind,
            ty,
            span: Span::default(),
            name: None,
        });
        ExprId(self.f.exprs.len() as u32 - 1)
    }

    pub fn stmt(&mut self, stmt: Stmt) {
        self.blocks.last_mut().unwrap().push(stmt);
    }

    pub fn push(&mut self, kind: ExprKind, ty: Type) -> ExprId {
        let id = self.expr_only(kind, ty);
        self.stmt(Stmt::Eval(id));
        id
    }

    pub fn name(&mut self, id: ExprId, name: &str) {
        self.f.exprs[id.index()].name = Some(name.to_string());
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

    pub fn arg(&mut self, n: u32) -> ExprId {
        let ty = self.f.args[n as usize].1;
        self.push(ExprKind::Arg(n), ty)
    }

    pub fn unary(&mut self, op: UnaryOp, x: ExprId) -> ExprId {
        let ty = self.f.ty(x);
        self.push(ExprKind::Unary(op, x), ty)
    }

    /// Arithmetic takes the operands' type, comparisons and logic give bool.
    pub fn binary(&mut self, op: BinaryOp, a: ExprId, b: ExprId) -> ExprId {
        let ty = if op.is_comparison() || matches!(op, BinaryOp::And | BinaryOp::Or) {
            Type::Bool
        } else {
            self.f.ty(a)
        };
        self.push(ExprKind::Binary(op, a, b), ty)
    }

    pub fn builtin(&mut self, b: Builtin, operands: &[ExprId], ty: Type) -> ExprId {
        self.push(ExprKind::Builtin(b, operands.to_vec()), ty)
    }

    pub fn compose(&mut self, parts: &[ExprId]) -> ExprId {
        let ty = Type::float_of_width(parts.len()).unwrap();
        self.push(ExprKind::Compose(parts.to_vec()), ty)
    }

    pub fn load(&mut self, local: LocalId) -> ExprId {
        let ty = self.f.locals[local.index()].ty;
        self.push(ExprKind::Load(local), ty)
    }

    pub fn store(&mut self, local: LocalId, value: ExprId) {
        self.stmt(Stmt::Store { local, value });
    }

    fn block(&mut self, build: impl FnOnce(&mut Self)) -> Block {
        self.blocks.push(Vec::new());
        build(self);
        self.blocks.pop().unwrap()
    }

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

    pub fn finish(mut self, result: ExprId) -> Function {
        assert_eq!(self.blocks.len(), 1, "unclosed block");
        self.f.body = self.blocks.pop().unwrap();
        self.f.result = result;
        self.f
    }
}
