//! Forward-mode automatic differentiation: `height(u, v) -> float` becomes
//! `height_grad(u, v) -> vec3` returning `(F, F_u, F_v)` (SPEC §7).
//!
//! # Design
//!
//! The pass walks the flattened function once, in statement order, and copies
//! every primal expression into a new arena. Right after a float-like
//! expression is copied it emits that expression's two *tangents* (d/du and
//! d/dv, each of the primal's own type) at the same place, from the tangents of
//! its operands. Emitting in place keeps every IR rule for free: each new
//! expression is evaluated once, after its operands, in a block where they are
//! visible; `If` and `Loop` keep their structure, their arms just grow.
//!
//! Mutable locals of a float-like type get two tangent locals; each `Store`
//! to the primal also stores both tangents, and each `Load` also loads them.
//!
//! ## Symbolic zeros
//!
//! Each direction's tangent is an `Option<ExprId>` where `None` means
//! "exactly zero". Params, literals, int- and bool-derived values and hashes
//! have zero tangents, and in a typical height function many expressions
//! depend on only one of u and v, or on neither. Representing that zero
//! symbolically means the rules below never emit `0 * x` or `x + 0` (which the
//! optimiser could not remove anyway: they are not IEEE identities for
//! inf/NaN/-0). A zero is only materialised as a literal where a value is
//! needed: a `Store` into a tangent local (the local may hold a nonzero
//! tangent from another store), one arm of a `Select`, or a component of a
//! `Compose`. Reading a component of a tangent that is such a materialised
//! zero gives the symbolic zero back, so `vec2(u, v).y` has no d/du code.
//!
//! ## Factored tangents
//!
//! A `Tangent` is `factor · (base_u, base_v)`: a pair of per-direction
//! tangents times an optional common factor (of the same type, applied
//! componentwise). Rules multiply the factor, not both directions, so a chain
//! of scalar operations after one varying value (`sin(length(p) * k) * exp(…)`)
//! costs one operation per step instead of two; terms with the same base add
//! their factors. The pair is multiplied out only where the two directions
//! must be separate values (stores, composes, dots, different bases meeting).
//!
//! Locals get tangent locals only when some store gives them a nonzero tangent
//! ("active" locals). That is found by re-running the pass with a growing
//! active set until no store into an inactive local carries a tangent.
//!
//! ## Guards
//!
//! SPEC §7 requires a tangent of 0, never NaN or inf, wherever the derivative
//! does not exist or is infinite (kinks, `sqrt(0)`, `pow(0, 0.5)`, `asin(1)`,
//! division by zero …). Such rules compute a *guarded factor*
//! `cond ? partial : 0` with an IR `Select` and multiply operand tangents by
//! it; the unselected arm may be inf or NaN, which `Select` discards. Guards
//! are always on factors that multiply operand tangents (finite wherever the
//! inputs are), never on a product computed with the possibly infinite
//! partial, because `0 * inf` is NaN. `Select` takes a scalar condition, so a
//! guard on a vector operation is built per component (`Extract`, scalar rule,
//! `Compose`) unless the guarded operand is a splat; when it is a known
//! nonzero constant no guard is emitted at all.
//!
//! Selections (`min`, `max`, `clamp`, `saturate`, `?:`) take the tangent of
//! the value they return, with the same comparisons as the primal (BRIEF:
//! `min(a, b) = b < a ? b : a`).
//!
//! All rules live in one function, `Differentiator::tangent_rule`, so that
//! they can be reviewed side by side; small emitters on the builder do the
//! bookkeeping.

use foldhash::{HashMap, HashMapExt};
use std::f32::consts::LN_2;
use std::fmt;

use crate::interp::{DEGREES_PER_RADIAN, RADIANS_PER_DEGREE};
use crate::ir::{
    BinaryOp, Block, Builtin, Expr, ExprId, ExprKind, Function, Literal, Local, LocalId, Span,
    Stmt, Type, UnaryOp,
};
use crate::proc::{operands, try_map_operands};

/// Why `height` could not be differentiated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AutodiffError {
    /// `height` is not `(float, float) -> float`.
    Signature(String),
    /// The input breaks an IR rule (an operand used before it is evaluated, an
    /// id out of range, a wrong operand count …).
    Malformed(String),
}

impl fmt::Display for AutodiffError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AutodiffError::Signature(m) => write!(f, "cannot differentiate `height`: {m}"),
            AutodiffError::Malformed(m) => write!(f, "malformed IR given to autodiff: {m}"),
        }
    }
}

impl std::error::Error for AutodiffError {}

/// Per-direction tangents (d/du, d/dv) of one value; `None` is an exact zero.
type Pair = [Option<ExprId>; 2];

/// The tangents of one value, `factor · base` (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Tangent {
    /// Multiplies both directions of `base`; `None` is 1.
    factor: Option<ExprId>,
    base: Pair,
}

impl Tangent {
    fn explicit(base: Pair) -> Self {
        Tangent { factor: None, base }
    }

    fn is_zero(&self) -> bool {
        self.base == [None, None]
    }
}

/// The tangent of a constant.
const ZERO: Tangent = Tangent {
    factor: None,
    base: [None, None],
};

/// Rounds of activity discovery before every float-like local is simply
/// treated as active (always correct, merely larger before optimisation).
const MAX_ACTIVITY_ROUNDS: usize = 8;

/// Name of the generated function.
pub const GRAD_NAME: &str = "height_grad";

/// Differentiates the flattened `height(u, v) -> float` into
/// `height_grad(u, v) -> vec3` returning `(F, F_u, F_v)`.
pub fn differentiate(height: &Function) -> Result<Function, AutodiffError> {
    check_signature(height)?;
    let floatlike: Vec<bool> = height.locals.iter().map(|l| l.ty.is_floatlike()).collect();
    let mut active = vec![false; height.locals.len()];
    for _ in 0..MAX_ACTIVITY_ROUNDS {
        let (grad, discovered) = Differentiator::new(height, &active).run()?;
        let mut grew = false;
        for (a, d) in active.iter_mut().zip(&discovered) {
            if *d && !*a {
                *a = true;
                grew = true;
            }
        }
        if !grew {
            return Ok(grad);
        }
    }
    // A long chain of locals feeding each other against program order: give
    // up on precision, not on correctness.
    let (grad, _) = Differentiator::new(height, &floatlike).run()?;
    Ok(grad)
}

