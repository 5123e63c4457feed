//! Integration tests of the standard prelude (`compiler/src/prelude/*.bump`),
//! compiled by the real compiler and run by the reference interpreter:
//! autodiff against finite differences (on dense grids and across lattice
//! cell borders), statistics and isotropy, periodicity, value snapshots of
//! every public function, and the documented values of the pattern helpers.
//!
//! Inputs are chosen so the f32 programs see exact numbers where it matters:
//! grid coordinates are multiples of 2^-16 and the scale to lattice units is
//! 4, so `u ± h` and `4u` are exact and finite differences see only the
//! noise's own rounding. The measured numbers are printed:
//! `cargo test --test prelude -- --nocapture`.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use wrinkle_compiler::interp::{Interpreter, Value};
use wrinkle_compiler::ir::ParamValues;
use wrinkle_compiler::params::apply_assignment;
use wrinkle_compiler::{Compiled, compile};

// ---------------------------------------------------------------- harness

/// Compiles a wrapper program, showing the diagnostics if it fails.
fn build(src: &str) -> Compiled {
    match compile(src, "prelude_test.bump") {
        Ok(c) => c,
        Err(e) => panic!("does not compile:\n{src}\n{}", e.render()),
    }
}

/// Reusable interpreters for one program at fixed param values, each built
/// on first use (building one compiles the function to a tape).
struct Eval<'a> {
    compiled: &'a Compiled,
    params: ParamValues,
    height: Option<Interpreter<'a>>,
    grad: Option<Interpreter<'a>>,
    albedo: Option<Interpreter<'a>>,
}

impl<'a> Eval<'a> {
    /// `assignments` are `NAME=VALUE` as on the command line.
    fn new(compiled: &'a Compiled, assignments: &[String]) -> Self {
        let mut params = ParamValues::defaults(&compiled.module);
        for a in assignments {
            apply_assignment(&compiled.module, &mut params, a).unwrap();
        }
        Eval {
            compiled,
            params,
            height: None,
            grad: None,
            albedo: None,
        }
    }

    fn value(&mut self, u: f32, v: f32) -> f32 {
        let (module, params) = (&self.compiled.module, &self.params);
        let interp = self
            .height
            .get_or_insert_with(|| Interpreter::new(&module.height, params).unwrap());
        let out = interp.eval(&[Value::Float(u), Value::Float(v)]);
        out.unwrap().as_float().unwrap()
    }

    /// `(F, F_u, F_v)` from the compiler's autodiff.
    fn grad(&mut self, u: f32, v: f32) -> [f32; 3] {
        let (module, params) = (&self.compiled.module, &self.params);
        let interp = self
            .grad
            .get_or_insert_with(|| Interpreter::new(&module.height_grad, params).unwrap());
        let out = interp.eval(&[Value::Float(u), Value::Float(v)]).unwrap();
        let c = out.components();
        [c[0], c[1], c[2]]
    }

    /// The `albedo` entry point, used to read three values at once.
    fn albedo(&mut self, u: f32, v: f32) -> [f32; 3] {
        let (module, params) = (&self.compiled.module, &self.params);
        let function = module.albedo.as_ref().expect("the program defines albedo");
        let interp = self
            .albedo
            .get_or_insert_with(|| Interpreter::new(function, params).unwrap());
        let out = interp.eval(&[Value::Float(u), Value::Float(v)]).unwrap();
        let c = out.components();
        [c[0], c[1], c[2]]
    }
}

/// splitmix64: a small deterministic generator, so every run samples the same points.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// `x` rounded to a multiple of 2^-16: then `x ± 2^-10`, `x + k` (k an
/// integer) and `4x` are exact in f32 for |x| < 256, and `0.375x + 0.625y`
/// for |x|, |y| ≤ 1.
fn exact(x: f64) -> f32 {
    ((x * 65536.0).round() / 65536.0) as f32
}

// ---------------------------------------------------------------- derivatives

/// (u, v) → lattice units in the derivative programs. A power of two keeps `4u` exact.
const SCALE: f64 = 4.0;

#[derive(Clone, Copy, PartialEq, Debug)]
enum Dim {
    Two,
    Three,
}

impl Dim {
    /// The lattice point of the derivative programs. The 3D plane's
    /// coefficients are exact binary fractions, so its z is exact too.
    fn point(self) -> &'static str {
        match self {
            Dim::Two => "vec2(u, v) * 4.0",
            Dim::Three => "vec3(u, v, 0.375 * u + 0.625 * v) * 4.0",
        }
    }

    /// The same point in f64.
    fn lattice(self, u: f64, v: f64) -> Vec<f64> {
        match self {
            Dim::Two => vec![SCALE * u, SCALE * v],
            Dim::Three => vec![SCALE * u, SCALE * v, SCALE * (0.375 * u + 0.625 * v)],
        }
    }

    /// ∂p/∂u and ∂p/∂v of `lattice`, in lattice units.
    fn jacobian(self) -> [Vec<f64>; 2] {
        match self {
            Dim::Two => [vec![SCALE, 0.0], vec![0.0, SCALE]],
            Dim::Three => [
                vec![SCALE, 0.0, 0.375 * SCALE],
                vec![0.0, SCALE, 0.625 * SCALE],
            ],
        }
    }
}

fn height_program(dim: Dim, call: &str) -> String {
    format!(
        "fn height(u: float, v: float) -> float {{\n    let p = {};\n    return {call};\n}}\n",
        dim.point()
    )
}

/// The finite-difference step in u and v: 1/256 of a lattice cell (the
/// finest fbm octave checked, the third, has cells 4 times smaller).
const STEP: f64 = 1.0 / 1024.0;

/// Absolute error bound of one f32 evaluation of a noise at |p| ≤ 8 (≈ 16 ulp of 1).
const EVAL_ERROR: f64 = 1e-6;

/// The same for the fractal sums: octave k samples perlin at
/// q_k ≈ 2^k p + offsets, |q_k| up to ~100, whose f32 rounding (~1e-5 cells)
/// times perlin's slope and the octave's weight dominates.
const FRACTAL_EVAL_ERROR: f64 = 4e-6;

/// Central difference of `height` along `axis` (0: u, 1: v); the ends are
/// exact in f32 for points from [`exact`], else the few-ulp error in their
/// distance is far below the tolerance.
fn central(e: &mut Eval, u: f32, v: f32, axis: usize, h: f64) -> f64 {
    let (lo, hi) = if axis == 0 {
        let (a, b) = ((u as f64 - h) as f32, (u as f64 + h) as f32);
        (e.value(a, v), e.value(b, v))
    } else {
        let (a, b) = ((v as f64 - h) as f32, (v as f64 + h) as f32);
        (e.value(u, a), e.value(u, b))
    };
    (hi as f64 - lo as f64) / (2.0 * h)
}

/// Richardson's extrapolation `(4 D(h) − D(2h)) / 3` of the central
/// difference: the h² truncation term cancels, leaving O(h⁴), while the
/// rounding error only grows from ε/h to 1.5 ε/h.
fn richardson(e: &mut Eval, u: f32, v: f32, axis: usize, h: f64) -> f64 {
    (4.0 * central(e, u, v, axis, h) - central(e, u, v, axis, 2.0 * h)) / 3.0
}

/// How far AD may be from [`richardson`]: its rounding error 1.5 ε/h (ε the
/// evaluation error), plus 1e-3 relative for what is left of truncation
/// (O(h⁴ f⁽⁵⁾)) and AD's own f32 rounding. A wrong derivative is off by a
/// sizable fraction of |AD|, far outside this.
fn fd_tolerance(ad: f64, h: f64, eval_error: f64) -> f64 {
    1.5 * eval_error / h + 1e-3 * ad.abs()
}

/// AD against Richardson FD over a set of points: the worst mismatch for
/// the report, and the first failures.
struct FdReport {
    eval_error: f64,
    points: usize,
    failed: usize,
    worst_abs: f64,
    worst_ratio: f64,
    failures: Vec<String>,
}

impl FdReport {
    /// `eval_error`: [`EVAL_ERROR`] or [`FRACTAL_EVAL_ERROR`].
    fn new(eval_error: f64) -> Self {
        FdReport {
            eval_error,
            points: 0,
            failed: 0,
            worst_abs: 0.0,
            worst_ratio: 0.0,
            failures: Vec::new(),
        }
    }

    /// Compares AD with Richardson FD at one point (both axes).
    fn check(&mut self, e: &mut Eval, u: f32, v: f32) {
        let h = STEP;
        let g = e.grad(u, v);
        self.points += 1;
        for axis in 0..2 {
            let ad = g[1 + axis] as f64;
            let fd = richardson(e, u, v, axis, h);
            let err = (ad - fd).abs();
            let tol = fd_tolerance(ad, h, self.eval_error);
            self.worst_abs = self.worst_abs.max(err);
            self.worst_ratio = self.worst_ratio.max(err / tol);
            // NaN counts as a failure.
            let within = err <= tol;
            if !within {
                self.failed += 1;
            }
            if !within && self.failures.len() < 8 {
                self.failures.push(format!(
                    "at ({u}, {v}) d/d{}: AD {ad} FD {fd} (error {err:.3e} > {tol:.3e})",
                    ["u", "v"][axis]
                ));
            }
        }
    }

    fn assert_ok(&self, what: &str) {
        eprintln!(
            "{what}: {} points, max |AD - FD| = {:.2e} ({:.2} of the tolerance)",
            self.points, self.worst_abs, self.worst_ratio
        );
        assert!(
            self.failures.is_empty(),
            "{what}: AD disagrees with finite differences at {} of {} derivatives:\n{}",
            self.failed,
            2 * self.points,
            self.failures.join("\n")
        );
    }
}

/// An n×n jittered grid over [-1, 1]² (one random point per square, so the
/// points fall at every position inside the lattice cells), exact in f32.
fn jittered_grid(n: usize, rng: &mut Rng) -> Vec<(f32, f32)> {
    let mut points = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let u = -1.0 + 2.0 * (i as f64 + rng.uniform(0.0, 1.0)) / n as f64;
            let v = -1.0 + 2.0 * (j as f64 + rng.uniform(0.0, 1.0)) / n as f64;
            points.push((exact(u), exact(v)));
        }
    }
    points
}

/// A place on the plane `c · p = level` (p in lattice units): the plane as
/// `a_u u + a_v v = level` in the (u, v) square, and where along it.
#[derive(Clone, Copy, Debug)]
struct Crossing {
    a_u: f64,
    a_v: f64,
    level: f64,
    along: f64,
}

impl Crossing {
    /// The point at `c · p = level + offset`, solved for the coordinate
    /// with the larger coefficient; None outside [-0.99, 0.99]².
    fn at(&self, offset: f64) -> Option<(f32, f32)> {
        let level = self.level + offset;
        let (u, v) = if self.a_u.abs() >= self.a_v.abs() {
            ((level - self.a_v * self.along) / self.a_u, self.along)
        } else {
            (self.along, (level - self.a_u * self.along) / self.a_v)
        };
        (u.abs() <= 0.99 && v.abs() <= 0.99).then_some((u as f32, v as f32))
    }
}

/// The widest offset a crossing is used at: the FD points straddling a border.
const STRADDLE: f64 = 1.0 / 1024.0;

