//! Name resolution and type checking of expressions and function bodies.
//!
//! Checking never stops at the first error: a failed subexpression becomes
//! `TKind::Error`, which later checks accept silently, so one mistake gives
//! one diagnostic rather than a cascade.

use super::builtins::{self, ArgInfo, Callee, Sig};
use super::tast::*;
use super::{ConstEntry, Globals};
use crate::diag::{self, Diagnostic};
use crate::front::ast::{self, AssignOp, BinOp, Block, ExprKind, Stmt, UnOp};
use crate::interp::{self, Value};
use crate::ir::{BinaryOp, ConstValue, Literal, Span, Type, UnaryOp};
use crate::numeric;
use std::collections::HashMap;

/// A checked expression and, when it is a constant expression of int
/// literals, its int value (SPEC §2's int-literal rule: where a float is
/// expected it becomes that value as a float).
#[derive(Clone, Debug)]
pub struct Checked {
    pub e: TExpr,
    pub int_const: Option<i32>,
    /// For a `?:` whose arms are both int-literal forms: the same selection
    /// with float arms, used where a float is expected.
    pub float_form: Option<Box<TExpr>>,
}

impl Checked {
    fn plain(e: TExpr) -> Self {
        Checked {
            e,
            int_const: None,
            float_form: None,
        }
    }

    fn int_like(&self) -> bool {
        self.int_const.is_some() || self.float_form.is_some()
    }

    fn error(span: Span) -> Self {
        Checked::plain(TExpr::error(span))
    }

    fn is_error(&self) -> bool {
        self.e.is_error()
    }

    fn info(&self) -> ArgInfo {
        ArgInfo {
            ty: self.e.ty,
            int_const: self.int_like(),
        }
    }
}

/// What names may refer to in the expression being checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Context {
    /// A function body: locals, params, consts, all calls.
    Function,
    /// A const value or param default: consts and builtins only.
    Constant,
}

pub struct Checker<'g> {
    g: &'g Globals,
    pub diags: Vec<Diagnostic>,
    pub vars: Vec<VarInfo>,
    /// The bindings of each open scope, outermost first, in declaration
    /// order (the order "did you mean" candidates are offered in).
    scopes: Vec<Vec<(String, VarId)>>,
    /// Name → its bindings in the open scopes, innermost last, each with
    /// the depth of its scope: resolving a name or spotting a duplicate is
    /// one hash lookup, not a scan of every binding in scope (which made
    /// N unknown names among N lets quadratic).
    bindings: HashMap<String, Vec<(usize, VarId)>>,
    ret: Type,
    ctx: Context,
    /// Calls to user functions made by this body, for the recursion check.
    pub calls: Vec<(FnId, Span)>,
}

fn lit(l: Literal, span: Span) -> TExpr {
    TExpr {
        kind: TKind::Lit(l),
        ty: l.ty(),
        span,
    }
}

fn float_lit(x: f32, span: Span) -> TExpr {
    lit(Literal::Float(x), span)
}

fn swizzle_index(c: char) -> Option<(u8, u8)> {
    // (index, set): set 0 is xyzw, set 1 is rgba.
    match c {
        'x' => Some((0, 0)),
        'y' => Some((1, 0)),
        'z' => Some((2, 0)),
        'w' => Some((3, 0)),
        'r' => Some((0, 1)),
        'g' => Some((1, 1)),
        'b' => Some((2, 1)),
        'a' => Some((3, 1)),
        _ => None,
    }
}

fn binary_op(op: BinOp) -> BinaryOp {
    match op {
        BinOp::Or => BinaryOp::Or,
        BinOp::And => BinaryOp::And,
        BinOp::Eq => BinaryOp::Eq,
        BinOp::Ne => BinaryOp::Ne,
        BinOp::Lt => BinaryOp::Lt,
        BinOp::Le => BinaryOp::Le,
        BinOp::Gt => BinaryOp::Gt,
        BinOp::Ge => BinaryOp::Ge,
        BinOp::Add => BinaryOp::Add,
        BinOp::Sub => BinaryOp::Sub,
        BinOp::Mul => BinaryOp::Mul,
        BinOp::Div => BinaryOp::Div,
        BinOp::Mod => BinaryOp::Mod,
    }
}

/// Folds an int-literal constant with the run-time int semantics (wrapping,
/// floored `/` and `%`), as WGSL folds its abstract ints.
fn fold_int(op: BinOp, a: i32, b: i32) -> Option<i32> {
    match op {
        BinOp::Add => Some(a.wrapping_add(b)),
        BinOp::Sub => Some(a.wrapping_sub(b)),
        BinOp::Mul => Some(a.wrapping_mul(b)),
        BinOp::Div => Some(numeric::int_div(a, b)),
        BinOp::Mod => Some(numeric::int_mod(a, b)),
        _ => None,
    }
}

/// An int builtin (or `mod`) of int constants, evaluated as at run time.
fn fold_int_call(callee: Callee, args: &[i32]) -> Option<i32> {
    match callee {
        Callee::Op(BinaryOp::Mod) => match args {
            [a, b] => Some(numeric::int_mod(*a, *b)),
            _ => None,
        },
        Callee::Builtin(b) => {
            let values: Vec<Value> = args.iter().map(|&i| Value::Int(i)).collect();
            match interp::eval_builtin(b, &values, Type::Int) {
                Ok(Value::Int(i)) => Some(i),
                _ => None,
            }
        }
        _ => None,
    }
}

