//! JIT benchmark: `cargo bench -p wrinkle-runtime --bench jit [-- NAME…]`.
//!
//! For six shaders (`benches/shaders/*.bump`) it prints single-threaded
//! M evaluations/s of `(F, F_u, F_v)` for (a) the JIT (batches of 4096
//! points), (b) the reference interpreter, (c) the same `F` with a
//! hand-derived gradient in plain Rust (`native.rs`, std `f32` math), (d)
//! central differences over the JIT's height (5 height evaluations per
//! point); then the JIT's compile time for those shaders and every file in
//! `examples/`, and the 1 → 2 thread scaling of `eval_grad_grid`. Every rate
//! is the best of five runs of at least 0.3 s, the methods compared taking
//! turns. Before timing, (c) is checked
//! against the JIT at every benchmark point, so both compute the same thing.
//! Names after `--` select shaders.

mod native;

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use wrinkle_compiler::interp::{Interpreter, Value};
use wrinkle_compiler::ir::{Module, ParamValues};
use wrinkle_runtime::jit::{JitOptions, JitShader};

/// Points per batch.
const N: usize = 4096;
/// Minimum duration of one timing run.
const RUN: Duration = Duration::from_millis(300);
/// Relative (to max(1, |value|)) tolerance of the native-vs-JIT check.
const AGREE: f32 = 1e-4;

struct Shader {
    name: &'static str,
    what: &'static str,
    native: fn(f32, f32) -> [f32; 3],
}

const SHADERS: [Shader; 6] = [
    Shader {
        name: "ripples",
        what: "sin/cos-heavy",
        native: native::ripples,
    },
    Shader {
        name: "bricks",
        what: "mod, smoothstep",
        native: native::bricks,
    },
    Shader {
        name: "fbm",
        what: "perlin fbm, 6 octaves",
        native: native::fbm6,
    },
    Shader {
        name: "worley",
        what: "worley F2-F1",
        native: native::worley,
    },
    Shader {
        name: "warp",
        what: "domain-warped fbm",
        native: native::warp,
    },
    Shader {
        name: "hash",
        what: "value noise, hash3",
        native: native::hash,
    },
];

fn main() {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (u, v) = points(N);
    println!(
        "JIT benchmark: {N} points per batch, single thread, best of {ROUNDS} round-robin runs ≥ {RUN:?}"
    );
    println!();
    println!(
        "(a) is the JIT as the renderer compiles it (fast f32 sin/cos); (a') the default, precise one (f64 sin/cos)."
    );
    println!();
    println!(
        "| shader | kind | (a) JIT M/s | (a') JIT precise M/s | (b) interp M/s | (c) Rust M/s | (d) FD M/s | JIT/(c) | JIT'/(c) | JIT/interp | JIT'/interp | JIT/FD |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut selected = Vec::new();
    for shader in &SHADERS {
        if !filters.is_empty() && !filters.iter().any(|f| shader.name.contains(f.as_str())) {
            continue;
        }
        let path = root
            .join("benches/shaders")
            .join(format!("{}.bump", shader.name));
        let module = load(&path);
        let jit = JitShader::compile_with(&module, JitOptions::FAST).expect("JIT compile");
        let precise = JitShader::compile(&module).expect("JIT compile");
        let params = ParamValues::defaults(&module);
        check_native(shader, &jit, &params, &u, &v);
        check_native(shader, &precise, &params, &u, &v);
        let rates = best_rates(&mut [
            &mut jit_run(&jit, &params, &u, &v),
            &mut jit_run(&precise, &params, &u, &v),
            &mut interp_run(&module, &params, &u, &v),
            &mut native_run(shader.native, &u, &v),
            &mut fd_run(&jit, &params, &u, &v),
        ]);
        let [a, a2, b, c, d] = [rates[0], rates[1], rates[2], rates[3], rates[4]];
        println!(
            "| {} | {} | {a:.2} | {a2:.2} | {b:.4} | {c:.2} | {d:.2} | {:.2}× | {:.2}× | {:.0}× | {:.0}× | {:.1}× |",
            shader.name,
            shader.what,
            a / c,
            a2 / c,
            a / b,
            a2 / b,
            a / d
        );
        selected.push((shader.name, path, module, jit, params));
    }

    println!();
    println!(
        "Compile time, best of 3 (front end: parse, sema, inlining, autodiff, opt, prelude included; JIT: Cranelift, all entry points, fast sin/cos as the renderer compiles them; JIT': the precise default):"
    );
    println!();
    println!("| file | front end ms | JIT ms | height / height_grad / albedo ms | JIT' ms |");
    println!("|---|---:|---:|---|---:|");
    let mut files: Vec<PathBuf> = selected.iter().map(|s| s.1.clone()).collect();
    let mut examples: Vec<PathBuf> = std::fs::read_dir(root.join("../examples"))
        .expect("examples/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bump"))
        .collect();
    examples.sort();
    files.extend(examples);
    // The gallery rock as it was, on 3D noise: the heaviest shader we have.
    files.push(root.join("benches/shaders/rock3d.bump"));
    let mut worst = (0.0f64, String::new());
    for path in &files {
        let (front, jit, parts) = compile_times(path, JitOptions::FAST);
        let (_, precise, _) = compile_times(path, JitOptions::default());
        let name = display_name(root, path);
        if jit > worst.0 {
            worst = (jit, name.clone());
        }
        println!("| {name} | {front:.2} | {jit:.2} | {parts} | {precise:.2} |");
    }
    println!();
    println!("slowest JIT compile: {} ({:.2} ms)", worst.1, worst.0);

    println!();
    println!("Grid helper (eval_grad_grid, 1024×1024) on rayon pools of 1 and 2 threads:");
    println!();
    println!("| shader | 1 thread M/s | 2 threads M/s | scaling | CPU cores held, 1 / 2 threads |");
    println!("|---|---:|---:|---:|---|");
    for (name, _, _, jit, params) in &selected {
        let (one, two) = grid_rates(jit, params);
        let cores =
            |threads| grid_cpu_use(jit, params, threads).map_or("?".into(), |c| format!("{c:.2}"));
        let cores = format!("{} / {}", cores(1), cores(2));
        println!(
            "| {name} | {one:.2} | {two:.2} | {:.2}× | {cores} |",
            two / one
        );
    }
}

