//! Out-of-line transcendentals for very large kernels.
//!
//! Kernels expand every `sin`, `exp`, `pow`… in place (`math.rs`): 30–150
//! Cranelift instructions each, which is what makes them fast. A program
//! near the language's size limit can hold 100,000 such calls, and expanded
//! in place they made kernels of millions of instructions that took minutes
//! and gigabytes to compile. So a kernel spends at most
//! [`MATH_INLINE_INSTRUCTIONS`] on inline math; past that each
//! transcendental is a call to one helper function per builtin
//! ([`MathHelper`]), which the runtime compiles once per shader from the
//! very same expansion. Same instructions on the same lanes, so the results
//! are bit-identical either way; only the call costs more.
//!
//! Every math builtin the translator uses goes through [`Emit::math`], which
//! either calls the helper or expands the kernel in place.

use std::collections::HashMap;

use cranelift_codegen::ir::{
    self as clif, AbiParam, ExtFuncData, ExternalName, FuncRef, InstBuilder, Signature,
    UserExternalName, Value,
};
use cranelift_codegen::isa::{CallConv, TargetFrontendConfig};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};

use super::emit::{Emit, F32X4};
use super::{ClifError, Features};
use crate::ir::Builtin;

/// One out-of-line transcendental: `f32x4` arguments to `f32x4` results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MathHelper {
    /// Fast `(sin, cos)`, argument proven within the fast reduction's range.
    SinCosFastBounded,
    /// Fast `(sin, cos)`, any argument.
    SinCosFast,
    /// Precise `(sin, cos)`.
    SinCosPrecise,
    SinPrecise,
    CosPrecise,
    /// `tan` in both flavours (the f64 quotient, see `translate.rs`).
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Exp,
    Exp2,
    Log,
    Log2,
    Pow,
    Sinh,
    Cosh,
    Tanh,
}

impl MathHelper {
    pub const ALL: [MathHelper; 18] = [
        MathHelper::SinCosFastBounded,
        MathHelper::SinCosFast,
        MathHelper::SinCosPrecise,
        MathHelper::SinPrecise,
        MathHelper::CosPrecise,
        MathHelper::Tan,
        MathHelper::Asin,
        MathHelper::Acos,
        MathHelper::Atan,
        MathHelper::Atan2,
        MathHelper::Exp,
        MathHelper::Exp2,
        MathHelper::Log,
        MathHelper::Log2,
        MathHelper::Pow,
        MathHelper::Sinh,
        MathHelper::Cosh,
        MathHelper::Tanh,
    ];

    /// The helper's symbol in the JIT module.
    pub fn symbol(self) -> &'static str {
        match self {
            MathHelper::SinCosFastBounded => "wrinkle_sin_cos_fast_bounded",
            MathHelper::SinCosFast => "wrinkle_sin_cos_fast",
            MathHelper::SinCosPrecise => "wrinkle_sin_cos_precise",
            MathHelper::SinPrecise => "wrinkle_sin_precise",
            MathHelper::CosPrecise => "wrinkle_cos_precise",
            MathHelper::Tan => "wrinkle_tan",
            MathHelper::Asin => "wrinkle_asin",
            MathHelper::Acos => "wrinkle_acos",
            MathHelper::Atan => "wrinkle_atan",
            MathHelper::Atan2 => "wrinkle_atan2",
            MathHelper::Exp => "wrinkle_exp",
            MathHelper::Exp2 => "wrinkle_exp2",
            MathHelper::Log => "wrinkle_log",
            MathHelper::Log2 => "wrinkle_log2",
            MathHelper::Pow => "wrinkle_pow",
            MathHelper::Sinh => "wrinkle_sinh",
            MathHelper::Cosh => "wrinkle_cosh",
            MathHelper::Tanh => "wrinkle_tanh",
        }
    }

    /// The helper of a builtin whose kernel does not depend on the flavour
    /// or on a range proof (every transcendental but `sin` and `cos`).
    pub(super) fn of_builtin(builtin: Builtin) -> Option<MathHelper> {
        Some(match builtin {
            Builtin::Tan => MathHelper::Tan,
            Builtin::Asin => MathHelper::Asin,
            Builtin::Acos => MathHelper::Acos,
            Builtin::Atan => MathHelper::Atan,
            Builtin::Atan2 => MathHelper::Atan2,
            Builtin::Exp => MathHelper::Exp,
            Builtin::Exp2 => MathHelper::Exp2,
            Builtin::Log => MathHelper::Log,
            Builtin::Log2 => MathHelper::Log2,
            Builtin::Pow => MathHelper::Pow,
            Builtin::Sinh => MathHelper::Sinh,
            Builtin::Cosh => MathHelper::Cosh,
            Builtin::Tanh => MathHelper::Tanh,
            _ => return None,
        })
    }

    fn index(self) -> usize {
        Self::ALL.iter().position(|&h| h == self).unwrap_or(0)
    }

    fn arguments(self) -> usize {
        match self {
            MathHelper::Atan2 | MathHelper::Pow => 2,
            _ => 1,
        }
    }

    fn results(self) -> usize {
        match self {
            MathHelper::SinCosFastBounded | MathHelper::SinCosFast | MathHelper::SinCosPrecise => 2,
            _ => 1,
        }
    }

    /// The helper's signature: its `f32x4` arguments and results, in
    /// registers under every supported convention (at most two of each).
    pub fn signature(self, call_conv: CallConv) -> Signature {
        let mut signature = Signature::new(call_conv);
        signature
            .params
            .extend((0..self.arguments()).map(|_| AbiParam::new(F32X4)));
        signature
            .returns
            .extend((0..self.results()).map(|_| AbiParam::new(F32X4)));
        signature
    }
}