/// How many "did you mean" searches one compilation makes.
///
/// A search compares the unknown name with every candidate in scope (an
/// edit distance each), so searching for every error made a report of N
/// unknown names among N names quadratic: 20,000 `let aI = zz;` took 55 s,
/// 8,000 calls of an unknown function among 8,000 functions 12 s. Counting
/// the same unknown name once would not do (N different typos cost the
/// same), and bounding the candidates would drop the right one. Instead only
/// the first searches run: a report renders only its first
/// [`diag::MAX_RENDERED`] diagnostics (JSON output carries no help at all),
/// so with this many every unknown name that is shown still gets its
/// suggestion, and the work is at most this many passes over the names.
pub const MAX_SUGGESTION_SEARCHES: usize = diag::MAX_RENDERED;

/// The longest unknown name that gets a "did you mean" search; candidates
/// are then at most a third longer, so one comparison is bounded too.
pub const MAX_SUGGESTED_NAME_BYTES: usize = 64;

/// [`diag::suggest`] for an unknown name, within the compilation's budget of
/// [`MAX_SUGGESTION_SEARCHES`] (counted in `g`, which every checker of one
/// compilation shares; errors are reported in the order they are found).
fn suggest<'a>(
    g: &Globals,
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let searches = g.suggestion_searches.get();
    // An edit distance costs the product of the two lengths: a 520,000-
    // character unknown name against its 520,000-character neighbour hung
    // `check` (audit). Nobody mistypes a name that long.
    if searches >= MAX_SUGGESTION_SEARCHES || name.len() > MAX_SUGGESTED_NAME_BYTES {
        return None;
    }
    g.suggestion_searches.set(searches + 1);
    // `diag::suggest` accepts an edit distance of at most a third of the
    // name's length, and the distance is at least the difference in
    // length: candidates further apart in length cannot win, so skip them
    // before paying for their edit distance.
    let len = name.chars().count();
    let limit = len / 3;
    let mut examined: u64 = 0;
    let near = candidates
        .into_iter()
        .inspect(|_| examined += 1)
        .filter(|c| c.chars().count().abs_diff(len) <= limit);
    let found = diag::suggest(name, near);
    g.suggestion_candidates
        .set(g.suggestion_candidates.get().saturating_add(examined));
    found
}

impl<'g> Checker<'g> {
    pub fn new(g: &'g Globals, ret: Type, ctx: Context) -> Self {
        Checker {
            g,
            diags: Vec::new(),
            vars: Vec::new(),
            scopes: vec![Vec::new()],
            bindings: HashMap::new(),
            ret,
            ctx,
            calls: Vec::new(),
        }
    }

    fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    // ----- scopes ---------------------------------------------------------

    /// Declares a binding in the innermost scope, reporting a duplicate.
    pub fn declare(&mut self, name: &ast::Ident, ty: Type, kind: VarKind) -> VarId {
        let id = self.vars.len();
        let depth = self.scopes.len();
        let same_block = self
            .bindings
            .get(&name.name)
            .and_then(|b| b.last())
            .filter(|&&(d, _)| d == depth)
            .map(|&(_, prev)| prev);
        if let Some(prev) = same_block {
            let prev_span = self.vars.get(prev).map(|v| v.span).unwrap_or(name.span);
            self.err(
                Diagnostic::error(
                    format!("`{}` is already declared in this block", name.name),
                    name.span,
                    "declared again here",
                )
                .with_secondary(prev_span, "first declared here")
                .with_help("use another name, or assign with `=` if it is a `var`"),
            );
        }
        self.vars.push(VarInfo {
            name: name.name.clone(),
            ty,
            kind,
            span: name.span,
        });
        if let Some(scope) = self.scopes.last_mut() {
            scope.push((name.name.clone(), id));
            self.bindings
                .entry(name.name.clone())
                .or_default()
                .push((depth, id));
        }
        id
    }

    fn lookup_var(&self, name: &str) -> Option<VarId> {
        self.bindings
            .get(name)
            .and_then(|b| b.last())
            .map(|&(_, id)| id)
    }

    /// Every name a value may be read from here: locals (outermost first),
    /// consts, params.
    fn visible_names(&self) -> impl Iterator<Item = &str> {
        self.scopes
            .iter()
            .flat_map(|s| s.iter().map(|(n, _)| n.as_str()))
            .chain(self.g.consts.keys().map(String::as_str))
            .chain(self.g.params.iter().map(|p| p.name.as_str()))
    }

    // ----- coercions ------------------------------------------------------

    /// The expression as type `want`, applying the int-literal rule (and,
    /// with `splat`, a float standing for a vector). `None` when impossible.
    /// Takes the expression by value (cloning would make long operator runs
    /// quadratic) and gives it back unchanged when it cannot convert.
    fn convert(&self, c: Checked, want: Type, splat: bool) -> Result<TExpr, Checked> {
        let span = c.e.span;
        if c.e.ty == want || c.is_error() {
            return Ok(c.e);
        }
        let to_float = want == Type::Float && c.int_like();
        let to_vector = splat && want.is_vector() && (c.int_like() || c.e.ty == Type::Float);
        if !to_float && !to_vector {
            return Err(c);
        }
        let as_float = match (c.int_const, c.float_form) {
            (Some(v), _) => float_lit(v as f32, span),
            (None, Some(f)) => *f,
            (None, None) => c.e,
        };
        if to_float {
            return Ok(as_float);
        }
        Ok(TExpr {
            kind: TKind::Splat(Box::new(as_float)),
            ty: want,
            span,
        })
    }

