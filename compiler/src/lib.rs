//! The Wrinkle compiler: `.bump` source → typed IR → (autodiff) → back ends.
//!
//! A `.bump` file defines a height function F(u, v) for bump mapping.
//! [`compile`] parses and checks it, differentiates it by forward-mode
//! automatic differentiation into `height_grad = (F, F_u, F_v)`, and
//! optimises the result into a [`Compiled`] shader. From there:
//!
//! - [`Compiled::params`] describes the shader's `param`s (name, type,
//!   default, range); [`Compiled::default_params`] and
//!   [`Compiled::set_param`] build the values to evaluate with.
//! - [`Compiled::to_wgsl`] and [`Compiled::emit`] write WGSL, GLSL, HLSL,
//!   MSL or SPIR-V through naga ([`back::wgsl`] documents what the module
//!   exports and its binding layout); [`Compiled::params_layout`] and
//!   [`back::wgsl::pack_params`] give the bytes of the params uniform.
//! - [`Compiled::eval_grad`] evaluates with the reference interpreter. For
//!   fast batch evaluation compile [`Compiled::module`] to native code with
//!   the `wrinkle-runtime` crate (`wrinkle_runtime::jit::JitShader`).
//! - A failed compile is a [`CompileError`]: its [`diagnostics`](CompileError::diagnostics)
//!   are data (severity, message, labelled spans, help, notes;
//!   [`diag::Diagnostic::location`] resolves a span to file, line and
//!   column) and [`CompileError::render`] prints them like rustc.
//!
//! The crate does no I/O and never panics: callers hand it source text and
//! get values or diagnostics back. The language is described in the
//! project's `docs/language.md`.
//!
//! # Example
//!
//! ```
//! use wrinkle_compiler::back::wgsl::{self, Target};
//! use wrinkle_compiler::ir::{ConstValue, Type};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let source = r#"
//!     param freq: float = 40.0 in 1.0..200.0;
//!     param centre: vec2 = vec2(0.5, 0.5);
//!     param rings: int = 3 in 1..8;
//!
//!     fn height(u: float, v: float) -> float {
//!         let d = length(vec2(u, v) - centre);
//!         return 0.01 * sin(d * freq) * float(rings);
//!     }
//! "#;
//! let shader = wrinkle_compiler::compile(source, "ripples.bump")?;
//!
//! // Params, in declaration order.
//! let names: Vec<&str> = shader.params().iter().map(|p| p.name.as_str()).collect();
//! assert_eq!(names, ["freq", "centre", "rings"]);
//! let freq = shader.param("freq").ok_or("no param freq")?;
//! assert_eq!(freq.ty, Type::Float);
//! assert_eq!(freq.default, ConstValue::Float(vec![40.0]));
//! assert_eq!(freq.range, Some((1.0, 200.0)));
//! assert_eq!(shader.param("centre").map(|p| p.ty), Some(Type::Vec2));
//!
//! // Values: the defaults, then overrides (checked against type and range).
//! let mut values = shader.default_params();
//! shader.set_param(&mut values, "freq", ConstValue::Float(vec![20.0]))?;
//! shader.set_param_text(&mut values, "centre", "0.25,0.75")?;
//! assert!(shader.set_param_text(&mut values, "rings", "9").is_err()); // outside 1..8
//!
//! // (F, F_u, F_v) from the reference interpreter.
//! let [f, f_u, f_v] = shader.eval_grad(&values, 0.25, 0.75)?;
//! assert_eq!([f, f_u, f_v], [0.0, 0.0, 0.0]); // the centre: d = 0, and length's kink has tangent 0
//! let [_, f_u, _] = shader.eval_grad(&values, 0.5, 0.75)?;
//! assert!((f_u - 0.01 * 3.0 * 20.0 * (20.0f32 * 0.25).cos()).abs() < 1e-5);
//!
//! // WGSL, validated by naga; names carry the prefix.
//! let options = wgsl::Options {
//!     prefix: "ripples_".into(),
//!     ..wgsl::Options::default()
//! };
//! let wgsl_text = shader.to_wgsl(&options)?;
//! assert!(wgsl_text.contains("fn ripples_height_grad(uv: vec2<f32>) -> vec3<f32>"));
//! assert!(wgsl_text.contains("struct ripples_Params"));
//!
//! // The params uniform: WGSL layout (vec2 aligned to 8), bytes to upload.
//! let layout = shader.params_layout();
//! assert_eq!((layout.offsets.clone(), layout.size), (vec![0, 8, 16], 24));
//! let bytes = wgsl::pack_params(shader.params(), &values)?;
//! assert_eq!(bytes.get(0..4), Some(&20.0f32.to_le_bytes()[..]));
//!
//! // The same module in other shading languages.
//! let glsl = shader.emit_text(Target::Glsl, &options)?;
//! assert!(glsl.contains("#version 450 core"));
//! let spirv = shader.emit(Target::Spv, &options)?;
//! assert_eq!(spirv.get(0..4), Some(&0x0723_0203u32.to_le_bytes()[..]));
//! # Ok(())
//! # }
//! ```
//!
//! # Diagnostics
//!
//! ```
//! use wrinkle_compiler::diag::Severity;
//!
//! let source = "fn height(u: float, v: float) -> float {\n    return u * scale;\n}\n";
//! let error = wrinkle_compiler::compile(source, "typo.bump").unwrap_err();
//!
//! // As data: one error, located at `scale` (line 2, column 16).
//! let diagnostic = &error.diagnostics[0];
//! assert_eq!(diagnostic.severity, Severity::Error);
//! assert!(diagnostic.message.contains("scale"));
//! let at = diagnostic.location(&error.sources).unwrap();
//! assert_eq!((at.file.as_str(), at.line, at.column), ("typo.bump", 2, 16));
//! assert_eq!((at.end_line, at.end_column), (2, 21));
//!
//! // As text, like rustc (also what `Display` prints).
//! let text = error.render();
//! assert!(text.starts_with("error: "));
//! assert!(text.contains("--> typo.bump:2:16"));
//! assert_eq!(text, error.to_string());
//! ```
//!
//! # Layout
//!
//! Phases live in folders after naga's layout: `front/` (lexer, parser, AST,
//! semantic analysis and lowering to IR), `ir/` (the IR and its printer),
//! `valid/` (the IR verifier), `proc/` (IR→IR passes: autodiff, folding),
//! `interp/` (the reference interpreter), `back/` (WGSL via naga, Cranelift).

