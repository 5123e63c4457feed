//! Lowering of checked bodies to the flat IR: inlining and return lowering.
//!
//! Every call is inlined (the language has no recursion), so an entry point
//! becomes one [`ir::Function`]. Returns become a single exit: a function
//! whose only `return` ends its body yields that value directly; otherwise a
//! result local and a `done` flag carry it, statements after an `if` with a
//! returning arm move into the other arm, and anything that may run after a
//! return elsewhere is guarded by `if !done`. The size limit of SPEC §8 is
//! enforced here, while inlining, so an inlining bomb stops early.

use super::Program;
use super::tast::*;
use crate::diag::Diagnostic;
use crate::ir::{self, ConstValue, ExprId, ExprKind, Literal, LocalId, Span, Stmt, Type};

/// The most IR operations an entry point may have after inlining (SPEC §8).
pub const MAX_PROGRAM_OPS: usize = 1_000_000;

/// The deepest nesting an entry point may reach once its calls are inlined:
/// each inlined call, expression operand and nested block is a level. The
/// parser holds one function to 256 levels (SPEC §8), but a chain of calls
/// nests each callee inside its call site, and statements after an early
/// `return` move into the guard's arm, so without this bound a 1 MiB file
/// could nest 100,000 levels deep, and every stage that recurses over
/// blocks and expressions (this lowering, the passes, the interpreter, the
/// back ends, naga) would overflow its stack. The stages run on threads
/// sized for this depth ([`crate::stack`]).
pub const MAX_INLINED_DEPTH: usize = 1024;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Flow {
    /// Control reaches the end without returning.
    Falls,
    /// Every path returned.
    Returns,
    /// Some paths may have returned (the `done` flag says which).
    Maybe,
}

#[derive(Clone, Copy)]
enum Binding {
    Value(ExprId),
    Local(LocalId),
}

/// How one inlined function instance returns.
struct Frame {
    fn_name: String,
    vars: Vec<Option<Binding>>,
    ret_ty: Type,
    /// Set when the body's only return is its last statement.
    direct: Option<ExprId>,
    simple_tail: bool,
    ret_local: Option<LocalId>,
    done_local: Option<LocalId>,
}

pub struct Lowerer<'p> {
    program: &'p Program,
    f: ir::Function,
    blocks: Vec<Vec<Stmt>>,
    /// The chain of inlined calls, for the size-limit diagnostic.
    call_stack: Vec<(String, Span)>,
    /// Levels of inlined calls, expressions and blocks around the current
    /// point ([`MAX_INLINED_DEPTH`]).
    depth: usize,
}

/// The reason lowering stopped.
pub type LowerResult<T> = Result<T, Box<Diagnostic>>;

/// Where a statement starts, for a diagnostic; `fallback` for an empty block.
fn stmt_span(s: &TStmt, fallback: Span) -> Span {
    match s {
        TStmt::Let { value, .. } | TStmt::Assign { value, .. } | TStmt::Return(value) => value.span,
        TStmt::If { span, .. } | TStmt::For { span, .. } => *span,
        TStmt::Block(b) => b.first().map_or(fallback, |s| stmt_span(s, fallback)),
    }
}

fn count_returns(stmts: &[TStmt]) -> usize {
    stmts
        .iter()
        .map(|s| match s {
            TStmt::Return(_) => 1,
            TStmt::Block(b) => count_returns(b),
            TStmt::If {
                then, otherwise, ..
            } => count_returns(then) + count_returns(otherwise),
            TStmt::For { body, .. } => count_returns(body),
            _ => 0,
        })
        .sum()
}

impl<'p> Lowerer<'p> {
    pub fn new(
        program: &'p Program,
        name: &str,
        args: Vec<(String, Type)>,
        ret_ty: Type,
        span: Span,
    ) -> Self {
        Lowerer {
            program,
            f: ir::Function {
                name: name.to_string(),
                args,
                locals: Vec::new(),
                exprs: Vec::new(),
                body: Vec::new(),
                result: ExprId(0),
                ret_ty,
                span,
            },
            blocks: vec![Vec::new()],
            call_stack: Vec::new(),
            depth: 0,
        }
    }