/// Deterministic pseudo-random points in [0, 1)² (no alignment with any
/// shader's lattice).
fn points(n: usize) -> (Vec<f32>, Vec<f32>) {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n).map(|_| (next(), next())).unzip()
}

fn load(path: &Path) -> Module {
    let source = std::fs::read_to_string(path).expect("read shader");
    match wrinkle_compiler::compile(&source, &path.display().to_string()) {
        Ok(compiled) => compiled.module,
        Err(e) => panic!("{} does not compile: {e:?}", path.display()),
    }
}

fn display_name(root: &Path, path: &Path) -> String {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let dir = if path.starts_with(root.join("benches")) {
        "runtime/benches/shaders/"
    } else {
        "examples/"
    };
    format!("{dir}{}", name.unwrap_or_default())
}

/// Timing rounds: the methods of one comparison run round-robin, so load
/// from other processes on a shared machine hits them alike.
const ROUNDS: usize = 5;

/// Best rate in M points/s of each of `runs` (each evaluates and returns
/// a number of points), measured round-robin.
fn best_rates(runs: &mut [&mut dyn FnMut() -> usize]) -> Vec<f64> {
    let mut best = vec![0.0f64; runs.len()];
    for run in runs.iter_mut() {
        run();
    }
    for _ in 0..ROUNDS {
        for (run, best) in runs.iter_mut().zip(&mut best) {
            let start = Instant::now();
            let mut points = 0;
            while start.elapsed() < RUN {
                points += run();
            }
            *best = best.max(points as f64 / start.elapsed().as_secs_f64() / 1e6);
        }
    }
    best
}

fn jit_run<'a>(
    jit: &'a JitShader,
    params: &'a ParamValues,
    u: &'a [f32],
    v: &'a [f32],
) -> impl FnMut() -> usize + 'a {
    let (mut f, mut du, mut dv) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
    move || {
        jit.eval_grad(params, u, v, &mut f, &mut du, &mut dv)
            .expect("eval_grad");
        black_box((&f, &du, &dv));
        N
    }
}

fn interp_run<'a>(
    module: &'a Module,
    params: &ParamValues,
    u: &'a [f32],
    v: &'a [f32],
) -> impl FnMut() -> usize + 'a {
    let mut interp = Interpreter::new(&module.height_grad, params).expect("interpreter");
    let mut i = 0;
    move || {
        for _ in 0..16 {
            let args = [Value::Float(u[i % N]), Value::Float(v[i % N])];
            black_box(interp.eval(&args).expect("interp eval"));
            i += 1;
        }
        16
    }
}

fn native_run<'a>(
    f: fn(f32, f32) -> [f32; 3],
    u: &'a [f32],
    v: &'a [f32],
) -> impl FnMut() -> usize + 'a {
    let (mut h, mut du, mut dv) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
    move || {
        for i in 0..N {
            let [a, b, c] = f(black_box(u[i]), black_box(v[i]));
            h[i] = a;
            du[i] = b;
            dv[i] = c;
        }
        black_box((&h, &du, &dv));
        N
    }
}

