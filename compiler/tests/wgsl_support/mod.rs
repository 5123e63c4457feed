//! Shared helpers for the WGSL back-end tests: a small IR builder for
//! hand-written modules, a set of test programs with their closed forms,
//! and naga round-trip checks.
#![allow(
    dead_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

pub mod gpu;
pub mod programs;

use wrinkle_compiler::back::wgsl::{self, Options, Target};
use wrinkle_compiler::interp::{self, Value};
use wrinkle_compiler::ir::{
    BinaryOp, Block, Builtin, ConstValue, Expr, ExprId, ExprKind, Function, Literal, Local,
    LocalId, Module, Param, ParamValues, Span, Stmt, Type, UnaryOp,
};

/// Builds one flat IR function statement by statement.
pub struct FnBuilder {
    f: Function,
    /// Blocks being filled, innermost last.
    blocks: Vec<Block>,
    params: Vec<Type>,
}

impl FnBuilder {
    /// `fn name(u: float, v: float) -> ret_ty`, seeing `params` (their types).
    pub fn new(name: &str, ret_ty: Type, params: &[Param]) -> Self {
        FnBuilder {
            f: Function {
                name: name.into(),
                args: vec![("u".into(), Type::Float), ("v".into(), Type::Float)],
                locals: Vec::new(),
                exprs: Vec::new(),
                body: Vec::new(),
                result: ExprId(0),
                ret_ty,
                span: Span::default(),
            },
            blocks: vec![Vec::new()],
            params: params.iter().map(|p| p.ty).collect(),
        }
    }

    pub fn ty(&self, e: ExprId) -> Type {
        self.f.exprs[e.index()].ty
    }

    /// Pushes an expression and its `Eval`.
    pub fn push(&mut self, kind: ExprKind, ty: Type) -> ExprId {
        let id = ExprId(self.f.exprs.len() as u32);
        self.f.exprs.push(Expr {
            kind,
            ty,
            span: Span::default(),
            name: None,
        });
        self.blocks.last_mut().unwrap().push(Stmt::Eval(id));
        id
    }

    pub fn named(&mut self, e: ExprId, name: &str) -> ExprId {
        self.f.exprs[e.index()].name = Some(name.into());
        e
    }

    pub fn f(&mut self, x: f32) -> ExprId {
        self.push(ExprKind::Literal(Literal::Float(x)), Type::Float)
    }

    pub fn i(&mut self, x: i32) -> ExprId {
        self.push(ExprKind::Literal(Literal::Int(x)), Type::Int)
    }

    pub fn b(&mut self, x: bool) -> ExprId {
        self.push(ExprKind::Literal(Literal::Bool(x)), Type::Bool)
    }

    pub fn u(&mut self) -> ExprId {
        self.push(ExprKind::Arg(0), Type::Float)
    }

    pub fn v(&mut self) -> ExprId {
        self.push(ExprKind::Arg(1), Type::Float)
    }

    pub fn param(&mut self, index: u32) -> ExprId {
        let ty = self.params[index as usize];
        self.push(ExprKind::Param(index), ty)
    }

    pub fn bin(&mut self, op: BinaryOp, a: ExprId, b: ExprId) -> ExprId {
        let ty = if op.is_comparison() {
            Type::Bool
        } else {
            self.ty(a)
        };
        self.push(ExprKind::Binary(op, a, b), ty)
    }

    pub fn add(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.bin(BinaryOp::Add, a, b)
    }

    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.bin(BinaryOp::Sub, a, b)
    }

    pub fn mul(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.bin(BinaryOp::Mul, a, b)
    }

    pub fn neg(&mut self, a: ExprId) -> ExprId {
        let ty = self.ty(a);
        self.push(ExprKind::Unary(UnaryOp::Neg, a), ty)
    }

    pub fn not(&mut self, a: ExprId) -> ExprId {
        self.push(ExprKind::Unary(UnaryOp::Not, a), Type::Bool)
    }

    pub fn call(&mut self, builtin: Builtin, args: &[ExprId]) -> ExprId {
        let ty = match builtin {
            Builtin::Dot | Builtin::Length | Builtin::Distance | Builtin::Hash => Type::Float,
            Builtin::Hash2 => Type::Vec2,
            Builtin::Hash3 => Type::Vec3,
            Builtin::Step => self.ty(args[1]),
            _ => self.ty(args[0]),
        };
        self.push(ExprKind::Builtin(builtin, args.to_vec()), ty)
    }

    pub fn select(&mut self, cond: ExprId, accept: ExprId, reject: ExprId) -> ExprId {
        let ty = self.ty(accept);
        self.push(
            ExprKind::Select {
                cond,
                accept,
                reject,
            },
            ty,
        )
    }

    pub fn splat(&mut self, x: ExprId, ty: Type) -> ExprId {
        self.push(ExprKind::Splat(x), ty)
    }

    pub fn compose(&mut self, components: &[ExprId]) -> ExprId {
        let ty = Type::float_of_width(components.len()).unwrap();
        self.push(ExprKind::Compose(components.to_vec()), ty)
    }

    pub fn extract(&mut self, v: ExprId, k: u8) -> ExprId {
        self.push(ExprKind::Extract(v, k), Type::Float)
    }

    pub fn swizzle(&mut self, v: ExprId, components: &[u8]) -> ExprId {
        let ty = Type::float_of_width(components.len()).unwrap();
        self.push(ExprKind::Swizzle(v, components.to_vec()), ty)
    }

    pub fn convert(&mut self, x: ExprId, to: Type) -> ExprId {
        self.push(ExprKind::Convert(x), to)
    }

    pub fn local(&mut self, name: &str, ty: Type) -> LocalId {
        let id = LocalId(self.f.locals.len() as u32);
        self.f.locals.push(Local {
            name: name.into(),
            ty,
            span: Span::default(),
        });
        id
    }

    pub fn load(&mut self, local: LocalId) -> ExprId {
        let ty = self.f.locals[local.index()].ty;
        self.push(ExprKind::Load(local), ty)
    }

    pub fn store(&mut self, local: LocalId, value: ExprId) {
        self.blocks
            .last_mut()
            .unwrap()
            .push(Stmt::Store { local, value });
    }

    pub fn if_(
        &mut self,
        cond: ExprId,
        accept: impl FnOnce(&mut Self),
        reject: impl FnOnce(&mut Self),
    ) {
        self.blocks.push(Vec::new());
        accept(self);
        let accept = self.blocks.pop().unwrap();
        self.blocks.push(Vec::new());
        reject(self);
        let reject = self.blocks.pop().unwrap();
        self.blocks.last_mut().unwrap().push(Stmt::If {
            cond,
            accept,
            reject,
            span: Span::default(),
        });
    }

    /// `for counter in start..end { body(counter) }`.
    pub fn for_(
        &mut self,
        name: &str,
        start: ExprId,
        end: ExprId,
        body: impl FnOnce(&mut Self, LocalId),
    ) {
        let counter = self.local(name, Type::Int);
        self.blocks.push(Vec::new());
        body(self, counter);
        let body = self.blocks.pop().unwrap();
        self.blocks.last_mut().unwrap().push(Stmt::Loop {
            counter,
            start,
            end,
            body,
            span: Span::default(),
        });
    }

    pub fn finish(mut self, result: ExprId) -> Function {
        assert_eq!(self.blocks.len(), 1);
        self.f.body = self.blocks.pop().unwrap();
        self.f.result = result;
        assert_eq!(self.ty(result), self.f.ret_ty);
        self.f
    }
}

