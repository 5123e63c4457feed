//! The WGSL back end: [`ir::Module`] → `naga::Module`, built directly (never
//! by printing and reparsing WGSL), validated by naga, then written by
//! naga's WGSL, GLSL, HLSL, MSL or SPIR-V writer.
//!
//! # What the module exports
//! Every name below is prefixed with [`Options::prefix`] (default empty):
//! - `fn height(uv: vec2<f32>) -> f32`
//! - `fn height_grad(uv: vec2<f32>) -> vec3<f32>`, `(F, F_u, F_v)`
//! - `fn bump_normal(n, dpdu, dpdv: vec3<f32>, uv: vec2<f32>) -> vec3<f32>`,
//!   Blinn's normal (BRIEF's formula), normalized
//! - `fn albedo(uv: vec2<f32>) -> vec3<f32>` when the source defines it
//! - `struct Params` (one member per param, in declaration order, WGSL
//!   uniform layout, see [`params_layout`]; bool params are `u32` 0/1) and
//!   `var<uniform> params: Params` at `@group(G) @binding(B)`
//!   ([`Options::group`]/[`Options::binding`], default 0/0); both absent when
//!   there are no params
//! - with [`Options::bake_kernel`], `@compute @workgroup_size(8, 8, 1) fn bake`
//!   and its resources at bindings `B+1` (config uniform), `B+2` (heights)
//!   and `B+3` (normals) of group G; see [`BakeBindings`].
//!
//! naga's writers rename an identifier that ends in a digit or is a target
//! keyword (`freq2` → `freq2_`), and make names unique across the module
//! (a second function's `uv` argument is written `uv_1`). In WGSL the
//! exported functions get their arguments' plain names back (`rename.rs`),
//! so the signatures read exactly as above; the other targets keep naga's.
//!
//! # Targets
//! GLSL and SPIR-V always get the bake kernel: naga's GLSL writer writes one
//! entry point per shader, and a SPIR-V module without an entry point is
//! only valid with the Linkage capability, which Vulkan does not take. GLSL is
//! `#version 450 core` with `layout(binding = B)` set to the WGSL binding
//! number (groups flattened); HLSL (SM 5.1) uses `register(bB, spaceG)`;
//! MSL 2.0; SPIR-V 1.0 with `DescriptorSet = G`, `Binding = B`.
//!
//! # Semantics and precision
//! Every operation follows the language, not WGSL's builtins: see
//! `semantics.rs` (select-based min/max, half-away round, floored integer
//! `/` and `%`, saturating `int()`, C `pow`, bit-exact lattice hash). Loops
//! run `clamp(end - start, 0, 1024)` times, the difference taken in u32 so
//! that no i32 overflow can occur. `sin cos tan asin acos atan atan2` are
//! Cephes polynomials (`trig.rs`): WGSL only promises 2^-11 absolute and
//! 4096 ulp for the builtins; `log log2` are Cephes polynomials too
//! (`log.rs`): Vulkan bounds the builtins near 1 only absolutely; `sinh
//! tanh` are Cephes polynomials near 0 (`hyperbolic.rs`), where the
//! builtins cancel. `exp exp2 sqrt cosh`, `sinh tanh` away from 0 and the
//! magnitude in `pow` use the target's builtins. The heavier operations are
//! helper functions (`wrinkle_sin`, `wrinkle_vec3_pow`, `wrinkle_div`, …,
//! prefixed like the exports). Drivers may fuse `a*b + c`, so results differ
//! from the interpreter by rounding, amplified where a program is
//! ill-conditioned (cancelling sums, domain warping).
//!
//! WGSL has no NaN or infinity literals, and a constant expression that
//! evaluates to one is a shader-creation error, so such values are computed
//! at run time: a non-finite constant is the `bitcast<f32>` of its bits
//! loaded from a function-local `var`, and an operation whose operands are
//! all constants (the optimiser leaves one only when its value is not
//! finite) reads them through a local `var` first, as do `mix`, `smoothstep`
//! and `fma` whose two constant operands combine to an infinity. Drivers
//! need not keep the sign of a zero (see docs/language.md).

mod builder;
mod check;
mod helpers;
mod hyperbolic;
mod kernel;
mod layout;
mod log;
mod lower;
mod rename;
mod semantics;
mod trig;

