//! The Wrinkle compiler: `.bump` source → typed IR → (autodiff) → back ends.
//!
//! Phases live in folders after naga's layout: `front/` (lexer, parser, AST,
//! semantic analysis and lowering to IR), `ir/` (the IR and its printer),
//! `valid/` (the IR verifier), `proc/` (IR→IR passes: autodiff, folding),
//! `interp/` (the reference interpreter), `back/` (WGSL via naga, Cranelift).
//! The crate does no I/O: callers hand it source text and get values back.
//!
//! ```
//! let compiled = wrinkle_compiler::compile(
//!     "fn height(u: float, v: float) -> float { return u * v; }",
//!     "product.bump",
//! ).unwrap();
//! let params = wrinkle_compiler::ir::ParamValues::defaults(&compiled.module);
//! let grad = wrinkle_compiler::eval_grad(&compiled.module, &params, 0.5, 0.25).unwrap();
//! assert_eq!(grad, [0.125, 0.25, 0.5]);
//! ```

pub mod back;
pub mod diag;
pub mod front;
pub mod interp;
pub mod ir;
pub mod numeric;
pub mod params;
pub mod prelude;
pub mod proc;
pub mod valid;

use diag::{Diagnostic, SourceMap};
use ir::Span;

/// The largest source file accepted (SPEC §8).
pub const MAX_SOURCE_BYTES: usize = 1 << 20;

/// A successfully compiled shader.
#[derive(Clone, Debug)]
pub struct Compiled {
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
#[derive(Clone, Debug)]
pub struct CompileError {
    pub diagnostics: Vec<Diagnostic>,
    pub sources: SourceMap,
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

/// Compiles raw bytes (checked to be UTF-8 and within the size limit).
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

/// Compiles one `.bump` source: parse, check, lower, differentiate, optimise.
pub fn compile(source: &str, file_name: &str) -> Result<Compiled, CompileError> {
    let source = source.strip_prefix('\u{feff}').unwrap_or(source);
    let mut sources = SourceMap::new(file_name, source);
    let fail = |diagnostics: Vec<Diagnostic>, sources: &SourceMap| CompileError {
        diagnostics,
        sources: sources.clone(),
    };
    if source.len() > MAX_SOURCE_BYTES {
        let d = Diagnostic::error(
            format!(
                "source file too large: {} bytes (the limit is 1 MiB)",
                source.len()
            ),
            Span::new(0, 0),
            "this file",
        );
        return Err(fail(vec![d], &SourceMap::new(file_name, "")));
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
    let analysed = front::sema::analyse(&files, whole).map_err(|d| fail(d, &sources))?;
    let module = finish(analysed).map_err(|d| fail(vec![d], &sources))?;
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

/// Evaluates `(F, F_u, F_v)` at one point with the reference interpreter.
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
