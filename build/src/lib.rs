//! Build-time compilation of `.bump` shaders, for a crate's `build.rs`.
//!
//! [`build`] compiles every `.bump` file under a folder into `OUT_DIR`:
//!
//! - `<name>.wgsl`: the WGSL module (validated by naga) that
//!   `wrinkle compile` would write, exporting `height`, `height_grad`,
//!   `bump_normal`, `albedo` and the `Params` uniform (see
//!   `wrinkle_compiler::back::wgsl` for the exports and bindings);
//! - `<name>_params.rs`: Rust to `include!`, holding `<NAME>_WGSL` (the same
//!   WGSL as a `&str`) and, when the shader has params, a
//!   `#[repr(C)]` [`bytemuck::Pod`](https://docs.rs/bytemuck) struct
//!   `<Name>Params` whose bytes *are* the WGSL uniform: fields in
//!   declaration order at the offsets of WGSL's uniform layout (a `vec3`
//!   aligned to 16, a following `float` packed into its last 4 bytes),
//!   explicit `_padN` fields in the gaps, the size rounded up to a multiple
//!   of 16, and `Default` giving the declared defaults. Compile-time
//!   assertions in the generated code check every offset and the size.
//!
//! `<name>` is the file stem (`-` becomes `_`), `<Name>` its CamelCase form.
//! [`build`] prints `cargo:rerun-if-changed` for the folder, so cargo reruns
//! the script when a shader changes or a new one appears; on a compile
//! error it prints the rendered diagnostic (rustc style, with file, line,
//! column and the underlined source) and fails the build.
//!
//! # Example
//!
//! `build.rs` (with `wrinkle-build` in `[build-dependencies]`):
//!
//! ```no_run
//! // In `fn main()` of build.rs: every shaders/*.bump into OUT_DIR.
//! wrinkle_build::build("shaders");
//! ```
//!
//! `src/main.rs` (with `bytemuck` and its `derive` feature in
//! `[dependencies]`), for `shaders/ripples.bump` declaring
//! `param freq: float = 40.0;` and `param amp: float = 0.01;`:
//!
//! ```ignore
//! mod ripples {
//!     include!(concat!(env!("OUT_DIR"), "/ripples_params.rs"));
//! }
//!
//! let params = ripples::RipplesParams { freq: 80.0, ..Default::default() };
//! let shader_source = format!("{}\n{}", ripples::RIPPLES_WGSL, MY_FRAGMENT_SHADER);
//! // A uniform buffer at @group(0) @binding(0) holding `params.as_bytes()`.
//! queue.write_buffer(&uniform_buffer, 0, bytemuck::bytes_of(&params));
//! ```
//!
//! [`compile_dir`] does the same work without cargo directives or exiting,
//! for tools and tests.

use std::collections::HashSet;
use std::fmt;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use wrinkle_compiler::back::wgsl::{self, ParamsLayout, Target};
use wrinkle_compiler::ir::{ConstValue, Param, Type};

/// How shaders are compiled (default: no prefix, group 0, binding 0, no
/// bake kernel).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// Prefix every WGSL export with `<name>_` (`ripples_height`,
    /// `ripples_Params`, …), so several shaders can share one WGSL module.
    pub prefix_with_name: bool,
    /// Bind group of the params uniform (and the bake kernel's resources).
    pub group: u32,
    /// Binding of the params uniform.
    pub binding: u32,
    /// Add the `bake` compute entry point.
    pub bake_kernel: bool,
}

/// One compiled shader and where its outputs went.
#[derive(Clone, Debug, PartialEq)]
pub struct Compiled {
    /// The file stem as an identifier: `hex-tiles.bump` → `hex_tiles`.
    pub name: String,
    pub source: PathBuf,
    /// `OUT_DIR/<name>.wgsl`.
    pub wgsl: PathBuf,
    /// `OUT_DIR/<name>_params.rs`.
    pub rust: PathBuf,
    /// `<Name>Params`, or `None` when the shader has no params (no struct).
    pub struct_name: Option<String>,
    /// `<NAME>_WGSL`, the constant holding the WGSL text.
    pub wgsl_const: String,
    /// The params, in declaration order.
    pub params: Vec<Param>,
    /// The WGSL uniform layout (`size` before the Rust struct's rounding to 16).
    pub layout: ParamsLayout,
}