use std::fmt;

use naga::valid::{Capabilities, ModuleInfo, ValidationFlags, Validator};
use naga::{AddressSpace, GlobalVariable, ResourceBinding, Span, StructMember, Type, TypeInner};

pub use kernel::{BAKE_WORKGROUP_SIZE, BakeBindings, bake_config_bytes};
pub use layout::{ParamsLayout, pack_params, params_layout};

use crate::ir;
use builder::Types;

/// An output language of this back end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Target {
    Wgsl,
    Glsl,
    Hlsl,
    Msl,
    /// SPIR-V binary (little-endian words).
    Spv,
}

impl Target {
    pub const ALL: [Target; 5] = [
        Target::Wgsl,
        Target::Glsl,
        Target::Hlsl,
        Target::Msl,
        Target::Spv,
    ];

    /// The command-line name (`--target NAME`).
    pub fn name(self) -> &'static str {
        match self {
            Target::Wgsl => "wgsl",
            Target::Glsl => "glsl",
            Target::Hlsl => "hlsl",
            Target::Msl => "msl",
            Target::Spv => "spv",
        }
    }

    pub fn from_name(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Text targets produce UTF-8; SPIR-V is binary.
    pub fn is_text(self) -> bool {
        self != Target::Spv
    }

    /// Whether the output always contains the bake kernel (see the module docs).
    pub fn needs_entry_point(self) -> bool {
        matches!(self, Target::Glsl | Target::Spv)
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How to build the module (default: no prefix, group 0, binding 0, no kernel).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// Prepended to every exported name: empty or an identifier without `__`.
    pub prefix: String,
    /// Bind group of every resource.
    pub group: u32,
    /// Binding of the params uniform; the bake kernel uses the next three.
    pub binding: u32,
    /// Add the `bake` compute entry point (`--kernel bake`).
    pub bake_kernel: bool,
    /// The source file's name, for the header comment.
    pub source_name: String,
}

/// Everything that can go wrong in this back end. Each carries a message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WgslError {
    /// The options cannot be honoured (bad prefix, binding overflow, values).
    InvalidOption { message: String },
    /// The IR breaks its own rules (an operand used before its `Eval`, …).
    MalformedIr { message: String },
    /// Valid IR this back end cannot express.
    Unsupported { message: String },
    /// naga's validator rejected the module.
    Validation { message: String },
    /// A naga writer failed.
    Write { target: Target, message: String },
    /// A bug in this back end, caught by its own checks.
    Internal { message: String },
}

impl fmt::Display for WgslError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WgslError::InvalidOption { message } => write!(f, "invalid option: {message}"),
            WgslError::MalformedIr { message } => write!(f, "malformed IR: {message}"),
            WgslError::Unsupported { message } => write!(f, "unsupported: {message}"),
            WgslError::Validation { message } => write!(f, "naga validation failed: {message}"),
            WgslError::Write { target, message } => write!(f, "writing {target} failed: {message}"),
            WgslError::Internal { message } => {
                write!(f, "internal error in the WGSL back end: {message}")
            }
        }
    }
}

impl std::error::Error for WgslError {}

/// An error with its chain of causes, one per `: `.
fn error_chain(error: &dyn std::error::Error) -> String {
    let mut message = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let text = cause.to_string();
        if !message.contains(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
        source = cause.source();
    }
    message
}

/// The prefixed names of everything the module exports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExportNames {
    pub height: String,
    pub height_grad: String,
    pub bump_normal: String,
    pub albedo: String,
    pub params_type: String,
    pub params: String,
    pub bake: String,
    pub bake_config_type: String,
    pub bake_config: String,
    pub bake_heights: String,
    pub bake_normals: String,
    /// The internal hash helper.
    pub hash_permute: String,
}

impl ExportNames {
    pub fn new(prefix: &str) -> Self {
        let name = |base: &str| format!("{prefix}{base}");
        ExportNames {
            height: name("height"),
            height_grad: name("height_grad"),
            bump_normal: name("bump_normal"),
            albedo: name("albedo"),
            params_type: name("Params"),
            params: name("params"),
            bake: name("bake"),
            bake_config_type: name("BakeConfig"),
            bake_config: name("bake_config"),
            bake_heights: name("bake_heights"),
            bake_normals: name("bake_normals"),
            hash_permute: name("wrinkle_hash_permute"),
        }
    }

