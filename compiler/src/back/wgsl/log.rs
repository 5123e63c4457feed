//! `log` and `log2` from a polynomial instead of the targets' builtins.
//!
//! Vulkan bounds the builtins at 3 ulp except on [0.5, 2], where the bound
//! is 2^-21 *absolute*: near 1, where the logarithm is near 0, the relative
//! error may be 10^-6 and more, which a floored modulo or a division
//! amplifies past SPEC's tolerance (lavapipe: `q0 % log2(u)` at u = 0.975
//! was 1.1e-4 off). These are the single-precision Cephes kernels: x split
//! into m·2^e with m in [√½, √2) from its bits (subnormals scaled first),
//! then log(1 + f) = f - f²/2 + f³·P(f), f = m - 1, with the exponent's
//! share added in two pieces of ln 2 (or, for log2, log2(e) split as
//! 1 + 0.4427). Special values follow C: log(0) = -inf, log(x < 0) = NaN,
//! log(inf) = inf, NaN stays NaN.

use std::f32::consts::SQRT_2;

use naga::{BinaryOperator, ScalarKind};

use super::builder::{Expr, FnBuilder};

/// Cephes logf's P, highest degree first.
const LOG_COEFFS: [f32; 9] = [
    7.037_683_6e-2,
    -1.151_461e-1,
    1.167_699_9e-1,
    -1.242_014_1e-1,
    1.424_932_3e-1,
    -1.666_805_8e-1,
    2.000_071_4e-1,
    -2.499_999_4e-1,
    0.333_333_3,
];
/// ln 2 = LN2_HI + LN2_LO, the first exact in 9 bits.
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// log2(e) - 1.
const LOG2E_MINUS_1: f32 = 0.442_695_04;

impl FnBuilder<'_> {
    /// `(f, e, y)`: x = (1 + f)·2^e with 1 + f in [√½, √2), and
    /// y = f³·P(f) - f²/2, so log(1 + f) = f + y.
    fn log_reduce(&mut self, x: Expr, width: usize) -> (Expr, Expr, Expr) {
        let smallest_normal = self.f32s(f32::MIN_POSITIVE, width);
        let subnormal = self.lt(x, smallest_normal);
        let two_23 = self.f32s(8_388_608.0, width);
        let lifted = self.mul(x, two_23);
        let x = self.select(subnormal, lifted, x);
        let bits = self.bitcast(x, ScalarKind::Uint);
        let shift = self.u32s(23, width);
        let shifted = self.binary(BinaryOperator::ShiftRight, bits, shift);
        let byte = self.u32s(0xff, width);
        let biased = self.binary(BinaryOperator::And, shifted, byte);
        let biased = self.convert(biased, ScalarKind::Float);
        let bias = self.f32s(127.0, width);
        let bias_subnormal = self.f32s(150.0, width);
        let bias = self.select(subnormal, bias_subnormal, bias);
        let e = self.sub(biased, bias);
        let mantissa_mask = self.u32s(0x007f_ffff, width);
        let mantissa = self.binary(BinaryOperator::And, bits, mantissa_mask);
        let one_bits = self.u32s(0x3f80_0000, width);
        let m_bits = self.bit_or(mantissa, one_bits);
        let m = self.bitcast(m_bits, ScalarKind::Float);
        let sqrt_2 = self.f32s(SQRT_2, width);
        let high = self.gt(m, sqrt_2);
        let half = self.f32s(0.5, width);
        let halved = self.mul(m, half);
        let m = self.select(high, halved, m);
        let one = self.f32s(1.0, width);
        let zero = self.f32s(0.0, width);
        let carry = self.select(high, one, zero);
        let e = self.add(e, carry);
        let f = self.sub(m, one);
        let z = self.mul(f, f);
        let p = self.horner(f, &LOG_COEFFS, width);
        let fz = self.mul(f, z);
        let cubic = self.mul(fz, p);
        let half_z = self.mul(half, z);
        let y = self.sub(cubic, half_z);
        (f, e, y)
    }

    /// C's special values around a finite-and-positive `result` of `x`.
    fn log_specials(&mut self, x: Expr, result: Expr, width: usize) -> Expr {
        let zero = self.f32s(0.0, width);
        let infinity = self.f32s(f32::INFINITY, width);
        let minus_infinity = self.f32s(f32::NEG_INFINITY, width);
        let is_zero = self.eq(x, zero);
        let negative = self.lt(x, zero);
        let is_infinite = self.eq(x, infinity);
        let is_nan = self.is_nan(x, width);
        let r = self.select(is_infinite, infinity, result);
        let r = self.select(is_zero, minus_infinity, r);
        let undefined = self.or(negative, is_nan, width);
        self.nan_if(undefined, r, width)
    }

    pub fn log(&mut self, x: Expr, width: usize) -> Expr {
        let (f, e, y) = self.log_reduce(x, width);
        let lo = self.f32s(LN2_LO, width);
        let hi = self.f32s(LN2_HI, width);
        let e_lo = self.mul(e, lo);
        let y = self.add(y, e_lo);
        let r = self.add(f, y);
        let e_hi = self.mul(e, hi);
        let r = self.add(r, e_hi);
        self.log_specials(x, r, width)
    }

    pub fn log2(&mut self, x: Expr, width: usize) -> Expr {
        let (f, e, y) = self.log_reduce(x, width);
        let k = self.f32s(LOG2E_MINUS_1, width);
        let yk = self.mul(y, k);
        let fk = self.mul(f, k);
        let r = self.add(yk, fk);
        let r = self.add(r, y);
        let r = self.add(r, f);
        let r = self.add(r, e);
        self.log_specials(x, r, width)
    }
}
