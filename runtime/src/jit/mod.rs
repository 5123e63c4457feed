//! The CPU JIT: compiles a shader's IR to native SIMD code with Cranelift and
//! evaluates it over batches of (u, v) points.
//!
//! [`JitShader::compile`] lowers every entry point with
//! `wrinkle_compiler::back::clif` (one thread per entry point) and owns the
//! resulting code (freed on drop). Evaluation is safe: lengths and the param block are checked, any
//! point count works (the last `n % 4` points go through a padded buffer),
//! and [`JitShader::eval_grad_grid`] spreads the rows of an image over
//! threads with rayon. The one `unsafe` block lives in `native.rs`.

mod native;

use std::fmt;
use std::time::{Duration, Instant};

use cranelift_codegen::control::ControlPlane;
use cranelift_codegen::ir::Signature;
use cranelift_codegen::isa::{OwnedTargetIsa, TargetFrontendConfig, TargetIsa};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{FuncId, Linkage, Module, ModuleReloc, default_libcall_names};
use rayon::prelude::*;
use wrinkle_compiler::back::clif::{self, Features, LANES};
use wrinkle_compiler::ir::{self, ConstValue, ParamValues};
use wrinkle_compiler::valid;

/// The entry points of a shader.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Entry {
    /// `F(u, v)`: one output.
    Height,
    /// `(F, F_u, F_v)`: three outputs.
    HeightGrad,
    /// `(r, g, b)`: three outputs (only when the shader defines `albedo`).
    Albedo,
}

impl Entry {
    pub const ALL: [Entry; 3] = [Entry::Height, Entry::HeightGrad, Entry::Albedo];

    pub fn name(self) -> &'static str {
        match self {
            Entry::Height => "height",
            Entry::HeightGrad => "height_grad",
            Entry::Albedo => "albedo",
        }
    }

    fn index(self) -> usize {
        match self {
            Entry::Height => 0,
            Entry::HeightGrad => 1,
            Entry::Albedo => 2,
        }
    }
}

/// Everything that can go wrong compiling or calling a [`JitShader`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum JitError {
    /// The host CPU or Cranelift setup is unsupported.
    Host(String),
    /// The IR could not be lowered.
    Lowering { function: String, message: String },
    /// Cranelift rejected or failed to compile the lowered function.
    Codegen { function: String, message: String },
    /// The shader has no such entry point (no `albedo`).
    MissingEntry(&'static str),
    /// Input and output slices disagree in length.
    Length(String),
    /// The param values do not match the shader's params.
    Params(String),
}

impl fmt::Display for JitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            JitError::Host(m) => write!(f, "JIT unavailable on this host: {m}"),
            JitError::Lowering { function, message } => {
                write!(f, "JIT lowering of `{function}` failed: {message}")
            }
            JitError::Codegen { function, message } => {
                write!(f, "JIT compilation of `{function}` failed: {message}")
            }
            JitError::MissingEntry(name) => write!(f, "the shader has no `{name}` function"),
            JitError::Length(m) => write!(f, "JIT buffer lengths: {m}"),
            JitError::Params(m) => write!(f, "JIT params: {m}"),
        }
    }
}

impl std::error::Error for JitError {}

/// Compilation settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JitOptions {
    /// Use fused multiply-add when the host has it (FMA + AVX). Off gives the
    /// baseline code every x86-64 host with SSE4.1 runs.
    pub allow_fma: bool,
    /// `sin`, `cos` and `exp` by f32 polynomials (≤ 1.6 ulp) instead of f64
    /// kernels rounded once (≤ 0.5 ulp, nearly always bit-identical to the
    /// interpreter): about 5× faster on trigonometry and noise. Off by
    /// default, so `wrinkle eval` and library users get the interpreter's
    /// values; the renderer turns it on ([`JitOptions::FAST`]).
    pub fast_math: bool,
    /// Cranelift instructions each kernel may spend on inline
    /// transcendentals; past them, each is a call to a helper compiled once
    /// per shader, with the same bits (`clif::MATH_INLINE_INSTRUCTIONS`, 5×
    /// what the largest example needs, so only very large programs call out;
    /// 0 calls every one).
    pub inline_math: usize,
}

impl JitOptions {
    /// The default: FMA where the host has it, precise transcendentals.
    pub const PRECISE: JitOptions = JitOptions {
        allow_fma: true,
        fast_math: false,
        inline_math: clif::MATH_INLINE_INSTRUCTIONS,
    };

