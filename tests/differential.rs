//! Differential test: random well-typed programs (`support/bumpgen.rs`, every
//! construct of the language) run on the reference interpreter, the
//! Cranelift JIT and WGSL on a Vulkan adapter (lavapipe in CI), at random
//! points and with default and non-default params. The back ends must agree
//! with the interpreter within SPEC §9 (1e-5 relative or 1e-6 absolute),
//! and autodiff must agree with finite differences of the interpreter's
//! `height` wherever the function is smooth there.
//!
//! Two things are not bugs and are excused, visibly counted:
//! - a mismatch at a point where the interpreter's own output jumps within
//!   1e-4 of it (a 1-ulp difference in a transcendental moves `floor`,
//!   `step`, a hash cell or a comparison across its edge; chaotic programs
//!   like `sin(1000 * x)` amplify an ulp the same way);
//! - on the GPU only, a point whose reference value is not finite or huge,
//!   or where the interpreter passes through a NaN or an infinity on the
//!   way (`u != pow(u, u)` for u < 0): WGSL lets implementations assume
//!   there are no infinities or NaNs;
//! - for the renderer's fast-math JIT (`JitOptions::FAST`, f32 `sin`/`cos`/
//!   `exp` within 1.6 ulp), a value off by at most twice what the
//!   interpreter's own output moves when u or v moves by 1 to 8 ulps (the
//!   program's conditioning, as in `runtime/tests/jit_shaders.rs`); the
//!   same for the precise JIT and for WGSL, but only in programs that call
//!   `tan`, the inverse trigonometric or the hyperbolic functions, whose
//!   JIT kernels are f32 ones in both flavours and whose Vulkan precision
//!   is several ulps (`regressions/diff-4be7f6cf7c0cdf09.bump`: a 1-ulp
//!   difference in `tanh` became 1.2e-6 in F_u on the JIT, and lavapipe's
//!   `tanh` 3.5e-6 once the lattice hash changed);
//! - on the GPU, a value off by at most twice what the interpreter moves
//!   when a float param moves by 1 to 8 ulps: Vulkan holds `exp2`, `pow`
//!   and their kin to a few ulps, on values from the params too
//!   (`perlin(pow(q1 / 0.140625, 1.03125))` at q1 ≈ (3.2, 3.8): lavapipe's
//!   `pow` moved F by 1.1e-5);
//! - for the fast JIT and WGSL, a value within 1e-4 of the output's median
//!   size over the program's points, the fast flavour's own bound
//!   (`q1 / fbm(constant point)` where the fbm is −0.0018: the fast
//!   `sin`/`cos`, and lavapipe's, left 1.1e-5 relative, and no move of u,
//!   v or the params shows it).
//!
//! 256 programs by default; `WRINKLE_DIFF_CASES=5000 cargo test --test
//! differential` runs more, `PROPTEST_RNG_SEED=N` another seed. Without a
//! Vulkan adapter the GPU part is skipped with a message (fails under
//! `CI=true`). A failure shrinks to a minimal program, prints its source and
//! saves it under `tests/shaders/regressions/` (review it, fix the bug, and
//! commit the file): `saved_regressions_agree` reruns every file there.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/bumpgen.rs"]
mod bumpgen;
#[path = "../compiler/tests/wgsl_support/gpu.rs"]
#[allow(dead_code)]
mod gpu;
#[path = "../runtime/tests/jit_support/ulp.rs"]
mod ulp;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, mpsc};
use std::time::{Duration, Instant};

use bumpgen::Program;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use ulp::nudge;
use wrinkle_compiler::back::wgsl::{Options, Target};
use wrinkle_compiler::interp::{Interpreter, Value};
use wrinkle_compiler::ir::{ConstValue, Module, ParamValues};
use wrinkle_runtime::jit::{JitError, JitOptions, JitShader};

/// SPEC §9: 1e-5 relative or 1e-6 absolute; NaN matches NaN, infinities exactly.
fn close(got: f32, want: f32) -> bool {
    if want.is_nan() || got.is_nan() {
        return want.is_nan() && got.is_nan();
    }
    if want.is_infinite() || got.is_infinite() {
        return want == got;
    }
    (got - want).abs() <= (1e-5 * want.abs()).max(1e-6)
}

