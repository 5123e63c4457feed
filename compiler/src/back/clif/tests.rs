//! Lowering tests without running code: hand-built IR must produce Cranelift
//! IR that passes Cranelift's verifier, the uniformity analysis must classify
//! values as documented, and bad IR must be a typed error.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use cranelift_codegen::ir::{Function as ClifFunction, UserFuncName};
use cranelift_codegen::isa::{self, CallConv, TargetFrontendConfig};
use cranelift_codegen::settings;
use cranelift_codegen::verify_function;

use super::uniform::Uniformity;
use super::{Features, kernel_signature, translate_function};
use crate::ir::build::FnBuilder;
use crate::ir::{
    BinaryOp, Builtin, ConstValue, ExprId, ExprKind, Function, Param, Span, Type, UnaryOp,
};

/// The frontend config of a 64-bit target compiled into cranelift-codegen
/// (the host architecture always is).
fn frontend() -> TargetFrontendConfig {
    let flags = settings::Flags::new(settings::builder());
    [
        "x86_64-unknown-linux-gnu",
        "aarch64-unknown-linux-gnu",
        "riscv64gc-unknown-linux-gnu",
    ]
    .iter()
    .find_map(|name| isa::lookup_by_name(name).ok()?.finish(flags.clone()).ok())
    .expect("a 64-bit Cranelift target")
    .frontend_config()
}

fn lower(
    function: &Function,
    params: &[Param],
    features: Features,
) -> Result<ClifFunction, super::ClifError> {
    let mut f = ClifFunction::with_name_signature(
        UserFuncName::default(),
        kernel_signature(CallConv::SystemV),
    );
    translate_function(function, params, features, frontend(), &mut f)?;
    Ok(f)
}

fn verify(f: &ClifFunction) {
    let flags = settings::Flags::new(settings::builder());
    if let Err(errors) = verify_function(f, &flags) {
        panic!("verifier: {errors}\n{}", f.display());
    }
}

fn float_param(name: &str) -> Param {
    Param {
        name: name.into(),
        ty: Type::Float,
        default: ConstValue::Float(vec![1.0]),
        range: None,
        span: Span::default(),
    }
}

/// `height = b(u, v, u*v)` for every builtin (geometry and hashes on vec3),
/// with and without FMA and fast trigonometry.
#[test]
fn every_builtin_lowers_to_valid_clif() {
    let all_on = Features {
        fma: true,
        fast_math: true,
        x86_truncate: cfg!(target_arch = "x86_64"),
    };
    let fast_math_only = Features {
        fast_math: true,
        ..Features::BASELINE
    };
    for features in [Features::BASELINE, all_on, fast_math_only] {
        for &b in Builtin::ALL {
            let mut f = FnBuilder::entry("height", Type::Float);
            let u = f.arg(0);
            let v = f.arg(1);
            let w = f.binary(BinaryOp::Mul, u, v);
            let vector = matches!(
                b,
                Builtin::Dot
                    | Builtin::Distance
                    | Builtin::Cross
                    | Builtin::Hash3
                    | Builtin::Normalize
            );
            let args: Vec<ExprId> = if vector {
                let a = f.compose(&[u, v, w]);
                let c = f.compose(&[w, u, v]);
                [a, c][..b.arity()].to_vec()
            } else {
                [u, v, w][..b.arity()].to_vec()
            };
            let ty = match b {
                Builtin::Cross | Builtin::Normalize | Builtin::Hash3 => Type::Vec3,
                Builtin::Hash2 => Type::Vec2,
                _ => Type::Float,
            };
            let call = f.builtin(b, &args, ty);
            let result = if ty == Type::Float {
                call
            } else {
                f.push(ExprKind::Extract(call, 1), Type::Float)
            };
            let function = f.finish(result);
            let lowered =
                lower(&function, &[], features).unwrap_or_else(|e| panic!("{}: {e}", b.name()));
            verify(&lowered);
        }
    }
}