/// `per_plane` random crossings of each plane `c · p = k + offset`, for every
/// integer k that the [-1, 1]² square reaches.
fn crossings(dim: Dim, c: &[f64], offset: f64, per_plane: usize, rng: &mut Rng) -> Vec<Crossing> {
    let [du, dv] = dim.jacobian();
    let a_u: f64 = c.iter().zip(&du).map(|(x, y)| x * y).sum();
    let a_v: f64 = c.iter().zip(&dv).map(|(x, y)| x * y).sum();
    let reach = (a_u.abs() + a_v.abs()).ceil() as i64;
    let mut out = Vec::new();
    for k in -reach..=reach {
        let mut made = 0;
        for _ in 0..100 * per_plane {
            if made == per_plane {
                break;
            }
            let crossing = Crossing {
                a_u,
                a_v,
                level: k as f64 + offset,
                along: rng.uniform(-0.95, 0.95),
            };
            if crossing.at(-STRADDLE).is_some() && crossing.at(STRADDLE).is_some() {
                out.push(crossing);
                made += 1;
            }
        }
    }
    out
}

/// How much of the change of the AD gradient across a crossing does not
/// shrink with the distance, in (u, v) units: with J(δ) = ∇F(+δ) − ∇F(−δ),
/// a C1 function has J(δ) = 2δ F'' + O(δ³) and a gradient that jumps by K
/// has J(δ) = K + O(δ), so `(J(δs) − (δs/δb) J(δb)) / (1 − δs/δb)` is ≈ 0
/// for the first and ≈ K for the second.
fn gradient_jump(e: &mut Eval, crossing: &Crossing) -> f64 {
    let (big, small) = (STRADDLE, STRADDLE / 16.0);
    let mut change = |delta: f64| {
        let (u0, v0) = crossing.at(-delta).unwrap();
        let (u1, v1) = crossing.at(delta).unwrap();
        let (a, b) = (e.grad(u0, v0), e.grad(u1, v1));
        [b[1] as f64 - a[1] as f64, b[2] as f64 - a[2] as f64]
    };
    let (jb, js) = (change(big), change(small));
    let r = small / big;
    ((js[0] - r * jb[0]) / (1.0 - r)).hypot((js[1] - r * jb[1]) / (1.0 - r))
}

/// The lines across which the lattice noises change cell: the axis planes
/// for the square lattices, the skewed planes and the simplex-choice planes
/// (x0.x = x0.y, ...) for simplex.
fn cell_borders(name: &str, dim: Dim) -> Vec<Vec<f64>> {
    let axes2 = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
    let axes3 = vec![
        vec![1.0, 0.0, 0.0],
        vec![0.0, 1.0, 0.0],
        vec![0.0, 0.0, 1.0],
    ];
    match (name, dim) {
        ("simplex", Dim::Two) => {
            // skewed s = p + (p.x + p.y) F2; x0.x = x0.y where p.x − p.y is an integer
            let f2 = (3f64.sqrt() - 1.0) / 2.0;
            vec![vec![1.0 + f2, f2], vec![f2, 1.0 + f2], vec![1.0, -1.0]]
        }
        ("simplex", Dim::Three) => {
            let f3 = 1.0 / 3.0;
            vec![
                vec![1.0 + f3, f3, f3],
                vec![f3, 1.0 + f3, f3],
                vec![f3, f3, 1.0 + f3],
                vec![1.0, -1.0, 0.0],
                vec![0.0, 1.0, -1.0],
                vec![1.0, 0.0, -1.0],
            ]
        }
        (_, Dim::Two) => axes2,
        (_, Dim::Three) => axes3,
    }
}

/// The largest [`gradient_jump`] allowed across a cell border, in units of
/// u and v (2.5e-4 per lattice unit, about 1e-4 of a typical slope). The C1
/// noises measure ~2e-5 (fbm 2e-4, its finer octaves see larger δ), about
/// what the same estimate gives at mid-cell; a C0 blend measures > 0.1.
const MAX_GRADIENT_JUMP: f64 = 1e-3;

/// AD against Richardson FD on a dense jittered grid and at points
/// straddling every cell border (`c · p = k ± 2^-10`), and the gradient's
/// continuity across the borders ([`gradient_jump`] ≤ [`MAX_GRADIENT_JUMP`];
/// mid-cell controls `c · p = k + 0.5` are printed for comparison).
fn check_smooth(name: &str, dim: Dim, call: &str, grid: usize, eval_error: f64, seed: u64) {
    let what = format!("{call} ({dim:?})");
    let src = height_program(dim, call);
    let c = build(&src);
    let mut e = Eval::new(&c, &[]);
    let mut rng = Rng(seed);
    let mut report = FdReport::new(eval_error);
    for (u, v) in jittered_grid(grid, &mut rng) {
        report.check(&mut e, u, v);
    }
    report.assert_ok(&format!("{what} grid {grid}x{grid}"));
    let mut border_report = FdReport::new(eval_error);
    for plane in cell_borders(name, dim) {
        let mut worst = (0.0, None);
        for crossing in crossings(dim, &plane, 0.0, 2, &mut rng) {
            for side in [-STRADDLE, STRADDLE] {
                let (u, v) = crossing.at(side).unwrap();
                border_report.check(&mut e, u, v);
            }
            let jump = gradient_jump(&mut e, &crossing);
            if jump > worst.0 {
                worst = (jump, Some(crossing));
            }
        }
        let control = crossings(dim, &plane, 0.5, 2, &mut rng)
            .iter()
            .map(|c| gradient_jump(&mut e, c))
            .fold(0.0, f64::max);
        eprintln!(
            "{what} border {plane:?}: gradient jump {:.2e} (mid-cell controls {control:.2e})",
            worst.0
        );
        assert!(
            worst.0 <= MAX_GRADIENT_JUMP,
            "{what}: the gradient jumps by {} across the border {plane:?} at {:?}",
            worst.0,
            worst.1
        );
    }
    border_report.assert_ok(&format!("{what} at cell borders"));
}

#[test]
fn perlin_derivatives() {
    check_smooth("perlin", Dim::Two, "perlin(p)", 64, EVAL_ERROR, 1);
    check_smooth("perlin", Dim::Three, "perlin(p)", 24, EVAL_ERROR, 2);
}

#[test]
fn simplex_derivatives() {
    check_smooth("simplex", Dim::Two, "simplex(p)", 64, EVAL_ERROR, 3);
    check_smooth("simplex", Dim::Three, "simplex(p)", 24, EVAL_ERROR, 4);
}

#[test]
fn value_noise_derivatives() {
    check_smooth("value_noise", Dim::Two, "value_noise(p)", 64, EVAL_ERROR, 5);
    check_smooth(
        "value_noise",
        Dim::Three,
        "value_noise(p)",
        24,
        EVAL_ERROR,
        6,
    );
}

#[test]
fn fbm_derivatives() {
    let eps = FRACTAL_EVAL_ERROR;
    check_smooth("fbm", Dim::Two, "fbm(p, 3)", 24, eps, 7);
    check_smooth("fbm", Dim::Two, "fbm(p, 3, 1.7, 0.6)", 16, eps, 8);
    check_smooth("fbm", Dim::Three, "fbm(p, 2)", 16, eps, 9);
}

#[test]
fn periodic_forms_derivatives() {
    // The borders include the wrap seams (p.x = 0, ±5, ...), where the
    // hashed corner switches from the top of one period to the bottom of the next.
    let (two, three) = (Dim::Two, Dim::Three);
    check_smooth(
        "perlin",
        two,
        "perlin(p, vec2(5.0, 3.0))",
        24,
        EVAL_ERROR,
        10,
    );
    check_smooth(
        "perlin",
        three,
        "perlin(p, vec3(3.0, 2.0, 4.0))",
        16,
        EVAL_ERROR,
        11,
    );
    let eps = FRACTAL_EVAL_ERROR;
    check_smooth("fbm", two, "fbm(p, 3, vec2(4.0, 3.0))", 16, eps, 12);
    check_smooth("fbm", three, "fbm(p, 2, vec3(3.0, 2.0, 4.0))", 12, eps, 13);
}

/// The check has teeth: a value noise blended linearly instead of with the
/// quintic fade is C0, and its gradient jumps at every cell border.
#[test]
fn gradient_jump_check_detects_a_c0_noise() {
    let src = "fn lin_noise(p: vec2) -> float {\n\
               let i = floor(p);\n    let f = p - i;\n\
               return mix(mix(hash(i), hash(i + vec2(1.0, 0.0)), f.x),\n\
               mix(hash(i + vec2(0.0, 1.0)), hash(i + 1.0), f.x), f.y);\n}\n";
    let c = build(&format!(
        "{src}{}",
        height_program(Dim::Two, "lin_noise(p)")
    ));
    let mut e = Eval::new(&c, &[]);
    let mut rng = Rng(14);
    let borders = crossings(Dim::Two, &[1.0, 0.0], 0.0, 5, &mut rng);
    let controls = crossings(Dim::Two, &[1.0, 0.0], 0.5, 5, &mut rng);
    let jump =
        |e: &mut Eval, cs: &[Crossing]| cs.iter().map(|c| gradient_jump(e, c)).fold(0.0, f64::max);
    let (at_border, mid_cell) = (jump(&mut e, &borders), jump(&mut e, &controls));
    assert!(
        at_border > 0.1,
        "the kink of a linear blend was not seen: {at_border}"
    );
    assert!(
        mid_cell < 1e-4,
        "a linear blend is smooth inside a cell: {mid_cell}"
    );
}

// ---------------------------------------------------------------- worley

/// The salt worley adds to the lattice point before hashing (worley.bump).
const WORLEY_SALT: [f32; 3] = [-271.0, 173.0, 311.0];

/// The prelude's feature point of lattice cell `cell` (absolute), in f64:
/// `cell + 0.5 + 0.8 (hash(cell + salt) − 0.5)`, the same hash bits as the program.
fn feature_point(cell: &[i64]) -> Vec<f64> {
    let key: Vec<f32> = cell
        .iter()
        .zip(WORLEY_SALT)
        .map(|(&c, s)| c as f32 + s)
        .collect();
    let h = wrinkle_compiler::numeric::hash_point(&key, cell.len());
    cell.iter()
        .zip(h)
        .map(|(&c, x)| c as f64 + 0.5 + 0.8 * (x as f64 - 0.5))
        .collect()
}

/// The three smallest distances from `p` to the feature points of the
/// 5×5 (5×5×5) cells around it, sorted: the truth that worley's 3×3 search
/// must reproduce, and F3 (where F2 creases) for skipping kinks.
fn worley_reference(p: &[f64]) -> [f64; 3] {
    let base: Vec<i64> = p.iter().map(|x| x.floor() as i64).collect();
    let mut d = Vec::new();
    let count = 5usize.pow(p.len() as u32);
    for n in 0..count {
        let cell: Vec<i64> = (0..p.len())
            .map(|k| base[k] + (n / 5usize.pow(k as u32) % 5) as i64 - 2)
            .collect();
        let f = feature_point(&cell);
        d.push(
            p.iter()
                .zip(&f)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt(),
        );
    }
    d.sort_by(f64::total_cmp);
    [d[0], d[1], d[2]]
}

/// `albedo` returns (F1, F2, 0) and `height` F1 or F2.
fn worley_program(dim: Dim, component: &str) -> String {
    format!(
        "fn albedo(u: float, v: float) -> vec3 {{\n    let p = {};\n    return vec3(worley(p), 0.0);\n}}\n{}",
        dim.point(),
        height_program(dim, &format!("worley(p).{component}"))
    )
}

