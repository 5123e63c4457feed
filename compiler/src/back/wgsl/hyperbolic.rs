//! `sinh` and `tanh` near 0 from a polynomial instead of the targets'
//! builtins.
//!
//! Vulkan specifies both as inherited from their `exp` definitions,
//! `(e^x - e^-x) / 2` and its quotient, which cancel near 0: the error is an
//! ulp of 1, not of the result, so `tanh(0.01)` may be 10^-5 off relatively,
//! and a floored modulo amplified that past SPEC's tolerance on lavapipe
//! (`normalize(c) % tanh(v)` at v = -0.0109, seed 4242: 1.1e-3 relative).
//! Below |x| = 1 (`sinh`) and 0.625 (`tanh`) these are the single-precision
//! Cephes kernels, the same polynomials as the CPU JIT's: `x + x·z·P(z)`,
//! z = x². Above, where nothing cancels, the builtins stay (`tanh` of x
//! clamped to ±10, where f32 `tanh` is already ±1, so targets that compute
//! it from `exp` cannot overflow to NaN).

use naga::MathFunction;

use super::builder::{Expr, FnBuilder};

/// Cephes sinhf's P, highest degree first.
const SINH_COEFFS: [f32; 3] = [2.037_219_1e-4, 8.330_284e-3, 0.166_667_16];
/// Cephes tanhf's P, highest degree first.
const TANH_COEFFS: [f32; 5] = [
    -5.704_988_7e-3,
    2.063_909e-2,
    -5.373_971_5e-2,
    0.133_314_42,
    -0.333_332_8,
];

impl FnBuilder<'_> {
    /// `x + x·z·P(z)` with z = x², for |x| below `limit`; `large` above it
    /// (and for NaN).
    fn odd_polynomial_below(
        &mut self,
        x: Expr,
        coeffs: &[f32],
        limit: f32,
        large: Expr,
        width: usize,
    ) -> Expr {
        let z = self.mul(x, x);
        let p = self.horner(z, coeffs, width);
        let xz = self.mul(x, z);
        let tail = self.mul(xz, p);
        let small_value = self.add(x, tail);
        let magnitude = self.math1(MathFunction::Abs, x);
        let limit = self.f32s(limit, width);
        let small = self.lt(magnitude, limit);
        self.select(small, small_value, large)
    }

    pub fn sinh(&mut self, x: Expr, width: usize) -> Expr {
        let large = self.math1(MathFunction::Sinh, x);
        self.odd_polynomial_below(x, &SINH_COEFFS, 1.0, large, width)
    }

    pub fn tanh(&mut self, x: Expr, width: usize) -> Expr {
        let low = self.f32s(-10.0, width);
        let high = self.f32s(10.0, width);
        let clamped = self.clamp(x, low, high);
        let large = self.math1(MathFunction::Tanh, clamped);
        self.odd_polynomial_below(x, &TANH_COEFFS, 0.625, large, width)
    }
}
