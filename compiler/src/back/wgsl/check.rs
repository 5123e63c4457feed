//! A structural check of the naga module this back end builds, for the
//! rules naga's validator does not fully enforce: every expression that is
//! not pre-emitted is emitted exactly once, before any use and in a block
//! enclosing every use; pre-emitted expressions and call results are never
//! emitted; and a function with a result ends in `return value;`.
//!
//! It runs on every module [`super::to_naga`] returns, so a lowering bug
//! becomes an error instead of a shader that some writer mistranslates.

use naga::{Block, Expression, Function, Handle, Statement};

use super::WgslError;

pub(super) fn check_module(module: &naga::Module) -> Result<(), WgslError> {
    for (_, function) in module.functions.iter() {
        check_function(function)?;
    }
    for entry_point in &module.entry_points {
        check_function(&entry_point.function)?;
    }
    Ok(())
}

fn error(function: &Function, message: String) -> WgslError {
    WgslError::Internal {
        message: format!(
            "malformed naga function `{}`: {message}",
            function.name.as_deref().unwrap_or("?")
        ),
    }
}

/// The operands of the expression kinds this back end produces.
pub(super) fn operands(expr: &Expression) -> Option<Vec<Handle<Expression>>> {
    use Expression as E;
    Some(match expr {
        E::Literal(_)
        | E::Constant(_)
        | E::ZeroValue(_)
        | E::FunctionArgument(_)
        | E::GlobalVariable(_)
        | E::LocalVariable(_)
        | E::CallResult(_) => Vec::new(),
        E::Compose { components, .. } => components.clone(),
        E::Access { base, index } => vec![*base, *index],
        E::AccessIndex { base, .. } => vec![*base],
        E::Splat { value, .. } => vec![*value],
        E::Swizzle { vector, .. } => vec![*vector],
        E::Load { pointer } => vec![*pointer],
        E::Unary { expr, .. } => vec![*expr],
        E::Binary { left, right, .. } => vec![*left, *right],
        E::Select {
            condition,
            accept,
            reject,
        } => vec![*condition, *accept, *reject],
        E::Math {
            arg,
            arg1,
            arg2,
            arg3,
            ..
        } => std::iter::once(*arg)
            .chain(arg1.iter().copied())
            .chain(arg2.iter().copied())
            .chain(arg3.iter().copied())
            .collect(),
        E::As { expr, .. } => vec![*expr],
        _ => return None,
    })
}

struct Checker<'f> {
    function: &'f Function,
    in_scope: Vec<bool>,
    emitted: Vec<bool>,
}

fn check_function(function: &Function) -> Result<(), WgslError> {
    let count = function.expressions.len();
    let mut checker = Checker {
        function,
        in_scope: vec![false; count],
        emitted: vec![false; count],
    };
    for (handle, expr) in function.expressions.iter() {
        if operands(expr).is_none() {
            return Err(error(function, format!("unexpected expression {expr:?}")));
        }
        if expr.needs_pre_emit()
            && let Some(in_scope) = checker.in_scope.get_mut(handle.index())
        {
            *in_scope = true;
        }
    }
    checker.block(&function.body)?;
    for (handle, expr) in function.expressions.iter() {
        let outside_ranges = expr.needs_pre_emit() || matches!(expr, Expression::CallResult(_));
        if !outside_ranges
            && !checker
                .emitted
                .get(handle.index())
                .copied()
                .unwrap_or(false)
        {
            return Err(error(
                function,
                format!("{handle:?} ({expr:?}) is never emitted"),
            ));
        }
    }
    if function.result.is_some() {
        let returns = matches!(
            function.body.last(),
            Some(Statement::Return { value: Some(_) })
        );
        if !returns {
            return Err(error(function, "does not end in a return".into()));
        }
    }
    Ok(())
}