    /// The inlining chain as notes and the first call as a label.
    fn with_chain(&self, mut d: Diagnostic) -> Box<Diagnostic> {
        // The first frame is the entry point itself.
        let calls = self.call_stack.get(1..).unwrap_or(&[]);
        let chain: Vec<&str> = calls.iter().map(|(n, _)| n.as_str()).collect();
        if !chain.is_empty() {
            const SHOWN: usize = 32;
            let shown = if chain.len() > 2 * SHOWN {
                let head = chain.get(..SHOWN).unwrap_or(&[]);
                let tail = chain.get(chain.len() - SHOWN..).unwrap_or(&[]);
                format!(
                    "{} → … ({} more) … → {}",
                    head.join(" → "),
                    chain.len() - 2 * SHOWN,
                    tail.join(" → ")
                )
            } else {
                chain.join(" → ")
            };
            d = d.with_note(format!("inlining chain: {} → {shown}", self.f.name));
        }
        for (name, s) in calls.iter().take(1) {
            d = d.with_secondary(*s, format!("`{name}` called here"));
        }
        Box::new(d)
    }

    /// Enters one level of nesting ([`MAX_INLINED_DEPTH`]); `leave` undoes it.
    fn enter(&mut self, span: Span) -> LowerResult<()> {
        self.depth += 1;
        if self.depth <= MAX_INLINED_DEPTH {
            return Ok(());
        }
        let d = Diagnostic::error(
            format!(
                "nesting too deep: more than {MAX_INLINED_DEPTH} levels after inlining `{}`",
                self.f.name
            ),
            span,
            "the limit was reached here",
        )
        .with_help(
            "each inlined call nests its callee inside the call, and statements after an early \
             `return` nest inside its guard: shorten chains of calls, or compute with a `var` \
             instead of many early returns",
        )
        .with_note(format!(
            "nesting is limited to {MAX_INLINED_DEPTH} levels across calls (256 within one function)"
        ));
        Err(self.with_chain(d))
    }

    fn leave(&mut self) {
        self.depth = self.depth.saturating_sub(1);
    }

    fn too_large(&self, span: Span) -> Box<Diagnostic> {
        let d = Diagnostic::error(
            format!(
                "program too large: more than {MAX_PROGRAM_OPS} operations after inlining `{}`",
                self.f.name
            ),
            span,
            "the limit was reached while inlining this",
        )
        .with_help(
            "call expensive functions fewer times, or use a `for` loop instead of repeated calls",
        )
        .with_note("SPEC §8: program size after inlining is limited to 10^6 operations");
        self.with_chain(d)
    }

    /// Appends an expression and its `Eval` to the current block.
    fn push(&mut self, kind: ExprKind, ty: Type, span: Span) -> LowerResult<ExprId> {
        if self.f.exprs.len() >= MAX_PROGRAM_OPS {
            return Err(self.too_large(span));
        }
        let id = ExprId(self.f.exprs.len() as u32);
        self.f.exprs.push(ir::Expr {
            kind,
            ty,
            span,
            name: None,
        });
        self.emit(Stmt::Eval(id));
        Ok(id)
    }

    fn emit(&mut self, s: Stmt) {
        if let Some(b) = self.blocks.last_mut() {
            b.push(s);
        }
    }

    fn new_local(&mut self, name: &str, ty: Type, span: Span) -> LocalId {
        let id = LocalId(self.f.locals.len() as u32);
        self.f.locals.push(ir::Local {
            name: name.to_string(),
            ty,
            span,
        });
        id
    }

    fn literal(&mut self, l: Literal, span: Span) -> LowerResult<ExprId> {
        self.push(ExprKind::Literal(l), l.ty(), span)
    }

    fn constant(&mut self, v: &ConstValue, span: Span) -> LowerResult<ExprId> {
        match v {
            ConstValue::Bool(b) => self.literal(Literal::Bool(*b), span),
            ConstValue::Int(i) => self.literal(Literal::Int(*i), span),
            ConstValue::Float(c) => {
                if let [x] = c.as_slice() {
                    return self.literal(Literal::Float(*x), span);
                }
                let parts = c
                    .iter()
                    .map(|x| self.literal(Literal::Float(*x), span))
                    .collect::<LowerResult<Vec<_>>>()?;
                let ty = Type::float_of_width(c.len()).unwrap_or(Type::Float);
                self.push(ExprKind::Compose(parts), ty, span)
            }
        }
    }