    fn all(&self) -> Vec<String> {
        [
            &self.height,
            &self.height_grad,
            &self.bump_normal,
            &self.albedo,
            &self.params_type,
            &self.params,
            &self.bake,
            &self.bake_config_type,
            &self.bake_config,
            &self.bake_heights,
            &self.bake_normals,
            &self.hash_permute,
        ]
        .into_iter()
        .cloned()
        .collect()
    }
}

/// The identifier naga's namer derives from `name` before making it unique:
/// leading digits and trailing `_` dropped, runs of `_` collapsed.
fn namer_base(name: &str) -> String {
    let trimmed = name
        .trim_start_matches(|c: char| c.is_ascii_digit())
        .trim_end_matches('_');
    let mut base = String::with_capacity(trimmed.len());
    for c in trimmed.chars() {
        if !(c == '_' && base.ends_with('_')) {
            base.push(c);
        }
    }
    base
}

/// A local's name that cannot take an exported name away. naga names
/// locals before globals and later functions, so a local called
/// `height_grad` would push the function to `height_grad_1`.
pub(super) fn avoid_reserved(name: &str, reserved: &[String]) -> String {
    let name = if name.is_empty() { "local" } else { name };
    let base = namer_base(name);
    if reserved.iter().any(|r| namer_base(r) == base) {
        format!("{name}_local")
    } else {
        name.to_string()
    }
}

fn check_options(opts: &Options) -> Result<(), WgslError> {
    let prefix = &opts.prefix;
    let identifier = prefix
        .chars()
        .next()
        .is_none_or(|c| c.is_ascii_alphabetic() || c == '_')
        && prefix
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !prefix.contains("__");
    if !identifier {
        return Err(WgslError::InvalidOption {
            message: format!(
                "prefix `{prefix}` must be empty or an identifier ([A-Za-z_][A-Za-z0-9_]*, no `__`)"
            ),
        });
    }
    Ok(())
}

/// Where the bake kernel's resources are for `opts`.
pub fn bake_bindings(opts: &Options) -> Result<BakeBindings, WgslError> {
    let next = |k: u32| {
        opts.binding
            .checked_add(k)
            .ok_or_else(|| WgslError::InvalidOption {
                message: format!(
                    "binding {} leaves no room for the bake kernel's bindings {}+1..{}+3",
                    opts.binding, opts.binding, opts.binding
                ),
            })
    };
    Ok(BakeBindings {
        group: opts.group,
        config: next(1)?,
        heights: next(2)?,
        normals: next(3)?,
    })
}

fn check_signature(
    function: &ir::Function,
    expected: &str,
    ret_ty: ir::Type,
) -> Result<(), WgslError> {
    if function.ret_ty != ret_ty {
        return Err(WgslError::MalformedIr {
            message: format!(
                "`{expected}` (IR function `{}`) must return {ret_ty}, not {}",
                function.name, function.ret_ty
            ),
        });
    }
    Ok(())
}

fn uses_hash(module: &ir::Module) -> bool {
    module.functions().any(|f| {
        f.exprs.iter().any(|e| {
            matches!(
                e.kind,
                ir::ExprKind::Builtin(
                    ir::Builtin::Hash | ir::Builtin::Hash2 | ir::Builtin::Hash3,
                    _
                )
            )
        })
    })
}

