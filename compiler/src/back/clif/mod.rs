//! Cranelift back end: lowers one flat [`ir::Function`] to a SIMD kernel.
//!
//! The kernel has the C signature
//! `fn(n: i64, u: *const f32, v: *const f32, params: *const u32, out: *const *mut f32)`
//! and evaluates the function at `n` points (`n` a multiple of 4), four per
//! `f32x4` iteration. `params` holds the words of [`ir::ParamValues::words`];
//! `out` points at `ret_ty.width()` output arrays (structure of arrays).
//!
//! Language values are structure-of-arrays too: a `vecN` is N `f32x4` SSA
//! values, an `int` an `i32x4`, a `bool` an `i32x4` lane mask (all ones or
//! zero). Control flow whose condition differs between lanes is predicated
//! (see `translate.rs`); transcendental functions are inline polynomials
//! (see `math.rs`), so the kernel never calls out, except that a kernel
//! past its inline-math budget calls the same polynomials as one helper
//! function per builtin (`outline.rs`).
//!
//! This module only builds Cranelift IR; compiling and running it is the
//! runtime's job (`wrinkle_runtime::jit`).

mod emit;
mod math;
mod outline;
mod range;
mod translate;
mod uniform;

use std::borrow::Cow;
use std::fmt;

use cranelift_codegen::ir::{self as clif, AbiParam, Signature, types};
use cranelift_codegen::isa::{CallConv, TargetFrontendConfig};

use crate::{ir, proc};

pub use outline::{MATH_INLINE_INSTRUCTIONS, MathHelper, MathHelpers, translate_helper};
pub use translate::FunctionTranslator;

/// Lanes processed per kernel iteration (the `n` passed to a kernel must be a
/// multiple of this).
pub const LANES: usize = 4;

/// Why a function could not be lowered (the IR broke a rule the verifier
/// checks, or used a construct this back end does not support).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ClifError {
    pub message: String,
}

impl ClifError {
    pub(crate) fn new(message: impl Into<String>) -> Self {
        ClifError {
            message: message.into(),
        }
    }
}

impl fmt::Display for ClifError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cranelift lowering: {}", self.message)
    }
}

impl std::error::Error for ClifError {}

/// Target capabilities the lowering depends on (read from the ISA flags by
/// the caller, so this crate stays independent of the host).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Features {
    /// Emit fused multiply-add for polynomial evaluation and `fma`. Only
    /// sound when the target has native vector FMA (x86: FMA and AVX);
    /// otherwise Cranelift would fall back to a per-lane libcall.
    pub fma: bool,
    /// Compute `sin`, `cos` and `exp` with f32 polynomials (≤ 1.6 ulp, about
    /// 5× faster) instead of f64 kernels rounded once (≤ 0.5 ulp,
    /// bit-identical to glibc's in ~99.9% of cases). Chaotic shaders
    /// (stacked domain warps) amplify the difference, so the precise kernels
    /// are the default and the renderer opts in to the fast ones.
    pub fast_math: bool,
    /// The target is x86, whose `cvttps2dq` is the lattice hash's
    /// float-to-cell conversion in one instruction
    /// ([`crate::numeric::lattice_coord`]).
    pub x86_truncate: bool,
}

impl Features {
    /// The conservative baseline: no FMA, precise trigonometry.
    pub const BASELINE: Features = Features {
        fma: false,
        fast_math: false,
        x86_truncate: false,
    };
}

/// The kernel signature for `call_conv` (use the host's `extern "C"`
/// convention, e.g. `CallConv::SystemV` on x86-64 Linux).
pub fn kernel_signature(call_conv: CallConv) -> Signature {
    let mut sig = Signature::new(call_conv);
    sig.params.push(AbiParam::new(types::I64)); // n
    sig.params.push(AbiParam::new(types::I64)); // u
    sig.params.push(AbiParam::new(types::I64)); // v
    sig.params.push(AbiParam::new(types::I64)); // params
    sig.params.push(AbiParam::new(types::I64)); // out
    sig
}

/// Lowers `function` (whose params are `params`) into `target`, which must be
/// an empty function whose signature is [`kernel_signature`]. `frontend` is
/// the target ISA's `frontend_config()`.
pub fn translate_function(
    function: &ir::Function,
    params: &[ir::Param],
    features: Features,
    frontend: TargetFrontendConfig,
    target: &mut clif::Function,
) -> Result<(), ClifError> {
    translate(function, params, features, frontend, None, target).map(|_| ())
}

/// [`translate_function`] for kernels of any size: once the kernel has
/// spent [`MATH_INLINE_INSTRUCTIONS`] (or `inline_budget`, when given) on
/// inline transcendentals, the rest are calls to `helpers` (see
/// `outline.rs`). Returns the helpers it calls, in order of first use; the
/// caller defines them ([`translate_helper`]).
pub fn translate_function_outlined(
    function: &ir::Function,
    params: &[ir::Param],
    features: Features,
    frontend: TargetFrontendConfig,
    helpers: &MathHelpers,
    inline_budget: Option<usize>,
    target: &mut clif::Function,
) -> Result<Vec<MathHelper>, ClifError> {
    let outline = (helpers, inline_budget.unwrap_or(MATH_INLINE_INSTRUCTIONS));
    translate(function, params, features, frontend, Some(outline), target)
}

fn translate(
    function: &ir::Function,
    params: &[ir::Param],
    features: Features,
    frontend: TargetFrontendConfig,
    outline: Option<(&MathHelpers, usize)>,
    target: &mut clif::Function,
) -> Result<Vec<MathHelper>, ClifError> {
    // The lowering trusts the IR's structural rules; check them first so bad
    // IR is a typed error rather than a Cranelift verifier failure.
    crate::valid::validate_function(function)
        .map_err(|e| ClifError::new(format!("invalid IR: {e}")))?;
    let function = prepare(function);
    if let Cow::Owned(unrolled) = &function {
        crate::valid::validate_function(unrolled)
            .map_err(|e| ClifError::new(format!("IR broken by unrolling: {e}")))?;
    }
    let mut ctx = cranelift_frontend::FunctionBuilderContext::new();
    let builder = cranelift_frontend::FunctionBuilder::new(target, &mut ctx);
    let mut translator = FunctionTranslator::new(builder, &function, params, features)?;
    if let Some((helpers, inline_budget)) = outline {
        translator.outline_math(helpers.clone(), inline_budget);
    }
    translator.translate(frontend)
}

/// The form of `function` this back end lowers: short constant-trip loops
/// unrolled ([`proc::unroll`]) and the copies re-optimised, which folds
/// their counters. Bit-identical results, fewer instructions per point.
pub fn prepare(function: &ir::Function) -> Cow<'_, ir::Function> {
    match proc::unroll::unroll_loops(function, proc::unroll::UnrollLimits::NATIVE) {
        Some(mut unrolled) => {
            proc::optimize(&mut unrolled);
            Cow::Owned(unrolled)
        }
        None => Cow::Borrowed(function),
    }
}

#[cfg(test)]
mod tests;
