//! The reference interpreter: the oracle every back end is checked against.
//!
//! It evaluates a flat IR [`Function`] directly, with exactly the semantics of
//! BRIEF "Semantics decisions" and [`crate::numeric`]: floored int `/` and `%`,
//! wrapping int arithmetic, saturating `int()`, half-away `round`,
//! compare-and-select `min`/`max`, C `pow`, the bit-exact lattice hash and
//! loops clamped to 1024 iterations. Transcendentals are Rust's `f32`
//! methods, so this module *defines* what the JIT and WGSL must approximate.
//!
//! Design for speed (tests evaluate millions of points): [`Interpreter`]
//! validates once, then keeps one [`Value`] slot per [`ExprId`] and one per
//! local, reused across calls; statements run from an explicit work stack (no
//! recursion, so no stack overflow on deeply nested IR) and builtin operands
//! are gathered into a stack array, so nothing allocates per expression.
//!
//! The scalar operations ([`eval_unary`], [`eval_binary`], [`eval_convert`],
//! [`eval_builtin`]) are public so constant folding computes exactly what the
//! program would at run time.

#[cfg(test)]
pub(crate) mod testing;
#[cfg(test)]
mod tests;

use std::fmt;

use crate::ir::print::{binary_op_name, unary_op_name};
use crate::ir::{
    BinaryOp, Builtin, ConstValue, ExprId, ExprKind, Function, LocalId, MAX_LOOP_ITERATIONS,
    ParamValues, Stmt, Type, UnaryOp,
};
use crate::numeric;
use crate::valid::{self, ValidationError};

/// `radians(x) = x * RADIANS_PER_DEGREE`: π/180 rounded once to f32.
pub const RADIANS_PER_DEGREE: f32 = (std::f64::consts::PI / 180.0) as f32;
/// `degrees(x) = x * DEGREES_PER_RADIAN`: 180/π rounded once to f32.
pub const DEGREES_PER_RADIAN: f32 = (180.0 / std::f64::consts::PI) as f32;

/// A run-time value of any language type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Bool(bool),
    Int(i32),
    Float(f32),
    Vec2([f32; 2]),
    Vec3([f32; 3]),
    Vec4([f32; 4]),
}

impl Value {
    pub fn ty(&self) -> Type {
        match self {
            Value::Bool(_) => Type::Bool,
            Value::Int(_) => Type::Int,
            Value::Float(_) => Type::Float,
            Value::Vec2(_) => Type::Vec2,
            Value::Vec3(_) => Type::Vec3,
            Value::Vec4(_) => Type::Vec4,
        }
    }

    /// The float components (one for `Float`); empty for `Bool` and `Int`.
    pub fn components(&self) -> &[f32] {
        match self {
            Value::Float(x) => std::slice::from_ref(x),
            Value::Vec2(v) => v,
            Value::Vec3(v) => v,
            Value::Vec4(v) => v,
            Value::Bool(_) | Value::Int(_) => &[],
        }
    }

    /// `float` or the float vector of as many components (1 to 4).
    pub fn from_components(components: &[f32]) -> Option<Value> {
        Some(match *components {
            [x] => Value::Float(x),
            [x, y] => Value::Vec2([x, y]),
            [x, y, z] => Value::Vec3([x, y, z]),
            [x, y, z, w] => Value::Vec4([x, y, z, w]),
            _ => return None,
        })
    }

    /// The value of a constant; `None` for a float constant of 0 or >4 components.
    pub fn from_const(value: &ConstValue) -> Option<Value> {
        match value {
            ConstValue::Bool(b) => Some(Value::Bool(*b)),
            ConstValue::Int(i) => Some(Value::Int(*i)),
            ConstValue::Float(c) => Value::from_components(c),
        }
    }

    pub fn to_const(&self) -> ConstValue {
        match self {
            Value::Bool(b) => ConstValue::Bool(*b),
            Value::Int(i) => ConstValue::Int(*i),
            _ => ConstValue::Float(self.components().to_vec()),
        }
    }

    pub fn from_literal(literal: crate::ir::Literal) -> Value {
        match literal {
            crate::ir::Literal::Bool(b) => Value::Bool(b),
            crate::ir::Literal::Int(i) => Value::Int(i),
            crate::ir::Literal::Float(x) => Value::Float(x),
        }
    }