/// Worley F1 and F2 equal the 5×5 reference, and their AD matches FD
/// wherever the Richardson stencil (±2h, i.e. ±2^-9 in u or v, ≤ 0.0094
/// lattice units in 3D) cannot reach a crease: skipped are points where
/// F2 − F1 < 0.02 or (for F2) F3 − F2 < 0.02 (those differences change by at
/// most 2 per lattice unit) and, for F1, the cone tips F1 < 0.05.
fn check_worley(dim: Dim, grid: usize, seed: u64) {
    let mut rng = Rng(seed);
    let points = jittered_grid(grid, &mut rng);
    for (index, component) in ["x", "y"].iter().enumerate() {
        let c = build(&worley_program(dim, component));
        let mut e = Eval::new(&c, &[]);
        let mut report = FdReport::new(EVAL_ERROR);
        let (mut skipped, mut worst_value) = (0, 0.0f64);
        for &(u, v) in &points {
            let p = dim.lattice(u as f64, v as f64);
            let [d1, d2, d3] = worley_reference(&p);
            if index == 0 {
                let [f1, f2, _] = e.albedo(u, v);
                let err = (f1 as f64 - d1).abs().max((f2 as f64 - d2).abs());
                worst_value = worst_value.max(err);
                assert!(
                    err <= 1e-5,
                    "worley {dim:?} at {p:?}: (F1, F2) = ({f1}, {f2}), the 5x5 search says ({d1}, {d2})"
                );
            }
            let near_kink = d2 - d1 < 0.02
                || if index == 0 {
                    d1 < 0.05
                } else {
                    d3 - d2 < 0.02
                };
            if near_kink {
                skipped += 1;
                continue;
            }
            report.check(&mut e, u, v);
            if dim == Dim::Two {
                // Distances to a point: slope 1 per lattice unit, SCALE per unit of u, v.
                let g = e.grad(u, v);
                let slope = (g[1] as f64).hypot(g[2] as f64);
                assert!(
                    (slope - SCALE).abs() < 1e-4,
                    "worley F{} at {p:?}: |∇| = {slope} per unit of u, v",
                    index + 1
                );
            }
        }
        if index == 0 {
            eprintln!("worley {dim:?}: (F1, F2) within {worst_value:.2e} of the 5x5 reference");
        }
        eprintln!(
            "worley {dim:?} F{}: skipped {skipped} points near creases",
            index + 1
        );
        report.assert_ok(&format!("worley {dim:?} F{}", index + 1));
    }
}

/// voronoi's distances are worley's and its cell is the nearest feature
/// point's; voronoi_edge's edge is the exact distance to the region's
/// border, min over the other feature points o (7×7 cells) of the distance
/// to the bisector of n (the nearest) and o: (|o − p|² − |n − p|²) / (2|o − n|).
#[test]
fn voronoi_matches_the_reference() {
    let voronoi = build(&probe_program(P2, "voronoi(p)", 4));
    let edge = build(&probe_program(P2, "voronoi_edge(p)", 4));
    let mut rng = Rng(22);
    let mut worst = 0.0f64;
    for _ in 0..600 {
        let p = [rng.uniform(-50.0, 50.0), rng.uniform(-50.0, 50.0)];
        let pf = [p[0] as f32, p[1] as f32];
        let p = [pf[0] as f64, pf[1] as f64];
        let base = [p[0].floor() as i64, p[1].floor() as i64];
        let mut features = Vec::new();
        for dy in -3..=3 {
            for dx in -3..=3 {
                let cell = [base[0] + dx, base[1] + dy];
                let f = feature_point(&cell);
                features.push((cell, f[0], f[1], (f[0] - p[0]).hypot(f[1] - p[1])));
            }
        }
        features.sort_by(|a, b| a.3.total_cmp(&b.3));
        let (near, n) = (features[0], (features[0].1, features[0].2));
        let edge_reference = features[1..]
            .iter()
            .map(|o| (o.3 * o.3 - near.3 * near.3) / (2.0 * (o.1 - n.0).hypot(o.2 - n.1)))
            .fold(f64::INFINITY, f64::min);
        let [f1, f2, cx, cy] = probe(&voronoi, pf[0], pf[1], 0.0).map(f64::from);
        let [e, e_f1, ex, ey] = probe(&edge, pf[0], pf[1], 0.0).map(f64::from);
        let [d1, d2, _] = worley_reference(&p);
        assert!(
            (f1 - d1).abs() < 1e-5 && (f2 - d2).abs() < 1e-5,
            "voronoi({p:?}) = ({f1}, {f2}), want ({d1}, {d2})"
        );
        assert!(
            (e_f1 - d1).abs() < 1e-5,
            "voronoi_edge({p:?}).y = {e_f1}, F1 {d1}"
        );
        if d2 - d1 > 1e-4 {
            let id = [near.0[0] as f64, near.0[1] as f64];
            assert_eq!([cx, cy], id, "voronoi({p:?}): cell");
            assert_eq!([ex, ey], id, "voronoi_edge({p:?}): cell");
        }
        worst = worst.max((e - edge_reference).abs());
        assert!(
            (e - edge_reference).abs() < 1e-5,
            "voronoi_edge({p:?}) = {e}, the border is {edge_reference} away"
        );
    }
    eprintln!("voronoi_edge: within {worst:.1e} of the exact distance to the border");
}

#[test]
fn worley_values_and_derivatives() {
    check_worley(Dim::Two, 24, 20);
    check_worley(Dim::Three, 12, 21);
}

// ---------------------------------------------------------------- fractals

/// User code that repeats the octave recurrence of fractal.bump,
/// `q_{k+1} = lacunarity R(q_k) + offset` (the rotation and offsets are the
/// prelude's), and returns perlin at the first three octaves through `albedo`.
fn octaves_program(dim: Dim, lacunarity: &str, height: &str) -> String {
    let point = dim.point();
    let step = match dim {
        Dim::Two => "vec2(0.8 * q.x - 0.6 * q.y, 0.6 * q.x + 0.8 * q.y) * L + vec2(19.31, -7.17)",
        Dim::Three => {
            "vec3(-0.8 * q.y - 0.6 * q.z, 0.8 * q.x + 0.36 * q.y - 0.48 * q.z, \
             0.6 * q.x - 0.48 * q.y + 0.64 * q.z) * L + vec3(19.31, -7.17, 11.73)"
        }
    };
    let ty = if dim == Dim::Two { "vec2" } else { "vec3" };
    let step = step.replace('L', lacunarity);
    format!(
        "fn next(q: {ty}) -> {ty} {{ return {step}; }}\n\
         fn albedo(u: float, v: float) -> vec3 {{\n    let p = {point};\n    let q1 = next(p);\n    \
         return vec3(perlin(p), perlin(q1), perlin(next(q1)));\n}}\n\
         fn height(u: float, v: float) -> float {{\n    let p = {point};\n    return {height};\n}}\n"
    )
}

/// fbm, ridged and turbulence are the documented sums of their octaves.
#[test]
fn fractals_are_their_documented_octave_sums() {
    type Formula = fn([f64; 3]) -> f64;
    let fbm: Formula = |n| (n[0] + 0.5 * n[1] + 0.25 * n[2]) / 1.75;
    let fbm_long: Formula = |n| (n[0] + 0.6 * n[1] + 0.36 * n[2]) / 1.96;
    let fbm_negative_gain: Formula = |n| (n[0] - 0.5 * n[1] + 0.25 * n[2]) / 1.75;
    let turbulence: Formula = |n| (n[0].abs() + 0.5 * n[1].abs() + 0.25 * n[2].abs()) / 1.75;
    let ridged: Formula = |n| {
        let s0 = (1.0 - n[0].abs()).powi(2);
        let s1 = (1.0 - n[1].abs()).powi(2) * s0;
        let s2 = (1.0 - n[2].abs()).powi(2) * s1;
        (s0 + 0.5 * s1 + 0.25 * s2) / 1.75
    };
    let cases: [(&str, &str, Formula); 5] = [
        ("fbm(p, 3)", "2.0", fbm),
        ("fbm(p, 3, 1.7, 0.6)", "1.7", fbm_long),
        ("fbm(p, 3, 2.0, -0.5)", "2.0", fbm_negative_gain),
        ("ridged(p, 3)", "2.0", ridged),
        ("turbulence(p, 3)", "2.0", turbulence),
    ];
    let mut rng = Rng(30);
    for dim in [Dim::Two, Dim::Three] {
        for (call, lacunarity, formula) in cases {
            let c = build(&octaves_program(dim, lacunarity, call));
            let mut e = Eval::new(&c, &[]);
            for _ in 0..100 {
                let (u, v) = (
                    rng.uniform(-30.0, 30.0) as f32,
                    rng.uniform(-30.0, 30.0) as f32,
                );
                let n = e.albedo(u, v).map(f64::from);
                let (got, want) = (e.value(u, v) as f64, formula(n));
                assert!(
                    (got - want).abs() <= 2e-6,
                    "{call} ({dim:?}) at ({u}, {v}): {got}, but the octaves {n:?} sum to {want}"
                );
            }
        }
        // One octave is perlin itself; no octaves (or fewer) give 0.
        let c = build(&octaves_program(dim, "2.0", "fbm(p, 1) - perlin(p)"));
        let mut one = Eval::new(&c, &[]);
        let zero_src = format!(
            "fn height(u: float, v: float) -> float {{\n    let p = {};\n    \
             return abs(fbm(p, 0)) + abs(fbm(p, -3)) + abs(ridged(p, 0)) + abs(turbulence(p, -1)) \
             + abs(fbm(p, 0, vec{}(4.0)));\n}}\n",
            dim.point(),
            if dim == Dim::Two { 2 } else { 3 }
        );
        let c0 = build(&zero_src);
        let mut zero = Eval::new(&c0, &[]);
        for _ in 0..50 {
            let (u, v) = (
                rng.uniform(-30.0, 30.0) as f32,
                rng.uniform(-30.0, 30.0) as f32,
            );
            assert_eq!(one.value(u, v), 0.0, "fbm(p, 1) != perlin(p) at ({u}, {v})");
            assert_eq!(zero.value(u, v), 0.0, "0 octaves are not 0 at ({u}, {v})");
            assert_eq!(zero.grad(u, v), [0.0; 3]);
        }
    }
}