pub mod back;
pub mod diag;
pub mod front;
pub mod interp;
pub mod ir;
pub mod numeric;
pub mod params;
pub mod prelude;
pub mod proc;
pub mod stack;
pub mod valid;

use diag::{Diagnostic, SourceMap};
use ir::Span;

/// The largest source file accepted (SPEC §8).
pub const MAX_SOURCE_BYTES: usize = 1 << 20;

/// A successfully compiled shader (see the [crate example](crate#example)).
#[derive(Clone, Debug)]
pub struct Compiled {
    /// The params and the flat, optimised entry points every back end
    /// consumes: `height`, `height_grad` (autodiff) and `albedo`.
    pub module: ir::Module,
    /// The files spans point into (for rendering later diagnostics).
    pub sources: SourceMap,
}

impl Compiled {
    /// The WGSL module of this program (see [`back::wgsl::write_wgsl`]).
    ///
    /// ```
    /// let compiled = wrinkle_compiler::compile(
    ///     "fn height(u: float, v: float) -> float { return u * v; }",
    ///     "product.bump",
    /// )
    /// .unwrap();
    /// let wgsl = compiled.to_wgsl(&Default::default()).unwrap();
    /// assert!(wgsl.contains("fn height(uv: vec2<f32>) -> f32"));
    /// assert!(wgsl.contains("fn bump_normal("));
    /// ```
    pub fn to_wgsl(&self, opts: &back::wgsl::Options) -> Result<String, back::wgsl::WgslError> {
        back::wgsl::write_wgsl(&self.module, opts)
    }

    /// This program for any naga target: WGSL, GLSL, HLSL and MSL as UTF-8
    /// text, SPIR-V as little-endian words (see [`back::wgsl::write`]).
    pub fn to_target(
        &self,
        target: back::wgsl::Target,
        opts: &back::wgsl::Options,
    ) -> Result<Vec<u8>, back::wgsl::WgslError> {
        back::wgsl::write(&self.module, target, opts)
    }
}

/// Compilation failed: the diagnostics, and the files they point into.
///
/// `Display` prints [`CompileError::render`]'s text.
#[derive(Clone, Debug)]
pub struct CompileError {
    /// At least one, errors first in source order of discovery.
    pub diagnostics: Vec<Diagnostic>,
    /// The user's file and the prelude's, to resolve spans with
    /// ([`Diagnostic::location`]) and render them.
    pub sources: SourceMap,
}

