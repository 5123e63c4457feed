//! The typed intermediate representation every back end consumes.
//!
//! A [`Module`] holds the shader's params and one [`Function`] per entry point
//! (`height`, the autodiff-generated `height_grad`, and `albedo`). Functions are
//! already *flat*: user and prelude calls have been inlined (the language has
//! no recursion, so this always terminates, and SPEC §8 bounds the size), and
//! every `return` has been lowered to a single exit, so back ends see only
//! straight-line code, `if` and bounded `for` loops.
//!
//! Representation rules (checked by [`crate::valid`]):
//! - Expressions live in an arena and are referred to by [`ExprId`]. Every
//!   expression is evaluated by exactly one [`Stmt::Eval`]; operands come
//!   before their users (an operand's `Eval` precedes its user's, in the same
//!   block or an enclosing one), so evaluation order is explicit and a `Load`
//!   reads the local's value at its `Eval`.
//! - Binary operands and componentwise builtin operands have identical types:
//!   lowering splats scalars explicitly (`Splat`), so back ends never mix
//!   scalars and vectors.
//! - Vectors are of `float` only; `Compose` takes scalar float components.

pub mod build;
pub mod print;

use std::fmt;

/// A byte range in the source text a construct came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Span {
    pub start: u32,
    pub end: u32,
}

impl Span {
    pub const fn new(start: usize, end: usize) -> Self {
        Span {
            start: start as u32,
            end: end as u32,
        }
    }

    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span {
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }

    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.end as usize
    }
}

/// The value types of the language.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Type {
    Bool,
    Int,
    Float,
    Vec2,
    Vec3,
    Vec4,
}

impl Type {
    /// Number of scalar components (1 for scalars).
    pub fn width(self) -> usize {
        match self {
            Type::Bool | Type::Int | Type::Float => 1,
            Type::Vec2 => 2,
            Type::Vec3 => 3,
            Type::Vec4 => 4,
        }
    }

    /// The float vector type of `width` components (`Float` for 1).
    pub fn float_of_width(width: usize) -> Option<Type> {
        match width {
            1 => Some(Type::Float),
            2 => Some(Type::Vec2),
            3 => Some(Type::Vec3),
            4 => Some(Type::Vec4),
            _ => None,
        }
    }

    pub fn is_vector(self) -> bool {
        matches!(self, Type::Vec2 | Type::Vec3 | Type::Vec4)
    }

    /// `float` or a float vector: the types that carry a derivative.
    pub fn is_floatlike(self) -> bool {
        matches!(self, Type::Float | Type::Vec2 | Type::Vec3 | Type::Vec4)
    }

    pub fn name(self) -> &'static str {
        match self {
            Type::Bool => "bool",
            Type::Int => "int",
            Type::Float => "float",
            Type::Vec2 => "vec2",
            Type::Vec3 => "vec3",
            Type::Vec4 => "vec4",
        }
    }
}

impl fmt::Display for Type {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A scalar literal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Literal {
    Bool(bool),
    Int(i32),
    Float(f32),
}

impl Literal {
    pub fn ty(self) -> Type {
        match self {
            Literal::Bool(_) => Type::Bool,
            Literal::Int(_) => Type::Int,
            Literal::Float(_) => Type::Float,
        }
    }
}

/// A compile-time value of any language type (param defaults, folded consts).
#[derive(Clone, Debug, PartialEq)]
pub enum ConstValue {
    Bool(bool),
    Int(i32),
    /// `float` and float vectors: one entry per component.
    Float(Vec<f32>),
}

impl ConstValue {
    pub fn ty(&self) -> Type {
        match self {
            ConstValue::Bool(_) => Type::Bool,
            ConstValue::Int(_) => Type::Int,
            ConstValue::Float(c) => Type::float_of_width(c.len()).unwrap_or(Type::Float),
        }
    }
}

/// Index of an expression in [`Function::exprs`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ExprId(pub u32);

impl ExprId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Index of a mutable local in [`Function::locals`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LocalId(pub u32);

impl LocalId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    /// Arithmetic negation (int wraps, float flips the sign bit).
    Neg,
    /// Logical not (bool only).
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    Add,
    Sub,
    Mul,
    /// Float: IEEE division. Int: floored (`-7 / 2 == -4`); by zero yields 0;
    /// `i32::MIN / -1` wraps to `i32::MIN`.
    Div,
    /// Floored modulo `x - y*floor(x/y)` (GLSL `mod`). Int: by zero yields 0.
    Mod,
    /// Comparisons (scalar operands only) produce bool. `Eq`/`Ne` also take bools.
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    /// Logical and/or on bools. Both operands are always evaluated (they are pure).
    And,
    Or,
}

impl BinaryOp {
    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinaryOp::Eq | BinaryOp::Ne | BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge
        )
    }
}