    /// What the renderer uses: FMA where the host has it, fast `sin`/`cos`/`exp`.
    pub const FAST: JitOptions = JitOptions {
        fast_math: true,
        ..JitOptions::PRECISE
    };
}

impl Default for JitOptions {
    fn default() -> Self {
        JitOptions::PRECISE
    }
}

/// Wall-clock time spent compiling each entry point (lowering plus Cranelift
/// code generation, each on its own thread, so they overlap), and in total
/// including finalization.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CompileTimes {
    pub height: Duration,
    pub height_grad: Duration,
    pub albedo: Option<Duration>,
    pub total: Duration,
    /// Kernels over [`LARGE_KERNEL_INSTRUCTIONS`], given the single-pass
    /// register allocator.
    pub large_kernels: usize,
    /// Out-of-line math helpers the kernels call ([`JitOptions::inline_math`]).
    pub math_helpers: usize,
}

/// A shader compiled to native code.
///
/// ```
/// use wrinkle_runtime::jit::JitShader;
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let shader = wrinkle_compiler::compile(
///     "param amp: float = 2.0;
///      fn height(u: float, v: float) -> float { return amp * u * v; }",
///     "product.bump",
/// )?;
/// let jit = JitShader::compile(&shader.module)?;
///
/// // Any number of points; structure of arrays in and out.
/// let (u, v) = ([0.5, 0.25, 1.0], [0.25, 1.0, 0.0]);
/// let (mut f, mut f_u, mut f_v) = ([0.0; 3], [0.0; 3], [0.0; 3]);
/// let mut values = shader.default_params();
/// shader.set_param_text(&mut values, "amp", "4")?;
/// jit.eval_grad(&values, &u, &v, &mut f, &mut f_u, &mut f_v)?;
/// assert_eq!(f, [0.5, 1.0, 0.0]); // 4·u·v
/// assert_eq!(f_u, [1.0, 4.0, 0.0]); // 4·v
/// assert_eq!(f_v, [2.0, 1.0, 4.0]); // 4·u
///
/// // The JIT agrees with the reference interpreter.
/// assert_eq!(shader.eval_grad(&values, 0.25, 1.0)?, [f[1], f_u[1], f_v[1]]);
///
/// // A whole normal-map grid: pixel (i, j) samples ((i+0.5)/W, 1-(j+0.5)/H).
/// let (width, height) = (4, 2);
/// let mut grid = vec![vec![0.0; width * height]; 3];
/// let [gf, gu, gv] = &mut grid[..] else { unreachable!() };
/// jit.eval_grad_grid(&values, width, height, gf, gu, gv)?;
/// assert_eq!(gf[0], 4.0 * 0.125 * 0.75);
/// # Ok(())
/// # }
/// ```
pub struct JitShader {
    code: native::NativeCode,
    /// Kernel index of each [`Entry`], when present.
    kernels: [Option<usize>; 3],
    params: Vec<ir::Param>,
    param_words: usize,
    features: Features,
    compile_times: CompileTimes,
}

impl fmt::Debug for JitShader {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("JitShader")
            .field("kernels", &self.kernels)
            .field("param_words", &self.param_words)
            .field("features", &self.features)
            .field("compile_times", &self.compile_times)
            .finish_non_exhaustive()
    }
}

/// One kernel's machine code, ready to be placed in the JIT module.
struct CompiledKernel {
    bytes: Vec<u8>,
    alignment: u64,
    relocs: Vec<ModuleReloc>,
    /// Lowering plus code generation, on the kernel's own thread.
    elapsed: Duration,
    /// Over [`LARGE_KERNEL_INSTRUCTIONS`].
    large: bool,
    /// Stack bytes of its frame.
    frame_bytes: usize,
    /// The math helpers it calls.
    helpers: Vec<clif::MathHelper>,
}

fn codegen_error(function: &ir::Function, e: &dyn fmt::Display) -> JitError {
    JitError::Codegen {
        function: function.name.clone(),
        message: e.to_string(),
    }
}

fn helper_error(helper: clif::MathHelper, e: &dyn fmt::Display) -> JitError {
    JitError::Codegen {
        function: helper.symbol().into(),
        message: e.to_string(),
    }
}