/// A param value the shader cannot take (wrong name, type or range).
pub use params::ParamError;

impl Compiled {
    /// The shader's params in declaration order.
    pub fn params(&self) -> &[ir::Param] {
        &self.module.params
    }

    /// The param called `name`, if any.
    pub fn param(&self, name: &str) -> Option<&ir::Param> {
        self.module.params.iter().find(|p| p.name == name)
    }

    /// Whether the source defines `fn albedo(u, v) -> vec3`.
    pub fn has_albedo(&self) -> bool {
        self.module.albedo.is_some()
    }

    /// Every param at its declared default.
    pub fn default_params(&self) -> ir::ParamValues {
        ir::ParamValues::defaults(&self.module)
    }

    /// Sets param `name` in `values` to `value`, which must have the
    /// param's type (a `vecN` is `ConstValue::Float` of N components), be
    /// finite and lie in its declared range.
    pub fn set_param(
        &self,
        values: &mut ir::ParamValues,
        name: &str,
        value: ir::ConstValue,
    ) -> Result<(), ParamError> {
        if values.values.len() != self.module.params.len() {
            return Err(ParamError::ForeignValues {
                params: self.module.params.len(),
                values: values.values.len(),
            });
        }
        let Some(index) = self.module.params.iter().position(|p| p.name == name) else {
            return Err(ParamError::Unknown {
                name: name.to_string(),
                valid: params::describe_params(&self.module.params),
            });
        };
        let (Some(param), Some(slot)) =
            (self.module.params.get(index), values.values.get_mut(index))
        else {
            return Err(ParamError::ForeignValues {
                params: self.module.params.len(),
                values: values.values.len(),
            });
        };
        let text = || match &value {
            ir::ConstValue::Bool(b) => b.to_string(),
            ir::ConstValue::Int(i) => i.to_string(),
            ir::ConstValue::Float(c) => c
                .iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(","),
        };
        if value.ty() != param.ty {
            return Err(ParamError::BadValue {
                name: param.name.clone(),
                ty: param.ty,
                value: text(),
            });
        }
        let components: Vec<f64> = match &value {
            ir::ConstValue::Bool(_) => Vec::new(),
            ir::ConstValue::Int(i) => vec![f64::from(*i)],
            ir::ConstValue::Float(c) => c.iter().map(|&x| f64::from(x)).collect(),
        };
        if components.iter().any(|x| !x.is_finite()) {
            return Err(ParamError::NotFinite {
                name: param.name.clone(),
                value: text(),
            });
        }
        if let Some((lo, hi)) = param.range
            && components.iter().any(|x| !(lo..=hi).contains(x))
        {
            return Err(ParamError::OutOfRange {
                name: param.name.clone(),
                value: text(),
                lo,
                hi,
            });
        }
        *slot = value;
        Ok(())
    }

    /// Sets param `name` from text as the CLI's `--param NAME=VALUE` does
    /// (`0.5`, `3`, vectors as `x,y,z`; one number splats), with the same checks.
    pub fn set_param_text(
        &self,
        values: &mut ir::ParamValues,
        name: &str,
        value: &str,
    ) -> Result<(), ParamError> {
        params::apply_assignment(&self.module, values, &format!("{name}={value}"))
    }

    /// `(F, F_u, F_v)` at `(u, v)` from the reference interpreter.
    pub fn eval_grad(
        &self,
        values: &ir::ParamValues,
        u: f32,
        v: f32,
    ) -> Result<[f32; 3], interp::InterpError> {
        eval_grad(&self.module, values, u, v)
    }

    /// Byte offsets and size of the WGSL `Params` uniform struct.
    pub fn params_layout(&self) -> back::wgsl::ParamsLayout {
        back::wgsl::params_layout(&self.module.params)
    }

    /// The shader in a text target (WGSL, GLSL, HLSL, MSL).
    pub fn emit_text(
        &self,
        target: back::wgsl::Target,
        options: &back::wgsl::Options,
    ) -> Result<String, back::wgsl::WgslError> {
        if !target.is_text() {
            return Err(back::wgsl::WgslError::InvalidOption {
                message: format!("{target} is a binary target: use `Compiled::emit`"),
            });
        }
        let bytes = self.emit(target, options)?;
        String::from_utf8(bytes).map_err(|e| back::wgsl::WgslError::Internal {
            message: format!("the {target} writer produced invalid UTF-8: {e}"),
        })
    }

