//! Lowering one flat IR entry point to a naga function `fn NAME(uv: vec2<f32>) -> T`.
//!
//! IR expressions map one to one onto naga expressions at their `Stmt::Eval`
//! (a builtin may expand into several); IR locals become naga local
//! variables; `Stmt::Loop` becomes a naga `loop` driven by a separate `u32`
//! iteration counter against a trip count computed once before the loop.

use naga::{Expression, FunctionArgument, MathFunction, ScalarKind, Statement};

use super::WgslError;
use super::builder::{Expr, FnBuilder, Types};
use super::helpers::{Helper, HelperMap};
use crate::ir::{self, BinaryOp, Builtin, ExprKind, Type, UnaryOp};

/// Module-level things functions refer to.
pub(super) struct Globals {
    /// The params uniform and the language type of each member.
    pub params: Option<(naga::Handle<naga::GlobalVariable>, Vec<Type>)>,
    /// `fn hash_permute(state: u32) -> u32`, present when some function hashes.
    pub hash_permute: Option<naga::Handle<naga::Function>>,
    /// Helper functions by operation and width (see `helpers.rs`).
    pub helpers: HelperMap,
    /// Names IR locals must not take (see `super::avoid_reserved`).
    pub reserved_names: Vec<String>,
}

pub(super) fn lower_function(
    types: &Types,
    globals: &Globals,
    function: &ir::Function,
    name: String,
) -> Result<naga::Function, WgslError> {
    let takes_uv =
        function.args.len() == 2 && function.args.iter().all(|(_, ty)| *ty == Type::Float);
    if !takes_uv {
        return Err(WgslError::Unsupported {
            message: format!(
                "entry point `{}` must take (u: float, v: float), not {} argument(s)",
                function.name,
                function.args.len()
            ),
        });
    }
    let arguments = vec![FunctionArgument {
        name: Some("uv".into()),
        ty: types.vec2,
        binding: None,
    }];
    let mut builder = FnBuilder::new(types, name, arguments, Some(types.of(function.ret_ty)));
    builder.span = span_of(function.span);

    let locals = function
        .locals
        .iter()
        .map(|local| {
            let name = super::avoid_reserved(&local.name, &globals.reserved_names);
            builder.local(&name, types.of(local.ty))
        })
        .collect();
    let uv = builder.append(Expression::FunctionArgument(0));
    let mut args = Vec::with_capacity(2);
    for (index, (arg_name, _)) in function.args.iter().enumerate() {
        let component = builder.index(uv, index as u32);
        builder.name(component, arg_name);
        args.push(component);
    }

    let mut lowerer = Lowerer {
        b: builder,
        globals,
        function,
        values: vec![None; function.exprs.len()],
        constant: vec![false; function.exprs.len()],
        float_constants: vec![None; function.exprs.len()],
        laundered: Vec::new(),
        locals,
        args,
    };
    lowerer.block(&function.body)?;
    let result = lowerer.value(function.result)?;
    if function.ty(function.result) != function.ret_ty {
        return Err(WgslError::MalformedIr {
            message: format!("`{}` returns a value of the wrong type", function.name),
        });
    }
    lowerer.b.statement(Statement::Return {
        value: Some(result),
    });
    lowerer.b.finish()
}

fn span_of(span: ir::Span) -> naga::Span {
    naga::Span::new(span.start, span.end)
}

struct Lowerer<'a, 't> {
    b: FnBuilder<'t>,
    globals: &'a Globals,
    function: &'a ir::Function,
    /// The naga value of each IR expression, once evaluated.
    values: Vec<Option<Expr>>,
    /// Whether each IR expression is a WGSL constant expression: a finite
    /// literal, or splats, composes and swizzles of them.
    constant: Vec<bool>,
    /// The components of each constant float expression.
    float_constants: Vec<Option<Vec<f32>>>,
    /// Run-time copies of the operands of the operation being lowered, when
    /// they are all constant (see [`FnBuilder::opaque`]).
    laundered: Vec<(ir::ExprId, Expr)>,
    /// Pointer to each IR local.
    locals: Vec<Expr>,
    /// `u` and `v`.
    args: Vec<Expr>,
}

