//! Shared helpers for the JIT tests: a small IR builder, deterministic random
//! points, and the SPEC §9 tolerance check.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub mod ulp;

pub use wrinkle_compiler::ir::build::FnBuilder;

use wrinkle_compiler::interp::{Interpreter, Value};
use wrinkle_compiler::ir::{ConstValue, Function, Module, Param, ParamValues, Span, Type};

/// A `(F, 0, 0)` height_grad placeholder for modules built around `height`.
pub fn trivial_grad() -> Function {
    let mut b = FnBuilder::entry("height_grad", Type::Vec3);
    let z = b.float(0.0);
    let r = b.compose(&[z, z, z]);
    b.finish(r)
}

/// `height = 0`, for modules that test another entry point.
pub fn zero_height() -> Function {
    let mut b = FnBuilder::entry("height", Type::Float);
    let z = b.float(0.0);
    b.finish(z)
}

/// A module testing `height_grad` (height is 0).
pub fn grad_module(height_grad: Function) -> Module {
    Module {
        params: Vec::new(),
        height: zero_height(),
        height_grad,
        albedo: None,
    }
}

/// A module testing `albedo` (height is 0, height_grad a placeholder).
pub fn albedo_module(albedo: Function) -> Module {
    Module {
        params: Vec::new(),
        height: zero_height(),
        height_grad: trivial_grad(),
        albedo: Some(albedo),
    }
}

/// A module whose `height` is `height` (and whose other entry points are
/// placeholders unless given).
pub fn module(height: Function, params: Vec<Param>) -> Module {
    Module {
        params,
        height,
        height_grad: trivial_grad(),
        albedo: None,
    }
}

pub fn param(name: &str, ty: Type, default: ConstValue) -> Param {
    Param {
        name: name.into(),
        ty,
        default,
        range: None,
        span: Span::default(),
    }
}

/// Deterministic xorshift points.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        let t = (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        lo + (hi - lo) * t
    }
    /// A mix of scales: mostly small, some up to ±1000, some exact integers
    /// and halves (where floor/round/hash change).
    pub fn point(&mut self) -> f32 {
        match self.next_u64() % 8 {
            0 => self.range(-1000.0, 1000.0),
            1 => (self.range(-50.0, 50.0)).round(),
            2 => (self.range(-50.0, 50.0)).round() + 0.5,
            3 => self.range(-10.0, 10.0),
            4 => 0.0,
            _ => self.range(-2.0, 2.0),
        }
    }
}

/// SPEC §9: 1e-5 relative or 1e-6 absolute, whichever is larger; NaN matches
/// NaN and infinities must match exactly.
pub fn close(got: f32, want: f32) -> bool {
    if want.is_nan() || got.is_nan() {
        return want.is_nan() && got.is_nan();
    }
    if want.is_infinite() || got.is_infinite() {
        return got == want;
    }
    (got - want).abs() <= (1e-5 * want.abs()).max(1e-6)
}

/// The point counts every comparison runs at (0, tails, and a long batch).
pub const COUNTS: [usize; 5] = [0, 1, 5, 7, 1000];

/// The reference interpreter's result components at each point.
pub fn interp(function: &Function, params: &ParamValues, u: &[f32], v: &[f32]) -> Vec<Vec<f32>> {
    let mut it = Interpreter::new(function, params).expect("interpreter accepts the function");
    u.iter()
        .zip(v)
        .map(|(&u, &v)| {
            it.eval(&[Value::Float(u), Value::Float(v)])
                .expect("interpreter evaluates")
                .components()
                .to_vec()
        })
        .collect()
}