/// Lowers `module` to a naga module (not yet validated: see [`validate`]).
pub fn to_naga(module: &ir::Module, opts: &Options) -> Result<naga::Module, WgslError> {
    check_options(opts)?;
    check_signature(&module.height, "height", ir::Type::Float)?;
    check_signature(&module.height_grad, "height_grad", ir::Type::Vec3)?;
    if let Some(albedo) = &module.albedo {
        check_signature(albedo, "albedo", ir::Type::Vec3)?;
    }
    let bake = if opts.bake_kernel {
        Some(bake_bindings(opts)?)
    } else {
        None
    };
    let names = ExportNames::new(&opts.prefix);
    let mut out = naga::Module::default();
    let types = Types::new(&mut out.types);

    let params = if module.params.is_empty() {
        None
    } else {
        let layout = params_layout(&module.params);
        let members = module
            .params
            .iter()
            .zip(&layout.offsets)
            .map(|(param, &offset)| StructMember {
                name: Some(param.name.clone()),
                ty: if param.ty == ir::Type::Bool {
                    types.u32
                } else {
                    types.of(param.ty)
                },
                binding: None,
                offset,
            })
            .collect();
        let struct_type = out.types.insert(
            Type {
                name: Some(names.params_type.clone()),
                inner: TypeInner::Struct {
                    members,
                    span: layout.size,
                },
            },
            Span::UNDEFINED,
        );
        let global = out.global_variables.append(
            GlobalVariable {
                name: Some(names.params.clone()),
                space: AddressSpace::Uniform,
                binding: Some(ResourceBinding {
                    group: opts.group,
                    binding: opts.binding,
                }),
                ty: struct_type,
                init: None,
                memory_decorations: naga::MemoryDecorations::empty(),
            },
            Span::UNDEFINED,
        );
        Some((global, module.params.iter().map(|p| p.ty).collect()))
    };

    let hash_permute = if uses_hash(module) {
        let function = kernel::hash_permute(&types, names.hash_permute.clone())?;
        Some(out.functions.append(function, Span::UNDEFINED))
    } else {
        None
    };
    let mut helper_map = helpers::HelperMap::new();
    for (helper, width) in helpers::needed(module) {
        let function = helpers::build(&types, helper, width, &opts.prefix)?;
        helper_map.insert(
            (helper, width),
            out.functions.append(function, Span::UNDEFINED),
        );
    }
    let mut reserved_names = names.all();
    reserved_names.extend(helpers::Helper::all_names(&opts.prefix));
    let globals = lower::Globals {
        params,
        hash_permute,
        helpers: helper_map,
        reserved_names,
    };

    let height = lower::lower_function(&types, &globals, &module.height, names.height.clone())?;
    out.functions.append(height, Span::UNDEFINED);
    let height_grad = lower::lower_function(
        &types,
        &globals,
        &module.height_grad,
        names.height_grad.clone(),
    )?;
    let height_grad = out.functions.append(height_grad, Span::UNDEFINED);
    let bump_normal = kernel::bump_normal(&types, names.bump_normal.clone(), height_grad)?;
    out.functions.append(bump_normal, Span::UNDEFINED);
    if let Some(albedo) = &module.albedo {
        let albedo = lower::lower_function(&types, &globals, albedo, names.albedo.clone())?;
        out.functions.append(albedo, Span::UNDEFINED);
    }
    if let Some(bindings) = bake {
        let bake_names = kernel::BakeNames {
            entry_point: names.bake.clone(),
            config_type: names.bake_config_type.clone(),
            config: names.bake_config.clone(),
            heights: names.bake_heights.clone(),
            normals: names.bake_normals.clone(),
        };
        kernel::add_bake_kernel(&mut out, &types, bake_names, bindings, height_grad)?;
    }
    check::check_module(&out)?;
    Ok(out)
}

/// Validates a naga module with every validation flag (no extra capabilities:
/// the output runs on any WebGPU implementation).
pub fn validate(module: &naga::Module) -> Result<ModuleInfo, WgslError> {
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(module)
        .map_err(|error| WgslError::Validation {
            message: error_chain(&error),
        })
}

/// Formats a constant value for the header (`40`, `(1, 0.5)`).
fn describe_value(value: &ir::ConstValue) -> String {
    match value {
        ir::ConstValue::Bool(b) => b.to_string(),
        ir::ConstValue::Int(i) => i.to_string(),
        ir::ConstValue::Float(c) => match c.as_slice() {
            [x] => x.to_string(),
            components => {
                let parts: Vec<String> = components.iter().map(|x| x.to_string()).collect();
                format!("({})", parts.join(", "))
            }
        },
    }
}

/// WGSL's limit on nested brace-enclosed statements in a function (WGSL
/// §2.4 "Limits"), which naga's and Tint's parsers enforce.
pub const WGSL_MAX_BRACE_NESTING: usize = 127;