impl Lowerer<'_, '_> {
    fn malformed(&self, message: String) -> WgslError {
        WgslError::MalformedIr {
            message: format!("in `{}`: {message}", self.function.name),
        }
    }

    fn value(&self, id: ir::ExprId) -> Result<Expr, WgslError> {
        if let Some(&(_, copy)) = self.laundered.iter().find(|(operand, _)| *operand == id) {
            return Ok(copy);
        }
        self.values
            .get(id.index())
            .copied()
            .flatten()
            .ok_or_else(|| self.malformed(format!("expression {} used before its Eval", id.0)))
    }

    /// Calls the helper for `helper` at `width`, or inlines it when the
    /// module has none (the pre-scan in `helpers::needed` missed it).
    fn helper(&mut self, helper: Helper, width: usize, args: &[Expr]) -> Result<Expr, WgslError> {
        let x = args.first().copied().ok_or_else(|| WgslError::Internal {
            message: "helper call without operands".into(),
        })?;
        let y = args.get(1).copied().unwrap_or(x);
        if let Some(&function) = self.globals.helpers.get(&(helper, width)) {
            return self
                .b
                .call(function, args.to_vec(), true)
                .ok_or_else(|| WgslError::Internal {
                    message: "helper call without a result".into(),
                });
        }
        let b = &mut self.b;
        Ok(match helper {
            Helper::Sin => b.sin(x, width),
            Helper::Cos => b.cos(x, width),
            Helper::Tan => b.tan(x, width),
            Helper::Asin => b.asin(x, width),
            Helper::Acos => b.acos(x, width),
            Helper::Atan => b.atan(x, width),
            Helper::Atan2 => b.atan2(x, y, width),
            Helper::Pow => b.pow(x, y, width),
            Helper::Log => b.log(x, width),
            Helper::Log2 => b.log2(x, width),
            Helper::Sinh => b.sinh(x, width),
            Helper::Tanh => b.tanh(x, width),
            Helper::IntDiv => b.int_div(x, y),
            Helper::IntMod => b.int_mod(x, y),
            Helper::FloatToInt => b.float_to_int(x),
        })
    }

    fn local(&self, id: ir::LocalId) -> Result<Expr, WgslError> {
        self.locals
            .get(id.index())
            .copied()
            .ok_or_else(|| self.malformed(format!("no local {}", id.0)))
    }

    fn block(&mut self, block: &ir::Block) -> Result<(), WgslError> {
        for stmt in block {
            self.stmt(stmt)?;
        }
        Ok(())
    }

    fn stmt(&mut self, stmt: &ir::Stmt) -> Result<(), WgslError> {
        match stmt {
            ir::Stmt::Eval(id) => self.eval(*id),
            ir::Stmt::Store { local, value } => {
                let pointer = self.local(*local)?;
                let value = self.value(*value)?;
                self.b.store(pointer, value);
                Ok(())
            }
            ir::Stmt::If {
                cond,
                accept,
                reject,
                span,
            } => {
                self.b.span = span_of(*span);
                let condition = self.value(*cond)?;
                self.b.begin_block();
                self.block(accept)?;
                let accept = self.b.end_block()?;
                self.b.begin_block();
                self.block(reject)?;
                let reject = self.b.end_block()?;
                self.b.span = span_of(*span);
                self.b.statement(Statement::If {
                    condition,
                    accept,
                    reject,
                });
                Ok(())
            }
            ir::Stmt::Loop {
                counter,
                start,
                end,
                body,
                span,
            } => self.lower_loop(*counter, *start, *end, body, *span),
        }
    }