/// Counters printed at the end (so a run shows what it really compared).
#[derive(Default, Debug)]
struct Stats {
    programs: usize,
    points: usize,
    gpu_points: usize,
    gpu_skipped_nonfinite: usize,
    excused_jumps: usize,
    /// Fast-JIT values excused by the program's conditioning.
    fast_ill_conditioned: usize,
    /// Fast-JIT values within 1e-4 of the output's scale (the median |value|
    /// over the points), the fast flavour's own bound (as in
    /// `runtime/tests/jit_shaders.rs`): a value that cancels inside the
    /// program, where no move of u or v shows it, can lose more.
    fast_within_scale: usize,
    /// WGSL values within the same bound: Vulkan's `sin` and `cos` are
    /// looser than the fast JIT's (lavapipe gave the fast JIT's value on
    /// `q1 / fbm(constant point)`).
    gpu_within_scale: usize,
    /// Precise-JIT values excused the same way, in programs that call a
    /// function whose precise kernel is still an f32 one (see
    /// [`uses_f32_kernels`]).
    precise_ill_conditioned: usize,
    /// WGSL values excused the same way, in the same programs: Vulkan
    /// holds `tanh` and its kin to several ulps at best.
    gpu_ill_conditioned: usize,
    /// WGSL values off by at most twice what the interpreter moves when a
    /// float param moves by 1 to 8 ulps (Vulkan's `exp2`, `pow` and kin are
    /// several ulps off, on values from the params as on any other).
    gpu_param_conditioned: usize,
    fd_checked: usize,
    fd_not_smooth: usize,
    rejected_limits: usize,
    /// Programs too large for the GPU part (see `GPU_MAX_EXPRS`).
    gpu_skipped_large: usize,
    /// GPU runs that timed out (see `GPU_TIMEOUT`).
    gpu_stalls: usize,
    slowest: f64,
    /// Seconds spent compiling, in the JIT, in the interpreter, on the GPU.
    seconds: [f64; 4],
}

/// The conditioning excuse: `got` is finite and off from `want` by at most
/// twice `spread`, what the interpreter's own output moves when u or v
/// moves by 1 to 8 ulps (an ulp or two of an inner value larger than u is
/// worth several ulps of u).
fn within_conditioning(got: f32, want: f32, spread: f32) -> bool {
    got.is_finite() && (got - want).abs() <= 2.0 * spread
}

/// The fast flavour's own bound, which WGSL is held to as well: `got` within
/// 1e-4 of `scale`, the output's median size over the program's points.
fn within_scale(got: f32, want: f32, scale: f32) -> bool {
    (got - want).abs() <= 1e-4 * scale
}

/// Whether a WGSL value that misses SPEC §9 is excused, and counted as
/// such: by the u/v conditioning (in programs calling an f32-kernel
/// function, see [`uses_f32_kernels`]), by the param conditioning, or by
/// [`within_scale`].
fn gpu_excused(
    reference: &mut Reference<'_>,
    approximate: bool,
    got: f32,
    want: f32,
    scale: f32,
    (u, v): (f32, f32),
    k: usize,
) -> bool {
    if approximate && within_conditioning(got, want, reference.spread(u, v, k)) {
        stats(|s| s.gpu_ill_conditioned += 1);
    } else if within_conditioning(got, want, reference.param_spread(u, v, k)) {
        stats(|s| s.gpu_param_conditioned += 1);
    } else if within_scale(got, want, scale) {
        stats(|s| s.gpu_within_scale += 1);
    } else {
        return false;
    }
    true
}

/// Whether `module` calls a function whose precise JIT kernel is an f32
/// polynomial (≤ 3.1 ulp, docs/language.md §6) rather than a correctly
/// rounded one. The interpreter's libm is not correctly rounded either
/// (glibc's `tanhf` was 0.59 ulp off where the JIT's was 0.41), so at an
/// ill-conditioned point the two may differ by what one ulp there becomes.
fn uses_f32_kernels(module: &Module) -> bool {
    use wrinkle_compiler::ir::{Builtin as B, ExprKind};
    let functions = [
        Some(&module.height),
        Some(&module.height_grad),
        module.albedo.as_ref(),
    ];
    functions.into_iter().flatten().any(|f| {
        f.exprs.iter().any(|e| {
            matches!(
                e.kind,
                ExprKind::Builtin(
                    B::Tan | B::Asin | B::Acos | B::Atan | B::Atan2 | B::Sinh | B::Cosh | B::Tanh,
                    _
                )
            )
        })
    })
}

fn timed<R>(phase: usize, f: impl FnOnce() -> R) -> R {
    let start = Instant::now();
    let r = f();
    let spent = start.elapsed().as_secs_f64();
    stats(|s| s.seconds[phase] += spent);
    r
}