/// The host ISA twice: with the backtracking register allocator, and with
/// the single-pass one for kernels over [`LARGE_KERNEL_INSTRUCTIONS`].
#[derive(Clone, Copy)]
struct KernelIsas<'a> {
    default: &'a dyn TargetIsa,
    large: &'a dyn TargetIsa,
}

/// How a kernel is lowered: the same for every kernel of a shader.
#[derive(Clone, Copy)]
struct Lowering<'a> {
    params: &'a [ir::Param],
    features: Features,
    frontend: TargetFrontendConfig,
    signature: &'a Signature,
    helpers: &'a clif::MathHelpers,
    inline_math: usize,
}

/// Lowers `function` and compiles it for the host (runs on a worker thread).
fn compile_kernel(
    isas: KernelIsas<'_>,
    function: &ir::Function,
    lowering: Lowering<'_>,
    id: FuncId,
) -> Result<CompiledKernel, JitError> {
    let started = Instant::now();
    let mut ctx = cranelift_codegen::Context::new();
    ctx.func.signature = lowering.signature.clone();
    let helpers = clif::translate_function_outlined(
        function,
        lowering.params,
        lowering.features,
        lowering.frontend,
        lowering.helpers,
        Some(lowering.inline_math),
        &mut ctx.func,
    )
    .map_err(|e| JitError::Lowering {
        function: function.name.clone(),
        message: e.message,
    })?;
    let mut compiled = compile_lowered(isas, ctx, id, started)
        .map_err(|message| codegen_error(function, &message))?;
    compiled.helpers = helpers;
    Ok(compiled)
}

/// Compiles the math helper `helper` (on the calling thread).
fn compile_helper(
    isa: &dyn TargetIsa,
    helper: clif::MathHelper,
    features: Features,
    id: FuncId,
) -> Result<CompiledKernel, JitError> {
    let started = Instant::now();
    let failed = |message: String| helper_error(helper, &message);
    let mut ctx = cranelift_codegen::Context::new();
    ctx.func.signature = helper.signature(isa.default_call_conv());
    clif::translate_helper(helper, features, isa.frontend_config(), &mut ctx.func)
        .map_err(|e| failed(e.message))?;
    let isas = KernelIsas {
        default: isa,
        large: isa,
    };
    compile_lowered(isas, ctx, id, started).map_err(failed)
}

/// Cranelift code generation of a lowered function.
fn compile_lowered(
    isas: KernelIsas<'_>,
    mut ctx: cranelift_codegen::Context,
    id: FuncId,
    started: Instant,
) -> Result<CompiledKernel, String> {
    let large = ctx.func.dfg.num_insts() > LARGE_KERNEL_INSTRUCTIONS;
    let isa = if large { isas.large } else { isas.default };
    let alignment = ctx
        .compile(isa, &mut ControlPlane::default())
        .map_err(|e| format!("{:?}", e.inner))?
        .buffer
        .alignment;
    let Some(code) = ctx.compiled_code() else {
        return Err("no code after compiling".into());
    };
    let frame_bytes = code
        .buffer
        .frame_layout()
        .map_or(0, |layout| layout.frame_to_fp_offset as usize);
    let relocs = code
        .buffer
        .relocs()
        .iter()
        .map(|reloc| ModuleReloc::from_mach_reloc(reloc, &ctx.func, id))
        .collect();
    Ok(CompiledKernel {
        bytes: code.code_buffer().to_vec(),
        alignment: u64::from(alignment),
        relocs,
        elapsed: started.elapsed(),
        large,
        frame_bytes,
        helpers: Vec::new(),
    })
}

/// `u` of pixel column `i` of a `width`-wide grid, `(i + 0.5)/width`
/// (SPEC §9), correctly rounded: `i + 0.5` and `width` are exact in f32
/// below 2²³, so this is one IEEE division, the same on the CPU and in the
/// GPU bake kernel.
pub fn pixel_u(i: u32, width: u32) -> f32 {
    (i as f32 + 0.5) / width as f32
}

/// `v` of pixel row `j` (from the top) of a `height`-tall grid,
/// `1 − (j + 0.5)/height`, computed as `((height − j) − 0.5)/height`: one
/// correctly rounded division like [`pixel_u`], where `1 − (j + 0.5)/height`
/// in f32 rounds twice (1–2 ulps off in 40% of rows, which moved a
/// discontinuity such as `step(v, 0.1)` by a pixel between CPU and GPU).
pub fn pixel_v(j: u32, height: u32) -> f32 {
    (height.saturating_sub(j) as f32 - 0.5) / height as f32
}

