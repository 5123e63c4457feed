//! Clean-up passes over a flattened [`Function`]: constant folding, exact
//! algebraic identities, common-subexpression elimination, dead-code
//! elimination and arena compaction.
//!
//! They exist mainly for [`crate::proc::autodiff`], whose output repeats
//! constants, guards and loads, and carries tangent code that nothing reads.
//!
//! # Passes, in the order one round runs them
//!
//! 1. **Hoisting leaves.** Literals, args and params have no operands and
//!    never change, so their `Eval`s move to the top of the function. Every
//!    later constant can then be shared by the whole function.
//! 2. **Simplification**, one forward walk that keeps a replacement map
//!    (an expression's users are redirected to an equal, earlier one):
//!    - *folding*: an operation whose operands are all constants becomes a
//!      constant (scalars as literals, vectors as `Splat`/`Compose` of
//!      literals), kept in a pool at the top of the function. Results that are
//!      not finite are not folded: WGSL has no inf/NaN literals.
//!    - *identities* that are exact in IEEE arithmetic only: `x*1`, `x/1`,
//!      `x - 0.0`, `x + (-0.0)`, `x*-1 = -x`, `a + -b = a - b`, `--x`,
//!      boolean absorption, `c ? a : a`, `pow(x, 1) = x`, extract/swizzle of
//!      splats and composes. Deliberately not: `x + 0.0` (wrong for `-0.0`)
//!      and `x * 0` (wrong for inf and NaN).
//!    - *CSE*: a pure expression equal to one already evaluated in an
//!      enclosing scope is replaced by it. A `Load` is keyed by a version of
//!      its local that changes at every `Store`, and around `If`s and loops
//!      that store it, so loads separated by a store never merge.
//!    - an `If` on a constant condition is replaced by the arm it takes; a
//!      loop over a constant empty range is dropped.
//! 3. **Dead-code elimination**: from the result, mark what is used (a load
//!    makes every store to its local live, live code inside an `If`/loop makes
//!    its condition/bounds live); drop the rest, including stores to locals
//!    nobody loads and control flow left empty.
//! 4. **Compaction**: renumber expressions in evaluation order (so operands
//!    still come first) and drop unused locals.
//!
//! Rounds repeat while the arena shrinks.

use foldhash::HashMap;
use foldhash::HashMapExt;
use std::fmt;

use crate::interp::{self, Value};
use crate::ir::{
    BinaryOp, Block, Builtin, Expr, ExprId, ExprKind, Function, Literal, Local, LocalId, Span,
    Stmt, Type, UnaryOp,
};
use crate::proc::{operands, try_map_operands};

/// Why a function could not be optimised ([`optimize`] then leaves it as is).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OptError {
    /// The function breaks an IR rule (an id out of range, an operand that is
    /// never evaluated, an expression evaluated twice …).
    Malformed(String),
}

impl fmt::Display for OptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OptError::Malformed(m) => write!(f, "malformed IR given to the optimiser: {m}"),
        }
    }
}

impl std::error::Error for OptError {}

/// Upper bound on simplify/DCE rounds; one or two are normally enough.
const MAX_ROUNDS: usize = 4;

/// Optimises `f` in place. A malformed function is left unchanged (the
/// verifier reports those); use [`try_optimize`] to see why.
pub fn optimize(f: &mut Function) {
    if let Ok(better) = try_optimize(f) {
        *f = better;
    }
}

/// The optimised form of `f`.
pub fn try_optimize(f: &Function) -> Result<Function, OptError> {
    check_ranges(f)?;
    let mut g = f.clone();
    let mut size = g.exprs.len();
    for _ in 0..MAX_ROUNDS {
        hoist_leaves(&mut g);
        simplify(&mut g);
        eliminate_dead_code(&mut g);
        compact(&mut g)?;
        if g.exprs.len() >= size {
            break;
        }
        size = g.exprs.len();
    }
    Ok(g)
}

/// Operations a function performs: evaluated expressions other than
/// literals, args, params and constant vectors (splats and composes of
/// literals), which cost nothing at run time.
pub fn op_count(f: &Function) -> usize {
    op_count_in(&f.body, &f.exprs)
}

/// [`op_count`] of one block (at any depth) whose expressions live in `exprs`.
pub(crate) fn op_count_in(block: &Block, exprs: &[Expr]) -> usize {
    block
        .iter()
        .map(|s| match s {
            Stmt::Eval(id) => usize::from(!is_free(exprs, *id)),
            Stmt::Store { .. } => 0,
            Stmt::If { accept, reject, .. } => {
                op_count_in(accept, exprs) + op_count_in(reject, exprs)
            }
            Stmt::Loop { body, .. } => op_count_in(body, exprs),
        })
        .sum()
}

