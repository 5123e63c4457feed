//! Tests of loop unrolling: which loops unroll and which stay, and that an
//! unrolled function computes the same bits as the loop it came from.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use super::*;
use crate::interp::{Interpreter, Value};
use crate::ir::{Module, ParamValues};

fn module(source: &str) -> Module {
    match crate::compile(source, "unroll.bump") {
        Ok(compiled) => compiled.module,
        Err(e) => panic!("{source}\ndoes not compile: {e:?}"),
    }
}

/// Loops left in `block`, at any depth.
fn loops(block: &Block) -> usize {
    block
        .iter()
        .map(|s| match s {
            Stmt::Eval(_) | Stmt::Store { .. } => 0,
            Stmt::If { accept, reject, .. } => loops(accept) + loops(reject),
            Stmt::Loop { body, .. } => 1 + loops(body),
        })
        .sum()
}

/// `f` unrolled with the native limits and re-optimised, checked by the
/// verifier; `None` when nothing unrolled.
fn unrolled(f: &Function) -> Option<Function> {
    let mut g = unroll_loops(f, UnrollLimits::NATIVE)?;
    crate::valid::validate_function(&g).unwrap_or_else(|e| panic!("unrolled IR is invalid: {e}"));
    crate::proc::optimize(&mut g);
    crate::valid::validate_function(&g)
        .unwrap_or_else(|e| panic!("re-optimised IR is invalid: {e}"));
    Some(g)
}

fn bits(value: &Value) -> Vec<u32> {
    value.components().iter().map(|x| x.to_bits()).collect()
}

/// Both functions give the same bits at points near the origin and far
/// from it.
fn assert_same_bits(a: &Function, b: &Function, params: &ParamValues) {
    let mut ia = Interpreter::new(a, params).unwrap();
    let mut ib = Interpreter::new(b, params).unwrap();
    let mut seed = 0x2545_f491_u32;
    for k in 0..400 {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let r = |s: u32| (s >> 8) as f32 / 16_777_216.0;
        let scale = if k % 4 == 0 { 2000.0 } else { 6.0 };
        let u = (r(seed) - 0.5) * scale;
        let v = (r(seed.rotate_left(13)) - 0.5) * scale;
        let args = [Value::Float(u), Value::Float(v)];
        let (x, y) = (ia.eval(&args).unwrap(), ib.eval(&args).unwrap());
        assert_eq!(bits(&x), bits(&y), "at ({u}, {v}): {x:?} vs {y:?}");
    }
}

#[test]
fn cell_searches_unroll_into_straight_line_code_with_the_same_bits() {
    let m = module(
        "fn height(u: float, v: float) -> float {
             let a = worley(vec2(u, v) * 3.0);
             let b = worley(vec3(u, v, 0.5 * u) * 2.0);
             return a.y - a.x + 0.5 * b.x;
         }",
    );
    let params = ParamValues::defaults(&m);
    // With its tangents the 3D search is too big to unroll whole: its
    // outer loop stays, over an unrolled 3×3 slice (measured fastest).
    for (f, left) in [(&m.height, 0), (&m.height_grad, 1)] {
        assert_eq!(loops(&f.body), 5, "2D: 2 loops, 3D: 3 loops");
        let g = unrolled(f).expect("the cell searches unroll");
        assert_eq!(loops(&g.body), left, "{}", f.name);
        assert_same_bits(f, &g, &params);
    }
}

#[test]
fn a_loop_reading_its_counter_in_a_branch_unrolls() {
    let m = module(
        "fn height(u: float, v: float) -> float {
             var total = 0.0;
             for i in -2..3 {
                 if u > float(i) {
                     total += sin(float(i) * v);
                 } else {
                     total -= hash(vec2(u, float(i)));
                 }
             }
             return total;
         }",
    );
    let params = ParamValues::defaults(&m);
    for f in [&m.height, &m.height_grad] {
        let g = unrolled(f).expect("unrolls");
        assert_eq!(loops(&g.body), 0);
        assert_same_bits(f, &g, &params);
    }
}