/// The deepest `{` nesting of WGSL text that naga wrote (no comments or
/// strings hold braces there).
fn brace_depth(text: &str) -> usize {
    let (mut depth, mut deepest) = (0usize, 0usize);
    for byte in text.bytes() {
        match byte {
            b'{' => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    deepest
}

/// The names naga's WGSL writer gives the members of the params struct, in
/// declaration order: its namer changes some (`loop` → `loop_`, `x_1` →
/// `x_1_`, `__x` → `_x`, and a clash then gets `_1`), so host code that
/// binds by name needs them. Empty without params.
fn wgsl_param_fields(naga_module: &naga::Module, params_type: &str) -> Vec<String> {
    let mut names = naga::FastHashMap::default();
    // The same keyword sets and reserved prefixes as `back::wgsl::Writer`.
    naga::proc::Namer::default().reset(
        naga_module,
        &naga::keywords::wgsl::RESERVED_SET,
        &naga::keywords::wgsl::BUILTIN_IDENTIFIER_SET,
        naga::proc::CaseInsensitiveKeywordSet::empty(),
        &["__", "_naga"],
        &mut names,
    );
    naga_module
        .types
        .iter()
        .find(|(_, ty)| ty.name.as_deref() == Some(params_type))
        .map(|(handle, ty)| match &ty.inner {
            TypeInner::Struct { members, .. } => (0..members.len())
                .filter_map(|index| {
                    let index = u32::try_from(index).ok()?;
                    names
                        .get(&naga::proc::NameKey::StructMember(handle, index))
                        .cloned()
                })
                .collect(),
            _ => Vec::new(),
        })
        .unwrap_or_default()
}

/// The header comment (`//` lines, valid in every text target): the source,
/// the exports, the params' layout and the bake kernel's bindings.
/// `wgsl_fields` are the params struct's member names in WGSL
/// ([`wgsl_param_fields`], empty for other targets); a param whose field is
/// named differently says so.
fn header(module: &ir::Module, target: Target, opts: &Options, wgsl_fields: &[String]) -> String {
    let names = ExportNames::new(&opts.prefix);
    let source: String = if opts.source_name.is_empty() {
        "<input>".into()
    } else {
        opts.source_name
            .chars()
            .map(|c| if c.is_control() { '?' } else { c })
            .collect()
    };
    let mut lines = vec![
        format!(
            "Generated by wrinkle {} from {source} ({target}). Do not edit.",
            env!("CARGO_PKG_VERSION")
        ),
        format!(
            "fn {}(uv: vec2<f32>) -> f32: the height F(u, v)",
            names.height
        ),
        format!(
            "fn {}(uv: vec2<f32>) -> vec3<f32>: (F, dF/du, dF/dv)",
            names.height_grad
        ),
        format!(
            "fn {}(n: vec3<f32>, dpdu: vec3<f32>, dpdv: vec3<f32>, uv: vec2<f32>) -> vec3<f32>: Blinn's bumped normal",
            names.bump_normal
        ),
    ];
    if module.albedo.is_some() {
        lines.push(format!(
            "fn {}(uv: vec2<f32>) -> vec3<f32>: diffuse colour",
            names.albedo
        ));
    }
    if module.params.is_empty() {
        lines.push("No params.".into());
    } else {
        let layout = params_layout(&module.params);
        lines.push(format!(
            "Params: var<uniform> {}: {} at @group({}) @binding({}), {} bytes:",
            names.params, names.params_type, opts.group, opts.binding, layout.size
        ));
        for (index, (param, offset)) in module.params.iter().zip(&layout.offsets).enumerate() {
            let field = match wgsl_fields.get(index) {
                Some(field) if *field != param.name => {
                    format!(" (WGSL field `{field}`)")
                }
                _ => String::new(),
            };
            let range = param
                .range
                .map(|(lo, hi)| format!(" in {}..{}", lo as f32, hi as f32))
                .unwrap_or_default();
            let stored = if param.ty == ir::Type::Bool {
                " (stored as u32 0/1)"
            } else {
                ""
            };
            lines.push(format!(
                "  {}: {} at byte {offset}{stored}{field}, default {}{range}",
                param.name,
                param.ty,
                describe_value(&param.default)
            ));
        }
    }
    let with_kernel = opts.bake_kernel || target.needs_entry_point();
    if let (true, Ok(b)) = (with_kernel, bake_bindings(opts)) {
        lines.push(format!(
            "Bake kernel: @compute @workgroup_size(8, 8, 1) fn {}, dispatch ceil(W/8) x ceil(H/8); in @group({}):",
            names.bake, b.group
        ));
        lines.push(format!(
            "  @binding({}) var<uniform> {}: {} {{ width: u32, height: u32, scale: f32, convention: u32 (0 OpenGL, 1 DirectX) }}",
            b.config, names.bake_config, names.bake_config_type
        ));
        lines.push(format!(
            "  @binding({}) {}: array<f32>, F of pixel (i, j) at j*width + i, row 0 at the top (v = 1 - (j + 0.5)/height)",
            b.heights, names.bake_heights
        ));
        lines.push(format!(
            "  @binding({}) {}: array<u32>, the tangent-space normal as RGBA8 (red in the low byte)",
            b.normals, names.bake_normals
        ));
    }
    let mut text = String::new();
    for line in lines {
        text.push_str("// ");
        text.push_str(&line);
        text.push('\n');
    }
    text.push('\n');
    text
}

fn write_error(target: Target) -> impl Fn(&dyn std::error::Error) -> WgslError {
    move |error| WgslError::Write {
        target,
        message: error_chain(error),
    }
}

/// The WGSL text of a compiled program: built as a `naga::Module`,
/// validated with every flag, written by naga's WGSL back end, with the
/// [`header`] comment first. What it exports, and where the params uniform
/// and the bake kernel's buffers are bound, is described in the module docs
/// and in the header; `opts` sets the name prefix, the `@group`/`@binding`
/// and whether the bake kernel is included. Same as [`write`](fn@write) with
/// [`Target::Wgsl`].
///
/// ```
/// use wrinkle_compiler::back::wgsl::{self, Options};
///
/// let compiled = wrinkle_compiler::compile(
///     "param amp: float = 0.1;\n\
///      fn height(u: float, v: float) -> float { return amp * u * v; }",
///     "product.bump",
/// )
/// .unwrap();
/// let opts = Options { prefix: "product_".into(), group: 1, ..Options::default() };
/// let text = wgsl::write_wgsl(&compiled.module, &opts).unwrap();
/// assert!(text.contains("fn product_height_grad(uv: vec2<f32>) -> vec3<f32>"));
/// assert!(text.contains("@group(1) @binding(0)"));
/// // The output is valid WGSL for naga's front end too.
/// naga::front::wgsl::parse_str(&text).unwrap();
/// ```
pub fn write_wgsl(module: &ir::Module, opts: &Options) -> Result<String, WgslError> {
    let bytes = write(module, Target::Wgsl, opts)?;
    String::from_utf8(bytes).map_err(|e| WgslError::Internal {
        message: format!("the WGSL writer produced invalid UTF-8: {e}"),
    })
}

/// Builds, validates and writes `module` for `target`. Text targets are
/// UTF-8 with the [`header`] comment first; SPIR-V is little-endian words.
/// GLSL and SPIR-V always include the bake kernel (see the module docs).
///
/// ```
/// use wrinkle_compiler::back::wgsl::{self, Options, Target};
///
/// let compiled = wrinkle_compiler::compile(
///     "fn height(u: float, v: float) -> float { return sin(u) * v; }",
///     "wave.bump",
/// )
/// .unwrap();
/// let glsl = wgsl::write(&compiled.module, Target::Glsl, &Options::default()).unwrap();
/// assert!(String::from_utf8(glsl).unwrap().contains("#version 450"));
/// let spirv = wgsl::write(&compiled.module, Target::Spv, &Options::default()).unwrap();
/// assert_eq!(spirv[..4], 0x0723_0203u32.to_le_bytes());
/// ```
pub fn write(module: &ir::Module, target: Target, opts: &Options) -> Result<Vec<u8>, WgslError> {
    // The lowering and naga's validator and writers recurse over the
    // program's nesting, up to `MAX_INLINED_DEPTH` levels.
    crate::stack::on_deep_stack(|| write_on_this_thread(module, target, opts))
}

fn write_on_this_thread(
    module: &ir::Module,
    target: Target,
    opts: &Options,
) -> Result<Vec<u8>, WgslError> {
    let mut opts = opts.clone();
    if target.needs_entry_point() {
        opts.bake_kernel = true;
    }
    let naga_module = to_naga(module, &opts)?;
    let info = validate(&naga_module)?;
    let failed = write_error(target);
    let names = ExportNames::new(&opts.prefix);
    let text = match target {
        Target::Wgsl => {
            let text = naga::back::wgsl::write_string(
                &naga_module,
                &info,
                naga::back::wgsl::WriterFlags::empty(),
            )
            .map_err(|e| failed(&e))?;
            let depth = brace_depth(&text);
            if depth > WGSL_MAX_BRACE_NESTING {
                return Err(WgslError::Unsupported {
                    message: format!(
                        "the shader nests {depth} blocks deep in WGSL, past the {WGSL_MAX_BRACE_NESTING} \
                         that WGSL allows in a function (naga's and browsers' parsers refuse it): \
                         nested `if`s and `for` loops count, across inlined calls; flatten the \
                         deepest nesting (the CPU back ends have no such limit)"
                    ),
                });
            }
            let surface = ["uv"];
            let normal = ["n", "dpdu", "dpdv", "uv"];
            rename::canonical_argument_names(
                &text,
                &[
                    rename::Export {
                        name: &names.height,
                        arguments: &surface,
                    },
                    rename::Export {
                        name: &names.height_grad,
                        arguments: &surface,
                    },
                    rename::Export {
                        name: &names.bump_normal,
                        arguments: &normal,
                    },
                    rename::Export {
                        name: &names.albedo,
                        arguments: &surface,
                    },
                ],
            )
        }
        Target::Glsl => {
            use naga::back::glsl;
            let mut binding_map = glsl::BindingMap::default();
            for (_, global) in naga_module.global_variables.iter() {
                if let Some(binding) = global.binding
                    && let Ok(slot) = u8::try_from(binding.binding)
                {
                    binding_map.insert(binding, slot);
                }
            }
            let options = glsl::Options {
                version: glsl::Version::Desktop(450),
                writer_flags: glsl::WriterFlags::INCLUDE_UNUSED_ITEMS,
                binding_map,
                zero_initialize_workgroup_memory: true,
            };
            let pipeline = glsl::PipelineOptions {
                shader_stage: naga::ShaderStage::Compute,
                entry_point: names.bake.clone(),
                multiview: None,
            };
            let mut text = String::new();
            let mut writer = glsl::Writer::new(
                &mut text,
                &naga_module,
                &info,
                &options,
                &pipeline,
                naga::proc::BoundsCheckPolicies::default(),
            )
            .map_err(|e| failed(&e))?;
            writer.write().map_err(|e| failed(&e))?;
            text
        }
        Target::Hlsl => {
            use naga::back::hlsl;
            let options = hlsl::Options::default();
            let pipeline = hlsl::PipelineOptions::default();
            let mut text = String::new();
            let mut writer = hlsl::Writer::new(&mut text, &options, &pipeline);
            writer
                .write(&naga_module, &info, None)
                .map_err(|e| failed(&e))?;
            text
        }
        Target::Msl => {
            use naga::back::msl;
            let options = msl::Options {
                lang_version: (2, 0),
                ..msl::Options::default()
            };
            let pipeline = msl::PipelineOptions::default();
            msl::write_string(&naga_module, &info, &options, &pipeline)
                .map_err(|e| failed(&e))?
                .0
        }
        Target::Spv => {
            use naga::back::spv;
            let options = spv::Options {
                flags: spv::WriterFlags::DEBUG
                    | spv::WriterFlags::ADJUST_COORDINATE_SPACE
                    | spv::WriterFlags::LABEL_VARYINGS
                    | spv::WriterFlags::CLAMP_FRAG_DEPTH,
                ..spv::Options::default()
            };
            let words =
                spv::write_vec(&naga_module, &info, &options, None).map_err(|e| failed(&e))?;
            return Ok(words.iter().flat_map(|w| w.to_le_bytes()).collect());
        }
    };
    // Other targets name their fields their own way; the header claims
    // nothing for them.
    let fields = if target == Target::Wgsl {
        wgsl_param_fields(&naga_module, &names.params_type)
    } else {
        Vec::new()
    };
    let mut output = header(module, target, &opts, &fields);
    output.push_str(&text);
    Ok(output.into_bytes())
}
