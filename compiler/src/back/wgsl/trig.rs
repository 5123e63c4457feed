//! Trigonometry from polynomials instead of the targets' builtins.
//!
//! WGSL only promises `sin`/`cos` to 2^-11 absolute on [-π, π] and
//! `atan`/`atan2`/`asin`/`acos` to 4096 ulp; real drivers come close to that
//! (lavapipe's `atan2` is off by 1e-5 relative), outside SPEC's 1e-5/1e-6
//! tolerance. These are the classic single-precision Cephes kernels:
//! Cody–Waite reduction by π/2 (exact for |x| below about 10^6, as π/2 is
//! split into pieces of at most 4 significant bits) and short minimax
//! polynomials, evaluated with selects so vectors work componentwise.
//! Special values follow C: NaN in, NaN out; `sin(±inf)` is NaN.

use std::f32::consts::{FRAC_2_PI, FRAC_PI_2, FRAC_PI_4, PI};

use naga::MathFunction;

use super::builder::{Expr, FnBuilder};

/// π/2 as a sum of f32s: five of at most 4 significant bits, then the rest.
const PIO2_PIECES: [f32; 6] = [
    1.5,
    0.070_312_5,
    4.577_636_7e-4,
    2.479_553_2e-5,
    1.192_092_9e-6,
    7.549_79e-8,
];
const SIN_COEFFS: [f32; 3] = [-1.951_529_6e-4, 8.332_161e-3, -1.666_665_5e-1];
const COS_COEFFS: [f32; 3] = [2.443_315_7e-5, -1.388_731_6e-3, 4.166_664_6e-2];
const ATAN_COEFFS: [f32; 4] = [8.053_745e-2, -1.387_768_5e-1, 1.997_771_1e-1, -3.333_295e-1];
const ASIN_COEFFS: [f32; 5] = [
    4.216_32e-2,
    2.418_131e-2,
    4.547_002_6e-2,
    7.495_300_3e-2,
    1.666_675_2e-1,
];
/// tan(3π/8) and tan(π/8): atan's reduction thresholds.
const TAN_3PI_8: f32 = 2.414_213_5;
const TAN_PI_8: f32 = 0.414_213_57;

/// `sin` and `cos` of the reduced argument and the quadrant `k mod 4`.
struct Reduced {
    sin: Expr,
    cos: Expr,
    quadrant: Expr,
}

