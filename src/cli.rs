//! Argument parsing and the subcommands.

use clap::{Parser, Subcommand, ValueEnum};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use wrinkle_compiler::ir::ParamValues;
use wrinkle_compiler::{Compiled, interp, params};

#[derive(Parser)]
#[command(name = "wrinkle", version, about = "Compiler for procedural bump maps")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Backend {
    Jit,
    Interp,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Emit {
    /// The optimised IR of every entry point, after autodiff.
    Ir,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Format {
    Human,
    Json,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum TargetArg {
    Wgsl,
    Glsl,
    Hlsl,
    Msl,
    Spv,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Kernel {
    /// A compute entry point writing height and normal maps.
    Bake,
}

#[derive(Subcommand)]
enum Command {
    /// Compile to WGSL (or GLSL, HLSL, MSL, SPIR-V) through naga.
    Compile {
        /// The `.bump` file (`-` reads standard input).
        file: String,
        #[arg(long, value_enum, default_value = "wgsl")]
        target: TargetArg,
        /// Prefix every exported name (several shaders in one module).
        #[arg(long, default_value = "")]
        prefix: String,
        /// Add a compute entry point.
        #[arg(long, value_enum)]
        kernel: Option<Kernel>,
        /// Bind group of the params uniform (and the bake resources).
        #[arg(long, default_value_t = 0)]
        group: u32,
        /// Binding of the params uniform; the bake kernel uses the next three.
        #[arg(long, default_value_t = 0)]
        binding: u32,
        /// Output file (`-` for standard output, the default).
        #[arg(short = 'o', long = "output", default_value = "-")]
        output: PathBuf,
    },
    /// Check a file and print its diagnostics.
    Check {
        /// The `.bump` file (`-` reads standard input).
        file: String,
        /// Also print an intermediate form.
        #[arg(long)]
        emit: Option<Emit>,
        /// Diagnostics as rendered text or JSON lines.
        #[arg(long, value_enum, default_value = "human")]
        format: Format,
    },
    /// Evaluate F, F_u and F_v at points.
    Eval {
        /// The `.bump` file (`-` reads standard input).
        file: String,
        /// A point `U,V` (repeatable).
        #[arg(
            long = "at",
            required = true,
            allow_hyphen_values = true,
            value_name = "U,V"
        )]
        at: Vec<String>,
        /// Set a param: `NAME=VALUE` (vectors as `x,y,z`).
        #[arg(long = "param", allow_hyphen_values = true, value_name = "NAME=VALUE")]
        param: Vec<String>,
        #[arg(long, value_enum, default_value = "jit")]
        backend: Backend,
        /// One JSON object per point.
        #[arg(long)]
        json: bool,
    },
    /// Bake normal, height and albedo maps (CPU JIT, or --gpu).
    Bake(crate::cmd_bake::BakeArgs),
    /// Render a preview image of the shader on a shape.
    Preview(crate::cmd_preview::PreviewArgs),
    /// Re-render a preview on every save of the file.
    Watch(crate::cmd_preview::WatchArgs),
}

/// A user-facing failure: the message is printed as is, exit status 1.
pub struct Failure(pub(crate) String);

impl From<String> for Failure {
    fn from(s: String) -> Self {
        Failure(s)
    }
}

pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            // SPEC §8: every error exits with status 1, a malformed command
            // line included (clap's own convention is 2); `--help` and
            // `--version` are not errors.
            return if e.use_stderr() { 1 } else { 0 };
        }
    };
    let result = match cli.command {
        Command::Compile {
            file,
            target,
            prefix,
            kernel,
            group,
            binding,
            output,
        } => compile(&file, target, prefix, kernel, group, binding, &output),
        Command::Check { file, emit, format } => check(&file, emit, format),
        Command::Eval {
            file,
            at,
            param,
            backend,
            json,
        } => eval(&file, &at, &param, backend, json),
        Command::Bake(args) => crate::cmd_bake::run(&args).map_err(Failure),
        Command::Preview(args) => crate::cmd_preview::run(&args).map_err(Failure),
        Command::Watch(args) => crate::cmd_preview::watch(&args).map_err(Failure),
    };
    match result {
        Ok(()) => 0,
        Err(Failure(msg)) => {
            if !msg.is_empty() {
                write_stderr(&msg);
            }
            1
        }
    }
}