/// Why a build failed. `Display` is the message to show (for a compile
/// error, the rendered diagnostics).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BuildError {
    /// Reading a shader or writing an output failed.
    Io { path: PathBuf, message: String },
    /// The file name cannot name a Rust module, or two files share a name.
    Name { path: PathBuf, message: String },
    /// The shader does not compile; `rendered` is the rustc-style text.
    Compile { path: PathBuf, rendered: String },
    /// The WGSL back end failed (an invalid option or a compiler bug).
    Backend { path: PathBuf, message: String },
    /// Several files failed; each error in file order.
    Multiple(Vec<BuildError>),
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BuildError::Io { path, message } => write!(f, "{}: {message}", path.display()),
            BuildError::Name { path, message } => write!(f, "{}: {message}", path.display()),
            BuildError::Compile { rendered, .. } => f.write_str(rendered.trim_end()),
            BuildError::Backend { path, message } => {
                write!(f, "{}: WGSL generation failed: {message}", path.display())
            }
            BuildError::Multiple(errors) => {
                for (k, e) in errors.iter().enumerate() {
                    if k > 0 {
                        f.write_str("\n")?;
                    }
                    write!(f, "{e}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for BuildError {}

/// For `build.rs`: compiles every shader under `src_dir` into `OUT_DIR`
/// with default [`Options`], printing the cargo directives; see the crate
/// docs. On failure prints the diagnostics and exits with status 1, which
/// fails the build.
pub fn build(src_dir: impl AsRef<Path>) -> Vec<Compiled> {
    build_with(src_dir, &Options::default())
}

/// [`build`] with options.
pub fn build_with(src_dir: impl AsRef<Path>, options: &Options) -> Vec<Compiled> {
    let src_dir = src_dir.as_ref();
    println!("cargo:rerun-if-changed={}", src_dir.display());
    let Some(out_dir) = std::env::var_os("OUT_DIR") else {
        eprintln!("error: OUT_DIR is not set: wrinkle_build::build runs from a build script");
        std::process::exit(1);
    };
    match compile_dir_with(src_dir, Path::new(&out_dir), options) {
        Ok(compiled) => {
            for c in &compiled {
                println!("cargo:rerun-if-changed={}", c.source.display());
            }
            compiled
        }
        Err(error) => {
            // Directives go to stdout (cargo reads them there); the
            // rendered diagnostics to stderr, which cargo shows on failure.
            print!("{}", cargo_warnings(&error));
            eprintln!("{error}");
            std::process::exit(1);
        }
    }
}

/// The `cargo:warning=` directives [`build`] prints for `error`: one per
/// headline (`error: …` line), so the cause also shows in cargo's summary.
/// The full rendered text goes to stderr.
pub fn cargo_warnings(error: &BuildError) -> String {
    let mut out = String::new();
    for line in error.to_string().lines().filter(|l| l.starts_with("error")) {
        let _ = writeln!(out, "cargo:warning={line}");
    }
    out
}

/// Every `.bump` file under `dir` (recursively), sorted.
pub fn shader_files(dir: &Path) -> Result<Vec<PathBuf>, BuildError> {
    let mut files = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(folder) = pending.pop() {
        let entries = std::fs::read_dir(&folder).map_err(|e| BuildError::Io {
            path: folder.clone(),
            message: format!("cannot list the folder: {e}"),
        })?;
        for entry in entries {
            let entry = entry.map_err(|e| BuildError::Io {
                path: folder.clone(),
                message: format!("cannot list the folder: {e}"),
            })?;
            let path = entry.path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "bump") {
                files.push(path);
            }
        }
    }
    files.sort();
    Ok(files)
}

/// Compiles every `.bump` under `src_dir` into `out_dir` (created if
/// missing) with default [`Options`]. Compiles them all before failing, so
/// every broken file is reported at once.
pub fn compile_dir(
    src_dir: impl AsRef<Path>,
    out_dir: impl AsRef<Path>,
) -> Result<Vec<Compiled>, BuildError> {
    compile_dir_with(src_dir, out_dir, &Options::default())
}

/// [`compile_dir`] with options.
pub fn compile_dir_with(
    src_dir: impl AsRef<Path>,
    out_dir: impl AsRef<Path>,
    options: &Options,
) -> Result<Vec<Compiled>, BuildError> {
    let out_dir = out_dir.as_ref();
    std::fs::create_dir_all(out_dir).map_err(|e| BuildError::Io {
        path: out_dir.to_path_buf(),
        message: format!("cannot create the output folder: {e}"),
    })?;
    let mut compiled: Vec<Compiled> = Vec::new();
    let mut errors = Vec::new();
    for file in shader_files(src_dir.as_ref())? {
        match compile_file(&file, out_dir, options) {
            Ok(c) => {
                if let Some(other) = compiled.iter().find(|o| o.name == c.name) {
                    errors.push(BuildError::Name {
                        path: file.clone(),
                        message: format!(
                            "`{}` is also the name of {}: rename one of them",
                            c.name,
                            other.source.display()
                        ),
                    });
                } else {
                    compiled.push(c);
                }
            }
            Err(e) => errors.push(e),
        }
    }
    match errors.len() {
        0 => Ok(compiled),
        1 => Err(errors.remove(0)),
        _ => Err(BuildError::Multiple(errors)),
    }
}

/// Compiles one shader into `out_dir/<name>.wgsl` and
/// `out_dir/<name>_params.rs`. Outputs are rewritten only when their content
/// changes, so dependents do not rebuild needlessly.
pub fn compile_file(
    path: &Path,
    out_dir: &Path,
    options: &Options,
) -> Result<Compiled, BuildError> {
    let name = module_name(path)?;
    let bytes = std::fs::read(path).map_err(|e| BuildError::Io {
        path: path.to_path_buf(),
        message: format!("cannot read the shader: {e}"),
    })?;
    let display_name = path.display().to_string();
    let shader = wrinkle_compiler::compile_bytes(&bytes, &display_name).map_err(|e| {
        BuildError::Compile {
            path: path.to_path_buf(),
            rendered: e.render(),
        }
    })?;
    let wgsl_options = wgsl::Options {
        prefix: if options.prefix_with_name {
            format!("{name}_")
        } else {
            String::new()
        },
        group: options.group,
        binding: options.binding,
        bake_kernel: options.bake_kernel,
        source_name: path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default(),
    };
    let backend = |e: wgsl::WgslError| BuildError::Backend {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let wgsl_text = shader
        .emit_text(Target::Wgsl, &wgsl_options)
        .map_err(backend)?;
    let layout = shader.params_layout();
    let struct_name = (!shader.params().is_empty()).then(|| format!("{}Params", camel(&name)));
    let wgsl_const = format!("{}_WGSL", name.to_uppercase());
    let rust = rust_module(
        &RustModule {
            source_name: &wgsl_options.source_name,
            wgsl_const: &wgsl_const,
            struct_name: struct_name.as_deref(),
            group: options.group,
            binding: options.binding,
        },
        &wgsl_text,
        shader.params(),
    )
    .map_err(|message| BuildError::Name {
        path: path.to_path_buf(),
        message,
    })?;
    let wgsl_path = out_dir.join(format!("{name}.wgsl"));
    let rust_path = out_dir.join(format!("{name}_params.rs"));
    write_if_changed(&wgsl_path, &wgsl_text)?;
    write_if_changed(&rust_path, &rust)?;
    Ok(Compiled {
        name,
        source: path.to_path_buf(),
        wgsl: wgsl_path,
        rust: rust_path,
        struct_name,
        wgsl_const,
        params: shader.params().to_vec(),
        layout,
    })
}

fn write_if_changed(path: &Path, text: &str) -> Result<(), BuildError> {
    if std::fs::read(path).is_ok_and(|old| old == text.as_bytes()) {
        return Ok(());
    }
    std::fs::write(path, text).map_err(|e| BuildError::Io {
        path: path.to_path_buf(),
        message: format!("cannot write: {e}"),
    })
}

/// The file stem as a lower-case identifier (`-` → `_`).
fn module_name(path: &Path) -> Result<String, BuildError> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().replace('-', "_"))
        .unwrap_or_default();
    let valid = stem
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && stem.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && stem != "_";
    if !valid {
        return Err(BuildError::Name {
            path: path.to_path_buf(),
            message: format!(
                "`{stem}` cannot name the generated module: use letters, digits, `_` or `-`, not starting with a digit"
            ),
        });
    }
    Ok(stem.to_lowercase())
}

/// `hex_tiles` → `HexTiles`.
fn camel(name: &str) -> String {
    let mut out = String::new();
    for part in name.split('_').filter(|p| !p.is_empty()) {
        let mut chars = part.chars();
        if let Some(first) = chars.next() {
            out.push(first.to_ascii_uppercase());
            out.extend(chars);
        }
    }
    if out.is_empty() {
        out.push_str("Shader");
    }
    out
}

const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "dyn", "else", "enum", "extern", "false",
    "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub",
    "ref", "return", "static", "struct", "trait", "true", "type", "unsafe", "use", "where",
    "while", "abstract", "become", "box", "do", "final", "macro", "override", "priv", "try",
    "typeof", "unsized", "virtual", "yield",
];