/// Built-in functions, after overload resolution.
///
/// Operand types are already unified: every componentwise builtin receives
/// operands of one type (`float`/`vecN`, or `int` where noted). The result
/// type is stored on the [`Expr`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Builtin {
    // Arithmetic (componentwise). `Abs Sign Min Max Clamp` also on `int`.
    Abs,
    /// `sign(0) == 0`.
    Sign,
    Floor,
    Ceil,
    /// Half away from zero.
    Round,
    Trunc,
    /// `x - floor(x)`.
    Fract,
    Min,
    Max,
    /// `clamp(x, lo, hi) = min(max(x, lo), hi)`.
    Clamp,
    /// `clamp(x, 0, 1)`.
    Saturate,
    /// `mix(a, b, t) = a + (b - a) * t`.
    Mix,
    /// `step(edge, x) = x >= edge ? 1 : 0`.
    Step,
    /// `smoothstep(e0, e1, x)`: `t = saturate((x - e0) / (e1 - e0)); t*t*(3 - 2t)`.
    Smoothstep,
    /// `fma(a, b, c) = a * b + c`.
    Fma,
    // Powers.
    Sqrt,
    InverseSqrt,
    Exp,
    Exp2,
    Log,
    Log2,
    Pow,
    // Trigonometry.
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    /// `atan2(y, x)`.
    Atan2,
    Sinh,
    Cosh,
    Tanh,
    Radians,
    Degrees,
    // Geometry (vector operands; `Dot`, `Length`, `Distance` return float).
    Dot,
    Length,
    Distance,
    /// `normalize(0) == 0`.
    Normalize,
    /// vec3 only.
    Cross,
    // Hashing of the lattice point `floor(p)`, `p` float/vec2/vec3; results in [0,1).
    Hash,
    Hash2,
    Hash3,
}