static STATS: Mutex<Option<Stats>> = Mutex::new(None);

fn stats<R>(f: impl FnOnce(&mut Stats) -> R) -> R {
    let mut guard = STATS.lock().unwrap();
    f(guard.get_or_insert_with(Stats::default))
}

/// The interpreter over one module and param set.
struct Reference<'a> {
    module: &'a Module,
    params: ParamValues,
    height: Interpreter<'a>,
    grad: Interpreter<'a>,
    albedo: Option<Interpreter<'a>>,
}

impl<'a> Reference<'a> {
    fn new(module: &'a Module, params: &ParamValues) -> Self {
        Reference {
            module,
            params: params.clone(),
            height: Interpreter::new(&module.height, params).unwrap(),
            grad: Interpreter::new(&module.height_grad, params).unwrap(),
            albedo: module
                .albedo
                .as_ref()
                .map(|a| Interpreter::new(a, params).unwrap()),
        }
    }

    fn call(i: &mut Interpreter<'_>, u: f32, v: f32) -> Vec<f32> {
        i.eval(&[Value::Float(u), Value::Float(v)])
            .unwrap_or_else(|e| panic!("interpreter: {e:?}"))
            .components()
            .to_vec()
    }

    /// F, F_u, F_v (from height_grad), then albedo rgb (zeros when absent).
    fn outputs(&mut self, u: f32, v: f32) -> [f32; 6] {
        let g = Self::call(&mut self.grad, u, v);
        let a = match &mut self.albedo {
            Some(i) => Self::call(i, u, v),
            None => vec![0.0; 3],
        };
        [g[0], g[1], g[2], a[0], a[1], a[2]]
    }

    fn height(&mut self, u: f32, v: f32) -> f32 {
        Self::call(&mut self.height, u, v)[0]
    }

    /// How far output `k` at (u, v) moves when one float param component
    /// moves by 1 to 8 ulps: the sensitivity of values computed from the
    /// params alone, which no move of u or v shows (a GPU `pow` of a param
    /// a few ulps off, fed to `perlin`).
    fn param_spread(&mut self, u: f32, v: f32, k: usize) -> f32 {
        let centre = self.outputs(u, v)[k];
        let mut spread = 0.0f32;
        for (index, value) in self.params.values.iter().enumerate() {
            let ConstValue::Float(components) = value else {
                continue;
            };
            for c in 0..components.len() {
                for steps in [-8, -4, -2, -1, 1, 2, 4, 8] {
                    let mut moved = self.params.clone();
                    if let ConstValue::Float(x) = &mut moved.values[index] {
                        x[c] = nudge(x[c], steps);
                    }
                    let out = Reference::new(self.module, &moved).outputs(u, v)[k];
                    if out.is_finite() {
                        spread = spread.max((out - centre).abs());
                    }
                }
            }
        }
        spread
    }

    /// Whether output `k` (or F) jumps within 1e-4 of (u, v).
    fn jumps(&mut self, u: f32, v: f32, k: usize) -> bool {
        let centre = self.outputs(u, v);
        let d = 1e-4;
        [(d, 0.0), (-d, 0.0), (0.0, d), (0.0, -d)]
            .iter()
            .any(|&(du, dv)| {
                let n = self.outputs(u + du, v + dv);
                [0, k].iter().any(|&c| {
                    let (a, b) = (centre[c], n[c]);
                    !(a.is_finite() && b.is_finite()) || (a - b).abs() > 1e-2 * (1.0 + a.abs())
                })
            })
    }

    /// Whether some entry point passes through a NaN or an infinity at
    /// (u, v) (fresh interpreters, so nothing is left from other points):
    /// WGSL may assume that never happens, `u != pow(u, u)` for u < 0
    /// included.
    fn non_finite_inside(&self, u: f32, v: f32) -> bool {
        let m = self.module;
        [Some(&m.height_grad), m.albedo.as_ref()]
            .into_iter()
            .flatten()
            .any(|f| {
                let mut fresh = Interpreter::new(f, &self.params).unwrap();
                let _ = fresh.eval(&[Value::Float(u), Value::Float(v)]);
                fresh.saw_non_finite()
            })
    }

    /// How far output `k` moves when u or v moves by 1 to 8 ulps: the
    /// program's own sensitivity to a last-bit change at (u, v).
    fn spread(&mut self, u: f32, v: f32, k: usize) -> f32 {
        let centre = self.outputs(u, v)[k];
        let mut spread = 0.0f32;
        for steps in [-8, -4, -2, -1, 1, 2, 4, 8] {
            for (du, dv) in [(nudge(u, steps), v), (u, nudge(v, steps))] {
                spread = spread.max((self.outputs(du, dv)[k] - centre).abs());
            }
        }
        spread
    }