fn is_free(exprs: &[Expr], id: ExprId) -> bool {
    let is_literal = |id: &ExprId| {
        exprs
            .get(id.index())
            .is_some_and(|e| matches!(e.kind, ExprKind::Literal(_)))
    };
    match exprs.get(id.index()).map(|e| &e.kind) {
        Some(ExprKind::Splat(s)) => is_literal(s),
        Some(ExprKind::Compose(parts)) => parts.iter().all(is_literal),
        Some(kind) => is_leaf(kind),
        None => true,
    }
}

fn is_leaf(kind: &ExprKind) -> bool {
    matches!(
        kind,
        ExprKind::Literal(_) | ExprKind::Arg(_) | ExprKind::Param(_)
    )
}

fn malformed(message: String) -> OptError {
    OptError::Malformed(message)
}

/// Every id in range, so the passes below may index freely.
fn check_ranges(f: &Function) -> Result<(), OptError> {
    let n = f.exprs.len();
    let expr_ok = |id: ExprId| -> Result<(), OptError> {
        if id.index() < n {
            Ok(())
        } else {
            Err(malformed(format!("expression {} is out of range", id.0)))
        }
    };
    let local_ok = |id: LocalId| -> Result<(), OptError> {
        if id.index() < f.locals.len() {
            Ok(())
        } else {
            Err(malformed(format!("local {} is out of range", id.0)))
        }
    };
    for e in &f.exprs {
        for o in operands(&e.kind) {
            expr_ok(o)?;
        }
        if let ExprKind::Load(l) = e.kind {
            local_ok(l)?;
        }
    }
    fn walk(
        block: &Block,
        expr_ok: &dyn Fn(ExprId) -> Result<(), OptError>,
        local_ok: &dyn Fn(LocalId) -> Result<(), OptError>,
    ) -> Result<(), OptError> {
        for s in block {
            match s {
                Stmt::Eval(id) => expr_ok(*id)?,
                Stmt::Store { local, value } => {
                    local_ok(*local)?;
                    expr_ok(*value)?;
                }
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    ..
                } => {
                    expr_ok(*cond)?;
                    walk(accept, expr_ok, local_ok)?;
                    walk(reject, expr_ok, local_ok)?;
                }
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    ..
                } => {
                    local_ok(*counter)?;
                    expr_ok(*start)?;
                    expr_ok(*end)?;
                    walk(body, expr_ok, local_ok)?;
                }
            }
        }
        Ok(())
    }
    walk(&f.body, &expr_ok, &local_ok)?;
    expr_ok(f.result)
}

// ---- pass 1: hoisting -------------------------------------------------------

fn hoist_leaves(f: &mut Function) {
    fn strip(block: Block, exprs: &[Expr], leaves: &mut Block) -> Block {
        let mut out = Vec::with_capacity(block.len());
        for stmt in block {
            match stmt {
                Stmt::Eval(id) if exprs.get(id.index()).is_some_and(|e| is_leaf(&e.kind)) => {
                    leaves.push(stmt);
                }
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    span,
                } => out.push(Stmt::If {
                    cond,
                    accept: strip(accept, exprs, leaves),
                    reject: strip(reject, exprs, leaves),
                    span,
                }),
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    span,
                } => out.push(Stmt::Loop {
                    counter,
                    start,
                    end,
                    body: strip(body, exprs, leaves),
                    span,
                }),
                other => out.push(other),
            }
        }
        out
    }
    let mut leaves = Vec::new();
    let rest = strip(std::mem::take(&mut f.body), &f.exprs, &mut leaves);
    leaves.extend(rest);
    f.body = leaves;
}

// ---- pass 2: simplification -------------------------------------------------

/// A compile-time value.
#[derive(Clone, Debug, PartialEq)]
enum Const {
    Bool(bool),
    Int(i32),
    /// `float` or a float vector.
    Float(Vec<f32>),
}

impl Const {
    fn bits(&self) -> Vec<u32> {
        match self {
            Const::Bool(b) => vec![u32::from(*b)],
            Const::Int(i) => vec![*i as u32],
            Const::Float(v) => v.iter().map(|x| x.to_bits()).collect(),
        }
    }

    fn to_value(&self) -> Option<Value> {
        match self {
            Const::Bool(b) => Some(Value::Bool(*b)),
            Const::Int(i) => Some(Value::Int(*i)),
            Const::Float(v) => Value::from_components(v),
        }
    }

    fn from_value(value: Value) -> Const {
        match value {
            Value::Bool(b) => Const::Bool(b),
            Value::Int(i) => Const::Int(i),
            _ => Const::Float(value.components().to_vec()),
        }
    }

    fn is_finite(&self) -> bool {
        match self {
            Const::Float(v) => v.iter().all(|x| x.is_finite()),
            _ => true,
        }
    }
}

/// What simplification decided for one expression.
enum Outcome {
    Keep,
    /// Same operands evaluated, different operation: try again.
    Rewrite(ExprKind),
    /// Users should read this earlier expression instead.
    Replace(ExprId),
    /// The value is this constant.
    Fold(Const),
}