    /// The zero of a type (`false`, `0`, `0.0`, the zero vector).
    pub fn zero(ty: Type) -> Value {
        match ty {
            Type::Bool => Value::Bool(false),
            Type::Int => Value::Int(0),
            Type::Float => Value::Float(0.0),
            Type::Vec2 => Value::Vec2([0.0; 2]),
            Type::Vec3 => Value::Vec3([0.0; 3]),
            Type::Vec4 => Value::Vec4([0.0; 4]),
        }
    }

    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Value::Bool(b) => Some(*b),
            _ => None,
        }
    }

    pub fn as_int(&self) -> Option<i32> {
        match self {
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    pub fn as_float(&self) -> Option<f32> {
        match self {
            Value::Float(x) => Some(*x),
            _ => None,
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => write!(f, "{x:?}"),
            _ => {
                write!(f, "{}(", self.ty())?;
                for (k, x) in self.components().iter().enumerate() {
                    if k > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{x:?}")?;
                }
                f.write_str(")")
            }
        }
    }
}

/// Why evaluation failed. Only malformed IR or mismatched inputs cause these;
/// a valid function with matching args and params always evaluates.
#[derive(Clone, Debug, PartialEq)]
pub enum InterpError {
    /// The function failed IR validation.
    Invalid(ValidationError),
    /// The call passed the wrong number of arguments.
    ArgCount { expected: usize, found: usize },
    /// An argument has the wrong type.
    ArgType {
        index: usize,
        expected: Type,
        found: Type,
    },
    /// The param values do not fit what the function reads.
    Param { index: u32, message: String },
    /// An operation got operands it is not defined on.
    Operands { op: &'static str, found: Vec<Type> },
    /// An operation's result type is not the one the IR declares.
    ResultType {
        op: &'static str,
        expected: Type,
        found: Type,
    },
    /// An id or structure the interpreter could not follow.
    Malformed { message: String },
    /// The error `error` happened while evaluating expression `expr`.
    At {
        expr: ExprId,
        error: Box<InterpError>,
    },
}

impl fmt::Display for InterpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InterpError::Invalid(e) => write!(f, "invalid IR: {e}"),
            InterpError::ArgCount { expected, found } => {
                write!(f, "expected {expected} arguments, got {found}")
            }
            InterpError::ArgType {
                index,
                expected,
                found,
            } => write!(f, "argument {index} should be {expected}, got {found}"),
            InterpError::Param { index, message } => write!(f, "param {index}: {message}"),
            InterpError::Operands { op, found } => {
                write!(f, "`{op}` is not defined on (")?;
                for (k, t) in found.iter().enumerate() {
                    if k > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{t}")?;
                }
                f.write_str(")")
            }
            InterpError::ResultType {
                op,
                expected,
                found,
            } => write!(f, "`{op}` produces {found}, but the IR says {expected}"),
            InterpError::Malformed { message } => write!(f, "malformed IR: {message}"),
            InterpError::At { expr, error } => write!(f, "%{}: {error}", expr.0),
        }
    }
}

impl std::error::Error for InterpError {}

impl From<ValidationError> for InterpError {
    fn from(e: ValidationError) -> Self {
        InterpError::Invalid(e)
    }
}

fn operands_error(op: &'static str, found: &[Value]) -> InterpError {
    InterpError::Operands {
        op,
        found: found.iter().map(Value::ty).collect(),
    }
}

/// Evaluates `function` once. For many points build an [`Interpreter`]
/// instead: this validates the function on every call.
pub fn eval(
    function: &Function,
    params: &ParamValues,
    args: &[Value],
) -> Result<Value, InterpError> {
    Interpreter::new(function, params)?.eval(args)
}

/// A pending piece of statement execution on the interpreter's work stack.
#[derive(Clone, Copy)]
enum Work<'a> {
    /// Run these statements in order.
    Stmts(&'a [Stmt]),
    /// Run `body` with `counter = next`, then continue the loop, until `next == end`.
    Loop {
        counter: LocalId,
        next: i64,
        end: i64,
        body: &'a [Stmt],
    },
}

