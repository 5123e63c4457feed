//! The typed tree: the AST after name resolution, overload resolution and
//! type checking, with every implicit conversion made explicit.
//!
//! It is the input of lowering. Unlike the IR it still has calls, nested
//! blocks and `return`s, and vector-valued `Compose` components (evaluated
//! once each, then split), so lowering never duplicates a subexpression.

use crate::ir::{BinaryOp, Builtin, ConstValue, Literal, Span, Type, UnaryOp};

/// Index of a binding (parameter, `let`, `var`, loop variable) in [`TFn::vars`].
pub type VarId = usize;
/// Index of a function in the program's function table.
pub type FnId = usize;

#[derive(Clone, Debug, PartialEq)]
pub struct TExpr {
    pub kind: TKind,
    pub ty: Type,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TKind {
    Lit(Literal),
    Var(VarId),
    Param(u32),
    Const(ConstValue),
    Unary(UnaryOp, Box<TExpr>),
    Binary(BinaryOp, Box<TExpr>, Box<TExpr>),
    /// A left-associative run of binary operations whose operands and results
    /// all have this expression's type: `first op1 e1 op2 e2 …`. Kept flat so
    /// a 50,000-term sum does not become a 50,000-deep tree.
    Chain(Box<TExpr>, Vec<(BinaryOp, TExpr)>),
    Select(Box<TExpr>, Box<TExpr>, Box<TExpr>),
    /// A float splatted to this expression's vector type.
    Splat(Box<TExpr>),
    /// Float and float-vector components whose widths sum to this type's.
    Compose(Vec<TExpr>),
    Extract(Box<TExpr>, u8),
    Swizzle(Box<TExpr>, Vec<u8>),
    Convert(Box<TExpr>),
    Builtin(Builtin, Vec<TExpr>),
    Call(FnId, Vec<TExpr>),
    /// A subexpression that failed to check (already reported).
    Error,
}

impl TExpr {
    pub fn error(span: Span) -> TExpr {
        TExpr {
            kind: TKind::Error,
            ty: Type::Float,
            span,
        }
    }

    pub fn is_error(&self) -> bool {
        matches!(self.kind, TKind::Error)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum TStmt {
    Let {
        var: VarId,
        value: TExpr,
    },
    /// Assign a `var`, whole or one component.
    Assign {
        var: VarId,
        component: Option<u8>,
        value: TExpr,
    },
    If {
        cond: TExpr,
        then: Vec<TStmt>,
        otherwise: Vec<TStmt>,
        span: Span,
    },
    For {
        var: VarId,
        start: TExpr,
        end: TExpr,
        body: Vec<TStmt>,
        span: Span,
    },
    Return(TExpr),
    Block(Vec<TStmt>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarKind {
    /// A function parameter (immutable).
    FnParam,
    Let,
    Var,
    /// A `for` loop variable (read-only).
    Loop,
}

#[derive(Clone, Debug, PartialEq)]
pub struct VarInfo {
    pub name: String,
    pub ty: Type,
    pub kind: VarKind,
    pub span: Span,
}

/// A checked function body.
#[derive(Clone, Debug, PartialEq)]
pub struct TFn {
    pub vars: Vec<VarInfo>,
    /// The parameters' bindings, in order.
    pub params: Vec<VarId>,
    pub body: Vec<TStmt>,
    pub ret: Type,
}