    /// The shader in any target, as bytes (SPIR-V: little-endian words).
    pub fn emit(
        &self,
        target: back::wgsl::Target,
        options: &back::wgsl::Options,
    ) -> Result<Vec<u8>, back::wgsl::WgslError> {
        back::wgsl::write(&self.module, target, options)
    }
}

impl CompileError {
    /// The diagnostics rendered like rustc's.
    pub fn render(&self) -> String {
        diag::render(&self.diagnostics, &self.sources)
    }
}

impl std::fmt::Display for CompileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::error::Error for CompileError {}

fn internal(message: String, span: Span) -> Diagnostic {
    Diagnostic::error(
        format!("internal compiler error: {message}"),
        span,
        "while compiling this",
    )
    .with_note("this is a bug in Wrinkle; please report it with the file that caused it")
}

/// Compiles raw bytes (checked to be UTF-8 and within the size limit), as
/// read from a file; `file_name` is what diagnostics call it.
pub fn compile_bytes(bytes: &[u8], file_name: &str) -> Result<Compiled, CompileError> {
    match std::str::from_utf8(bytes) {
        Ok(text) => compile(text, file_name),
        Err(e) => {
            let valid = e.valid_up_to();
            let text = String::from_utf8_lossy(bytes.get(..valid).unwrap_or(&[])).into_owned();
            let span = Span::new(valid, valid);
            let d = Diagnostic::error("the file is not valid UTF-8", span, "invalid byte here")
                .with_note(format!("byte offset {valid}; .bump files must be UTF-8"));
            Err(CompileError {
                diagnostics: vec![d],
                sources: SourceMap::new(file_name, &text),
            })
        }
    }
}

/// The error for a source over [`MAX_SOURCE_BYTES`] (`size` says how large:
/// `"5242880 bytes"`), at 1:1 of `file_name`, for callers that refuse a
/// file before reading it whole, as `compile` itself says it.
pub fn source_too_large(file_name: &str, size: &str) -> CompileError {
    let d = Diagnostic::error(
        format!("source file too large: {size} (the limit is 1 MiB)"),
        Span::new(0, 0),
        "this file",
    );
    CompileError {
        diagnostics: vec![d],
        sources: SourceMap::new(file_name, ""),
    }
}

/// Compiles one `.bump` source: parse, check, lower, differentiate, optimise.
///
/// `file_name` only names the file in diagnostics. A leading byte-order
/// mark is ignored. Every problem is a diagnostic in the error, never a panic.
pub fn compile(source: &str, file_name: &str) -> Result<Compiled, CompileError> {
    let source = source.strip_prefix('\u{feff}').unwrap_or(source);
    let mut sources = SourceMap::new(file_name, source);
    let fail = |diagnostics: Vec<Diagnostic>, sources: &SourceMap| CompileError {
        diagnostics,
        sources: sources.clone(),
    };
    if source.len() > MAX_SOURCE_BYTES {
        return Err(source_too_large(
            file_name,
            &format!("{} bytes", source.len()),
        ));
    }
    let mut base = diag::PRELUDE_BASE;
    let mut prelude_bases = Vec::new();
    for (name, text) in prelude::FILES {
        sources.add(name, text, base);
        prelude_bases.push(base);
        base = base.saturating_add(text.len() as u32 + 1);
    }
    let user = front::parser::parse(source, 0).map_err(|d| fail(d, &sources))?;
    let mut prelude_files = Vec::new();
    for ((_, text), &b) in prelude::FILES.iter().zip(&prelude_bases) {
        prelude_files.push(front::parser::parse(text, b).map_err(|d| fail(d, &sources))?);
    }
    let mut files = vec![front::sema::ParsedFile {
        file: &user,
        is_prelude: false,
    }];
    files.extend(prelude_files.iter().map(|f| front::sema::ParsedFile {
        file: f,
        is_prelude: true,
    }));
    let whole = Span::new(0, source.len());
    // Lowering inlines every call, so from here on the depth is the
    // program's across calls, not one function's: a deep stack for it.
    let module = stack::on_deep_stack(|| {
        let analysed = front::sema::analyse(&files, whole)?;
        finish(analysed).map_err(|d| vec![d])
    })
    .map_err(|d| fail(d, &sources))?;
    Ok(Compiled { module, sources })
}