    /// Autodiff vs central differences of `height` in f32 (Richardson over
    /// h = 4e-3, 2e-3, 1e-3): checked only where two extrapolations agree
    /// and the central differences over 2e-4 and 2e-5 agree with them (the
    /// function is smooth at these scales); 2e-2 relative.
    fn check_fd(&mut self, u: f32, v: f32, grad: [f32; 3]) -> Result<bool, String> {
        let mut checked = false;
        for (axis, want) in [(0, grad[1]), (1, grad[2])] {
            let coordinate = if axis == 0 { u } else { v };
            let mut at = |x: f32| {
                if axis == 0 {
                    f64::from(self.height(x, v))
                } else {
                    f64::from(self.height(u, x))
                }
            };
            // Divided by the distance between the two f32 points actually
            // evaluated, which at the finest step differs from 2h by up to
            // a few percent.
            let mut central = |h: f32| {
                let (above, below) = (coordinate + h, coordinate - h);
                (at(above) - at(below)) / (f64::from(above) - f64::from(below))
            };
            let (c4, c2, c1) = (central(4e-3), central(2e-3), central(1e-3));
            // The slopes at far finer steps: a sawtooth whose teeth are
            // narrower than the steps above (`(u * u) % 0.008`) fools the
            // Richardson agreement; teeth down to 2e-5 wide fool no step
            // (`u % 0.000201` fooled 2e-4 as well, seed 31337).
            let fine = [central(2e-4), central(2e-5)];
            let (r1, r2) = ((4.0 * c2 - c4) / 3.0, (4.0 * c1 - c2) / 3.0);
            let scale = 1.0 + r2.abs() + f64::from(grad[0].abs());
            if !(r1.is_finite() && r2.is_finite()) || (r1 - r2).abs() > 1e-3 * scale || scale > 1e3
            {
                continue;
            }
            if fine
                .iter()
                .any(|f| !f.is_finite() || (f - r2).abs() > 1e-2 * scale)
            {
                continue;
            }
            // Flat in f32 at every step while the real function is not: a
            // term absorbed by rounding (`2147483647.0 + v`), which autodiff
            // differentiates and finite differences cannot see.
            if [c4, c2, c1, fine[0], fine[1]] == [0.0; 5] {
                continue;
            }
            checked = true;
            if (f64::from(want) - r2).abs() > 2e-2 * scale {
                return Err(format!(
                    "d/d{} by autodiff {want}, by finite differences {r2} (h-steps {c4} {c2} {c1})",
                    ["u", "v"][axis]
                ));
            }
        }
        Ok(checked)
    }
}

/// F, F_u, F_v, then albedo rgb (zeros when absent) of `jit` at every
/// point, laid out like [`Reference::outputs`].
fn jit_outputs(
    jit: &JitShader,
    module: &Module,
    params: &ParamValues,
    us: &[f32],
    vs: &[f32],
) -> Result<Vec<[f32; 6]>, JitError> {
    let n = us.len();
    let (mut f, mut du, mut dv) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    jit.eval_grad(params, us, vs, &mut f, &mut du, &mut dv)?;
    let (mut r, mut g, mut b) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    if module.albedo.is_some() {
        jit.eval_albedo(params, us, vs, &mut r, &mut g, &mut b)?;
    }
    Ok((0..n)
        .map(|i| [f[i], du[i], dv[i], r[i], g[i], b[i]])
        .collect())
}

/// Lavapipe's shader compiler takes minutes on the largest generated
/// programs (noise inlined many times over): those skip the GPU, counted.
const GPU_MAX_EXPRS: usize = 2500;

const NAMES: [&str; 6] = ["F", "F_u", "F_v", "albedo.r", "albedo.g", "albedo.b"];

fn check(p: &Program) -> Result<(), TestCaseError> {
    let started = Instant::now();
    let result = check_program(p);
    let spent = started.elapsed().as_secs_f64();
    if spent > 2.0 {
        eprintln!("differential: slow program ({spent:.1}s):\n{}", p.source());
    }
    stats(|s| s.slowest = s.slowest.max(spent));
    result
}

fn check_program(p: &Program) -> Result<(), TestCaseError> {
    let assignments: Vec<Vec<String>> = (0..p.param_sets.len()).map(|k| p.assignments(k)).collect();
    check_source(&p.source(), &p.points, &assignments)
}