    /// `for counter in start..end`: `clamp(end - start, 0, 1024)` iterations.
    /// The difference is taken in u32, where it is exact whenever
    /// `end > start` (it is below 2^32), so no i32 overflow is possible.
    fn lower_loop(
        &mut self,
        counter: ir::LocalId,
        start: ir::ExprId,
        end: ir::ExprId,
        body: &ir::Block,
        span: ir::Span,
    ) -> Result<(), WgslError> {
        self.b.span = span_of(span);
        let counter_pointer = self.local(counter)?;
        let counter_name = self
            .function
            .local(counter)
            .map_or("i", |local| local.name.as_str())
            .to_string();
        let start = self.value(start)?;
        let end = self.value(end)?;
        let start_bits = self.b.bitcast(start, ScalarKind::Uint);
        let end_bits = self.b.bitcast(end, ScalarKind::Uint);
        let distance = self.b.sub(end_bits, start_bits);
        let max_iterations = self.b.u32(ir::MAX_LOOP_ITERATIONS as u32);
        let capped = self.b.min(distance, max_iterations);
        let forward = self.b.gt(end, start);
        let none = self.b.u32(0);
        let trips = self.b.select(forward, capped, none);
        self.b.name(trips, &format!("{counter_name}_trips"));

        let iteration_name = format!("{counter_name}_iteration");
        let iteration_name = super::avoid_reserved(&iteration_name, &self.globals.reserved_names);
        let iteration = self.b.local(&iteration_name, self.b.types.u32);
        self.b.store(iteration, none);

        self.b.begin_block();
        let k = self.b.load(iteration);
        let done = self.b.ge(k, trips);
        self.b.begin_block();
        self.b.statement(Statement::Break);
        let exit = self.b.end_block()?;
        self.b.statement(Statement::If {
            condition: done,
            accept: exit,
            reject: naga::Block::new(),
        });
        let offset = self.b.bitcast(k, ScalarKind::Sint);
        let value = self.b.add(start, offset);
        self.b.store(counter_pointer, value);
        self.block(body)?;
        let loop_body = self.b.end_block()?;

        self.b.span = span_of(span);
        self.b.begin_block();
        let k = self.b.load(iteration);
        let one = self.b.u32(1);
        let next = self.b.add(k, one);
        self.b.store(iteration, next);
        let continuing = self.b.end_block()?;
        self.b.statement(Statement::Loop {
            body: loop_body,
            continuing,
            break_if: None,
        });
        Ok(())
    }

    fn eval(&mut self, id: ir::ExprId) -> Result<(), WgslError> {
        let function = self.function;
        let expr = function
            .expr(id)
            .ok_or_else(|| self.malformed(format!("no expression {}", id.0)))?;
        if self.values.get(id.index()).copied().flatten().is_some() {
            return Err(self.malformed(format!("expression {} evaluated twice", id.0)));
        }
        self.b.span = span_of(expr.span);
        let operands = crate::proc::operands(&expr.kind);
        let all_constant = !operands.is_empty()
            && operands
                .iter()
                .all(|o| self.constant.get(o.index()).copied().unwrap_or(false));
        let structural = matches!(
            expr.kind,
            ExprKind::Splat(_)
                | ExprKind::Compose(_)
                | ExprKind::Extract(..)
                | ExprKind::Swizzle(..)
        );
        let is_constant = match &expr.kind {
            ExprKind::Literal(ir::Literal::Float(x)) => x.is_finite(),
            ExprKind::Literal(_) => true,
            _ => structural && all_constant,
        };
        if (all_constant && !structural) || self.folds_to_nonfinite(&expr.kind) {
            // An operation on constants only: WGSL would fold it at shader
            // creation, and reject it, since the optimiser leaves such an
            // operation only when its value is NaN or infinite. Or a builtin
            // whose lowering combines two constant operands on their own
            // into a non-finite constant (see `folds_to_nonfinite`).
            for &operand in &operands {
                if !self.constant.get(operand.index()).copied().unwrap_or(false) {
                    continue;
                }
                let value = self.value(operand)?;
                let ty = self.b.types.of(function.ty(operand));
                let copy = self.b.opaque(value, ty);
                self.laundered.push((operand, copy));
            }
        }
        let value = self.expr(expr);
        self.laundered.clear();
        let value = value?;
        if let Some(slot) = self.constant.get_mut(id.index()) {
            *slot = is_constant;
        }
        let float_constant = if is_constant {
            self.float_constant_of(&expr.kind)
        } else {
            None
        };
        if let Some(slot) = self.float_constants.get_mut(id.index()) {
            *slot = float_constant;
        }
        if let Some(name) = &expr.name {
            self.b.name(value, name);
        }
        if let Some(slot) = self.values.get_mut(id.index()) {
            *slot = Some(value);
        }
        Ok(())
    }