/// Octave k's point grows like lacunarity^k and would leave the f32 range
/// near k = 126 (at once for a point near the f32 limit), its tangents
/// sooner; the fractal sums count octaves past 2^64 as 0, so every octave
/// count up to the loop's 1024 gives a finite value in the documented range
/// and a finite gradient, in the interpreter and in both JIT flavours
/// alike, gains above 1 included. They were NaN from 126 octaves on, and
/// with a gain of 1.1 at 1024 octaves (the amplitudes overflowed).
#[test]
fn fractals_stay_finite_and_in_range_at_any_octave_count() {
    use wrinkle_runtime::jit::{JitOptions, JitShader};
    let points: [(f32, f32); 5] = [
        (0.3, 0.7),
        (-5.5, 12.25),
        (1e30, 2.0),
        (-3e35, 1e20),
        (3e38, -3e38),
    ];
    for dim in [Dim::Two, Dim::Three] {
        let ty = if dim == Dim::Two { "vec2" } else { "vec3" };
        let calls = [
            ("fbm(p, N)".to_string(), -1.0, 1.0),
            ("fbm(p, N, 2.0, 0.9)".to_string(), -1.0, 1.0),
            ("fbm(p, N, 1.5, 0.7)".to_string(), -1.0, 1.0),
            // Gains above 1: the sums are rescaled before they overflow.
            ("fbm(p, N, 2.0, 1.1)".to_string(), -1.0, 1.0),
            ("fbm(p, N, 2.0, 4.0)".to_string(), -1.0, 1.0),
            ("ridged(p, N)".to_string(), 0.0, 1.0),
            ("turbulence(p, N)".to_string(), 0.0, 1.0),
            (format!("fbm(p, N, {ty}(4.0))"), -1.0, 1.0),
        ];
        for (call, lo, hi) in calls {
            let src = format!(
                "param N: int = 8;\nfn height(u: float, v: float) -> float {{\n    \
                 let p = {};\n    return {call};\n}}\n",
                dim.point()
            );
            let c = build(&src);
            let jits = [
                JitShader::compile(&c.module).unwrap(),
                JitShader::compile_with(&c.module, JitOptions::FAST).unwrap(),
            ];
            for n in [64, 125, 126, 127, 200, 1024, 5000] {
                let mut e = Eval::new(&c, &[format!("N={n}")]);
                for (u, v) in points {
                    let at = format!("{call} ({dim:?}), N = {n}, at ({u}, {v})");
                    assert_finite_in_range_everywhere(&mut e, &jits, (u, v), (lo, hi), &at);
                }
            }
        }
    }
}

/// At `(u, v)`: the interpreter's (F, F_u, F_v) is finite with F in
/// `range`, and every JIT agrees with it to 1e-5 of max(1, |value|).
fn assert_finite_in_range_everywhere(
    e: &mut Eval,
    jits: &[wrinkle_runtime::jit::JitShader],
    (u, v): (f32, f32),
    (lo, hi): (f32, f32),
    at: &str,
) {
    let got = e.grad(u, v);
    assert!(
        got.iter().all(|x| x.is_finite()) && (lo..=hi).contains(&got[0]),
        "{at}: {got:?}"
    );
    for jit in jits {
        let (mut f, mut du, mut dv) = ([0.0], [0.0], [0.0]);
        jit.eval_grad(&e.params, &[u], &[v], &mut f, &mut du, &mut dv)
            .unwrap();
        for (x, want) in [f[0], du[0], dv[0]].into_iter().zip(got) {
            assert!(
                (x - want).abs() <= 1e-5 * want.abs().max(1.0),
                "{at}: the JIT gives {:?}, the interpreter {got:?}",
                [f[0], du[0], dv[0]]
            );
        }
    }
}

/// The lattice noises give a finite value in their range, and a finite
/// gradient, at every finite point, up to the largest f32 (simplex was NaN
/// where `x + y` overflowed), on the interpreter and both JIT flavours; a
/// NaN point stays NaN.
#[test]
fn noises_stay_finite_and_in_range_at_any_finite_point() {
    use wrinkle_runtime::jit::{JitOptions, JitShader};
    let points: [(f32, f32); 7] = [
        (0.3, 0.7),
        (1e20, 1e20),
        (-3e35, 1e20),
        (1.7e38, 1.7e38),
        (3.4e38, 3.4e38),
        (-3.4e38, 3.4e38),
        (3.4e38, -1.0),
    ];
    let calls = [
        ("perlin(vec2(u, v))", -1.0, 1.0),
        ("perlin(vec3(u, v, 0.5 * u))", -1.0, 1.0),
        ("simplex(vec2(u, v))", -1.0, 1.0),
        ("simplex(vec3(u, v, 0.5 * u))", -1.0, 1.0),
        ("simplex(vec3(u, v, v))", -1.0, 1.0),
        ("value_noise(vec2(u, v))", -1.0, 1.0),
        ("value_noise(vec3(u, v, 0.5 * u))", -1.0, 1.0),
    ];
    for (call, lo, hi) in calls {
        let src = format!("fn height(u: float, v: float) -> float {{ return {call}; }}\n");
        let c = build(&src);
        let jits = [
            JitShader::compile(&c.module).unwrap(),
            JitShader::compile_with(&c.module, JitOptions::FAST).unwrap(),
        ];
        let mut e = Eval::new(&c, &[]);
        for (u, v) in points {
            let at = format!("{call} at ({u}, {v})");
            assert_finite_in_range_everywhere(&mut e, &jits, (u, v), (lo, hi), &at);
        }
        assert!(e.grad(f32::NAN, 0.5)[0].is_nan(), "{call} of NaN");
    }
}

/// ridged and turbulence are C0 (creases where an octave crosses 0): AD
/// matches FD at every grid point whose stencil crosses no octave's zero
/// (every octave keeps its sign at all eight stencil points), and is finite
/// everywhere.
#[test]
fn ridged_and_turbulence_derivatives_away_from_creases() {
    let h = STEP;
    for call in ["ridged(p, 3)", "turbulence(p, 3)"] {
        let c = build(&octaves_program(Dim::Two, "2.0", call));
        let mut e = Eval::new(&c, &[]);
        let mut report = FdReport::new(FRACTAL_EVAL_ERROR);
        let mut rng = Rng(31);
        let points = jittered_grid(20, &mut rng);
        let mut skipped = 0;
        for &(u, v) in &points {
            let g = e.grad(u, v);
            assert!(
                g.iter().all(|x| x.is_finite()),
                "{call}: {g:?} at ({u}, {v})"
            );
            let signs = e.albedo(u, v).map(f32::is_sign_positive);
            let stencil = [-2.0 * h, -h, h, 2.0 * h];
            let crosses = stencil.iter().any(|&d| {
                let a = e
                    .albedo((u as f64 + d) as f32, v)
                    .map(f32::is_sign_positive);
                let b = e
                    .albedo(u, (v as f64 + d) as f32)
                    .map(f32::is_sign_positive);
                a != signs || b != signs
            });
            if crosses {
                skipped += 1;
                continue;
            }
            report.check(&mut e, u, v);
        }
        eprintln!(
            "{call}: skipped {skipped} of {} points near creases",
            points.len()
        );
        assert!(skipped * 4 < points.len(), "{call}: too few points checked");
        report.assert_ok(&format!("{call} away from creases"));
    }
}

// ---------------------------------------------------------------- statistics

/// Lags (in lattice cells) at which neighbours in a chain are compared one
/// by one; longer lags (up to the chain's length) are pooled into one more group.
const LAGS: usize = 3;

/// (f(p), f(p + lag·e_axis)) pairs, by axis and then by lag group.
type Neighbours = Vec<Vec<Vec<(f64, f64)>>>;

/// Values of one or three functions over chains of points one lattice cell
/// apart, along each axis in turn, at random places in [-200, 200]ⁿ.
struct Samples {
    /// Per channel, every value.
    values: Vec<Vec<f64>>,
    /// Per channel, axis and lag - 1: (f(p), f(p + lag e_axis)) within a
    /// chain; the last group pools the lags beyond [`LAGS`].
    neighbours: Vec<Neighbours>,
    /// Gradient angles of `height` (in the chain's plane) at a few points per chain.
    angles: Vec<f64>,
}

