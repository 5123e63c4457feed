//! `wrinkle preview` and `wrinkle watch`: argument parsing, progress bars
//! and output handling around `wrinkle_runtime::render::preview`.

use crate::cli::{write_stderr, write_stdout};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::ValueEnum;
use glam::{Vec2, Vec3};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use wrinkle_runtime::render::camera::ViewOptions;
use wrinkle_runtime::render::env::{Environment, EquirectImage};
use wrinkle_runtime::render::preview::{self, PreviewMode, PreviewOptions};
use wrinkle_runtime::render::raycast::{Background, Progress};
use wrinkle_runtime::render::shapes::ShapeKind;
use wrinkle_runtime::render::watch::{self, WatchConfig, WatchEvent};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ShapeArg {
    Sphere,
    Plane,
    Cylinder,
    Torus,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// Lit with Blinn's bumped normal.
    Bump,
    /// Lit with the geometric normal (no bumps).
    Flat,
    /// True displacement.
    Displace,
    /// The bumped world-space normal as RGB.
    Normals,
    /// F as grey over its visible range.
    Height,
}

/// Options shared by `preview` and `watch`.
#[derive(clap::Args, Clone, Debug)]
pub struct PreviewArgs {
    /// The `.bump` file (`-` reads standard input).
    pub file: String,
    /// Output PNG (`-` for standard output); default: FILE with `.png`.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "sphere")]
    pub shape: ShapeArg,
    /// A UV-mapped OBJ mesh instead of an analytic shape.
    #[arg(long, value_name = "M.obj")]
    pub mesh: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "bump")]
    pub mode: ModeArg,
    /// Displacement tessellation: vertices along each parameter direction,
    /// 2 to 4096 (default: the larger image side, at most 1024).
    #[arg(long, value_name = "N")]
    pub tess: Option<u32>,
    /// Image size, `WxH` or `N` for N×N (each panel with --compare).
    #[arg(long, default_value = "512x512", value_name = "WxH")]
    pub size: String,
    /// Equirectangular environment image for reflections and ambient light
    /// (default: a procedural sky over a ground plane).
    #[arg(long, value_name = "E.png")]
    pub env: Option<PathBuf>,
    /// Set a param: `NAME=VALUE` (vectors as `x,y,z`).
    #[arg(long = "param", allow_hyphen_values = true, value_name = "NAME=VALUE")]
    pub param: Vec<String>,
    /// Samples per pixel (stratified supersampling).
    #[arg(long, default_value_t = 4)]
    pub spp: u32,
    /// Shader evaluations per pixel, 1 to --spp (default: one per sample).
    /// Lower is faster for heavy shaders; edges keep every sample.
    #[arg(long = "shading-rate", value_name = "N")]
    pub shading_rate: Option<u32>,
    /// A labelled flat | bump | displace strip.
    #[arg(long)]
    pub compare: bool,
    /// No progress bars or status lines.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Texture repeats over the shape, `U,V` (default: sphere 2,1,
    /// cylinder 3,1, torus 4,2, plane 1,1).
    #[arg(long, value_name = "U,V")]
    pub tiling: Option<String>,
    /// Camera angle around the vertical axis in degrees (0: from +z).
    #[arg(long, allow_hyphen_values = true, value_name = "DEG")]
    pub azimuth: Option<f32>,
    /// Camera angle above the horizon in degrees (default per shape).
    #[arg(long, allow_hyphen_values = true, value_name = "DEG")]
    pub elevation: Option<f32>,
    /// Camera distance from the shape's centre (default: fits the view).
    #[arg(long = "camera-distance", value_name = "D")]
    pub camera_distance: Option<f32>,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 30.0, value_name = "DEG")]
    pub fov: f32,
    /// What misses show: `env`, or a colour `R,G,B` (0..1) or `#rrggbb`.
    #[arg(long, default_value = "env")]
    pub background: String,
    /// Print where the time went to standard error.
    #[arg(long)]
    pub timings: bool,
}

/// `wrinkle watch`: the preview options plus the debounce interval.
#[derive(clap::Args, Clone, Debug)]
pub struct WatchArgs {
    #[command(flatten)]
    pub preview: PreviewArgs,
    /// Quiet period after a save before re-rendering, in milliseconds.
    #[arg(long, default_value_t = 100, value_name = "MS")]
    pub debounce: u64,
}

/// Parses `WxH`, `W×H` or `N`.
pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("error: `--size {text}`: expected WxH such as 1024x768, or N for N×N");
    let t = text.trim();
    let (w, h) = match t.split_once(['x', 'X', '×']) {
        Some((w, h)) => (w, h),
        None => (t, t),
    };
    let parse = |s: &str| s.trim().parse::<u64>().map_err(|_| bad());
    let (w, h) = (parse(w)?, parse(h)?);
    // Out-of-range sides are refused by the size check with a clear message;
    // only guard the conversion here.
    let clamp = |x: u64| u32::try_from(x).unwrap_or(u32::MAX);
    Ok((clamp(w), clamp(h)))
}

