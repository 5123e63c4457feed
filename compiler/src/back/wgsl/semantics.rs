//! The language's exact scalar semantics as naga expressions.
//!
//! WGSL's own builtins differ from the language in many corner cases
//! (truncated integer `/` and `%`, half-to-even `round`, `min`/`max` NaN rules,
//! undefined `atan2(0, 0)`, out-of-range float→int conversion, …), so each
//! operation is spelled out here from compares, selects and bit casts after
//! BRIEF's "Semantics decisions" and `crate::numeric`. NaN tests look at the
//! bits, because shader compilers may assume `x != x` is false.
//!
//! `width` is the component count of the operands (1 for scalars).

use naga::{BinaryOperator, MathFunction, ScalarKind};

use super::WgslError;
use super::builder::{Expr, FnBuilder};
use crate::numeric::{self, TWO_POW_31};

/// Largest f32 below 2^31: the greatest float that converts to i32 in range.
const LARGEST_F32_BELOW_2_POW_31: f32 = 2_147_483_520.0;

impl FnBuilder<'_> {
    /// `min(a, b) = (b < a) ? b : a`.
    pub fn min(&mut self, a: Expr, b: Expr) -> Expr {
        let b_smaller = self.lt(b, a);
        self.select(b_smaller, b, a)
    }

    /// `max(a, b) = (b > a) ? b : a`.
    pub fn max(&mut self, a: Expr, b: Expr) -> Expr {
        let b_larger = self.gt(b, a);
        self.select(b_larger, b, a)
    }

    /// `clamp(x, lo, hi) = min(max(x, lo), hi)`.
    pub fn clamp(&mut self, x: Expr, lo: Expr, hi: Expr) -> Expr {
        let low_bounded = self.max(x, lo);
        self.min(low_bounded, hi)
    }

    pub fn saturate(&mut self, x: Expr, width: usize) -> Expr {
        let zero = self.f32s(0.0, width);
        let one = self.f32s(1.0, width);
        self.clamp(x, zero, one)
    }

    /// The raw bits of a float (vector).
    fn bits(&mut self, x: Expr) -> Expr {
        self.bitcast(x, ScalarKind::Uint)
    }

    /// `x` is NaN, from its bits: exponent all ones, mantissa non-zero.
    pub fn is_nan(&mut self, x: Expr, width: usize) -> Expr {
        let bits = self.bits(x);
        let magnitude_mask = self.u32s(0x7fff_ffff, width);
        let magnitude = self.binary(BinaryOperator::And, bits, magnitude_mask);
        let infinity = self.u32s(0x7f80_0000, width);
        self.gt(magnitude, infinity)
    }

    /// `x` is ±infinity, from its bits.
    pub fn is_infinite(&mut self, x: Expr, width: usize) -> Expr {
        let bits = self.bits(x);
        let magnitude_mask = self.u32s(0x7fff_ffff, width);
        let magnitude = self.binary(BinaryOperator::And, bits, magnitude_mask);
        let infinity = self.u32s(0x7f80_0000, width);
        self.eq(magnitude, infinity)
    }

    /// `x` is NaN or ±infinity, from its bits: exponent all ones.
    pub fn is_non_finite(&mut self, x: Expr, width: usize) -> Expr {
        let bits = self.bits(x);
        let exponent_mask = self.u32s(0x7f80_0000, width);
        let exponent = self.binary(BinaryOperator::And, bits, exponent_mask);
        self.eq(exponent, exponent_mask)
    }

    /// The sign bit of `x` is set (true for `-0.0`).
    pub fn sign_bit(&mut self, x: Expr, width: usize) -> Expr {
        let bits = self.bits(x);
        let largest_positive = self.u32s(0x7fff_ffff, width);
        self.gt(bits, largest_positive)
    }

    /// Float `sign`, with `sign(0) = sign(NaN) = 0`.
    pub fn sign_float(&mut self, x: Expr, width: usize) -> Expr {
        let zero = self.f32s(0.0, width);
        let one = self.f32s(1.0, width);
        let minus_one = self.f32s(-1.0, width);
        let negative = self.lt(x, zero);
        let positive = self.gt(x, zero);
        let negative_or_zero = self.select(negative, minus_one, zero);
        self.select(positive, one, negative_or_zero)
    }

    /// Int `sign`.
    pub fn sign_int(&mut self, x: Expr) -> Expr {
        let zero = self.i32(0);
        let one = self.i32(1);
        let minus_one = self.i32(-1);
        let negative = self.lt(x, zero);
        let positive = self.gt(x, zero);
        let negative_or_zero = self.select(negative, minus_one, zero);
        self.select(positive, one, negative_or_zero)
    }

    /// Int `abs`, wrapping at `i32::MIN` like Rust's `wrapping_abs`.
    pub fn abs_int(&mut self, x: Expr) -> Expr {
        let zero = self.i32(0);
        let negative = self.lt(x, zero);
        let negated = self.neg(x);
        self.select(negative, negated, x)
    }

    /// `round` half away from zero:
    /// `t = trunc(x); abs(x - t) >= 0.5 ? t + sign(x) : t`.
    pub fn round_half_away(&mut self, x: Expr, width: usize) -> Expr {
        let truncated = self.math1(MathFunction::Trunc, x);
        let fraction = self.sub(x, truncated);
        let distance = self.math1(MathFunction::Abs, fraction);
        let half = self.f32s(0.5, width);
        let round_outward = self.ge(distance, half);
        let sign = self.sign_float(x, width);
        let outward = self.add(truncated, sign);
        self.select(round_outward, outward, truncated)
    }

    /// `fract(x) = x - floor(x)`.
    pub fn fract(&mut self, x: Expr) -> Expr {
        let floor = self.math1(MathFunction::Floor, x);
        self.sub(x, floor)
    }

    /// Float `%`: `x - y * floor(x / y)`.
    pub fn float_mod(&mut self, x: Expr, y: Expr) -> Expr {
        let quotient = self.div(x, y);
        let floor = self.math1(MathFunction::Floor, quotient);
        let scaled = self.mul(y, floor);
        self.sub(x, scaled)
    }

    /// The divisor WGSL may divide by: 1 where the language's result is
    /// defined by special rules (`b == 0`, or `i32::MIN / -1`, which WGSL
    /// leaves to the target). Returns `(safe divisor, b == 0)`.
    fn safe_divisor(&mut self, a: Expr, b: Expr) -> (Expr, Expr) {
        let zero = self.i32(0);
        let one = self.i32(1);
        let minus_one = self.i32(-1);
        let min = self.i32(i32::MIN);
        let by_zero = self.eq(b, zero);
        let a_is_min = self.eq(a, min);
        let b_is_minus_one = self.eq(b, minus_one);
        let overflows = self.and(a_is_min, b_is_minus_one, 1);
        let special = self.or(by_zero, overflows, 1);
        let safe = self.select(special, one, b);
        (safe, by_zero)
    }

    /// Whether a truncated remainder needs a floored correction: non-zero and
    /// of the opposite sign to the divisor.
    fn needs_floor_correction(&mut self, remainder: Expr, divisor: Expr) -> Expr {
        let zero = self.i32(0);
        let inexact = self.ne(remainder, zero);
        let remainder_negative = self.lt(remainder, zero);
        let divisor_negative = self.lt(divisor, zero);
        let signs_differ = self.ne(remainder_negative, divisor_negative);
        self.and(inexact, signs_differ, 1)
    }

    /// Floored int `/` (`numeric::int_div`): by zero 0, `MIN / -1` wraps.
    pub fn int_div(&mut self, a: Expr, b: Expr) -> Expr {
        let (safe, by_zero) = self.safe_divisor(a, b);
        // With `safe`, `a / safe` is exactly Rust's `wrapping_div`, also for
        // `MIN / -1` (then `safe == 1`, quotient MIN, remainder 0).
        let quotient = self.div(a, safe);
        let remainder = self.binary(BinaryOperator::Modulo, a, safe);
        let correct = self.needs_floor_correction(remainder, safe);
        let one = self.i32(1);
        let stepped_down = self.sub(quotient, one);
        let floored = self.select(correct, stepped_down, quotient);
        let zero = self.i32(0);
        self.select(by_zero, zero, floored)
    }

    /// Floored int `%` (`numeric::int_mod`): result has the divisor's sign; by zero 0.
    pub fn int_mod(&mut self, a: Expr, b: Expr) -> Expr {
        let (safe, by_zero) = self.safe_divisor(a, b);
        let remainder = self.binary(BinaryOperator::Modulo, a, safe);
        let correct = self.needs_floor_correction(remainder, safe);
        let shifted = self.add(remainder, safe);
        let floored = self.select(correct, shifted, remainder);
        let zero = self.i32(0);
        self.select(by_zero, zero, floored)
    }

    /// `int(x)` of a scalar float: toward zero, saturating, NaN → 0 (Rust `as`).
    pub fn float_to_int(&mut self, x: Expr) -> Expr {
        let low = self.f32(-TWO_POW_31);
        let high = self.f32(LARGEST_F32_BELOW_2_POW_31);
        let zero = self.f32(0.0);
        let below = self.lt(x, low);
        let low_clamped = self.select(below, low, x);
        let above = self.gt(low_clamped, high);
        let clamped = self.select(above, high, low_clamped);
        let nan = self.is_nan(x, 1);
        let in_range = self.select(nan, zero, clamped);
        let converted = self.convert(in_range, ScalarKind::Sint);
        // 2^31 and above saturate to i32::MAX, which no f32 reaches exactly.
        let two_pow_31 = self.f32(TWO_POW_31);
        let saturates = self.ge(x, two_pow_31);
        let max = self.i32(i32::MAX);
        self.select(saturates, max, converted)
    }

    /// `numeric::lattice_coord` of an already floored `f`: `i32(f)` inside
    /// [−2³¹, 2³¹), −2³¹ outside and for NaN (converted only when in range,
    /// since Vulkan leaves out-of-range conversions undefined).
    pub fn lattice_coord(&mut self, f: Expr) -> Expr {
        let low = self.f32(-TWO_POW_31);
        let high = self.f32(TWO_POW_31);
        let above_low = self.ge(f, low);
        let below_high = self.lt(f, high);
        let in_range = self.and(above_low, below_high, 1);
        let zero = self.f32(0.0);
        let safe = self.select(in_range, f, zero);
        let converted = self.convert(safe, ScalarKind::Sint);
        let outside = self.i32(i32::MIN);
        self.select(in_range, converted, outside)
    }

    /// `float(b)` / `int(b)` of a bool.
    pub fn bool_to_float(&mut self, b: Expr) -> Expr {
        let one = self.f32(1.0);
        let zero = self.f32(0.0);
        self.select(b, one, zero)
    }

    pub fn bool_to_int(&mut self, b: Expr) -> Expr {
        let one = self.i32(1);
        let zero = self.i32(0);
        self.select(b, one, zero)
    }

    /// C99 `pow` (Rust `powf`): `pow(x, 0) = pow(1, y) = 1`, a negative base
    /// with an integer exponent is signed, with a non-integer one NaN,
    /// `pow(±0, y > 0) = ±0` and `pow(±0, y < 0) = ±inf` (the sign only for
    /// an odd integer y), `pow(-inf, y)` likewise with ∞ and 0 swapped,
    /// `pow(-1, ±inf) = 1`.
    pub fn pow(&mut self, x: Expr, y: Expr, width: usize) -> Expr {
        let zero = self.f32s(0.0, width);
        let one = self.f32s(1.0, width);
        let half = self.f32s(0.5, width);
        let two = self.f32s(2.0, width);
        let base = self.math1(MathFunction::Abs, x);
        let magnitude = self.math2(MathFunction::Pow, base, y);
        // Exponent parity, exact for every float: floor(y) == y, y mod 2 == 1.
        let floor_y = self.math1(MathFunction::Floor, y);
        let integral = self.eq(floor_y, y);
        let half_y = self.mul(y, half);
        let floor_half_y = self.math1(MathFunction::Floor, half_y);
        let even_part = self.mul(two, floor_half_y);
        let parity = self.sub(y, even_part);
        let odd = self.eq(parity, one);
        let negated = self.neg(magnitude);
        let signed = self.select(odd, negated, magnitude);
        let nan = self.f32s(f32::NAN, width);
        let negative_base = self.select(integral, signed, nan);
        let x_negative = self.lt(x, zero);
        let general = self.select(x_negative, negative_base, magnitude);
        // A zero base: 0 for y > 0, inf for y < 0 (y == 0 is handled below),
        // negated for -0 and an odd integer y (pow(-0, -1) = -inf).
        let infinity = self.f32s(f32::INFINITY, width);
        let y_positive = self.gt(y, zero);
        let x_sign = self.sign_bit(x, width);
        let odd_negative_base = self.and(odd, x_sign, width);
        let zero_magnitude = self.select(y_positive, zero, infinity);
        let zero_negated = self.neg(zero_magnitude);
        let zero_base = self.select(odd_negative_base, zero_negated, zero_magnitude);
        let x_zero = self.eq(x, zero);
        let zero_or_general = self.select(x_zero, zero_base, general);
        // A -inf base: inf for y > 0, 0 for y < 0, negated for an odd
        // integer y, whatever y's fraction (pow(-inf, 0.5) = inf, not NaN).
        let inf_magnitude = self.select(y_positive, infinity, zero);
        let inf_negated = self.neg(inf_magnitude);
        let minus_infinity_base = self.select(odd, inf_negated, inf_magnitude);
        let x_infinite = self.is_infinite(x, width);
        let x_minus_infinity = self.and(x_infinite, x_sign, width);
        let zero_or_general = self.select(x_minus_infinity, minus_infinity_base, zero_or_general);
        // Targets' pow need not propagate NaN (lavapipe's pow(NaN, 1) is 0).
        let x_nan = self.is_nan(x, width);
        let y_nan = self.is_nan(y, width);
        let any_nan = self.or(x_nan, y_nan, width);
        let finite_cases = self.select(any_nan, nan, zero_or_general);
        let y_zero = self.eq(y, zero);
        let x_one = self.eq(x, one);
        let unit_base = self.eq(base, one);
        let y_infinite = self.is_infinite(y, width);
        let unit_to_infinity = self.and(unit_base, y_infinite, width);
        let trivially_one = self.or(y_zero, x_one, width);
        let is_one = self.or(trivially_one, unit_to_infinity, width);
        self.select(is_one, one, finite_cases)
    }

    /// `inversesqrt(x) = 1 / sqrt(x)` (WGSL's `inverseSqrt` is approximate).
    pub fn inverse_sqrt(&mut self, x: Expr, width: usize) -> Expr {
        let one = self.f32s(1.0, width);
        let root = self.math1(MathFunction::Sqrt, x);
        self.div(one, root)
    }

    /// `dot(a, b) = ((a0*b0 + a1*b1) + a2*b2) + a3*b3` (a product for scalars).
    pub fn dot(&mut self, a: Expr, b: Expr, width: usize) -> Expr {
        if width <= 1 {
            return self.mul(a, b);
        }
        let mut sum = None;
        for component in 0..width as u32 {
            let a_k = self.index(a, component);
            let b_k = self.index(b, component);
            let product = self.mul(a_k, b_k);
            sum = Some(match sum {
                Some(partial) => self.add(partial, product),
                None => product,
            });
        }
        sum.unwrap_or(a)
    }

    /// `length(v) = sqrt(dot(v, v))`; `length(x) = abs(x)` for a float.
    pub fn length(&mut self, v: Expr, width: usize) -> Expr {
        if width <= 1 {
            return self.math1(MathFunction::Abs, v);
        }
        let square = self.dot(v, v, width);
        self.math1(MathFunction::Sqrt, square)
    }

    /// `normalize(v) = len > 0 ? v / len : 0`; `sign(x)` for a float.
    pub fn normalize(&mut self, v: Expr, width: usize) -> Expr {
        if width <= 1 {
            return self.sign_float(v, 1);
        }
        let length = self.length(v, width);
        let zero = self.f32(0.0);
        let positive = self.gt(length, zero);
        let lengths = self.splat(length, width);
        let scaled = self.div(v, lengths);
        let zeros = self.f32s(0.0, width);
        self.select(positive, scaled, zeros)
    }

    /// `cross(a, b)`, component k as `a[k+1]*b[k+2] - a[k+2]*b[k+1]`.
    pub fn cross(&mut self, a: Expr, b: Expr) -> Result<Expr, WgslError> {
        let a_yzx = self.swizzle(a, &[1, 2, 0])?;
        let b_zxy = self.swizzle(b, &[2, 0, 1])?;
        let a_zxy = self.swizzle(a, &[2, 0, 1])?;
        let b_yzx = self.swizzle(b, &[1, 2, 0])?;
        let left = self.mul(a_yzx, b_zxy);
        let right = self.mul(a_zxy, b_yzx);
        Ok(self.sub(left, right))
    }

    /// `radians(x) = x * (PI / 180)`, the factor rounded once to f32 (as the
    /// interpreter does).
    pub fn radians(&mut self, x: Expr, width: usize) -> Expr {
        let factor = self.f32s((std::f64::consts::PI / 180.0) as f32, width);
        self.mul(x, factor)
    }

    /// `degrees(x) = x * (180 / PI)`, the factor rounded once to f32.
    pub fn degrees(&mut self, x: Expr, width: usize) -> Expr {
        let factor = self.f32s((180.0 / std::f64::consts::PI) as f32, width);
        self.mul(x, factor)
    }

    /// `hash`/`hash2`/`hash3` of a point with `width` coordinates:
    /// `numeric::hash_point`, the linear state inline and the output
    /// permutation through the `hash_permute` helper function.
    pub fn hash(
        &mut self,
        point: Expr,
        width: usize,
        channels: usize,
        hash_permute: naga::Handle<naga::Function>,
    ) -> Result<Expr, WgslError> {
        let mut linear = None;
        for (k, &axis) in numeric::HASH_AXES.iter().enumerate().take(width) {
            let coordinate = if width == 1 {
                point
            } else {
                self.index(point, k as u32)
            };
            let floor = self.math1(MathFunction::Floor, coordinate);
            let cell = self.lattice_coord(floor);
            let cell = self.bitcast(cell, ScalarKind::Uint);
            let multiplier = self.u32(axis);
            let term = self.mul(cell, multiplier);
            linear = Some(match linear {
                None => term,
                Some(sum) => self.add(sum, term),
            });
        }
        let mut values = Vec::with_capacity(channels);
        for channel in 0..channels {
            let seed = self.u32(numeric::hash_seed(width, channel));
            let state = match linear {
                Some(sum) => self.add(sum, seed),
                None => seed,
            };
            let state =
                self.call(hash_permute, vec![state], true)
                    .ok_or_else(|| WgslError::Internal {
                        message: "hash_permute call without a result".into(),
                    })?;
            let eight = self.u32(8);
            let top_bits = self.binary(BinaryOperator::ShiftRight, state, eight);
            let as_float = self.convert(top_bits, ScalarKind::Float);
            let unit = self.f32(1.0 / 16_777_216.0);
            values.push(self.mul(as_float, unit));
        }
        match channels {
            1 => values.pop().ok_or_else(|| WgslError::Internal {
                message: "hash without a channel".into(),
            }),
            2 => Ok(self.compose(self.types.vec2, values)),
            3 => Ok(self.compose(self.types.vec3, values)),
            _ => Err(WgslError::Internal {
                message: format!("hash with {channels} channels"),
            }),
        }
    }
}
