//! Textual form of the IR (`wrinkle check --emit ir`, snapshot tests).
//!
//! The IR is an arena of expressions plus a statement tree; dumping it with
//! `{:?}` is unreadable and changes whenever a field is added. This printer
//! gives one stable line per statement, so snapshots show real changes and a
//! human can follow what lowering and autodiff produced:
//!
//! ```text
//! param freq: float = 40.0 in 1.0..200.0
//!
//! fn height(u: float, v: float) -> float {
//!   local l0 acc: float
//!   %0: float = arg 0  // u
//!   %1: vec2 = compose %0, %0
//!   %2: float = length %1  // d
//!   store l0, %2
//!   if %3 {
//!     ...
//!   } else {
//!     ...
//!   }
//!   for l1 in %4..%5 {
//!     ...
//!   }
//!   return %2
//! }
//! ```
//!
//! Floats are written with `{:?}` so they round-trip exactly. A trailing
//! comment shows the `let` name of a value (or, for an unnamed `arg`/`param`,
//! the argument's or param's name). Malformed IR prints too (out-of-range ids
//! show as `<invalid>`) so the printer can be used on what the verifier
//! rejects. Nesting is walked with an explicit stack, never recursion.

use std::fmt::Write;

use super::{
    BinaryOp, ConstValue, Expr, ExprKind, Function, Literal, Module, Param, Stmt, UnaryOp,
};

/// The printer's name for a binary operator (also used in error messages).
pub fn binary_op_name(op: BinaryOp) -> &'static str {
    match op {
        BinaryOp::Add => "add",
        BinaryOp::Sub => "sub",
        BinaryOp::Mul => "mul",
        BinaryOp::Div => "div",
        BinaryOp::Mod => "mod",
        BinaryOp::Eq => "eq",
        BinaryOp::Ne => "ne",
        BinaryOp::Lt => "lt",
        BinaryOp::Le => "le",
        BinaryOp::Gt => "gt",
        BinaryOp::Ge => "ge",
        BinaryOp::And => "and",
        BinaryOp::Or => "or",
    }
}

/// The printer's name for a unary operator.
pub fn unary_op_name(op: UnaryOp) -> &'static str {
    match op {
        UnaryOp::Neg => "neg",
        UnaryOp::Not => "not",
    }
}

/// The module: its params, then each entry point, separated by blank lines.
pub fn print_module(m: &Module) -> String {
    let mut out = String::new();
    for param in &m.params {
        write_param(&mut out, param);
    }
    for (k, f) in m.functions().enumerate() {
        if k > 0 || !m.params.is_empty() {
            out.push('\n');
        }
        write_function(&mut out, f, Some(&m.params));
    }
    out
}

/// One function on its own (param reads print by index only).
pub fn print_function(f: &Function) -> String {
    let mut out = String::new();
    write_function(&mut out, f, None);
    out
}

/// A constant in source-like syntax: `1.5`, `7`, `true`, `vec3(0.1, 0.2, 0.3)`.
pub fn const_value_text(value: &ConstValue) -> String {
    match value {
        ConstValue::Bool(b) => b.to_string(),
        ConstValue::Int(i) => i.to_string(),
        ConstValue::Float(c) => match c.as_slice() {
            [x] => format!("{x:?}"),
            _ => {
                let parts: Vec<String> = c.iter().map(|x| format!("{x:?}")).collect();
                format!("vec{}({})", c.len(), parts.join(", "))
            }
        },
    }
}

fn write_param(out: &mut String, p: &Param) {
    let _ = write!(
        out,
        "param {}: {} = {}",
        p.name,
        p.ty,
        const_value_text(&p.default)
    );
    if let Some((lo, hi)) = p.range {
        let _ = write!(out, " in {lo:?}..{hi:?}");
    }
    out.push('\n');
}