fn parse_pair(flag: &str, text: &str) -> Result<Vec2, String> {
    let bad = || format!("error: `--{flag} {text}`: expected two numbers U,V such as 2,1");
    let (a, b) = text.split_once(',').ok_or_else(bad)?;
    let a: f32 = a.trim().parse().map_err(|_| bad())?;
    let b: f32 = b.trim().parse().map_err(|_| bad())?;
    Ok(Vec2::new(a, b))
}

fn parse_background(text: &str) -> Result<Background, String> {
    let bad = || format!("error: `--background {text}`: expected env, R,G,B (0 to 1) or #rrggbb");
    let t = text.trim();
    if t.eq_ignore_ascii_case("env") {
        return Ok(Background::Environment);
    }
    if let Some(hex) = t.strip_prefix('#') {
        if hex.len() != 6 || !hex.is_ascii() {
            return Err(bad());
        }
        let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).map_err(|_| bad());
        let c = Vec3::new(
            f32::from(byte(0)?),
            f32::from(byte(2)?),
            f32::from(byte(4)?),
        ) / 255.0;
        return Ok(Background::Solid(c));
    }
    let parts: Vec<f32> = t
        .split(',')
        .map(|s| s.trim().parse::<f32>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    match parts[..] {
        [r, g, b] if [r, g, b].iter().all(|c| (0.0..=1.0).contains(c)) => {
            Ok(Background::Solid(Vec3::new(r, g, b)))
        }
        _ => Err(bad()),
    }
}

/// The library options for `args`.
pub fn options(args: &PreviewArgs) -> Result<PreviewOptions, String> {
    let (width, height) = parse_size(&args.size)?;
    let opts = PreviewOptions {
        shape: match args.shape {
            ShapeArg::Sphere => ShapeKind::Sphere,
            ShapeArg::Plane => ShapeKind::Plane,
            ShapeArg::Cylinder => ShapeKind::Cylinder,
            ShapeArg::Torus => ShapeKind::Torus,
        },
        mesh: args.mesh.clone(),
        tess: args.tess,
        tiling: args
            .tiling
            .as_deref()
            .map(|t| parse_pair("tiling", t))
            .transpose()?,
        mode: match args.mode {
            ModeArg::Bump => PreviewMode::Bump,
            ModeArg::Flat => PreviewMode::Flat,
            ModeArg::Displace => PreviewMode::Displace,
            ModeArg::Normals => PreviewMode::Normals,
            ModeArg::Height => PreviewMode::Height,
        },
        width,
        height,
        spp: args.spp,
        shading_rate: args.shading_rate,
        view: ViewOptions {
            azimuth_deg: args.azimuth,
            elevation_deg: args.elevation,
            distance: args.camera_distance,
            fov_deg: Some(args.fov),
        },
        params: args.param.clone(),
        background: parse_background(&args.background)?,
        compare: args.compare,
        ..PreviewOptions::default()
    };
    // Refuse absurd sizes now, before reading or compiling anything.
    preview::check_options(&opts).map_err(|e| e.to_string())?;
    Ok(opts)
}

fn environment(args: &PreviewArgs) -> Result<Environment, String> {
    match &args.env {
        None => Ok(Environment::default()),
        Some(path) => EquirectImage::load(path)
            .map(Environment::image)
            .map_err(|e| format!("error: {e}")),
    }
}

fn output_path(args: &PreviewArgs) -> Result<PathBuf, String> {
    let output = match &args.output {
        Some(p) => p.clone(),
        None if args.file == "-" => {
            return Err("error: reading standard input: name the output with -o OUT.png (or -o - for standard output)".into());
        }
        None => Path::new(&args.file).with_extension("png"),
    };
    // The image must not replace the shader it renders (`preview art.png`
    // of a source named so, or `-o` naming the source).
    if crate::cli::is_source_file(&args.file, &output) {
        return Err(format!(
            "error: the output {} is the source file itself: name the image with -o OUT.png",
            output.display()
        ));
    }
    Ok(output)
}

/// An indicatif bar on standard error that only appears once the work has
/// taken half a second (and never when quiet or not a terminal).
struct Bar {
    bar: ProgressBar,
    /// When the current piece of work began.
    started: Mutex<Instant>,
    visible: AtomicBool,
    enabled: bool,
}