impl Builtin {
    /// Every builtin, for tables and exhaustive tests.
    pub const ALL: &'static [Builtin] = &[
        Builtin::Abs,
        Builtin::Sign,
        Builtin::Floor,
        Builtin::Ceil,
        Builtin::Round,
        Builtin::Trunc,
        Builtin::Fract,
        Builtin::Min,
        Builtin::Max,
        Builtin::Clamp,
        Builtin::Saturate,
        Builtin::Mix,
        Builtin::Step,
        Builtin::Smoothstep,
        Builtin::Fma,
        Builtin::Sqrt,
        Builtin::InverseSqrt,
        Builtin::Exp,
        Builtin::Exp2,
        Builtin::Log,
        Builtin::Log2,
        Builtin::Pow,
        Builtin::Sin,
        Builtin::Cos,
        Builtin::Tan,
        Builtin::Asin,
        Builtin::Acos,
        Builtin::Atan,
        Builtin::Atan2,
        Builtin::Sinh,
        Builtin::Cosh,
        Builtin::Tanh,
        Builtin::Radians,
        Builtin::Degrees,
        Builtin::Dot,
        Builtin::Length,
        Builtin::Distance,
        Builtin::Normalize,
        Builtin::Cross,
        Builtin::Hash,
        Builtin::Hash2,
        Builtin::Hash3,
    ];

    /// The source-language name.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Abs => "abs",
            Builtin::Sign => "sign",
            Builtin::Floor => "floor",
            Builtin::Ceil => "ceil",
            Builtin::Round => "round",
            Builtin::Trunc => "trunc",
            Builtin::Fract => "fract",
            Builtin::Min => "min",
            Builtin::Max => "max",
            Builtin::Clamp => "clamp",
            Builtin::Saturate => "saturate",
            Builtin::Mix => "mix",
            Builtin::Step => "step",
            Builtin::Smoothstep => "smoothstep",
            Builtin::Fma => "fma",
            Builtin::Sqrt => "sqrt",
            Builtin::InverseSqrt => "inversesqrt",
            Builtin::Exp => "exp",
            Builtin::Exp2 => "exp2",
            Builtin::Log => "log",
            Builtin::Log2 => "log2",
            Builtin::Pow => "pow",
            Builtin::Sin => "sin",
            Builtin::Cos => "cos",
            Builtin::Tan => "tan",
            Builtin::Asin => "asin",
            Builtin::Acos => "acos",
            Builtin::Atan => "atan",
            Builtin::Atan2 => "atan2",
            Builtin::Sinh => "sinh",
            Builtin::Cosh => "cosh",
            Builtin::Tanh => "tanh",
            Builtin::Radians => "radians",
            Builtin::Degrees => "degrees",
            Builtin::Dot => "dot",
            Builtin::Length => "length",
            Builtin::Distance => "distance",
            Builtin::Normalize => "normalize",
            Builtin::Cross => "cross",
            Builtin::Hash => "hash",
            Builtin::Hash2 => "hash2",
            Builtin::Hash3 => "hash3",
        }
    }

    /// Number of operands.
    pub fn arity(self) -> usize {
        match self {
            Builtin::Min
            | Builtin::Max
            | Builtin::Step
            | Builtin::Pow
            | Builtin::Atan2
            | Builtin::Dot
            | Builtin::Distance
            | Builtin::Cross => 2,
            Builtin::Clamp | Builtin::Mix | Builtin::Smoothstep | Builtin::Fma => 3,
            _ => 1,
        }
    }
}

/// What an expression computes.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Literal(Literal),
    /// The entry point's n-th argument (`u` is 0, `v` is 1).
    Arg(u32),
    /// The n-th shader param of [`Module::params`] (read-only, uniform).
    Param(u32),
    /// The current value of a local.
    Load(LocalId),
    Unary(UnaryOp, ExprId),
    Binary(BinaryOp, ExprId, ExprId),
    /// `cond ? accept : reject`; `cond` is a scalar bool, both arms one type.
    Select {
        cond: ExprId,
        accept: ExprId,
        reject: ExprId,
    },
    /// A scalar float repeated into the vector type of this expression.
    Splat(ExprId),
    /// A float vector from scalar float components (as many as its width).
    Compose(Vec<ExprId>),
    /// One component (0..width) of a float vector, as a float.
    Extract(ExprId, u8),
    /// A read swizzle of 2..=4 components of a float vector.
    Swizzle(ExprId, Vec<u8>),
    /// A scalar conversion to the type of this expression: int→float,
    /// float→int (toward zero, saturating, NaN→0), bool→int/float (0 or 1).
    Convert(ExprId),
    Builtin(Builtin, Vec<ExprId>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub ty: Type,
    pub span: Span,
    /// The source name bound to this value (`let` names), kept for readable output.
    pub name: Option<String>,
}

/// A mutable local variable (a `var`, a loop counter, or a lowering temporary).
#[derive(Clone, Debug, PartialEq)]
pub struct Local {
    pub name: String,
    pub ty: Type,
    pub span: Span,
}