    /// Converts for an assignment, `let x: T`, a return: reports a mismatch.
    pub fn expect(&mut self, c: Checked, want: Type, what: &str) -> TExpr {
        let c = match self.convert(c, want, false) {
            Ok(e) => return e,
            Err(c) => c,
        };
        let mut d = Diagnostic::error(
            format!(
                "mismatched types: {what} expects `{want}`, found `{}`",
                c.e.ty
            ),
            c.e.span,
            format!("this is `{}`", c.e.ty),
        );
        if want == Type::Float && c.e.ty == Type::Int {
            d = d.with_help("convert an int variable with `float(...)`");
        } else if want == Type::Int && c.e.ty == Type::Float {
            d = d.with_help("convert with `int(...)` (truncates toward zero)");
        } else if want.is_vector() && c.e.ty == Type::Float {
            d = d.with_help(format!("splat it with `{want}(...)`"));
        }
        self.err(d);
        TExpr::error(c.e.span)
    }

    // ----- expressions ----------------------------------------------------

    pub fn expr(&mut self, e: &ast::Expr) -> Checked {
        let span = e.span;
        match &e.kind {
            ExprKind::Error => Checked::error(span),
            ExprKind::Int(text) => self.int_literal(text, span, false),
            ExprKind::Float(text) => match text.parse::<f32>() {
                Ok(v) if v.is_finite() => Checked::plain(float_lit(v, span)),
                _ => {
                    self.err(Diagnostic::error(
                        "float literal out of range",
                        span,
                        "larger than the largest f32",
                    ));
                    Checked::error(span)
                }
            },
            ExprKind::Bool(b) => Checked::plain(lit(Literal::Bool(*b), span)),
            ExprKind::Name(id) => self.name(id),
            ExprKind::Unary(op, inner) => self.unary(*op, inner, span),
            ExprKind::Chain(first, rest) => {
                let mut acc = self.expr(first);
                for (op, op_span, rhs) in rest {
                    let r = self.expr(rhs);
                    acc = self.binary(*op, *op_span, acc, r);
                    acc.e = flatten(acc.e);
                }
                acc
            }
            ExprKind::Ternary(c, a, b) => self.ternary(c, a, b, span),
            ExprKind::Call(callee, args) => self.call(callee, args, span),
            ExprKind::Swizzle(base, field) => self.swizzle(base, field, span),
        }
    }

    fn int_literal(&mut self, text: &str, span: Span, negated: bool) -> Checked {
        let value = text
            .parse::<i64>()
            .ok()
            .filter(|v| *v <= i64::from(i32::MAX) || (negated && *v == i64::from(i32::MAX) + 1));
        match value {
            Some(v) => {
                let v = if negated { -v } else { v };
                Checked {
                    e: lit(Literal::Int(v as i32), span),
                    int_const: Some(v as i32),
                    float_form: None,
                }
            }
            None => {
                self.err(
                    Diagnostic::error(
                        "integer literal out of range",
                        span,
                        "does not fit in an i32",
                    )
                    .with_help("ints are 32-bit: -2147483648..2147483647; use a float literal (`1e10`) for large values"),
                );
                Checked::error(span)
            }
        }
    }

    fn name(&mut self, id: &ast::Ident) -> Checked {
        let span = id.span;
        if let Some(var) = self.lookup_var(&id.name) {
            let ty = self.vars.get(var).map_or(Type::Float, |v| v.ty);
            return Checked::plain(TExpr {
                kind: TKind::Var(var),
                ty,
                span,
            });
        }
        if let Some(entry) = self.g.consts.get(&id.name) {
            return match entry {
                ConstEntry::Value(v) => {
                    let ty = v.ty();
                    // An int const is a constant expression of int literals
                    // (consts fold from literals and other consts), so the
                    // int-literal rule applies to it.
                    let int_const = match v {
                        ConstValue::Int(i) => Some(*i),
                        _ => None,
                    };
                    Checked {
                        e: TExpr {
                            kind: TKind::Const(v.clone()),
                            ty,
                            span,
                        },
                        int_const,
                        float_form: None,
                    }
                }
                ConstEntry::Failed => Checked::error(span),
            };
        }
        if self.ctx == Context::Constant && self.g.param_names.contains(&id.name) {
            self.err(
                Diagnostic::error(
                    format!("`{}` is a param, not a constant", id.name),
                    span,
                    "params are not known at compile time",
                )
                .with_help("param defaults, ranges and consts may use only literals and consts"),
            );
            return Checked::error(span);
        }
        if let Some(&index) = self.g.param_index.get(&id.name) {
            if self.ctx == Context::Constant {
                self.err(
                    Diagnostic::error(
                        format!("`{}` is a param, not a constant", id.name),
                        span,
                        "params are not known at compile time",
                    )
                    .with_help(
                        "param defaults, ranges and consts may use only literals and consts",
                    ),
                );
                return Checked::error(span);
            }
            let ty = self.g.params.get(index).map_or(Type::Float, |p| p.ty);
            return Checked::plain(TExpr {
                kind: TKind::Param(index as u32),
                ty,
                span,
            });
        }
        if self.g.param_names.contains(&id.name) {
            // A declared param whose declaration failed (its default, type
            // or range): that error is already reported, so a use of it is
            // not a second one.
            return Checked::error(span);
        }
        let mut d = Diagnostic::error(
            format!("cannot find `{}` in this scope", id.name),
            span,
            "not found",
        );
        if let Some(s) = suggest(self.g, &id.name, self.visible_names()) {
            d = d.with_help(format!("did you mean `{s}`?"));
        } else if self.g.fns_by_name.contains_key(&id.name)
            || builtins::builtin_sigs(&id.name).is_some()
        {
            d = d.with_help(format!("`{}` is a function: call it with `(...)`", id.name));
        }
        self.err(d);
        Checked::error(span)
    }