/// Why a source could not be read.
pub(crate) enum ReadFailure {
    /// The message to print (the file is missing, unreadable, …).
    Unreadable(String),
    /// Refused unread for its size: the compiler's own diagnostic, with its
    /// location, as text or JSON like any other.
    TooLarge(wrinkle_compiler::CompileError),
}

impl From<ReadFailure> for String {
    fn from(failure: ReadFailure) -> String {
        match failure {
            ReadFailure::Unreadable(message) => message,
            ReadFailure::TooLarge(e) => e.render(),
        }
    }
}

impl From<ReadFailure> for Failure {
    fn from(failure: ReadFailure) -> Failure {
        Failure(failure.into())
    }
}

/// Reads a source file or standard input (`-`), as bytes, with the name
/// diagnostics use for it. Every subcommand reads its FILE through this.
pub(crate) fn read_source(file: &str) -> Result<(Vec<u8>, String), ReadFailure> {
    if file == "-" {
        let bytes = read_bounded(std::io::stdin().lock(), "<stdin>", "standard input")?;
        return Ok((bytes, "<stdin>".to_string()));
    }
    let path = Path::new(file);
    // Refuse huge files before reading them whole.
    if let Ok(meta) = std::fs::metadata(path)
        && meta.len() > READ_LIMIT
    {
        return Err(ReadFailure::TooLarge(wrinkle_compiler::source_too_large(
            file,
            &format!("{} bytes", meta.len()),
        )));
    }
    let opened = std::fs::File::open(path)
        .map_err(|e| ReadFailure::Unreadable(format!("error: cannot read {file}: {e}")))?;
    Ok((read_bounded(opened, file, file)?, file.to_string()))
}

/// Bytes read before a source is refused unread: past the compiler's 1 MiB
/// (which it reports with the exact size), with room for what a caller
/// might strip, but bounded, for a pipe or a device (`/dev/zero`, `yes |`)
/// that never ends.
const READ_LIMIT: u64 = (wrinkle_compiler::MAX_SOURCE_BYTES as u64) * 4;

/// All of `reader`, refused past [`READ_LIMIT`] bytes; `name` is the
/// source's name in the message, `what` what could not be read.
fn read_bounded(reader: impl Read, name: &str, what: &str) -> Result<Vec<u8>, ReadFailure> {
    let mut bytes = Vec::new();
    reader
        .take(READ_LIMIT + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| ReadFailure::Unreadable(format!("error: cannot read {what}: {e}")))?;
    if bytes.len() as u64 > READ_LIMIT {
        return Err(ReadFailure::TooLarge(wrinkle_compiler::source_too_large(
            name,
            &format!("more than {READ_LIMIT} bytes"),
        )));
    }
    Ok(bytes)
}

fn compile_file(file: &str) -> Result<Compiled, Failure> {
    let (bytes, name) = read_source(file)?;
    wrinkle_compiler::compile_bytes(&bytes, &name).map_err(|e| Failure(e.render()))
}

fn json_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out
}

fn check(file: &str, emit: Option<Emit>, format: Format) -> Result<(), Failure> {
    let (compiled, name) = match read_source(file) {
        Ok((bytes, name)) => (wrinkle_compiler::compile_bytes(&bytes, &name), name),
        Err(ReadFailure::TooLarge(e)) => (Err(e), file.to_string()),
        Err(failure) => return Err(failure.into()),
    };
    match compiled {
        Ok(compiled) => {
            if emit == Some(Emit::Ir) {
                let text = wrinkle_compiler::ir::print::print_module(&compiled.module);
                write_stdout(text.as_bytes())?;
            }
            Ok(())
        }
        Err(e) if format == Format::Json => {
            let mut lines = String::new();
            for d in &e.diagnostics {
                // A diagnostic without a resolvable span still gets a line, at 1:1.
                let at = d
                    .location(&e.sources)
                    .unwrap_or(wrinkle_compiler::diag::Location {
                        file: name.clone(),
                        line: 1,
                        column: 1,
                        end_line: 1,
                        end_column: 1,
                    });
                let severity = match d.severity {
                    wrinkle_compiler::diag::Severity::Error => "error",
                    wrinkle_compiler::diag::Severity::Warning => "warning",
                };
                // Flat end_line/end_column for grep-style tools, and an `end`
                // object for LSP-style consumers.
                lines.push_str(&format!(
                    "{{\"file\":\"{}\",\"line\":{},\"column\":{},\"end_line\":{},\"end_column\":{},\"end\":{{\"line\":{},\"column\":{}}},\"severity\":\"{severity}\",\"message\":\"{}\"}}\n",
                    json_escape(&at.file),
                    at.line,
                    at.column,
                    at.end_line,
                    at.end_column,
                    at.end_line,
                    at.end_column,
                    json_escape(&d.message)
                ));
            }
            write_stdout(lines.as_bytes())?;
            Err(Failure(String::new()))
        }
        Err(e) => Err(Failure(e.render())),
    }
}

