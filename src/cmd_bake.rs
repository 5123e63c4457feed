//! `wrinkle bake`: bakes a shader into a tangent-space normal map, a height
//! map (16-bit PNG normalised to the baked range, or 32-bit float OpenEXR of
//! the raw F) and an albedo map, on the CPU with the JIT or with `--gpu`
//! through wgpu. The encodings are those of
//! `wrinkle_runtime::render::bake` (SPEC §9).
//!
//! Every output is written atomically (a temporary file in the same
//! folder, then a rename). Sizes and output folders are checked before any
//! work starts. A progress bar appears on a terminal's standard error once
//! the bake has run for half a second; `--quiet` silences it and the
//! informational lines (the height range is also stored in the height
//! PNG's `Comment` chunk).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use wrinkle_compiler::ir::ParamValues;
use wrinkle_runtime::jit::{Entry, JitOptions, JitShader};
use wrinkle_runtime::render::bake::{self, BakeOptions, BakedMaps, Convention};

/// The normal-map convention on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ConventionArg {
    /// Green up (+Y = +v): Blender, Unity, glTF.
    Opengl,
    /// Green flipped: Unreal and DirectX engines.
    Directx,
}

#[derive(clap::Args, Debug)]
pub struct BakeArgs {
    /// The `.bump` file (`-` reads standard input).
    pub file: String,
    /// Write the tangent-space normal map here (PNG, 8-bit RGB).
    #[arg(long, value_name = "N.png")]
    pub normal_map: Option<PathBuf>,
    /// Write the height map here: `.png` is 16-bit grey normalised to the
    /// baked range (printed as `height range: MIN..MAX`), `.exr` is the raw
    /// F as 32-bit float.
    #[arg(long, value_name = "H.png|H.exr")]
    pub height_map: Option<PathBuf>,
    /// Write the albedo map here (PNG, 8-bit sRGB: the shader's albedo is
    /// sRGB-encoded and is stored as it is).
    #[arg(long, value_name = "A.png")]
    pub albedo_map: Option<PathBuf>,
    /// Map size: `N` (square) or `WxH`; each side at most 16384.
    #[arg(
        long,
        default_value = "1024",
        value_name = "N|WxH",
        allow_hyphen_values = true
    )]
    pub size: String,
    /// Which way green points in the normal map.
    #[arg(long, value_enum, default_value = "opengl")]
    pub convention: ConventionArg,
    /// The plane's side length in the units of F: n = normalize(-F_u, -F_v, S).
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub scale: f32,
    /// Run the WGSL bake kernel on a GPU adapter (or lavapipe) instead of the JIT.
    #[arg(long)]
    pub gpu: bool,
    /// Set a param: `NAME=VALUE` (vectors as `x,y,z`).
    #[arg(long = "param", allow_hyphen_values = true, value_name = "NAME=VALUE")]
    pub param: Vec<String>,
    /// No progress bar and no informational lines on standard error.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// Parses `N` or `WxH` (`X` and `×` work too) and checks the limits.
pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("`--size {text}`: expected N or WxH, such as 2048 or 1024x512");
    let side = |s: &str| -> Result<u32, String> {
        let s = s.trim();
        if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad());
        }
        // A number too long for u32 is certainly over the limit.
        Ok(s.parse::<u32>().unwrap_or(u32::MAX))
    };
    let (width, height) = match text.split_once(['x', 'X', '×']) {
        Some((w, h)) => (side(w)?, side(h)?),
        None => {
            let n = side(text)?;
            (n, n)
        }
    };
    bake::check_size(width, height).map_err(|e| format!("`--size {text}`: {e}"))?;
    Ok((width, height))
}

/// The kind of each requested output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Output {
    Normal,
    HeightPng,
    HeightExr,
    Albedo,
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// The outputs, checked: known extensions, distinct paths, existing folders.
fn outputs(args: &BakeArgs) -> Result<Vec<(Output, &Path)>, String> {
    let mut outputs = Vec::new();
    if let Some(path) = &args.normal_map {
        if extension(path) != "png" {
            return Err(format!(
                "error: --normal-map {}: only PNG is written (name it .png)",
                path.display()
            ));
        }
        outputs.push((Output::Normal, path.as_path()));
    }
    if let Some(path) = &args.height_map {
        let kind = match extension(path).as_str() {
            "png" => Output::HeightPng,
            "exr" => Output::HeightExr,
            _ => {
                return Err(format!(
                    "error: --height-map {}: name it .png (16-bit) or .exr (32-bit float)",
                    path.display()
                ));
            }
        };
        outputs.push((kind, path.as_path()));
    }
    if let Some(path) = &args.albedo_map {
        if extension(path) != "png" {
            return Err(format!(
                "error: --albedo-map {}: only PNG is written (name it .png)",
                path.display()
            ));
        }
        outputs.push((Output::Albedo, path.as_path()));
    }
    if outputs.is_empty() {
        return Err(
            "error: nothing to bake: give --normal-map N.png, --height-map H.png|H.exr or --albedo-map A.png"
                .into(),
        );
    }
    for (k, (_, a)) in outputs.iter().enumerate() {
        if outputs[..k]
            .iter()
            .any(|(_, b)| crate::cli::same_file(a, b))
        {
            return Err(format!("error: {} is given for two maps", a.display()));
        }
        if crate::cli::is_source_file(&args.file, a) {
            return Err(format!(
                "error: the map {} is the source file itself: name it something else",
                a.display()
            ));
        }
        let folder = wrinkle_runtime::output::folder_of(a);
        if !folder.is_dir() {
            return Err(format!(
                "error: cannot write {}: the folder {} does not exist",
                a.display(),
                folder.display()
            ));
        }
    }
    Ok(outputs)
}

