//! A naga function under construction.
//!
//! [`FnBuilder`] owns the one rule naga's validator only partly enforces:
//! every expression that is not pre-emitted (literals, arguments, global and
//! local variable pointers) must be covered by exactly one `Statement::Emit`,
//! placed before its first use, and `CallResult`s come from `Statement::Call`
//! alone. All expressions are appended through [`FnBuilder::append`], which
//! opens and closes emit ranges as needed, and every statement goes through
//! [`FnBuilder::statement`], which closes the running range first.

use std::collections::HashMap;

use naga::proc::Emitter;
use naga::{
    BinaryOperator, Block, Expression, Function, FunctionArgument, FunctionResult, Handle, Literal,
    MathFunction, Scalar, ScalarKind, Span, Statement, SwizzleComponent, Type, TypeInner,
    UnaryOperator, UniqueArena, VectorSize,
};

use super::WgslError;
use crate::ir;

/// Handles of the types every function may need.
pub(super) struct Types {
    pub f32: Handle<Type>,
    pub i32: Handle<Type>,
    pub u32: Handle<Type>,
    pub bool: Handle<Type>,
    pub vec2: Handle<Type>,
    pub vec3: Handle<Type>,
    pub vec4: Handle<Type>,
    pub uvec3: Handle<Type>,
}

fn insert_type(arena: &mut UniqueArena<Type>, inner: TypeInner) -> Handle<Type> {
    arena.insert(Type { name: None, inner }, Span::UNDEFINED)
}

fn vector_type(size: VectorSize, scalar: Scalar) -> TypeInner {
    TypeInner::Vector { size, scalar }
}

impl Types {
    pub fn new(arena: &mut UniqueArena<Type>) -> Self {
        Types {
            f32: insert_type(arena, TypeInner::Scalar(Scalar::F32)),
            i32: insert_type(arena, TypeInner::Scalar(Scalar::I32)),
            u32: insert_type(arena, TypeInner::Scalar(Scalar::U32)),
            bool: insert_type(arena, TypeInner::Scalar(Scalar::BOOL)),
            vec2: insert_type(arena, vector_type(VectorSize::Bi, Scalar::F32)),
            vec3: insert_type(arena, vector_type(VectorSize::Tri, Scalar::F32)),
            vec4: insert_type(arena, vector_type(VectorSize::Quad, Scalar::F32)),
            uvec3: insert_type(arena, vector_type(VectorSize::Tri, Scalar::U32)),
        }
    }

    /// The naga type of a language type.
    pub fn of(&self, ty: ir::Type) -> Handle<Type> {
        match ty {
            ir::Type::Bool => self.bool,
            ir::Type::Int => self.i32,
            ir::Type::Float => self.f32,
            ir::Type::Vec2 => self.vec2,
            ir::Type::Vec3 => self.vec3,
            ir::Type::Vec4 => self.vec4,
        }
    }
}

/// The naga vector size of a component count (`None` for scalars).
pub(super) fn vector_size(width: usize) -> Option<VectorSize> {
    match width {
        2 => Some(VectorSize::Bi),
        3 => Some(VectorSize::Tri),
        4 => Some(VectorSize::Quad),
        _ => None,
    }
}

/// Literal identity for the cache (floats by bits, so `-0.0` and `0.0` differ).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum LiteralKey {
    F32(u32),
    I32(i32),
    U32(u32),
    Bool(bool),
}

pub(super) type Expr = Handle<Expression>;

pub(super) struct FnBuilder<'t> {
    pub types: &'t Types,
    pub func: Function,
    emitter: Emitter,
    /// The block statements are being appended to.
    current: Block,
    /// Enclosing blocks, innermost last.
    outer: Vec<Block>,
    literals: HashMap<LiteralKey, Expr>,
    /// Pointer to the `u32` local holding the bits of each non-finite
    /// float constant (see [`FnBuilder::literal`]).
    nonfinite_bits: HashMap<u32, Expr>,
    /// The local variable of each type that [`FnBuilder::opaque`] uses.
    opaque_locals: HashMap<Handle<Type>, Expr>,
    /// How deeply each expression would nest when a writer inlines it
    /// (0 for those written as a name: pre-emitted, loads, named).
    inline_depth: Vec<usize>,
    /// The span given to new expressions and statements.
    pub span: Span,
}

/// The deepest expression tree a text writer may inline. naga's writers
/// recurse into single-use operands, so a 50,000-term sum would overflow
/// their stack; deeper expressions get a `let` of their own.
const MAX_INLINE_DEPTH: usize = 48;
/// The name of such a `let` (made unique by naga's namer).
const CHAIN_NAME: &str = "chain";