impl FnBuilder<'_> {
    /// `((c0*z + c1)*z + c2)…` by Horner's rule.
    pub(super) fn horner(&mut self, z: Expr, coeffs: &[f32], width: usize) -> Expr {
        // An empty coefficient list is the zero polynomial.
        let (&leading, rest) = coeffs.split_first().unwrap_or((&0.0, &[]));
        let mut acc = self.f32s(leading, width);
        for &c in rest {
            let scaled = self.mul(acc, z);
            let coeff = self.f32s(c, width);
            acc = self.add(scaled, coeff);
        }
        acc
    }

    /// `y` with the sign bit of `x` (`copysign(|y|, x)` for non-negative `y`).
    fn with_sign_of(&mut self, y: Expr, x: Expr, width: usize) -> Expr {
        let negative = self.sign_bit(x, width);
        let negated = self.neg(y);
        self.select(negative, negated, y)
    }

    pub(super) fn nan_if(&mut self, condition: Expr, value: Expr, width: usize) -> Expr {
        let nan = self.f32s(f32::NAN, width);
        self.select(condition, nan, value)
    }

    fn reduce(&mut self, x: Expr, width: usize) -> Reduced {
        let two_over_pi = self.f32s(FRAC_2_PI, width);
        let half = self.f32s(0.5, width);
        let scaled = self.mul(x, two_over_pi);
        let shifted = self.add(scaled, half);
        let k = self.math1(MathFunction::Floor, shifted);
        let mut r = x;
        for piece in PIO2_PIECES {
            let piece = self.f32s(piece, width);
            let multiple = self.mul(k, piece);
            r = self.sub(r, multiple);
        }
        let z = self.mul(r, r);
        // sin(r) = r + r*z*P(z), cos(r) = 1 - z/2 + z*z*Q(z).
        let p = self.horner(z, &SIN_COEFFS, width);
        let rz = self.mul(r, z);
        let odd = self.mul(rz, p);
        let sin = self.add(r, odd);
        let q = self.horner(z, &COS_COEFFS, width);
        let zz = self.mul(z, z);
        let even = self.mul(zz, q);
        let half_z = self.mul(half, z);
        let one = self.f32s(1.0, width);
        let one_minus = self.sub(one, half_z);
        let cos = self.add(one_minus, even);
        // k mod 4, exact in f32 for every k that matters.
        let quarter = self.f32s(0.25, width);
        let four = self.f32s(4.0, width);
        let k_quarter = self.mul(k, quarter);
        let whole = self.math1(MathFunction::Floor, k_quarter);
        let multiple = self.mul(four, whole);
        let quadrant = self.sub(k, multiple);
        Reduced { sin, cos, quadrant }
    }

    /// `[v0, v1, v2, v3][quadrant]`; `v0` for a NaN quadrant.
    fn by_quadrant(&mut self, quadrant: Expr, values: [Expr; 4], width: usize) -> Expr {
        let mut result = values[0];
        for (q, &value) in values.iter().enumerate().skip(1) {
            let q = self.f32s(q as f32, width);
            let here = self.eq(quadrant, q);
            result = self.select(here, value, result);
        }
        result
    }

    pub fn sin(&mut self, x: Expr, width: usize) -> Expr {
        let Reduced { sin, cos, quadrant } = self.reduce(x, width);
        let minus_sin = self.neg(sin);
        let minus_cos = self.neg(cos);
        self.by_quadrant(quadrant, [sin, cos, minus_sin, minus_cos], width)
    }

    pub fn cos(&mut self, x: Expr, width: usize) -> Expr {
        let Reduced { sin, cos, quadrant } = self.reduce(x, width);
        let minus_sin = self.neg(sin);
        let minus_cos = self.neg(cos);
        // cos is NaN for a NaN or infinite x as well: the reduction gives NaN.
        self.by_quadrant(quadrant, [cos, minus_sin, minus_cos, sin], width)
    }

    pub fn tan(&mut self, x: Expr, width: usize) -> Expr {
        let Reduced { sin, cos, quadrant } = self.reduce(x, width);
        let even = self.div(sin, cos);
        let ratio = self.div(cos, sin);
        let odd = self.neg(ratio);
        self.by_quadrant(quadrant, [even, odd, even, odd], width)
    }

    /// `atan(a)` for `a >= 0` (NaN stays NaN, `+inf` gives π/2).
    fn atan_nonnegative(&mut self, a: Expr, width: usize) -> Expr {
        let high = self.f32s(TAN_3PI_8, width);
        let mid = self.f32s(TAN_PI_8, width);
        let one = self.f32s(1.0, width);
        let zero = self.f32s(0.0, width);
        let is_high = self.gt(a, high);
        let is_mid = self.gt(a, mid);
        let minus_one = self.f32s(-1.0, width);
        let reciprocal = self.div(minus_one, a);
        let below = self.sub(a, one);
        let above = self.add(a, one);
        let shifted = self.div(below, above);
        let mid_t = self.select(is_mid, shifted, a);
        let t = self.select(is_high, reciprocal, mid_t);
        let quarter = self.f32s(FRAC_PI_4, width);
        let half = self.f32s(FRAC_PI_2, width);
        let mid_base = self.select(is_mid, quarter, zero);
        let base = self.select(is_high, half, mid_base);
        let z = self.mul(t, t);
        let p = self.horner(z, &ATAN_COEFFS, width);
        let pz = self.mul(p, z);
        let pzt = self.mul(pz, t);
        let series = self.add(pzt, t);
        self.add(base, series)
    }

    pub fn atan(&mut self, x: Expr, width: usize) -> Expr {
        let a = self.math1(MathFunction::Abs, x);
        let angle = self.atan_nonnegative(a, width);
        self.with_sign_of(angle, x, width)
    }

    /// C `atan2(y, x)`, including signed zeros and infinities.
    pub fn atan2(&mut self, y: Expr, x: Expr, width: usize) -> Expr {
        let zero = self.f32s(0.0, width);
        let ratio = self.div(y, x);
        let base = self.atan(ratio, width);
        // Left half-plane: shift by π towards y's side.
        let pi = self.f32s(PI, width);
        let signed_pi = self.with_sign_of(pi, y, width);
        let shifted = self.add(base, signed_pi);
        let x_negative = self.lt(x, zero);
        let general = self.select(x_negative, shifted, base);
        // x = ±0, y ≠ 0: ±π/2 by y's sign (y/x would lose x's sign of zero).
        let half_pi = self.f32s(FRAC_PI_2, width);
        let vertical = self.with_sign_of(half_pi, y, width);
        let x_zero = self.eq(x, zero);
        let on_axis = self.select(x_zero, vertical, general);
        // Both zero: ±0 for x = +0, ±π for x = -0.
        let y_zero = self.eq(y, zero);
        let both_zero = self.and(x_zero, y_zero, width);
        let x_sign = self.sign_bit(x, width);
        let at_origin = self.select(x_sign, signed_pi, y);
        let finite = self.select(both_zero, at_origin, on_axis);
        // Both infinite: ±π/4 or ±3π/4.
        let x_infinite = self.is_infinite(x, width);
        let y_infinite = self.is_infinite(y, width);
        let both_infinite = self.and(x_infinite, y_infinite, width);
        let quarter = self.f32s(FRAC_PI_4, width);
        let three_quarters = self.f32s(3.0 * FRAC_PI_4, width);
        let corner = self.select(x_negative, three_quarters, quarter);
        let signed_corner = self.with_sign_of(corner, y, width);
        let result = self.select(both_infinite, signed_corner, finite);
        let x_nan = self.is_nan(x, width);
        let y_nan = self.is_nan(y, width);
        let any_nan = self.or(x_nan, y_nan, width);
        self.nan_if(any_nan, result, width)
    }

    /// `asin` of `a` in [0, 1] as `(value, flag)` parts: for `a > 0.5` it
    /// works on `sqrt((1 - a) / 2)` and returns `π/2 - 2p`.
    fn asin_nonnegative(&mut self, a: Expr, width: usize) -> Expr {
        let half = self.f32s(0.5, width);
        let one = self.f32s(1.0, width);
        let large = self.gt(a, half);
        let complement = self.sub(one, a);
        let half_complement = self.mul(half, complement);
        let root = self.math1(MathFunction::Sqrt, half_complement);
        let square = self.mul(a, a);
        let z = self.select(large, half_complement, square);
        let t = self.select(large, root, a);
        let p = self.horner(z, &ASIN_COEFFS, width);
        let pz = self.mul(p, z);
        let pzt = self.mul(pz, t);
        let small_result = self.add(pzt, t);
        let doubled = self.add(small_result, small_result);
        let half_pi = self.f32s(FRAC_PI_2, width);
        let large_result = self.sub(half_pi, doubled);
        self.select(large, large_result, small_result)
    }

    pub fn asin(&mut self, x: Expr, width: usize) -> Expr {
        let a = self.math1(MathFunction::Abs, x);
        let angle = self.asin_nonnegative(a, width);
        let signed = self.with_sign_of(angle, x, width);
        let one = self.f32s(1.0, width);
        let outside = self.gt(a, one);
        let nan = self.is_nan(x, width);
        let undefined = self.or(outside, nan, width);
        self.nan_if(undefined, signed, width)
    }

    /// `acos(x)`: `2 asin(sqrt((1 - x)/2))` for `x > 0.5`,
    /// `π - 2 asin(sqrt((1 + x)/2))` for `x < -0.5`, else `π/2 - asin(x)`.
    pub fn acos(&mut self, x: Expr, width: usize) -> Expr {
        let half = self.f32s(0.5, width);
        let minus_half = self.f32s(-0.5, width);
        let one = self.f32s(1.0, width);
        let a = self.math1(MathFunction::Abs, x);
        let complement = self.sub(one, a);
        let half_complement = self.mul(half, complement);
        let root = self.math1(MathFunction::Sqrt, half_complement);
        let root_angle = self.asin_nonnegative(root, width);
        let twice = self.add(root_angle, root_angle);
        let pi = self.f32s(PI, width);
        let from_below = self.sub(pi, twice);
        let middle_angle = self.asin(x, width);
        let half_pi = self.f32s(FRAC_PI_2, width);
        let middle = self.sub(half_pi, middle_angle);
        let above = self.gt(x, half);
        let below = self.lt(x, minus_half);
        let outer = self.select(above, twice, middle);
        let result = self.select(below, from_below, outer);
        let outside = self.gt(a, one);
        let nan = self.is_nan(x, width);
        let undefined = self.or(outside, nan, width);
        self.nan_if(undefined, result, width)
    }
}