impl Bar {
    fn new(quiet: bool) -> Bar {
        let bar = ProgressBar::hidden();
        if let Ok(style) =
            ProgressStyle::with_template("{msg:>10} [{bar:40}] {percent:>3}% {elapsed_precise}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        Bar {
            bar,
            started: Mutex::new(Instant::now()),
            visible: AtomicBool::new(false),
            enabled: !quiet && std::io::stderr().is_terminal(),
        }
    }
}

impl Progress for Bar {
    fn begin(&self, what: &str, total: u64) {
        if let Ok(mut started) = self.started.lock() {
            *started = Instant::now();
        }
        self.bar.set_message(what.to_string());
        self.bar.set_length(total);
        self.bar.set_position(0);
    }

    fn advance(&self, steps: u64) {
        self.bar.inc(steps);
        if self.enabled
            && !self.visible.load(Ordering::Relaxed)
            && self
                .started
                .lock()
                .is_ok_and(|s| s.elapsed() > Duration::from_millis(500))
            && !self.visible.swap(true, Ordering::Relaxed)
        {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }

    fn end(&self) {
        self.bar.finish_and_clear();
        // Hidden again until the next long render (watch reuses the bar).
        self.bar.set_draw_target(ProgressDrawTarget::hidden());
        self.visible.store(false, Ordering::Relaxed);
    }
}

/// `wrinkle preview`.
pub fn run(args: &PreviewArgs) -> Result<(), String> {
    let started = Instant::now();
    let opts = options(args)?;
    let output = output_path(args)?;
    let env = environment(args)?;
    let (bytes, name) = crate::cli::read_source(&args.file)?;
    let bar = Bar::new(args.quiet);
    let result = preview::preview_source(&bytes, &name, &opts, &env, &bar, None)
        .map_err(|e| e.to_string())?;
    let t = Instant::now();
    let png = preview::encode_png(&result.image).map_err(|e| e.to_string())?;
    let encode = t.elapsed();
    if output == Path::new("-") {
        write_stdout(&png).map_err(|failure| failure.0)?;
    } else {
        preview::write_atomically(&output, &png).map_err(|e| e.to_string())?;
    }
    if args.timings {
        write_stderr(&format!(
            "timings: {}, PNG {:.1} ms, total {:.1} ms ({}×{}, {} spp, {} threads)",
            result.timings,
            encode.as_secs_f64() * 1e3,
            started.elapsed().as_secs_f64() * 1e3,
            result.image.width,
            result.image.height,
            opts.spp,
            rayon::current_num_threads()
        ));
    }
    Ok(())
}

/// `wrinkle watch`: runs until interrupted.
pub fn watch(args: &WatchArgs) -> Result<(), String> {
    let p = &args.preview;
    if p.file == "-" {
        return Err("error: watch needs a file to watch, not standard input".into());
    }
    let output = output_path(p)?;
    if output == Path::new("-") {
        return Err("error: watch writes an image file: name it with -o OUT.png".into());
    }
    let config = WatchConfig {
        input: PathBuf::from(&p.file),
        output,
        options: options(p)?,
        debounce: Duration::from_millis(args.debounce),
    };
    let env = environment(p)?;
    let bar = Bar::new(p.quiet);
    let stop = AtomicBool::new(false);
    let quiet = p.quiet;
    let timings = p.timings;
    let mut announced = false;
    watch::watch(&config, &env, &bar, &stop, &mut |event| match event {
        WatchEvent::Rendered { output, timings: t } => {
            if !quiet {
                if timings {
                    write_stderr(&format!("wrote {} ({t})", output.display()));
                } else {
                    write_stderr(&format!("wrote {}", output.display()));
                }
            }
        }
        // Diagnostics always print: they are the point of watching.
        WatchEvent::Failed(message) => {
            write_stderr(&message);
            if !quiet {
                write_stderr("(keeping the last good image)");
            }
        }
        WatchEvent::Waiting => {
            if !quiet && !announced {
                write_stderr(&format!(
                    "watching {} (Ctrl-C to stop)",
                    config.input.display()
                ));
                announced = true;
            }
        }
    })
    .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("1024x768"), Ok((1024, 768)));
        assert_eq!(parse_size("256"), Ok((256, 256)));
        assert_eq!(parse_size("64×32"), Ok((64, 32)));
        assert!(parse_size("12x").is_err());
        assert!(parse_size("-5").is_err());
    }

    #[test]
    fn backgrounds_parse() {
        assert_eq!(parse_background("env"), Ok(Background::Environment));
        assert_eq!(
            parse_background("#ff0000"),
            Ok(Background::Solid(Vec3::new(1.0, 0.0, 0.0)))
        );
        assert_eq!(
            parse_background("0,0.5,1"),
            Ok(Background::Solid(Vec3::new(0.0, 0.5, 1.0)))
        );
        assert!(parse_background("2,0,0").is_err());
        assert!(parse_background("#12345").is_err());
    }
}