    /// Lowers the body of an entry point (or a constant expression).
    pub fn lower_entry(
        mut self,
        fn_id: Option<FnId>,
        value: Option<&TExpr>,
    ) -> LowerResult<ir::Function> {
        let result = match (fn_id, value) {
            (Some(id), _) => {
                let args: Vec<ExprId> = (0..self.f.args.len())
                    .map(|i| {
                        let ty = self.f.args.get(i).map_or(Type::Float, |a| a.1);
                        let span = self.f.span;
                        self.push(ExprKind::Arg(i as u32), ty, span)
                    })
                    .collect::<LowerResult<_>>()?;
                for (i, (name, _)) in self.f.args.clone().iter().enumerate() {
                    if let Some(e) = args.get(i).and_then(|e| self.f.exprs.get_mut(e.index())) {
                        e.name = Some(name.clone());
                    }
                }
                self.inline(id, args, self.f.span)?
            }
            (None, Some(e)) => {
                let mut frame = Frame {
                    fn_name: String::new(),
                    vars: Vec::new(),
                    ret_ty: e.ty,
                    direct: None,
                    simple_tail: true,
                    ret_local: None,
                    done_local: None,
                };
                self.expr(e, &mut frame)?
            }
            (None, None) => self.literal(Literal::Float(0.0), self.f.span)?,
        };
        self.f.result = result;
        self.f.body = self.blocks.pop().unwrap_or_default();
        Ok(self.f)
    }

    /// Inlines user function `id` applied to already-evaluated `args`.
    fn inline(&mut self, id: FnId, args: Vec<ExprId>, call_span: Span) -> LowerResult<ExprId> {
        self.enter(call_span)?;
        let result = self.inline_body(id, args, call_span);
        self.leave();
        result
    }

    fn inline_body(&mut self, id: FnId, args: Vec<ExprId>, call_span: Span) -> LowerResult<ExprId> {
        let program = self.program;
        let (Some(def), Some(body)) = (
            program.fns.get(id),
            program.bodies.get(id).and_then(Option::as_ref),
        ) else {
            return Err(Box::new(
                Diagnostic::error(
                    "internal error: call to a function without a checked body",
                    call_span,
                    "here",
                )
                .with_note("this is a bug in Wrinkle; please report it"),
            ));
        };
        self.call_stack.push((def.name.clone(), call_span));
        let returns = count_returns(&body.body);
        let simple_tail = returns == 1 && matches!(body.body.last(), Some(TStmt::Return(_)));
        let mut frame = Frame {
            fn_name: def.name.clone(),
            vars: vec![None; body.vars.len()],
            ret_ty: body.ret,
            direct: None,
            simple_tail,
            ret_local: None,
            done_local: None,
        };
        for (&var, &arg) in body.params.iter().zip(&args) {
            if let Some(slot) = frame.vars.get_mut(var) {
                *slot = Some(Binding::Value(arg));
            }
        }
        if !simple_tail {
            let span = def.span;
            frame.ret_local = Some(self.new_local(&format!("{}_result", def.name), body.ret, span));
            let done = self.new_local(&format!("{}_done", def.name), Type::Bool, span);
            let f = self.literal(Literal::Bool(false), span)?;
            self.emit(Stmt::Store {
                local: done,
                value: f,
            });
            frame.done_local = Some(done);
        }
        let flow = self.stmts(&body.body, &mut frame, &body.vars)?;
        let result = match (frame.direct, frame.ret_local) {
            (Some(e), _) if frame.simple_tail => e,
            (_, Some(local)) => self.push(ExprKind::Load(local), body.ret, def.span)?,
            _ => {
                return Err(Box::new(
                    Diagnostic::error(
                        format!("internal error: `{}` produced no value", frame.fn_name),
                        def.span,
                        "here",
                    )
                    .with_note("this is a bug in Wrinkle; please report it"),
                ));
            }
        };
        let _ = flow;
        self.call_stack.pop();
        Ok(result)
    }

    fn binding(&self, frame: &Frame, var: VarId, span: Span) -> LowerResult<Binding> {
        frame.vars.get(var).copied().flatten().ok_or_else(|| {
            Box::new(
                Diagnostic::error("internal error: unbound variable", span, "here")
                    .with_note("this is a bug in Wrinkle; please report it"),
            )
        })
    }