/// Samples `height` (in lattice units, `p`), or the three channels of
/// `albedo` when given (`height` then only gives the gradient angles).
/// 3D chains along z use the point `(u, w, v)`, the others `(u, v, w)`.
fn sample(
    dim: Dim,
    height: &str,
    albedo: Option<&str>,
    gradients: bool,
    count: usize,
    seed: u64,
) -> Samples {
    const CHAIN: usize = 50;
    let source = |point: &str| {
        let mut s = String::from("param w: float = 0.0;\n");
        s += &format!(
            "fn height(u: float, v: float) -> float {{\n    let p = {point};\n    return {height};\n}}\n"
        );
        if let Some(a) = albedo {
            s += &format!(
                "fn albedo(u: float, v: float) -> vec3 {{\n    let p = {point};\n    return {a};\n}}\n"
            );
        }
        s
    };
    let (xy, z) = match dim {
        Dim::Two => (build(&source("vec2(u, v)")), None),
        Dim::Three => (
            build(&source("vec3(u, v, w)")),
            Some(build(&source("vec3(u, w, v)"))),
        ),
    };
    let channels = if albedo.is_some() { 3 } else { 1 };
    let axes = if dim == Dim::Two { 2 } else { 3 };
    let mut out = Samples {
        values: vec![Vec::new(); channels],
        neighbours: vec![vec![vec![Vec::new(); LAGS + 1]; axes]; channels],
        angles: Vec::new(),
    };
    let mut rng = Rng(seed);
    for chain in 0..count / CHAIN {
        let axis = chain % axes;
        let w = rng.uniform(-200.0, 200.0) as f32;
        let program = if axis == 2 { z.as_ref().unwrap() } else { &xy };
        let mut e = Eval::new(program, &[format!("w={w}")]);
        let (u0, v0) = (rng.uniform(-200.0, 200.0), rng.uniform(-200.0, 200.0));
        let mut chain_values: Vec<Vec<f64>> = Vec::new();
        for k in 0..CHAIN {
            // One cell along the chain's axis: u for x (and z), v for y.
            let (u, v) = if axis == 1 {
                (u0, v0 + k as f64)
            } else {
                (u0 + k as f64, v0)
            };
            let (u, v) = (u as f32, v as f32);
            let now: Vec<f64> = if albedo.is_some() {
                e.albedo(u, v).iter().map(|&x| x as f64).collect()
            } else {
                vec![e.value(u, v) as f64]
            };
            for (c, &x) in now.iter().enumerate() {
                out.values[c].push(x);
                for lag in 1..=k {
                    let group = lag.min(LAGS + 1) - 1;
                    out.neighbours[c][axis][group].push((chain_values[k - lag][c], x));
                }
            }
            chain_values.push(now);
            // Five gradients per chain, each at a point of its own: the
            // chain's points share their position within the cell, so their
            // gradient directions are far from independent.
            if gradients && k % 10 == 0 {
                let (gu, gv) = (rng.uniform(-200.0, 200.0), rng.uniform(-200.0, 200.0));
                let g = e.grad(gu as f32, gv as f32);
                out.angles.push((g[2] as f64).atan2(g[1] as f64));
            }
        }
    }
    out
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn std_dev(x: &[f64]) -> f64 {
    let m = mean(x);
    (x.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / x.len() as f64).sqrt()
}

fn correlation(pairs: &[(f64, f64)]) -> f64 {
    let a: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let b: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    let (ma, mb) = (mean(&a), mean(&b));
    let cov = pairs.iter().map(|p| (p.0 - ma) * (p.1 - mb)).sum::<f64>() / pairs.len() as f64;
    cov / (std_dev(&a) * std_dev(&b))
}

/// What the correlation of values one cell apart along an axis must be.
#[derive(Clone, Copy)]
enum LagOne {
    /// |r| < 0.1: nothing in the construction correlates them.
    Zero,
    /// The construction's value (see [`PERLIN_2D_LAG_ONE`]), within the band.
    Model(f64),
    /// The same as at longer lags (see [`Expect::position_effect`]).
    LikeLonger,
}

/// What one channel's statistics must satisfy.
struct Expect {
    name: &'static str,
    /// Mean and standard deviation as docs/prelude.md's table states them,
    /// if it does.
    documented: Option<(f64, f64)>,
    /// Inclusive bounds every value must respect (the documented range).
    range: (f64, f64),
    lag_one: LagOne,
    /// The mean of cos 4θ of the gradient angle θ by construction (see
    /// [`check_isotropy`]).
    cos_4theta: f64,
    /// The value depends on the position inside the cell on average (worley:
    /// F1 is small near the cell centre, where the feature point tends to
    /// be; |perlin| in ridged and turbulence is 0 on the lattice), so values
    /// a whole number of cells apart correlate through it even with
    /// independent hashes. Lags of two and three cells are then compared with
    /// the pooled longer lags (the same position in the cell, no shared
    /// lattice point) instead of with 0.
    position_effect: bool,
}

impl Expect {
    /// A noise with no correlation or direction preference by construction.
    fn plain(name: &'static str, mean: f64, std: f64, range: (f64, f64)) -> Self {
        Expect {
            name,
            documented: Some((mean, std)),
            range,
            lag_one: LagOne::Zero,
            cos_4theta: 0.0,
            position_effect: false,
        }
    }
}

/// Perlin and value noise correlate at one cell along an axis by
/// construction (the two points share a face of lattice corners). These are
/// the values of the same constructions with ideal independent random
/// gradients (uniform angle, or uniform on the sphere) or values, from a
/// 4·10⁵-point Monte Carlo in f64 (Python): perlin 2D −0.132 (−0.17 at one
/// cell along a diagonal, so this is the spectrum, not an axis preference),
/// perlin 3D −0.045, value noise 2D +0.141, 3D +0.139. fbm with 4 octaves
/// inherits 75% of its first octave's (the others are 2, 4, … of their
/// cells apart, where perlin's correlation is 0): 2D −0.099, 3D −0.034. At two cells or more no
/// lattice point is shared and the correlation is 0 for every lattice noise.
const PERLIN_2D_LAG_ONE: f64 = -0.132;
const PERLIN_3D_LAG_ONE: f64 = -0.045;
const VALUE_2D_LAG_ONE: f64 = 0.141;
const VALUE_3D_LAG_ONE: f64 = 0.139;
const FBM_2D_LAG_ONE: f64 = -0.099;
const FBM_3D_LAG_ONE: f64 = -0.034;

/// A band of about four standard errors of a correlation over `n` samples,
/// and at least `floor`.
fn band(floor: f64, n: usize) -> f64 {
    floor.max(4.0 / (n as f64).sqrt())
}

/// Checks the mean (within 0.02 of the documented one), the std (within 5%
/// of docs/prelude.md's table), the documented range, and the correlation
/// of values along each axis: at one cell as [`LagOne`] says (bands 0.05 or
/// 0.1, wider for small samples), at two, three and more cells |r| < 0.05
/// (the hash's neighbours are independent) or, with a `position_effect`,
/// within 0.05 of the longer lags' correlation. Returns the failures.
fn check_channel(
    expect: &Expect,
    values: &[f64],
    neighbours: &[Vec<Vec<(f64, f64)>>],
) -> Vec<String> {
    let (m, s) = (mean(values), std_dev(values));
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let name = expect.name;
    let mut failures = Vec::new();
    let mut fail = |ok: bool, message: String| {
        if !ok {
            failures.push(message);
        }
    };
    let mut rs = Vec::new();
    for (axis, lags) in neighbours.iter().enumerate() {
        let far = correlation(&lags[LAGS]);
        for (lag, pairs) in lags.iter().enumerate() {
            let r = correlation(pairs);
            rs.push(format!("{r:+.3}"));
            let n = pairs.len();
            let ok = match (lag, expect.lag_one) {
                (0, LagOne::Zero) => r.abs() < band(0.1, n),
                (0, LagOne::Model(expected)) => (r - expected).abs() < band(0.05, n),
                (0, LagOne::LikeLonger) => (r - far).abs() < band(0.05, n),
                (l, _) if l == LAGS && expect.position_effect => true,
                _ if expect.position_effect => (r - far).abs() < band(0.05, n),
                _ => r.abs() < band(0.05, n),
            };
            let apart = if lag == LAGS {
                format!("more than {LAGS}")
            } else {
                (lag + 1).to_string()
            };
            fail(
                ok,
                format!(
                    "{name}: values {apart} cells apart along axis {axis} correlate with r = {r} (longer lags: {far})"
                ),
            );
        }
    }
    eprintln!(
        "{name}: n {} mean {m:+.4} std {s:.4} min {min:+.4} max {max:+.4} r (axis × lag 1..{LAGS}, longer) {}",
        values.len(),
        rs.join(" ")
    );
    if let Some((mean, std)) = expect.documented {
        fail(
            (m - mean).abs() < 0.02,
            format!("{name}: mean {m}, documented {mean}"),
        );
        fail(
            (s / std - 1.0).abs() < 0.05,
            format!("{name}: std {s}, documented {std}"),
        );
    }
    fail(
        min >= expect.range.0 && max <= expect.range.1,
        format!(
            "{name}: values in [{min}, {max}], documented range {:?}",
            expect.range
        ),
    );
    failures
}

/// The mean of cos 4θ of the gradient angle θ is 0 for isotropic
/// directions, 1 when all lie on the axes and −1 on the diagonals. Even with
/// ideal isotropic lattice gradients the lattice leaves a trace, and value
/// noise (whose slope is the fade's, along each axis) is axis-aligned by
/// construction: the same Monte Carlo models as [`PERLIN_2D_LAG_ONE`] give
/// perlin 2D −0.056, 3D −0.013, value noise 2D +0.375, 3D +0.370.
const PERLIN_2D_COS_4THETA: f64 = -0.056;
const PERLIN_3D_COS_4THETA: f64 = -0.013;
const VALUE_2D_COS_4THETA: f64 = 0.375;
const VALUE_3D_COS_4THETA: f64 = 0.370;

/// Gradient directions: the mean of cos 4θ within 3.5 standard errors of
/// the construction's (0.056 for 2000 angles; axis-only lattice gradients
/// move it by ~0.3), and the mean of cos 2θ, which is 0 unless one axis is
/// preferred, within the same band of 0.
fn check_isotropy(expect: &Expect, angles: &[f64]) -> Vec<String> {
    let name = expect.name;
    let c4 = angles.iter().map(|a| (4.0 * a).cos()).sum::<f64>() / angles.len() as f64;
    let c2 = angles.iter().map(|a| (2.0 * a).cos()).sum::<f64>() / angles.len() as f64;
    eprintln!(
        "{name}: {} gradient angles, mean cos 4θ {c4:+.4}, mean cos 2θ {c2:+.4}",
        angles.len()
    );
    // The standard deviation of cos 4θ (and cos 2θ) is ~0.7.
    let tolerance = 2.5 / (angles.len() as f64).sqrt();
    let mut failures = Vec::new();
    if (c4 - expect.cos_4theta).abs() >= tolerance {
        failures.push(format!(
            "{name}: gradient directions: mean cos 4θ = {c4}, {} by construction",
            expect.cos_4theta
        ));
    }
    if c2.abs() >= tolerance {
        failures.push(format!(
            "{name}: gradients prefer one axis (mean cos 2θ = {c2})"
        ));
    }
    failures
}

/// 60,000 points in chains of 50: neighbouring pairs in a chain share a
/// value, so the lag-one correlation has fewer independent samples than
/// pairs, and 20,000 points left the 0.05 band only about three standard
/// errors wide (perlin 2D missed it by 0.006 on one axis with one hash,
/// where 2 M independent pairs give −0.135 on both).
fn check_noise_statistics(dim: Dim, call: &str, expect: Expect, seed: u64) -> Vec<String> {
    let s = sample(dim, call, None, true, 60_000, seed);
    let mut failures = check_channel(&expect, &s.values[0], &s.neighbours[0]);
    failures.extend(check_isotropy(&expect, &s.angles));
    failures
}

fn assert_none(failures: Vec<String>) {
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn perlin_statistics() {
    let range = (-1.0, 1.0);
    let perlin_2d = Expect {
        lag_one: LagOne::Model(PERLIN_2D_LAG_ONE),
        cos_4theta: PERLIN_2D_COS_4THETA,
        ..Expect::plain("perlin 2D", 0.0, 0.305, range)
    };
    let perlin_3d = Expect {
        lag_one: LagOne::Model(PERLIN_3D_LAG_ONE),
        cos_4theta: PERLIN_3D_COS_4THETA,
        ..Expect::plain("perlin 3D", 0.0, 0.221, range)
    };
    let mut f = check_noise_statistics(Dim::Two, "perlin(p)", perlin_2d, 40);
    f.extend(check_noise_statistics(
        Dim::Three,
        "perlin(p)",
        perlin_3d,
        41,
    ));
    assert_none(f);
}

#[test]
fn simplex_statistics() {
    let range = (-1.0, 1.0);
    let mut f = check_noise_statistics(
        Dim::Two,
        "simplex(p)",
        Expect::plain("simplex 2D", 0.0, 0.537, range),
        42,
    );
    f.extend(check_noise_statistics(
        Dim::Three,
        "simplex(p)",
        Expect::plain("simplex 3D", 0.0, 0.389, range),
        43,
    ));
    assert_none(f);
}

#[test]
fn value_noise_statistics() {
    // [-1, 1): a convex blend of lattice values 2·hash − 1 with hash < 1.
    let range = (-1.0, 1.0 - f64::EPSILON);
    let value_2d = Expect {
        lag_one: LagOne::Model(VALUE_2D_LAG_ONE),
        cos_4theta: VALUE_2D_COS_4THETA,
        ..Expect::plain("value_noise 2D", 0.0, 0.451, range)
    };
    let value_3d = Expect {
        lag_one: LagOne::Model(VALUE_3D_LAG_ONE),
        cos_4theta: VALUE_3D_COS_4THETA,
        ..Expect::plain("value_noise 3D", 0.0, 0.400, range)
    };
    let mut f = check_noise_statistics(Dim::Two, "value_noise(p)", value_2d, 44);
    f.extend(check_noise_statistics(
        Dim::Three,
        "value_noise(p)",
        value_3d,
        45,
    ));
    assert_none(f);
}

/// Checks the channels sampled from `albedo` (as many as `expect` names)
/// and, given the construction's mean cos 4θ, the gradient angles of `height`.
fn check_channels(
    dim: Dim,
    (height, albedo): (&str, &str),
    expect: &[Expect],
    cos_4theta: Option<f64>,
    count: usize,
    seed: u64,
) -> Samples {
    let s = sample(dim, height, Some(albedo), cos_4theta.is_some(), count, seed);
    let mut failures = Vec::new();
    for (c, e) in expect.iter().enumerate() {
        failures.extend(check_channel(e, &s.values[c], &s.neighbours[c]));
    }
    if let Some(cos_4theta) = cos_4theta {
        let angle_expect = Expect {
            cos_4theta,
            ..Expect::plain(expect[0].name, 0.0, 1.0, (0.0, 0.0))
        };
        failures.extend(check_isotropy(&angle_expect, &s.angles));
    }
    assert_none(failures);
    s
}

/// Worley F1 and F2: documented mean and std, 0 ≤ F1 ≤ F2, F1 ≤ 1.1 and
/// F2 ≤ 1.4 (documented "~1.07" and "~1.36"); 20,000 points in 2D, 6,000 in
/// 3D (27 cells of hash3 each). The F1 gradient directions in 2D.
#[test]
fn worley_statistics() {
    let cases = [
        (
            Dim::Two,
            ["worley 2D F1", "worley 2D F2"],
            [(0.414, 0.177), (0.700, 0.158)],
            (Some(0.0), 20_000),
            46,
        ),
        (
            Dim::Three,
            ["worley 3D F1", "worley 3D F2"],
            [(0.507, 0.164), (0.715, 0.131)],
            (None, 6_000),
            47,
        ),
    ];
    for (dim, names, [f1, f2], (angles, count), seed) in cases {
        let expect = |name, (mean, std): (f64, f64), hi| Expect {
            position_effect: true,
            ..Expect::plain(name, mean, std, (0.0, hi))
        };
        let s = check_channels(
            dim,
            ("worley(p).x", "vec3(worley(p), 0.0)"),
            &[expect(names[0], f1, 1.1), expect(names[1], f2, 1.4)],
            angles,
            count,
            seed,
        );
        for (a, b) in s.values[0].iter().zip(&s.values[1]) {
            assert!(a <= b, "worley {dim:?}: F1 {a} > F2 {b}");
        }
    }
}

/// fbm, ridged and turbulence with 4 octaves in 2D (rows of docs/prelude.md's
/// table) over 6,000 points (12 perlins each). Their range also follows
/// from perlin's (60,000 points above) and the octave sums (checked exactly
/// in `fractals_are_their_documented_octave_sums`).
#[test]
fn fractal_statistics_2d() {
    let fbm = |name, mean, std, lag_one| Expect {
        lag_one: LagOne::Model(lag_one),
        ..Expect::plain(name, mean, std, (-1.0, 1.0))
    };
    // |perlin| is 0 on the lattice: a position effect (see Expect).
    let creased = |name, mean, std| Expect {
        lag_one: LagOne::LikeLonger,
        position_effect: true,
        ..Expect::plain(name, mean, std, (0.0, 1.0))
    };
    check_channels(
        Dim::Two,
        (
            "fbm(p, 4)",
            "vec3(fbm(p, 4), ridged(p, 4), turbulence(p, 4))",
        ),
        &[
            fbm("fbm 2D, 4 octaves", 0.0, 0.188, FBM_2D_LAG_ONE),
            creased("ridged 2D, 4 octaves", 0.447, 0.194),
            creased("turbulence 2D, 4 octaves", 0.249, 0.108),
        ],
        Some(0.0),
        6_000,
        48,
    );
}

/// The same in 3D over 2,000 points: fbm with 4 octaves (docs/prelude.md's
/// row), ridged and turbulence with 2, whose mean and std are not
/// documented (only for 8 octaves, which would cost 24 3D perlins per
/// point, ~2 ms in the debug interpreter), so for those two only the range
/// and correlations are checked.
#[test]
fn fractal_statistics_3d() {
    let fbm = Expect {
        lag_one: LagOne::Model(FBM_3D_LAG_ONE),
        ..Expect::plain("fbm 3D, 4 octaves", 0.0, 0.136, (-1.0, 1.0))
    };
    let creased = |name| Expect {
        documented: None,
        lag_one: LagOne::LikeLonger,
        position_effect: true,
        ..Expect::plain(name, 0.0, 1.0, (0.0, 1.0))
    };
    check_channels(
        Dim::Three,
        (
            "fbm(p, 4)",
            "vec3(fbm(p, 4), ridged(p, 2), turbulence(p, 2))",
        ),
        &[
            fbm,
            creased("ridged 3D, 2 octaves"),
            creased("turbulence 3D, 2 octaves"),
        ],
        None,
        2_000,
        49,
    );
}

// ---------------------------------------------------------------- periodicity

/// A program over the point `vec2(u, v)` or `vec3(u, v, w)` (param w),
/// with `period` a param (default `period`), returning `call`.
fn periodic_program(dim: Dim, call: &str, period: &[f64]) -> String {
    let (point, ty) = match dim {
        Dim::Two => ("vec2(u, v)", "vec2"),
        Dim::Three => ("vec3(u, v, w)", "vec3"),
    };
    let default: Vec<String> = period.iter().map(|x| format!("{x:?}")).collect();
    format!(
        "param w: float = 0.0;\nparam period: {ty} = {ty}({});\n\
         fn height(u: float, v: float) -> float {{\n    let p = {point};\n    return {call};\n}}\n",
        default.join(", ")
    )
}

/// Evaluates `(F, F_u, F_v)` of a [`periodic_program`] at lattice points,
/// keeping one [`Eval`] per param setting (3D points set the param w).
struct Periodic<'a> {
    compiled: &'a Compiled,
    evals: Vec<(Vec<String>, Eval<'a>)>,
}

impl<'a> Periodic<'a> {
    fn new(compiled: &'a Compiled) -> Self {
        Periodic {
            compiled,
            evals: Vec::new(),
        }
    }

    fn at(&mut self, p: &[f64], assignments: &[String]) -> [f32; 3] {
        let mut key = assignments.to_vec();
        if let Some(w) = p.get(2) {
            key.push(format!("w={}", *w as f32));
        }
        let index = match self.evals.iter().position(|(k, _)| *k == key) {
            Some(index) => index,
            None => {
                let e = Eval::new(self.compiled, &key);
                self.evals.push((key, e));
                self.evals.len() - 1
            }
        };
        self.evals[index].1.grad(p[0] as f32, p[1] as f32)
    }
}

/// Which whole-period shifts k to try.
#[derive(Clone, Copy)]
enum Shifts {
    /// The neighbouring periods (|k_i| ≤ 1) of points in the first period:
    /// the seams of a tiled texture.
    Near,
    /// Up to ±60 periods away (|p| < 256, so p + k·period stays exact) of
    /// points in [−period, 2·period).
    Far,
    /// About ±1000 cells away, from points in [−period, 2·period) rounded
    /// to multiples of 2^-12 (so p + k·period stays exact in f32).
    Thousand,
}

/// f(p + k·period) == f(p) to 1e-5, value and both derivatives, for integer
/// k with negative components too. Points are multiples of 2^-16, so
/// p + k·period is exact in f32 and the comparison sees the noise alone.
fn check_periodic(dim: Dim, call: &str, period: &[f64], shifts: Shifts, seed: u64) {
    let c = build(&periodic_program(dim, call, period));
    let mut f = Periodic::new(&c);
    let shift_list: &[&[f64]] = match (dim, shifts) {
        (Dim::Two, Shifts::Near) => &[
            &[1.0, 0.0],
            &[0.0, 1.0],
            &[-1.0, 0.0],
            &[0.0, -1.0],
            &[1.0, -1.0],
        ],
        (Dim::Two, Shifts::Far) => &[&[2.0, -3.0], &[-4.0, 1.0], &[7.0, 5.0], &[-40.0, 60.0]],
        (Dim::Three, Shifts::Near) => &[
            &[1.0, 0.0, 0.0],
            &[0.0, 0.0, 1.0],
            &[0.0, 0.0, -1.0],
            &[-1.0, 1.0, -1.0],
        ],
        (Dim::Three, Shifts::Far) => &[&[3.0, -2.0, 2.0], &[-5.0, 7.0, -9.0], &[40.0, -50.0, 30.0]],
        (Dim::Two, Shifts::Thousand) => &[&[250.0, -333.0], &[-250.0, 333.0]],
        (Dim::Three, Shifts::Thousand) => &[&[333.0, -500.0, 250.0], &[-333.0, 500.0, -250.0]],
    };
    let mut rng = Rng(seed);
    let mut worst = 0.0f64;
    for _ in 0..40 {
        let p: Vec<f64> = period
            .iter()
            .map(|&x| match shifts {
                Shifts::Near => exact(rng.uniform(0.0, x)),
                Shifts::Far => exact(rng.uniform(-x, 2.0 * x)),
                Shifts::Thousand => ((rng.uniform(-x, 2.0 * x) * 4096.0).round() / 4096.0) as f32,
            } as f64)
            .collect();
        let base = f.at(&p, &[]);
        for k in shift_list {
            let q: Vec<f64> = p
                .iter()
                .zip(*k)
                .zip(period)
                .map(|((x, k), per)| x + k * per)
                .collect();
            let shifted = f.at(&q, &[]);
            for (a, b) in base.iter().zip(shifted) {
                worst = worst.max((a - b).abs() as f64);
            }
            assert!(
                base.iter().zip(shifted).all(|(a, b)| (a - b).abs() <= 1e-5),
                "{call} ({dim:?}) is not periodic: (F, F_u, F_v) = {base:?} at {p:?} but {shifted:?} at {q:?}"
            );
        }
    }
    eprintln!("{call} ({dim:?}): periodic with {period:?}, largest difference {worst:.1e}");
}

#[test]
fn periodic_perlin_and_worley_repeat_with_their_period() {
    for shifts in [Shifts::Near, Shifts::Far] {
        check_periodic(Dim::Two, "perlin(p, period)", &[5.0, 3.0], shifts, 50);
        check_periodic(
            Dim::Three,
            "perlin(p, period)",
            &[3.0, 2.0, 4.0],
            shifts,
            51,
        );
        check_periodic(Dim::Two, "worley(p, period).x", &[4.0, 3.0], shifts, 52);
        check_periodic(Dim::Two, "worley(p, period).y", &[4.0, 3.0], shifts, 53);
        check_periodic(
            Dim::Three,
            "worley(p, period).x",
            &[3.0, 4.0, 3.0],
            shifts,
            54,
        );
        check_periodic(
            Dim::Three,
            "worley(p, period).y",
            &[3.0, 4.0, 3.0],
            shifts,
            55,
        );
    }
    // One cell is the smallest period: the whole plane repeats every cell.
    check_periodic(Dim::Two, "perlin(p, period)", &[1.0, 1.0], Shifts::Far, 58);
    check_periodic(
        Dim::Two,
        "worley(p, period).x",
        &[1.0, 2.0],
        Shifts::Far,
        59,
    );
}

/// Periodic fbm across the seams of a tile (the neighbouring periods).
#[test]
fn periodic_fbm_repeats_across_the_seams() {
    check_periodic(Dim::Two, "fbm(p, 3, period)", &[4.0, 3.0], Shifts::Near, 56);
    check_periodic(
        Dim::Three,
        "fbm(p, 3, period)",
        &[3.0, 2.0, 4.0],
        Shifts::Near,
        57,
    );
}

/// docs/prelude.md: periodic fbm is exactly periodic with `period`. It
/// reduces p into the base period before the octave loop, so the octave
/// points `2^k q + k·offset` are the same f32 values for p and p + k·period
/// (before that fix F_u differed by 2.7e-5 at 7 periods, 2e-4 at 100).
#[test]
fn periodic_fbm_repeats_far_from_the_origin() {
    for shifts in [Shifts::Far, Shifts::Thousand] {
        check_periodic(Dim::Two, "fbm(p, 3, period)", &[4.0, 3.0], shifts, 56);
        check_periodic(
            Dim::Three,
            "fbm(p, 3, period)",
            &[3.0, 2.0, 4.0],
            shifts,
            57,
        );
    }
}

/// `tile(p, period)` is periodic too (its value; it jumps at the seams).
#[test]
fn tile_repeats_with_its_period() {
    for (dim, period) in [
        (Dim::Two, vec![1.5, 2.5]),
        (Dim::Three, vec![1.5, 2.5, 0.75]),
    ] {
        for axis in 0..period.len() {
            let call = format!("tile(p, period).{}", ["x", "y", "z"][axis]);
            let c = build(&periodic_program(dim, &call, &period));
            let mut f = Periodic::new(&c);
            let mut rng = Rng(60 + axis as u64);
            for _ in 0..30 {
                let p: Vec<f64> = period
                    .iter()
                    .map(|&x| exact(rng.uniform(-3.0 * x, 3.0 * x)) as f64)
                    .collect();
                let want = p[axis].rem_euclid(period[axis]);
                let [value, ..] = f.at(&p, &[]);
                assert!(
                    (value as f64 - want).abs() <= 1e-5,
                    "{call} at {p:?}: {value}, want {want}"
                );
                for k in [-3.0, -1.0, 2.0] {
                    let q: Vec<f64> = p.iter().zip(&period).map(|(x, per)| x + k * per).collect();
                    let [shifted, ..] = f.at(&q, &[]);
                    assert!(
                        (shifted - value).abs() <= 1e-5,
                        "{call}: {value} at {p:?}, {shifted} at {q:?}"
                    );
                }
            }
        }
    }
}

/// The period is rounded to whole cells (half away from zero) and clamped
/// to at least 1, as documented; inside the first period, away from the
/// last cell (where the wrapped corner comes in), the periodic forms equal
/// the plain ones.
#[test]
fn periodic_forms_round_their_period_and_match_the_plain_forms() {
    let cases: [(Dim, &str, &str, Vec<f64>); 4] = [
        (Dim::Two, "perlin(p, period)", "perlin(p)", vec![5.0, 3.0]),
        (
            Dim::Three,
            "perlin(p, period)",
            "perlin(p)",
            vec![4.0, 3.0, 5.0],
        ),
        (
            Dim::Two,
            "worley(p, period).x + 3.0 * worley(p, period).y",
            "worley(p).x + 3.0 * worley(p).y",
            vec![6.0, 5.0],
        ),
        (
            Dim::Three,
            "worley(p, period).x + 3.0 * worley(p, period).y",
            "worley(p).x + 3.0 * worley(p).y",
            vec![5.0, 5.0, 4.0],
        ),
    ];
    let mut rng = Rng(61);
    for (dim, call, plain_call, period) in cases {
        let c = build(&periodic_program(dim, call, &period));
        let plain = build(&periodic_program(dim, plain_call, &period));
        let (mut f, mut g) = (Periodic::new(&c), Periodic::new(&plain));
        let is_worley = call.starts_with("worley");
        // Rounded: 4.6 → 5, 2.5 → 3 (half away from zero), 3.4 → 3. Clamped: 0.2, -3 → 1.
        let rounded: Vec<String> = period.iter().map(|x| format!("{}", x - 0.4)).collect();
        let half: Vec<String> = period.iter().map(|x| format!("{}", x - 0.5)).collect();
        let low: Vec<String> = period.iter().map(|x| format!("{}", x + 0.4)).collect();
        let ones = vec!["1"; period.len()].join(",");
        let tiny: Vec<&str> = ["0.2", "-3", "0.49"][..period.len()].to_vec();
        for _ in 0..20 {
            let p: Vec<f64> = period
                .iter()
                .map(|&x| exact(rng.uniform(-2.0 * x, 2.0 * x)) as f64)
                .collect();
            let exact_period = f.at(&p, &[]);
            for alternative in [rounded.join(","), half.join(","), low.join(",")] {
                let got = f.at(&p, &[format!("period={alternative}")]);
                assert_eq!(
                    got, exact_period,
                    "{call} at {p:?}: period {alternative} is not {period:?}"
                );
            }
            let one = f.at(&p, &[format!("period={ones}")]);
            let clamped = f.at(&p, &[format!("period={}", tiny.join(","))]);
            assert_eq!(
                clamped, one,
                "{call} at {p:?}: period {tiny:?} is not clamped to 1"
            );
            // Inside the first period: cells 0..P-1 for perlin (its upper corner
            // wraps in the last cell), 1..P-2 for worley (its 3x3 search).
            let inside: Vec<f64> = period
                .iter()
                .map(|&x| if is_worley { exact(rng.uniform(1.0, x - 2.0)) } else { exact(rng.uniform(0.0, x - 1.0)) } as f64)
                .collect();
            let (periodic, plain_value) = (f.at(&inside, &[]), g.at(&inside, &[]));
            for (a, b) in periodic.iter().zip(plain_value) {
                assert!(
                    (a - b).abs() <= 1e-6,
                    "{call} at {inside:?}: {periodic:?}, plain {plain_value:?}"
                );
            }
        }
    }
}

// ---------------------------------------------------------------- snapshots

/// A program whose `albedo` returns components 0..3 and `height` component
/// 3 of `expr` (with `components` floats, padded with zeros), at the point
/// `point` (`w` is a param, for the third coordinate of 3D points).
fn probe_program(point: &str, expr: &str, components: usize) -> String {
    let padded = match components {
        1 => format!("vec4({expr}, 0.0, 0.0, 0.0)"),
        2 => format!("vec4({expr}, 0.0, 0.0)"),
        3 => format!("vec4({expr}, 0.0)"),
        _ => expr.to_string(),
    };
    format!(
        "param w: float = 0.0;\n\
         fn probe(u: float, v: float) -> vec4 {{\n    let p = {point};\n    return {padded};\n}}\n\
         fn albedo(u: float, v: float) -> vec3 {{ return probe(u, v).xyz; }}\n\
         fn height(u: float, v: float) -> float {{ return probe(u, v).w; }}\n"
    )
}

/// Reads all four components of a [`probe_program`] at (u, v, w).
fn probe(c: &Compiled, u: f32, v: f32, w: f32) -> [f32; 4] {
    let mut e = Eval::new(c, &[format!("w={w}")]);
    let [x, y, z] = e.albedo(u, v);
    [x, y, z, e.value(u, v)]
}

/// Eight fixed points, negative coordinates, a lattice point and far ones included.
const SNAPSHOT_POINTS: [[f32; 3]; 8] = [
    [0.25, 0.5, 0.3],
    [1.7, -2.3, -1.1],
    [-3.1, 4.6, 2.7],
    [-0.6, -0.9, -0.45],
    [12.34, 5.67, 8.9],
    [-45.6, 78.9, -12.3],
    [100.25, -200.5, 50.5],
    [3.0, -7.0, 2.0],
];

/// One line per function and point, `{:.6}` per component, so any change
/// to the prelude's values shows up as a reviewed snapshot diff.
fn value_table(functions: &[(&str, &str, usize)]) -> String {
    let mut out = String::new();
    for &(point, expr, components) in functions {
        let c = build(&probe_program(point, expr, components));
        let is_3d = point.contains('w');
        out += &format!("{expr}    [p = {point}]\n");
        for [u, v, w] in SNAPSHOT_POINTS {
            let values = probe(&c, u, v, w);
            let text: Vec<String> = values[..components]
                .iter()
                .map(|x| format!("{x:.6}"))
                .collect();
            let at = if is_3d {
                format!("({u}, {v}, {w})")
            } else {
                format!("({u}, {v})")
            };
            out += &format!("  {at:<24} {}\n", text.join(" "));
        }
    }
    out
}

const P2: &str = "vec2(u, v)";
const P3: &str = "vec3(u, v, w)";

#[test]
fn snapshot_noise_values() {
    insta::assert_snapshot!(
        "noise",
        value_table(&[
            (P2, "perlin(p)", 1),
            (P3, "perlin(p)", 1),
            (P2, "perlin(p, vec2(4.0, 3.0))", 1),
            (P3, "perlin(p, vec3(4.0, 3.0, 5.0))", 1),
            (P2, "simplex(p)", 1),
            (P3, "simplex(p)", 1),
            (P2, "value_noise(p)", 1),
            (P3, "value_noise(p)", 1),
        ])
    );
}

#[test]
fn snapshot_worley_values() {
    insta::assert_snapshot!(
        "worley",
        value_table(&[
            (P2, "worley(p)", 2),
            (P3, "worley(p)", 2),
            (P2, "worley(p, vec2(4.0, 3.0))", 2),
            (P3, "worley(p, vec3(4.0, 3.0, 5.0))", 2),
            (P2, "voronoi(p)", 4),
            (P2, "voronoi_edge(p)", 4),
        ])
    );
}

#[test]
fn snapshot_fractal_values() {
    insta::assert_snapshot!(
        "fractal",
        value_table(&[
            (P2, "fbm(p, 4)", 1),
            (P3, "fbm(p, 4)", 1),
            (P2, "fbm(p, 5, 2.3, 0.6)", 1),
            (P3, "fbm(p, 5, 2.3, 0.6)", 1),
            (P2, "fbm(p, 4, vec2(4.0, 3.0))", 1),
            (P3, "fbm(p, 4, vec3(4.0, 3.0, 5.0))", 1),
            (P2, "ridged(p, 4)", 1),
            (P3, "ridged(p, 4)", 1),
            (P2, "turbulence(p, 4)", 1),
            (P3, "turbulence(p, 4)", 1),
        ])
    );
}

#[test]
fn snapshot_pattern_values() {
    insta::assert_snapshot!(
        "pattern",
        value_table(&[
            (P2, "smin(p.x, p.y, 0.5)", 1),
            (P2, "smax(p.x, p.y, 0.5)", 1),
            (P2, "rotate(p, 0.7)", 2),
            (P2, "tile(p, vec2(1.5, 2.5))", 2),
            (P3, "tile(p, vec3(1.5, 2.5, 0.75))", 3),
            (P2, "brick_cell(p, vec2(2.0, 1.0))", 4),
            (P2, "brick_edge(p, vec2(2.0, 1.0))", 1),
            (P2, "brick(p, vec2(2.0, 1.0), 0.1)", 1),
            (P2, "hex_cell(p)", 4),
            (P2, "hex_edge(p)", 1),
        ])
    );
}

// ---------------------------------------------------------------- pattern helpers

/// smin ≤ min, undershooting by at most k/4, equal to min when |a − b| ≥ k,
/// so it tends to min as k → 0 (k ≤ 0 acts as 1e-6); smax mirrors it; both
/// are C1 (the AD slope is continuous across the band edges |a − b| = k).
#[test]
fn smooth_min_and_max() {
    let smin = build(
        "param k: float = 0.5;\nfn height(u: float, v: float) -> float { return smin(u, v, k); }\n",
    );
    let smax = build(
        "param k: float = 0.5;\nfn height(u: float, v: float) -> float { return smax(u, v, k); }\n",
    );
    let mut rng = Rng(70);
    let pairs: Vec<(f32, f32)> = (0..300)
        .map(|_| (rng.uniform(-2.0, 2.0) as f32, rng.uniform(-2.0, 2.0) as f32))
        .collect();
    let mut previous_gap = f64::INFINITY;
    for k in [1.0f32, 0.5, 0.1, 0.01, 0.001, 0.0, -1.0] {
        let assignment = [format!("k={k}")];
        let (mut lo, mut hi) = (Eval::new(&smin, &assignment), Eval::new(&smax, &assignment));
        let kk = k.max(1e-6) as f64;
        let mut gap = 0.0f64;
        // A few pairs inside the band too, where smin differs from min.
        let band: Vec<(f32, f32)> = (0..50)
            .map(|i| (0.3, 0.3 + (i as f32 - 25.0) / 25.0 * k.max(0.0)))
            .collect();
        for &(a, b) in pairs.iter().chain(&band) {
            let (m, s) = (a.min(b) as f64, lo.value(a, b) as f64);
            let (mx, sx) = (a.max(b) as f64, hi.value(a, b) as f64);
            assert!(s <= m + 1e-6, "smin({a}, {b}, {k}) = {s} > min {m}");
            assert!(
                m - s <= kk / 4.0 + 1e-6,
                "smin({a}, {b}, {k}) = {s} undershoots min {m} by more than k/4"
            );
            assert!(
                sx >= mx - 1e-6 && sx - mx <= kk / 4.0 + 1e-6,
                "smax({a}, {b}, {k}) = {sx}, max {mx}"
            );
            let mirrored = -lo.value(-a, -b) as f64;
            assert!(
                (sx - mirrored).abs() <= 1e-6,
                "smax({a}, {b}, {k}) = {sx}, -smin(-a, -b, k) = {mirrored}"
            );
            if ((a - b) as f64).abs() >= kk * 1.0001 {
                assert!(
                    (s - m).abs() <= 1e-6,
                    "smin({a}, {b}, {k}) = {s}, but |a - b| >= k so it should be {m}"
                );
            }
            gap = gap.max(m - s);
        }
        assert!(
            gap <= previous_gap,
            "smin does not approach min as k shrinks (k = {k}: {gap})"
        );
        previous_gap = gap;
        eprintln!("smin: k = {k}: largest min - smin = {gap:.3e}");
        // C1: slope on both sides of each band edge (a − b = ±k).
        if k >= 0.1 {
            for edge in [k as f64, -(k as f64)] {
                let b = 0.2f64;
                let near = |d: f64| ((b + edge + d) as f32, b as f32);
                let (g0, g1) = (
                    lo.grad(near(-1e-4).0, near(-1e-4).1),
                    lo.grad(near(1e-4).0, near(1e-4).1),
                );
                let jump = (g0[1] - g1[1]).abs().max((g0[2] - g1[2]).abs());
                assert!(
                    jump < 2e-3,
                    "smin's slope jumps by {jump} at a - b = {edge} (k = {k})"
                );
            }
            // AD inside the band agrees with the closed form: ∂/∂a = h, ∂/∂b = 1 − h.
            let (a, b) = (0.3f32, 0.3 + 0.2 * k);
            let h = (0.5 + 0.5 * (b - a) as f64 / k as f64).clamp(0.0, 1.0);
            let g = lo.grad(a, b);
            assert!(
                (g[1] as f64 - h).abs() < 1e-5 && (g[2] as f64 - (1.0 - h)).abs() < 1e-5,
                "smin slope {g:?}, h = {h}"
            );
        }
    }
}

/// Running-bond bricks of size (2, 1): hand-checked (local, id) and joint
/// distances; odd courses are shifted by half a brick.
#[test]
fn brick_cells_at_hand_checked_points() {
    let cell = build(&probe_program(P2, "brick_cell(p, vec2(2.0, 1.0))", 4));
    let edge = build(&probe_program(
        P2,
        "vec4(brick_edge(p, vec2(2.0, 1.0)), brick(p, vec2(2.0, 1.0), 0.1), 0.0, 0.0)",
        4,
    ));
    // (p, (local.x, local.y, column, course), distance to the nearest joint, mask with mortar 0.1)
    let cases = [
        ([0.5, 0.5], [0.5, 0.5, 0.0, 0.0], 0.5, 1.0),
        ([0.5, 1.5], [1.5, 0.5, -1.0, 1.0], 0.5, 1.0), // course 1 starts half a brick left
        ([-0.3, -0.2], [0.7, 0.8, -1.0, -1.0], 0.2, 1.0),
        ([4.25, 2.75], [0.25, 0.75, 2.0, 2.0], 0.25, 1.0),
        ([-2.5, 3.5], [0.5, 0.5, -2.0, 3.0], 0.5, 1.0),
        ([0.5, 0.075], [0.5, 0.075, 0.0, 0.0], 0.075, 0.5), // in the bevel: smoothstep(0.05, 0.1, 0.075)
        ([0.5, 0.04], [0.5, 0.04, 0.0, 0.0], 0.04, 0.0),    // in the mortar
        ([2.0, 0.5], [0.0, 0.5, 1.0, 0.0], 0.0, 0.0),       // on a vertical joint of course 0
        ([1.0, 1.5], [0.0, 0.5, 0.0, 1.0], 0.0, 0.0), // course 1's joint is mid-brick of course 0
    ];
    for (p, want, distance, mask) in cases {
        let got = probe(&cell, p[0], p[1], 0.0);
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g - w).abs() < 1e-5,
                "brick_cell({p:?}) = {got:?}, want {want:?}"
            );
        }
        let [d, m, ..] = probe(&edge, p[0], p[1], 0.0);
        assert!(
            (d - distance).abs() < 1e-5,
            "brick_edge({p:?}) = {d}, want {distance}"
        );
        assert!((m - mask).abs() < 1e-5, "brick({p:?}) = {m}, want {mask}");
    }
    // Everywhere: local in [0, size), integer ids, and p rebuilt from them.
    let mut rng = Rng(71);
    for _ in 0..200 {
        let p = [
            rng.uniform(-20.0, 20.0) as f32,
            rng.uniform(-20.0, 20.0) as f32,
        ];
        let [lx, ly, col, row] = probe(&cell, p[0], p[1], 0.0);
        assert!(
            (0.0..2.0).contains(&lx) && (0.0..1.0).contains(&ly),
            "brick_cell({p:?}) local ({lx}, {ly})"
        );
        assert!(
            col.fract() == 0.0 && row.fract() == 0.0,
            "brick_cell({p:?}) id ({col}, {row})"
        );
        let shift = if (row as i64).rem_euclid(2) == 1 {
            1.0
        } else {
            0.0
        };
        let x = col * 2.0 + lx + shift;
        let y = row + ly;
        assert!(
            (x - p[0]).abs() < 1e-4 && (y - p[1]).abs() < 1e-4,
            "brick_cell({p:?}) rebuilds ({x}, {y})"
        );
    }
}