struct Simplifier {
    exprs: Vec<Expr>,
    replace: Vec<ExprId>,
    consts: Vec<Option<Const>>,
    /// Constants by (type, bits), all evaluated in `prologue`.
    pool: HashMap<(Type, Vec<u32>), ExprId>,
    prologue: Block,
    /// Available pure expressions by structural key; `undo` lists the keys
    /// inserted, so leaving a block can forget its own.
    table: HashMap<Vec<u32>, ExprId>,
    undo: Vec<Vec<u32>>,
    /// Per local: changes whenever the local may have been stored.
    versions: Vec<u32>,
    next_version: u32,
}

fn simplify(f: &mut Function) {
    let exprs = std::mem::take(&mut f.exprs);
    let n = exprs.len();
    let mut s = Simplifier {
        exprs,
        replace: (0..n as u32).map(ExprId).collect(),
        consts: vec![None; n],
        pool: HashMap::new(),
        prologue: Vec::new(),
        table: HashMap::new(),
        undo: Vec::new(),
        versions: (0..f.locals.len() as u32).collect(),
        next_version: f.locals.len() as u32,
    };
    let mut out = Vec::new();
    s.block(std::mem::take(&mut f.body), &mut out);
    f.result = s.resolve(f.result);
    let mut body = std::mem::take(&mut s.prologue);
    body.append(&mut out);
    f.body = body;
    f.exprs = s.exprs;
}

/// Locals a block may store (loop counters included).
pub(crate) fn stored_locals(block: &Block, out: &mut Vec<LocalId>) {
    for s in block {
        match s {
            Stmt::Eval(_) => {}
            Stmt::Store { local, .. } => out.push(*local),
            Stmt::If { accept, reject, .. } => {
                stored_locals(accept, out);
                stored_locals(reject, out);
            }
            Stmt::Loop { counter, body, .. } => {
                out.push(*counter);
                stored_locals(body, out);
            }
        }
    }
}

impl Simplifier {
    fn resolve(&self, id: ExprId) -> ExprId {
        self.replace.get(id.index()).copied().unwrap_or(id)
    }

    fn konst(&self, id: ExprId) -> Option<&Const> {
        self.consts.get(id.index()).and_then(Option::as_ref)
    }

    fn kind(&self, id: ExprId) -> Option<&ExprKind> {
        self.exprs.get(id.index()).map(|e| &e.kind)
    }

    fn bump(&mut self, local: LocalId) {
        if let Some(v) = self.versions.get_mut(local.index()) {
            *v = self.next_version;
            self.next_version = self.next_version.wrapping_add(1);
        }
    }

    fn forget_since(&mut self, mark: usize) {
        while self.undo.len() > mark {
            if let Some(key) = self.undo.pop() {
                self.table.remove(&key);
            }
        }
    }