    fn expr(&mut self, e: &TExpr, frame: &mut Frame) -> LowerResult<ExprId> {
        self.enter(e.span)?;
        let result = self.expr_kind(e, frame);
        self.leave();
        result
    }

    fn expr_kind(&mut self, e: &TExpr, frame: &mut Frame) -> LowerResult<ExprId> {
        let span = e.span;
        let ty = e.ty;
        match &e.kind {
            TKind::Lit(l) => self.literal(*l, span),
            TKind::Const(v) => self.constant(v, span),
            TKind::Var(var) => match self.binding(frame, *var, span)? {
                Binding::Value(id) => Ok(id),
                Binding::Local(l) => self.push(ExprKind::Load(l), ty, span),
            },
            TKind::Param(i) => self.push(ExprKind::Param(*i), ty, span),
            TKind::Unary(op, a) => {
                let a = self.expr(a, frame)?;
                self.push(ExprKind::Unary(*op, a), ty, span)
            }
            TKind::Binary(op, a, b) => {
                let a = self.expr(a, frame)?;
                let b = self.expr(b, frame)?;
                self.push(ExprKind::Binary(*op, a, b), ty, span)
            }
            TKind::Chain(first, steps) => {
                let mut acc = self.expr(first, frame)?;
                for (op, rhs) in steps {
                    let r = self.expr(rhs, frame)?;
                    acc = self.push(ExprKind::Binary(*op, acc, r), ty, rhs.span)?;
                }
                Ok(acc)
            }
            TKind::Select(c, a, b) => {
                let cond = self.expr(c, frame)?;
                let accept = self.expr(a, frame)?;
                let reject = self.expr(b, frame)?;
                self.push(
                    ExprKind::Select {
                        cond,
                        accept,
                        reject,
                    },
                    ty,
                    span,
                )
            }
            TKind::Splat(a) => {
                let a = self.expr(a, frame)?;
                self.push(ExprKind::Splat(a), ty, span)
            }
            TKind::Compose(parts) => {
                let mut scalars = Vec::with_capacity(ty.width());
                for p in parts {
                    let id = self.expr(p, frame)?;
                    if p.ty.is_vector() {
                        for k in 0..p.ty.width() {
                            scalars.push(self.push(
                                ExprKind::Extract(id, k as u8),
                                Type::Float,
                                p.span,
                            )?);
                        }
                    } else {
                        scalars.push(id);
                    }
                }
                self.push(ExprKind::Compose(scalars), ty, span)
            }
            TKind::Extract(a, k) => {
                let a = self.expr(a, frame)?;
                self.push(ExprKind::Extract(a, *k), ty, span)
            }
            TKind::Swizzle(a, idx) => {
                let a = self.expr(a, frame)?;
                self.push(ExprKind::Swizzle(a, idx.clone()), ty, span)
            }
            TKind::Convert(a) => {
                let a = self.expr(a, frame)?;
                self.push(ExprKind::Convert(a), ty, span)
            }
            TKind::Builtin(b, args) => {
                let args = args
                    .iter()
                    .map(|a| self.expr(a, frame))
                    .collect::<LowerResult<Vec<_>>>()?;
                self.push(ExprKind::Builtin(*b, args), ty, span)
            }
            TKind::Call(id, args) => {
                let args = args
                    .iter()
                    .map(|a| self.expr(a, frame))
                    .collect::<LowerResult<Vec<_>>>()?;
                self.inline(*id, args, span)
            }
            TKind::Error => Err(Box::new(
                Diagnostic::error(
                    "internal error: lowering an erroneous expression",
                    span,
                    "here",
                )
                .with_note("this is a bug in Wrinkle; please report it"),
            )),
        }
    }

    /// Lowers `stmts` into a fresh block and returns it with its flow.
    fn nested(
        &mut self,
        stmts: &[TStmt],
        frame: &mut Frame,
        vars: &[VarInfo],
    ) -> LowerResult<(Vec<Stmt>, Flow)> {
        let span = stmts
            .first()
            .map_or(self.f.span, |s| stmt_span(s, self.f.span));
        self.enter(span)?;
        self.blocks.push(Vec::new());
        let flow = self.stmts(stmts, frame, vars);
        let block = self.blocks.pop().unwrap_or_default();
        self.leave();
        Ok((block, flow?))
    }