/// Verifies, optimises and differentiates the lowered entry points.
fn finish(a: front::sema::Analysed) -> Result<ir::Module, Diagnostic> {
    let verify = |f: &ir::Function, stage: &str| {
        valid::validate_function(f)
            .map_err(|e| internal(format!("invalid IR after {stage}: {e}"), f.span))
    };
    let mut height = a.height;
    verify(&height, "lowering")?;
    proc::opt::optimize(&mut height);
    verify(&height, "optimisation")?;
    let mut height_grad = proc::autodiff::differentiate(&height)
        .map_err(|e| internal(format!("autodiff: {e}"), height.span))?;
    verify(&height_grad, "autodiff")?;
    proc::opt::optimize(&mut height_grad);
    verify(&height_grad, "optimisation of the gradient")?;
    let albedo = match a.albedo {
        Some(mut f) => {
            verify(&f, "lowering")?;
            proc::opt::optimize(&mut f);
            verify(&f, "optimisation")?;
            Some(f)
        }
        None => None,
    };
    let module = ir::Module {
        params: a.params,
        height,
        height_grad,
        albedo,
    };
    valid::validate_module(&module)
        .map_err(|e| internal(format!("invalid module: {e}"), module.height.span))?;
    Ok(module)
}

/// Evaluates `(F, F_u, F_v)` at one point with the reference interpreter
/// (the oracle every back end is tested against; see [`Compiled::eval_grad`]).
pub fn eval_grad(
    module: &ir::Module,
    params: &ir::ParamValues,
    u: f32,
    v: f32,
) -> Result<[f32; 3], interp::InterpError> {
    let out = interp::eval(
        &module.height_grad,
        params,
        &[interp::Value::Float(u), interp::Value::Float(v)],
    )?;
    let c = out.components();
    Ok([
        c.first().copied().unwrap_or(f32::NAN),
        c.get(1).copied().unwrap_or(f32::NAN),
        c.get(2).copied().unwrap_or(f32::NAN),
    ])
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;
    use ir::ConstValue;

    const SHADER: &str = "param k: float = 1.0 in 0.0..2.0;\nparam n: int = 3;\n\
                          fn height(u: float, v: float) -> float { return k * u + float(n); }";

    #[test]
    fn set_param_checks_name_type_finiteness_range_and_owner() {
        let shader = compile(SHADER, "t.bump").unwrap();
        let mut values = shader.default_params();
        shader
            .set_param(&mut values, "k", ConstValue::Float(vec![1.5]))
            .unwrap();
        assert_eq!(values.values[0], ConstValue::Float(vec![1.5]));
        let err = |r: Result<(), ParamError>| r.unwrap_err();
        assert!(matches!(
            err(shader.set_param(&mut values, "q", ConstValue::Int(1))),
            ParamError::Unknown { .. }
        ));
        assert!(matches!(
            err(shader.set_param(&mut values, "n", ConstValue::Float(vec![1.0]))),
            ParamError::BadValue { .. }
        ));
        assert!(matches!(
            err(shader.set_param(&mut values, "k", ConstValue::Float(vec![f32::NAN]))),
            ParamError::NotFinite { .. }
        ));
        assert!(matches!(
            err(shader.set_param(&mut values, "k", ConstValue::Float(vec![2.5]))),
            ParamError::OutOfRange { .. }
        ));
        let mut foreign = ir::ParamValues { values: Vec::new() };
        let e = err(shader.set_param(&mut foreign, "k", ConstValue::Float(vec![1.0])));
        assert!(
            e.to_string()
                .contains("0 param value(s) for a shader with 2"),
            "{e}"
        );
        // Refused values leave the old ones in place.
        assert_eq!(values.values[0], ConstValue::Float(vec![1.5]));
        assert_eq!(
            shader.eval_grad(&values, 2.0, 0.0).unwrap(),
            [6.0, 1.5, 0.0]
        );
    }

    #[test]
    fn emit_text_refuses_binary_targets() {
        let shader = compile(SHADER, "t.bump").unwrap();
        let options = back::wgsl::Options::default();
        assert!(shader.emit_text(back::wgsl::Target::Spv, &options).is_err());
        assert!(
            !shader
                .emit(back::wgsl::Target::Spv, &options)
                .unwrap()
                .is_empty()
        );
        assert!(shader.to_wgsl(&options).unwrap().contains("fn height("));
    }
}