    fn unary(&mut self, op: UnOp, inner: &ast::Expr, span: Span) -> Checked {
        if let (UnOp::Neg, ExprKind::Int(text)) = (op, &inner.kind) {
            // `-2147483648` is a literal, not the negation of an overflow.
            let mut c = self.int_literal(text, span, true);
            c.e.span = span;
            return c;
        }
        let c = self.expr(inner);
        if c.is_error() {
            return Checked::error(span);
        }
        match op {
            UnOp::Neg if c.e.ty != Type::Bool => Checked {
                int_const: c.int_const.map(i32::wrapping_neg),
                float_form: None,
                e: TExpr {
                    ty: c.e.ty,
                    kind: TKind::Unary(UnaryOp::Neg, Box::new(c.e)),
                    span,
                },
            },
            UnOp::Not if c.e.ty == Type::Bool => Checked::plain(TExpr {
                ty: Type::Bool,
                kind: TKind::Unary(UnaryOp::Not, Box::new(c.e)),
                span,
            }),
            UnOp::Neg => {
                self.err(
                    Diagnostic::error(
                        "cannot negate a `bool`",
                        span,
                        "`-` takes int, float or vectors",
                    )
                    .with_help("use `!` for logical not"),
                );
                Checked::error(span)
            }
            UnOp::Not => {
                self.err(Diagnostic::error(
                    format!("`!` takes a bool, found `{}`", c.e.ty),
                    span,
                    "not a bool",
                ));
                Checked::error(span)
            }
        }
    }

    fn mismatch(
        &mut self,
        op: BinOp,
        op_span: Span,
        l: (Type, Span),
        r: (Type, Span),
        why: &str,
    ) -> Checked {
        let mut d = Diagnostic::error(
            format!("cannot apply `{}` to `{}` and `{}`", op.symbol(), l.0, r.0),
            op_span,
            why.to_string(),
        )
        .with_secondary(l.1, format!("`{}`", l.0))
        .with_secondary(r.1, format!("`{}`", r.0));
        let int_float = |a: Type, b: Type| a == Type::Int && (b.is_floatlike());
        if int_float(l.0, r.0) || int_float(r.0, l.0) {
            d = d.with_help("an int variable needs `float(...)` to mix with floats");
        }
        self.err(d);
        Checked::error(l.1.to(r.1))
    }