    /// The components of a constant float expression of this kind, from
    /// its operands' (None for anything else).
    fn float_constant_of(&self, kind: &ExprKind) -> Option<Vec<f32>> {
        let of = |id: ir::ExprId| self.float_constants.get(id.index()).cloned().flatten();
        match kind {
            ExprKind::Literal(ir::Literal::Float(x)) => Some(vec![*x]),
            ExprKind::Splat(scalar) => {
                let x = *of(*scalar)?.first()?;
                Some(vec![x; 4])
            }
            ExprKind::Compose(components) => components
                .iter()
                .map(|&c| of(c).and_then(|v| v.first().copied()))
                .collect(),
            ExprKind::Extract(vector, component) => {
                Some(vec![*of(*vector)?.get(usize::from(*component))?])
            }
            ExprKind::Swizzle(vector, components) => {
                let v = of(*vector)?;
                components
                    .iter()
                    .map(|&c| v.get(usize::from(c)).copied())
                    .collect()
            }
            _ => None,
        }
    }

    /// Whether lowering this builtin combines two of its operands, both
    /// constants, into a non-finite constant subexpression: `mix` computes
    /// `y - x`, `smoothstep(e0, e1, x)` both `e1 - e0` and `x - e0`, `fma`
    /// `x * y`, on their own (`mix(-3e38, 3e38, t)`, `smoothstep(-1e38, u,
    /// 3e38)`). The other builtins only compare constant operands, or are
    /// all-constant (handled by the caller).
    fn folds_to_nonfinite(&self, kind: &ExprKind) -> bool {
        let ExprKind::Builtin(builtin, args) = kind else {
            return false;
        };
        let difference: fn(f32, f32) -> f32 = |x, y| y - x;
        let product: fn(f32, f32) -> f32 = |x, y| x * y;
        let combined: &[OperandPair] = match builtin {
            Builtin::Mix => &[(0, 1, difference)],
            Builtin::Smoothstep => &[(0, 1, difference), (0, 2, difference)],
            Builtin::Fma => &[(0, 1, product)],
            _ => return false,
        };
        let of = |index: usize| {
            let id = args.get(index)?;
            self.float_constants.get(id.index()).cloned().flatten()
        };
        combined
            .iter()
            .any(|&(i, j, combine)| match (of(i), of(j)) {
                (Some(x), Some(y)) => x.iter().zip(&y).any(|(&a, &b)| !combine(a, b).is_finite()),
                _ => false,
            })
    }

    fn expr(&mut self, expr: &ir::Expr) -> Result<Expr, WgslError> {
        let width = expr.ty.width();
        Ok(match &expr.kind {
            ExprKind::Literal(literal) => match *literal {
                ir::Literal::Bool(x) => self.b.bool(x),
                ir::Literal::Int(x) => self.b.i32(x),
                ir::Literal::Float(x) => self.b.f32(x),
            },
            ExprKind::Arg(index) => self
                .args
                .get(*index as usize)
                .copied()
                .ok_or_else(|| self.malformed(format!("no argument {index}")))?,
            ExprKind::Param(index) => self.param(*index)?,
            ExprKind::Load(local) => {
                let pointer = self.local(*local)?;
                self.b.load(pointer)
            }
            ExprKind::Unary(op, operand) => {
                let operand = self.value(*operand)?;
                match op {
                    UnaryOp::Neg => self.b.neg(operand),
                    UnaryOp::Not => self.b.not(operand),
                }
            }
            ExprKind::Binary(op, left, right) => self.binary(*op, *left, *right)?,
            ExprKind::Select {
                cond,
                accept,
                reject,
            } => {
                let condition = self.value(*cond)?;
                let accept = self.value(*accept)?;
                let reject = self.value(*reject)?;
                self.b.select(condition, accept, reject)
            }
            ExprKind::Splat(scalar) => {
                let scalar = self.value(*scalar)?;
                self.b.splat(scalar, width)
            }
            ExprKind::Compose(components) => {
                let components = components
                    .iter()
                    .map(|&c| self.value(c))
                    .collect::<Result<Vec<_>, _>>()?;
                let ty = self.b.types.of(expr.ty);
                self.b.compose(ty, components)
            }
            ExprKind::Extract(vector, component) => {
                let vector = self.value(*vector)?;
                self.b.index(vector, u32::from(*component))
            }
            ExprKind::Swizzle(vector, components) => {
                let vector = self.value(*vector)?;
                self.b.swizzle(vector, components)?
            }
            ExprKind::Convert(operand) => self.convert(*operand, expr.ty)?,
            ExprKind::Builtin(builtin, args) => self.builtin(*builtin, args, expr.ty)?,
        })
    }