impl<'f> Checker<'f> {
    fn expression(&self, handle: Handle<Expression>) -> Result<&'f Expression, WgslError> {
        self.function
            .expressions
            .try_get(handle)
            .map_err(|_| error(self.function, format!("{handle:?} is out of range")))
    }

    fn need(&self, handle: Handle<Expression>) -> Result<(), WgslError> {
        if self.in_scope.get(handle.index()).copied().unwrap_or(false) {
            Ok(())
        } else {
            Err(error(
                self.function,
                format!("{handle:?} is used where it is not in scope"),
            ))
        }
    }

    /// Checks a block; expressions it brings into scope leave scope at its end.
    fn block(&mut self, block: &Block) -> Result<(), WgslError> {
        let mut introduced = Vec::new();
        for statement in block.iter() {
            self.statement(statement, &mut introduced)?;
        }
        for handle in introduced {
            if let Some(in_scope) = self.in_scope.get_mut(handle.index()) {
                *in_scope = false;
            }
        }
        Ok(())
    }

    fn introduce(
        &mut self,
        handle: Handle<Expression>,
        introduced: &mut Vec<Handle<Expression>>,
    ) -> Result<(), WgslError> {
        let index = handle.index();
        let (Some(emitted), Some(in_scope)) =
            (self.emitted.get_mut(index), self.in_scope.get_mut(index))
        else {
            return Err(error(self.function, format!("{handle:?} emitted twice")));
        };
        if *emitted {
            return Err(error(self.function, format!("{handle:?} emitted twice")));
        }
        *emitted = true;
        *in_scope = true;
        introduced.push(handle);
        Ok(())
    }

    fn statement(
        &mut self,
        statement: &Statement,
        introduced: &mut Vec<Handle<Expression>>,
    ) -> Result<(), WgslError> {
        match statement {
            Statement::Emit(range) => {
                for handle in range.clone() {
                    let expr = self.expression(handle)?;
                    if expr.needs_pre_emit() || matches!(expr, Expression::CallResult(_)) {
                        return Err(error(
                            self.function,
                            format!("{handle:?} ({expr:?}) must not be emitted"),
                        ));
                    }
                    for operand in operands(expr).unwrap_or_default() {
                        self.need(operand)?;
                    }
                    self.introduce(handle, introduced)?;
                }
            }
            Statement::Block(block) => self.block(block)?,
            Statement::If {
                condition,
                accept,
                reject,
            } => {
                self.need(*condition)?;
                self.block(accept)?;
                self.block(reject)?;
            }
            Statement::Loop {
                body,
                continuing,
                break_if,
            } => {
                if break_if.is_some() {
                    return Err(error(self.function, "unexpected break_if".into()));
                }
                self.block(body)?;
                self.block(continuing)?;
            }
            Statement::Break | Statement::Continue => {}
            Statement::Return { value } => {
                if let Some(value) = value {
                    self.need(*value)?;
                }
            }
            Statement::Store { pointer, value } => {
                self.need(*pointer)?;
                self.need(*value)?;
            }
            Statement::Call {
                arguments, result, ..
            } => {
                for argument in arguments {
                    self.need(*argument)?;
                }
                if let Some(result) = result {
                    if !matches!(self.expression(*result)?, Expression::CallResult(_)) {
                        return Err(error(
                            self.function,
                            "a call result that is no CallResult".into(),
                        ));
                    }
                    self.introduce(*result, introduced)?;
                }
            }
            other => {
                return Err(error(
                    self.function,
                    format!("unexpected statement {other:?}"),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;
    use naga::{Literal, Span};

    /// `fn f() -> f32 { return 1.0 + 2.0; }` with the addition's emit
    /// statement chosen by the caller.
    fn function(
        emit: impl FnOnce(&mut Function, Handle<Expression>) -> Option<Statement>,
    ) -> Function {
        let mut types = naga::UniqueArena::new();
        let f32_ty = types.insert(
            naga::Type {
                name: None,
                inner: naga::TypeInner::Scalar(naga::Scalar::F32),
            },
            Span::UNDEFINED,
        );
        let mut f = Function {
            name: Some("f".into()),
            result: Some(naga::FunctionResult {
                ty: f32_ty,
                binding: None,
            }),
            ..Function::default()
        };
        let one = f
            .expressions
            .append(Expression::Literal(Literal::F32(1.0)), Span::UNDEFINED);
        let two = f
            .expressions
            .append(Expression::Literal(Literal::F32(2.0)), Span::UNDEFINED);
        let sum = f.expressions.append(
            Expression::Binary {
                op: naga::BinaryOperator::Add,
                left: one,
                right: two,
            },
            Span::UNDEFINED,
        );
        if let Some(statement) = emit(&mut f, sum) {
            f.body.push(statement, Span::UNDEFINED);
        }
        f.body
            .push(Statement::Return { value: Some(sum) }, Span::UNDEFINED);
        f
    }

    #[test]
    fn accepts_a_well_emitted_function() {
        let f = function(|f, _| Some(Statement::Emit(f.expressions.range_from(2))));
        check_function(&f).unwrap();
    }

    #[test]
    fn rejects_an_unemitted_expression() {
        let f = function(|_, _| None);
        let error = check_function(&f).unwrap_err();
        assert!(error.to_string().contains("not in scope"), "{error}");
    }

    #[test]
    fn rejects_an_emitted_literal() {
        let f = function(|f, _| Some(Statement::Emit(f.expressions.range_from(0))));
        let error = check_function(&f).unwrap_err();
        assert!(error.to_string().contains("must not be emitted"), "{error}");
    }

    #[test]
    fn rejects_use_outside_the_emitting_block() {
        let f = function(|f, _| {
            let mut inner = Block::new();
            inner.push(
                Statement::Emit(f.expressions.range_from(2)),
                Span::UNDEFINED,
            );
            Some(Statement::Block(inner))
        });
        let error = check_function(&f).unwrap_err();
        assert!(error.to_string().contains("not in scope"), "{error}");
    }

    #[test]
    fn rejects_a_missing_return() {
        let mut f = function(|f, _| Some(Statement::Emit(f.expressions.range_from(2))));
        let emit_only: Vec<Statement> = f.body.iter().take(1).cloned().collect();
        f.body = Block::from_vec(emit_only);
        let error = check_function(&f).unwrap_err();
        assert!(error.to_string().contains("return"), "{error}");
    }
}