pub type Block = Vec<Stmt>;

#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// Evaluate an expression here (once per execution of this statement).
    Eval(ExprId),
    /// Assign a local; `value` has the local's type.
    Store { local: LocalId, value: ExprId },
    If {
        cond: ExprId,
        accept: Block,
        reject: Block,
        span: Span,
    },
    /// `for counter in start..end`: runs `clamp(end - start, 0, 1024)` times
    /// (difference computed without overflow), storing `start + k` into the
    /// int local `counter` before each iteration `k`.
    Loop {
        counter: LocalId,
        start: ExprId,
        end: ExprId,
        body: Block,
        span: Span,
    },
}

/// The most iterations one `for` loop runs (SPEC §5).
pub const MAX_LOOP_ITERATIONS: i64 = 1024;

/// One entry point, flattened.
#[derive(Clone, Debug, PartialEq)]
pub struct Function {
    pub name: String,
    /// Argument names and types; entry points take `(u: float, v: float)`.
    pub args: Vec<(String, Type)>,
    pub locals: Vec<Local>,
    pub exprs: Vec<Expr>,
    pub body: Block,
    /// The returned value, evaluated in the top-level `body`.
    pub result: ExprId,
    pub ret_ty: Type,
    pub span: Span,
}

impl Function {
    pub fn expr(&self, id: ExprId) -> Option<&Expr> {
        self.exprs.get(id.index())
    }

    pub fn local(&self, id: LocalId) -> Option<&Local> {
        self.locals.get(id.index())
    }

    /// The type of an expression (`Float` for an out-of-range id; the verifier
    /// rejects those).
    pub fn ty(&self, id: ExprId) -> Type {
        self.expr(id).map_or(Type::Float, |e| e.ty)
    }
}

/// A shader param (uniform input).
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    pub ty: Type,
    pub default: ConstValue,
    /// Inclusive bounds applying to every component.
    pub range: Option<(f64, f64)>,
    pub span: Span,
}

/// A compiled shader: params and flattened entry points.
#[derive(Clone, Debug, PartialEq)]
pub struct Module {
    pub params: Vec<Param>,
    /// `fn height(u, v) -> float`.
    pub height: Function,
    /// `(F, F_u, F_v)` as a vec3, generated by [`crate::proc::autodiff`].
    pub height_grad: Function,
    /// `fn albedo(u, v) -> vec3`, when the source defines it.
    pub albedo: Option<Function>,
}

impl Module {
    /// The entry points present, in a fixed order.
    pub fn functions(&self) -> impl Iterator<Item = &Function> {
        [
            Some(&self.height),
            Some(&self.height_grad),
            self.albedo.as_ref(),
        ]
        .into_iter()
        .flatten()
    }
}

/// Parameter values as a flat block of 32-bit words: each param's components
/// in declaration order, floats as f32 bits, ints as i32, bools as 0/1.
/// This is the JIT's parameter block layout and the interpreter's input.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamValues {
    pub values: Vec<ConstValue>,
}

impl ParamValues {
    /// The defaults of every param of `module`.
    pub fn defaults(module: &Module) -> Self {
        ParamValues {
            values: module.params.iter().map(|p| p.default.clone()).collect(),
        }
    }

    /// Packed words (see the type's docs).
    pub fn words(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for v in &self.values {
            match v {
                ConstValue::Bool(b) => out.push(u32::from(*b)),
                ConstValue::Int(i) => out.push(*i as u32),
                ConstValue::Float(c) => out.extend(c.iter().map(|x| x.to_bits())),
            }
        }
        out
    }
}

/// Word offset of each param in [`ParamValues::words`].
pub fn param_word_offsets(params: &[Param]) -> Vec<usize> {
    let mut offsets = Vec::with_capacity(params.len());
    let mut at = 0;
    for p in params {
        offsets.push(at);
        at += p.ty.width();
    }
    offsets
}