    fn block(&mut self, stmts: Block, out: &mut Block) {
        for stmt in stmts {
            match stmt {
                Stmt::Eval(id) => self.eval(id, out),
                Stmt::Store { local, value } => {
                    let value = self.resolve(value);
                    self.bump(local);
                    out.push(Stmt::Store { local, value });
                }
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    span,
                } => {
                    let cond = self.resolve(cond);
                    if let Some(Const::Bool(taken)) = self.konst(cond) {
                        let arm = if *taken { accept } else { reject };
                        self.block(arm, out);
                        continue;
                    }
                    let mut stored = Vec::new();
                    stored_locals(&accept, &mut stored);
                    stored_locals(&reject, &mut stored);
                    let saved: Vec<u32> = stored
                        .iter()
                        .map(|l| self.versions.get(l.index()).copied().unwrap_or(0))
                        .collect();
                    let mark = self.undo.len();
                    let mut new_accept = Vec::new();
                    self.block(accept, &mut new_accept);
                    self.forget_since(mark);
                    for (l, v) in stored.iter().zip(&saved) {
                        if let Some(slot) = self.versions.get_mut(l.index()) {
                            *slot = *v;
                        }
                    }
                    let mut new_reject = Vec::new();
                    self.block(reject, &mut new_reject);
                    self.forget_since(mark);
                    for l in &stored {
                        self.bump(*l);
                    }
                    out.push(Stmt::If {
                        cond,
                        accept: new_accept,
                        reject: new_reject,
                        span,
                    });
                }
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    span,
                } => {
                    let start = self.resolve(start);
                    let end = self.resolve(end);
                    if let (Some(Const::Int(a)), Some(Const::Int(b))) =
                        (self.konst(start), self.konst(end))
                        && i64::from(*b) - i64::from(*a) <= 0
                    {
                        continue;
                    }
                    let mut stored = vec![counter];
                    stored_locals(&body, &mut stored);
                    for l in &stored {
                        self.bump(*l);
                    }
                    let mark = self.undo.len();
                    let mut new_body = Vec::new();
                    self.block(body, &mut new_body);
                    self.forget_since(mark);
                    for l in &stored {
                        self.bump(*l);
                    }
                    out.push(Stmt::Loop {
                        counter,
                        start,
                        end,
                        body: new_body,
                        span,
                    });
                }
            }
        }
    }

    fn eval(&mut self, id: ExprId, out: &mut Block) {
        let Some(expr) = self.exprs.get(id.index()) else {
            return;
        };
        let resolved: Result<ExprKind, ()> = try_map_operands(&expr.kind, |o| Ok(self.resolve(o)));
        let Ok(kind) = resolved else { return };
        let ty = expr.ty;
        let span = expr.span;
        if let ExprKind::Literal(lit) = kind {
            let value = match lit {
                Literal::Bool(b) => Const::Bool(b),
                Literal::Int(i) => Const::Int(i),
                Literal::Float(x) => Const::Float(vec![x]),
            };
            let key = (ty, value.bits());
            if let Some(&existing) = self.pool.get(&key) {
                self.set_replace(id, existing);
            } else {
                self.pool.insert(key, id);
                if let Some(slot) = self.consts.get_mut(id.index()) {
                    *slot = Some(value);
                }
                self.prologue.push(Stmt::Eval(id));
            }
            return;
        }
        self.set_kind(id, kind);
        for _ in 0..8 {
            match self.simplify_expr(id) {
                Outcome::Keep => break,
                Outcome::Rewrite(kind) => self.set_kind(id, kind),
                Outcome::Replace(other) => {
                    self.set_replace(id, other);
                    return;
                }
                Outcome::Fold(value) => {
                    let constant = self.intern(value, ty, span);
                    self.set_replace(id, constant);
                    return;
                }
            }
        }
        let key = self.key(id);
        if let Some(&existing) = self.table.get(&key) {
            self.set_replace(id, existing);
            return;
        }
        self.table.insert(key.clone(), id);
        self.undo.push(key);
        out.push(Stmt::Eval(id));
    }

    fn set_kind(&mut self, id: ExprId, kind: ExprKind) {
        if let Some(e) = self.exprs.get_mut(id.index()) {
            e.kind = kind;
        }
    }

    fn set_replace(&mut self, id: ExprId, other: ExprId) {
        if let Some(slot) = self.replace.get_mut(id.index()) {
            *slot = other;
        }
    }

    /// The pooled expression holding `value` of type `ty`, created (with its
    /// literal components) at the top of the function if new.
    fn intern(&mut self, value: Const, ty: Type, span: Span) -> ExprId {
        let key = (ty, value.bits());
        if let Some(&id) = self.pool.get(&key) {
            return id;
        }
        let kind = match &value {
            Const::Bool(b) => ExprKind::Literal(Literal::Bool(*b)),
            Const::Int(i) => ExprKind::Literal(Literal::Int(*i)),
            Const::Float(v) if !ty.is_vector() => {
                ExprKind::Literal(Literal::Float(v.first().copied().unwrap_or(0.0)))
            }
            Const::Float(v) => {
                let first = v.first().copied().unwrap_or(0.0);
                if v.iter().all(|x| x.to_bits() == first.to_bits()) {
                    ExprKind::Splat(self.intern(Const::Float(vec![first]), Type::Float, span))
                } else {
                    ExprKind::Compose(
                        v.iter()
                            .map(|x| self.intern(Const::Float(vec![*x]), Type::Float, span))
                            .collect(),
                    )
                }
            }
        };
        let id = ExprId(self.exprs.len() as u32);
        self.exprs.push(Expr {
            kind,
            ty,
            span,
            name: None,
        });
        self.replace.push(id);
        self.consts.push(Some(value));
        self.prologue.push(Stmt::Eval(id));
        self.pool.insert(key, id);
        id
    }

    fn simplify_expr(&self, id: ExprId) -> Outcome {
        let Some(expr) = self.exprs.get(id.index()) else {
            return Outcome::Keep;
        };
        let ops = operands(&expr.kind);
        if !ops.is_empty() {
            let values: Option<Vec<&Const>> = ops.iter().map(|&o| self.konst(o)).collect();
            if let Some(values) = values
                && let Some(folded) = fold(&expr.kind, expr.ty, &values)
                && folded.is_finite()
            {
                return Outcome::Fold(folded);
            }
        }
        self.identity(&expr.kind, expr.ty)
    }

    /// Exact IEEE identities (see the module docs for what is left alone).
    fn identity(&self, kind: &ExprKind, ty: Type) -> Outcome {
        use BinaryOp as B;
        let float_is = |id: ExprId, value: f32| {
            matches!(self.konst(id), Some(Const::Float(v))
                if v.iter().all(|x| x.to_bits() == value.to_bits()))
        };
        let int_is =
            |id: ExprId, value: i32| matches!(self.konst(id), Some(Const::Int(i)) if *i == value);
        let bool_is =
            |id: ExprId, value: bool| matches!(self.konst(id), Some(Const::Bool(b)) if *b == value);
        let negated = |id: ExprId| match self.kind(id) {
            Some(ExprKind::Unary(UnaryOp::Neg, x)) => Some(*x),
            _ => None,
        };
        match kind {
            ExprKind::Binary(op, a, b) => {
                let (a, b) = (*a, *b);
                let float = ty.is_floatlike();
                match op {
                    B::Mul if float => {
                        if float_is(b, 1.0) {
                            return Outcome::Replace(a);
                        }
                        if float_is(a, 1.0) {
                            return Outcome::Replace(b);
                        }
                        if float_is(b, -1.0) {
                            return Outcome::Rewrite(ExprKind::Unary(UnaryOp::Neg, a));
                        }
                        if float_is(a, -1.0) {
                            return Outcome::Rewrite(ExprKind::Unary(UnaryOp::Neg, b));
                        }
                    }
                    B::Mul if ty == Type::Int => {
                        if int_is(b, 1) {
                            return Outcome::Replace(a);
                        }
                        if int_is(a, 1) {
                            return Outcome::Replace(b);
                        }
                        if int_is(a, 0) || int_is(b, 0) {
                            return Outcome::Fold(Const::Int(0));
                        }
                    }
                    B::Div if float && float_is(b, 1.0) => return Outcome::Replace(a),
                    B::Div if ty == Type::Int && int_is(b, 1) => return Outcome::Replace(a),
                    B::Add if float => {
                        // Only -0.0 is an additive identity for every x.
                        if float_is(b, -0.0) {
                            return Outcome::Replace(a);
                        }
                        if float_is(a, -0.0) {
                            return Outcome::Replace(b);
                        }
                        if let Some(nb) = negated(b) {
                            return Outcome::Rewrite(ExprKind::Binary(B::Sub, a, nb));
                        }
                        if let Some(na) = negated(a) {
                            return Outcome::Rewrite(ExprKind::Binary(B::Sub, b, na));
                        }
                    }
                    B::Add if ty == Type::Int => {
                        if int_is(b, 0) {
                            return Outcome::Replace(a);
                        }
                        if int_is(a, 0) {
                            return Outcome::Replace(b);
                        }
                    }
                    B::Sub if float => {
                        if float_is(b, 0.0) {
                            return Outcome::Replace(a);
                        }
                        if float_is(a, -0.0) {
                            return Outcome::Rewrite(ExprKind::Unary(UnaryOp::Neg, b));
                        }
                        if let Some(nb) = negated(b) {
                            return Outcome::Rewrite(ExprKind::Binary(B::Add, a, nb));
                        }
                    }
                    B::Sub if ty == Type::Int && int_is(b, 0) => return Outcome::Replace(a),
                    B::And => {
                        if bool_is(b, true) || a == b {
                            return Outcome::Replace(a);
                        }
                        if bool_is(a, true) {
                            return Outcome::Replace(b);
                        }
                        if bool_is(a, false) || bool_is(b, false) {
                            return Outcome::Fold(Const::Bool(false));
                        }
                    }
                    B::Or => {
                        if bool_is(b, false) || a == b {
                            return Outcome::Replace(a);
                        }
                        if bool_is(a, false) {
                            return Outcome::Replace(b);
                        }
                        if bool_is(a, true) || bool_is(b, true) {
                            return Outcome::Fold(Const::Bool(true));
                        }
                    }
                    _ => {}
                }
                Outcome::Keep
            }
            ExprKind::Unary(op, x) => match self.kind(*x) {
                Some(ExprKind::Unary(inner, y)) if inner == op => Outcome::Replace(*y),
                _ => Outcome::Keep,
            },
            ExprKind::Select {
                cond,
                accept,
                reject,
            } => {
                if accept == reject || bool_is(*cond, true) {
                    Outcome::Replace(*accept)
                } else if bool_is(*cond, false) {
                    Outcome::Replace(*reject)
                } else {
                    Outcome::Keep
                }
            }
            ExprKind::Compose(parts) => {
                // compose(v.x, v.y, …) of all of v is v.
                let mut source = None;
                for (k, p) in parts.iter().enumerate() {
                    match self.kind(*p) {
                        Some(ExprKind::Extract(v, i))
                            if usize::from(*i) == k && source.is_none_or(|s| s == *v) =>
                        {
                            source = Some(*v);
                        }
                        _ => return Outcome::Keep,
                    }
                }
                match source {
                    Some(v) if self.exprs.get(v.index()).is_some_and(|e| e.ty == ty) => {
                        Outcome::Replace(v)
                    }
                    _ => Outcome::Keep,
                }
            }
            ExprKind::Extract(v, k) => match self.kind(*v) {
                Some(ExprKind::Splat(s)) => Outcome::Replace(*s),
                Some(ExprKind::Compose(parts)) => match parts.get(usize::from(*k)) {
                    Some(p) => Outcome::Replace(*p),
                    None => Outcome::Keep,
                },
                Some(ExprKind::Swizzle(w, idx)) => match idx.get(usize::from(*k)) {
                    Some(i) => Outcome::Rewrite(ExprKind::Extract(*w, *i)),
                    None => Outcome::Keep,
                },
                _ => Outcome::Keep,
            },
            ExprKind::Swizzle(v, idx) => {
                let source_ty = self.exprs.get(v.index()).map(|e| e.ty);
                let in_order = idx.iter().enumerate().all(|(k, i)| usize::from(*i) == k);
                if in_order && source_ty == Some(ty) {
                    return Outcome::Replace(*v);
                }
                match self.kind(*v) {
                    Some(ExprKind::Splat(s)) => Outcome::Rewrite(ExprKind::Splat(*s)),
                    Some(ExprKind::Swizzle(w, inner)) => {
                        let combined: Option<Vec<u8>> = idx
                            .iter()
                            .map(|i| inner.get(usize::from(*i)).copied())
                            .collect();
                        match combined {
                            Some(c) => Outcome::Rewrite(ExprKind::Swizzle(*w, c)),
                            None => Outcome::Keep,
                        }
                    }
                    _ => Outcome::Keep,
                }
            }
            ExprKind::Builtin(Builtin::Pow, args) => match args.as_slice() {
                [x, p] if float_is(*p, 1.0) => Outcome::Replace(*x),
                // C99: pow(x, ±0) = 1 for every x, NaN included.
                [_, p] if float_is(*p, 0.0) || float_is(*p, -0.0) => {
                    Outcome::Fold(Const::Float(vec![1.0; ty.width()]))
                }
                _ => Outcome::Keep,
            },
            ExprKind::Builtin(Builtin::Min | Builtin::Max, args) => match args.as_slice() {
                [a, b] if a == b => Outcome::Replace(*a),
                _ => Outcome::Keep,
            },
            _ => Outcome::Keep,
        }
    }

    /// A structural key: equal keys mean equal values at this point.
    fn key(&self, id: ExprId) -> Vec<u32> {
        use BinaryOp as B;
        let Some(expr) = self.exprs.get(id.index()) else {
            return vec![u32::MAX, id.0];
        };
        let mut key = vec![expr.ty as u32];
        match &expr.kind {
            ExprKind::Literal(lit) => {
                key.push(0);
                key.extend(match lit {
                    Literal::Bool(b) => vec![0, u32::from(*b)],
                    Literal::Int(i) => vec![1, *i as u32],
                    Literal::Float(x) => vec![2, x.to_bits()],
                });
            }
            ExprKind::Arg(n) => key.extend([1, *n]),
            ExprKind::Param(n) => key.extend([2, *n]),
            ExprKind::Load(l) => {
                let version = self.versions.get(l.index()).copied().unwrap_or(0);
                key.extend([3, l.0, version]);
            }
            ExprKind::Unary(op, a) => key.extend([4, *op as u32, a.0]),
            ExprKind::Binary(op, a, b) => {
                let (op, a, b) = match op {
                    // Exactly commutative in IEEE (and for wrapping ints).
                    B::Add | B::Mul | B::Eq | B::Ne | B::And | B::Or => {
                        (*op, (*a).min(*b), (*a).max(*b))
                    }
                    B::Gt => (B::Lt, *b, *a),
                    B::Ge => (B::Le, *b, *a),
                    _ => (*op, *a, *b),
                };
                key.extend([5, op as u32, a.0, b.0]);
            }
            ExprKind::Select {
                cond,
                accept,
                reject,
            } => key.extend([6, cond.0, accept.0, reject.0]),
            ExprKind::Splat(a) => key.extend([7, a.0]),
            ExprKind::Compose(parts) => {
                key.push(8);
                key.extend(parts.iter().map(|p| p.0));
            }
            ExprKind::Extract(a, k) => key.extend([9, a.0, u32::from(*k)]),
            ExprKind::Swizzle(a, idx) => {
                key.extend([10, a.0]);
                key.extend(idx.iter().map(|i| u32::from(*i)));
            }
            ExprKind::Convert(a) => key.extend([11, a.0]),
            ExprKind::Builtin(b, args) => {
                key.extend([12, *b as u32]);
                match (b, args.as_slice()) {
                    (Builtin::Dot, [x, y]) => key.extend([x.0.min(y.0), x.0.max(y.0)]),
                    _ => key.extend(args.iter().map(|a| a.0)),
                }
            }
        }
        key
    }
}