/// Where the helpers live: the JIT module's function index of each (the
/// `UserExternalName` index a call refers to), and their convention.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MathHelpers {
    call_conv: CallConv,
    indices: Vec<u32>,
}

impl MathHelpers {
    /// `index_of` gives each helper's function index (`FuncId::as_u32`).
    pub fn new(call_conv: CallConv, index_of: impl Fn(MathHelper) -> u32) -> Self {
        MathHelpers {
            call_conv,
            indices: MathHelper::ALL.iter().map(|&h| index_of(h)).collect(),
        }
    }
}

/// Instructions one kernel may spend on inline transcendentals before it
/// calls them out of line: about 250 fast `sin`/`cos` pairs or 150 precise
/// ones. The largest example kernel is ~4,700 instructions in all, so only
/// programs far beyond any example make calls; at ~2–7 µs of compile time
/// per instruction the inline part stays under a tenth of a second.
pub const MATH_INLINE_INSTRUCTIONS: usize = 20_000;

/// How one kernel lowers its math: the helpers it may call, those imported
/// so far, and what is left of its inline budget.
pub(super) struct OutlinedMath {
    helpers: MathHelpers,
    imported: HashMap<MathHelper, FuncRef>,
    /// In order of first use.
    used: Vec<MathHelper>,
    inline_left: usize,
}

impl OutlinedMath {
    pub(super) fn new(helpers: MathHelpers, inline_budget: usize) -> Self {
        OutlinedMath {
            helpers,
            imported: HashMap::new(),
            used: Vec::new(),
            inline_left: inline_budget,
        }
    }

    pub(super) fn used(&self) -> &[MathHelper] {
        &self.used
    }
}