/// Central differences over the JIT's height: F at (u, v) and the four
/// points ±h, all in one batch of 5N (the offset points are built outside
/// the timed loop, which favours this method slightly).
fn fd_run<'a>(
    jit: &'a JitShader,
    params: &'a ParamValues,
    u: &[f32],
    v: &[f32],
) -> impl FnMut() -> usize + 'a {
    const H: f32 = 1e-3;
    let mut us = Vec::with_capacity(5 * N);
    let mut vs = Vec::with_capacity(5 * N);
    for (du, dv) in [(0.0, 0.0), (H, 0.0), (-H, 0.0), (0.0, H), (0.0, -H)] {
        us.extend(u.iter().map(|x| x + du));
        vs.extend(v.iter().map(|y| y + dv));
    }
    let mut out = vec![0.0; 5 * N];
    let (mut f, mut fu, mut fv) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
    move || {
        jit.eval_height(params, &us, &vs, &mut out)
            .expect("eval_height");
        for i in 0..N {
            f[i] = out[i];
            fu[i] = (out[N + i] - out[2 * N + i]) * (0.5 / H);
            fv[i] = (out[3 * N + i] - out[4 * N + i]) * (0.5 / H);
        }
        black_box((&f, &fu, &fv));
        N
    }
}

/// Asserts that the hand-written Rust agrees with the JIT at every
/// benchmark point (relative to max(1, |JIT|)).
fn check_native(shader: &Shader, jit: &JitShader, params: &ParamValues, u: &[f32], v: &[f32]) {
    let (mut f, mut du, mut dv) = (vec![0.0; N], vec![0.0; N], vec![0.0; N]);
    jit.eval_grad(params, u, v, &mut f, &mut du, &mut dv)
        .expect("eval_grad");
    let mut worst = (0.0f32, 0usize, 0usize);
    for i in 0..N {
        let native = (shader.native)(u[i], v[i]);
        for (k, (a, b)) in native.iter().zip([f[i], du[i], dv[i]]).enumerate() {
            let err = (a - b).abs() / b.abs().max(1.0);
            if err > worst.0 || err.is_nan() {
                worst = (err, i, k);
            }
        }
    }
    let (err, i, k) = worst;
    let native = (shader.native)(u[i], v[i]);
    let jit_value = [f[i], du[i], dv[i]][k];
    assert!(
        err <= AGREE,
        "{}: the Rust version disagrees with the JIT at ({}, {}), output {k}: {} vs {jit_value}",
        shader.name,
        u[i],
        v[i],
        native[k]
    );
}

/// (front end ms, JIT ms, per-entry breakdown), each the best of 3.
fn compile_times(path: &Path, options: JitOptions) -> (f64, f64, String) {
    let source = std::fs::read_to_string(path).expect("read shader");
    let mut front = f64::MAX;
    let mut jit_best = f64::MAX;
    let mut parts = String::new();
    for _ in 0..3 {
        let start = Instant::now();
        let module = match wrinkle_compiler::compile(&source, "bench.bump") {
            Ok(c) => c.module,
            Err(e) => panic!("{} does not compile: {e:?}", path.display()),
        };
        front = front.min(ms(start.elapsed()));
        let start = Instant::now();
        let jit = JitShader::compile_with(&module, options).expect("JIT compile");
        let elapsed = ms(start.elapsed());
        if elapsed < jit_best {
            jit_best = elapsed;
            let t = jit.compile_time();
            parts = format!(
                "{:.2} / {:.2} / {}",
                ms(t.height),
                ms(t.height_grad),
                t.albedo.map_or("-".into(), |a| format!("{:.2}", ms(a)))
            );
        }
    }
    (front, jit_best, parts)
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// M points/s of `eval_grad_grid` on pools of 1 and 2 threads.
fn grid_rates(jit: &JitShader, params: &ParamValues) -> (f64, f64) {
    const SIDE: usize = 1024;
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool")
        })
        .collect();
    let mut outs = vec![vec![0.0f32; SIDE * SIDE]; 6];
    let (one, two) = outs.split_at_mut(3);
    let grid = |pool: &rayon::ThreadPool, out: &mut [Vec<f32>]| {
        let [f, du, dv] = out else { unreachable!() };
        pool.install(|| jit.eval_grad_grid(params, SIDE, SIDE, f, du, dv))
            .expect("grid");
        black_box(&out);
        SIDE * SIDE
    };
    let rates = best_rates(&mut [&mut || grid(&pools[0], one), &mut || grid(&pools[1], two)]);
    (rates[0], rates[1])
}

/// CPU time this process has used (user + system), from /proc/self/stat
/// (Linux; None elsewhere).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are the
    // 14th and 15th fields of the whole line, in clock ticks (100 Hz).
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// Cores' worth of CPU time the grid gets on a pool of `threads`: CPU
/// seconds per wall second over one second of grids (on an idle machine,
/// `threads`). Below that, other processes held the cores.
fn grid_cpu_use(jit: &JitShader, params: &ParamValues, threads: usize) -> Option<f64> {
    const SIDE: usize = 1024;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let mut out = vec![vec![0.0f32; SIDE * SIDE]; 3];
    let [f, du, dv] = out.as_mut_slice() else {
        return None;
    };
    let cpu = cpu_seconds()?;
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(1) {
        pool.install(|| jit.eval_grad_grid(params, SIDE, SIDE, f, du, dv))
            .expect("grid");
    }
    Some((cpu_seconds()? - cpu) / start.elapsed().as_secs_f64())
}