impl<'t> FnBuilder<'t> {
    pub fn new(
        types: &'t Types,
        name: String,
        arguments: Vec<FunctionArgument>,
        result: Option<Handle<Type>>,
    ) -> Self {
        let func = Function {
            name: Some(name),
            arguments,
            result: result.map(|ty| FunctionResult { ty, binding: None }),
            ..Function::default()
        };
        FnBuilder {
            types,
            func,
            emitter: Emitter::default(),
            current: Block::new(),
            outer: Vec::new(),
            literals: HashMap::new(),
            nonfinite_bits: HashMap::new(),
            opaque_locals: HashMap::new(),
            inline_depth: Vec::new(),
            span: Span::UNDEFINED,
        }
    }

    /// Appends an expression, keeping emit ranges right: pre-emitted
    /// expressions and call results close the running range and stay outside
    /// any range; every other expression joins the running one.
    pub fn append(&mut self, expr: Expression) -> Expr {
        let outside_ranges = expr.needs_pre_emit() || matches!(expr, Expression::CallResult(_));
        if outside_ranges {
            self.flush();
        } else if !self.emitter.is_running() {
            self.emitter.start(&self.func.expressions);
        }
        let written_as_name = outside_ranges || matches!(expr, Expression::Load { .. });
        let depth = if written_as_name {
            0
        } else {
            super::check::operands(&expr)
                .unwrap_or_default()
                .iter()
                .map(|operand| self.inline_depth.get(operand.index()).copied().unwrap_or(0))
                .max()
                .unwrap_or(0)
                + 1
        };
        let handle = self.func.expressions.append(expr, self.span);
        self.inline_depth.resize(self.func.expressions.len(), 0);
        if depth > MAX_INLINE_DEPTH {
            self.name(handle, CHAIN_NAME);
        } else if let Some(slot) = self.inline_depth.get_mut(handle.index()) {
            *slot = depth;
        }
        handle
    }

    /// Closes the running emit range, if any, into the current block.
    pub fn flush(&mut self) {
        if self.emitter.is_running() {
            let emitted = self.emitter.finish(&self.func.expressions);
            self.current.extend(emitted);
        }
    }

    pub fn statement(&mut self, statement: Statement) {
        self.flush();
        self.current.push(statement, self.span);
    }

    /// Starts a nested block (an `if` arm, a loop body).
    pub fn begin_block(&mut self) {
        self.flush();
        let enclosing = std::mem::take(&mut self.current);
        self.outer.push(enclosing);
    }

    /// Ends the innermost nested block and returns it.
    pub fn end_block(&mut self) -> Result<Block, WgslError> {
        self.flush();
        let enclosing = self.outer.pop().ok_or_else(|| WgslError::Internal {
            message: "block stack underflow".into(),
        })?;
        Ok(std::mem::replace(&mut self.current, enclosing))
    }

    /// The finished function.
    pub fn finish(mut self) -> Result<Function, WgslError> {
        self.flush();
        if !self.outer.is_empty() {
            return Err(WgslError::Internal {
                message: "unterminated block".into(),
            });
        }
        self.func.body = self.current;
        Ok(self.func)
    }

    /// Names an expression in the output (`let name = …;`). Pre-emitted
    /// expressions are never bound to a `let`, so naming them is skipped.
    pub fn name(&mut self, expr: Expr, name: &str) {
        let bindable = self
            .func
            .expressions
            .try_get(expr)
            .is_ok_and(|e| !e.needs_pre_emit() && !matches!(e, Expression::CallResult(_)));
        let unnamed = self
            .func
            .named_expressions
            .get(&expr)
            .is_none_or(|existing| existing == CHAIN_NAME);
        if bindable && !name.is_empty() && unnamed {
            self.func.named_expressions.insert(expr, name.to_string());
            if let Some(slot) = self.inline_depth.get_mut(expr.index()) {
                *slot = 0;
            }
        }
    }

    // ---- leaves ---------------------------------------------------------

