//! Builtin signatures and the overload cost model shared with user functions.
//!
//! Each builtin expands to concrete signatures. An argument matches a
//! parameter exactly (cost 0), as an int constant where a float is expected
//! (cost 1), or — for componentwise builtins only — as a float (cost 1) or an
//! int constant (cost 2) splatted to a vector parameter. The cheapest
//! candidate wins, so `abs(-3)` picks the exact int overload.

use crate::ir::{BinaryOp, Builtin, Type};

/// What a resolved call does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Callee {
    Builtin(Builtin),
    /// `mod(a, b)`, the function form of `%`.
    Op(BinaryOp),
    User(usize),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sig {
    pub callee: Callee,
    pub params: Vec<Type>,
    pub ret: Type,
    /// A float argument may stand for a vector parameter (componentwise builtins).
    pub splat: bool,
}

/// An argument as overload resolution sees it.
#[derive(Clone, Copy, Debug)]
pub struct ArgInfo {
    pub ty: Type,
    /// Set when the argument is a constant expression of int literals.
    pub int_const: bool,
}

const FLOATS: [Type; 4] = [Type::Float, Type::Vec2, Type::Vec3, Type::Vec4];

fn componentwise(callee: Callee, arity: usize, with_int: bool) -> Vec<Sig> {
    let mut types: Vec<Type> = FLOATS.to_vec();
    if with_int {
        types.push(Type::Int);
    }
    types
        .into_iter()
        .map(|t| Sig {
            callee,
            params: vec![t; arity],
            ret: t,
            splat: t.is_vector(),
        })
        .collect()
}

fn fixed(callee: Callee, params: &[Type], ret: Type) -> Sig {
    Sig {
        callee,
        params: params.to_vec(),
        ret,
        splat: false,
    }
}

/// The builtin signatures for `name`, or `None` when it is no builtin.
pub fn builtin_sigs(name: &str) -> Option<Vec<Sig>> {
    use Builtin as B;
    if name == "mod" {
        return Some(componentwise(Callee::Op(BinaryOp::Mod), 2, true));
    }
    let b = Builtin::ALL.iter().copied().find(|b| b.name() == name)?;
    let c = Callee::Builtin(b);
    let sigs = match b {
        B::Abs | B::Sign => componentwise(c, 1, true),
        B::Min | B::Max => componentwise(c, 2, true),
        B::Clamp => componentwise(c, 3, true),
        B::Mix | B::Smoothstep | B::Fma => componentwise(c, 3, false),
        B::Step | B::Pow | B::Atan2 => componentwise(c, 2, false),
        B::Dot => FLOATS
            .iter()
            .map(|&t| fixed(c, &[t, t], Type::Float))
            .collect(),
        B::Length => FLOATS
            .iter()
            .map(|&t| fixed(c, &[t], Type::Float))
            .collect(),
        B::Distance => FLOATS
            .iter()
            .map(|&t| fixed(c, &[t, t], Type::Float))
            .collect(),
        B::Normalize => FLOATS.iter().map(|&t| fixed(c, &[t], t)).collect(),
        B::Cross => vec![fixed(c, &[Type::Vec3, Type::Vec3], Type::Vec3)],
        B::Hash | B::Hash2 | B::Hash3 => {
            let ret = match b {
                B::Hash => Type::Float,
                B::Hash2 => Type::Vec2,
                _ => Type::Vec3,
            };
            [Type::Float, Type::Vec2, Type::Vec3]
                .iter()
                .map(|&t| fixed(c, &[t], ret))
                .collect()
        }
        _ => componentwise(c, 1, false),
    };
    Some(sigs)
}

/// The cost of passing `arg` for a parameter of type `param`, or `None`.
pub fn arg_cost(arg: ArgInfo, param: Type, splat: bool) -> Option<u32> {
    let splat_float = splat && param.is_vector() && arg.ty == Type::Float;
    if arg.ty == param {
        Some(0)
    } else if (param == Type::Float && arg.int_const) || splat_float {
        Some(1)
    } else if splat && param.is_vector() && arg.int_const {
        Some(2)
    } else {
        None
    }
}

/// The cost of a whole call against one signature.
pub fn sig_cost(args: &[ArgInfo], sig: &Sig) -> Option<u32> {
    if args.len() != sig.params.len() {
        return None;
    }
    let mut total = 0;
    for (a, &p) in args.iter().zip(&sig.params) {
        total += arg_cost(*a, p, sig.splat)?;
    }
    Some(total)
}

/// A human-readable signature, `clamp(vec3, vec3, vec3) -> vec3`.
pub fn describe(name: &str, sig: &Sig) -> String {
    let params: Vec<&str> = sig.params.iter().map(|t| t.name()).collect();
    format!("{name}({}) -> {}", params.join(", "), sig.ret)
}

/// Every builtin function name (for "did you mean" hints).
pub fn builtin_names() -> impl Iterator<Item = &'static str> {
    Builtin::ALL
        .iter()
        .map(|b| b.name())
        .chain(["mod", "float", "int", "vec2", "vec3", "vec4"])
}
