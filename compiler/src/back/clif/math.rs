//! Inline vector transcendentals on `f32x4` (no libcalls, no per-lane code).
//!
//! Two flavours ([`super::Features::fast_math`]):
//! - *precise* (the default): `sin cos tan exp exp2 log log2 pow` are computed
//!   in `f64x2` halves and rounded once to f32, so they are correctly
//!   rounded in all but a vanishing fraction of cases, as glibc's versions
//!   are: noise gradients are `(cos a, sin a)`, and domain-warped noise or
//!   sums with cancellation amplify a last-ulp difference from the
//!   interpreter's libm.
//! - *fast* (the renderer's): `sin` and `cos` reduce by an f32 Cody–Waite
//!   step in three FMAs for |x| ≤ 131072 (a cold branch takes the exact f64
//!   reduction beyond, and every group without FMA), then Cephes' f32
//!   minimax polynomials; `exp` is the f32 kernel `sinh`/`cosh`/`tanh` use.
//!   `tan exp2 log log2 pow` stay precise.
//!
//! In both, `sin` and `cos` of one operand share one reduction; `tan` is
//! the f64 quotient of the precise `sin` and `cos` in both flavours, so it
//! inherits their exact reduction; the
//! rest (`asin acos atan atan2 sinh cosh tanh`) are the classic Cephes
//! single-precision kernels (Moshier; coefficients are Cephes' published
//! values in their shortest f32 form): Cody–Waite range reduction and a
//! short minimax polynomial. Lanes are combined by masks; the only
//! branches are the fast reduction's uniform test and order anchors
//! ([`Emit::order_anchor`]), which never choose between code. Special values (±0, ±inf, NaN,
//! out-of-domain) follow C / Rust `f32` semantics, checked lane by lane with
//! compare + select.
//!
//! Accuracy (measured against f64 by `runtime/tests/jit_accuracy.rs`): the
//! f64-based functions (`tan` included) ≤ 0.5 ulp; fast `exp` ≤ 1 ulp;
//! fast `sin cos` ≤ 1.6 ulp for |x| < 2³². Beyond 2³² (where an f32 is a
//! multiple of 512) the f64 reduction is no longer exact, so `sin`, `cos`
//! and `tan` of such arguments are those of x clamped to ±2³²: finite and
//! in range, but not libm's values. Exact reduction there (Payne–Hanek)
//! would need a table of 2/π bits per exponent; a libm call on a cold path
//! was tried and made ripples 10% slower (every vector register is
//! caller-saved, which the register allocator pays for everywhere). The
//! Cephes ones are ≤ 2.5 ulp (`atan2` ≤ 3.1).

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{InstBuilder, Value, types};

use super::emit::{Emit, F32X4, F64X2, I32X4};

const FRAC_2_PI: f32 = std::f32::consts::FRAC_2_PI;
const FRAC_PI_2: f32 = std::f32::consts::FRAC_PI_2;
const FRAC_PI_4: f32 = std::f32::consts::FRAC_PI_4;
const PI: f32 = std::f32::consts::PI;
const LOG2_E: f32 = std::f32::consts::LOG2_E;
const SQRT_2: f32 = std::f32::consts::SQRT_2;

/// ln 2 split for the exp reduction: the high part, 0.693359375 exactly, has
/// 9 bits so `k·hi` is exact for the |k| ≤ 150 that matter.
const LN2_HI: f32 = f32::from_bits(0x3f31_8000);
const LN2_LO: f32 = -2.1219444e-4;

/// 2^r on [-½, ½] in f64, highest degree first: a degree-8 Chebyshev fit,
/// relative error 8e-13.
const EXP2_COEFFS_WIDE: [f64; 9] = [
    1.3255224878668817e-6,
    1.5310079402249296e-5,
    1.5403455852453838e-4,
    0.0013333450568000645,
    0.009618129159402558,
    0.05550410941205933,
    0.2402265069581299,
    0.6931471805459335,
    1.0,
];

/// π/2 in f64 pieces of 20 significant bits (so `n·piece` is exact for
/// |n| < 2^33) and a full-precision tail.
const PIO2_PIECES_WIDE: [u64; 3] = [
    0x3ff9_21fa_0000_0000,
    0x3eb5_4442_0000_0000,
    0x3d6a_308d_3131_98a3,
];

/// `sin` and `cos` reduce by these f32 pieces of π/2 (π/2 - sum ≈ 1e-23)
/// with fused multiply-adds up to [`TRIG_FAST_LIMIT`].
/// All three are positive (A is π/2 rounded down, B truncated), so for
/// x = ±0 every fused step adds a -0 and the sign of zero survives.
const PIO2_FMA: [u32; 3] = [0x3fc9_0fda, 0x33a2_2168, 0x27c2_34c5];

/// Above this |x| (and for every group without FMA) `sin`/`cos` reduce in
/// f64; below, `k < 2^17` keeps the f32 reduction's error under 1e-17.
pub(super) const TRIG_FAST_LIMIT: f32 = 131_072.0;

/// (sin(r)/r - 1)/z and (cos(r) - 1 + z/2)/z², z = r², on |r| ≤ π/4: Cephes'
/// `sinf`/`cosf` minimax coefficients (Moshier), highest degree first.
const SIN_COEFFS: [f32; 3] = [-1.9515296e-4, 8.332161e-3, -1.6666655e-1];
const COS_COEFFS: [f32; 3] = [2.4433157e-5, -1.3887316e-3, 4.1666646e-2];

/// (sin(r)/r - 1)/z, z = r², as Taylor coefficients (highest degree first):
/// on |r| ≤ π/4 the first omitted term is below 1e-15 relative.
const SIN_TAYLOR: [f64; 7] = [
    -1.0 / 1_307_674_368_000.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 39_916_800.0,
    1.0 / 362_880.0,
    -1.0 / 5_040.0,
    1.0 / 120.0,
    -1.0 / 6.0,
];

