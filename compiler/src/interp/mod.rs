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
//! validates once, so evaluation can trust every type in the IR, and
//! compiles the statement tree into a flat tape of small instructions with
//! jumps (`tape.rs`; literals and params are written once, not per call).
//! Values live in untyped 16-byte slots, one per expression and local
//! (`slot.rs`), reused across calls; nothing allocates per expression and
//! nothing recurses, so deeply nested IR cannot overflow the stack.
//! [`Value`] is the typed face of a slot at the API.
//!
//! The operations ([`eval_unary`], [`eval_binary`], [`eval_convert`],
//! [`eval_builtin`]) are public so constant folding computes exactly what the
//! program would at run time: they run the same slot code as the interpreter.

mod slot;
mod tape;
#[cfg(test)]
mod tests;

use std::fmt;

use crate::ir::print::{binary_op_name, unary_op_name};
use crate::ir::{
    BinaryOp, Builtin, ConstValue, ExprId, ExprKind, Function, Literal, ParamValues, Type, UnaryOp,
};
use crate::valid::{self, ValidationError};
use slot::Slot;
use tape::{Fault, Machine, Program};

pub use slot::{DEGREES_PER_RADIAN, RADIANS_PER_DEGREE};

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

    pub fn from_literal(literal: Literal) -> Value {
        match literal {
            Literal::Bool(b) => Value::Bool(b),
            Literal::Int(i) => Value::Int(i),
            Literal::Float(x) => Value::Float(x),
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

impl Value {
    fn to_slot(self) -> Slot {
        match self {
            Value::Bool(b) => Slot::boolean(b),
            Value::Int(i) => Slot::int(i),
            Value::Float(x) => Slot::float(x),
            Value::Vec2([x, y]) => Slot::from_floats([x, y, 0.0, 0.0]),
            Value::Vec3([x, y, z]) => Slot::from_floats([x, y, z, 0.0]),
            Value::Vec4(v) => Slot::from_floats(v),
        }
    }

    /// The value of type `ty` a slot holds.
    fn from_slot(slot: Slot, ty: Type) -> Value {
        let [x, y, z, w] = slot.floats();
        match ty {
            Type::Bool => Value::Bool(slot.as_bool()),
            Type::Int => Value::Int(slot.as_i32()),
            Type::Float => Value::Float(x),
            Type::Vec2 => Value::Vec2([x, y]),
            Type::Vec3 => Value::Vec3([x, y, z]),
            Type::Vec4 => Value::Vec4([x, y, z, w]),
        }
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

/// A validated function compiled for repeated evaluation without re-allocation.
pub struct Interpreter<'a> {
    function: &'a Function,
    program: Program,
    machine: Machine,
}

impl<'a> Interpreter<'a> {
    /// Validates `function`, checks that `params` supplies every param it
    /// reads with the type it reads it at, and compiles it.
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
        let param_slots: Vec<Slot> = param_values.iter().map(|v| v.to_slot()).collect();
        let program = Program::compile(function, &param_slots);
        let mut values = vec![Slot::default(); function.exprs.len()];
        program.write_constants(&mut values);
        let machine = Machine {
            values,
            locals: vec![Slot::default(); function.locals.len()],
            args: Vec::with_capacity(function.args.len()),
            loops: vec![(0, 0); program.loops()],
            fault: None,
        };
        Ok(Interpreter {
            function,
            program,
            machine,
        })
    }

    pub fn function(&self) -> &'a Function {
        self.function
    }

    /// Whether any float value the last [`Interpreter::eval`] left behind
    /// (every expression's latest value, constants included) is NaN or
    /// infinite. On a fresh interpreter that answers "did this evaluation
    /// pass through a non-finite value"; expressions in branches a run did
    /// not take keep their zero or an earlier value. For tests of back ends
    /// that may assume finite arithmetic (WGSL).
    pub fn saw_non_finite(&self) -> bool {
        self.function
            .exprs
            .iter()
            .zip(&self.machine.values)
            .any(|(expr, slot)| {
                expr.ty.is_floatlike()
                    && slot
                        .floats()
                        .iter()
                        .take(expr.ty.width())
                        .any(|x| !x.is_finite())
            })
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
        let m = &mut self.machine;
        m.args.clear();
        for (index, (arg, (_, ty))) in args.iter().zip(&function.args).enumerate() {
            if arg.ty() != *ty {
                return Err(InterpError::ArgType {
                    index,
                    expected: *ty,
                    found: arg.ty(),
                });
            }
            m.args.push(arg.to_slot());
        }
        // Locals start at zero every call, so a read before any store is
        // deterministic and nothing leaks from the previous call.
        m.locals.fill(Slot::default());
        m.fault = None;
        m.run(&self.program);
        let result = match m.values.get(function.result.index()) {
            Some(v) => *v,
            None => return Err(Fault::Expr(function.result.0).into_error()),
        };
        match m.fault {
            Some(fault) => Err(fault.into_error()),
            None => Ok(Value::from_slot(result, function.ret_ty)),
        }
    }
}

fn component_count(c: &ConstValue) -> usize {
    match c {
        ConstValue::Float(v) => v.len(),
        _ => 1,
    }
}

impl Fault {
    fn into_error(self) -> InterpError {
        let message = match self {
            Fault::Expr(id) => format!("expression %{id} out of range"),
            Fault::Local(id) => format!("local l{id} out of range"),
            Fault::Arg(n) => format!("argument {n} out of range"),
            Fault::Shape(id) => format!("expression %{id} has operands of the wrong shape"),
        };
        InterpError::Malformed { message }
    }
}

/// `-x` (int wraps, float flips the sign) and `!b`.
pub fn eval_unary(op: UnaryOp, x: Value) -> Result<Value, InterpError> {
    let ty =
        valid::unary_result(op, x.ty()).ok_or_else(|| operands_error(unary_op_name(op), &[x]))?;
    Ok(Value::from_slot(slot::unary(op, x.ty(), x.to_slot()), ty))
}

/// A binary operator on two operands of one type (see [`BinaryOp`]).
pub fn eval_binary(op: BinaryOp, x: Value, y: Value) -> Result<Value, InterpError> {
    let ty = if x.ty() == y.ty() {
        valid::binary_result(op, x.ty())
    } else {
        None
    };
    let ty = ty.ok_or_else(|| operands_error(binary_op_name(op), &[x, y]))?;
    Ok(Value::from_slot(
        slot::binary(op, x.ty(), x.to_slot(), y.to_slot()),
        ty,
    ))
}

/// A scalar conversion to `to` (`Int` or `Float`): int→float nearest,
/// float→int toward zero saturating with NaN→0, bool→0/1; same-type is identity.
pub fn eval_convert(x: Value, to: Type) -> Result<Value, InterpError> {
    if !valid::convert_defined(x.ty(), to) {
        return Err(InterpError::Operands {
            op: to.name(),
            found: vec![x.ty()],
        });
    }
    Ok(Value::from_slot(slot::convert(x.ty(), to, x.to_slot()), to))
}

/// A builtin on operands of one (already unified) type; `result_ty` is the
/// type the IR declares for the call, checked against what the operands give.
pub fn eval_builtin(b: Builtin, args: &[Value], result_ty: Type) -> Result<Value, InterpError> {
    let types: [Option<Type>; 3] = std::array::from_fn(|i| args.get(i).map(Value::ty));
    let first = types[0];
    let same = args.len() == b.arity() && types.iter().flatten().all(|t| Some(*t) == first);
    let produced = match first {
        Some(ty) if same => valid::builtin_result(b, ty),
        _ => None,
    };
    let Some(produced) = produced else {
        return Err(operands_error(b.name(), args));
    };
    if produced != result_ty {
        return Err(InterpError::ResultType {
            op: b.name(),
            expected: result_ty,
            found: produced,
        });
    }
    let slots: [Slot; 3] =
        std::array::from_fn(|i| args.get(i).map_or(Slot::default(), |v| v.to_slot()));
    let [x, y, z] = slots;
    let ty = first.unwrap_or(Type::Float);
    Ok(Value::from_slot(slot::builtin(b, ty, x, y, z), result_ty))
}