/// The whole comparison for one source at `points`, with the defaults and
/// then each list of `NAME=VALUE` assignments.
fn check_source(
    source: &str,
    points: &[(f32, f32)],
    assignments: &[Vec<String>],
) -> Result<(), TestCaseError> {
    let source = source.to_string();
    let compiled = match timed(0, || wrinkle_compiler::compile(&source, "generated.bump")) {
        Ok(c) => c,
        Err(e) => {
            let text = e.render();
            // Runtime-bounded loops around noise can exceed the cost limit:
            // a correct refusal, not a generator bug.
            if text.contains("operations") {
                stats(|s| s.rejected_limits += 1);
                return Err(TestCaseError::reject("over the cost limit"));
            }
            return Err(TestCaseError::fail(format!(
                "generated program does not compile:\n{text}\n{source}"
            )));
        }
    };
    let module = &compiled.module;
    let jit = timed(1, || JitShader::compile(module))
        .map_err(|e| TestCaseError::fail(format!("JIT compile: {e}\n{source}")))?;
    let fast = timed(1, || JitShader::compile_with(module, JitOptions::FAST))
        .map_err(|e| TestCaseError::fail(format!("fast JIT compile: {e}\n{source}")))?;
    let mut param_sets = vec![ParamValues::defaults(module)];
    for set in assignments {
        let mut values = ParamValues::defaults(module);
        for a in set {
            wrinkle_compiler::params::apply_assignment(module, &mut values, a)
                .map_err(|e| TestCaseError::fail(format!("param {a}: {e:?}\n{source}")))?;
        }
        param_sets.push(values);
    }
    let us: Vec<f32> = points.iter().map(|q| q.0).collect();
    let vs: Vec<f32> = points.iter().map(|q| q.1).collect();
    let n = us.len();
    for params in &param_sets {
        let mut reference = timed(2, || Reference::new(module, params));
        let want: Vec<[f32; 6]> = timed(2, || {
            (0..n).map(|i| reference.outputs(us[i], vs[i])).collect()
        });
        let context = |i: usize| {
            format!(
                "at ({}, {}) with params {:?}\n{source}",
                us[i], vs[i], params.values
            )
        };

        let outputs = jit_outputs(&jit, module, params, &us, &vs)
            .map_err(|e| TestCaseError::fail(format!("JIT eval: {e}\n{source}")))?;
        let mut h = vec![0.0; n];
        jit.eval_height(params, &us, &vs, &mut h)
            .map_err(|e| TestCaseError::fail(format!("JIT eval: {e}\n{source}")))?;
        let fast_outputs = jit_outputs(&fast, module, params, &us, &vs)
            .map_err(|e| TestCaseError::fail(format!("fast JIT eval: {e}\n{source}")))?;
        // The fast flavour may also differ by what the interpreter itself
        // moves when u or v moves by an ulp or two (counted), and so may
        // the precise one where the program calls an f32 kernel.
        let approximate = uses_f32_kernels(module);
        // Each output's typical size: the median |value| over the points
        // (a median, so one huge value cannot make every error look small).
        let scale: Vec<f32> = (0..6)
            .map(|k| {
                let mut sizes: Vec<f32> = want
                    .iter()
                    .map(|w| w[k].abs())
                    .filter(|x| x.is_finite())
                    .collect();
                sizes.sort_by(f32::total_cmp);
                sizes.get(sizes.len() / 2).copied().unwrap_or(0.0)
            })
            .collect();
        for (flavour, got, fast) in [("JIT", &outputs, false), ("fast JIT", &fast_outputs, true)] {
            for i in 0..n {
                for k in 0..6 {
                    if close(got[i][k], want[i][k]) {
                        continue;
                    }
                    if reference.jumps(us[i], vs[i], k) {
                        stats(|s| s.excused_jumps += 1);
                        continue;
                    }
                    let spread = (fast || approximate).then(|| reference.spread(us[i], vs[i], k));
                    if let Some(spread) = spread
                        && within_conditioning(got[i][k], want[i][k], spread)
                    {
                        if fast {
                            stats(|s| s.fast_ill_conditioned += 1);
                        } else {
                            stats(|s| s.precise_ill_conditioned += 1);
                        }
                        continue;
                    }
                    if fast && within_scale(got[i][k], want[i][k], scale[k]) {
                        stats(|s| s.fast_within_scale += 1);
                        continue;
                    }
                    let spread = spread.map_or(String::new(), |s| format!(" (its spread {s})"));
                    return Err(TestCaseError::fail(format!(
                        "{flavour} {} = {} but the interpreter says {}{spread} {}",
                        NAMES[k],
                        got[i][k],
                        want[i][k],
                        context(i)
                    )));
                }
            }
        }
        for i in 0..n {
            if !close(h[i], want[i][0]) && !reference.jumps(us[i], vs[i], 0) {
                let ill_conditioned = approximate
                    && within_conditioning(h[i], want[i][0], reference.spread(us[i], vs[i], 0));
                if !ill_conditioned {
                    return Err(TestCaseError::fail(format!(
                        "JIT height = {} but the interpreter says {} {}",
                        h[i],
                        want[i][0],
                        context(i)
                    )));
                }
                stats(|s| s.precise_ill_conditioned += 1);
            }
            let interp_height = reference.height(us[i], vs[i]);
            if !close(interp_height, want[i][0]) && !reference.jumps(us[i], vs[i], 0) {
                return Err(TestCaseError::fail(format!(
                    "interpreter height = {interp_height} but its height_grad F = {} {}",
                    want[i][0],
                    context(i)
                )));
            }
            match timed(2, || {
                reference.check_fd(us[i], vs[i], [want[i][0], want[i][1], want[i][2]])
            }) {
                Ok(true) => stats(|s| s.fd_checked += 1),
                Ok(false) => stats(|s| s.fd_not_smooth += 1),
                Err(message) => {
                    return Err(TestCaseError::fail(format!("{message} {}", context(i))));
                }
            }
        }
        stats(|s| s.points += n);

        let exprs: usize = module.functions().map(|f| f.exprs.len()).sum();
        if exprs > GPU_MAX_EXPRS {
            stats(|s| s.gpu_skipped_large += 1);
        } else if let Some(out) = timed(3, || on_gpu(module, params, &us, &vs, &source))? {
            for i in 0..n {
                let got = [
                    out[i][1], out[i][2], out[i][3], out[i][4], out[i][5], out[i][6],
                ];
                for k in 0..6 {
                    if !want[i][k].is_finite() || want[i][k].abs() > 1e30 {
                        stats(|s| s.gpu_skipped_nonfinite += 1);
                        continue;
                    }
                    if !close(got[k], want[i][k]) {
                        if reference.jumps(us[i], vs[i], k) {
                            stats(|s| s.excused_jumps += 1);
                            continue;
                        }
                        if reference.non_finite_inside(us[i], vs[i]) {
                            stats(|s| s.gpu_skipped_nonfinite += 1);
                            continue;
                        }
                        if gpu_excused(
                            &mut reference,
                            approximate,
                            got[k],
                            want[i][k],
                            scale[k],
                            (us[i], vs[i]),
                            k,
                        ) {
                            continue;
                        }
                        return Err(TestCaseError::fail(format!(
                            "WGSL {} = {} but the interpreter says {} {}",
                            NAMES[k],
                            got[k],
                            want[i][k],
                            context(i)
                        )));
                    }
                }
                if close(out[i][0], want[i][0]) || !want[i][0].is_finite() {
                    continue;
                }
                if gpu_excused(
                    &mut reference,
                    approximate,
                    out[i][0],
                    want[i][0],
                    scale[0],
                    (us[i], vs[i]),
                    0,
                ) {
                    continue;
                }
                if !reference.jumps(us[i], vs[i], 0) && !reference.non_finite_inside(us[i], vs[i]) {
                    return Err(TestCaseError::fail(format!(
                        "WGSL height = {} but the interpreter says {} {}",
                        out[i][0],
                        want[i][0],
                        context(i)
                    )));
                }
            }
            stats(|s| s.gpu_points += n);
        }
    }
    stats(|s| s.programs += 1);
    Ok(())
}