/// (cos(r) - 1)/z, z = r², as Taylor coefficients (highest degree first).
const COS_TAYLOR: [f64; 7] = [
    -1.0 / 87_178_291_200.0,
    1.0 / 479_001_600.0,
    -1.0 / 3_628_800.0,
    1.0 / 40_320.0,
    -1.0 / 720.0,
    1.0 / 24.0,
    -0.5,
];

/// sin(r) = r + r³·P(r²) on [-π/2, π/2] in f64: a Chebyshev fit of
/// (sin(√z)/√z - 1)/z on z ∈ [0, π²/4], relative error ≈ 2e-13 (a few
/// millionths of an f32 ulp, so rounding to f32 is almost always correct).
const SIN_COEFFS_WIDE: [f64; 6] = [
    1.550250902793809e-10,
    -2.5036745008428295e-8,
    2.755712317437327e-6,
    -1.984126870905615e-4,
    0.008333333330940365,
    -0.16666666666658467,
];
const ASIN_COEFFS: [f32; 5] = [0.0421632, 0.02418131, 0.045470025, 0.074953005, 0.16666752];
const ATAN_COEFFS: [f32; 4] = [0.08053745, -0.13877685, 0.19977711, -0.3333295];
const EXP_COEFFS: [f32; 6] = [
    1.9875691e-4,
    0.0013982,
    0.008333452,
    0.041665796,
    0.16666666,
    0.5,
];
const SINH_COEFFS: [f32; 3] = [2.0372191e-4, 0.008330284, 0.16666716];
const TANH_COEFFS: [f32; 5] = [
    -0.0057049887,
    0.02063909,
    -0.053739715,
    0.13331442,
    -0.3333328,
];