#[test]
fn loops_that_would_not_gain_stay_loops() {
    let cases = [
        // The counter is unused: an octave loop.
        "fn height(u: float, v: float) -> float { return fbm(vec2(u, v), 6); }",
        // A runtime bound.
        "param n: int = 3 in 0..8;
         fn height(u: float, v: float) -> float {
             var t = 0.0;
             for i in 0..n { t += float(i) * u; }
             return t;
         }",
        // A runtime loop inside: the outer loop stays (and so does the inner).
        "param n: int = 3 in 0..8;
         fn height(u: float, v: float) -> float {
             var t = 0.0;
             for y in -1..2 { for k in 0..n { t += hash(vec2(u + float(y), float(k))); } }
             return t;
         }",
        // Too many iterations.
        "fn height(u: float, v: float) -> float {
             var t = 0.0;
             for i in 0..100 { t += sin(u * float(i)); }
             return t;
         }",
        // Too big once unrolled: 27 × a heavy body.
        "fn height(u: float, v: float) -> float {
             var t = 0.0;
             for i in 0..27 {
                 let p = vec3(u, v, float(i));
                 t += perlin(p) + perlin(p * 2.0) + perlin(p * 4.0);
             }
             return t;
         }",
    ];
    for source in cases {
        let m = module(source);
        let before = loops(&m.height.body);
        assert!(before > 0, "{source}");
        match unroll_loops(&m.height, UnrollLimits::NATIVE) {
            None => {}
            Some(g) => panic!(
                "{source}\nunrolled {} of {before} loops",
                before - loops(&g.body)
            ),
        }
    }
}

#[test]
fn an_empty_or_reversed_range_unrolls_to_nothing() {
    for range in ["3..3", "5..-2"] {
        let m = module(&format!(
            "fn height(u: float, v: float) -> float {{
                 var t = u;
                 for i in {range} {{ t += float(i); }}
                 return t;
             }}"
        ));
        // The optimiser may already drop the empty loop; if one is left the
        // unroller removes it.
        if loops(&m.height.body) > 0 {
            let g = unroll_loops(&m.height, UnrollLimits::NATIVE).expect("unrolls");
            assert_eq!(loops(&g.body), 0);
            assert_same_bits(&m.height, &g, &ParamValues::defaults(&m));
        }
    }
}

#[test]
fn the_limits_bound_the_unrolled_size() {
    let m = module(
        "fn height(u: float, v: float) -> float {
             var t = 0.0;
             for i in 0..8 { t += sin(u + float(i)) * v; }
             return t;
         }",
    );
    let tight = UnrollLimits {
        max_trips: 7,
        ..UnrollLimits::NATIVE
    };
    assert!(unroll_loops(&m.height, tight).is_none(), "8 trips > 7");
    let small = UnrollLimits {
        max_ops: 8,
        ..UnrollLimits::NATIVE
    };
    assert!(unroll_loops(&m.height, small).is_none(), "8 × ops > 8");
    let g = unrolled(&m.height).expect("fits the native limits");
    assert_eq!(loops(&g.body), 0);
    assert!(op_count_in(&g.body, &g.exprs) <= UnrollLimits::NATIVE.max_ops);
}

#[test]
fn many_small_loops_grow_the_function_only_within_its_budget() {
    let loops_src: String = (0..40)
        .map(|k| format!("for i in 0..16 {{ t += sin(u * float(i) + {k}.0); }}\n"))
        .collect();
    let m = module(&format!(
        "fn height(u: float, v: float) -> float {{
             var t = v;
             {loops_src}
             return t;
         }}"
    ));
    let before = op_count_in(&m.height.body, &m.height.exprs);
    let budget = UnrollLimits {
        max_growth: 300,
        ..UnrollLimits::NATIVE
    };
    let g = unroll_loops(&m.height, budget).expect("some loops unroll");
    let left = loops(&g.body);
    assert!(left > 0 && left < 40, "{left} of 40 loops left");
    let grown = op_count_in(&g.body, &g.exprs) - before;
    assert!(grown <= 300, "grew by {grown}");
    assert_same_bits(&m.height, &g, &ParamValues::defaults(&m));
    // The native budget takes all forty.
    let all = unroll_loops(&m.height, UnrollLimits::NATIVE).expect("unrolls");
    assert_eq!(loops(&all.body), 0);
}