/// One GPU run, done by a worker thread so that a lavapipe pathology (its
/// shader compiler takes minutes on a few generated programs) cannot stall
/// the test: after `GPU_TIMEOUT` the program is printed, the GPU part is
/// switched off for the rest of the run (the worker is still busy) and the
/// CPU comparisons go on.
struct GpuJob {
    module: Module,
    params: ParamValues,
    points: Vec<[f32; 2]>,
    reply: mpsc::Sender<Result<Vec<[f32; gpu::PROBE_VALUES]>, String>>,
}

const GPU_TIMEOUT: Duration = Duration::from_secs(10);
static GPU_STALLED: AtomicBool = AtomicBool::new(false);
/// The program that stalled last (its other param sets skip the GPU too).
static STALLED_SOURCE: Mutex<Option<String>> = Mutex::new(None);

/// A worker thread owning its own device: a stalled one is abandoned and
/// replaced (lavapipe compiles on the caller's thread, so the stall is
/// confined to that device).
fn spawn_worker() -> Option<mpsc::Sender<GpuJob>> {
    let gpu = gpu::gpu("differential")?;
    let (send, receive) = mpsc::channel::<GpuJob>();
    std::thread::spawn(move || {
        for job in receive {
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                gpu::run_probe(
                    &gpu,
                    &job.module,
                    &Options::default(),
                    &job.params,
                    &job.points,
                )
            }))
            .map_err(|e| {
                e.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
            });
            let _ = job.reply.send(result);
        }
    });
    Some(send)
}