    pub fn binary(&mut self, op: BinOp, op_span: Span, l: Checked, r: Checked) -> Checked {
        let span = l.e.span.to(r.e.span);
        if l.is_error() || r.is_error() {
            return Checked::error(span);
        }
        let (lt, rt) = (l.e.ty, r.e.ty);
        let (li, ri) = ((lt, l.e.span), (rt, r.e.span));
        let ir_op = binary_op(op);
        let make = |a: TExpr, b: TExpr, ty: Type| TExpr {
            kind: TKind::Binary(ir_op, Box::new(a), Box::new(b)),
            ty,
            span,
        };
        match op {
            BinOp::And | BinOp::Or => {
                if lt == Type::Bool && rt == Type::Bool {
                    Checked::plain(make(l.e, r.e, Type::Bool))
                } else {
                    self.mismatch(op, op_span, li, ri, "takes two bools")
                }
            }
            BinOp::Eq | BinOp::Ne | BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
                let equality = matches!(op, BinOp::Eq | BinOp::Ne);
                if lt.is_vector() || rt.is_vector() {
                    return self.mismatch(op, op_span, li, ri, "comparisons take scalars");
                }
                if lt == rt && (lt != Type::Bool || equality) {
                    return Checked::plain(make(l.e, r.e, Type::Bool));
                }
                if lt == Type::Bool || rt == Type::Bool {
                    return self.mismatch(op, op_span, li, ri, "operands of different types");
                }
                match (
                    self.convert(l, Type::Float, false),
                    self.convert(r, Type::Float, false),
                ) {
                    (Ok(a), Ok(b)) => Checked::plain(make(a, b, Type::Bool)),
                    _ => self.mismatch(op, op_span, li, ri, "operands of different types"),
                }
            }
            BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Mod => {
                if lt == Type::Bool || rt == Type::Bool {
                    return self.mismatch(op, op_span, li, ri, "arithmetic on a bool");
                }
                if lt == Type::Int && rt == Type::Int {
                    let int_const = match (l.int_const, r.int_const) {
                        (Some(a), Some(b)) => fold_int(op, a, b),
                        _ => None,
                    };
                    return Checked {
                        e: make(l.e, r.e, Type::Int),
                        int_const,
                        float_form: None,
                    };
                }
                // Float arithmetic: the wider operand decides the type.
                let ty = if lt.is_vector() {
                    lt
                } else if rt.is_vector() {
                    rt
                } else {
                    Type::Float
                };
                if lt.is_vector() && rt.is_vector() && lt != rt {
                    return self.mismatch(op, op_span, li, ri, "operands of different types");
                }
                match (self.convert(l, ty, true), self.convert(r, ty, true)) {
                    (Ok(a), Ok(b)) => Checked::plain(make(a, b, ty)),
                    _ => self.mismatch(op, op_span, li, ri, "operands of different types"),
                }
            }
        }
    }

    fn ternary(&mut self, c: &ast::Expr, a: &ast::Expr, b: &ast::Expr, span: Span) -> Checked {
        let cond = self.expr(c);
        let a = self.expr(a);
        let b = self.expr(b);
        if cond.is_error() || a.is_error() || b.is_error() {
            return Checked::error(span);
        }
        let cond = self.expect(cond, Type::Bool, "the condition of `?:`");
        let (at, bt) = (a.e.ty, b.e.ty);
        let ty = if at == bt || (at == Type::Float && b.int_like()) {
            at
        } else if bt == Type::Float && a.int_like() {
            bt
        } else {
            self.err(
                Diagnostic::error(
                    format!("the arms of `?:` have different types: `{at}` and `{bt}`"),
                    span,
                    "both arms must have one type",
                )
                .with_secondary(a.e.span, format!("`{at}`"))
                .with_secondary(b.e.span, format!("`{bt}`")),
            );
            return Checked::error(span);
        };
        // Int-literal arms keep a float twin, for `let t: float = c ? 1 : 2;`.
        let float_form = if ty == Type::Int && a.int_like() && b.int_like() {
            match (
                self.convert(a.clone(), Type::Float, false),
                self.convert(b.clone(), Type::Float, false),
            ) {
                (Ok(fa), Ok(fb)) => Some(Box::new(TExpr {
                    kind: TKind::Select(Box::new(cond.clone()), Box::new(fa), Box::new(fb)),
                    ty: Type::Float,
                    span,
                })),
                _ => None,
            }
        } else {
            None
        };
        let (Ok(ae), Ok(be)) = (self.convert(a, ty, false), self.convert(b, ty, false)) else {
            return Checked::error(span);
        };
        Checked {
            e: TExpr {
                kind: TKind::Select(Box::new(cond), Box::new(ae), Box::new(be)),
                ty,
                span,
            },
            int_const: None,
            float_form,
        }
    }

    fn swizzle(&mut self, base: &ast::Expr, field: &ast::Ident, span: Span) -> Checked {
        let b = self.expr(base);
        if b.is_error() {
            return Checked::error(span);
        }
        let Some(indices) = self.swizzle_indices(field, b.e.ty) else {
            return Checked::error(span);
        };
        if let [only] = indices.as_slice() {
            return Checked::plain(TExpr {
                kind: TKind::Extract(Box::new(b.e), *only),
                ty: Type::Float,
                span,
            });
        }
        let ty = Type::float_of_width(indices.len()).unwrap_or(Type::Float);
        Checked::plain(TExpr {
            kind: TKind::Swizzle(Box::new(b.e), indices),
            ty,
            span,
        })
    }

    /// Validates a swizzle on a value of type `base`, reporting problems.
    fn swizzle_indices(&mut self, field: &ast::Ident, base: Type) -> Option<Vec<u8>> {
        if !base.is_vector() {
            self.err(Diagnostic::error(
                format!("`{base}` has no components to swizzle"),
                field.span,
                format!("`.{}` needs a vector", field.name),
            ));
            return None;
        }
        let mut indices = Vec::new();
        let mut set = None;
        for c in field.name.chars() {
            let Some((index, s)) = swizzle_index(c) else {
                self.err(Diagnostic::error(
                    format!("unknown swizzle component `{c}` in `.{}`", field.name),
                    field.span,
                    "components are x y z w or r g b a",
                ));
                return None;
            };
            if *set.get_or_insert(s) != s {
                self.err(Diagnostic::error(
                    format!("swizzle `.{}` mixes `xyzw` and `rgba`", field.name),
                    field.span,
                    "use one set of letters per swizzle",
                ));
                return None;
            }
            if usize::from(index) >= base.width() {
                self.err(Diagnostic::error(
                    format!("`{base}` has no component `{c}`"),
                    field.span,
                    format!("`{base}` has {} components", base.width()),
                ));
                return None;
            }
            indices.push(index);
        }
        if indices.len() > 4 {
            self.err(Diagnostic::error(
                format!("swizzle `.{}` is longer than 4 components", field.name),
                field.span,
                "at most 4",
            ));
            return None;
        }
        Some(indices)
    }

    fn call(&mut self, callee: &ast::Ident, args: &[ast::Expr], span: Span) -> Checked {
        let checked: Vec<Checked> = args.iter().map(|a| self.expr(a)).collect();
        if checked.iter().any(Checked::is_error) {
            return Checked::error(span);
        }
        match callee.name.as_str() {
            "vec2" | "vec3" | "vec4" => return self.construct_vector(callee, checked, span),
            "float" | "int" => return self.construct_scalar(callee, checked, span),
            _ => {}
        }
        let mut sigs: Vec<Sig> = Vec::new();
        if let Some(ids) = self.g.fns_by_name.get(&callee.name) {
            for &id in ids {
                if let Some(f) = self.g.fns.get(id) {
                    sigs.push(Sig {
                        callee: Callee::User(id),
                        params: f.params.clone(),
                        ret: f.ret,
                        splat: false,
                    });
                }
            }
        }
        if let Some(b) = builtins::builtin_sigs(&callee.name) {
            sigs.extend(b);
        }
        if sigs.is_empty() {
            let mut d = Diagnostic::error(
                format!("cannot find function `{}`", callee.name),
                callee.span,
                "not a builtin or a function of this file",
            );
            let g = self.g;
            let names = builtins::builtin_names()
                .map(|n| -> &'g str { n })
                .chain(g.fns_by_name.keys().map(String::as_str));
            if let Some(s) = suggest(g, &callee.name, names) {
                d = d.with_help(format!("did you mean `{s}`?"));
            }
            self.err(d);
            return Checked::error(span);
        }
        let infos: Vec<ArgInfo> = checked.iter().map(Checked::info).collect();
        let mut best: Option<(u32, usize)> = None;
        let mut tied = false;
        for (i, sig) in sigs.iter().enumerate() {
            if let Some(cost) = builtins::sig_cost(&infos, sig) {
                match best {
                    Some((c, _)) if c < cost => {}
                    Some((c, prev)) if c == cost => {
                        // A user function beats a builtin of the same cost.
                        let prev_user =
                            matches!(sigs.get(prev).map(|s| s.callee), Some(Callee::User(_)));
                        let this_user = matches!(sig.callee, Callee::User(_));
                        if this_user && !prev_user {
                            best = Some((cost, i));
                        } else if this_user == prev_user {
                            tied = true;
                        }
                    }
                    _ => {
                        best = Some((cost, i));
                        tied = false;
                    }
                }
            }
        }
        let arg_types: Vec<&str> = infos.iter().map(|a| a.ty.name()).collect();
        let Some((_, index)) = best else {
            let mut d = Diagnostic::error(
                format!(
                    "no overload of `{}` takes ({})",
                    callee.name,
                    arg_types.join(", ")
                ),
                span,
                "no matching signature",
            );
            for sig in sigs.iter().take(10) {
                d = d.with_note(format!(
                    "candidate: {}",
                    builtins::describe(&callee.name, sig)
                ));
            }
            if sigs.iter().any(|s| s.splat) {
                d = d.with_note(
                    "a float may stand for a vector argument of a componentwise builtin",
                );
            }
            if infos.iter().any(|a| a.ty == Type::Int && !a.int_const) {
                d = d.with_help("an int variable needs `float(...)` to be passed as a float");
            }
            self.err(d);
            return Checked::error(span);
        };
        if tied {
            self.err(Diagnostic::error(
                format!(
                    "ambiguous call to `{}` with ({})",
                    callee.name,
                    arg_types.join(", ")
                ),
                span,
                "more than one overload matches equally well",
            ));
            return Checked::error(span);
        }
        let Some(sig) = sigs.get(index).cloned() else {
            return Checked::error(span);
        };
        // An int builtin of int-literal constants is one too (`abs(-3)`,
        // `min(2, K)`): folded with the run-time semantics.
        let folded = if sig.ret == Type::Int && sig.params.iter().all(|&p| p == Type::Int) {
            let ints: Option<Vec<i32>> = checked.iter().map(|c| c.int_const).collect();
            ints.and_then(|ints| fold_int_call(sig.callee, &ints))
        } else {
            None
        };
        let mut args_out = Vec::with_capacity(checked.len());
        for (c, &p) in checked.into_iter().zip(&sig.params) {
            match self.convert(c, p, sig.splat) {
                Ok(e) => args_out.push(e),
                Err(_) => return Checked::error(span),
            }
        }
        let kind = match sig.callee {
            Callee::Builtin(b) => TKind::Builtin(b, args_out),
            Callee::Op(op) => {
                let mut it = args_out.into_iter();
                match (it.next(), it.next()) {
                    (Some(a), Some(b)) => TKind::Binary(op, Box::new(a), Box::new(b)),
                    _ => return Checked::error(span),
                }
            }
            Callee::User(id) => {
                if self.ctx == Context::Constant {
                    self.err(
                        Diagnostic::error(
                            format!("constant expressions cannot call `{}`", callee.name),
                            span,
                            "a function call",
                        )
                        .with_help("consts and param defaults may use literals, other consts, operators and builtins"),
                    );
                    return Checked::error(span);
                }
                self.calls.push((id, span));
                TKind::Call(id, args_out)
            }
        };
        Checked {
            e: TExpr {
                kind,
                ty: sig.ret,
                span,
            },
            int_const: folded,
            float_form: None,
        }
    }

    fn construct_vector(&mut self, callee: &ast::Ident, args: Vec<Checked>, span: Span) -> Checked {
        let ty = match callee.name.as_str() {
            "vec2" => Type::Vec2,
            "vec3" => Type::Vec3,
            _ => Type::Vec4,
        };
        let mut args = args;
        if args.len() == 1
            && let Some(one) = args.pop()
        {
            if one.e.ty == ty {
                return Checked::plain(one.e);
            }
            match self.convert(one, ty, true) {
                Ok(e) => return Checked::plain(TExpr { span, ..e }),
                Err(one) => args.push(one),
            }
        }
        let mut parts = Vec::with_capacity(args.len());
        let mut width = 0;
        for a in args {
            let (aty, aspan) = (a.e.ty, a.e.span);
            let part = if aty.is_vector() {
                Ok(a.e)
            } else {
                self.convert(a, Type::Float, false)
            };
            match part {
                Ok(p) => {
                    width += p.ty.width();
                    parts.push(p);
                }
                Err(_) => {
                    self.err(
                        Diagnostic::error(
                            format!(
                                "`{}` takes floats and float vectors, found `{aty}`",
                                callee.name
                            ),
                            aspan,
                            format!("this is `{aty}`"),
                        )
                        .with_help(if aty == Type::Int {
                            "convert with `float(...)`"
                        } else {
                            "pass float components"
                        }),
                    );
                    return Checked::error(span);
                }
            }
        }
        if width != ty.width() {
            self.err(
                Diagnostic::error(
                    format!(
                        "`{}` needs {} components, found {width}",
                        callee.name,
                        ty.width()
                    ),
                    span,
                    format!("{width} components given"),
                )
                .with_help(format!(
                    "pass one float to splat it, or components adding up to {}",
                    ty.width()
                )),
            );
            return Checked::error(span);
        }
        Checked::plain(TExpr {
            kind: TKind::Compose(parts),
            ty,
            span,
        })
    }

    fn construct_scalar(&mut self, callee: &ast::Ident, args: Vec<Checked>, span: Span) -> Checked {
        let want = if callee.name == "float" {
            Type::Float
        } else {
            Type::Int
        };
        let [one] = args.as_slice() else {
            self.err(Diagnostic::error(
                format!(
                    "`{}(...)` takes one argument, found {}",
                    callee.name,
                    args.len()
                ),
                span,
                "one argument expected",
            ));
            return Checked::error(span);
        };
        if one.e.ty == want {
            return Checked {
                e: TExpr {
                    span,
                    ..one.e.clone()
                },
                int_const: one.int_const,
                float_form: one.float_form.clone(),
            };
        }
        if want == Type::Float
            && let Some(v) = one.int_const
        {
            return Checked::plain(float_lit(v as f32, span));
        }
        if one.e.ty.is_vector() {
            self.err(
                Diagnostic::error(
                    format!(
                        "`{}(...)` takes a scalar, found `{}`",
                        callee.name, one.e.ty
                    ),
                    span,
                    "a vector",
                )
                .with_help("pick a component first, e.g. `.x`"),
            );
            return Checked::error(span);
        }
        Checked::plain(TExpr {
            kind: TKind::Convert(Box::new(one.e.clone())),
            ty: want,
            span,
        })
    }

    // ----- statements -----------------------------------------------------

    pub fn push_scope(&mut self) {
        self.scopes.push(Vec::new());
    }

    pub fn pop_scope(&mut self) {
        for (name, _) in self.scopes.pop().unwrap_or_default().iter().rev() {
            if let Some(b) = self.bindings.get_mut(name) {
                b.pop();
                if b.is_empty() {
                    self.bindings.remove(name);
                }
            }
        }
    }

    pub fn block(&mut self, b: &Block) -> Vec<TStmt> {
        self.push_scope();
        let out = self.stmts(&b.stmts);
        self.pop_scope();
        out
    }

    fn stmts(&mut self, stmts: &[Stmt]) -> Vec<TStmt> {
        stmts.iter().filter_map(|s| self.stmt(s)).collect()
    }

    fn stmt(&mut self, s: &Stmt) -> Option<TStmt> {
        match s {
            Stmt::Let {
                mutable,
                name,
                ty,
                value,
                ..
            } => {
                let c = self.expr(value);
                let value = match ty {
                    Some(t) => self.expect(c, t.ty, &format!("`{}`", name.name)),
                    None => c.e,
                };
                let kind = if *mutable { VarKind::Var } else { VarKind::Let };
                let var = self.declare(name, value.ty, kind);
                Some(TStmt::Let { var, value })
            }
            Stmt::Assign {
                target,
                component,
                op,
                value,
                span,
            } => self.assign(target, component.as_ref(), *op, value, *span),
            Stmt::If(i) => Some(self.if_stmt(i)),
            Stmt::For {
                var,
                start,
                end,
                body,
                span,
            } => {
                let s = self.expr(start);
                let s = self.expect(s, Type::Int, "a `for` range");
                let e = self.expr(end);
                let e = self.expect(e, Type::Int, "a `for` range");
                self.push_scope();
                let v = self.declare(var, Type::Int, VarKind::Loop);
                let body = self.block(body);
                self.pop_scope();
                Some(TStmt::For {
                    var: v,
                    start: s,
                    end: e,
                    body,
                    span: *span,
                })
            }
            Stmt::Return { value, .. } => {
                let c = self.expr(value);
                let ret = self.ret;
                Some(TStmt::Return(self.expect(
                    c,
                    ret,
                    "this function's return type",
                )))
            }
            Stmt::Block(b) => Some(TStmt::Block(self.block(b))),
        }
    }

    fn if_stmt(&mut self, i: &ast::IfStmt) -> TStmt {
        let c = self.expr(&i.cond);
        let cond = self.expect(c, Type::Bool, "an `if` condition");
        let then = self.block(&i.then);
        let otherwise = match &i.otherwise {
            None => Vec::new(),
            Some(ast::Else::Block(b)) => self.block(b),
            Some(ast::Else::If(inner)) => vec![self.if_stmt(inner)],
        };
        TStmt::If {
            cond,
            then,
            otherwise,
            span: i.span,
        }
    }

    fn assign(
        &mut self,
        target: &ast::Ident,
        component: Option<&ast::Ident>,
        op: AssignOp,
        value: &ast::Expr,
        span: Span,
    ) -> Option<TStmt> {
        let rhs = self.expr(value);
        let Some(var) = self.lookup_var(&target.name) else {
            let what = if self.g.param_index.contains_key(&target.name) {
                Some("params are read-only")
            } else if self.g.consts.contains_key(&target.name) {
                Some("consts cannot be assigned")
            } else {
                None
            };
            match what {
                Some(why) => self.err(Diagnostic::error(
                    format!("cannot assign to `{}`", target.name),
                    target.span,
                    why,
                )),
                None => {
                    let _ = self.name(target);
                }
            }
            return None;
        };
        let info = self.vars.get(var).cloned()?;
        if info.kind != VarKind::Var {
            let (why, help) = match info.kind {
                VarKind::Let => (
                    "a `let` binding is immutable",
                    "declare it with `var` to assign it",
                ),
                VarKind::FnParam => (
                    "function parameters are immutable",
                    "copy it into a `var` first",
                ),
                _ => (
                    "the loop variable is read-only",
                    "copy it into a `var` first",
                ),
            };
            self.err(
                Diagnostic::error(
                    format!("cannot assign to `{}`", target.name),
                    target.span,
                    why,
                )
                .with_secondary(info.span, "declared here")
                .with_help(help),
            );
            return None;
        }
        let current = TExpr {
            kind: TKind::Var(var),
            ty: info.ty,
            span: target.span,
        };
        let (index, current, want) = match component {
            None => (None, current, info.ty),
            Some(c) => {
                let indices = self.swizzle_indices(c, info.ty)?;
                let [index] = indices.as_slice() else {
                    self.err(Diagnostic::error(
                        "only one component can be assigned at a time",
                        c.span,
                        "a single component such as `.x`",
                    ));
                    return None;
                };
                let cur = TExpr {
                    kind: TKind::Extract(Box::new(current), *index),
                    ty: Type::Float,
                    span: target.span.to(c.span),
                };
                (Some(*index), cur, Type::Float)
            }
        };
        let combined = match op {
            AssignOp::Set => rhs,
            AssignOp::Add | AssignOp::Sub | AssignOp::Mul | AssignOp::Div => {
                let bop = match op {
                    AssignOp::Add => BinOp::Add,
                    AssignOp::Sub => BinOp::Sub,
                    AssignOp::Mul => BinOp::Mul,
                    _ => BinOp::Div,
                };
                self.binary(bop, span, Checked::plain(current), rhs)
            }
        };
        let value = self.expect(combined, want, &format!("`{}`", target.name));
        Some(TStmt::Assign {
            var,
            component: index,
            value,
        })
    }
}