impl Emit<'_> {
    /// `helper` of `args`: expanded in place while the kernel's inline
    /// budget lasts, a call to the helper after.
    pub(super) fn math(&mut self, helper: MathHelper, args: &[Value]) -> Vec<Value> {
        if let Some(callee) = self.helper_ref(helper) {
            let call = self.b.ins().call(callee, args);
            return self.b.inst_results(call).to_vec();
        }
        let before = self.b.func.dfg.num_insts();
        let results = self.expand(helper, args);
        let spent = self.b.func.dfg.num_insts().saturating_sub(before);
        if let Some(outlined) = self.outlined.as_mut() {
            outlined.inline_left = outlined.inline_left.saturating_sub(spent);
        }
        results
    }

    /// The imported helper once the inline budget is spent, else `None`.
    fn helper_ref(&mut self, helper: MathHelper) -> Option<FuncRef> {
        let outlined = self.outlined.as_mut().filter(|o| o.inline_left == 0)?;
        if let Some(&callee) = outlined.imported.get(&helper) {
            return Some(callee);
        }
        let index = *outlined.helpers.indices.get(helper.index())?;
        let signature = self
            .b
            .import_signature(helper.signature(outlined.helpers.call_conv));
        let name = self
            .b
            .func
            .declare_imported_user_function(UserExternalName::new(0, index));
        let callee = self.b.import_function(ExtFuncData {
            name: ExternalName::user(name),
            signature,
            // The JIT places functions anywhere in memory: absolute calls.
            colocated: false,
            patchable: false,
        });
        outlined.imported.insert(helper, callee);
        outlined.used.push(helper);
        Some(callee)
    }

    /// The inline expansion of `helper` (missing arguments read as the first).
    fn expand(&mut self, helper: MathHelper, args: &[Value]) -> Vec<Value> {
        let Some(&x) = args.first() else {
            return Vec::new();
        };
        let y = args.get(1).copied().unwrap_or(x);
        let pair = |(s, c): (Value, Value)| vec![s, c];
        match helper {
            MathHelper::SinCosFastBounded => pair(self.sin_cos_pair_fast(x, true)),
            MathHelper::SinCosFast => pair(self.sin_cos_pair_fast(x, false)),
            MathHelper::SinCosPrecise => pair(self.sin_cos_pair_precise(x)),
            MathHelper::SinPrecise => vec![self.sin_or_cos_precise(x, false)],
            MathHelper::CosPrecise => vec![self.sin_or_cos_precise(x, true)],
            MathHelper::Tan => vec![self.tan_precise(x)],
            MathHelper::Asin => vec![self.asin_inline(x)],
            MathHelper::Acos => vec![self.acos_inline(x)],
            MathHelper::Atan => vec![self.atan_inline(x)],
            MathHelper::Atan2 => vec![self.atan2_inline(x, y)],
            MathHelper::Exp => vec![self.exp_inline(x)],
            MathHelper::Exp2 => vec![self.exp2_inline(x)],
            MathHelper::Log => vec![self.log_inline(x)],
            MathHelper::Log2 => vec![self.log2_inline(x)],
            MathHelper::Pow => vec![self.pow_inline(x, y)],
            MathHelper::Sinh => vec![self.sinh_inline(x)],
            MathHelper::Cosh => vec![self.cosh_inline(x)],
            MathHelper::Tanh => vec![self.tanh_inline(x)],
        }
    }

    /// The one result of `helper` of `x` (and `y` for the two-operand
    /// ones, in the builtin's order: `atan2(y, x)` is `math1(Atan2, y, x)`).
    pub(super) fn math1(&mut self, helper: MathHelper, x: Value, y: Value) -> Value {
        let operands = [x, y];
        let args = operands.get(..helper.arguments()).unwrap_or(&operands);
        self.math(helper, args).first().copied().unwrap_or(x)
    }

    fn math2(&mut self, helper: MathHelper, x: Value) -> (Value, Value) {
        let results = self.math(helper, &[x]);
        match results[..] {
            [s, c] => (s, c),
            _ => (x, x),
        }
    }

    /// `(sin(x), cos(x))`: the fast f32 kernels or the precise f64 ones,
    /// as [`super::Features::fast_math`] says.
    /// `bounded`: |x| ≤ 131072 is proven for every non-NaN lane.
    pub(super) fn sin_cos_pair(&mut self, x: Value, bounded: bool) -> (Value, Value) {
        let helper = match (self.features.fast_math, bounded) {
            (true, true) => MathHelper::SinCosFastBounded,
            (true, false) => MathHelper::SinCosFast,
            (false, _) => MathHelper::SinCosPrecise,
        };
        self.math2(helper, x)
    }

    pub(super) fn sin(&mut self, x: Value, bounded: bool) -> Value {
        if self.features.fast_math {
            self.sin_cos_pair(x, bounded).0
        } else {
            self.math1(MathHelper::SinPrecise, x, x)
        }
    }

    pub(super) fn cos(&mut self, x: Value, bounded: bool) -> Value {
        if self.features.fast_math {
            self.sin_cos_pair(x, bounded).1
        } else {
            self.math1(MathHelper::CosPrecise, x, x)
        }
    }
}

/// Builds `helper`'s body into `target`, an empty function with
/// [`MathHelper::signature`]: the inline expansion of its kernel under
/// `features` (which must be the kernels' own, or the bits would differ).
pub fn translate_helper(
    helper: MathHelper,
    features: Features,
    frontend: TargetFrontendConfig,
    target: &mut clif::Function,
) -> Result<(), ClifError> {
    if target.signature.params.len() != helper.arguments()
        || target.signature.returns.len() != helper.results()
    {
        return Err(ClifError::new(format!(
            "{} needs its own signature",
            helper.symbol()
        )));
    }
    let mut context = FunctionBuilderContext::new();
    let mut builder = FunctionBuilder::new(target, &mut context);
    let entry = builder.create_block();
    builder.append_block_params_for_function_params(entry);
    builder.switch_to_block(entry);
    builder.seal_block(entry);
    let args = builder.block_params(entry).to_vec();
    let mut e = Emit::new(builder, features);
    let results = e.expand(helper, &args);
    e.b.ins().return_(&results);
    e.b.seal_all_blocks();
    e.b.finalize(frontend);
    Ok(())
}