    pub fn literal(&mut self, literal: Literal) -> Expr {
        let key = match literal {
            Literal::F32(x) if !x.is_finite() => {
                // WGSL has no NaN/inf literals, and a constant expression
                // that evaluates to one (`0f / 0f`, even
                // `bitcast<f32>(0x7fc00000u)`) is a shader-creation error.
                // So the value is made at run time: the bits of the
                // constant live in a function-local `var` (not a constant
                // expression), loaded and bitcast where it is used.
                let bits = x.to_bits();
                let pointer = match self.nonfinite_bits.get(&bits) {
                    Some(&pointer) => pointer,
                    None => {
                        let init = self.literal(Literal::U32(bits));
                        let name = if x.is_nan() {
                            "nan_bits"
                        } else if x > 0.0 {
                            "infinity_bits"
                        } else {
                            "minus_infinity_bits"
                        };
                        let pointer = self.local_with_init(name, self.types.u32, Some(init));
                        self.nonfinite_bits.insert(bits, pointer);
                        pointer
                    }
                };
                let loaded = self.load(pointer);
                return self.bitcast(loaded, ScalarKind::Float);
            }
            Literal::F32(x) => Some(LiteralKey::F32(x.to_bits())),
            Literal::I32(x) => Some(LiteralKey::I32(x)),
            Literal::U32(x) => Some(LiteralKey::U32(x)),
            Literal::Bool(x) => Some(LiteralKey::Bool(x)),
            _ => None,
        };
        if let Some(&cached) = key.as_ref().and_then(|k| self.literals.get(k)) {
            return cached;
        }
        let handle = self.append(Expression::Literal(literal));
        if let Some(key) = key {
            self.literals.insert(key, handle);
        }
        handle
    }

    pub fn f32(&mut self, x: f32) -> Expr {
        self.literal(Literal::F32(x))
    }

    pub fn i32(&mut self, x: i32) -> Expr {
        self.literal(Literal::I32(x))
    }

    pub fn u32(&mut self, x: u32) -> Expr {
        self.literal(Literal::U32(x))
    }

    pub fn bool(&mut self, x: bool) -> Expr {
        self.literal(Literal::Bool(x))
    }

    /// A scalar repeated into a vector of `width` components (itself for 1).
    pub fn splat(&mut self, scalar: Expr, width: usize) -> Expr {
        match vector_size(width) {
            Some(size) => self.append(Expression::Splat {
                size,
                value: scalar,
            }),
            None => scalar,
        }
    }

    /// A float constant of `width` components.
    pub fn f32s(&mut self, x: f32, width: usize) -> Expr {
        let scalar = self.f32(x);
        self.splat(scalar, width)
    }

    /// A u32 constant of `width` components.
    pub fn u32s(&mut self, x: u32, width: usize) -> Expr {
        let scalar = self.u32(x);
        self.splat(scalar, width)
    }

    // ---- operations -----------------------------------------------------

    pub fn binary(&mut self, op: BinaryOperator, left: Expr, right: Expr) -> Expr {
        self.append(Expression::Binary { op, left, right })
    }

