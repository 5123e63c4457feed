//! The IR verifier.
//!
//! Every back end (interpreter, WGSL, Cranelift) and every IR→IR pass
//! (autodiff, folding) relies on the representation rules documented in
//! [`crate::ir`]: ids in range, each expression evaluated exactly once and
//! after its operands, operands visible where used, and every operation
//! well typed. Checking them in one place turns a front-end or pass bug into
//! a clear error naming the function and expression instead of a wrong
//! shader, a naga validation failure or a Cranelift verifier panic far away.
//!
//! The walk over statements uses an explicit work stack, so deeply nested IR
//! cannot overflow the native stack.

#[cfg(test)]
mod tests;

use std::fmt;

use crate::ir::print::{binary_op_name, unary_op_name};
use crate::ir::{
    BinaryOp, Builtin, ExprId, ExprKind, Function, LocalId, Module, Param, Stmt, Type, UnaryOp,
};

/// What a [`ValidationError`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Subject {
    /// The function as a whole (its signature).
    Function,
    Expr(ExprId),
    Local(LocalId),
    /// A module param (by index).
    Param(u32),
    /// The function's `result`.
    Result,
}

/// Which rule was broken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// An expression, local, argument or param id is out of range.
    IdInRange,
    /// An expression is evaluated by more than one `Stmt::Eval`.
    EvaluatedOnce,
    /// An expression is never evaluated.
    Evaluated,
    /// An operand is used before its `Eval`.
    OperandBeforeUse,
    /// An operand was evaluated inside a block that has since ended.
    OperandVisible,
    /// An operation's operand or result types break its typing rule.
    Typing,
    /// `result` is not evaluated in the top-level body, or has the wrong type.
    Result,
    /// An entry point or param has the wrong signature or type.
    Signature,
}

/// A broken IR rule: where, which rule, and a message saying what was found.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidationError {
    /// The function it was found in; `None` for module-level (param) errors.
    pub function: Option<String>,
    pub subject: Subject,
    pub rule: Rule,
    pub message: String,
}