fn check_signature(height: &Function) -> Result<(), AutodiffError> {
    let args_ok = height.args.len() == 2 && height.args.iter().all(|(_, t)| *t == Type::Float);
    if !args_ok {
        return Err(AutodiffError::Signature(format!(
            "expected arguments (u: float, v: float), found ({})",
            height
                .args
                .iter()
                .map(|(n, t)| format!("{n}: {t}"))
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    if height.ret_ty != Type::Float {
        return Err(AutodiffError::Signature(format!(
            "expected return type float, found {}",
            height.ret_ty
        )));
    }
    match height.expr(height.result) {
        Some(e) if e.ty == Type::Float => Ok(()),
        Some(e) => Err(AutodiffError::Signature(format!(
            "the result expression has type {}, not float",
            e.ty
        ))),
        None => Err(malformed(format!(
            "result expression {} is out of range",
            height.result.0
        ))),
    }
}

fn malformed(message: String) -> AutodiffError {
    AutodiffError::Malformed(message)
}

/// One run of the transform for a fixed set of active locals.
struct Differentiator<'a> {
    src: &'a Function,
    exprs: Vec<Expr>,
    locals: Vec<Local>,
    /// Source expression → its copy.
    map: Vec<Option<ExprId>>,
    /// Source expression → the tangents of its copy.
    tangents: Vec<Tangent>,
    /// Source local → its tangent locals, for active float-like locals.
    tangent_locals: Vec<Option<[LocalId; 2]>>,
    /// Inactive locals that a store gave a nonzero tangent.
    discovered: Vec<bool>,
    /// The block being emitted into, and the enclosing ones.
    current: Block,
    enclosing: Vec<Block>,
    /// Constants, evaluated once at the top of the function.
    prologue: Block,
    constants: HashMap<(Type, u32), ExprId>,
    /// Span given to emitted expressions (the primal's).
    span: Span,
}

impl<'a> Differentiator<'a> {
    fn new(src: &'a Function, active: &[bool]) -> Self {
        let mut locals = src.locals.clone();
        let mut tangent_locals = vec![None; src.locals.len()];
        for (index, local) in src.locals.iter().enumerate() {
            if local.ty.is_floatlike() && active.get(index).copied().unwrap_or(false) {
                let mut pair = [LocalId(0); 2];
                for (dir, slot) in pair.iter_mut().enumerate() {
                    *slot = LocalId(locals.len() as u32);
                    locals.push(Local {
                        name: tangent_name(dir, &local.name),
                        ty: local.ty,
                        span: local.span,
                    });
                }
                if let Some(slot) = tangent_locals.get_mut(index) {
                    *slot = Some(pair);
                }
            }
        }
        Differentiator {
            src,
            exprs: Vec::with_capacity(src.exprs.len() * 3),
            locals,
            map: vec![None; src.exprs.len()],
            tangents: vec![ZERO; src.exprs.len()],
            tangent_locals,
            discovered: vec![false; src.locals.len()],
            current: Vec::new(),
            enclosing: Vec::new(),
            prologue: Vec::new(),
            constants: HashMap::new(),
            span: src.span,
        }
    }

    fn run(mut self) -> Result<(Function, Vec<bool>), AutodiffError> {
        let src = self.src;
        self.block(&src.body)?;
        let result = self.mapped(src.result)?;
        let tangent = self.tangent_of(src.result);
        self.span = src.span;
        let [du, dv] = self.pair(tangent, Type::Float);
        let du = self.materialize(du, Type::Float);
        let dv = self.materialize(dv, Type::Float);
        let grad = self.emit(ExprKind::Compose(vec![result, du, dv]), Type::Vec3);
        let mut body = std::mem::take(&mut self.prologue);
        body.append(&mut self.current);
        let function = Function {
            name: GRAD_NAME.to_string(),
            args: src.args.clone(),
            locals: self.locals,
            exprs: self.exprs,
            body,
            result: grad,
            ret_ty: Type::Vec3,
            span: src.span,
        };
        Ok((function, self.discovered))
    }

    // ---- statements -------------------------------------------------------

    fn block(&mut self, stmts: &[Stmt]) -> Result<(), AutodiffError> {
        for stmt in stmts {
            match stmt {
                Stmt::Eval(id) => self.eval(*id)?,
                Stmt::Store { local, value } => self.store(*local, *value)?,
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    span,
                } => {
                    let cond = self.mapped(*cond)?;
                    self.enter();
                    self.block(accept)?;
                    let accept = self.leave();
                    self.enter();
                    self.block(reject)?;
                    let reject = self.leave();
                    self.current.push(Stmt::If {
                        cond,
                        accept,
                        reject,
                        span: *span,
                    });
                }
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    span,
                } => {
                    let start = self.mapped(*start)?;
                    let end = self.mapped(*end)?;
                    self.check_local(*counter)?;
                    self.enter();
                    self.block(body)?;
                    let body = self.leave();
                    self.current.push(Stmt::Loop {
                        counter: *counter,
                        start,
                        end,
                        body,
                        span: *span,
                    });
                }
            }
        }
        Ok(())
    }

    fn eval(&mut self, old: ExprId) -> Result<(), AutodiffError> {
        let src = self.src;
        let expr = src
            .expr(old)
            .ok_or_else(|| malformed(format!("expression {} is out of range", old.0)))?;
        if self.map.get(old.index()).copied().flatten().is_some() {
            return Err(malformed(format!(
                "expression {} is evaluated twice",
                old.0
            )));
        }
        if let ExprKind::Load(local) = expr.kind {
            self.check_local(local)?;
        }
        let kind = try_map_operands(&expr.kind, |o| self.mapped(o))?;
        self.span = expr.span;
        let id = self.emit(kind.clone(), expr.ty);
        if let Some(e) = self.exprs.get_mut(id.index()) {
            e.name.clone_from(&expr.name);
        }
        if let Some(slot) = self.map.get_mut(old.index()) {
            *slot = Some(id);
        }
        let operand_tangents: Vec<Tangent> = operands(&expr.kind)
            .into_iter()
            .map(|o| self.tangent_of(o))
            .collect();
        let first_new = self.exprs.len();
        let tangent = self.tangent_rule(&kind, expr.ty, id, &operand_tangents)?;
        if let Some(name) = &expr.name {
            let named = [
                (tangent.factor, format!("d_{name}")),
                (tangent.base[0], tangent_name(0, name)),
                (tangent.base[1], tangent_name(1, name)),
            ];
            for (id, label) in named {
                if let Some(t) = id
                    && t.index() >= first_new
                    && let Some(e) = self.exprs.get_mut(t.index())
                    && e.name.is_none()
                {
                    e.name = Some(label);
                }
            }
        }
        if let Some(slot) = self.tangents.get_mut(old.index()) {
            *slot = tangent;
        }
        Ok(())
    }

    fn store(&mut self, local: LocalId, value: ExprId) -> Result<(), AutodiffError> {
        let ty = self.check_local(local)?;
        let new_value = self.mapped(value)?;
        self.current.push(Stmt::Store {
            local,
            value: new_value,
        });
        let tangent = self.tangent_of(value);
        match self.tangent_locals.get(local.index()).copied().flatten() {
            Some(pair) => {
                let values = self.pair(tangent, ty);
                for (tangent_local, value) in pair.into_iter().zip(values) {
                    let value = self.materialize(value, ty);
                    self.current.push(Stmt::Store {
                        local: tangent_local,
                        value,
                    });
                }
            }
            None => {
                if !tangent.is_zero()
                    && let Some(d) = self.discovered.get_mut(local.index())
                {
                    *d = true;
                }
            }
        }
        Ok(())
    }

    fn check_local(&self, local: LocalId) -> Result<Type, AutodiffError> {
        self.src
            .local(local)
            .map(|l| l.ty)
            .ok_or_else(|| malformed(format!("local {} is out of range", local.0)))
    }

    fn mapped(&self, old: ExprId) -> Result<ExprId, AutodiffError> {
        self.map.get(old.index()).copied().flatten().ok_or_else(|| {
            malformed(format!(
                "expression {} is used before it is evaluated",
                old.0
            ))
        })
    }

    fn tangent_of(&self, old: ExprId) -> Tangent {
        self.tangents.get(old.index()).copied().unwrap_or(ZERO)
    }

    fn enter(&mut self) {
        let outer = std::mem::take(&mut self.current);
        self.enclosing.push(outer);
    }

    fn leave(&mut self) -> Block {
        let outer = self.enclosing.pop().unwrap_or_default();
        std::mem::replace(&mut self.current, outer)
    }

    // ---- the rules ---------------------------------------------------------

    /// The tangent of `result`, the copy of a primal expression of kind `kind`
    /// (operands already mapped) and type `ty`, from its operands' tangents
    /// (`tans[i]` belongs to operand `i` in `operands` order).
    fn tangent_rule(
        &mut self,
        kind: &ExprKind,
        ty: Type,
        result: ExprId,
        tans: &[Tangent],
    ) -> Result<Tangent, AutodiffError> {
        use BinaryOp as B;
        use Type::{Bool, Float};
        if !ty.is_floatlike() {
            return Ok(ZERO);
        }
        let is_leaf = matches!(kind, ExprKind::Arg(_) | ExprKind::Load(_));
        if !is_leaf && tans.iter().all(Tangent::is_zero) {
            // Nothing that varies flows in: every rule below gives zero.
            return Ok(ZERO);
        }
        let t = |i: usize| tans.get(i).copied().unwrap_or(ZERO);
        Ok(match kind {
            ExprKind::Literal(_) | ExprKind::Param(_) | ExprKind::Convert(_) => ZERO,
            ExprKind::Arg(n) => match n {
                0 => Tangent::explicit([Some(self.constant(1.0, Float)), None]),
                1 => Tangent::explicit([None, Some(self.constant(1.0, Float))]),
                _ => {
                    return Err(malformed(format!(
                        "argument {n} of a two-argument function"
                    )));
                }
            },
            ExprKind::Load(local) => {
                match self.tangent_locals.get(local.index()).copied().flatten() {
                    Some([du, dv]) => Tangent::explicit([
                        Some(self.emit(ExprKind::Load(du), ty)),
                        Some(self.emit(ExprKind::Load(dv), ty)),
                    ]),
                    None => ZERO,
                }
            }
            ExprKind::Unary(UnaryOp::Neg, _) => self.t_neg(t(0), ty),
            ExprKind::Unary(UnaryOp::Not, _) => ZERO,
            ExprKind::Binary(op, a, b) => {
                let (a, b) = (*a, *b);
                match op {
                    B::Add => self.t_add(t(0), t(1), ty),
                    B::Sub => self.t_sub(t(0), t(1), ty),
                    B::Mul => {
                        let left = self.t_scale(b, t(0));
                        let right = self.t_scale(a, t(1));
                        self.t_add(left, right, ty)
                    }
                    B::Div => {
                        // d(a/b) = da·(1/b) - db·(a/b)·(1/b); 0 where b == 0.
                        let one = self.constant(1.0, ty);
                        let inverse = self.binary(B::Div, one, b, ty);
                        let by_a = self.guard_nonzero(b, inverse, ty);
                        let left = self.t_scale(by_a, t(0));
                        let right = if t(1).is_zero() {
                            ZERO
                        } else {
                            let ratio = self.binary(B::Mul, result, inverse, ty);
                            let by_b = self.guard_nonzero(b, ratio, ty);
                            self.t_scale(by_b, t(1))
                        };
                        self.t_sub(left, right, ty)
                    }
                    B::Mod => {
                        // a - b·floor(a/b): da - floor(a/b)·db; 0 where b == 0.
                        let left = if self.needs_nonzero_guard(b) {
                            let one = self.constant(1.0, ty);
                            let keep = self.guard_nonzero(b, one, ty);
                            self.t_scale(keep, t(0))
                        } else {
                            t(0)
                        };
                        let right = if t(1).is_zero() {
                            ZERO
                        } else {
                            let q = self.binary(B::Div, a, b, ty);
                            let floor_q = self.builtin(Builtin::Floor, vec![q], ty);
                            let by_b = self.guard_nonzero(b, floor_q, ty);
                            self.t_scale(by_b, t(1))
                        };
                        self.t_sub(left, right, ty)
                    }
                    B::Eq | B::Ne | B::Lt | B::Le | B::Gt | B::Ge | B::And | B::Or => ZERO,
                }
            }
            ExprKind::Select { cond, .. } => self.t_select(*cond, t(1), t(2), ty),
            ExprKind::Splat(_) => {
                let tan = t(0);
                Tangent {
                    factor: tan.factor.map(|f| self.emit(ExprKind::Splat(f), ty)),
                    base: tan
                        .base
                        .map(|d| d.map(|d| self.emit(ExprKind::Splat(d), ty))),
                }
            }
            ExprKind::Compose(parts) => {
                let pairs: Vec<Pair> = (0..parts.len()).map(|i| self.pair(t(i), Float)).collect();
                let mut base = [None, None];
                for (dir, slot) in base.iter_mut().enumerate() {
                    if pairs
                        .iter()
                        .any(|p| p.get(dir).is_some_and(Option::is_some))
                    {
                        let components = pairs
                            .iter()
                            .map(|p| self.materialize(p.get(dir).copied().flatten(), Float))
                            .collect();
                        *slot = Some(self.emit(ExprKind::Compose(components), ty));
                    }
                }
                Tangent::explicit(base)
            }
            ExprKind::Extract(_, k) => self.tangent_component(t(0), usize::from(*k)),
            ExprKind::Swizzle(_, idx) => {
                let tan = t(0);
                let mut swizzle = |d: ExprId| self.emit(ExprKind::Swizzle(d, idx.clone()), ty);
                Tangent {
                    factor: tan.factor.map(&mut swizzle),
                    base: tan.base.map(|d| d.map(&mut swizzle)),
                }
            }
            ExprKind::Builtin(b, args) => {
                if args.len() != b.arity() {
                    return Err(malformed(format!(
                        "{} takes {} operands, found {}",
                        b.name(),
                        b.arity(),
                        args.len()
                    )));
                }
                // The arity check above makes every `arg(i)` below succeed.
                let arg = |i: usize| {
                    args.get(i)
                        .copied()
                        .ok_or_else(|| malformed(format!("{} is missing operand {i}", b.name())))
                };
                let arg_ty = self.ty(arg(0)?);
                match b {
                    Builtin::Sign
                    | Builtin::Floor
                    | Builtin::Ceil
                    | Builtin::Round
                    | Builtin::Trunc
                    | Builtin::Step
                    | Builtin::Hash
                    | Builtin::Hash2
                    | Builtin::Hash3 => ZERO,
                    Builtin::Fract => t(0),
                    Builtin::Abs => {
                        // sign(0) == 0 makes the kink's tangent 0.
                        let s = self.builtin(Builtin::Sign, vec![arg(0)?], ty);
                        self.t_scale(s, t(0))
                    }
                    Builtin::Min | Builtin::Max => {
                        let op = if *b == Builtin::Min { B::Lt } else { B::Gt };
                        self.componentwise(ty, [arg(0)?, arg(1)?], [t(0), t(1)], |s, x, d| {
                            // min(a, b) = b < a ? b : a; max with `>`.
                            let takes_b = s.binary(op, x[1], x[0], Bool);
                            Ok(s.t_select(takes_b, d[1], d[0], Float))
                        })?
                    }
                    Builtin::Clamp => self.componentwise(
                        ty,
                        [arg(0)?, arg(1)?, arg(2)?],
                        [t(0), t(1), t(2)],
                        |s, x, d| {
                            let (x, lo, hi) = (x[0], x[1], x[2]);
                            if d[1].is_zero() && d[2].is_zero() {
                                // Constant bounds: 0 where pinned to a bound
                                // (x <= lo or x >= hi, SPEC §7), else dx — so a
                                // NaN bound, which pins nothing, keeps dx.
                                let at_lo = s.binary(B::Le, x, lo, Bool);
                                let at_hi = s.binary(B::Ge, x, hi, Bool);
                                let pinned = s.binary(B::Or, at_lo, at_hi, Bool);
                                return Ok(s.t_select(pinned, ZERO, d[0], Float));
                            }
                            // Of hi when max(x, lo) >= hi (covers lo > hi,
                            // where clamp returns hi), of lo when x <= lo.
                            let lo_wins = s.binary(B::Gt, lo, x, Bool);
                            let raised = s.select(lo_wins, lo, x, Float);
                            let takes_hi = s.binary(B::Ge, raised, hi, Bool);
                            let takes_lo = s.binary(B::Le, x, lo, Bool);
                            let inner = s.t_select(takes_lo, d[1], d[0], Float);
                            Ok(s.t_select(takes_hi, d[2], inner, Float))
                        },
                    )?,
                    Builtin::Saturate => self.componentwise(ty, [arg(0)?], [t(0)], |s, x, d| {
                        let zero = s.constant(0.0, Float);
                        let one = s.constant(1.0, Float);
                        let above = s.binary(B::Lt, zero, x[0], Bool);
                        let below = s.binary(B::Lt, x[0], one, Bool);
                        let inside = s.binary(B::And, above, below, Bool);
                        Ok(s.t_select(inside, d[0], ZERO, Float))
                    })?,
                    Builtin::Mix => {
                        // a + (b - a)·t: da + (db - da)·t + (b - a)·dt.
                        let (a, bb, tt) = (arg(0)?, arg(1)?, arg(2)?);
                        let d_ba = self.t_sub(t(1), t(0), ty);
                        let scaled = self.t_scale(tt, d_ba);
                        let first = self.t_add(t(0), scaled, ty);
                        let second = if t(2).is_zero() {
                            ZERO
                        } else {
                            let diff = self.binary(B::Sub, bb, a, ty);
                            self.t_scale(diff, t(2))
                        };
                        self.t_add(first, second, ty)
                    }
                    Builtin::Smoothstep => self.componentwise(
                        ty,
                        [arg(0)?, arg(1)?, arg(2)?],
                        [t(0), t(1), t(2)],
                        |s, x, d| {
                            // r = (x - e0)/(e1 - e0), y = r²(3 - 2r) inside (0, 1):
                            // dy = F·(dx - de0) - F·r·(de1 - de0), F = 6r(1 - r)/(e1 - e0).
                            let (e0, e1, x) = (x[0], x[1], x[2]);
                            let width = s.binary(B::Sub, e1, e0, Float);
                            let offset = s.binary(B::Sub, x, e0, Float);
                            let r = s.binary(B::Div, offset, width, Float);
                            let zero = s.constant(0.0, Float);
                            let one = s.constant(1.0, Float);
                            let above = s.binary(B::Lt, zero, r, Bool);
                            let below = s.binary(B::Lt, r, one, Bool);
                            let inside = s.binary(B::And, above, below, Bool);
                            let six = s.constant(6.0, Float);
                            let six_r = s.binary(B::Mul, six, r, Float);
                            let one_minus_r = s.binary(B::Sub, one, r, Float);
                            let slope = s.binary(B::Mul, six_r, one_minus_r, Float);
                            let slope = s.binary(B::Div, slope, width, Float);
                            // Outside (0, 1), e0 == e1 included, r and F may be
                            // inf or NaN: both are guarded before any product.
                            let f = s.select(inside, slope, zero, Float);
                            let mut tangent = s.t_scale(f, d[2]);
                            if !(d[0].is_zero() && d[1].is_zero()) {
                                let r = s.select(inside, r, zero, Float);
                                let f_r = s.binary(B::Mul, f, r, Float);
                                if !d[0].is_zero() {
                                    let by_e0 = s.binary(B::Sub, f_r, f, Float);
                                    let term = s.t_scale(by_e0, d[0]);
                                    tangent = s.t_add(tangent, term, Float);
                                }
                                if !d[1].is_zero() {
                                    let term = s.t_scale(f_r, d[1]);
                                    tangent = s.t_sub(tangent, term, Float);
                                }
                            }
                            Ok(tangent)
                        },
                    )?,
                    Builtin::Fma => {
                        let left = self.t_scale(arg(1)?, t(0));
                        let right = self.t_scale(arg(0)?, t(1));
                        let product = self.t_add(left, right, ty);
                        self.t_add(product, t(2), ty)
                    }
                    Builtin::Sqrt => {
                        self.componentwise(ty, [arg(0)?, result], [t(0)], |s, x, d| {
                            // 0.5 / sqrt(x), 0 at x <= 0 (infinite or undefined).
                            let half = s.constant(0.5, Float);
                            let slope = s.binary(B::Div, half, x[1], Float);
                            let factor = s.guard_positive(x[0], slope);
                            Ok(s.t_scale(factor, d[0]))
                        })?
                    }
                    Builtin::InverseSqrt => {
                        self.componentwise(ty, [arg(0)?, result], [t(0)], |s, x, d| {
                            // -0.5 · x^(-1/2) / x, 0 at x <= 0.
                            let minus_half = s.constant(-0.5, Float);
                            let scaled = s.binary(B::Mul, minus_half, x[1], Float);
                            let slope = s.binary(B::Div, scaled, x[0], Float);
                            let factor = s.guard_positive(x[0], slope);
                            Ok(s.t_scale(factor, d[0]))
                        })?
                    }
                    Builtin::Exp => self.t_scale(result, t(0)),
                    Builtin::Exp2 => {
                        let ln2 = self.constant(LN_2, ty);
                        let factor = self.binary(B::Mul, result, ln2, ty);
                        self.t_scale(factor, t(0))
                    }
                    Builtin::Log | Builtin::Log2 => {
                        let natural = *b == Builtin::Log;
                        self.componentwise(ty, [arg(0)?], [t(0)], |s, x, d| {
                            // 1 / x (log) or 1 / (x·ln 2) (log2), 0 at x <= 0.
                            let one = s.constant(1.0, Float);
                            let denominator = if natural {
                                x[0]
                            } else {
                                let ln2 = s.constant(LN_2, Float);
                                s.binary(B::Mul, x[0], ln2, Float)
                            };
                            let slope = s.binary(B::Div, one, denominator, Float);
                            let factor = s.guard_positive(x[0], slope);
                            Ok(s.t_scale(factor, d[0]))
                        })?
                    }
                    Builtin::Pow => self.componentwise(
                        ty,
                        [arg(0)?, arg(1)?, result],
                        [t(0), t(1)],
                        |s, x, d| {
                            let (base, exponent, power) = (x[0], x[1], x[2]);
                            let mut tangent = ZERO;
                            if !d[0].is_zero() {
                                // p·x^(p-1), where that is finite.
                                let one = s.constant(1.0, Float);
                                let p_minus_1 = s.binary(B::Sub, exponent, one, Float);
                                let lower = s.builtin(Builtin::Pow, vec![base, p_minus_1], Float);
                                let slope = s.binary(B::Mul, exponent, lower, Float);
                                let factor = match s.pow_base_guard(base, exponent) {
                                    Some(ok) => {
                                        let zero = s.constant(0.0, Float);
                                        s.select(ok, slope, zero, Float)
                                    }
                                    None => slope,
                                };
                                tangent = s.t_scale(factor, d[0]);
                            }
                            if !d[1].is_zero() {
                                // ln(x)·x^p, only for x > 0 (elsewhere pow is
                                // not differentiable in p).
                                let ln = s.builtin(Builtin::Log, vec![base], Float);
                                let slope = s.binary(B::Mul, ln, power, Float);
                                let factor = s.guard_positive(base, slope);
                                let by_exponent = s.t_scale(factor, d[1]);
                                tangent = s.t_add(tangent, by_exponent, Float);
                            }
                            Ok(tangent)
                        },
                    )?,
                    Builtin::Sin => {
                        let c = self.builtin(Builtin::Cos, vec![arg(0)?], ty);
                        self.t_scale(c, t(0))
                    }
                    Builtin::Cos => {
                        let s = self.builtin(Builtin::Sin, vec![arg(0)?], ty);
                        let minus_s = self.unary(UnaryOp::Neg, s, ty);
                        self.t_scale(minus_s, t(0))
                    }
                    Builtin::Tan => {
                        // 1 + tan², finite wherever tan is.
                        let one = self.constant(1.0, ty);
                        let square = self.binary(B::Mul, result, result, ty);
                        let factor = self.binary(B::Add, one, square, ty);
                        self.t_scale(factor, t(0))
                    }
                    Builtin::Asin | Builtin::Acos => {
                        let negate = *b == Builtin::Acos;
                        self.componentwise(ty, [arg(0)?], [t(0)], |s, x, d| {
                            // ±1/sqrt(1 - x²), 0 at |x| >= 1; (1-x)(1+x) is
                            // the accurate form of 1 - x² near ±1.
                            let one = s.constant(1.0, Float);
                            let below = s.binary(B::Sub, one, x[0], Float);
                            let above = s.binary(B::Add, one, x[0], Float);
                            let room = s.binary(B::Mul, below, above, Float);
                            let slope = s.builtin(Builtin::InverseSqrt, vec![room], Float);
                            let slope = if negate {
                                s.unary(UnaryOp::Neg, slope, Float)
                            } else {
                                slope
                            };
                            let factor = s.guard_positive(room, slope);
                            Ok(s.t_scale(factor, d[0]))
                        })?
                    }
                    Builtin::Atan => {
                        let one = self.constant(1.0, ty);
                        let square = self.binary(B::Mul, arg(0)?, arg(0)?, ty);
                        let denominator = self.binary(B::Add, one, square, ty);
                        let factor = self.binary(B::Div, one, denominator, ty);
                        self.t_scale(factor, t(0))
                    }
                    Builtin::Atan2 => {
                        self.componentwise(ty, [arg(0)?, arg(1)?], [t(0), t(1)], |s, x, d| {
                            // (x·dy - y·dx) / (x² + y²), 0 at the origin.
                            let (y, x) = (x[0], x[1]);
                            let xx = s.binary(B::Mul, x, x, Float);
                            let yy = s.binary(B::Mul, y, y, Float);
                            let radius2 = s.binary(B::Add, xx, yy, Float);
                            let one = s.constant(1.0, Float);
                            let inverse = s.binary(B::Div, one, radius2, Float);
                            let inverse = s.guard_positive(radius2, inverse);
                            let by_y = if d[0].is_zero() {
                                ZERO
                            } else {
                                let f = s.binary(B::Mul, x, inverse, Float);
                                s.t_scale(f, d[0])
                            };
                            let by_x = if d[1].is_zero() {
                                ZERO
                            } else {
                                let f = s.binary(B::Mul, y, inverse, Float);
                                s.t_scale(f, d[1])
                            };
                            Ok(s.t_sub(by_y, by_x, Float))
                        })?
                    }
                    Builtin::Sinh => {
                        let c = self.builtin(Builtin::Cosh, vec![arg(0)?], ty);
                        self.t_scale(c, t(0))
                    }
                    Builtin::Cosh => {
                        let s = self.builtin(Builtin::Sinh, vec![arg(0)?], ty);
                        self.t_scale(s, t(0))
                    }
                    Builtin::Tanh => {
                        // sech² x = 4w / (1 + w)² with w = e^(-2|x|): no
                        // cancellation, where 1 - tanh² loses every digit
                        // once tanh rounds to ±1 (|x| > 9 gave 0, and 6%
                        // off at x = 8).
                        let magnitude = self.builtin(Builtin::Abs, vec![arg(0)?], ty);
                        let minus_two = self.constant(-2.0, ty);
                        let exponent = self.binary(B::Mul, minus_two, magnitude, ty);
                        let w = self.builtin(Builtin::Exp, vec![exponent], ty);
                        let one = self.constant(1.0, ty);
                        let four = self.constant(4.0, ty);
                        let sum = self.binary(B::Add, one, w, ty);
                        let square = self.binary(B::Mul, sum, sum, ty);
                        let numerator = self.binary(B::Mul, four, w, ty);
                        let factor = self.binary(B::Div, numerator, square, ty);
                        self.t_scale(factor, t(0))
                    }
                    Builtin::Radians | Builtin::Degrees => {
                        // The same f32 constant the primal multiplies by.
                        let k = if *b == Builtin::Radians {
                            RADIANS_PER_DEGREE
                        } else {
                            DEGREES_PER_RADIAN
                        };
                        let factor = self.constant(k, ty);
                        self.t_scale(factor, t(0))
                    }
                    Builtin::Dot => {
                        let (a, bb) = (arg(0)?, arg(1)?);
                        let da = self.pair(t(0), arg_ty);
                        let db = self.pair(t(1), arg_ty);
                        let left = da.map(|d| d.map(|d| self.dot(d, bb)));
                        let right = db.map(|d| d.map(|d| self.dot(a, d)));
                        self.t_add(Tangent::explicit(left), Tangent::explicit(right), Float)
                    }
                    Builtin::Length => self.length_tangent(arg(0)?, result, t(0)),
                    Builtin::Distance => {
                        let diff = self.binary(B::Sub, arg(0)?, arg(1)?, arg_ty);
                        let d_diff = self.t_sub(t(0), t(1), arg_ty);
                        self.length_tangent(diff, result, d_diff)
                    }
                    Builtin::Normalize => {
                        if !arg_ty.is_vector() {
                            // normalize(x) = sign(x) for a float.
                            ZERO
                        } else {
                            // (dv - n·dot(n, dv)) / |v|, 0 at v == 0.
                            let length = self.builtin(Builtin::Length, vec![arg(0)?], Float);
                            let one = self.constant(1.0, Float);
                            let inverse = self.binary(B::Div, one, length, Float);
                            let inverse = self.guard_positive(length, inverse);
                            let inverse = self.emit(ExprKind::Splat(inverse), ty);
                            let dv = self.pair(t(0), ty);
                            let across = dv.map(|d| {
                                d.map(|d| {
                                    let along = self.dot(result, d);
                                    let along = self.emit(ExprKind::Splat(along), ty);
                                    let projection = self.binary(B::Mul, result, along, ty);
                                    self.binary(B::Sub, d, projection, ty)
                                })
                            });
                            self.t_scale(inverse, Tangent::explicit(across))
                        }
                    }
                    Builtin::Cross => {
                        let (a, bb) = (arg(0)?, arg(1)?);
                        let da = self.pair(t(0), ty);
                        let db = self.pair(t(1), ty);
                        let left =
                            da.map(|d| d.map(|d| self.builtin(Builtin::Cross, vec![d, bb], ty)));
                        let right =
                            db.map(|d| d.map(|d| self.builtin(Builtin::Cross, vec![a, d], ty)));
                        self.t_add(Tangent::explicit(left), Tangent::explicit(right), ty)
                    }
                }
            }
        })
    }

    /// Tangent of `length(v)` given `result == length(v)`: `dot(v/|v|, dv)`,
    /// 0 at `v == 0`; for a float, `sign(v)·dv`.
    fn length_tangent(&mut self, v: ExprId, result: ExprId, dv: Tangent) -> Tangent {
        let vty = self.ty(v);
        if dv.is_zero() {
            return ZERO;
        }
        if !vty.is_vector() {
            let s = self.builtin(Builtin::Sign, vec![v], vty);
            return self.t_scale(s, dv);
        }
        let zero = self.constant(0.0, Type::Float);
        let positive = self.binary(BinaryOp::Gt, result, zero, Type::Bool);
        let length = self.emit(ExprKind::Splat(result), vty);
        let direction = self.binary(BinaryOp::Div, v, length, vty);
        let zero_vector = self.constant(0.0, vty);
        let direction = self.select(positive, direction, zero_vector, vty);
        let dv = self.pair(dv, vty);
        Tangent::explicit(dv.map(|d| d.map(|d| self.dot(direction, d))))
    }

    /// When `p·x^(p-1)` is finite for a finite base `x` (None: always). With a
    /// constant exponent most of the condition is decided here.
    fn pow_base_guard(&mut self, base: ExprId, exponent: ExprId) -> Option<ExprId> {
        use BinaryOp as B;
        use Type::{Bool, Float};
        let zero = self.constant(0.0, Float);
        match self.constant_components(exponent).as_deref() {
            // Integer p >= 1: x^(p-1) has a non-negative integer power.
            Some([p]) if *p == p.trunc() && *p >= 1.0 => None,
            // Integer p < 1: a pole (or 0·inf) at x == 0 only.
            Some([p]) if *p == p.trunc() => Some(self.binary(B::Ne, base, zero, Bool)),
            // Non-integer p: undefined for x < 0, a pole at 0 unless p > 1.
            Some([p]) if *p > 1.0 => Some(self.binary(B::Ge, base, zero, Bool)),
            Some([_]) => Some(self.binary(B::Gt, base, zero, Bool)),
            _ => {
                let one = self.constant(1.0, Float);
                let positive = self.binary(B::Gt, base, zero, Bool);
                let at_zero = self.binary(B::Eq, base, zero, Bool);
                let high = self.binary(B::Ge, exponent, one, Bool);
                let zero_ok = self.binary(B::And, at_zero, high, Bool);
                let negative = self.binary(B::Lt, base, zero, Bool);
                let whole = self.builtin(Builtin::Trunc, vec![exponent], Float);
                let integral = self.binary(B::Eq, whole, exponent, Bool);
                let negative_ok = self.binary(B::And, negative, integral, Bool);
                let either = self.binary(B::Or, positive, zero_ok, Bool);
                Some(self.binary(B::Or, either, negative_ok, Bool))
            }
        }
    }

    // ---- emitters ----------------------------------------------------------

    /// Appends an expression and its `Eval` to the current block.
    fn emit(&mut self, kind: ExprKind, ty: Type) -> ExprId {
        let id = ExprId(self.exprs.len() as u32);
        self.exprs.push(Expr {
            kind,
            ty,
            span: self.span,
            name: None,
        });
        self.current.push(Stmt::Eval(id));
        id
    }

    fn ty(&self, id: ExprId) -> Type {
        self.exprs.get(id.index()).map_or(Type::Float, |e| e.ty)
    }

    /// `value` as a float or float-vector constant, evaluated once in the
    /// prologue (a `Splat` of a literal for vectors).
    fn constant(&mut self, value: f32, ty: Type) -> ExprId {
        let key = (ty, value.to_bits());
        if let Some(&id) = self.constants.get(&key) {
            return id;
        }
        let kind = if ty.is_vector() {
            ExprKind::Splat(self.constant(value, Type::Float))
        } else {
            ExprKind::Literal(Literal::Float(value))
        };
        let id = ExprId(self.exprs.len() as u32);
        self.exprs.push(Expr {
            kind,
            ty,
            span: self.src.span,
            name: None,
        });
        self.prologue.push(Stmt::Eval(id));
        self.constants.insert(key, id);
        id
    }

    /// The components of a float constant (`Literal`, `Splat` or `Compose` of
    /// literals), if `id` is one.
    fn constant_components(&self, id: ExprId) -> Option<Vec<f32>> {
        let expr = self.exprs.get(id.index())?;
        match &expr.kind {
            ExprKind::Literal(Literal::Float(x)) => Some(vec![*x]),
            ExprKind::Splat(s) => {
                let x = self.constant_components(*s)?;
                Some(x.repeat(expr.ty.width()))
            }
            ExprKind::Compose(parts) => {
                let mut out = Vec::with_capacity(parts.len());
                for p in parts {
                    out.extend(self.constant_components(*p)?);
                }
                Some(out)
            }
            _ => None,
        }
    }

    /// A tangent's value where one is needed: the symbolic zero becomes `0`.
    fn materialize(&mut self, tangent: Option<ExprId>, ty: Type) -> ExprId {
        match tangent {
            Some(id) => id,
            None => self.constant(0.0, ty),
        }
    }

    /// The two directions of `tangent` as separate values (of type `ty`).
    fn pair(&mut self, tangent: Tangent, ty: Type) -> Pair {
        match tangent.factor {
            None => tangent.base,
            Some(f) => tangent
                .base
                .map(|d| d.map(|d| self.binary(BinaryOp::Mul, f, d, ty))),
        }
    }

    fn unary(&mut self, op: UnaryOp, a: ExprId, ty: Type) -> ExprId {
        self.emit(ExprKind::Unary(op, a), ty)
    }

    fn binary(&mut self, op: BinaryOp, a: ExprId, b: ExprId, ty: Type) -> ExprId {
        self.emit(ExprKind::Binary(op, a, b), ty)
    }

    fn builtin(&mut self, b: Builtin, args: Vec<ExprId>, ty: Type) -> ExprId {
        self.emit(ExprKind::Builtin(b, args), ty)
    }

    fn select(&mut self, cond: ExprId, accept: ExprId, reject: ExprId, ty: Type) -> ExprId {
        self.emit(
            ExprKind::Select {
                cond,
                accept,
                reject,
            },
            ty,
        )
    }

    /// `dot(a, b)`, or `a * b` for floats.
    fn dot(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let ty = self.ty(a);
        if ty.is_vector() {
            self.builtin(Builtin::Dot, vec![a, b], Type::Float)
        } else {
            self.binary(BinaryOp::Mul, a, b, Type::Float)
        }
    }

    /// `x > 0 ? value : 0` for scalar floats.
    fn guard_positive(&mut self, x: ExprId, value: ExprId) -> ExprId {
        let zero = self.constant(0.0, Type::Float);
        let positive = self.binary(BinaryOp::Gt, x, zero, Type::Bool);
        self.select(positive, value, zero, Type::Float)
    }

    /// Whether `divisor` may be zero (it is not a constant without zeros).
    fn needs_nonzero_guard(&self, divisor: ExprId) -> bool {
        self.constant_components(divisor)
            .is_none_or(|c| c.contains(&0.0))
    }

    /// `value` where `divisor != 0`, else 0, per component (`value` and
    /// `divisor` of type `ty`).
    fn guard_nonzero(&mut self, divisor: ExprId, value: ExprId, ty: Type) -> ExprId {
        use BinaryOp as B;
        if !self.needs_nonzero_guard(divisor) {
            return value;
        }
        let zero = self.constant(0.0, Type::Float);
        let scalar_divisor = match self.exprs.get(divisor.index()).map(|e| &e.kind) {
            Some(ExprKind::Splat(s)) => Some(*s),
            _ if !ty.is_vector() => Some(divisor),
            _ => None,
        };
        if let Some(s) = scalar_divisor {
            let nonzero = self.binary(B::Ne, s, zero, Type::Bool);
            let zeros = self.constant(0.0, ty);
            return self.select(nonzero, value, zeros, ty);
        }
        let parts = (0..ty.width())
            .map(|k| {
                let d = self.component(divisor, k);
                let v = self.component(value, k);
                let nonzero = self.binary(B::Ne, d, zero, Type::Bool);
                self.select(nonzero, v, zero, Type::Float)
            })
            .collect();
        self.emit(ExprKind::Compose(parts), ty)
    }

    /// Component `k` of a float vector; looks through `Splat` and `Compose`
    /// (their operands are evaluated, and visible, wherever they are).
    fn component(&mut self, id: ExprId, k: usize) -> ExprId {
        let (kind, ty) = match self.exprs.get(id.index()) {
            Some(e) => (e.kind.clone(), e.ty),
            None => return id,
        };
        if let ExprKind::Compose(parts) = &kind
            && let Some(&part) = parts.get(k)
        {
            return part;
        }
        match kind {
            ExprKind::Splat(s) => s,
            _ if ty.is_vector() => self.emit(ExprKind::Extract(id, k as u8), Type::Float),
            _ => id,
        }
    }

    /// Component `k` of a vector tangent. A component that is a materialised
    /// zero becomes the symbolic zero again.
    fn tangent_component(&mut self, tangent: Tangent, k: usize) -> Tangent {
        let mut base = [None, None];
        for (slot, d) in base.iter_mut().zip(tangent.base) {
            if let Some(d) = d {
                let c = self.component(d, k);
                let zero = self
                    .constant_components(c)
                    .is_some_and(|v| v.iter().all(|x| *x == 0.0));
                if !zero {
                    *slot = Some(c);
                }
            }
        }
        if base == [None, None] {
            return ZERO;
        }
        Tangent {
            factor: tangent.factor.map(|f| self.component(f, k)),
            base,
        }
    }

    /// Applies a scalar rule to each component of a vector operation (scalar
    /// operations go straight to `rule`) and composes the results. Used where
    /// a rule needs a per-component `Select`. Vector `args` and tangents are
    /// split; scalar ones are passed unchanged.
    fn componentwise<F, const N: usize, const M: usize>(
        &mut self,
        ty: Type,
        args: [ExprId; N],
        tans: [Tangent; M],
        mut rule: F,
    ) -> Result<Tangent, AutodiffError>
    where
        F: FnMut(&mut Self, [ExprId; N], [Tangent; M]) -> Result<Tangent, AutodiffError>,
    {
        if !ty.is_vector() {
            return rule(self, args, tans);
        }
        let mut parts: [Vec<Option<ExprId>>; 2] = [Vec::new(), Vec::new()];
        for k in 0..ty.width() {
            let xs = args.map(|a| self.component(a, k));
            let ts = tans.map(|t| self.tangent_component(t, k));
            let r = rule(self, xs, ts)?;
            let [du, dv] = self.pair(r, Type::Float);
            let [du_parts, dv_parts] = &mut parts;
            du_parts.push(du);
            dv_parts.push(dv);
        }
        let mut base = [None, None];
        for (slot, components) in base.iter_mut().zip(parts) {
            if components.iter().any(Option::is_some) {
                let ids = components
                    .into_iter()
                    .map(|c| self.materialize(c, Type::Float))
                    .collect();
                *slot = Some(self.emit(ExprKind::Compose(ids), ty));
            }
        }
        Ok(Tangent::explicit(base))
    }

    // ---- tangent arithmetic with symbolic zeros and factors ----------------

    /// The factor of a nonzero tangent as a value (1 when implicit).
    fn factor_value(&mut self, t: Tangent, ty: Type) -> ExprId {
        match t.factor {
            Some(f) => f,
            None => self.constant(1.0, ty),
        }
    }

    fn t_add(&mut self, a: Tangent, b: Tangent, ty: Type) -> Tangent {
        self.t_combine(BinaryOp::Add, a, b, ty)
    }

    fn t_sub(&mut self, a: Tangent, b: Tangent, ty: Type) -> Tangent {
        self.t_combine(BinaryOp::Sub, a, b, ty)
    }

    /// `a + b` or `a - b`: factors combine when the bases agree.
    fn t_combine(&mut self, op: BinaryOp, a: Tangent, b: Tangent, ty: Type) -> Tangent {
        if b.is_zero() {
            return a;
        }
        if a.is_zero() {
            return if op == BinaryOp::Sub {
                self.t_neg(b, ty)
            } else {
                b
            };
        }
        if a.base == b.base {
            let fa = self.factor_value(a, ty);
            let fb = self.factor_value(b, ty);
            return Tangent {
                factor: Some(self.binary(op, fa, fb, ty)),
                base: a.base,
            };
        }
        let pa = self.pair(a, ty);
        let pb = self.pair(b, ty);
        let mut base = [None, None];
        for ((slot, from_a), from_b) in base.iter_mut().zip(pa).zip(pb) {
            *slot = match (from_a, from_b) {
                (Some(x), Some(y)) => Some(self.binary(op, x, y, ty)),
                (x, None) => x,
                (None, Some(y)) if op == BinaryOp::Sub => Some(self.unary(UnaryOp::Neg, y, ty)),
                (None, y) => y,
            };
        }
        Tangent::explicit(base)
    }

    fn t_neg(&mut self, a: Tangent, ty: Type) -> Tangent {
        if a.is_zero() {
            return ZERO;
        }
        let factor = match a.factor {
            Some(f) => self.unary(UnaryOp::Neg, f, ty),
            None => self.constant(-1.0, ty),
        };
        Tangent {
            factor: Some(factor),
            base: a.base,
        }
    }

    /// `factor · tangent` (same type).
    fn t_scale(&mut self, factor: ExprId, a: Tangent) -> Tangent {
        if a.is_zero() {
            return ZERO;
        }
        let ty = self.ty(factor);
        let factor = match a.factor {
            Some(g) => self.binary(BinaryOp::Mul, factor, g, ty),
            None => factor,
        };
        Tangent {
            factor: Some(factor),
            base: a.base,
        }
    }

    /// `cond ? a : b`; with one base (or a zero side) only the factor is
    /// selected. `a` and `b` are operand tangents, finite where the inputs
    /// are, so `0 · base` stays 0.
    fn t_select(&mut self, cond: ExprId, a: Tangent, b: Tangent, ty: Type) -> Tangent {
        if a.is_zero() && b.is_zero() {
            return ZERO;
        }
        // One factor select over a shared base is only sound when both arms
        // have that base. With a zero arm the other arm's base is still
        // evaluated where that arm is not taken, and there it may be NaN or
        // inf (`u > 0 ? v * sqrt(u) : 0.5` at u < 0): `select(c, 1, 0) * base`
        // would give NaN where SPEC §7 wants the untaken arm's 0. So a zero
        // arm selects each direction separately, which discards the base.
        if !a.is_zero() && !b.is_zero() && a.base == b.base {
            let base = a.base;
            let fa = self.factor_value(a, ty);
            let fb = self.factor_value(b, ty);
            return Tangent {
                factor: Some(self.select(cond, fa, fb, ty)),
                base,
            };
        }
        let pa = self.pair(a, ty);
        let pb = self.pair(b, ty);
        let mut base = [None, None];
        for ((slot, from_a), from_b) in base.iter_mut().zip(pa).zip(pb) {
            if from_a.is_some() || from_b.is_some() {
                let accept = self.materialize(from_a, ty);
                let reject = self.materialize(from_b, ty);
                *slot = Some(self.select(cond, accept, reject, ty));
            }
        }
        Tangent::explicit(base)
    }
}

fn tangent_name(dir: usize, name: &str) -> String {
    let axis = if dir == 0 { "u" } else { "v" };
    format!("d_{axis}_{name}")
}

#[cfg(test)]
mod tests;