fn compile(
    file: &str,
    target: TargetArg,
    prefix: String,
    kernel: Option<Kernel>,
    group: u32,
    binding: u32,
    output: &Path,
) -> Result<(), Failure> {
    use wrinkle_compiler::back::wgsl;
    if is_source_file(file, output) {
        return Err(Failure(format!(
            "error: the output {} is the source file itself: name the shader with -o OUT",
            output.display()
        )));
    }
    let compiled = compile_file(file)?;
    let target = match target {
        TargetArg::Wgsl => wgsl::Target::Wgsl,
        TargetArg::Glsl => wgsl::Target::Glsl,
        TargetArg::Hlsl => wgsl::Target::Hlsl,
        TargetArg::Msl => wgsl::Target::Msl,
        TargetArg::Spv => wgsl::Target::Spv,
    };
    let opts = wgsl::Options {
        prefix,
        group,
        binding,
        bake_kernel: kernel == Some(Kernel::Bake),
        source_name: if file == "-" {
            "<stdin>".to_string()
        } else {
            file.to_string()
        },
    };
    let bytes =
        wgsl::write(&compiled.module, target, &opts).map_err(|e| Failure(format!("error: {e}")))?;
    write_atomically(output, &bytes)
}

fn parse_point(text: &str) -> Result<(f32, f32), Failure> {
    let bad = || {
        Failure(format!(
            "error: `--at {text}`: expected U,V such as 0.25,0.5"
        ))
    };
    let (u, v) = text.split_once(',').ok_or_else(bad)?;
    let coordinate = |part: &str| -> Result<f32, Failure> {
        let part = part.trim();
        let x: f32 = part.parse().map_err(|_| bad())?;
        // `inf` is a point one may mean; `1e40` rounding to it is a typo.
        let spelled_infinite = part
            .trim_start_matches(['+', '-'])
            .to_ascii_lowercase()
            .starts_with("inf");
        if x.is_infinite() && !spelled_infinite {
            return Err(Failure(format!(
                "error: `--at {text}`: `{part}` is beyond the f32 range (±3.4028235e38); \
                 write inf for an infinite coordinate"
            )));
        }
        Ok(x)
    };
    Ok((coordinate(u)?, coordinate(v)?))
}

fn param_values(compiled: &Compiled, assignments: &[String]) -> Result<ParamValues, Failure> {
    let mut values = ParamValues::defaults(&compiled.module);
    for a in assignments {
        params::apply_assignment(&compiled.module, &mut values, a)
            .map_err(|e| Failure(format!("error: {e}")))?;
    }
    Ok(values)
}

/// Shortest round-trip text of an f32, as JSON (non-finite as strings).
fn json_number(x: f32) -> String {
    if x.is_nan() {
        "\"NaN\"".to_string()
    } else if x == f32::INFINITY {
        "\"inf\"".to_string()
    } else if x == f32::NEG_INFINITY {
        "\"-inf\"".to_string()
    } else {
        format!("{x}")
    }
}

