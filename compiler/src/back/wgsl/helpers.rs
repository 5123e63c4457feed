//! Helper functions for the operations whose exact semantics take many
//! expressions (polynomial trigonometry, logarithms and hyperbolic
//! functions, C `pow`, floored integer division,
//! saturating `int()`): one naga function per operation and operand width,
//! made only when the program uses it, so the output stays readable
//! (`wrinkle_sin(x)` instead of forty inlined expressions per call).

use std::collections::BTreeMap;

use naga::{FunctionArgument, Handle, Statement};

use super::WgslError;
use super::builder::{Expr, FnBuilder, Types};
use crate::ir::{self, BinaryOp, Builtin, ExprKind, Type};

/// An operation with a helper function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(super) enum Helper {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Pow,
    Log,
    Log2,
    Sinh,
    Tanh,
    IntDiv,
    IntMod,
    FloatToInt,
}

impl Helper {
    const ALL: [Helper; 15] = [
        Helper::Sin,
        Helper::Cos,
        Helper::Tan,
        Helper::Asin,
        Helper::Acos,
        Helper::Atan,
        Helper::Atan2,
        Helper::Pow,
        Helper::Log,
        Helper::Log2,
        Helper::Sinh,
        Helper::Tanh,
        Helper::IntDiv,
        Helper::IntMod,
        Helper::FloatToInt,
    ];

    fn base_name(self) -> &'static str {
        match self {
            Helper::Sin => "sin",
            Helper::Cos => "cos",
            Helper::Tan => "tan",
            Helper::Asin => "asin",
            Helper::Acos => "acos",
            Helper::Atan => "atan",
            Helper::Atan2 => "atan2",
            Helper::Pow => "pow",
            Helper::Log => "log",
            Helper::Log2 => "log_two",
            Helper::Sinh => "sinh",
            Helper::Tanh => "tanh",
            Helper::IntDiv => "div",
            Helper::IntMod => "mod",
            Helper::FloatToInt => "to_int",
        }
    }

    fn arity(self) -> usize {
        match self {
            Helper::Atan2 | Helper::Pow | Helper::IntDiv | Helper::IntMod => 2,
            _ => 1,
        }
    }

    /// The helper a builtin uses at an operand type, if any.
    pub fn of_builtin(builtin: Builtin) -> Option<Helper> {
        Some(match builtin {
            Builtin::Sin => Helper::Sin,
            Builtin::Cos => Helper::Cos,
            Builtin::Tan => Helper::Tan,
            Builtin::Asin => Helper::Asin,
            Builtin::Acos => Helper::Acos,
            Builtin::Atan => Helper::Atan,
            Builtin::Atan2 => Helper::Atan2,
            Builtin::Pow => Helper::Pow,
            Builtin::Log => Helper::Log,
            Builtin::Log2 => Helper::Log2,
            Builtin::Sinh => Helper::Sinh,
            Builtin::Tanh => Helper::Tanh,
            _ => return None,
        })
    }

    /// `{prefix}wrinkle_NAME` for scalars, `{prefix}wrinkle_vecN_NAME` for
    /// vectors (no trailing digit, which naga's namer would suffix with `_`).
    pub fn name(self, width: usize, prefix: &str) -> String {
        match width {
            1 => format!("{prefix}wrinkle_{}", self.base_name()),
            n => format!("{prefix}wrinkle_vec{n}_{}", self.base_name()),
        }
    }

    /// Every helper name, for the names locals must not take.
    pub fn all_names(prefix: &str) -> Vec<String> {
        Helper::ALL
            .iter()
            .flat_map(|h| (1..=4).map(move |width| h.name(width, prefix)))
            .collect()
    }
}

/// The helpers a module's functions use, with their operand widths.
pub(super) fn needed(module: &ir::Module) -> Vec<(Helper, usize)> {
    let mut needed = std::collections::BTreeSet::new();
    for function in module.functions() {
        for expr in &function.exprs {
            let first = |args: &[ir::ExprId]| args.first().map(|&a| function.ty(a));
            match &expr.kind {
                ExprKind::Builtin(builtin, args) => {
                    if let (Some(helper), Some(ty)) = (Helper::of_builtin(*builtin), first(args)) {
                        needed.insert((helper, ty.width()));
                    }
                }
                ExprKind::Binary(BinaryOp::Div, left, _) if function.ty(*left) == Type::Int => {
                    needed.insert((Helper::IntDiv, 1));
                }
                ExprKind::Binary(BinaryOp::Mod, left, _) if function.ty(*left) == Type::Int => {
                    needed.insert((Helper::IntMod, 1));
                }
                ExprKind::Convert(operand)
                    if expr.ty == Type::Int && function.ty(*operand) == Type::Float =>
                {
                    needed.insert((Helper::FloatToInt, 1));
                }
                _ => {}
            }
        }
    }
    needed.into_iter().collect()
}

/// Builds the helper function for `helper` at `width`.
pub(super) fn build(
    types: &Types,
    helper: Helper,
    width: usize,
    prefix: &str,
) -> Result<naga::Function, WgslError> {
    let float_ty = ir::Type::float_of_width(width)
        .map(|ty| types.of(ty))
        .ok_or_else(|| WgslError::Internal {
            message: format!("helper at width {width}"),
        })?;
    let (operand_ty, result_ty) = match helper {
        Helper::IntDiv | Helper::IntMod => (types.i32, types.i32),
        Helper::FloatToInt => (types.f32, types.i32),
        _ => (float_ty, float_ty),
    };
    let names = ["x", "y"];
    let arguments = names
        .iter()
        .take(helper.arity())
        .map(|name| FunctionArgument {
            name: Some((*name).into()),
            ty: operand_ty,
            binding: None,
        })
        .collect();
    let mut b = FnBuilder::new(
        types,
        helper.name(width, prefix),
        arguments,
        Some(result_ty),
    );
    let x = b.append(naga::Expression::FunctionArgument(0));
    let y = if helper.arity() == 2 {
        b.append(naga::Expression::FunctionArgument(1))
    } else {
        x
    };
    let result: Expr = match helper {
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
    };
    b.statement(Statement::Return {
        value: Some(result),
    });
    b.finish()
}

/// The helpers of a module, by operation and width.
pub(super) type HelperMap = BTreeMap<(Helper, usize), Handle<naga::Function>>;