    fn param(&mut self, index: u32) -> Result<Expr, WgslError> {
        let (global, member_types) = self
            .globals
            .params
            .as_ref()
            .ok_or_else(|| self.malformed(format!("param {index} but the module has none")))?;
        let ty = *member_types
            .get(index as usize)
            .ok_or_else(|| self.malformed(format!("no param {index}")))?;
        let pointer = self.b.append(Expression::GlobalVariable(*global));
        let member = self.b.index(pointer, index);
        let value = self.b.load(member);
        Ok(if ty == Type::Bool {
            // Bools are not host-shareable: the uniform holds a u32 0/1.
            let zero = self.b.u32(0);
            self.b.ne(value, zero)
        } else {
            value
        })
    }

    fn binary(
        &mut self,
        op: BinaryOp,
        left: ir::ExprId,
        right: ir::ExprId,
    ) -> Result<Expr, WgslError> {
        use naga::BinaryOperator as Bo;
        let operand_ty = self.function.ty(left);
        let a = self.value(left)?;
        let b = self.value(right)?;
        let is_int = operand_ty == Type::Int;
        Ok(match op {
            BinaryOp::Add => self.b.add(a, b),
            BinaryOp::Sub => self.b.sub(a, b),
            BinaryOp::Mul => self.b.mul(a, b),
            BinaryOp::Div if is_int => self.helper(Helper::IntDiv, 1, &[a, b])?,
            BinaryOp::Div => self.b.div(a, b),
            BinaryOp::Mod if is_int => self.helper(Helper::IntMod, 1, &[a, b])?,
            BinaryOp::Mod => self.b.float_mod(a, b),
            BinaryOp::Eq => self.b.eq(a, b),
            BinaryOp::Ne => self.b.ne(a, b),
            BinaryOp::Lt => self.b.lt(a, b),
            BinaryOp::Le => self.b.binary(Bo::LessEqual, a, b),
            BinaryOp::Gt => self.b.gt(a, b),
            BinaryOp::Ge => self.b.ge(a, b),
            BinaryOp::And => self.b.binary(Bo::LogicalAnd, a, b),
            BinaryOp::Or => self.b.binary(Bo::LogicalOr, a, b),
        })
    }

    fn convert(&mut self, operand: ir::ExprId, to: Type) -> Result<Expr, WgslError> {
        let from = self.function.ty(operand);
        let value = self.value(operand)?;
        Ok(match (from, to) {
            _ if from == to => value,
            (Type::Int, Type::Float) => self.b.convert(value, ScalarKind::Float),
            (Type::Float, Type::Int) => self.helper(Helper::FloatToInt, 1, &[value])?,
            (Type::Bool, Type::Float) => self.b.bool_to_float(value),
            (Type::Bool, Type::Int) => self.b.bool_to_int(value),
            _ => {
                return Err(self.malformed(format!("conversion from {from} to {to}")));
            }
        })
    }