/// A param name as a Rust field: keywords as raw identifiers, and the
/// names that cannot be raw (`self`, `Self`, `super`, `crate`, `_`) with a
/// trailing `_`.
pub fn rust_field_name(param: &str) -> String {
    if matches!(param, "self" | "Self" | "super" | "crate" | "_") {
        format!("{param}_")
    } else if RUST_KEYWORDS.contains(&param) {
        format!("r#{param}")
    } else {
        param.to_string()
    }
}

/// The Rust type of a param's field, and its scalar kind.
fn rust_type(ty: Type) -> (&'static str, &'static str) {
    match ty {
        Type::Float => ("f32", "f32"),
        Type::Int => ("i32", "i32"),
        // Bools are not host-shareable in WGSL: the back end stores a u32 0/1.
        Type::Bool => ("u32", "u32"),
        Type::Vec2 => ("[f32; 2]", "f32"),
        Type::Vec3 => ("[f32; 3]", "f32"),
        Type::Vec4 => ("[f32; 4]", "f32"),
    }
}

fn float_literal(x: f32) -> String {
    if x.is_nan() {
        "f32::NAN".into()
    } else if x == f32::INFINITY {
        "f32::INFINITY".into()
    } else if x == f32::NEG_INFINITY {
        "f32::NEG_INFINITY".into()
    } else {
        // `{:?}` is the shortest text that round-trips, always with a `.` or `e`.
        format!("{x:?}_f32")
    }
}