enum Work<'f> {
    Stmts(&'f [Stmt], usize),
    Line(&'static str, usize),
}

fn indent(out: &mut String, depth: usize) {
    for _ in 0..depth {
        out.push_str("  ");
    }
}

fn write_function(out: &mut String, f: &Function, params: Option<&[Param]>) {
    let args: Vec<String> = f.args.iter().map(|(n, t)| format!("{n}: {t}")).collect();
    let _ = writeln!(out, "fn {}({}) -> {} {{", f.name, args.join(", "), f.ret_ty);
    for (k, local) in f.locals.iter().enumerate() {
        let _ = writeln!(out, "  local l{k} {}: {}", local.name, local.ty);
    }
    let mut work = vec![Work::Stmts(&f.body, 1)];
    while let Some(item) = work.pop() {
        match item {
            Work::Line(text, depth) => {
                indent(out, depth);
                out.push_str(text);
                out.push('\n');
            }
            Work::Stmts(stmts, depth) => {
                let Some((stmt, rest)) = stmts.split_first() else {
                    continue;
                };
                work.push(Work::Stmts(rest, depth));
                indent(out, depth);
                match stmt {
                    Stmt::Eval(id) => match f.expr(*id) {
                        Some(expr) => write_expr(out, f, params, id.0, expr),
                        None => {
                            let _ = write!(out, "%{}: <invalid>", id.0);
                        }
                    },
                    Stmt::Store { local, value } => {
                        let _ = write!(out, "store l{}, %{}", local.0, value.0);
                    }
                    Stmt::If {
                        cond,
                        accept,
                        reject,
                        ..
                    } => {
                        let _ = write!(out, "if %{} {{", cond.0);
                        work.push(Work::Line("}", depth));
                        if !reject.is_empty() {
                            work.push(Work::Stmts(reject, depth + 1));
                            work.push(Work::Line("} else {", depth));
                        }
                        work.push(Work::Stmts(accept, depth + 1));
                    }
                    Stmt::Loop {
                        counter,
                        start,
                        end,
                        body,
                        ..
                    } => {
                        let _ = write!(out, "for l{} in %{}..%{} {{", counter.0, start.0, end.0);
                        work.push(Work::Line("}", depth));
                        work.push(Work::Stmts(body, depth + 1));
                    }
                }
                out.push('\n');
            }
        }
    }
    let _ = writeln!(out, "  return %{}", f.result.0);
    out.push_str("}\n");
}

fn write_expr(out: &mut String, f: &Function, params: Option<&[Param]>, id: u32, expr: &Expr) {
    let _ = write!(out, "%{id}: {} = ", expr.ty);
    let mut comment = expr.name.clone();
    match &expr.kind {
        ExprKind::Literal(l) => match l {
            Literal::Bool(b) => {
                let _ = write!(out, "{b}");
            }
            Literal::Int(i) => {
                let _ = write!(out, "{i}");
            }
            Literal::Float(x) => {
                let _ = write!(out, "{x:?}");
            }
        },
        ExprKind::Arg(n) => {
            let _ = write!(out, "arg {n}");
            if comment.is_none() {
                comment = f.args.get(*n as usize).map(|(name, _)| name.clone());
            }
        }
        ExprKind::Param(n) => {
            let _ = write!(out, "param {n}");
            if comment.is_none() {
                comment = params
                    .and_then(|ps| ps.get(*n as usize))
                    .map(|p| p.name.clone());
            }
        }
        ExprKind::Load(local) => {
            let _ = write!(out, "load l{}", local.0);
        }
        ExprKind::Unary(op, x) => {
            let _ = write!(out, "{} %{}", unary_op_name(*op), x.0);
        }
        ExprKind::Binary(op, a, b) => {
            let _ = write!(out, "{} %{}, %{}", binary_op_name(*op), a.0, b.0);
        }
        ExprKind::Select {
            cond,
            accept,
            reject,
        } => {
            let _ = write!(out, "select %{}, %{}, %{}", cond.0, accept.0, reject.0);
        }
        ExprKind::Splat(x) => {
            let _ = write!(out, "splat %{}", x.0);
        }
        ExprKind::Compose(parts) => {
            out.push_str("compose");
            write_operands(out, parts.iter().map(|p| p.0));
        }
        ExprKind::Extract(v, index) => {
            let _ = write!(out, "extract %{}.{}", v.0, component_letter(*index));
        }
        ExprKind::Swizzle(v, indices) => {
            let _ = write!(out, "swizzle %{}.", v.0);
            for index in indices {
                out.push(component_letter(*index));
            }
        }
        ExprKind::Convert(x) => {
            let _ = write!(out, "convert %{}", x.0);
        }
        ExprKind::Builtin(b, operands) => {
            out.push_str(b.name());
            write_operands(out, operands.iter().map(|p| p.0));
        }
    }
    if let Some(name) = comment {
        let _ = write!(out, "  // {name}");
    }
}

fn write_operands(out: &mut String, ids: impl Iterator<Item = u32>) {
    for (k, id) in ids.enumerate() {
        out.push_str(if k == 0 { " %" } else { ", %" });
        let _ = write!(out, "{id}");
    }
}

/// `x y z w` for 0..4; a malformed index prints as `?`.
fn component_letter(index: u8) -> char {
    match index {
        0 => 'x',
        1 => 'y',
        2 => 'z',
        3 => 'w',
        _ => '?',
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

    use super::*;
    use crate::ir::build::FnBuilder;
    use crate::ir::{Builtin, ExprId, Span, Type};

    fn sample() -> Function {
        let mut fb = FnBuilder::entry("height", Type::Float);
        let acc = fb.local("acc", Type::Float);
        let i = fb.local("i", Type::Int);
        let u = fb.arg(0);
        let v = fb.arg(1);
        fb.named(v, "vv");
        let amp = fb.push(ExprKind::Param(1), Type::Vec3);
        let p = fb.compose(&[u, v]);
        let d = fb.builtin(Builtin::Length, &[p], Type::Float);
        fb.named(d, "d");
        let tenth = fb.float(0.1);
        let tiny = fb.float(-1e-8);
        let big = fb.float(f32::MAX);
        let c = fb.binary(BinaryOp::Gt, d, tenth);
        fb.if_else(
            c,
            |fb| {
                let n = fb.unary(UnaryOp::Neg, d);
                fb.store(acc, n);
            },
            |_| {},
        );
        let zero = fb.int(0);
        let three = fb.int(3);
        fb.for_loop(i, zero, three, |fb| {
            let t = fb.boolean(false);
            fb.if_else(t, |fb| fb.store(acc, tiny), |fb| fb.store(acc, big));
        });
        let x = fb.push(ExprKind::Extract(amp, 2), Type::Float);
        let zyx = fb.push(ExprKind::Swizzle(amp, vec![2, 1, 0, 0]), Type::Vec4);
        let s = fb.push(ExprKind::Splat(x), Type::Vec4);
        let sum = fb.binary(BinaryOp::Add, zyx, s);
        let w = fb.push(ExprKind::Extract(sum, 3), Type::Float);
        let ci = fb.push(ExprKind::Convert(w), Type::Int);
        let cf = fb.push(ExprKind::Convert(ci), Type::Float);
        let a = fb.load(acc);
        let r = fb.push(
            ExprKind::Select {
                cond: c,
                accept: a,
                reject: cf,
            },
            Type::Float,
        );
        fb.finish(r)
    }

    const SAMPLE: &str = "\
fn height(u: float, v: float) -> float {
  local l0 acc: float
  local l1 i: int
  %0: float = arg 0  // u
  %1: float = arg 1  // vv
  %2: vec3 = param 1
  %3: vec2 = compose %0, %1
  %4: float = length %3  // d
  %5: float = 0.1
  %6: float = -1e-8
  %7: float = 3.4028235e38
  %8: bool = gt %4, %5
  if %8 {
    %9: float = neg %4
    store l0, %9
  }
  %10: int = 0
  %11: int = 3
  for l1 in %10..%11 {
    %12: bool = false
    if %12 {
      store l0, %6
    } else {
      store l0, %7
    }
  }
  %13: float = extract %2.z
  %14: vec4 = swizzle %2.zyxx
  %15: vec4 = splat %13
  %16: vec4 = add %14, %15
  %17: float = extract %16.w
  %18: int = convert %17
  %19: float = convert %18
  %20: float = load l0
  %21: float = select %8, %20, %19
  return %21
}
";

    #[test]
    fn function_text_is_stable() {
        assert_eq!(print_function(&sample()), SAMPLE);
    }

    #[test]
    fn module_text_names_params() {
        let param = |name: &str, ty, default, range| Param {
            name: name.into(),
            ty,
            default,
            range,
            span: Span::default(),
        };
        let grad = {
            let mut fb = FnBuilder::entry("height_grad", Type::Vec3);
            let u = fb.arg(0);
            let r = fb.push(ExprKind::Splat(u), Type::Vec3);
            fb.finish(r)
        };
        let m = Module {
            params: vec![
                param("octaves", Type::Int, ConstValue::Int(4), None),
                param(
                    "amp",
                    Type::Vec3,
                    ConstValue::Float(vec![0.5, 1.0, 1e-3]),
                    Some((0.0, 2.5)),
                ),
            ],
            height: sample(),
            height_grad: grad,
            albedo: None,
        };
        let text = print_module(&m);
        let expected_head = "\
param octaves: int = 4
param amp: vec3 = vec3(0.5, 1.0, 0.001) in 0.0..2.5

fn height(u: float, v: float) -> float {
";
        assert!(text.starts_with(expected_head), "{text}");
        // In a module, an unnamed param read is labelled with the param's name.
        assert!(text.contains("  %2: vec3 = param 1  // amp\n"), "{text}");
        assert!(text.ends_with(
            "\n\nfn height_grad(u: float, v: float) -> vec3 {\n  %0: float = arg 0  // u\n  \
             %1: vec3 = splat %0\n  return %1\n}\n"
        ));
    }

    #[test]
    fn float_literals_round_trip() {
        for x in [
            0.1f32,
            -1e-8,
            f32::MAX,
            f32::MIN_POSITIVE,
            1.0 / 3.0,
            16_777_217.0,
            -0.0,
        ] {
            let mut fb = FnBuilder::new("f", &[], Type::Float);
            let r = fb.float(x);
            let text = print_function(&fb.finish(r));
            let literal = text
                .lines()
                .find_map(|l| l.strip_prefix("  %0: float = "))
                .unwrap();
            let back: f32 = literal.parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{literal}");
        }
    }

    #[test]
    fn malformed_ir_prints_without_panicking() {
        let mut f = sample();
        f.body.push(Stmt::Eval(ExprId(500)));
        f.exprs.push(crate::ir::Expr {
            kind: ExprKind::Swizzle(ExprId(900), vec![7, 1]),
            ty: Type::Vec2,
            span: Span::default(),
            name: None,
        });
        f.body.push(Stmt::Eval(ExprId(22)));
        f.result = ExprId(1000);
        let text = print_function(&f);
        assert!(text.contains("  %500: <invalid>\n"), "{text}");
        assert!(text.contains("  %22: vec2 = swizzle %900.?y\n"), "{text}");
        assert!(text.contains("  return %1000\n"), "{text}");
    }

    #[test]
    fn deep_nesting_prints_iteratively() {
        let mut fb = FnBuilder::new("f", &[], Type::Bool);
        let t = fb.boolean(true);
        let mut body: Vec<Stmt> = vec![];
        for _ in 0..3000 {
            body = vec![Stmt::If {
                cond: t,
                accept: body,
                reject: vec![],
                span: Span::default(),
            }];
        }
        fb.stmt(body.remove(0));
        let f = fb.finish(t);
        let text = print_function(&f);
        assert_eq!(text.lines().filter(|l| l.trim() == "if %0 {").count(), 3000);
        assert_eq!(text.lines().filter(|l| l.trim() == "}").count(), 3001);
    }
}