/// Kernels with more Cranelift instructions than this (the largest example's
/// are ~4,000) get the single-pass register allocator. regalloc2's
/// backtracking allocator degrades on very long straight-line kernels: a
/// value live across all of it conflicts with tens of thousands of others,
/// and the allocator then clears a conflict set of that capacity for every
/// bundle it places, so a 4,000-`sin` program (180,000 instructions, far
/// below the language's size limit) took 6–8 s. Single-pass allocation is
/// linear; its code spills more (the rock ran 24% slower), which only
/// programs this large pay.
pub const LARGE_KERNEL_INSTRUCTIONS: usize = 40_000;

/// The host ISA; `regalloc` is Cranelift's `regalloc_algorithm`.
fn host_isa(regalloc: &str) -> Result<OwnedTargetIsa, JitError> {
    let mut flags = settings::builder();
    let host = |e: settings::SetError| JitError::Host(e.to_string());
    flags.set("opt_level", "speed").map_err(host)?;
    flags.set("regalloc_algorithm", regalloc).map_err(host)?;
    // Cranelift's IR verifier costs compile time; the lowering is tested
    // against it, so only debug builds keep it as a safety net.
    let verify = if cfg!(debug_assertions) {
        "true"
    } else {
        "false"
    };
    flags.set("enable_verifier", verify).map_err(host)?;
    // A frame over a page touches every page in the prologue, so a stack
    // too small for a kernel faults on its guard page instead of writing
    // past it (frames over 256 KiB get a thread of their own anyway).
    flags.set("enable_probestack", "true").map_err(host)?;
    flags.set("probestack_strategy", "inline").map_err(host)?;
    // cranelift-jit needs absolute, non-PIC code.
    flags.set("use_colocated_libcalls", "false").map_err(host)?;
    flags.set("is_pic", "false").map_err(host)?;
    let isa_builder = cranelift_native::builder().map_err(|m| JitError::Host(m.to_string()))?;
    let isa = isa_builder
        .finish(settings::Flags::new(flags))
        .map_err(|e| JitError::Host(e.to_string()))?;
    if isa.pointer_bits() != 64 {
        return Err(JitError::Host("the JIT needs a 64-bit host".into()));
    }
    // floor/ceil/trunc and lane tests are single instructions only with
    // SSE4.1 (x86) and always on aarch64; without them Cranelift would emit
    // libcalls the kernels cannot make.
    if !isa.has_round() {
        return Err(JitError::Host(
            "the JIT needs SSE4.1 (vector rounding)".into(),
        ));
    }
    Ok(isa)
}

impl JitShader {
    /// Compiles every entry point of `module` with the default options.
    pub fn compile(module: &ir::Module) -> Result<JitShader, JitError> {
        Self::compile_with(module, JitOptions::default())
    }

    /// Compiles every entry point of `module` with `options`.
    pub fn compile_with(module: &ir::Module, options: JitOptions) -> Result<JitShader, JitError> {
        Self::compile_entries(module, options, &Entry::ALL)
    }

