//! The material gallery in `examples/`: every `.bump` there compiles, exposes
//! params with ranges, and evaluates to a sane bump map — finite (F, F_u,
//! F_v) of a plausible size on a grid over the unit square, no jumps along
//! a finely sampled line, and an albedo inside [0, 1]³.

use std::path::{Path, PathBuf};

use wrinkle_compiler::interp::{Interpreter, Value};
use wrinkle_compiler::ir::{ConstValue, Module, ParamValues};

/// The classic materials the gallery must show (the renderer's acceptance list).
const REQUIRED: [&str; 12] = [
    "bricks",
    "cobblestones",
    "hammered_metal",
    "orange_peel",
    "golf_ball",
    "ripples",
    "wood_rings",
    "fabric_weave",
    "hex_tiles",
    "scratched_metal",
    "rock",
    "marble",
];

fn example_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("examples/ exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "bump"))
        .collect();
    files.sort();
    files
}

fn compile(path: &Path) -> (String, Module) {
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    let source = std::fs::read_to_string(path).unwrap();
    let module = wrinkle_compiler::compile(&source, &name)
        .unwrap_or_else(|e| panic!("{name} does not compile:\n{}", e.render()))
        .module;
    (name, module)
}

#[test]
fn the_gallery_has_every_classic_material() {
    let files = example_files();
    assert!(files.len() >= 12, "only {} examples", files.len());
    let stems: Vec<String> = files
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    for required in REQUIRED {
        assert!(
            stems.iter().any(|s| s == required),
            "examples/{required}.bump is missing"
        );
    }
}

#[test]
fn every_example_has_params_with_ranges_that_hold_their_defaults() {
    for path in example_files() {
        let (name, module) = compile(&path);
        assert!(!module.params.is_empty(), "{name} exposes no params");
        for p in &module.params {
            let (lo, hi) = p
                .range
                .unwrap_or_else(|| panic!("{name}: param `{}` has no `in LO..HI` range", p.name));
            assert!(lo < hi, "{name}: param `{}` has an empty range", p.name);
            let components: Vec<f64> = match &p.default {
                ConstValue::Int(i) => vec![f64::from(*i)],
                ConstValue::Float(c) => c.iter().map(|&x| f64::from(x)).collect(),
                ConstValue::Bool(_) => panic!("{name}: bool param `{}`", p.name),
            };
            for x in components {
                assert!(
                    (lo..=hi).contains(&x),
                    "{name}: `{}` default {x} outside {lo}..{hi}",
                    p.name
                );
            }
        }
    }
}

#[test]
fn every_example_evaluates_to_a_sane_bump_map_on_a_grid() {
    let n = 16;
    for path in example_files() {
        let (name, module) = compile(&path);
        let params = ParamValues::defaults(&module);
        let albedo = module.albedo.as_ref().map(|f| {
            Interpreter::new(f, &params).unwrap_or_else(|e| panic!("{name}: albedo: {e}"))
        });
        let mut albedo = albedo.unwrap_or_else(|| panic!("{name} has no albedo"));
        let (mut lowest, mut highest) = (f32::INFINITY, f32::NEG_INFINITY);
        let mut steepest = 0.0f32;
        for j in 0..n {
            for i in 0..n {
                let (u, v) = ((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let [f, du, dv] = wrinkle_compiler::eval_grad(&module, &params, u, v)
                    .unwrap_or_else(|e| panic!("{name} at ({u}, {v}): {e}"));
                assert!(
                    f.is_finite() && du.is_finite() && dv.is_finite(),
                    "{name} at ({u}, {v}): ({f}, {du}, {dv})"
                );
                assert!(f.abs() <= 0.1, "{name} at ({u}, {v}): F = {f}");
                lowest = lowest.min(f);
                highest = highest.max(f);
                steepest = steepest.max(du.abs()).max(dv.abs());
                let colour = albedo
                    .eval(&[Value::Float(u), Value::Float(v)])
                    .unwrap_or_else(|e| panic!("{name} albedo at ({u}, {v}): {e}"));
                for &c in colour.components() {
                    assert!(
                        (0.0..=1.0).contains(&c),
                        "{name} albedo at ({u}, {v}): {:?}",
                        colour.components()
                    );
                }
            }
        }
        // A bump map that is flat, or so steep that the normals lie down
        // everywhere, is a broken example.
        assert!(
            highest - lowest > 1e-5,
            "{name} is flat: F in [{lowest}, {highest}]"
        );
        assert!(
            steepest > 1e-3 && steepest < 20.0,
            "{name}: max |∇F| = {steepest}"
        );
    }
}

/// Whether F steps from `a` to `b` (points `delta` apart) by more than the
/// derivatives at the ends allow (with a 4× margin for curvature).
fn step_too_big(a: [f32; 3], b: [f32; 3], delta: [f32; 2]) -> bool {
    let slope = |g: [f32; 3]| (g[1] * delta[0] + g[2] * delta[1]).abs();
    (b[0] - a[0]).abs() > 4.0 * slope(a).max(slope(b)) + 2e-6
}

/// Samples a diagonal line 1/1024 apart; a step of F that its end
/// derivatives do not explain is re-sampled 64 times finer, where a steep
/// but smooth bevel is resolved and a jump at a cell border is not.
#[test]
fn every_example_is_continuous_along_a_fine_line() {
    let steps = 1024;
    for path in example_files() {
        let (name, module) = compile(&path);
        let params = ParamValues::defaults(&module);
        let mut grad = Interpreter::new(&module.height_grad, &params).unwrap();
        let mut sample = |p: [f32; 2]| -> [f32; 3] {
            let out = grad
                .eval(&[Value::Float(p[0]), Value::Float(p[1])])
                .unwrap();
            let c = out.components();
            [c[0], c[1], c[2]]
        };
        let start = [0.13f32, 0.07f32];
        let d = [0.78 / steps as f32, 0.76 / steps as f32];
        let at = |k: f32, d: [f32; 2], from: [f32; 2]| [from[0] + d[0] * k, from[1] + d[1] * k];
        let mut previous = sample(start);
        let mut varies = false;
        for k in 1..=steps {
            let next = sample(at(k as f32, d, start));
            varies |= next[0] != previous[0];
            if step_too_big(previous, next, d) {
                let from = at((k - 1) as f32, d, start);
                let fine = [d[0] / 64.0, d[1] / 64.0];
                let mut a = previous;
                for s in 1..=64 {
                    let b = sample(at(s as f32, fine, from));
                    assert!(
                        !step_too_big(a, b, fine),
                        "{name}: F jumps from {} to {} near ({}, {})",
                        a[0],
                        b[0],
                        from[0],
                        from[1]
                    );
                    a = b;
                }
            }
            previous = next;
        }
        assert!(varies, "{name}: F is constant along the line");
    }
}