/// The value of `kind` (of type `ty`) given its operands' values. Operations
/// are evaluated by the reference interpreter's own functions, so folding
/// and evaluation cannot disagree.
fn fold(kind: &ExprKind, ty: Type, values: &[&Const]) -> Option<Const> {
    use Const::{Bool, Float};
    let value = |i: usize| values.get(i).and_then(|c| c.to_value());
    let folded = match (kind, values) {
        (ExprKind::Unary(op, _), _) => interp::eval_unary(*op, value(0)?).ok()?,
        (ExprKind::Binary(op, _, _), _) => interp::eval_binary(*op, value(0)?, value(1)?).ok()?,
        (ExprKind::Convert(_), _) => interp::eval_convert(value(0)?, ty).ok()?,
        (ExprKind::Builtin(b, _), _) => {
            let args: Option<Vec<Value>> = (0..values.len()).map(value).collect();
            interp::eval_builtin(*b, &args?, ty).ok()?
        }
        (ExprKind::Select { .. }, [Bool(c), a, b]) => {
            return Some(if *c { (*a).clone() } else { (*b).clone() });
        }
        (ExprKind::Splat(_), [Float(v)]) if v.len() == 1 => {
            return Some(Float(vec![v.first().copied()?; ty.width()]));
        }
        (ExprKind::Compose(_), parts) => {
            let mut out = Vec::with_capacity(parts.len());
            for p in parts {
                match p {
                    Float(v) if v.len() == 1 => out.extend(v),
                    _ => return None,
                }
            }
            return (out.len() == ty.width()).then_some(Float(out));
        }
        (ExprKind::Extract(_, k), [Float(v)]) => {
            return v.get(usize::from(*k)).map(|x| Float(vec![*x]));
        }
        (ExprKind::Swizzle(_, idx), [Float(v)]) => {
            return idx
                .iter()
                .map(|i| v.get(usize::from(*i)).copied())
                .collect::<Option<Vec<f32>>>()
                .map(Float);
        }
        _ => return None,
    };
    (folded.ty() == ty).then(|| Const::from_value(folded))
}