    /// `if !done { rest }` — for statements that may follow a return.
    fn guarded(
        &mut self,
        rest: &[TStmt],
        frame: &mut Frame,
        vars: &[VarInfo],
        span: Span,
    ) -> LowerResult<Flow> {
        if rest.is_empty() {
            return Ok(Flow::Maybe);
        }
        let Some(done) = frame.done_local else {
            return self.stmts(rest, frame, vars);
        };
        let d = self.push(ExprKind::Load(done), Type::Bool, span)?;
        let not_done = self.push(ExprKind::Unary(ir::UnaryOp::Not, d), Type::Bool, span)?;
        let (accept, flow) = self.nested(rest, frame, vars)?;
        self.emit(Stmt::If {
            cond: not_done,
            accept,
            reject: Vec::new(),
            span,
        });
        Ok(if flow == Flow::Returns {
            Flow::Returns
        } else {
            Flow::Maybe
        })
    }

    fn stmts(&mut self, stmts: &[TStmt], frame: &mut Frame, vars: &[VarInfo]) -> LowerResult<Flow> {
        for (i, s) in stmts.iter().enumerate() {
            let rest = stmts.get(i + 1..).unwrap_or(&[]);
            match s {
                TStmt::Let { var, value } => {
                    let id = self.expr(value, frame)?;
                    let info = vars.get(*var);
                    let name = info.map_or("v", |v| v.name.as_str());
                    let binding = if info.is_some_and(|v| v.kind == VarKind::Var) {
                        let local = self.new_local(name, value.ty, value.span);
                        self.emit(Stmt::Store { local, value: id });
                        Binding::Local(local)
                    } else {
                        if let Some(e) = self.f.exprs.get_mut(id.index())
                            && e.name.is_none()
                            && !matches!(e.kind, ExprKind::Literal(_))
                        {
                            e.name = Some(name.to_string());
                        }
                        Binding::Value(id)
                    };
                    if let Some(slot) = frame.vars.get_mut(*var) {
                        *slot = Some(binding);
                    }
                }
                TStmt::Assign {
                    var,
                    component,
                    value,
                } => {
                    let v = self.expr(value, frame)?;
                    let Binding::Local(local) = self.binding(frame, *var, value.span)? else {
                        return Err(Box::new(Diagnostic::error(
                            "internal error: assignment to an immutable binding",
                            value.span,
                            "here",
                        )));
                    };
                    let stored = match component {
                        None => v,
                        Some(k) => {
                            let ty = self.f.local(local).map_or(Type::Float, |l| l.ty);
                            let old = self.push(ExprKind::Load(local), ty, value.span)?;
                            let mut parts = Vec::with_capacity(ty.width());
                            for j in 0..ty.width() {
                                if j == usize::from(*k) {
                                    parts.push(v);
                                } else {
                                    parts.push(self.push(
                                        ExprKind::Extract(old, j as u8),
                                        Type::Float,
                                        value.span,
                                    )?);
                                }
                            }
                            self.push(ExprKind::Compose(parts), ty, value.span)?
                        }
                    };
                    self.emit(Stmt::Store {
                        local,
                        value: stored,
                    });
                }
                TStmt::Block(b) => {
                    let flow = self.stmts(b, frame, vars)?;
                    match flow {
                        Flow::Falls => {}
                        Flow::Returns => return Ok(Flow::Returns),
                        Flow::Maybe => return self.guarded(rest, frame, vars, self.f.span),
                    }
                }
                TStmt::If {
                    cond,
                    then,
                    otherwise,
                    span,
                } => {
                    let c = self.expr(cond, frame)?;
                    let (mut accept, fa) = self.nested(then, frame, vars)?;
                    let (mut reject, fb) = self.nested(otherwise, frame, vars)?;
                    match (fa, fb) {
                        (Flow::Falls, Flow::Falls) => {
                            self.emit(Stmt::If {
                                cond: c,
                                accept,
                                reject,
                                span: *span,
                            });
                        }
                        (Flow::Returns, Flow::Returns) => {
                            self.emit(Stmt::If {
                                cond: c,
                                accept,
                                reject,
                                span: *span,
                            });
                            return Ok(Flow::Returns);
                        }
                        (Flow::Returns, Flow::Falls) | (Flow::Falls, Flow::Returns) => {
                            // The rest runs only on the arm that fell through.
                            let (mut tail, ft) = self.nested(rest, frame, vars)?;
                            if fa == Flow::Falls {
                                accept.append(&mut tail);
                            } else {
                                reject.append(&mut tail);
                            }
                            self.emit(Stmt::If {
                                cond: c,
                                accept,
                                reject,
                                span: *span,
                            });
                            return Ok(if ft == Flow::Returns {
                                Flow::Returns
                            } else {
                                Flow::Maybe
                            });
                        }
                        _ => {
                            self.emit(Stmt::If {
                                cond: c,
                                accept,
                                reject,
                                span: *span,
                            });
                            return self.guarded(rest, frame, vars, *span);
                        }
                    }
                }
                TStmt::For {
                    var,
                    start,
                    end,
                    body,
                    span,
                } => {
                    let s = self.expr(start, frame)?;
                    let e = self.expr(end, frame)?;
                    let name = vars.get(*var).map_or("i", |v| v.name.as_str());
                    let counter = self.new_local(name, Type::Int, *span);
                    self.blocks.push(Vec::new());
                    let i = self.push(ExprKind::Load(counter), Type::Int, *span)?;
                    if let Some(slot) = frame.vars.get_mut(*var) {
                        *slot = Some(Binding::Value(i));
                    }
                    let has_return = count_returns(body) > 0;
                    if has_return {
                        // Later iterations must not run once a lane returned.
                        self.guarded(body, frame, vars, *span)?;
                    } else {
                        self.stmts(body, frame, vars)?;
                    }
                    let body_block = self.blocks.pop().unwrap_or_default();
                    self.emit(Stmt::Loop {
                        counter,
                        start: s,
                        end: e,
                        body: body_block,
                        span: *span,
                    });
                    if has_return {
                        return self.guarded(rest, frame, vars, *span);
                    }
                }
                TStmt::Return(value) => {
                    let v = self.expr(value, frame)?;
                    if frame.simple_tail {
                        frame.direct = Some(v);
                    } else {
                        if let Some(local) = frame.ret_local {
                            self.emit(Stmt::Store { local, value: v });
                        }
                        if let Some(done) = frame.done_local {
                            let t = self.literal(Literal::Bool(true), value.span)?;
                            self.emit(Stmt::Store {
                                local: done,
                                value: t,
                            });
                        }
                    }
                    let _ = frame.ret_ty;
                    return Ok(Flow::Returns);
                }
            }
        }
        Ok(Flow::Falls)
    }
}