/// Divergent and uniform ifs, per-lane and uniform loops, int division.
#[test]
fn control_flow_lowers_to_valid_clif() {
    let mut f = FnBuilder::entry("height", Type::Float);
    let acc = f.local("acc", Type::Float);
    let i = f.local("i", Type::Int);
    let u = f.arg(0);
    let p = f.push(ExprKind::Param(0), Type::Float);
    let zero = f.float(0.0);
    f.store(acc, zero);
    let divergent = f.binary(BinaryOp::Lt, u, zero);
    let uniform = f.binary(BinaryOp::Lt, p, zero);
    let start = f.push(ExprKind::Convert(u), Type::Int);
    let end = f.int(10);
    f.if_else(
        uniform,
        |f| {
            f.if_else(
                divergent,
                |f| {
                    f.for_loop(i, start, end, |f| {
                        let load = f.load(i);
                        let three = f.int(3);
                        let q = f.binary(BinaryOp::Div, load, three);
                        let qf = f.push(ExprKind::Convert(q), Type::Float);
                        f.store(acc, qf);
                    });
                },
                |f| f.store(acc, u),
            );
        },
        |_| {},
    );
    let r = f.load(acc);
    let function = f.finish(r);
    let uniformity = Uniformity::analyze(&function);
    assert!(uniformity.is_uniform(uniform));
    assert!(uniformity.is_uniform(end));
    assert!(!uniformity.is_uniform(divergent));
    assert!(!uniformity.is_uniform(start));
    // `acc` is stored under a divergent mask, so its load is not uniform.
    assert!(!uniformity.is_uniform(r));
    let lowered = lower(&function, &[float_param("p")], Features::BASELINE).unwrap();
    verify(&lowered);
}

/// A local only ever stored with uniform values under uniform control stays
/// uniform; one that a later store in a loop makes per-lane is demoted even
/// where it was read before that store.
#[test]
fn uniformity_is_a_fixed_point_over_loops() {
    let mut f = FnBuilder::entry("height", Type::Float);
    let x = f.local("x", Type::Float);
    let y = f.local("y", Type::Float);
    let i = f.local("i", Type::Int);
    let p = f.push(ExprKind::Param(0), Type::Float);
    f.store(x, p);
    f.store(y, p);
    let start = f.int(0);
    let end = f.int(4);
    let mut reads = (ExprId(0), ExprId(0));
    f.for_loop(i, start, end, |f| {
        let ly = f.load(y);
        let lx = f.load(x);
        let sx = f.binary(BinaryOp::Add, lx, p);
        f.store(x, sx);
        let u = f.arg(0);
        f.store(y, u);
        reads = (lx, ly);
    });
    let r = f.load(x);
    let function = f.finish(r);
    let uniformity = Uniformity::analyze(&function);
    assert!(uniformity.is_uniform(reads.0));
    assert!(uniformity.is_uniform(r));
    assert!(!uniformity.is_uniform(reads.1));
    verify(&lower(&function, &[float_param("p")], Features::BASELINE).unwrap());
}

#[test]
fn invalid_ir_is_an_error() {
    // The result was never evaluated.
    let mut f = FnBuilder::entry("height", Type::Float);
    let u = f.expr_only(ExprKind::Arg(0), Type::Float);
    let function = f.finish(u);
    assert!(lower(&function, &[], Features::BASELINE).is_err());
    // A param that does not exist.
    let mut f = FnBuilder::entry("height", Type::Float);
    let p = f.push(ExprKind::Param(3), Type::Float);
    let function = f.finish(p);
    assert!(lower(&function, &[float_param("p")], Features::BASELINE).is_err());
    // `!` on a float.
    let mut f = FnBuilder::entry("height", Type::Float);
    let u = f.arg(0);
    let n = f.push(ExprKind::Unary(UnaryOp::Not, u), Type::Float);
    let function = f.finish(n);
    assert!(lower(&function, &[], Features::BASELINE).is_err());
}

/// Instructions of the kernel for `function`, fast math with FMA.
fn fast_kernel_instructions(function: &Function) -> usize {
    let features = Features {
        fma: true,
        fast_math: true,
        ..Features::BASELINE
    };
    let f = lower(function, &[], features).unwrap();
    verify(&f);
    f.layout
        .blocks()
        .map(|b| f.layout.block_insts(b).count())
        .sum()
}