fn eval(
    file: &str,
    at: &[String],
    assignments: &[String],
    backend: Backend,
    json: bool,
) -> Result<(), Failure> {
    let points: Vec<(f32, f32)> = at
        .iter()
        .map(|p| parse_point(p))
        .collect::<Result<_, _>>()?;
    let compiled = compile_file(file)?;
    let values = param_values(&compiled, assignments)?;
    let results: Vec<[f32; 3]> = match backend {
        Backend::Jit => {
            // eval prints (F, F_u, F_v) only: compiling `height` and
            // `albedo` too would double the JIT's time for nothing.
            use wrinkle_runtime::jit::{Entry, JitOptions, JitShader};
            let shader = JitShader::compile_entries(
                &compiled.module,
                JitOptions::default(),
                &[Entry::HeightGrad],
            )
            .map_err(|e| Failure(format!("error: {e}")))?;
            let u: Vec<f32> = points.iter().map(|p| p.0).collect();
            let v: Vec<f32> = points.iter().map(|p| p.1).collect();
            let n = points.len();
            let (mut f, mut du, mut dv) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            shader
                .eval_grad(&values, &u, &v, &mut f, &mut du, &mut dv)
                .map_err(|e| Failure(format!("error: {e}")))?;
            (0..n).map(|i| [f[i], du[i], dv[i]]).collect()
        }
        Backend::Interp => {
            let mut it = interp::Interpreter::new(&compiled.module.height_grad, &values)
                .map_err(|e| Failure(format!("error: {e}")))?;
            points
                .iter()
                .map(|&(u, v)| {
                    let out = it
                        .eval(&[interp::Value::Float(u), interp::Value::Float(v)])
                        .map_err(|e| Failure(format!("error: {e}")))?;
                    let c = out.components();
                    Ok([
                        c.first().copied().unwrap_or(f32::NAN),
                        c.get(1).copied().unwrap_or(f32::NAN),
                        c.get(2).copied().unwrap_or(f32::NAN),
                    ])
                })
                .collect::<Result<_, Failure>>()?
        }
    };
    let mut out = String::new();
    for (&(u, v), r) in points.iter().zip(&results) {
        if json {
            out.push_str(&format!(
                "{{\"u\":{},\"v\":{},\"height\":{},\"du\":{},\"dv\":{}}}\n",
                json_number(u),
                json_number(v),
                json_number(r[0]),
                json_number(r[1]),
                json_number(r[2])
            ));
        } else {
            out.push_str(&format!("{u} {v} {} {} {}\n", r[0], r[1], r[2]));
        }
    }
    write_stdout(out.as_bytes())
}

/// Writes `text` to standard error, ending the line; a stderr that cannot
/// be written (closed, full) loses the message but never panics, unlike
/// `eprintln!`: the exit status still says what happened.
pub(crate) fn write_stderr(text: &str) {
    let mut stderr = std::io::stderr().lock();
    let _ = stderr.write_all(text.as_bytes());
    if !text.ends_with('\n') {
        let _ = stderr.write_all(b"\n");
    }
    let _ = stderr.flush();
}

pub(crate) fn write_stdout(bytes: &[u8]) -> Result<(), Failure> {
    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(bytes)
        .and_then(|()| stdout.flush())
        .map_err(|e| Failure(format!("error: cannot write output: {e}")))
}

/// Whether `output` names the source file `source` itself (the same file
/// by another path included): no command may replace the shader it reads.
pub fn is_source_file(source: &str, output: &Path) -> bool {
    source != "-" && output != Path::new("-") && same_file(Path::new(source), output)
}

/// Whether two paths name the same file: the same path, or (when both
/// exist) the same file through `./`, `..` or a link. A path that does not
/// exist yet is compared with its folder resolved, so `a.png` and
/// `./a.png` are one output even before either is written.
pub fn same_file(a: &Path, b: &Path) -> bool {
    let resolved = |p: &Path| {
        p.canonicalize().ok().or_else(|| {
            let folder = wrinkle_runtime::output::folder_of(p).canonicalize().ok()?;
            Some(folder.join(p.file_name()?))
        })
    };
    a == b || matches!((resolved(a), resolved(b)), (Some(x), Some(y)) if x == y)
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a
/// rename, so a failed run never leaves a truncated output. `-` is stdout.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    if path == Path::new("-") {
        return write_stdout(bytes);
    }
    wrinkle_runtime::output::write_atomically(path, |out| out.write_all(bytes))
        .map_err(|e| Failure(format!("error: cannot write {}: {e}", path.display())))
}