/// Estimated operations per evaluation: each op once, times the trip counts
/// of its enclosing loops (a bound that is not a literal counts as 1024).
pub fn estimate_cost(f: &ir::Function) -> (f64, Option<Span>) {
    fn literal_int(f: &ir::Function, id: ExprId) -> Option<i64> {
        match f.expr(id)?.kind {
            ExprKind::Literal(Literal::Int(i)) => Some(i64::from(i)),
            _ => None,
        }
    }
    fn walk(f: &ir::Function, block: &[Stmt], mult: f64, worst: &mut (f64, Option<Span>)) -> f64 {
        let mut total = 0.0;
        for s in block {
            match s {
                Stmt::Eval(_) | Stmt::Store { .. } => total += mult,
                Stmt::If { accept, reject, .. } => {
                    total += mult + walk(f, accept, mult, worst) + walk(f, reject, mult, worst);
                }
                Stmt::Loop {
                    start,
                    end,
                    body,
                    span,
                    ..
                } => {
                    let trips = match (literal_int(f, *start), literal_int(f, *end)) {
                        (Some(a), Some(b)) => (b - a).clamp(0, ir::MAX_LOOP_ITERATIONS),
                        _ => ir::MAX_LOOP_ITERATIONS,
                    } as f64;
                    let inner = walk(f, body, mult * trips, worst);
                    if inner > worst.0 {
                        *worst = (inner, Some(*span));
                    }
                    total += mult + inner;
                }
            }
        }
        total
    }
    let mut worst = (0.0, None);
    let total = walk(f, &f.body, 1.0, &mut worst);
    (total, worst.1)
}