/// Pointy-top hexagons with unit centre spacing: hand-checked ids and local
/// coordinates, distances to the border, and everywhere the hexagon found
/// is the nearest centre.
#[test]
fn hex_cells_at_hand_checked_points() {
    let cell = build(&probe_program(P2, "hex_cell(p)", 4));
    let edge = build(&probe_program(P2, "hex_edge(p)", 1));
    let row = 3f32.sqrt() / 2.0;
    // (centre, id): ids are (2 centre.x, centre.y / (√3/2)).
    let centres = [
        ([0.0, 0.0], [0.0, 0.0]),
        ([0.5, row], [1.0, 1.0]),
        ([1.0, 0.0], [2.0, 0.0]),
        ([-0.5, -row], [-1.0, -1.0]),
        ([0.0, 2.0 * row], [0.0, 2.0]),
        ([3.5, -3.0 * row], [7.0, -3.0]),
        ([-4.0, 4.0 * row], [-8.0, 4.0]),
    ];
    for (centre, id) in centres {
        for offset in [[0.0, 0.0], [0.1, -0.15], [-0.3, 0.2]] {
            let p = [centre[0] + offset[0], centre[1] + offset[1]];
            let got = probe(&cell, p[0], p[1], 0.0);
            let want = [offset[0], offset[1], id[0], id[1]];
            for (g, w) in got.iter().zip(want) {
                assert!(
                    (g - w).abs() < 1e-5,
                    "hex_cell({p:?}) = {got:?}, want {want:?}"
                );
            }
        }
        let [at_centre, ..] = probe(&edge, centre[0], centre[1], 0.0);
        assert!(
            (at_centre - 0.5).abs() < 1e-5,
            "hex_edge at the centre {centre:?}: {at_centre}"
        );
        // g = (0.1, 0.15): the nearest side is the upper right one, 0.5 − (0.05 + 0.15·√3/2) away.
        let [inside, ..] = probe(&edge, centre[0] + 0.1, centre[1] + 0.15, 0.0);
        assert!(
            (inside - (0.45 - 0.15 * row)).abs() < 1e-5,
            "hex_edge near {centre:?}: {inside}"
        );
    }
    // On the borders (side midpoints and a corner), and on both sides of one.
    for p in [
        [0.5, 0.0],
        [0.25, row / 2.0],
        [-0.25, -row / 2.0],
        [0.0, 1.0 / 3f32.sqrt()],
    ] {
        let [d, ..] = probe(&edge, p[0], p[1], 0.0);
        assert!(d.abs() < 1e-5, "hex_edge on the border at {p:?}: {d}");
    }
    let [.., lx, _] = probe(&cell, 0.499, 0.1, 0.0);
    let [.., rx, _] = probe(&cell, 0.501, 0.1, 0.0);
    assert_eq!((lx, rx), (0.0, 2.0), "hexagons either side of x = 0.5");
    let mut rng = Rng(72);
    for _ in 0..200 {
        let p = [rng.uniform(-20.0, 20.0), rng.uniform(-20.0, 20.0)];
        let [gx, gy, ix, iy] = probe(&cell, p[0] as f32, p[1] as f32, 0.0).map(f64::from);
        let centre = [ix / 2.0, iy * row as f64];
        assert!(
            (p[0] - gx - centre[0]).abs() < 1e-4 && (p[1] - gy - centre[1]).abs() < 1e-4,
            "hex_cell({p:?})"
        );
        let r = gx.hypot(gy);
        assert!(
            r <= 1.0 / 3f64.sqrt() + 1e-5,
            "hex_cell({p:?}): local ({gx}, {gy}) is outside the hexagon"
        );
        for (dx, dy) in [
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.5, 1.0),
            (-0.5, 1.0),
            (0.5, -1.0),
            (-0.5, -1.0),
        ] {
            let other = [centre[0] + dx, centre[1] + dy * row as f64];
            let to_other = (p[0] - other[0]).hypot(p[1] - other[1]);
            assert!(
                r <= to_other + 1e-5,
                "hex_cell({p:?}): the centre {other:?} is nearer"
            );
        }
        let [d, ..] = probe(&edge, p[0] as f32, p[1] as f32, 0.0);
        let apothem = (gx.abs()).max(0.5 * gx.abs() + (row as f64) * gy.abs());
        assert!(
            (d as f64 - (0.5 - apothem)).abs() < 1e-5,
            "hex_edge({p:?}) = {d}"
        );
    }
}

/// rotate turns counter-clockwise about the origin; AD gives the rotation matrix.
#[test]
fn rotate_turns_counter_clockwise() {
    let c = build(
        "param angle: float = 0.0;\nfn height(u: float, v: float) -> float { let r = rotate(vec2(u, v), angle); return r.x + 10.0 * r.y; }\n",
    );
    for angle in [0.0f64, std::f64::consts::FRAC_PI_2, 0.7, -2.5] {
        let mut e = Eval::new(&c, &[format!("angle={}", angle as f32)]);
        let (sin, cos) = ((angle as f32) as f64).sin_cos();
        for (u, v) in [(1.0f32, 0.0f32), (0.0, 1.0), (-1.5, 2.25)] {
            let (x, y) = (
                cos * u as f64 - sin * v as f64,
                sin * u as f64 + cos * v as f64,
            );
            let g = e.grad(u, v);
            let want = [x + 10.0 * y, cos + 10.0 * sin, -sin + 10.0 * cos];
            for (a, b) in g.iter().zip(want) {
                assert!(
                    (*a as f64 - b).abs() < 1e-5,
                    "rotate(({u}, {v}), {angle}): {g:?}, want {want:?}"
                );
            }
        }
    }
}