    /// Compiles only the entry points in `wanted` (those the module
    /// defines): the renderer never calls `height`, and a bake without an
    /// albedo map needs only `height_grad`, so each saves a third or more of
    /// the compile time. Calling an entry left out is a
    /// [`JitError::MissingEntry`], as for an `albedo` the shader lacks.
    pub fn compile_entries(
        module: &ir::Module,
        options: JitOptions,
        wanted: &[Entry],
    ) -> Result<JitShader, JitError> {
        let started = Instant::now();
        valid::validate_module(module).map_err(|e| JitError::Lowering {
            function: "(module)".into(),
            message: e.to_string(),
        })?;
        let isa = host_isa("backtracking")?;
        let large_isa = host_isa("single_pass")?;
        let features = Features {
            fma: options.allow_fma && isa.has_native_fma(),
            fast_math: options.fast_math,
            x86_truncate: isa.name() == "x64",
        };
        let frontend = isa.frontend_config();
        let call_conv = isa.default_call_conv();
        let signature = clif::kernel_signature(call_conv);
        let mut jit = JITModule::new(JITBuilder::with_isa(isa, default_libcall_names()));
        // Every helper is declared (which costs nothing); only those a
        // kernel calls are compiled and defined below.
        let mut helper_ids = Vec::with_capacity(clif::MathHelper::ALL.len());
        for helper in clif::MathHelper::ALL {
            let id = jit
                .declare_function(
                    helper.symbol(),
                    Linkage::Local,
                    &helper.signature(call_conv),
                )
                .map_err(|e| helper_error(helper, &e))?;
            helper_ids.push((helper, id));
        }
        let helpers = clif::MathHelpers::new(call_conv, |helper| {
            helper_ids
                .iter()
                .find(|&&(h, _)| h == helper)
                .map_or(u32::MAX, |&(_, id)| id.as_u32())
        });
        let mut entries: Vec<(FuncId, usize, usize)> = Vec::new();
        let mut kernels = [None; 3];
        let mut times = CompileTimes::default();
        let functions = [
            (Entry::Height, Some(&module.height)),
            (Entry::HeightGrad, Some(&module.height_grad)),
            (Entry::Albedo, module.albedo.as_ref()),
        ];
        let mut jobs = Vec::new();
        for (entry, function) in functions {
            let Some(function) = function.filter(|_| wanted.contains(&entry)) else {
                continue;
            };
            let id = jit
                .declare_function(entry.name(), Linkage::Local, &signature)
                .map_err(|e| codegen_error(function, &e))?;
            jobs.push((entry, function, id));
        }
        // Lower and compile the kernels on one thread each (the ISA is
        // shared and `Sync`, every thread owns its `Context`): on two cores
        // a three-kernel shader compiles in about the time of its largest
        // kernel plus half the rest. The machine code is then copied into
        // the module in a fixed order.
        let isas = KernelIsas {
            default: jit.isa(),
            large: &*large_isa,
        };
        let lowering = Lowering {
            params: &module.params,
            features,
            frontend,
            signature: &signature,
            helpers: &helpers,
            inline_math: options.inline_math,
        };
        let compiled: Vec<Result<CompiledKernel, JitError>> = std::thread::scope(|scope| {
            let handles: Vec<_> = jobs
                .iter()
                .map(|&(_, function, id)| {
                    // The lowering recurses over the kernel's nesting (up
                    // to `MAX_INLINED_DEPTH` levels).
                    std::thread::Builder::new()
                        .name(format!("wrinkle-jit-{}", function.name))
                        .stack_size(wrinkle_compiler::stack::DEEP_STACK_BYTES)
                        .spawn_scoped(scope, move || compile_kernel(isas, function, lowering, id))
                })
                .collect();
            handles
                .into_iter()
                .zip(&jobs)
                .map(|(handle, &(_, function, _))| match handle {
                    Ok(handle) => handle.join().unwrap_or_else(|_| {
                        Err(codegen_error(function, &"the compiler thread panicked"))
                    }),
                    Err(e) => Err(codegen_error(
                        function,
                        &format!("cannot start a compiler thread: {e}"),
                    )),
                })
                .collect()
        });
        let mut called = Vec::new();
        for ((entry, function, id), kernel) in jobs.into_iter().zip(compiled) {
            let kernel = kernel?;
            for helper in &kernel.helpers {
                if !called.contains(helper) {
                    called.push(*helper);
                }
            }
            jit.define_function_bytes(id, kernel.alignment, &kernel.bytes, &kernel.relocs)
                .map_err(|e| codegen_error(function, &format!("{e:?}")))?;
            kernels[entry.index()] = Some(entries.len());
            times.large_kernels += usize::from(kernel.large);
            entries.push((id, function.ret_ty.width(), kernel.frame_bytes));
            match entry {
                Entry::Height => times.height = kernel.elapsed,
                Entry::HeightGrad => times.height_grad = kernel.elapsed,
                Entry::Albedo => times.albedo = Some(kernel.elapsed),
            }
        }
        for (helper, id) in helper_ids {
            if !called.contains(&helper) {
                continue;
            }
            let code = compile_helper(jit.isa(), helper, features, id)?;
            jit.define_function_bytes(id, code.alignment, &code.bytes, &code.relocs)
                .map_err(|e| helper_error(helper, &format!("{e:?}")))?;
        }
        times.math_helpers = called.len();
        jit.finalize_definitions().map_err(|e| JitError::Codegen {
            function: "(finalize)".into(),
            message: e.to_string(),
        })?;
        let param_words = module.params.iter().map(|p| p.ty.width()).sum();
        let code = native::NativeCode::new(jit, &entries, param_words);
        times.total = started.elapsed();
        Ok(JitShader {
            code,
            kernels,
            params: module.params.clone(),
            param_words,
            features,
            compile_times: times,
        })
    }