/// Appends `left op right` to `left`'s chain when the types allow it, so
/// operator runs stay flat.
fn flatten(e: TExpr) -> TExpr {
    let TExpr { kind, ty, span } = e;
    let TKind::Binary(op, left, right) = kind else {
        return TExpr { kind, ty, span };
    };
    if left.ty != ty {
        return TExpr {
            kind: TKind::Binary(op, left, right),
            ty,
            span,
        };
    }
    let left = *left;
    let kind = match left.kind {
        TKind::Chain(first, mut steps) => {
            steps.push((op, *right));
            TKind::Chain(first, steps)
        }
        TKind::Binary(op1, a, b) if a.ty == ty && b.ty == ty => {
            TKind::Chain(a, vec![(op1, *b), (op, *right)])
        }
        other => TKind::Binary(
            op,
            Box::new(TExpr {
                kind: other,
                ty: left.ty,
                span: left.span,
            }),
            right,
        ),
    };
    TExpr { kind, ty, span }
}

/// Whether every path through `stmts` ends in a `return` (a `for` never counts).
pub fn definitely_returns(stmts: &[TStmt]) -> bool {
    stmts.iter().any(|s| match s {
        TStmt::Return(_) => true,
        TStmt::Block(b) => definitely_returns(b),
        TStmt::If {
            then, otherwise, ..
        } => definitely_returns(then) && definitely_returns(otherwise),
        _ => false,
    })
}

/// Converts a checked constant to a value (the caller evaluates the TExpr).
pub fn const_literal(v: &ConstValue, span: Span) -> TExpr {
    TExpr {
        kind: TKind::Const(v.clone()),
        ty: v.ty(),
        span,
    }
}