/// A progress bar that stays hidden for the first half second (short bakes
/// print nothing) and is never drawn with `--quiet` or off a terminal.
struct Progress {
    bar: ProgressBar,
    started: Instant,
    shown: AtomicBool,
    quiet: bool,
}

impl Progress {
    const DELAY: Duration = Duration::from_millis(500);

    fn new(rows: u64, quiet: bool) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template(
            "{msg:>9} [{bar:40}] {pos}/{len} rows, {elapsed}, about {eta} left",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message("baking");
        Progress {
            bar,
            started: Instant::now(),
            shown: AtomicBool::new(false),
            quiet,
        }
    }

    fn show_if_slow(&self) {
        if !self.quiet
            && self.started.elapsed() >= Self::DELAY
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }

    fn rows_done(&self, rows: u32) {
        self.bar.inc(u64::from(rows));
        self.show_if_slow();
    }

    /// A stage without row counts (the GPU run, encoding).
    fn stage(&self, message: &str) {
        self.show_if_slow();
        self.bar.set_message(message.to_string());
        if self.shown.load(Ordering::Relaxed) {
            self.bar.enable_steady_tick(Duration::from_millis(200));
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

fn info(args: &BakeArgs, progress: &Progress, line: &str) {
    if !args.quiet {
        progress.bar.suspend(|| crate::cli::write_stderr(line));
    }
}

pub fn run(args: &BakeArgs) -> Result<(), String> {
    let (width, height) = parse_size(&args.size).map_err(|e| format!("error: {e}"))?;
    if !(args.scale.is_finite() && args.scale > 0.0) {
        return Err(format!(
            "error: `--scale {}`: the plane's side must be a finite number > 0",
            args.scale
        ));
    }
    let outputs = outputs(args)?;
    let (bytes, name) = crate::cli::read_source(&args.file)?;
    let compiled = wrinkle_compiler::compile_bytes(&bytes, &name).map_err(|e| e.render())?;
    let module = &compiled.module;
    let mut params = ParamValues::defaults(module);
    for assignment in &args.param {
        wrinkle_compiler::params::apply_assignment(module, &mut params, assignment)
            .map_err(|e| format!("error: {e}"))?;
    }
    let wants_albedo = outputs.iter().any(|(kind, _)| *kind == Output::Albedo);
    if wants_albedo && module.albedo.is_none() {
        return Err(format!("error: {name}: {}", bake::BakeError::MissingAlbedo));
    }
    let opts = BakeOptions {
        width,
        height,
        scale: args.scale,
        convention: match args.convention {
            ConventionArg::Opengl => Convention::OpenGl,
            ConventionArg::Directx => Convention::DirectX,
        },
        albedo: wants_albedo,
    };
    let progress = Progress::new(u64::from(height), args.quiet);
    let failed = |e: bake::BakeError| {
        progress.bar.finish_and_clear();
        format!("error: {e}")
    };
    let maps = if args.gpu {
        let gpu = wrinkle_runtime::render::gpu::Gpu::open()
            .map_err(|e| failed(bake::BakeError::Gpu(e)))?;
        info(args, &progress, &format!("baking on {}", gpu.description()));
        progress.stage("GPU");
        let maps = bake::bake_gpu_on(&gpu, module, &params, &opts).map_err(failed)?;
        progress.bar.set_position(u64::from(height));
        maps
    } else {
        let entries: &[Entry] = if opts.albedo {
            &[Entry::HeightGrad, Entry::Albedo]
        } else {
            &[Entry::HeightGrad]
        };
        let shader = JitShader::compile_entries(module, JitOptions::FAST, entries)
            .map_err(|e| failed(e.into()))?;
        bake::bake_cpu_with_progress(&shader, &params, &opts, &|rows| progress.rows_done(rows))
            .map_err(failed)?
    };
    progress.stage("writing");
    let result = write_outputs(&maps, &outputs);
    progress.finish();
    if let Some((min, max)) = result.map_err(|e| format!("error: {e}"))? {
        info(args, &progress, &format!("height range: {min}..{max}"));
    }
    Ok(())
}

/// Encodes and writes every output, each on its own thread; returns the
/// height range when a height map was written.
fn write_outputs(
    maps: &BakedMaps,
    outputs: &[(Output, &Path)],
) -> Result<Option<(f32, f32)>, bake::BakeError> {
    let (w, h) = (maps.width, maps.height);
    let write_one = |kind: Output, path: &Path| -> Result<(), bake::BakeError> {
        bake::write_atomically(path, |out| match kind {
            Output::Normal => bake::write_rgb_png(out, w, h, &maps.normals),
            Output::HeightPng => bake::write_height_png16(out, w, h, &maps.heights).map(|_| ()),
            Output::HeightExr => bake::write_height_exr(out, w, h, &maps.heights),
            Output::Albedo => match &maps.albedo {
                Some(albedo) => bake::write_albedo_png(out, w, h, albedo),
                None => Err(bake::BakeError::MissingAlbedo),
            },
        })
    };
    let results: Vec<Result<(), bake::BakeError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = outputs
            .iter()
            .map(|&(kind, path)| scope.spawn(move || write_one(kind, path)))
            .collect();
        handles
            .into_iter()
            .map(|handle| {
                handle.join().unwrap_or_else(|_| {
                    Err(bake::BakeError::Encode("an encoder thread panicked".into()))
                })
            })
            .collect()
    });
    results.into_iter().collect::<Result<Vec<()>, _>>()?;
    let writes_height = outputs
        .iter()
        .any(|(kind, _)| matches!(kind, Output::HeightPng | Output::HeightExr));
    Ok(if writes_height {
        maps.height_range()
    } else {
        None
    })
}