    /// Time spent compiling each entry point.
    pub fn compile_time(&self) -> &CompileTimes {
        &self.compile_times
    }

    /// Whether the code uses fused multiply-add.
    pub fn uses_fma(&self) -> bool {
        self.features.fma
    }

    /// Stack bytes the compiled `entry` takes (its spill slots and saved
    /// registers), `None` for an entry not compiled. Calls of a kernel whose
    /// frame is over 256 KiB run on a thread of their own with a stack that
    /// holds it, so a very long program cannot overrun its caller's stack.
    pub fn stack_frame_bytes(&self, entry: Entry) -> Option<usize> {
        self.code.frame_bytes(self.kernels[entry.index()]?)
    }

    pub fn has_entry(&self, entry: Entry) -> bool {
        self.kernels[entry.index()].is_some()
    }

    /// Output arrays `entry` writes (1 for height, 3 otherwise).
    pub fn outputs(entry: Entry) -> usize {
        match entry {
            Entry::Height => 1,
            Entry::HeightGrad | Entry::Albedo => 3,
        }
    }

    /// Checks `params` against the shader's params and packs them.
    pub fn param_words(&self, params: &ParamValues) -> Result<Vec<u32>, JitError> {
        if params.values.len() != self.params.len() {
            return Err(JitError::Params(format!(
                "{} values for {} params",
                params.values.len(),
                self.params.len()
            )));
        }
        for (value, param) in params.values.iter().zip(&self.params) {
            let fits = match value {
                ConstValue::Bool(_) => param.ty == ir::Type::Bool,
                ConstValue::Int(_) => param.ty == ir::Type::Int,
                ConstValue::Float(c) => param.ty.is_floatlike() && c.len() == param.ty.width(),
            };
            if !fits {
                return Err(JitError::Params(format!(
                    "param `{}` has type {}, got a {} value",
                    param.name,
                    param.ty,
                    value.ty()
                )));
            }
        }
        let words = params.words();
        if words.len() != self.param_words {
            return Err(JitError::Params(format!(
                "{} param words, {} expected",
                words.len(),
                self.param_words
            )));
        }
        Ok(words)
    }

    /// `F(u, v)` at each point.
    pub fn eval_height(
        &self,
        params: &ParamValues,
        u: &[f32],
        v: &[f32],
        out: &mut [f32],
    ) -> Result<(), JitError> {
        self.eval(Entry::Height, params, u, v, &mut [out])
    }

    /// `(F, F_u, F_v)` at each point.
    pub fn eval_grad(
        &self,
        params: &ParamValues,
        u: &[f32],
        v: &[f32],
        f: &mut [f32],
        du: &mut [f32],
        dv: &mut [f32],
    ) -> Result<(), JitError> {
        self.eval(Entry::HeightGrad, params, u, v, &mut [f, du, dv])
    }

    /// The albedo `(r, g, b)` at each point.
    pub fn eval_albedo(
        &self,
        params: &ParamValues,
        u: &[f32],
        v: &[f32],
        r: &mut [f32],
        g: &mut [f32],
        b: &mut [f32],
    ) -> Result<(), JitError> {
        self.eval(Entry::Albedo, params, u, v, &mut [r, g, b])
    }

    /// Evaluates `entry` at the points `(u[i], v[i])`, writing component `c`
    /// of the result to `outs[c][i]`.
    pub fn eval(
        &self,
        entry: Entry,
        params: &ParamValues,
        u: &[f32],
        v: &[f32],
        outs: &mut [&mut [f32]],
    ) -> Result<(), JitError> {
        let words = self.param_words(params)?;
        self.eval_words(entry, &words, u, v, outs)
    }

    fn kernel(&self, entry: Entry) -> Result<usize, JitError> {
        self.kernels[entry.index()].ok_or(JitError::MissingEntry(entry.name()))
    }