// ---- pass 3: dead code ----------------------------------------------------

fn eliminate_dead_code(f: &mut Function) {
    let mut live = vec![false; f.exprs.len()];
    let mut live_local = vec![false; f.locals.len()];
    let mut stores: Vec<Vec<ExprId>> = vec![Vec::new(); f.locals.len()];
    collect_stores(&f.body, &mut stores);
    let mut work = vec![f.result];
    loop {
        while let Some(e) = work.pop() {
            let Some(slot) = live.get_mut(e.index()) else {
                continue;
            };
            if *slot {
                continue;
            }
            *slot = true;
            let Some(expr) = f.exprs.get(e.index()) else {
                continue;
            };
            work.extend(operands(&expr.kind));
            if let ExprKind::Load(l) = expr.kind
                && let Some(used) = live_local.get_mut(l.index())
                && !*used
            {
                *used = true;
                work.extend(stores.get(l.index()).into_iter().flatten());
            }
        }
        mark_controls(&f.body, &live, &live_local, &mut work);
        if work.is_empty() {
            break;
        }
    }
    let body = std::mem::take(&mut f.body);
    f.body = keep_live(body, &live, &live_local);
}

fn collect_stores(block: &Block, stores: &mut [Vec<ExprId>]) {
    for s in block {
        match s {
            Stmt::Eval(_) => {}
            Stmt::Store { local, value } => {
                if let Some(list) = stores.get_mut(local.index()) {
                    list.push(*value);
                }
            }
            Stmt::If { accept, reject, .. } => {
                collect_stores(accept, stores);
                collect_stores(reject, stores);
            }
            Stmt::Loop { body, .. } => collect_stores(body, stores),
        }
    }
}