fn default_expr(param: &Param) -> String {
    match &param.default {
        ConstValue::Bool(b) => format!("{}_u32", u32::from(*b)),
        ConstValue::Int(i) => format!("{i}_i32"),
        ConstValue::Float(c) if param.ty == Type::Float => {
            c.first().map_or("0.0_f32".into(), |&x| float_literal(x))
        }
        ConstValue::Float(c) => {
            let parts: Vec<String> = c.iter().map(|&x| float_literal(x)).collect();
            format!("[{}]", parts.join(", "))
        }
    }
}

fn describe(param: &Param) -> String {
    let default = match &param.default {
        ConstValue::Bool(b) => b.to_string(),
        ConstValue::Int(i) => i.to_string(),
        ConstValue::Float(c) if c.len() == 1 => format!("{:?}", c.first().copied().unwrap_or(0.0)),
        ConstValue::Float(c) => {
            let parts: Vec<String> = c.iter().map(|x| format!("{x:?}")).collect();
            format!("{}({})", param.ty, parts.join(", "))
        }
    };
    match param.range {
        Some((lo, hi)) => format!(
            "param {}: {} = {default} in {lo}..{hi};",
            param.name, param.ty
        ),
        None => format!("param {}: {} = {default};", param.name, param.ty),
    }
}

/// A raw string literal holding `text`, with enough `#`s.
fn raw_string(text: &str) -> String {
    let mut hashes = 1;
    while text.contains(&format!("\"{}", "#".repeat(hashes))) {
        hashes += 1;
    }
    let h = "#".repeat(hashes);
    format!("r{h}\"{text}\"{h}")
}

/// Names for [`rust_module`].
#[derive(Clone, Copy, Debug)]
pub struct RustModule<'a> {
    /// The shader's file name, for docs.
    pub source_name: &'a str,
    /// The WGSL constant's name.
    pub wgsl_const: &'a str,
    /// The params struct's name; `None` generates no struct.
    pub struct_name: Option<&'a str>,
    pub group: u32,
    pub binding: u32,
}