impl fmt::Display for ValidationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.function {
            Some(name) => write!(f, "in fn `{name}`")?,
            None => f.write_str("in module")?,
        }
        match self.subject {
            Subject::Function => {}
            Subject::Expr(id) => write!(f, ", %{}", id.0)?,
            Subject::Local(id) => write!(f, ", local l{}", id.0)?,
            Subject::Param(i) => write!(f, ", param {i}")?,
            Subject::Result => f.write_str(", result")?,
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ValidationError {}

/// Checks `f` on its own (param reads are not checked against a module).
pub fn validate_function(f: &Function) -> Result<(), ValidationError> {
    Validator::new(f, None).run()
}

/// Checks every entry point against the module's params, the entry-point
/// signatures (`(float, float)` arguments; `height` → float, `height_grad` →
/// vec3, `albedo` → vec3) and that every param's default has its type.
pub fn validate_module(m: &Module) -> Result<(), ValidationError> {
    for (index, param) in m.params.iter().enumerate() {
        let default_ty = match &param.default {
            crate::ir::ConstValue::Float(c) => Type::float_of_width(c.len()),
            other => Some(other.ty()),
        };
        if default_ty != Some(param.ty) {
            return Err(ValidationError {
                function: None,
                subject: Subject::Param(index as u32),
                rule: Rule::Signature,
                message: format!(
                    "param `{}` of type {} has a default of {}",
                    param.name,
                    param.ty,
                    default_ty.map_or_else(|| "an invalid width".to_string(), |t| t.to_string())
                ),
            });
        }
    }
    let entries = [
        (Some(&m.height), "height", Type::Float),
        (Some(&m.height_grad), "height_grad", Type::Vec3),
        (m.albedo.as_ref(), "albedo", Type::Vec3),
    ];
    for (function, role, ret_ty) in entries {
        let Some(f) = function else { continue };
        check_entry_signature(f, role, ret_ty)?;
        Validator::new(f, Some(&m.params)).run()?;
    }
    Ok(())
}

fn check_entry_signature(f: &Function, role: &str, ret_ty: Type) -> Result<(), ValidationError> {
    let args_ok = f.args.len() == 2 && f.args.iter().all(|(_, t)| *t == Type::Float);
    if !args_ok || f.ret_ty != ret_ty {
        let args: Vec<String> = f.args.iter().map(|(n, t)| format!("{n}: {t}")).collect();
        return Err(ValidationError {
            function: Some(f.name.clone()),
            subject: Subject::Function,
            rule: Rule::Signature,
            message: format!(
                "entry point `{role}` must be (float, float) -> {ret_ty}, found ({}) -> {}",
                args.join(", "),
                f.ret_ty
            ),
        });
    }
    Ok(())
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum State {
    NotYet,
    /// Evaluated in the current block or an enclosing one.
    Visible,
    /// Evaluated in a block that has ended.
    OutOfScope,
}

enum Work<'f> {
    Stmts(&'f [Stmt]),
    /// End a block: everything evaluated since the scope log had this length
    /// becomes invisible.
    CloseScope(usize),
}

struct Validator<'f> {
    f: &'f Function,
    params: Option<&'f [Param]>,
    state: Vec<State>,
    /// Expressions in evaluation order, truncated as blocks close.
    scope_log: Vec<ExprId>,
}

impl<'f> Validator<'f> {
    fn new(f: &'f Function, params: Option<&'f [Param]>) -> Self {
        Validator {
            f,
            params,
            state: vec![State::NotYet; f.exprs.len()],
            scope_log: Vec::new(),
        }
    }

    fn error(&self, subject: Subject, rule: Rule, message: String) -> ValidationError {
        ValidationError {
            function: Some(self.f.name.clone()),
            subject,
            rule,
            message,
        }
    }

    fn run(mut self) -> Result<(), ValidationError> {
        let f = self.f;
        let mut work = vec![Work::Stmts(&f.body)];
        while let Some(item) = work.pop() {
            match item {
                Work::CloseScope(len) => {
                    for id in self.scope_log.drain(len..) {
                        if let Some(s) = self.state.get_mut(id.index()) {
                            *s = State::OutOfScope;
                        }
                    }
                }
                Work::Stmts(stmts) => {
                    let Some((stmt, rest)) = stmts.split_first() else {
                        continue;
                    };
                    if !rest.is_empty() {
                        work.push(Work::Stmts(rest));
                    }
                    match stmt {
                        Stmt::Eval(id) => self.eval(*id)?,
                        Stmt::Store { local, value } => {
                            let local_ty = self.local_ty(*local)?;
                            self.operand(*value, Subject::Local(*local))?;
                            let value_ty = self.f.ty(*value);
                            if value_ty != local_ty {
                                return Err(self.error(
                                    Subject::Local(*local),
                                    Rule::Typing,
                                    format!(
                                        "store of {value_ty} %{} into a {local_ty} local",
                                        value.0
                                    ),
                                ));
                            }
                        }
                        Stmt::If {
                            cond,
                            accept,
                            reject,
                            ..
                        } => {
                            self.operand(*cond, Subject::Expr(*cond))?;
                            let ty = self.f.ty(*cond);
                            if ty != Type::Bool {
                                return Err(self.error(
                                    Subject::Expr(*cond),
                                    Rule::Typing,
                                    format!("`if` condition is {ty}, not bool"),
                                ));
                            }
                            let len = self.scope_log.len();
                            work.push(Work::CloseScope(len));
                            work.push(Work::Stmts(reject));
                            work.push(Work::CloseScope(len));
                            work.push(Work::Stmts(accept));
                        }
                        Stmt::Loop {
                            counter,
                            start,
                            end,
                            body,
                            ..
                        } => {
                            let counter_ty = self.local_ty(*counter)?;
                            if counter_ty != Type::Int {
                                return Err(self.error(
                                    Subject::Local(*counter),
                                    Rule::Typing,
                                    format!("loop counter is {counter_ty}, not int"),
                                ));
                            }
                            for bound in [*start, *end] {
                                self.operand(bound, Subject::Local(*counter))?;
                                let ty = self.f.ty(bound);
                                if ty != Type::Int {
                                    return Err(self.error(
                                        Subject::Expr(bound),
                                        Rule::Typing,
                                        format!("loop bound is {ty}, not int"),
                                    ));
                                }
                            }
                            work.push(Work::CloseScope(self.scope_log.len()));
                            work.push(Work::Stmts(body));
                        }
                    }
                }
            }
        }
        self.check_result()?;
        if let Some(index) = self.state.iter().position(|s| *s == State::NotYet) {
            return Err(self.error(
                Subject::Expr(ExprId(index as u32)),
                Rule::Evaluated,
                "never evaluated by any `Stmt::Eval`".into(),
            ));
        }
        Ok(())
    }

    fn check_result(&self) -> Result<(), ValidationError> {
        let result = self.f.result;
        let Some(expr) = self.f.expr(result) else {
            return Err(self.error(
                Subject::Result,
                Rule::IdInRange,
                format!(
                    "result %{} out of range ({} expressions)",
                    result.0,
                    self.f.exprs.len()
                ),
            ));
        };
        if self.state.get(result.index()) != Some(&State::Visible) {
            return Err(self.error(
                Subject::Result,
                Rule::Result,
                format!(
                    "result %{} is not evaluated in the top-level body",
                    result.0
                ),
            ));
        }
        if expr.ty != self.f.ret_ty {
            return Err(self.error(
                Subject::Result,
                Rule::Result,
                format!(
                    "result %{} is {}, but the function returns {}",
                    result.0, expr.ty, self.f.ret_ty
                ),
            ));
        }
        Ok(())
    }

    fn local_ty(&self, local: LocalId) -> Result<Type, ValidationError> {
        self.f.local(local).map(|l| l.ty).ok_or_else(|| {
            self.error(
                Subject::Local(local),
                Rule::IdInRange,
                format!(
                    "local l{} out of range ({} locals)",
                    local.0,
                    self.f.locals.len()
                ),
            )
        })
    }

    /// `id` is used by `user`: it must exist and be visible here.
    fn operand(&self, id: ExprId, user: Subject) -> Result<(), ValidationError> {
        match self.state.get(id.index()) {
            None => Err(self.error(
                user,
                Rule::IdInRange,
                format!(
                    "operand %{} out of range ({} expressions)",
                    id.0,
                    self.f.exprs.len()
                ),
            )),
            Some(State::NotYet) => Err(self.error(
                user,
                Rule::OperandBeforeUse,
                format!("operand %{} is used before it is evaluated", id.0),
            )),
            Some(State::OutOfScope) => Err(self.error(
                user,
                Rule::OperandVisible,
                format!("operand %{} was evaluated in a block that has ended", id.0),
            )),
            Some(State::Visible) => Ok(()),
        }
    }

    fn eval(&mut self, id: ExprId) -> Result<(), ValidationError> {
        match self.state.get(id.index()) {
            None => {
                return Err(self.error(
                    Subject::Expr(id),
                    Rule::IdInRange,
                    format!(
                        "evaluated, but out of range ({} expressions)",
                        self.f.exprs.len()
                    ),
                ));
            }
            Some(State::NotYet) => {}
            Some(_) => {
                return Err(self.error(
                    Subject::Expr(id),
                    Rule::EvaluatedOnce,
                    "evaluated by more than one `Stmt::Eval`".into(),
                ));
            }
        }
        self.check_expr(id)?;
        if let Some(s) = self.state.get_mut(id.index()) {
            *s = State::Visible;
        }
        self.scope_log.push(id);
        Ok(())
    }

    fn typing(&self, id: ExprId, message: String) -> ValidationError {
        self.error(Subject::Expr(id), Rule::Typing, message)
    }

    /// Operand visibility and the typing rule of expression `id`.
    fn check_expr(&self, id: ExprId) -> Result<(), ValidationError> {
        let f = self.f;
        let Some(expr) = f.expr(id) else {
            return Err(self.error(Subject::Expr(id), Rule::IdInRange, "out of range".into()));
        };
        let ty = expr.ty;
        let user = Subject::Expr(id);
        let want = |ok: bool, what: &dyn Fn() -> String| -> Result<(), ValidationError> {
            if ok {
                Ok(())
            } else {
                Err(self.typing(id, what()))
            }
        };
        match &expr.kind {
            ExprKind::Literal(l) => {
                want(l.ty() == ty, &|| format!("{} literal typed {ty}", l.ty()))
            }
            ExprKind::Arg(n) => {
                let Some((name, arg_ty)) = f.args.get(*n as usize) else {
                    return Err(self.error(
                        user,
                        Rule::IdInRange,
                        format!("argument {n} out of range ({} arguments)", f.args.len()),
                    ));
                };
                want(*arg_ty == ty, &|| {
                    format!("argument `{name}` is {arg_ty}, read as {ty}")
                })
            }
            ExprKind::Param(n) => match self.params {
                None => Ok(()),
                Some(params) => {
                    let Some(param) = params.get(*n as usize) else {
                        return Err(self.error(
                            user,
                            Rule::IdInRange,
                            format!("param {n} out of range ({} params)", params.len()),
                        ));
                    };
                    want(param.ty == ty, &|| {
                        format!("param `{}` is {}, read as {ty}", param.name, param.ty)
                    })
                }
            },
            ExprKind::Load(local) => {
                let local_ty = self.local_ty(*local)?;
                want(local_ty == ty, &|| {
                    format!("load of {local_ty} local l{} typed {ty}", local.0)
                })
            }
            ExprKind::Unary(op, x) => {
                self.operand(*x, user)?;
                let xt = f.ty(*x);
                want(unary_result(*op, xt) == Some(ty), &|| {
                    format!("`{}` of {xt} typed {ty}", unary_op_name(*op))
                })
            }
            ExprKind::Binary(op, a, b) => {
                self.operand(*a, user)?;
                self.operand(*b, user)?;
                let (at, bt) = (f.ty(*a), f.ty(*b));
                want(at == bt, &|| {
                    format!("`{}` operands differ: {at} and {bt}", binary_op_name(*op))
                })?;
                let ok = binary_result(*op, at) == Some(ty);
                want(ok, &|| {
                    format!("`{}` of {at} operands typed {ty}", binary_op_name(*op))
                })
            }
            ExprKind::Select {
                cond,
                accept,
                reject,
            } => {
                for operand in [*cond, *accept, *reject] {
                    self.operand(operand, user)?;
                }
                let (ct, at, rt) = (f.ty(*cond), f.ty(*accept), f.ty(*reject));
                want(ct == Type::Bool && at == ty && rt == ty, &|| {
                    format!("select({ct}, {at}, {rt}) typed {ty}")
                })
            }
            ExprKind::Splat(x) => {
                self.operand(*x, user)?;
                let xt = f.ty(*x);
                want(xt == Type::Float && ty.is_vector(), &|| {
                    format!("splat of {xt} typed {ty}")
                })
            }
            ExprKind::Compose(parts) => {
                for part in parts {
                    self.operand(*part, user)?;
                }
                want(ty.is_vector() && parts.len() == ty.width(), &|| {
                    format!("compose of {} components typed {ty}", parts.len())
                })?;
                match parts.iter().find(|p| f.ty(**p) != Type::Float) {
                    Some(bad) => Err(self.typing(
                        id,
                        format!("compose component %{} is {}, not float", bad.0, f.ty(*bad)),
                    )),
                    None => Ok(()),
                }
            }
            ExprKind::Extract(v, index) => {
                self.operand(*v, user)?;
                let vt = f.ty(*v);
                want(
                    vt.is_vector() && usize::from(*index) < vt.width() && ty == Type::Float,
                    &|| format!("extract of component {index} from {vt} typed {ty}"),
                )
            }
            ExprKind::Swizzle(v, indices) => {
                self.operand(*v, user)?;
                let vt = f.ty(*v);
                let ok = vt.is_vector()
                    && (2..=4).contains(&indices.len())
                    && indices.iter().all(|i| usize::from(*i) < vt.width())
                    && Type::float_of_width(indices.len()) == Some(ty);
                want(ok, &|| format!("swizzle {indices:?} of {vt} typed {ty}"))
            }
            ExprKind::Convert(x) => {
                self.operand(*x, user)?;
                let xt = f.ty(*x);
                want(convert_defined(xt, ty), &|| {
                    format!("conversion of {xt} to {ty}")
                })
            }
            ExprKind::Builtin(b, operands) => {
                for operand in operands {
                    self.operand(*operand, user)?;
                }
                want(operands.len() == b.arity(), &|| {
                    format!(
                        "`{}` takes {} operands, got {}",
                        b.name(),
                        b.arity(),
                        operands.len()
                    )
                })?;
                let types: Vec<Type> = operands.iter().map(|o| f.ty(*o)).collect();
                want(builtin_typing(*b, &types, ty), &|| {
                    let shown: Vec<&str> = types.iter().map(|t| t.name()).collect();
                    format!("`{}({})` typed {ty}", b.name(), shown.join(", "))
                })
            }
        }
    }
}

// The typing rules, shared with the interpreter's `Value` functions so the
// verifier and the oracle cannot disagree about what is well typed.

/// The result type of a unary operator on `ty`, if defined.
pub fn unary_result(op: UnaryOp, ty: Type) -> Option<Type> {
    match op {
        UnaryOp::Neg if ty == Type::Int || ty.is_floatlike() => Some(ty),
        UnaryOp::Not if ty == Type::Bool => Some(Type::Bool),
        _ => None,
    }
}

/// The result type of a binary operator on two operands of `ty`, if defined.
pub fn binary_result(op: BinaryOp, ty: Type) -> Option<Type> {
    let scalar = matches!(ty, Type::Int | Type::Float);
    let ok = match op {
        BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div | BinaryOp::Mod => {
            return (ty != Type::Bool).then_some(ty);
        }
        BinaryOp::Eq | BinaryOp::Ne => scalar || ty == Type::Bool,
        BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge => scalar,
        BinaryOp::And | BinaryOp::Or => ty == Type::Bool,
    };
    ok.then_some(Type::Bool)
}

/// Whether a scalar conversion from `from` to `to` is defined.
pub fn convert_defined(from: Type, to: Type) -> bool {
    matches!(from, Type::Bool | Type::Int | Type::Float) && matches!(to, Type::Int | Type::Float)
}

/// The result type of `b` on operands all of type `ty`, if defined
/// (int only for `abs sign min max clamp`; `cross` vec3 only; hashes of
/// float, vec2 or vec3).
pub fn builtin_result(b: Builtin, ty: Type) -> Option<Type> {
    let int_allowed = matches!(
        b,
        Builtin::Abs | Builtin::Sign | Builtin::Min | Builtin::Max | Builtin::Clamp
    );
    match b {
        Builtin::Dot | Builtin::Length | Builtin::Distance => {
            ty.is_floatlike().then_some(Type::Float)
        }
        Builtin::Cross => (ty == Type::Vec3).then_some(Type::Vec3),
        Builtin::Hash | Builtin::Hash2 | Builtin::Hash3 => {
            if !matches!(ty, Type::Float | Type::Vec2 | Type::Vec3) {
                return None;
            }
            Some(match b {
                Builtin::Hash => Type::Float,
                Builtin::Hash2 => Type::Vec2,
                _ => Type::Vec3,
            })
        }
        _ => (ty.is_floatlike() || (int_allowed && ty == Type::Int)).then_some(ty),
    }
}

/// Whether `b` applied to operands of `types` may produce `ty`: the right
/// arity, every operand of one type, and [`builtin_result`] giving `ty`.
pub fn builtin_typing(b: Builtin, types: &[Type], ty: Type) -> bool {
    let Some(&first) = types.first() else {
        return false;
    };
    types.len() == b.arity()
        && types.iter().all(|t| *t == first)
        && builtin_result(b, first) == Some(ty)
}