impl Emit<'_> {
    /// `y | sign(x)`: odd kernels `x + x·z·P` return +0 for x = -0; their
    /// result otherwise already has x's sign.
    fn keep_zero_sign(&mut self, y: Value, x: Value) -> Value {
        let sign = self.sign_of(x);
        self.b.ins().bor(y, sign)
    }

    /// `x = k·π/2 + r` for `sin`/`cos`: returns `r` (|r| ≤ π/4 plus
    /// rounding, as f32) and `k` as `i32x4` (only `k mod 4` is used).
    ///
    /// With FMA, lanes up to [`TRIG_FAST_LIMIT`] take three fused steps on
    /// the f32 pieces of π/2 ([`PIO2_FMA`]): the first is exact and each
    /// later one rounds once, so `r` is within about an ulp of the true
    /// reduced argument even next to a multiple of π/2. A group with a
    /// larger (or non-finite) lane branches to the f64 reduction, which is
    /// exact for |x| < 2^32; without FMA every group takes it, because the
    /// f32 products `k·piece` would round.
    ///
    /// `bounded` says the caller proved |x| ≤ [`TRIG_FAST_LIMIT`] for every
    /// non-NaN lane (see `range.rs`): then only the fused steps are
    /// emitted, about 40 instructions less to compile per call, behind an
    /// [`Emit::order_anchor`] in place of the range check (without one, fbm
    /// and the domain warp ran 20% slower).
    fn reduce_for_sin_cos(&mut self, x: Value, bounded: bool) -> (Value, Value) {
        if !self.features.fma {
            // Branch-free too, so anchored like the precise kernels (fbm
            // and the warp 1.3× faster without FMA, measured).
            self.order_anchor(x);
            return self.reduce_pio2_wide(x);
        }
        if bounded {
            self.order_anchor(x);
            return self.reduce_pio2_fused(x);
        }
        let ax = self.fabs(x);
        let small = self.fcmp_k(FloatCC::LessThanOrEqual, ax, TRIG_FAST_LIMIT);
        let all_small = self.b.ins().vall_true(small);
        if !self.take_optional_branch() {
            // The same choice for the whole vector, made by selects: both
            // reductions always run.
            let (r_fast, k_fast) = self.reduce_pio2_fused(x);
            let (r_wide, k_wide) = self.reduce_pio2_wide(x);
            let r = self.b.ins().select(all_small, r_fast, r_wide);
            let k = self.b.ins().select(all_small, k_fast, k_wide);
            return (r, k);
        }
        let fast = self.b.create_block();
        let wide = self.b.create_block();
        let merge = self.b.create_block();
        let r = self.b.append_block_param(merge, F32X4);
        let k = self.b.append_block_param(merge, I32X4);
        self.b.ins().brif(all_small, fast, &[], wide, &[]);
        self.b.seal_block(fast);
        self.b.seal_block(wide);
        self.b.set_cold_block(wide);

        self.b.switch_to_block(fast);
        let (r_fast, k_fast) = self.reduce_pio2_fused(x);
        self.b.ins().jump(merge, &[r_fast.into(), k_fast.into()]);

        self.b.switch_to_block(wide);
        let (r_wide, k_wide) = self.reduce_pio2_wide(x);
        self.b.ins().jump(merge, &[r_wide.into(), k_wide.into()]);

        self.b.seal_block(merge);
        self.b.switch_to_block(merge);
        (r, k)
    }

    /// The three fused Cody–Waite steps of [`Self::reduce_for_sin_cos`], for
    /// |x| ≤ [`TRIG_FAST_LIMIT`] (NaN lanes stay NaN).
    fn reduce_pio2_fused(&mut self, x: Value) -> (Value, Value) {
        let y = self.mul_k(x, FRAC_2_PI);
        let (kf, k) = self.round_magic(y);
        let mut r = x;
        for bits in PIO2_FMA {
            let minus_piece = self.fbits(bits ^ super::emit::SIGN_BIT);
            r = self.b.ins().fma(kf, minus_piece, r);
        }
        (r, k)
    }

    /// One `f64x2` half (lanes 0,1 or 2,3) of `x = n·π/2 + r`, exact for
    /// |x| < 2^32: returns `(r, t)` where the low bits of `t`'s lanes are `n`
    /// (`t = n + 1.5·2^52`).
    fn reduce_pio2_half(&mut self, x: Value, high: bool) -> (Value, Value) {
        let xd = self.promote_half(x, high);
        let two_over_pi = self.d(std::f64::consts::FRAC_2_PI);
        let y = self.b.ins().fmul(xd, two_over_pi);
        // 1.5·2^52 rounds to an integer n whose low bits are the mantissa's
        // low bits.
        let magic = self.d(6_755_399_441_055_744.0);
        let t = self.b.ins().fadd(y, magic);
        let n = self.b.ins().fsub(t, magic);
        let mut r = xd;
        for bits in PIO2_PIECES_WIDE {
            let piece = self.d(f64::from_bits(bits));
            let p = self.b.ins().fmul(n, piece);
            r = self.b.ins().fsub(r, p);
        }
        (r, t)
    }

    /// The f64 reduction behind [`Self::reduce_for_sin_cos`]: `x = n·π/2 + r`
    /// computed exactly in `f64x2` halves for |x| < 2^32 (π/2 in 20-bit
    /// pieces, so `n·piece` is exact) and `r` rounded once to f32. Larger
    /// arguments are clamped so `r` stays small; ±inf gives `r = NaN`.
    fn reduce_pio2_wide(&mut self, x: Value) -> (Value, Value) {
        let x_in = x;
        let x = self.clamp_keep_nan(x, -4_294_967_296.0, 4_294_967_296.0);
        let mut rs = [x; 2];
        let mut ts = [x; 2];
        for ((r_slot, t_slot), high) in rs.iter_mut().zip(ts.iter_mut()).zip([false, true]) {
            let (r, t) = self.reduce_pio2_half(x, high);
            *r_slot = r;
            *t_slot = t;
        }
        let r = self.demote_pair(rs[0], rs[1]);
        let inf = self.is_inf(x_in);
        let r = self.sel_k(inf, f32::NAN, r);
        // The low 32 bits of each i64 lane of t hold n mod 2^32.
        let lo = self.cast_lanes(types::I8X16, ts[0]);
        let hi = self.cast_lanes(types::I8X16, ts[1]);
        let mut mask = [0u8; 16];
        for (i, m) in mask.iter_mut().enumerate() {
            let lane = i / 4;
            *m = (lane * 8 + i % 4) as u8;
        }
        let imm = super::emit::shuffle_mask(&mut self.b, mask);
        let low_words = self.b.ins().shuffle(lo, hi, imm);
        let k = self.cast_lanes(I32X4, low_words);
        (r, k)
    }

    /// `(sin(x), cos(x))` sharing one range reduction: the form every
    /// builtin call and every derivative of one takes (noise gradients are
    /// `(cos a, sin a)`). Both minimax polynomials (Cephes `sinf`/`cosf`)
    /// run in f32 on |r| ≤ π/4; the quadrant `k mod 4` then swaps and signs
    /// them. Measured error ≤ 2 ulp (`runtime/tests/jit_accuracy.rs`).
    pub(super) fn sin_cos_pair_fast(&mut self, x: Value, bounded: bool) -> (Value, Value) {
        let (r, k) = self.reduce_for_sin_cos(x, bounded);
        let z = self.mul(r, r);
        let ps = self.poly(z, &SIN_COEFFS);
        let rz = self.mul(r, z);
        let s = self.madd(rz, ps, r);
        // r + r·z·P returns +0 for r = -0; sin keeps r's sign.
        let s = self.keep_zero_sign(s, r);
        let pc = self.poly(z, &COS_COEFFS);
        let zz = self.mul(z, z);
        let half_z = self.mul_k(z, 0.5);
        let one = self.f(1.0);
        let w = self.sub(one, half_z);
        let c = self.madd(zz, pc, w);
        // Quadrant k mod 4: odd swaps sin and cos; sin is negated in
        // quadrants 2, 3 and cos in 1, 2.
        let one_i = self.i(1);
        let low = self.and(k, one_i);
        let odd = self.icmp(IntCC::Equal, low, one_i);
        let sin_r = self.sel(odd, c, s);
        let cos_r = self.sel(odd, s, c);
        let sign = self.u(super::emit::SIGN_BIT);
        let sin_sign = self.ishl(k, 30);
        let sin_sign = self.and(sin_sign, sign);
        let k1 = self.b.ins().iadd(k, one_i);
        let cos_sign = self.ishl(k1, 30);
        let cos_sign = self.and(cos_sign, sign);
        let sin_sign = self.as_f(sin_sign);
        let cos_sign = self.as_f(cos_sign);
        let sin = self.b.ins().bxor(sin_r, sin_sign);
        let cos = self.b.ins().bxor(cos_r, cos_sign);
        (sin, cos)
    }

    /// Precise `sin(x)` (or `cos(x)`), computed in `f64x2` halves and rounded once
    /// to f32, so results are correctly rounded in all but a vanishing
    /// fraction of cases. Noise gradients are `(cos a, sin a)`, and
    /// domain-warped noise amplifies any ulp difference from the
    /// interpreter's libm far beyond the tolerance, so these two are worth
    /// the extra precision.
    ///
    /// sin: `x = m·π + r`, `sin(x) = (-1)^m sin(r)`; cos: `x = (2m+1)·π/2 + r`,
    /// `cos(x) = (-1)^(m+1) sin(r)`; |r| ≤ π/2. The reduction is exact for
    /// |x| < 2^32 (π/2 in 20-bit pieces).
    pub(super) fn sin_or_cos_precise(&mut self, x: Value, cos: bool) -> Value {
        self.order_anchor(x);
        // Beyond 2^32 the reduction is no longer exact; clamping keeps the
        // reduced argument small so results stay in [-1, 1] (NaN stays NaN,
        // infinities are patched to NaN at the end).
        let x_in = x;
        let x = self.clamp_keep_nan(x, -4_294_967_296.0, 4_294_967_296.0);
        let mut halves = [x; 2];
        for (slot, high) in halves.iter_mut().zip([false, true]) {
            let xd = self.promote_half(x, high);
            let inv_pi = self.d(std::f64::consts::FRAC_1_PI);
            let mut y = self.b.ins().fmul(xd, inv_pi);
            if cos {
                let h = self.d(0.5);
                y = self.b.ins().fsub(y, h);
            }
            // Round to an integer m by the 1.5·2^52 trick: the low mantissa
            // bit of `t` is then m's parity.
            let magic = self.d(6_755_399_441_055_744.0);
            let t = self.b.ins().fadd(y, magic);
            let m = self.b.ins().fsub(t, magic);
            let mut n = self.b.ins().fadd(m, m);
            if cos {
                let one = self.d(1.0);
                n = self.b.ins().fadd(n, one);
            }
            let mut r = xd;
            for bits in PIO2_PIECES_WIDE {
                let piece = self.d(f64::from_bits(bits));
                let p = self.b.ins().fmul(n, piece);
                r = self.b.ins().fsub(r, p);
            }
            let z = self.b.ins().fmul(r, r);
            let mut p = self.d(SIN_COEFFS_WIDE[0]);
            for &c in &SIN_COEFFS_WIDE[1..] {
                let c = self.d(c);
                p = self.madd(p, z, c);
            }
            // r·(1 + z·P) rather than r + r·z·P keeps the sign of r = -0.
            let one = self.d(1.0);
            let q = self.madd(z, p, one);
            let s = self.b.ins().fmul(r, q);
            // (-1)^m for sin, (-1)^(m+1) for cos: m's parity into the sign bit.
            let ti = self.cast_lanes(types::I64X2, t);
            let shift = self.scalar_i32(63);
            let mut sign = self.b.ins().ishl(ti, shift);
            if cos {
                let flip = self.splat_i64(i64::MIN);
                sign = self.b.ins().bxor(sign, flip);
            }
            let sign = self.cast_lanes(F64X2, sign);
            *slot = self.b.ins().bxor(s, sign);
        }
        let r = self.demote_pair(halves[0], halves[1]);
        let inf = self.is_inf(x_in);
        self.sel_k(inf, f32::NAN, r)
    }

    /// `(sin(x), cos(x))` sharing one range reduction, for arguments whose
    /// sine and cosine are both used (noise gradients `(cos a, sin a)`, and
    /// every derivative of a sine or cosine). Same precision as
    /// [`Self::sin_or_cos_precise`]: `x = n·π/2 + r` exactly for |x| < 2^32 (n fits
    /// 33 bits, so `n·piece` stays exact), |r| ≤ π/4, Taylor polynomials of
    /// sin and cos in f64 (truncation below 1e-15 relative), then the
    /// quadrant `n mod 4` picks and signs them.
    pub(super) fn sin_cos_pair_precise(&mut self, x: Value) -> (Value, Value) {
        let (sines, cosines) = self.sin_cos_halves_precise(x);
        let inf = self.is_inf(x);
        let sin = self.demote_pair(sines[0], sines[1]);
        let sin = self.sel_k(inf, f32::NAN, sin);
        let cos = self.demote_pair(cosines[0], cosines[1]);
        let cos = self.sel_k(inf, f32::NAN, cos);
        (sin, cos)
    }

    /// Precise `tan(x)`: the quotient of [`Self::sin_cos_halves_precise`]
    /// taken in f64 and rounded once, so it is correctly rounded in all but
    /// a vanishing fraction of cases (the quotient of the two rounded f32
    /// values was up to ~1.5 ulp off, which a modulo amplified past SPEC's
    /// tolerance in a differential run).
    pub(super) fn tan_precise(&mut self, x: Value) -> Value {
        let (sines, cosines) = self.sin_cos_halves_precise(x);
        let lo = self.b.ins().fdiv(sines[0], cosines[0]);
        let hi = self.b.ins().fdiv(sines[1], cosines[1]);
        let tan = self.demote_pair(lo, hi);
        let inf = self.is_inf(x);
        self.sel_k(inf, f32::NAN, tan)
    }

    /// The f64 halves (lanes 0–1, 2–3) of `(sin x, cos x)` for
    /// [`Self::sin_cos_pair_precise`] and [`Self::tan_precise`], before
    /// rounding (infinite lanes are the callers' to patch).
    fn sin_cos_halves_precise(&mut self, x: Value) -> ([Value; 2], [Value; 2]) {
        self.order_anchor(x);
        let x = self.clamp_keep_nan(x, -4_294_967_296.0, 4_294_967_296.0);
        let mut sines = [x; 2];
        let mut cosines = [x; 2];
        for ((sine, cosine), high) in sines.iter_mut().zip(cosines.iter_mut()).zip([false, true]) {
            let (r, t) = self.reduce_pio2_half(x, high);
            let z = self.b.ins().fmul(r, r);
            let mut ps = self.d(SIN_TAYLOR[0]);
            for &c in &SIN_TAYLOR[1..] {
                let c = self.d(c);
                ps = self.madd(ps, z, c);
            }
            let one = self.d(1.0);
            let qs = self.madd(z, ps, one);
            let s = self.b.ins().fmul(r, qs);
            let mut pc = self.d(COS_TAYLOR[0]);
            for &c in &COS_TAYLOR[1..] {
                let c = self.d(c);
                pc = self.madd(pc, z, c);
            }
            let c = self.madd(z, pc, one);
            // Quadrant n mod 4: odd swaps sin and cos; sin is negated in
            // quadrants 2, 3 and cos in 1, 2.
            let ti = self.cast_lanes(types::I64X2, t);
            let one_i = self.splat_i64(1);
            let low = self.b.ins().band(ti, one_i);
            let odd = self.b.ins().icmp(IntCC::Equal, low, one_i);
            let odd = self.cast_lanes(F64X2, odd);
            let sin_r = self.b.ins().bitselect(odd, c, s);
            let cos_r = self.b.ins().bitselect(odd, s, c);
            let sign = self.splat_i64(i64::MIN);
            let shift = self.scalar_i32(62);
            let sin_sign = self.b.ins().ishl(ti, shift);
            let sin_sign = self.b.ins().band(sin_sign, sign);
            let t1 = self.b.ins().iadd(ti, one_i);
            let cos_sign = self.b.ins().ishl(t1, shift);
            let cos_sign = self.b.ins().band(cos_sign, sign);
            let sin_sign = self.cast_lanes(F64X2, sin_sign);
            let cos_sign = self.cast_lanes(F64X2, cos_sign);
            *sine = self.b.ins().bxor(sin_r, sin_sign);
            *cosine = self.b.ins().bxor(cos_r, cos_sign);
        }
        (sines, cosines)
    }

    /// The shared asin kernel: for |x| ≤ 0.5 `asin(x)`; above, the half-angle
    /// form on `s = sqrt((1-|x|)/2)`. Returns `(y, big)` where `y = asin(xx)`
    /// of the chosen argument and `big` marks the half-angle lanes.
    fn asin_parts(&mut self, x: Value, small_arg: Value) -> (Value, Value) {
        let a = self.fabs(x);
        let big = self.fcmp_k(FloatCC::GreaterThan, a, 0.5);
        let one = self.f(1.0);
        let one_minus = self.sub(one, a);
        let z_big = self.mul_k(one_minus, 0.5);
        let s = self.b.ins().sqrt(z_big);
        let xx = self.sel(big, s, small_arg);
        let sq = self.mul(small_arg, small_arg);
        let z = self.sel(big, z_big, sq);
        let p = self.poly(z, &ASIN_COEFFS);
        let zx = self.mul(z, xx);
        let y = self.madd(zx, p, xx);
        (y, big)
    }

    pub(super) fn asin_inline(&mut self, x: Value) -> Value {
        let a = self.fabs(x);
        let (y, big) = self.asin_parts(x, a);
        let twice = self.add(y, y);
        let pio2 = self.f(FRAC_PI_2);
        let y_big = self.sub(pio2, twice);
        let r = self.sel(big, y_big, y);
        let sign = self.sign_of(x);
        self.b.ins().bor(r, sign)
    }

    pub(super) fn acos_inline(&mut self, x: Value) -> Value {
        let (y, big) = self.asin_parts(x, x);
        // |x| > 0.5: acos = 2·asin(s), mirrored for negative x.
        let twice = self.add(y, y);
        let pi = self.f(PI);
        let mirrored = self.sub(pi, twice);
        let neg = self.fcmp_k(FloatCC::LessThan, x, 0.0);
        let r_big = self.sel(neg, mirrored, twice);
        // |x| ≤ 0.5: acos = π/2 - asin(x).
        let pio2 = self.f(FRAC_PI_2);
        let r_small = self.sub(pio2, y);
        self.sel(big, r_big, r_small)
    }

    /// atan of `a ≥ 0` (or NaN).
    fn atan_nonneg(&mut self, a: Value) -> Value {
        let t1 = self.fcmp_k(FloatCC::GreaterThan, a, 2.414_213_6);
        let t2 = self.fcmp_k(FloatCC::GreaterThan, a, 0.414_213_57);
        let minus_one = self.f(-1.0);
        let inv = self.div(minus_one, a);
        let am1 = self.add_k(a, -1.0);
        let ap1 = self.add_k(a, 1.0);
        let frac = self.div(am1, ap1);
        let xr = self.sel(t2, frac, a);
        let xr = self.sel(t1, inv, xr);
        let zero = self.f(0.0);
        let pio4 = self.f(FRAC_PI_4);
        let pio2 = self.f(FRAC_PI_2);
        let y0 = self.sel(t2, pio4, zero);
        let y0 = self.sel(t1, pio2, y0);
        let z = self.mul(xr, xr);
        let p = self.poly(z, &ATAN_COEFFS);
        let zx = self.mul(z, xr);
        let y = self.madd(zx, p, xr);
        self.add(y0, y)
    }

    pub(super) fn atan_inline(&mut self, x: Value) -> Value {
        let a = self.fabs(x);
        let y = self.atan_nonneg(a);
        let sign = self.sign_of(x);
        self.b.ins().bor(y, sign)
    }

    /// `atan2(y, x)` with C semantics for zeros, infinities and NaN.
    pub(super) fn atan2_inline(&mut self, y: Value, x: Value) -> Value {
        let ax = self.fabs(x);
        let ay = self.fabs(y);
        let swap = self.fcmp(FloatCC::GreaterThan, ay, ax);
        let num = self.sel(swap, ax, ay);
        let den = self.sel(swap, ay, ax);
        let ratio = self.div(num, den);
        // 0/0 → 0 (atan2(±0, ±0)); inf/inf → 1 (the diagonal quadrants).
        let den_zero = self.fcmp_k(FloatCC::Equal, den, 0.0);
        let ratio = self.sel_k(den_zero, 0.0, ratio);
        let x_inf = self.is_inf(x);
        let y_inf = self.is_inf(y);
        let both_inf = self.and(x_inf, y_inf);
        let ratio = self.sel_k(both_inf, 1.0, ratio);
        let t = self.atan_nonneg(ratio);
        let pio2 = self.f(FRAC_PI_2);
        let t_swapped = self.sub(pio2, t);
        let t = self.sel(swap, t_swapped, t);
        // A negative x (including -0) reflects into the left half-plane.
        let xi = self.as_i(x);
        let x_neg = self.sshr(xi, 31);
        let pi = self.f(PI);
        let t_left = self.sub(pi, t);
        let t = self.sel(x_neg, t_left, t);
        let sign = self.sign_of(y);
        let r = self.b.ins().bor(t, sign);
        let x_nan = self.is_nan(x);
        let y_nan = self.is_nan(y);
        let any_nan = self.or(x_nan, y_nan);
        let nan = self.f(f32::NAN);
        self.sel(any_nan, nan, r)
    }

    /// `2^k · p` for an `i32x4` `k` in [-252, 254], in two steps so that
    /// neither factor leaves the normal range (results may be subnormal).
    fn scale_pow2(&mut self, p: Value, k: Value) -> Value {
        let k1 = self.sshr(k, 1);
        let k2 = self.b.ins().isub(k, k1);
        let s1 = self.pow2i(k1);
        let s2 = self.pow2i(k2);
        let p = self.mul(p, s1);
        self.mul(p, s2)
    }

    /// e^r for |r| ≤ ln2/2 (a little more is fine).
    fn exp_kernel(&mut self, r: Value) -> Value {
        let p = self.poly(r, &EXP_COEFFS);
        let z = self.mul(r, r);
        let y = self.madd(p, z, r);
        self.add_k(y, 1.0)
    }

    /// Clamps to [lo, hi] by compare + select, leaving NaN lanes NaN.
    fn clamp_keep_nan(&mut self, x: Value, lo: f32, hi: f32) -> Value {
        let above = self.fcmp_k(FloatCC::GreaterThan, x, hi);
        let x = self.sel_k(above, hi, x);
        let below = self.fcmp_k(FloatCC::LessThan, x, lo);
        self.sel_k(below, lo, x)
    }

    /// e^x in f32 arithmetic (≤ 1 ulp): the building block of sinh, cosh
    /// and tanh, whose own rounding dominates anyway, and `exp` itself under
    /// [`super::Features::fast_math`]. NaN stays NaN, ±inf gives inf and 0.
    fn exp_fast(&mut self, x: Value) -> Value {
        // Beyond these e^x is inf or 0 in f32; clamping keeps k in range.
        let x = self.clamp_keep_nan(x, -104.0, 89.0);
        let y = self.mul_k(x, LOG2_E);
        let (kf, k) = self.round_magic(y);
        let hi = self.mul_k(kf, LN2_HI);
        let r = self.sub(x, hi);
        let lo = self.mul_k(kf, LN2_LO);
        let r = self.sub(r, lo);
        let p = self.exp_kernel(r);
        self.scale_pow2(p, k)
    }

    /// 2^t for an `f64x2` `t` in [-300, 300] (not NaN): `t = k + r` with
    /// |r| ≤ ½, a degree-8 fit of 2^r (relative error 8e-13), and k added
    /// straight into the exponent bits (2^±300 is a normal f64). Rounding the
    /// result to f32 then handles overflow and subnormals correctly.
    fn exp2_wide(&mut self, t: Value) -> Value {
        let magic = self.d(6_755_399_441_055_744.0); // 1.5 * 2^52
        let tm = self.b.ins().fadd(t, magic);
        let kf = self.b.ins().fsub(tm, magic);
        let r = self.b.ins().fsub(t, kf);
        let mut p = self.d(EXP2_COEFFS_WIDE[0]);
        for &c in &EXP2_COEFFS_WIDE[1..] {
            let c = self.d(c);
            p = self.madd(p, r, c);
        }
        let tm_bits = self.cast_lanes(types::I64X2, tm);
        let magic_bits = self.splat_i64(6_755_399_441_055_744.0f64.to_bits() as i64);
        let k = self.b.ins().isub(tm_bits, magic_bits);
        let shift = self.scalar_i32(52);
        let k_exp = self.b.ins().ishl(k, shift);
        let p_bits = self.cast_lanes(types::I64X2, p);
        let scaled = self.b.ins().iadd(p_bits, k_exp);
        self.cast_lanes(F64X2, scaled)
    }

    /// `f(x)` computed in `f64x2` halves and rounded once to f32.
    fn wide_map(&mut self, x: Value, f: impl Fn(&mut Self, Value) -> Value) -> Value {
        let lo = self.promote_half(x, false);
        let hi = self.promote_half(x, true);
        let lo = f(self, lo);
        let hi = f(self, hi);
        self.demote_pair(lo, hi)
    }

    /// e^x, correctly rounded in all but a vanishing fraction of cases (like
    /// glibc's expf): 2^(x·log2 e) with the product in f64.
    pub(super) fn exp_inline(&mut self, x: Value) -> Value {
        if self.features.fast_math {
            return self.exp_fast(x);
        }
        let xc = self.clamp_keep_nan(x, -110.0, 100.0);
        let r = self.wide_map(xc, |e, xd| {
            let log2e = e.d(std::f64::consts::LOG2_E);
            let t = e.b.ins().fmul(xd, log2e);
            e.exp2_wide(t)
        });
        let nan = self.is_nan(x);
        self.sel(nan, x, r)
    }

    /// 2^x, correctly rounded in all but a vanishing fraction of cases.
    pub(super) fn exp2_inline(&mut self, x: Value) -> Value {
        let xc = self.clamp_keep_nan(x, -160.0, 140.0);
        let r = self.wide_map(xc, |e, xd| e.exp2_wide(xd));
        let nan = self.is_nan(x);
        self.sel(nan, x, r)
    }

    /// `x = m · 2^e` with `m` in [√½, √2) for positive finite `x`
    /// (subnormals included); returns `(e: i32x4, m: f32x4)`.
    fn frexp(&mut self, x: Value) -> (Value, Value) {
        let tiny = self.fcmp_k(FloatCC::LessThan, x, f32::MIN_POSITIVE);
        let scaled = self.mul_k(x, 8_388_608.0); // 2^23
        let xs = self.sel(tiny, scaled, x);
        let bias = self.i(127);
        let bias_tiny = self.i(127 + 23);
        let bias = self.sel(tiny, bias_tiny, bias);
        let bits = self.as_i(xs);
        let exp_bits = self.ushr(bits, 23);
        let mask = self.i(0xff);
        let exp_bits = self.and(exp_bits, mask);
        let e = self.b.ins().isub(exp_bits, bias);
        let mant_mask = self.i(0x007f_ffff);
        let mant = self.and(bits, mant_mask);
        let one_bits = self.i(0x3f80_0000);
        let m = self.or(mant, one_bits);
        let m = self.as_f(m);
        let big = self.fcmp_k(FloatCC::GreaterThan, m, SQRT_2);
        let half = self.mul_k(m, 0.5);
        let m = self.sel(big, half, m);
        // `big` lanes are all ones (-1): subtracting adds one to e.
        let e = self.b.ins().isub(e, big);
        (e, m)
    }

    /// ln m in f64 for m in [√½, √2): `2·atanh(s)` with `s = (m-1)/(m+1)`,
    /// |s| ≤ 0.172, seven series terms (relative error 1.3e-12).
    fn ln_wide(&mut self, m: Value) -> Value {
        let one = self.d(1.0);
        let num = self.b.ins().fsub(m, one);
        let den = self.b.ins().fadd(m, one);
        let s = self.b.ins().fdiv(num, den);
        let s2 = self.b.ins().fmul(s, s);
        let mut acc = self.d(1.0 / 13.0);
        for k in [11.0, 9.0, 7.0, 5.0, 3.0, 1.0] {
            let c = self.d(1.0 / k);
            acc = self.madd(acc, s2, c);
        }
        let two_s = self.b.ins().fadd(s, s);
        self.b.ins().fmul(two_s, acc)
    }

    /// `(e, m)` of `frexp(x)` as two pairs of `f64x2` halves.
    fn frexp_wide(&mut self, x: Value) -> ([Value; 2], [Value; 2]) {
        let (e, m) = self.frexp(x);
        let ef = self.b.ins().fcvt_from_sint(F32X4, e);
        let es = [self.promote_half(ef, false), self.promote_half(ef, true)];
        let ms = [self.promote_half(m, false), self.promote_half(m, true)];
        (es, ms)
    }

    /// log/log2 special values: 0 → -inf, negative → NaN, inf → inf, NaN → NaN.
    fn log_specials(&mut self, x: Value, r: Value) -> Value {
        let zero = self.fcmp_k(FloatCC::Equal, x, 0.0);
        let r = self.sel_k(zero, f32::NEG_INFINITY, r);
        let neg = self.fcmp_k(FloatCC::LessThan, x, 0.0);
        let r = self.sel_k(neg, f32::NAN, r);
        let inf = self.fcmp_k(FloatCC::Equal, x, f32::INFINITY);
        let r = self.sel_k(inf, f32::INFINITY, r);
        let nan = self.is_nan(x);
        self.sel(nan, x, r)
    }

    /// ln x = e·ln 2 + ln m in f64, rounded once (like glibc's logf,
    /// correctly rounded in all but a vanishing fraction of cases).
    pub(super) fn log_inline(&mut self, x: Value) -> Value {
        let (es, ms) = self.frexp_wide(x);
        let mut halves = [x; 2];
        for ((slot, e), m) in halves.iter_mut().zip(es).zip(ms) {
            let ln_m = self.ln_wide(m);
            let ln2 = self.d(std::f64::consts::LN_2);
            *slot = self.madd(e, ln2, ln_m);
        }
        let r = self.demote_pair(halves[0], halves[1]);
        self.log_specials(x, r)
    }

    /// log2 x = e + ln m · log2 e in f64, rounded once (exact for powers of two).
    pub(super) fn log2_inline(&mut self, x: Value) -> Value {
        let (es, ms) = self.frexp_wide(x);
        let mut halves = [x; 2];
        for ((slot, e), m) in halves.iter_mut().zip(es).zip(ms) {
            let ln_m = self.ln_wide(m);
            let log2e = self.d(std::f64::consts::LOG2_E);
            *slot = self.madd(ln_m, log2e, e);
        }
        let r = self.demote_pair(halves[0], halves[1]);
        self.log_specials(x, r)
    }

    /// Lanes 0,1 (`high = false`) or 2,3 of an `f32x4` widened to `f64x2`.
    fn promote_half(&mut self, x: Value, high: bool) -> Value {
        let src = if high {
            let bytes = self.cast_lanes(types::I8X16, x);
            let mut mask = [0u8; 16];
            for (i, m) in mask.iter_mut().enumerate() {
                *m = 8 + (i % 8) as u8;
            }
            let imm = super::emit::shuffle_mask(&mut self.b, mask);
            let moved = self.b.ins().shuffle(bytes, bytes, imm);
            self.cast_lanes(F32X4, moved)
        } else {
            x
        };
        self.b.ins().fvpromote_low(src)
    }

    /// Two `f64x2` halves narrowed back into one `f32x4`.
    fn demote_pair(&mut self, lo: Value, hi: Value) -> Value {
        let lo = self.b.ins().fvdemote(lo);
        let hi = self.b.ins().fvdemote(hi);
        let lo_b = self.cast_lanes(types::I8X16, lo);
        let hi_b = self.cast_lanes(types::I8X16, hi);
        let mut mask = [0u8; 16];
        for (i, m) in mask.iter_mut().enumerate() {
            *m = if i < 8 { i as u8 } else { 16 + (i - 8) as u8 };
        }
        let imm = super::emit::shuffle_mask(&mut self.b, mask);
        let joined = self.b.ins().shuffle(lo_b, hi_b, imm);
        self.cast_lanes(F32X4, joined)
    }

    /// C99 `pow` (Rust `f32::powf`): `2^(y·log2|x|)` entirely in f64 and
    /// rounded once, then the special cases patched in.
    pub(super) fn pow_inline(&mut self, x: Value, y: Value) -> Value {
        let ax = self.fabs(x);
        let (es, ms) = self.frexp_wide(ax);
        let ys = [self.promote_half(y, false), self.promote_half(y, true)];
        let mut halves = [x; 2];
        for (((slot, e), m), y_half) in halves.iter_mut().zip(es).zip(ms).zip(ys) {
            let ln_m = self.ln_wide(m);
            let log2e = self.d(std::f64::consts::LOG2_E);
            let l2 = self.madd(ln_m, log2e, e);
            let t = self.b.ins().fmul(y_half, l2);
            // Beyond ±300 the f32 result is inf or 0 anyway. NaN lanes are
            // patched below; make them harmless here.
            let hi = self.d(300.0);
            let above = self.b.ins().fcmp(FloatCC::GreaterThan, t, hi);
            let t = self.sel(above, hi, t);
            let lo = self.d(-300.0);
            let below = self.b.ins().fcmp(FloatCC::LessThan, t, lo);
            let t = self.sel(below, lo, t);
            let unordered = self.b.ins().fcmp(FloatCC::Unordered, t, t);
            let zero = self.d(0.0);
            let t = self.sel(unordered, zero, t);
            *slot = self.exp2_wide(t);
        }
        let mag = self.demote_pair(halves[0], halves[1]);

        // Zero and infinite bases by the sign of y.
        let y_pos = self.fcmp_k(FloatCC::GreaterThan, y, 0.0);
        let zero = self.f(0.0);
        let inf = self.f(f32::INFINITY);
        let zero_base = self.fcmp_k(FloatCC::Equal, ax, 0.0);
        let on_zero = self.sel(y_pos, zero, inf);
        let mag = self.sel(zero_base, on_zero, mag);
        let inf_base = self.fcmp_k(FloatCC::Equal, ax, f32::INFINITY);
        let on_inf = self.sel(y_pos, inf, zero);
        let mag = self.sel(inf_base, on_inf, mag);

        // Negative bases: odd integer exponents keep the sign; non-integer
        // exponents of a finite negative base are NaN.
        let ty = self.b.ins().trunc(y);
        let y_int = self.fcmp(FloatCC::Equal, ty, y);
        let ay = self.fabs(y);
        let y_small = self.fcmp_k(FloatCC::LessThan, ay, 16_777_216.0);
        let yi = self.b.ins().fcvt_to_sint_sat(I32X4, y);
        let one_i = self.i(1);
        let low_bit = self.and(yi, one_i);
        let zero_i = self.i(0);
        let odd_bit = self.icmp(IntCC::NotEqual, low_bit, zero_i);
        let y_odd = self.and(y_int, y_small);
        let y_odd = self.and(y_odd, odd_bit);
        let xi = self.as_i(x);
        let x_signed = self.sshr(xi, 31);
        let flip = self.and(x_signed, y_odd);
        let neg_mag = self.fneg(mag);
        let r = self.sel(flip, neg_mag, mag);
        let x_neg = self.fcmp_k(FloatCC::LessThan, x, 0.0);
        let x_finite_neg = self.and_not(x_neg, inf_base);
        let bad = self.and_not(x_finite_neg, y_int);
        let nan = self.f(f32::NAN);
        let r = self.sel(bad, nan, r);
        let x_nan = self.is_nan(x);
        let y_nan = self.is_nan(y);
        let any_nan = self.or(x_nan, y_nan);
        let r = self.sel(any_nan, nan, r);

        // pow(x, ±0) = pow(1, y) = pow(-1, ±inf) = 1, even for NaN operands.
        let y_zero = self.fcmp_k(FloatCC::Equal, y, 0.0);
        let x_one = self.fcmp_k(FloatCC::Equal, x, 1.0);
        let x_minus_one = self.fcmp_k(FloatCC::Equal, x, -1.0);
        let y_inf = self.fcmp_k(FloatCC::Equal, ay, f32::INFINITY);
        let minus_one_inf = self.and(x_minus_one, y_inf);
        let is_one = self.or(y_zero, x_one);
        let is_one = self.or(is_one, minus_one_inf);
        self.sel_k(is_one, 1.0, r)
    }

    /// e^|x| as `(e, scale)` with `e·scale = e^|x| / 2`, shifting the exponent
    /// by one for |x| > 88 so that sinh/cosh stay finite up to their own
    /// overflow (e^x overflows before e^x / 2 does).
    fn half_exp_abs(&mut self, x: Value) -> (Value, Value) {
        let a = self.fabs(x);
        let big = self.fcmp_k(FloatCC::GreaterThan, a, 88.0);
        let shifted = self.add_k(a, -1.0);
        let arg = self.sel(big, shifted, a);
        let e = self.exp_fast(arg);
        let half = self.f(0.5);
        let half_e = self.f(std::f32::consts::E * 0.5);
        let scale = self.sel(big, half_e, half);
        (e, scale)
    }

    pub(super) fn sinh_inline(&mut self, x: Value) -> Value {
        let a = self.fabs(x);
        let small = self.fcmp_k(FloatCC::LessThan, a, 1.0);
        let z = self.mul(x, x);
        let p = self.poly(z, &SINH_COEFFS);
        let xz = self.mul(x, z);
        let s_small = self.madd(xz, p, x);
        let s_small = self.keep_zero_sign(s_small, x);
        let (e, scale) = self.half_exp_abs(x);
        let half = self.f(0.5);
        let inv = self.div(half, e);
        let pos = self.mul(e, scale);
        let s_large = self.sub(pos, inv);
        let sign = self.sign_of(x);
        let s_large = self.b.ins().bor(s_large, sign);
        self.sel(small, s_small, s_large)
    }

    pub(super) fn cosh_inline(&mut self, x: Value) -> Value {
        let (e, scale) = self.half_exp_abs(x);
        let half = self.f(0.5);
        let inv = self.div(half, e);
        self.madd(e, scale, inv)
    }

    pub(super) fn tanh_inline(&mut self, x: Value) -> Value {
        let a = self.fabs(x);
        let small = self.fcmp_k(FloatCC::LessThan, a, 0.625);
        let z = self.mul(x, x);
        let p = self.poly(z, &TANH_COEFFS);
        let xz = self.mul(x, z);
        let t_small = self.madd(xz, p, x);
        let t_small = self.keep_zero_sign(t_small, x);
        let two_a = self.add(a, a);
        let e = self.exp_fast(two_a);
        let ep1 = self.add_k(e, 1.0);
        let two = self.f(2.0);
        let q = self.div(two, ep1);
        let one = self.f(1.0);
        let t_large = self.sub(one, q);
        let sign = self.sign_of(x);
        let t_large = self.b.ins().bor(t_large, sign);
        self.sel(small, t_small, t_large)
    }
}