/// Whether `block` holds anything live; queues the conditions and bounds of
/// control flow around live code.
fn mark_controls(
    block: &Block,
    live: &[bool],
    live_local: &[bool],
    work: &mut Vec<ExprId>,
) -> bool {
    let is_live = |e: &ExprId| live.get(e.index()).copied().unwrap_or(false);
    let local_live = |l: &LocalId| live_local.get(l.index()).copied().unwrap_or(false);
    let mut any = false;
    for s in block {
        match s {
            Stmt::Eval(e) => any |= is_live(e),
            Stmt::Store { local, .. } => any |= local_live(local),
            Stmt::If {
                cond,
                accept,
                reject,
                ..
            } => {
                let a = mark_controls(accept, live, live_local, work);
                let r = mark_controls(reject, live, live_local, work);
                if a || r {
                    any = true;
                    if !is_live(cond) {
                        work.push(*cond);
                    }
                }
            }
            Stmt::Loop {
                counter,
                start,
                end,
                body,
                ..
            } => {
                let inner = mark_controls(body, live, live_local, work);
                // A counter read after the loop keeps the loop too.
                if inner || local_live(counter) {
                    any = true;
                    for bound in [start, end] {
                        if !is_live(bound) {
                            work.push(*bound);
                        }
                    }
                }
            }
        }
    }
    any
}

fn keep_live(block: Block, live: &[bool], live_local: &[bool]) -> Block {
    let is_live = |e: ExprId| live.get(e.index()).copied().unwrap_or(false);
    let local_live = |l: LocalId| live_local.get(l.index()).copied().unwrap_or(false);
    let mut out = Vec::with_capacity(block.len());
    for s in block {
        match s {
            Stmt::Eval(e) => {
                if is_live(e) {
                    out.push(s);
                }
            }
            Stmt::Store { local, .. } => {
                if local_live(local) {
                    out.push(s);
                }
            }
            Stmt::If {
                cond,
                accept,
                reject,
                span,
            } => {
                let accept = keep_live(accept, live, live_local);
                let reject = keep_live(reject, live, live_local);
                if !accept.is_empty() || !reject.is_empty() {
                    out.push(Stmt::If {
                        cond,
                        accept,
                        reject,
                        span,
                    });
                }
            }
            Stmt::Loop {
                counter,
                start,
                end,
                body,
                span,
            } => {
                let body = keep_live(body, live, live_local);
                if !body.is_empty() || local_live(counter) {
                    out.push(Stmt::Loop {
                        counter,
                        start,
                        end,
                        body,
                        span,
                    });
                }
            }
        }
    }
    out
}