/// The current worker (`None`: no adapter, or too many stalls).
static WORKER: Mutex<Option<Option<mpsc::Sender<GpuJob>>>> = Mutex::new(None);

/// After this many stalls the GPU part is switched off for the run.
const MAX_GPU_STALLS: usize = 3;

/// The probe values at each point from WGSL, or `None` when the GPU part is
/// skipped (no adapter, or stalled); an error when the WGSL does not parse.
fn on_gpu(
    module: &Module,
    params: &ParamValues,
    us: &[f32],
    vs: &[f32],
    source: &str,
) -> Result<Option<Vec<[f32; gpu::PROBE_VALUES]>>, TestCaseError> {
    let stalled_before = STALLED_SOURCE.lock().unwrap().as_deref() == Some(source);
    wgsl_parses(module, source)?;
    if stalled_before || GPU_STALLED.load(Ordering::Relaxed) {
        return Ok(None);
    }
    let Some(worker) = WORKER
        .lock()
        .unwrap()
        .get_or_insert_with(spawn_worker)
        .clone()
    else {
        return Ok(None);
    };
    let (reply, answer) = mpsc::channel();
    let job = GpuJob {
        module: module.clone(),
        params: params.clone(),
        points: us.iter().zip(vs).map(|(&u, &v)| [u, v]).collect(),
        reply,
    };
    worker.send(job).unwrap();
    let started = Instant::now();
    let answer = answer.recv_timeout(GPU_TIMEOUT);
    let spent = started.elapsed();
    if spent > Duration::from_secs(3) {
        eprintln!("differential: slow GPU run ({spent:?}):\n{source}");
    }
    match answer {
        Ok(Ok(out)) => Ok(Some(out)),
        Ok(Err(message)) => Err(TestCaseError::fail(format!(
            "GPU run failed: {message}\n{source}"
        ))),
        Err(_) => {
            let stalls = stats(|s| {
                s.gpu_stalls += 1;
                s.gpu_stalls
            });
            let what = if stalls >= MAX_GPU_STALLS {
                GPU_STALLED.store(true, Ordering::Relaxed);
                "GPU part OFF for the rest of this run"
            } else {
                // Abandon the busy worker; the next program gets a new device.
                *WORKER.lock().unwrap() = None;
                *STALLED_SOURCE.lock().unwrap() = Some(source.to_string());
                "skipped on the GPU, continuing on a fresh device"
            };
            eprintln!(
                "differential: the GPU took over {GPU_TIMEOUT:?} (lavapipe's shader compiler); {what}. Program:\n{source}"
            );
            Ok(None)
        }
    }
}

/// The generated WGSL must re-parse as text too: naga's WGSL front end
/// const-evaluates what its validator does not (it rejected inline
/// `sqrt(vec2(-1.5f))` before main's fix; see
/// `tests/shaders/ok/wgsl_const_domain.bump`).
fn wgsl_parses(module: &Module, source: &str) -> Result<(), TestCaseError> {
    let text = wrinkle_compiler::back::wgsl::write(module, Target::Wgsl, &Options::default())
        .map(|b| String::from_utf8(b).unwrap())
        .map_err(|e| TestCaseError::fail(format!("WGSL back end: {e}\n{source}")))?;
    naga::front::wgsl::parse_str(&text)
        .map(|_| ())
        .map_err(|e| {
            TestCaseError::fail(format!(
                "generated WGSL does not parse:\n{}\n{source}",
                e.emit_to_string(&text)
            ))
        })
}