pub fn param(name: &str, default: ConstValue) -> Param {
    Param {
        name: name.into(),
        ty: default.ty(),
        default,
        range: None,
        span: Span::default(),
    }
}

/// Validates, writes every target, re-parses the WGSL and the SPIR-V with
/// naga and validates them again. Returns the WGSL text.
pub fn check_all_targets(module: &Module, opts: &Options) -> String {
    let naga_module = wgsl::to_naga(module, opts).unwrap();
    wgsl::validate(&naga_module).unwrap();
    let mut wgsl_text = String::new();
    for target in Target::ALL {
        let bytes = wgsl::write(module, target, opts).unwrap_or_else(|e| panic!("{target}: {e}"));
        assert!(!bytes.is_empty(), "{target} output is empty");
        // For reading the output: WRINKLE_DUMP_DIR=/tmp/x cargo test …
        if let Ok(dir) = std::env::var("WRINKLE_DUMP_DIR") {
            let name = format!(
                "{}{}.{}",
                opts.prefix,
                module.height.exprs.len(),
                target.name()
            );
            std::fs::write(std::path::Path::new(&dir).join(name), &bytes).unwrap();
        }
        match target {
            Target::Spv => {
                assert_eq!(bytes.len() % 4, 0);
                assert_eq!(&bytes[..4], &0x0723_0203u32.to_le_bytes(), "SPIR-V magic");
                let reparsed = naga::front::spv::parse_u8_slice(&bytes, &Default::default())
                    .unwrap_or_else(|e| panic!("spv-in: {e}"));
                wgsl::validate(&reparsed).unwrap_or_else(|e| panic!("spv round trip: {e}"));
                assert_eq!(
                    reparsed.entry_points.len(),
                    1,
                    "SPIR-V carries the bake kernel"
                );
            }
            _ => {
                let text = String::from_utf8(bytes).expect("text target is UTF-8");
                assert!(
                    text.starts_with("// Generated by wrinkle"),
                    "{target} header"
                );
                if target == Target::Wgsl {
                    wgsl_text = text;
                }
            }
        }
    }
    let reparsed = naga::front::wgsl::parse_str(&wgsl_text).unwrap_or_else(|e| {
        panic!(
            "WGSL re-parse: {}\n{wgsl_text}",
            e.emit_to_string(&wgsl_text)
        )
    });
    wgsl::validate(&reparsed).unwrap_or_else(|e| panic!("WGSL round trip: {e}\n{wgsl_text}"));
    wgsl_text
}

/// The interpreter's value of `function` at (u, v), as floats.
pub fn interpret(function: &Function, params: &ParamValues, u: f32, v: f32) -> Vec<f32> {
    let value = interp::eval(function, params, &[Value::Float(u), Value::Float(v)])
        .unwrap_or_else(|e| panic!("interpreter failed on `{}`: {e:?}", function.name));
    value.components().to_vec()
}

/// height, height_grad xyz, albedo xyz from the interpreter.
pub fn interpret_all(module: &Module, params: &ParamValues, u: f32, v: f32) -> [f32; 7] {
    let mut out = interpret(&module.height, params, u, v);
    out.extend(interpret(&module.height_grad, params, u, v));
    match &module.albedo {
        Some(albedo) => out.extend(interpret(albedo, params, u, v)),
        None => out.extend([0.0; 3]),
    }
    out.try_into().unwrap()
}