    fn builtin(
        &mut self,
        builtin: Builtin,
        args: &[ir::ExprId],
        result_ty: Type,
    ) -> Result<Expr, WgslError> {
        if args.len() != builtin.arity() {
            return Err(self.malformed(format!(
                "{} takes {} operand(s), got {}",
                builtin.name(),
                builtin.arity(),
                args.len()
            )));
        }
        let Some(&first) = args.first() else {
            return Err(self.malformed(format!("{} has no operands", builtin.name())));
        };
        let operand_ty = self.function.ty(first);
        let width = operand_ty.width();
        let is_int = operand_ty == Type::Int;
        let operands = args
            .iter()
            .map(|&a| self.value(a))
            .collect::<Result<Vec<_>, _>>()?;
        if let Some(helper) = Helper::of_builtin(builtin) {
            return self.helper(helper, width, &operands);
        }
        let Some(&x) = operands.first() else {
            return Err(self.malformed(format!("{} has no operands", builtin.name())));
        };
        let y = operands.get(1).copied().unwrap_or(x);
        let z = operands.get(2).copied().unwrap_or(x);
        let b = &mut self.b;
        Ok(match builtin {
            Builtin::Abs if is_int => b.abs_int(x),
            Builtin::Abs => b.math1(MathFunction::Abs, x),
            Builtin::Sign if is_int => b.sign_int(x),
            Builtin::Sign => b.sign_float(x, width),
            Builtin::Floor => b.math1(MathFunction::Floor, x),
            Builtin::Ceil => b.math1(MathFunction::Ceil, x),
            Builtin::Round => b.round_half_away(x, width),
            Builtin::Trunc => b.math1(MathFunction::Trunc, x),
            Builtin::Fract => b.fract(x),
            Builtin::Min => b.min(x, y),
            Builtin::Max => b.max(x, y),
            Builtin::Clamp => b.clamp(x, y, z),
            Builtin::Saturate => b.saturate(x, width),
            Builtin::Mix => {
                let difference = b.sub(y, x);
                let scaled = b.mul(difference, z);
                b.add(x, scaled)
            }
            Builtin::Step => {
                let one = b.f32s(1.0, width);
                let zero = b.f32s(0.0, width);
                let reached = b.ge(y, x);
                b.select(reached, one, zero)
            }
            Builtin::Smoothstep => {
                let offset = b.sub(z, x);
                let range = b.sub(y, x);
                let ratio = b.div(offset, range);
                let t = b.saturate(ratio, width);
                // A zero range (a sharp edge: a width param set to 0) makes
                // the ratio ±inf, which a GPU may flush: take its limit, a
                // step at the edge, explicitly.
                let zero = b.f32s(0.0, width);
                let one = b.f32s(1.0, width);
                let sharp = b.eq(range, zero);
                let above = b.gt(offset, zero);
                let stepped = b.select(above, one, zero);
                let t = b.select(sharp, stepped, t);
                let t_squared = b.mul(t, t);
                let two = b.f32s(2.0, width);
                let three = b.f32s(3.0, width);
                let two_t = b.mul(two, t);
                let shape = b.sub(three, two_t);
                b.mul(t_squared, shape)
            }
            Builtin::Fma => {
                let product = b.mul(x, y);
                b.add(product, z)
            }
            Builtin::Sqrt => b.math1(MathFunction::Sqrt, x),
            Builtin::InverseSqrt => b.inverse_sqrt(x, width),
            Builtin::Exp => b.math1(MathFunction::Exp, x),
            Builtin::Exp2 => b.math1(MathFunction::Exp2, x),
            Builtin::Cosh => b.math1(MathFunction::Cosh, x),
            Builtin::Radians => b.radians(x, width),
            Builtin::Degrees => b.degrees(x, width),
            Builtin::Dot => b.dot(x, y, width),
            Builtin::Length => b.length(x, width),
            Builtin::Distance => {
                let difference = b.sub(x, y);
                b.length(difference, width)
            }
            Builtin::Normalize => b.normalize(x, width),
            Builtin::Cross if operand_ty == Type::Vec3 => b.cross(x, y)?,
            Builtin::Cross => {
                return Err(self.malformed(format!("cross of {operand_ty}")));
            }
            Builtin::Sin
            | Builtin::Cos
            | Builtin::Tan
            | Builtin::Asin
            | Builtin::Acos
            | Builtin::Atan
            | Builtin::Atan2
            | Builtin::Pow
            | Builtin::Log
            | Builtin::Log2
            | Builtin::Sinh
            | Builtin::Tanh => {
                return Err(WgslError::Internal {
                    message: format!("{} has a helper", builtin.name()),
                });
            }
            Builtin::Hash | Builtin::Hash2 | Builtin::Hash3 => {
                let channels = result_ty.width();
                let hash_permute =
                    self.globals
                        .hash_permute
                        .ok_or_else(|| WgslError::Internal {
                            message: "hash used but no hash_permute helper was made".into(),
                        })?;
                if width > 3 || !operand_ty.is_floatlike() {
                    return Err(self.malformed(format!("{} of {operand_ty}", builtin.name())));
                }
                self.b.hash(x, width, channels, hash_permute)?
            }
        })
    }
}

/// Two operand positions of a builtin and how its lowering combines them.
type OperandPair = (usize, usize, fn(f32, f32) -> f32);
