//! IR → IR passes: forward-mode automatic differentiation ([`autodiff`]) and
//! the clean-up passes that make its output small ([`opt`]).
//!
//! The usual order is [`run_pipeline`]: optimise `height`, differentiate it
//! into `height_grad`, optimise that. Differentiation emits straightforward
//! code (one tangent expression per primal operation and direction, explicit
//! guards, duplicated constants) and relies on the optimiser to fold and share
//! it, so the two passes are designed together.

pub mod autodiff;
pub mod opt;
pub mod unroll;

#[cfg(test)]
pub(crate) mod test_util;

use crate::ir::{ExprId, ExprKind, Function};

pub use autodiff::{AutodiffError, differentiate};
pub use opt::{op_count, optimize};

/// Optimises `height`, differentiates it and optimises the gradient.
///
/// Returns `(height, height_grad)`; `height_grad(u, v)` returns the vec3
/// `(F, F_u, F_v)`.
pub fn run_pipeline(height: Function) -> Result<(Function, Function), AutodiffError> {
    let mut height = height;
    optimize(&mut height);
    let mut grad = differentiate(&height)?;
    optimize(&mut grad);
    Ok((height, grad))
}

/// The operands of an expression, in evaluation order (`Select`: condition,
/// accepted, rejected).
pub(crate) fn operands(kind: &ExprKind) -> Vec<ExprId> {
    match kind {
        ExprKind::Literal(_) | ExprKind::Arg(_) | ExprKind::Param(_) | ExprKind::Load(_) => {
            Vec::new()
        }
        ExprKind::Unary(_, a)
        | ExprKind::Splat(a)
        | ExprKind::Extract(a, _)
        | ExprKind::Swizzle(a, _)
        | ExprKind::Convert(a) => vec![*a],
        ExprKind::Binary(_, a, b) => vec![*a, *b],
        ExprKind::Select {
            cond,
            accept,
            reject,
        } => vec![*cond, *accept, *reject],
        ExprKind::Compose(parts) | ExprKind::Builtin(_, parts) => parts.clone(),
    }
}

/// `kind` with every operand replaced by `map(operand)`; the first error
/// `map` returns stops the rewrite.
pub(crate) fn try_map_operands<E>(
    kind: &ExprKind,
    mut map: impl FnMut(ExprId) -> Result<ExprId, E>,
) -> Result<ExprKind, E> {
    Ok(match kind {
        ExprKind::Literal(_) | ExprKind::Arg(_) | ExprKind::Param(_) | ExprKind::Load(_) => {
            kind.clone()
        }
        ExprKind::Unary(op, a) => ExprKind::Unary(*op, map(*a)?),
        ExprKind::Splat(a) => ExprKind::Splat(map(*a)?),
        ExprKind::Extract(a, k) => ExprKind::Extract(map(*a)?, *k),
        ExprKind::Swizzle(a, idx) => ExprKind::Swizzle(map(*a)?, idx.clone()),
        ExprKind::Convert(a) => ExprKind::Convert(map(*a)?),
        ExprKind::Binary(op, a, b) => ExprKind::Binary(*op, map(*a)?, map(*b)?),
        ExprKind::Select {
            cond,
            accept,
            reject,
        } => ExprKind::Select {
            cond: map(*cond)?,
            accept: map(*accept)?,
            reject: map(*reject)?,
        },
        ExprKind::Compose(parts) => {
            ExprKind::Compose(parts.iter().map(|&p| map(p)).collect::<Result<_, E>>()?)
        }
        ExprKind::Builtin(b, parts) => {
            ExprKind::Builtin(*b, parts.iter().map(|&p| map(p)).collect::<Result<_, E>>()?)
        }
    })
}