    pub fn add(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::Add, a, b)
    }

    pub fn sub(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::Subtract, a, b)
    }

    pub fn mul(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::Multiply, a, b)
    }

    pub fn div(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::Divide, a, b)
    }

    pub fn lt(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::Less, a, b)
    }

    pub fn gt(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::Greater, a, b)
    }

    pub fn ge(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::GreaterEqual, a, b)
    }

    pub fn eq(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::Equal, a, b)
    }

    pub fn ne(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::NotEqual, a, b)
    }

    /// Componentwise `a && b` on bools of `width` components. Vectors use a
    /// select: naga's SPIR-V reader cannot type a vector `OpLogicalAnd`.
    pub fn and(&mut self, a: Expr, b: Expr, width: usize) -> Expr {
        if width <= 1 {
            self.binary(BinaryOperator::LogicalAnd, a, b)
        } else {
            let no = self.bool(false);
            let none = self.splat(no, width);
            self.select(a, b, none)
        }
    }

    /// Componentwise `a || b` on bools of `width` components.
    pub fn or(&mut self, a: Expr, b: Expr, width: usize) -> Expr {
        if width <= 1 {
            self.binary(BinaryOperator::LogicalOr, a, b)
        } else {
            let yes = self.bool(true);
            let all = self.splat(yes, width);
            self.select(a, all, b)
        }
    }

    /// Bitwise `|` on u32s.
    pub fn bit_or(&mut self, a: Expr, b: Expr) -> Expr {
        self.binary(BinaryOperator::InclusiveOr, a, b)
    }

    pub fn neg(&mut self, a: Expr) -> Expr {
        self.append(Expression::Unary {
            op: UnaryOperator::Negate,
            expr: a,
        })
    }

    pub fn not(&mut self, a: Expr) -> Expr {
        self.append(Expression::Unary {
            op: UnaryOperator::LogicalNot,
            expr: a,
        })
    }

    /// `condition ? accept : reject` (componentwise for a vector condition).
    pub fn select(&mut self, condition: Expr, accept: Expr, reject: Expr) -> Expr {
        self.append(Expression::Select {
            condition,
            accept,
            reject,
        })
    }

    pub fn math1(&mut self, fun: MathFunction, arg: Expr) -> Expr {
        self.append(Expression::Math {
            fun,
            arg,
            arg1: None,
            arg2: None,
            arg3: None,
        })
    }

    pub fn math2(&mut self, fun: MathFunction, arg: Expr, arg1: Expr) -> Expr {
        self.append(Expression::Math {
            fun,
            arg,
            arg1: Some(arg1),
            arg2: None,
            arg3: None,
        })
    }

    /// Component `index` of a vector or struct (value or pointer).
    pub fn index(&mut self, base: Expr, index: u32) -> Expr {
        self.append(Expression::AccessIndex { base, index })
    }

    /// Reinterprets the bits as another 32-bit scalar kind.
    pub fn bitcast(&mut self, expr: Expr, kind: ScalarKind) -> Expr {
        self.append(Expression::As {
            expr,
            kind,
            convert: None,
        })
    }

    /// A value conversion to another 32-bit scalar kind.
    pub fn convert(&mut self, expr: Expr, kind: ScalarKind) -> Expr {
        self.append(Expression::As {
            expr,
            kind,
            convert: Some(4),
        })
    }

    pub fn compose(&mut self, ty: Handle<Type>, components: Vec<Expr>) -> Expr {
        self.append(Expression::Compose { ty, components })
    }

    pub fn swizzle(&mut self, vector: Expr, components: &[u8]) -> Result<Expr, WgslError> {
        let size = vector_size(components.len()).ok_or_else(|| WgslError::MalformedIr {
            message: format!("swizzle of {} components", components.len()),
        })?;
        let mut pattern = [SwizzleComponent::X; 4];
        for (slot, &component) in pattern.iter_mut().zip(components) {
            *slot = match component {
                0 => SwizzleComponent::X,
                1 => SwizzleComponent::Y,
                2 => SwizzleComponent::Z,
                3 => SwizzleComponent::W,
                _ => {
                    return Err(WgslError::MalformedIr {
                        message: format!("swizzle component {component}"),
                    });
                }
            };
        }
        Ok(self.append(Expression::Swizzle {
            size,
            vector,
            pattern,
        }))
    }

    pub fn load(&mut self, pointer: Expr) -> Expr {
        self.append(Expression::Load { pointer })
    }

    pub fn store(&mut self, pointer: Expr, value: Expr) {
        self.statement(Statement::Store { pointer, value });
    }

    /// Calls `function`; its result, when it has one.
    pub fn call(
        &mut self,
        function: Handle<Function>,
        arguments: Vec<Expr>,
        has_result: bool,
    ) -> Option<Expr> {
        let result = has_result.then(|| self.append(Expression::CallResult(function)));
        self.statement(Statement::Call {
            function,
            arguments,
            result,
        });
        result
    }

    /// Appends a local variable (uninitialised: naga zero-initialises it) and
    /// returns the pointer to it.
    pub fn local(&mut self, name: &str, ty: Handle<Type>) -> Expr {
        self.local_with_init(name, ty, None)
    }

    /// A local variable initialised with `init` (a literal: naga requires a
    /// constant initialiser); the pointer to it.
    fn local_with_init(&mut self, name: &str, ty: Handle<Type>, init: Option<Expr>) -> Expr {
        let variable = self.func.local_variables.append(
            naga::LocalVariable {
                name: Some(name.to_string()),
                ty,
                init,
            },
            self.span,
        );
        self.append(Expression::LocalVariable(variable))
    }

    /// `value` laundered through a local variable of type `ty`: the same
    /// value, but no longer a WGSL constant expression, so nothing computed
    /// from it is folded (and rejected) at shader creation. Used where an
    /// operation's operands are all constants: the IR optimiser folds every
    /// such operation with a finite result, so what is left evaluates to NaN
    /// or an infinity, which WGSL refuses to fold.
    /// One variable per type serves every use: a `Load` is evaluated where
    /// it is emitted, and every writer binds it to a `let` there, before the
    /// next store.
    pub fn opaque(&mut self, value: Expr, ty: Handle<Type>) -> Expr {
        let pointer = match self.opaque_locals.get(&ty) {
            Some(&pointer) => pointer,
            None => {
                let pointer = self.local("opaque", ty);
                self.opaque_locals.insert(ty, pointer);
                pointer
            }
        };
        self.store(pointer, value);
        self.load(pointer)
    }
}