/// The generated Rust source for one shader (see the crate docs). Fails
/// (with a message) when two params map to the same Rust field name.
pub fn rust_module(
    names: &RustModule<'_>,
    wgsl_text: &str,
    params: &[Param],
) -> Result<String, String> {
    let mut out = String::new();
    let source = names.source_name;
    let _ = writeln!(
        out,
        "// @generated by wrinkle-build from `{source}`: do not edit.\n"
    );
    let _ = writeln!(
        out,
        "/// The WGSL module compiled from `{source}` (validated by naga)."
    );
    let _ = writeln!(
        out,
        "pub const {}: &str = {};",
        names.wgsl_const,
        raw_string(wgsl_text)
    );
    let Some(struct_name) = names.struct_name else {
        return Ok(out);
    };
    if params.is_empty() {
        return Ok(out);
    }
    let layout = wgsl::params_layout(params);
    let rust_size = layout.size.div_ceil(16) * 16;
    let fields: Vec<String> = params.iter().map(|p| rust_field_name(&p.name)).collect();
    let mut seen = HashSet::new();
    for (p, f) in params.iter().zip(&fields) {
        if !seen.insert(f.trim_start_matches("r#").to_string()) {
            return Err(format!(
                "param `{}` becomes the Rust field `{f}`, which another param already takes",
                p.name
            ));
        }
    }
    // Padding names no param can take.
    let mut pad = String::from("_pad");
    while fields.iter().any(|f| f.starts_with(&pad)) {
        pad.insert(0, '_');
    }

    let _ = writeln!(
        out,
        "\n/// The params of `{source}`, byte for byte the WGSL `Params` uniform\n\
         /// (`@group({}) @binding({})`): upload `bytemuck::bytes_of(&params)`.\n\
         /// WGSL's uniform layout puts a `vec3` at a multiple of 16; the gaps are\n\
         /// the explicit `{pad}N` fields (keep them zero), and the size is rounded\n\
         /// up to a multiple of 16.",
        names.group, names.binding
    );
    let _ = writeln!(out, "#[repr(C)]");
    let _ = writeln!(
        out,
        "#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]"
    );
    let _ = writeln!(out, "pub struct {struct_name} {{");
    let mut at = 0u32;
    let mut pads = 0;
    let mut pad_fields = Vec::new();
    let mut push_pad = |out: &mut String, from: u32, to: u32| {
        if to > from {
            let _ = writeln!(out, "    /// Padding of the WGSL layout.");
            let _ = writeln!(out, "    pub {pad}{pads}: [u32; {}],", (to - from) / 4);
            pad_fields.push(format!("{pad}{pads}: [0; {}]", (to - from) / 4));
            pads += 1;
        }
    };
    let mut size_checks = Vec::new();
    for ((param, field), &offset) in params.iter().zip(&fields).zip(&layout.offsets) {
        push_pad(&mut out, at, offset);
        let (ty, _) = rust_type(param.ty);
        let _ = writeln!(out, "    /// `{}`", describe(param));
        let _ = writeln!(out, "    pub {field}: {ty},");
        let size = 4 * param.ty.width() as u32;
        size_checks.push((field.clone(), offset));
        at = offset + size;
    }
    push_pad(&mut out, at, rust_size);
    let _ = writeln!(out, "}}\n");

    let _ = writeln!(out, "impl Default for {struct_name} {{");
    let _ = writeln!(out, "    /// The declared defaults.");
    let _ = writeln!(out, "    fn default() -> Self {{");
    let _ = writeln!(out, "        Self {{");
    for (param, field) in params.iter().zip(&fields) {
        let _ = writeln!(out, "            {field}: {},", default_expr(param));
    }
    for pad_field in &pad_fields {
        let _ = writeln!(out, "            {pad_field},");
    }
    let _ = writeln!(out, "        }}\n    }}\n}}\n");

    let _ = writeln!(out, "impl {struct_name} {{");
    let _ = writeln!(
        out,
        "    /// Size of the WGSL struct: the uniform binding's minimum size.\n    pub const WGSL_SIZE: u64 = {};",
        layout.size
    );
    let _ = writeln!(
        out,
        "    /// Bind group and binding of the uniform in the WGSL.\n    pub const GROUP: u32 = {};\n    pub const BINDING: u32 = {};",
        names.group, names.binding
    );
    let _ = writeln!(
        out,
        "    /// `(param name, byte offset, byte size, scalar type)` of every param\n    /// field, offsets as rustc lays the struct out."
    );
    let _ = writeln!(
        out,
        "    pub const FIELDS: &'static [(&'static str, usize, usize, &'static str)] = &["
    );
    for (param, field) in params.iter().zip(&fields) {
        let (ty, scalar) = rust_type(param.ty);
        let _ = writeln!(
            out,
            "        (\"{}\", core::mem::offset_of!({struct_name}, {field}), core::mem::size_of::<{ty}>(), \"{scalar}\"),",
            param.name
        );
    }
    let _ = writeln!(out, "    ];\n");
    let _ = writeln!(
        out,
        "    /// The bytes to write into the uniform buffer.\n    pub fn as_bytes(&self) -> &[u8] {{\n        bytemuck::bytes_of(self)\n    }}\n}}\n"
    );
    let _ = writeln!(
        out,
        "// The WGSL uniform layout, checked at compile time.\nconst _: () = assert!(core::mem::size_of::<{struct_name}>() == {rust_size});"
    );
    for (field, offset) in size_checks {
        let _ = writeln!(
            out,
            "const _: () = assert!(core::mem::offset_of!({struct_name}, {field}) == {offset});"
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    #[test]
    fn names_become_identifiers() {
        assert_eq!(camel("hex_tiles"), "HexTiles");
        assert_eq!(camel("wave_2d"), "Wave2d");
        assert_eq!(rust_field_name("type"), "r#type");
        assert_eq!(rust_field_name("self"), "self_");
        assert_eq!(rust_field_name("freq"), "freq");
        assert_eq!(
            module_name(Path::new("a/golf-ball.bump")).unwrap(),
            "golf_ball"
        );
        assert!(module_name(Path::new("2d.bump")).is_err());
        assert!(module_name(Path::new("a b.bump")).is_err());
    }

    #[test]
    fn raw_strings_outlast_their_content() {
        assert_eq!(raw_string("a"), "r#\"a\"#");
        assert_eq!(raw_string("x\"#y"), "r##\"x\"#y\"##");
    }

    #[test]
    fn defaults_are_exact_literals() {
        assert_eq!(float_literal(0.1), "0.1_f32");
        assert_eq!(float_literal(40.0), "40.0_f32");
        assert_eq!(float_literal(1e-7), "1e-7_f32");
        assert_eq!(float_literal(-0.0), "-0.0_f32");
        assert_eq!(float_literal(f32::NAN), "f32::NAN");
    }

    #[test]
    fn a_compile_error_is_rendered_with_its_location() {
        let dir = std::env::temp_dir().join(format!("wrinkle-build-unit-{}", std::process::id()));
        let src = dir.join("src");
        std::fs::create_dir_all(&src).unwrap();
        std::fs::write(
            src.join("broken.bump"),
            "fn height(u: float, v: float) -> float {\n    return u * nope;\n}\n",
        )
        .unwrap();
        std::fs::write(
            src.join("fine.bump"),
            "fn height(u: float, v: float) -> float { return u; }\n",
        )
        .unwrap();
        let error = compile_dir(&src, dir.join("out")).unwrap_err();
        let BuildError::Compile { path, rendered } = &error else {
            panic!("{error:?}");
        };
        assert!(path.ends_with("broken.bump"));
        assert!(rendered.contains("broken.bump:2:16"), "{rendered}");
        assert!(rendered.contains("nope"), "{rendered}");
        assert!(error.to_string().starts_with("error: "), "{error}");
        let warnings = cargo_warnings(&error);
        assert_eq!(warnings.lines().count(), 1, "{warnings}");
        assert!(warnings.starts_with("cargo:warning=error: "), "{warnings}");
        // The good file was still compiled, without a params struct.
        let fine = std::fs::read_to_string(dir.join("out/fine_params.rs")).unwrap();
        assert!(fine.contains("pub const FINE_WGSL: &str = r#\""));
        assert!(!fine.contains("pub struct"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