/// Instructions of the kernel for `height = sin(a) + cos(a)`, `a =
/// angle(u)`, fast math with FMA.
fn sine_instructions(angle: impl FnOnce(&mut FnBuilder, ExprId) -> ExprId) -> usize {
    let mut b = FnBuilder::entry("height", Type::Float);
    let u = b.u();
    let a = angle(&mut b, u);
    let s = b.call(Builtin::Sin, &[a]);
    let c = b.call(Builtin::Cos, &[a]);
    let sum = b.add(s, c);
    fast_kernel_instructions(&b.finish(sum))
}

#[test]
fn a_bounded_trig_argument_needs_no_wide_reduction() {
    // A gradient angle, 2π·fract(u): the cold arm holds no f64 reduction.
    let bounded = sine_instructions(|b, u| {
        let f = b.call(Builtin::Fract, &[u]);
        let tau = b.float(std::f32::consts::TAU);
        b.mul(tau, f)
    });
    // u itself may be huge: the kernel keeps the cold branch.
    let unbounded = sine_instructions(|_, u| u);
    // Just past the limit (2·65536·fract(u) ≤ 131072, but the check keeps a
    // factor 2 in hand): still branched.
    let at_limit = sine_instructions(|b, u| {
        let f = b.call(Builtin::Fract, &[u]);
        let k = b.float(131_072.0);
        b.mul(k, f)
    });
    // The f64 reduction is ~40 instructions (two f64x2 halves).
    assert!(
        bounded + 30 < unbounded,
        "{bounded} vs {unbounded} instructions"
    );
    // The same angle code plus the literal and fract: within a few.
    assert!(
        at_limit >= unbounded,
        "{at_limit} vs {unbounded} instructions"
    );
}

/// Instructions of the fast-math kernel returning the sum of `builtins` of u.
fn trig_instructions(builtins: &[Builtin]) -> usize {
    let mut b = FnBuilder::entry("height", Type::Float);
    let u = b.u();
    let mut sum = b.float(0.0);
    for &f in builtins {
        let y = b.call(f, &[u]);
        sum = b.add(sum, y);
    }
    fast_kernel_instructions(&b.finish(sum))
}

#[test]
fn tan_is_the_precise_kernel_in_the_fast_flavour_too() {
    // The fast flavour lowers tan exactly as the precise one does (the f64
    // quotient), and sin with cos of the same operand still share one fast
    // kernel beside it.
    let mut b = FnBuilder::entry("height", Type::Float);
    let u = b.u();
    let t = b.call(Builtin::Tan, &[u]);
    let tan_only = b.finish(t);
    let precise = lower(
        &tan_only,
        &[],
        Features {
            fma: true,
            ..Features::BASELINE
        },
    )
    .unwrap();
    let count = |f: &cranelift_codegen::ir::Function| -> usize {
        f.layout
            .blocks()
            .map(|b| f.layout.block_insts(b).count())
            .sum()
    };
    assert_eq!(fast_kernel_instructions(&tan_only), count(&precise));
    let tan = trig_instructions(&[Builtin::Tan]);
    let sin_cos = trig_instructions(&[Builtin::Sin, Builtin::Cos]);
    let all = trig_instructions(&[Builtin::Sin, Builtin::Tan, Builtin::Cos]);
    assert!(
        all <= tan + sin_cos + 4,
        "{all} vs {tan} + {sin_cos} instructions"
    );
}

/// Sequential loops each with a counter of their own: the counters are
/// defined just before their loop, so the SSA construction does not thread
/// every counter through every earlier loop's header (block parameters it
/// then removes, leaving aliases: N loops made N² values, and 20,000 loops
/// asked for 26 GB).
#[test]
fn sequential_loops_make_a_linear_number_of_ssa_values() {
    let count = |n: usize| {
        let body = "for i in 0..int(u * 3.0) { x += u; } ".repeat(n);
        let source =
            format!("fn height(u: float, v: float) -> float {{ var x = 0.0; {body} return x; }}");
        let compiled = crate::compile(&source, "loops.bump").unwrap();
        let features = Features {
            fma: false,
            fast_math: false,
            x86_truncate: false,
        };
        let f = lower(&compiled.module.height, &compiled.module.params, features).unwrap();
        verify(&f);
        f.dfg.num_values()
    };
    // Measured: 1,388 and 10,838 values; 3,838 and 170,438 without the fix.
    let (small, large) = (count(50), count(400));
    assert!(
        large <= 10 * small,
        "{small} SSA values for 50 loops, {large} for 400"
    );
}