/// A validated function ready for repeated evaluation without re-allocation.
pub struct Interpreter<'a> {
    function: &'a Function,
    /// Param values by param index.
    params: Vec<Value>,
    /// The current value of each expression, by [`ExprId`].
    values: Vec<Value>,
    /// The current value of each local, by [`LocalId`].
    locals: Vec<Value>,
    /// Each local's zero, to reset `locals` before every call (so a read
    /// before any store is deterministic).
    local_zeros: Vec<Value>,
    work: Vec<Work<'a>>,
}

impl<'a> Interpreter<'a> {
    /// Validates `function` and checks that `params` supplies every param it
    /// reads with the type it reads it at.
    pub fn new(function: &'a Function, params: &ParamValues) -> Result<Self, InterpError> {
        valid::validate_function(function)?;
        let param_values = params
            .values
            .iter()
            .enumerate()
            .map(|(index, c)| {
                Value::from_const(c).ok_or_else(|| InterpError::Param {
                    index: index as u32,
                    message: format!("a float value of {} components", component_count(c)),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        for expr in &function.exprs {
            if let ExprKind::Param(index) = expr.kind {
                let found = param_values
                    .get(index as usize)
                    .ok_or_else(|| InterpError::Param {
                        index,
                        message: format!(
                            "read, but only {} param values given",
                            param_values.len()
                        ),
                    })?;
                if found.ty() != expr.ty {
                    return Err(InterpError::Param {
                        index,
                        message: format!("read as {}, but its value is {}", expr.ty, found.ty()),
                    });
                }
            }
        }
        let local_zeros: Vec<Value> = function.locals.iter().map(|l| Value::zero(l.ty)).collect();
        Ok(Interpreter {
            function,
            params: param_values,
            values: function.exprs.iter().map(|e| Value::zero(e.ty)).collect(),
            locals: local_zeros.clone(),
            local_zeros,
            work: Vec::new(),
        })
    }

    pub fn function(&self) -> &'a Function {
        self.function
    }

    /// Evaluates the function at `args` (entry points: `[u, v]`).
    pub fn eval(&mut self, args: &[Value]) -> Result<Value, InterpError> {
        let function = self.function;
        if args.len() != function.args.len() {
            return Err(InterpError::ArgCount {
                expected: function.args.len(),
                found: args.len(),
            });
        }
        for (index, (arg, (_, ty))) in args.iter().zip(&function.args).enumerate() {
            if arg.ty() != *ty {
                return Err(InterpError::ArgType {
                    index,
                    expected: *ty,
                    found: arg.ty(),
                });
            }
        }
        self.locals.copy_from_slice(&self.local_zeros);
        self.work.clear();
        self.work.push(Work::Stmts(&function.body));
        while let Some(work) = self.work.pop() {
            match work {
                Work::Stmts(stmts) => self.run_stmts(stmts, args)?,
                Work::Loop {
                    counter,
                    next,
                    end,
                    body,
                } => {
                    if next < end {
                        // `start <= next < end <= i32::MAX`, so this never truncates.
                        self.store(counter, Value::Int(next as i32))?;
                        self.work.push(Work::Loop {
                            counter,
                            next: next + 1,
                            end,
                            body,
                        });
                        self.work.push(Work::Stmts(body));
                    }
                }
            }
        }
        self.value(function.result)
    }

    /// Runs straight-line statements until the end or a nested block, which is
    /// pushed (after the remaining statements) onto the work stack.
    fn run_stmts(&mut self, mut stmts: &'a [Stmt], args: &[Value]) -> Result<(), InterpError> {
        while let Some((stmt, rest)) = stmts.split_first() {
            stmts = rest;
            match stmt {
                Stmt::Eval(id) => {
                    let v = self.eval_expr(*id, args).map_err(|error| InterpError::At {
                        expr: *id,
                        error: Box::new(error),
                    })?;
                    let slot = self
                        .values
                        .get_mut(id.index())
                        .ok_or_else(|| bad_expr(*id))?;
                    *slot = v;
                }
                Stmt::Store { local, value } => {
                    let v = self.value(*value)?;
                    self.store(*local, v)?;
                }
                Stmt::If {
                    cond,
                    accept,
                    reject,
                    ..
                } => {
                    let taken = match self.value(*cond)? {
                        Value::Bool(true) => accept,
                        Value::Bool(false) => reject,
                        other => return Err(operands_error("if", &[other])),
                    };
                    self.push_rest(stmts);
                    self.work.push(Work::Stmts(taken));
                    return Ok(());
                }
                Stmt::Loop {
                    counter,
                    start,
                    end,
                    body,
                    ..
                } => {
                    let (first, last) = match (self.value(*start)?, self.value(*end)?) {
                        (Value::Int(a), Value::Int(b)) => (i64::from(a), i64::from(b)),
                        (a, b) => return Err(operands_error("for", &[a, b])),
                    };
                    let count = (last - first).clamp(0, MAX_LOOP_ITERATIONS);
                    self.push_rest(stmts);
                    self.work.push(Work::Loop {
                        counter: *counter,
                        next: first,
                        end: first + count,
                        body,
                    });
                    return Ok(());
                }
            }
        }
        Ok(())
    }

    fn push_rest(&mut self, rest: &'a [Stmt]) {
        if !rest.is_empty() {
            self.work.push(Work::Stmts(rest));
        }
    }

    fn store(&mut self, local: LocalId, v: Value) -> Result<(), InterpError> {
        let slot = self
            .locals
            .get_mut(local.index())
            .ok_or_else(|| InterpError::Malformed {
                message: format!("local l{} out of range", local.0),
            })?;
        if slot.ty() != v.ty() {
            return Err(InterpError::Malformed {
                message: format!(
                    "storing {} into local l{} of type {}",
                    v.ty(),
                    local.0,
                    slot.ty()
                ),
            });
        }
        *slot = v;
        Ok(())
    }

    #[inline]
    fn value(&self, id: ExprId) -> Result<Value, InterpError> {
        self.values
            .get(id.index())
            .copied()
            .ok_or_else(|| bad_expr(id))
    }

    fn eval_expr(&self, id: ExprId, args: &[Value]) -> Result<Value, InterpError> {
        let expr = self
            .function
            .exprs
            .get(id.index())
            .ok_or_else(|| bad_expr(id))?;
        Ok(match &expr.kind {
            ExprKind::Literal(l) => Value::from_literal(*l),
            ExprKind::Arg(n) => {
                args.get(*n as usize)
                    .copied()
                    .ok_or_else(|| InterpError::Malformed {
                        message: format!("argument {n} out of range"),
                    })?
            }
            ExprKind::Param(n) => {
                self.params
                    .get(*n as usize)
                    .copied()
                    .ok_or_else(|| InterpError::Param {
                        index: *n,
                        message: "no value given".into(),
                    })?
            }
            ExprKind::Load(local) => {
                self.locals
                    .get(local.index())
                    .copied()
                    .ok_or_else(|| InterpError::Malformed {
                        message: format!("local l{} out of range", local.0),
                    })?
            }
            ExprKind::Unary(op, x) => eval_unary(*op, self.value(*x)?)?,
            ExprKind::Binary(op, a, b) => eval_binary(*op, self.value(*a)?, self.value(*b)?)?,
            ExprKind::Select {
                cond,
                accept,
                reject,
            } => match self.value(*cond)? {
                Value::Bool(true) => self.value(*accept)?,
                Value::Bool(false) => self.value(*reject)?,
                other => return Err(operands_error("select", &[other])),
            },
            ExprKind::Splat(x) => match (self.value(*x)?, expr.ty) {
                (Value::Float(s), Type::Vec2) => Value::Vec2([s; 2]),
                (Value::Float(s), Type::Vec3) => Value::Vec3([s; 3]),
                (Value::Float(s), Type::Vec4) => Value::Vec4([s; 4]),
                (v, _) => return Err(operands_error("splat", &[v])),
            },
            ExprKind::Compose(parts) => {
                let mut components = [0.0f32; 4];
                if parts.len() > components.len() {
                    return Err(InterpError::Malformed {
                        message: format!("compose of {} components", parts.len()),
                    });
                }
                for (slot, part) in components.iter_mut().zip(parts) {
                    *slot = match self.value(*part)? {
                        Value::Float(x) => x,
                        v => return Err(operands_error("compose", &[v])),
                    };
                }
                let v = components
                    .get(..parts.len())
                    .and_then(Value::from_components)
                    .ok_or_else(|| InterpError::Malformed {
                        message: format!("compose of {} components", parts.len()),
                    })?;
                check_result_ty("compose", v, expr.ty)?
            }
            ExprKind::Extract(v, index) => {
                let v = self.value(*v)?;
                match v.components().get(usize::from(*index)) {
                    Some(x) if v.ty().is_vector() => Value::Float(*x),
                    _ => {
                        return Err(InterpError::Malformed {
                            message: format!("extract of component {index} from {}", v.ty()),
                        });
                    }
                }
            }
            ExprKind::Swizzle(v, indices) => {
                let v = self.value(*v)?;
                let source = v.components();
                let mut components = [0.0f32; 4];
                if indices.len() > components.len() {
                    return Err(InterpError::Malformed {
                        message: format!("swizzle of {} components", indices.len()),
                    });
                }
                for (slot, index) in components.iter_mut().zip(indices) {
                    *slot =
                        *source
                            .get(usize::from(*index))
                            .ok_or_else(|| InterpError::Malformed {
                                message: format!("swizzle of component {index} from {}", v.ty()),
                            })?;
                }
                let v = components
                    .get(..indices.len())
                    .and_then(Value::from_components)
                    .ok_or_else(|| InterpError::Malformed {
                        message: format!("swizzle of {} components", indices.len()),
                    })?;
                check_result_ty("swizzle", v, expr.ty)?
            }
            ExprKind::Convert(x) => eval_convert(self.value(*x)?, expr.ty)?,
            ExprKind::Builtin(b, operands) => {
                let mut gathered = [Value::Bool(false); 3];
                if operands.len() > gathered.len() {
                    return Err(InterpError::Malformed {
                        message: format!("`{}` with {} operands", b.name(), operands.len()),
                    });
                }
                for (slot, operand) in gathered.iter_mut().zip(operands) {
                    *slot = self.value(*operand)?;
                }
                let operands = gathered.get(..operands.len()).unwrap_or(&[]);
                eval_builtin(*b, operands, expr.ty)?
            }
        })
    }
}

fn component_count(c: &ConstValue) -> usize {
    match c {
        ConstValue::Float(v) => v.len(),
        _ => 1,
    }
}

fn bad_expr(id: ExprId) -> InterpError {
    InterpError::Malformed {
        message: format!("expression %{} out of range", id.0),
    }
}

fn check_result_ty(op: &'static str, v: Value, expected: Type) -> Result<Value, InterpError> {
    if v.ty() == expected {
        Ok(v)
    } else {
        Err(InterpError::ResultType {
            op,
            expected,
            found: v.ty(),
        })
    }
}

// ---------------------------------------------------------------------------
// Componentwise helpers. Generic over the scalar function so each use is
// monomorphised and inlined (no indirect call per component).

#[inline]
fn map_float(x: Value, f: impl Fn(f32) -> f32) -> Option<Value> {
    Some(match x {
        Value::Float(a) => Value::Float(f(a)),
        Value::Vec2(a) => Value::Vec2(a.map(f)),
        Value::Vec3(a) => Value::Vec3(a.map(f)),
        Value::Vec4(a) => Value::Vec4(a.map(f)),
        Value::Bool(_) | Value::Int(_) => return None,
    })
}

#[inline]
fn zip_float(x: Value, y: Value, f: impl Fn(f32, f32) -> f32) -> Option<Value> {
    Some(match (x, y) {
        (Value::Float(a), Value::Float(b)) => Value::Float(f(a, b)),
        (Value::Vec2(a), Value::Vec2(b)) => Value::Vec2(std::array::from_fn(|i| f(a[i], b[i]))),
        (Value::Vec3(a), Value::Vec3(b)) => Value::Vec3(std::array::from_fn(|i| f(a[i], b[i]))),
        (Value::Vec4(a), Value::Vec4(b)) => Value::Vec4(std::array::from_fn(|i| f(a[i], b[i]))),
        _ => return None,
    })
}

#[inline]
fn zip3_float(x: Value, y: Value, z: Value, f: impl Fn(f32, f32, f32) -> f32) -> Option<Value> {
    Some(match (x, y, z) {
        (Value::Float(a), Value::Float(b), Value::Float(c)) => Value::Float(f(a, b, c)),
        (Value::Vec2(a), Value::Vec2(b), Value::Vec2(c)) => {
            Value::Vec2(std::array::from_fn(|i| f(a[i], b[i], c[i])))
        }
        (Value::Vec3(a), Value::Vec3(b), Value::Vec3(c)) => {
            Value::Vec3(std::array::from_fn(|i| f(a[i], b[i], c[i])))
        }
        (Value::Vec4(a), Value::Vec4(b), Value::Vec4(c)) => {
            Value::Vec4(std::array::from_fn(|i| f(a[i], b[i], c[i])))
        }
        _ => return None,
    })
}

/// Int arithmetic with `fi`, float/vector arithmetic with `ff`.
#[inline]
fn arith(
    x: Value,
    y: Value,
    fi: impl Fn(i32, i32) -> i32,
    ff: impl Fn(f32, f32) -> f32,
) -> Option<Value> {
    match (x, y) {
        (Value::Int(a), Value::Int(b)) => Some(Value::Int(fi(a, b))),
        _ => zip_float(x, y, ff),
    }
}

/// A scalar comparison of two ints or two floats.
#[inline]
fn compare(
    x: Value,
    y: Value,
    fi: impl Fn(i32, i32) -> bool,
    ff: impl Fn(f32, f32) -> bool,
) -> Option<Value> {
    match (x, y) {
        (Value::Int(a), Value::Int(b)) => Some(Value::Bool(fi(a, b))),
        (Value::Float(a), Value::Float(b)) => Some(Value::Bool(ff(a, b))),
        _ => None,
    }
}

// The shared scalar formulas (BRIEF "Semantics decisions").

#[inline]
fn fmin(a: f32, b: f32) -> f32 {
    if b < a { b } else { a }
}

#[inline]
fn fmax(a: f32, b: f32) -> f32 {
    if b > a { b } else { a }
}

#[inline]
fn fclamp(x: f32, lo: f32, hi: f32) -> f32 {
    fmin(fmax(x, lo), hi)
}

#[inline]
fn imin(a: i32, b: i32) -> i32 {
    if b < a { b } else { a }
}

#[inline]
fn imax(a: i32, b: i32) -> i32 {
    if b > a { b } else { a }
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = fclamp((x - e0) / (e1 - e0), 0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// `((a0*b0 + a1*b1) + a2*b2) + a3*b3`, left to right.
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut products = a.iter().zip(b).map(|(x, y)| x * y);
    let first = products.next().unwrap_or(0.0);
    products.fold(first, |sum, p| sum + p)
}

fn length(v: Value) -> Option<f32> {
    match v {
        Value::Float(x) => Some(x.abs()),
        Value::Vec2(_) | Value::Vec3(_) | Value::Vec4(_) => {
            let c = v.components();
            Some(dot(c, c).sqrt())
        }
        Value::Bool(_) | Value::Int(_) => None,
    }
}

fn normalize(v: Value) -> Option<Value> {
    match v {
        Value::Float(x) => Some(Value::Float(numeric::float_sign(x))),
        _ => {
            let len = length(v)?;
            if len > 0.0 {
                map_float(v, |x| x / len)
            } else {
                Some(Value::zero(v.ty()))
            }
        }
    }
}

fn hash(p: Value, channels: usize) -> Option<Value> {
    let coords = match p {
        Value::Float(_) | Value::Vec2(_) | Value::Vec3(_) => p.components(),
        _ => return None,
    };
    let mut cell = [0i32; 3];
    for (slot, x) in cell.iter_mut().zip(coords) {
        *slot = numeric::lattice_coord(*x);
    }
    let cell = cell.get(..coords.len())?;
    let mut out = [0.0f32; 3];
    for (channel, slot) in out.iter_mut().enumerate().take(channels) {
        *slot = numeric::hash_to_unit(numeric::lattice_hash(cell, channel));
    }
    Value::from_components(out.get(..channels)?)
}

/// `-x` (int wraps) and `!b`.
pub fn eval_unary(op: UnaryOp, x: Value) -> Result<Value, InterpError> {
    let r = match (op, x) {
        (UnaryOp::Neg, Value::Int(i)) => Some(Value::Int(i.wrapping_neg())),
        (UnaryOp::Neg, _) => map_float(x, |a| -a),
        (UnaryOp::Not, Value::Bool(b)) => Some(Value::Bool(!b)),
        (UnaryOp::Not, _) => None,
    };
    r.ok_or_else(|| operands_error(unary_op_name(op), &[x]))
}

/// A binary operator on operands of one type (see [`BinaryOp`]).
pub fn eval_binary(op: BinaryOp, x: Value, y: Value) -> Result<Value, InterpError> {
    let r = match op {
        BinaryOp::Add => arith(x, y, i32::wrapping_add, |a, b| a + b),
        BinaryOp::Sub => arith(x, y, i32::wrapping_sub, |a, b| a - b),
        BinaryOp::Mul => arith(x, y, i32::wrapping_mul, |a, b| a * b),
        BinaryOp::Div => arith(x, y, numeric::int_div, |a, b| a / b),
        BinaryOp::Mod => arith(x, y, numeric::int_mod, numeric::float_mod),
        BinaryOp::Eq => match (x, y) {
            (Value::Bool(a), Value::Bool(b)) => Some(Value::Bool(a == b)),
            _ => compare(x, y, |a, b| a == b, |a, b| a == b),
        },
        BinaryOp::Ne => match (x, y) {
            (Value::Bool(a), Value::Bool(b)) => Some(Value::Bool(a != b)),
            _ => compare(x, y, |a, b| a != b, |a, b| a != b),
        },
        BinaryOp::Lt => compare(x, y, |a, b| a < b, |a, b| a < b),
        BinaryOp::Le => compare(x, y, |a, b| a <= b, |a, b| a <= b),
        BinaryOp::Gt => compare(x, y, |a, b| a > b, |a, b| a > b),
        BinaryOp::Ge => compare(x, y, |a, b| a >= b, |a, b| a >= b),
        BinaryOp::And => match (x, y) {
            (Value::Bool(a), Value::Bool(b)) => Some(Value::Bool(a && b)),
            _ => None,
        },
        BinaryOp::Or => match (x, y) {
            (Value::Bool(a), Value::Bool(b)) => Some(Value::Bool(a || b)),
            _ => None,
        },
    };
    r.ok_or_else(|| operands_error(binary_op_name(op), &[x, y]))
}

/// A scalar conversion to `to` (`Int` or `Float`): int→float nearest,
/// float→int toward zero saturating with NaN→0, bool→0/1; same-type is identity.
pub fn eval_convert(x: Value, to: Type) -> Result<Value, InterpError> {
    let r = match (x, to) {
        (Value::Int(i), Type::Float) => Some(Value::Float(i as f32)),
        (Value::Float(f), Type::Int) => Some(Value::Int(numeric::float_to_int(f))),
        (Value::Bool(b), Type::Float) => Some(Value::Float(if b { 1.0 } else { 0.0 })),
        (Value::Bool(b), Type::Int) => Some(Value::Int(i32::from(b))),
        (Value::Int(_), Type::Int) | (Value::Float(_), Type::Float) => Some(x),
        _ => None,
    };
    r.ok_or_else(|| InterpError::Operands {
        op: to.name(),
        found: vec![x.ty()],
    })
}

/// A builtin on operands of already-unified types; `result_ty` is the type
/// the IR declares for the call, checked against what the operands produce.
pub fn eval_builtin(b: Builtin, args: &[Value], result_ty: Type) -> Result<Value, InterpError> {
    let r = match *args {
        [x] => builtin1(b, x),
        [x, y] => builtin2(b, x, y),
        [x, y, z] => builtin3(b, x, y, z),
        _ => None,
    };
    let v = r.ok_or_else(|| operands_error(b.name(), args))?;
    check_result_ty(b.name(), v, result_ty)
}

fn builtin1(b: Builtin, x: Value) -> Option<Value> {
    match b {
        Builtin::Abs => match x {
            // `abs(i32::MIN)` wraps to itself, like every int operation.
            Value::Int(i) => Some(Value::Int(i.wrapping_abs())),
            _ => map_float(x, f32::abs),
        },
        Builtin::Sign => match x {
            Value::Int(i) => Some(Value::Int(i.signum())),
            _ => map_float(x, numeric::float_sign),
        },
        Builtin::Floor => map_float(x, f32::floor),
        Builtin::Ceil => map_float(x, f32::ceil),
        Builtin::Round => map_float(x, numeric::round_half_away),
        Builtin::Trunc => map_float(x, f32::trunc),
        Builtin::Fract => map_float(x, |a| a - a.floor()),
        Builtin::Saturate => map_float(x, |a| fclamp(a, 0.0, 1.0)),
        Builtin::Sqrt => map_float(x, f32::sqrt),
        Builtin::InverseSqrt => map_float(x, |a| 1.0 / a.sqrt()),
        Builtin::Exp => map_float(x, f32::exp),
        Builtin::Exp2 => map_float(x, f32::exp2),
        Builtin::Log => map_float(x, f32::ln),
        Builtin::Log2 => map_float(x, f32::log2),
        Builtin::Sin => map_float(x, f32::sin),
        Builtin::Cos => map_float(x, f32::cos),
        Builtin::Tan => map_float(x, f32::tan),
        Builtin::Asin => map_float(x, f32::asin),
        Builtin::Acos => map_float(x, f32::acos),
        Builtin::Atan => map_float(x, f32::atan),
        Builtin::Sinh => map_float(x, f32::sinh),
        Builtin::Cosh => map_float(x, f32::cosh),
        Builtin::Tanh => map_float(x, f32::tanh),
        Builtin::Radians => map_float(x, |a| a * RADIANS_PER_DEGREE),
        Builtin::Degrees => map_float(x, |a| a * DEGREES_PER_RADIAN),
        Builtin::Length => length(x).map(Value::Float),
        Builtin::Normalize => normalize(x),
        Builtin::Hash => hash(x, 1),
        Builtin::Hash2 => hash(x, 2),
        Builtin::Hash3 => hash(x, 3),
        _ => None,
    }
}

fn builtin2(b: Builtin, x: Value, y: Value) -> Option<Value> {
    match b {
        Builtin::Min => arith(x, y, imin, fmin),
        Builtin::Max => arith(x, y, imax, fmax),
        Builtin::Step => zip_float(x, y, |edge, a| if a >= edge { 1.0 } else { 0.0 }),
        Builtin::Pow => zip_float(x, y, f32::powf),
        Builtin::Atan2 => zip_float(x, y, f32::atan2),
        Builtin::Dot => match (x, y) {
            (Value::Float(a), Value::Float(b)) => Some(Value::Float(a * b)),
            _ if x.ty() == y.ty() && x.ty().is_vector() => {
                Some(Value::Float(dot(x.components(), y.components())))
            }
            _ => None,
        },
        Builtin::Distance => length(zip_float(x, y, |a, b| a - b)?).map(Value::Float),
        Builtin::Cross => match (x, y) {
            (Value::Vec3([a0, a1, a2]), Value::Vec3([b0, b1, b2])) => Some(Value::Vec3([
                a1 * b2 - a2 * b1,
                a2 * b0 - a0 * b2,
                a0 * b1 - a1 * b0,
            ])),
            _ => None,
        },
        _ => None,
    }
}

fn builtin3(b: Builtin, x: Value, y: Value, z: Value) -> Option<Value> {
    match b {
        Builtin::Clamp => match (x, y, z) {
            (Value::Int(v), Value::Int(lo), Value::Int(hi)) => {
                Some(Value::Int(imin(imax(v, lo), hi)))
            }
            _ => zip3_float(x, y, z, fclamp),
        },
        Builtin::Mix => zip3_float(x, y, z, |a, b, t| a + (b - a) * t),
        Builtin::Smoothstep => zip3_float(x, y, z, smoothstep),
        Builtin::Fma => zip3_float(x, y, z, |a, b, c| a * b + c),
        _ => None,
    }
}