// ---- pass 4: compaction -----------------------------------------------------

struct Compactor<'a> {
    old: &'a [Expr],
    new_id: Vec<Option<ExprId>>,
    exprs: Vec<Expr>,
    local_used: Vec<bool>,
}

pub(crate) fn compact(f: &mut Function) -> Result<(), OptError> {
    let mut c = Compactor {
        old: &f.exprs,
        new_id: vec![None; f.exprs.len()],
        exprs: Vec::with_capacity(f.exprs.len()),
        local_used: vec![false; f.locals.len()],
    };
    let body = c.block(&f.body)?;
    let result = c.map(f.result)?;
    let Compactor {
        mut exprs,
        local_used,
        ..
    } = c;
    // Renumber the locals still in use.
    let mut new_local = vec![None; f.locals.len()];
    let mut locals: Vec<Local> = Vec::new();
    for (index, local) in f.locals.iter().enumerate() {
        if local_used.get(index).copied().unwrap_or(false) {
            if let Some(slot) = new_local.get_mut(index) {
                *slot = Some(LocalId(locals.len() as u32));
            }
            locals.push(local.clone());
        }
    }
    let remap = |l: LocalId| -> Result<LocalId, OptError> {
        new_local
            .get(l.index())
            .copied()
            .flatten()
            .ok_or_else(|| malformed(format!("local {} lost in compaction", l.0)))
    };
    for e in &mut exprs {
        if let ExprKind::Load(l) = e.kind {
            e.kind = ExprKind::Load(remap(l)?);
        }
    }
    f.body = remap_locals(body, &remap)?;
    f.exprs = exprs;
    f.locals = locals;
    f.result = result;
    Ok(())
}

fn remap_locals(
    block: Block,
    remap: &dyn Fn(LocalId) -> Result<LocalId, OptError>,
) -> Result<Block, OptError> {
    block
        .into_iter()
        .map(|s| {
            Ok(match s {
                Stmt::Eval(_) => s,
                Stmt::Store { local, value } => Stmt::Store {
                    local: remap(local)?,
                    value,
                },
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    span,
                } => Stmt::If {
                    cond,
                    accept: remap_locals(accept, remap)?,
                    reject: remap_locals(reject, remap)?,
                    span,
                },
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    span,
                } => Stmt::Loop {
                    counter: remap(counter)?,
                    start,
                    end,
                    body: remap_locals(body, remap)?,
                    span,
                },
            })
        })
        .collect()
}

impl Compactor<'_> {
    fn map(&self, id: ExprId) -> Result<ExprId, OptError> {
        self.new_id
            .get(id.index())
            .copied()
            .flatten()
            .ok_or_else(|| {
                malformed(format!(
                    "expression {} is used but not evaluated before",
                    id.0
                ))
            })
    }

    fn use_local(&mut self, l: LocalId) {
        if let Some(u) = self.local_used.get_mut(l.index()) {
            *u = true;
        }
    }

    fn block(&mut self, block: &Block) -> Result<Block, OptError> {
        let mut out = Vec::with_capacity(block.len());
        for s in block {
            out.push(match s {
                Stmt::Eval(id) => {
                    let expr = self
                        .old
                        .get(id.index())
                        .ok_or_else(|| malformed(format!("expression {} is out of range", id.0)))?;
                    if self.new_id.get(id.index()).copied().flatten().is_some() {
                        return Err(malformed(format!("expression {} is evaluated twice", id.0)));
                    }
                    let kind = try_map_operands(&expr.kind, |o| self.map(o))?;
                    if let ExprKind::Load(l) = kind {
                        self.use_local(l);
                    }
                    let new = ExprId(self.exprs.len() as u32);
                    self.exprs.push(Expr {
                        kind,
                        ty: expr.ty,
                        span: expr.span,
                        name: expr.name.clone(),
                    });
                    if let Some(slot) = self.new_id.get_mut(id.index()) {
                        *slot = Some(new);
                    }
                    Stmt::Eval(new)
                }
                Stmt::Store { local, value } => {
                    self.use_local(*local);
                    Stmt::Store {
                        local: *local,
                        value: self.map(*value)?,
                    }
                }
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    span,
                } => Stmt::If {
                    cond: self.map(*cond)?,
                    accept: self.block(accept)?,
                    reject: self.block(reject)?,
                    span: *span,
                },
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    span,
                } => {
                    self.use_local(*counter);
                    Stmt::Loop {
                        counter: *counter,
                        start: self.map(*start)?,
                        end: self.map(*end)?,
                        body: self.block(body)?,
                        span: *span,
                    }
                }
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests;