    fn eval_words(
        &self,
        entry: Entry,
        words: &[u32],
        u: &[f32],
        v: &[f32],
        outs: &mut [&mut [f32]],
    ) -> Result<(), JitError> {
        let kernel = self.kernel(entry)?;
        let n = u.len();
        if v.len() != n {
            return Err(JitError::Length(format!(
                "{n} u values but {} v values",
                v.len()
            )));
        }
        if outs.len() != Self::outputs(entry) {
            return Err(JitError::Length(format!(
                "`{}` writes {} outputs, {} given",
                entry.name(),
                Self::outputs(entry),
                outs.len()
            )));
        }
        if let Some(o) = outs.iter().find(|o| o.len() != n) {
            return Err(JitError::Length(format!(
                "{n} points but an output holds {}",
                o.len()
            )));
        }
        let call = |e: native::CallError| JitError::Length(e.to_string());
        let main = n - n % LANES;
        if main > 0 {
            let mut heads: Vec<&mut [f32]> = outs.iter_mut().map(|o| &mut o[..main]).collect();
            self.code
                .call(kernel, main, &u[..main], &v[..main], words, &mut heads)
                .map_err(call)?;
        }
        let tail = n - main;
        if tail > 0 {
            // Pad the last partial group so the kernel only sees whole groups.
            let mut pu = [0.0f32; LANES];
            let mut pv = [0.0f32; LANES];
            pu[..tail].copy_from_slice(&u[main..]);
            pv[..tail].copy_from_slice(&v[main..]);
            let mut bufs = vec![[0.0f32; LANES]; outs.len()];
            {
                let mut padded: Vec<&mut [f32]> = bufs.iter_mut().map(|b| &mut b[..]).collect();
                self.code
                    .call(kernel, LANES, &pu, &pv, words, &mut padded)
                    .map_err(call)?;
            }
            for (out, buf) in outs.iter_mut().zip(&bufs) {
                out[main..].copy_from_slice(&buf[..tail]);
            }
        }
        Ok(())
    }

    /// `(F, F_u, F_v)` over a `width`×`height` pixel grid, row-major from the
    /// top row: pixel (i, j) samples `u = (i + 0.5)/width`,
    /// `v = 1 - (j + 0.5)/height` (SPEC §9). Rows run in parallel.
    pub fn eval_grad_grid(
        &self,
        params: &ParamValues,
        width: usize,
        height: usize,
        f: &mut [f32],
        du: &mut [f32],
        dv: &mut [f32],
    ) -> Result<(), JitError> {
        self.eval_grid(Entry::HeightGrad, params, width, height, &mut [f, du, dv])
    }

    /// Any entry point over a pixel grid (see [`JitShader::eval_grad_grid`]).
    pub fn eval_grid(
        &self,
        entry: Entry,
        params: &ParamValues,
        width: usize,
        height: usize,
        outs: &mut [&mut [f32]],
    ) -> Result<(), JitError> {
        let words = self.param_words(params)?;
        self.kernel(entry)?;
        let count = width
            .checked_mul(height)
            .ok_or_else(|| JitError::Length(format!("{width}×{height} is too large")))?;
        if outs.len() != Self::outputs(entry) {
            return Err(JitError::Length(format!(
                "`{}` writes {} outputs, {} given",
                entry.name(),
                Self::outputs(entry),
                outs.len()
            )));
        }
        if let Some(o) = outs.iter().find(|o| o.len() != count) {
            return Err(JitError::Length(format!(
                "a {width}×{height} grid needs {count} values per output, got {}",
                o.len()
            )));
        }
        if count == 0 {
            return Ok(());
        }
        // Sides are u32 on the GPU and far below 2²³ in practice; a
        // larger one (which would round) is the caller's choice.
        let side = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        let u_row: Vec<f32> = (0..width).map(|i| pixel_u(side(i), side(width))).collect();
        // Split every output into rows and hand whole rows to the workers.
        let mut rows: Vec<Vec<&mut [f32]>> = (0..height)
            .map(|_| Vec::with_capacity(outs.len()))
            .collect();
        for out in outs.iter_mut() {
            for (row, chunk) in rows.iter_mut().zip(out.chunks_mut(width)) {
                row.push(chunk);
            }
        }
        // Rows are grouped so each task has a few thousand points: a row of
        // a fast kernel takes about as long as handing it to a worker.
        let rows_per_task = 4096usize.div_ceil(width).max(1);
        rows.into_par_iter()
            .enumerate()
            .with_min_len(rows_per_task)
            .try_for_each(|(j, mut row)| {
                let v = pixel_v(side(j), side(height));
                let v_row = vec![v; width];
                self.eval_words(entry, &words, &u_row, &v_row, &mut row)
            })
    }
}