#[test]
fn backends_agree_on_random_programs() {
    let cases = std::env::var("WRINKLE_DIFF_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let mut config = Config::with_cases(cases);
    config.rng_seed = match std::env::var("PROPTEST_RNG_SEED") {
        Ok(s) => RngSeed::Fixed(s.parse().expect("PROPTEST_RNG_SEED is a number")),
        Err(_) => RngSeed::Fixed(0xd1ff_5eed),
    };
    config.max_global_rejects = cases * 4;
    config.failure_persistence = None;
    let started = Instant::now();
    // Start the GPU worker (or print why the GPU part is skipped) up front.
    WORKER.lock().unwrap().get_or_insert_with(spawn_worker);
    let mut runner = TestRunner::new(config);
    let result = runner.run(&bumpgen::program(3), |p| check(&p));
    let s = stats(std::mem::take);
    eprintln!(
        "differential: {cases} cases in {:.1}s: {s:?}",
        started.elapsed().as_secs_f64()
    );
    if let Err(e) = result {
        if let proptest::test_runner::TestError::Fail(_, program) = &e {
            match save_regression(&program.source()) {
                Ok(path) => eprintln!("minimal failing program saved as {}", path.display()),
                Err(err) => eprintln!("could not save the failing program: {err}"),
            }
        }
        panic!("{e}");
    }
    assert!(
        s.programs * 2 >= cases as usize,
        "too few programs compiled and ran: {s:?}"
    );
    assert!(
        s.fd_checked * 4 >= s.points,
        "the finite-difference check saw too few smooth points: {s:?}"
    );
}

/// Where shrunk failures are saved, and where `saved_regressions_agree`
/// finds them.
fn regressions_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/shaders/regressions")
}

/// Writes a minimal failing program as `diff-<hash>.bump` (the name is a
/// hash of the source, so the same failure is saved once).
fn save_regression(source: &str) -> std::io::Result<std::path::PathBuf> {
    let dir = regressions_dir();
    std::fs::create_dir_all(&dir)?;
    let hash = source.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    let path = dir.join(format!("diff-{hash:016x}.bump"));
    std::fs::write(
        &path,
        format!("// Saved by tests/differential.rs: a shrunk back-end disagreement.\n{source}"),
    )?;
    Ok(path)
}

/// Every program saved under `tests/shaders/regressions/` still agrees on
/// every back end (the replay grid, default params).
#[test]
fn saved_regressions_agree() {
    let Ok(entries) = std::fs::read_dir(regressions_dir()) else {
        eprintln!("differential: no saved regressions");
        return;
    };
    let mut files: Vec<_> = entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "bump"))
        .collect();
    files.sort();
    let points = replay_points();
    for path in &files {
        let source = std::fs::read_to_string(path).unwrap();
        if let Err(e) = check_source(&source, &points, &[]) {
            panic!("{}: {e}", path.display());
        }
    }
    eprintln!("differential: {} saved regressions agree", files.len());
}

/// The finite-difference oracle must not take a sawtooth with teeth 2e-4
/// wide for a slope: at this point, seed 31337 (5,000 cases) saw the
/// Richardson steps and the 2e-4 step agree on -0.0062 (the teeth's
/// average) against autodiff's exact 1.
#[test]
fn a_fine_sawtooth_is_not_taken_for_a_slope() {
    let source = "param q1: float = 0.20124733 in -1..2;\n\
                  fn height(u: float, v: float) -> float { return u % (q1 * 0.001); }";
    if let Err(e) = check_source(source, &[(-1.30969, 1.1230773), (0.4, 0.5)], &[]) {
        panic!("{e}");
    }
}

/// The fixed points of `replay` and `saved_regressions_agree`.
fn replay_points() -> Vec<(f32, f32)> {
    (0..16)
        .map(|k| (-1.8 + 0.23 * k as f32, 1.3 - 0.17 * k as f32))
        .collect()
}

/// `WRINKLE_DIFF_REPLAY=FILE.bump cargo test --test differential replay`
/// runs the same comparison on one file (a saved failure) at a fixed grid
/// of points with its default params; without the variable it does nothing.
#[test]
fn replay() {
    let Ok(path) = std::env::var("WRINKLE_DIFF_REPLAY") else {
        return;
    };
    let source = std::fs::read_to_string(&path).unwrap();
    let points = replay_points();
    let started = Instant::now();
    if let Err(e) = check_source(&source, &points, &[]) {
        panic!("{e}");
    }
    eprintln!(
        "replay of {path}: agreed in {:.1}s: {:?}",
        started.elapsed().as_secs_f64(),
        stats(std::mem::take)
    );
}
