//! Small SIMD building blocks on top of Cranelift's `FunctionBuilder`.
//!
//! Every value here is a 4-lane vector: `f32x4` for floats, `i32x4` for ints
//! and lane masks. Constants are splatted once into the kernel's preheader
//! block (which dominates the whole point loop) and reused, which keeps the
//! IR small and compile time down.

use std::collections::HashMap;

use cranelift_codegen::cursor::{Cursor, FuncCursor};
use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::immediates::{Ieee32, Ieee64};
use cranelift_codegen::ir::{
    ConstantData, Endianness, Inst, InstBuilder, MemFlagsData, Type, Value, types,
};
use cranelift_frontend::FunctionBuilder;

use super::Features;

pub(super) const F32X4: Type = types::F32X4;
pub(super) const I32X4: Type = types::I32X4;
pub(super) const F64X2: Type = types::F64X2;

pub(super) const SIGN_BIT: u32 = 0x8000_0000;
pub(super) const ABS_MASK: u32 = 0x7fff_ffff;

/// Which splatted constant (type, bits).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum ConstKey {
    F32(u32),
    I32(i32),
    I64(i64),
    F64(u64),
}

pub(super) struct Emit<'a> {
    pub(super) b: FunctionBuilder<'a>,
    pub(super) features: Features,
    consts: HashMap<ConstKey, Value>,
    /// The preheader's terminator; constants are inserted just before it.
    const_anchor: Option<Inst>,
    /// A zero the optimizer cannot see through (see `splat_const`), as i64
    /// and i32.
    opaque_zero: Option<(Value, Value)>,
    /// Branches this kernel may still spend on code placement and cold
    /// paths ([`Emit::take_optional_branch`]).
    optional_branches_left: u32,
    /// Set when this kernel calls its transcendentals out of line
    /// (`outline.rs`).
    pub(super) outlined: Option<super::outline::OutlinedMath>,
}

/// How many optional branch structures (order anchors, the cold wide
/// reduction of an unbounded `sin`/`cos`) one kernel may contain; each is
/// three blocks. The largest example needs about 40. Register allocation
/// keeps liveness per block over all values, so its cost grows with
/// blocks × values: a 4,000-`sin` program (far below the size limit) took
/// 8 s to compile with a branch per `sin`. Past the budget the same
/// results are computed without branches.
const OPTIONAL_BRANCH_BUDGET: u32 = 256;

impl<'a> Emit<'a> {
    pub(super) fn new(b: FunctionBuilder<'a>, features: Features) -> Self {
        Emit {
            b,
            features,
            consts: HashMap::new(),
            const_anchor: None,
            opaque_zero: None,
            optional_branches_left: OPTIONAL_BRANCH_BUDGET,
            outlined: None,
        }
    }

    /// Whether one more optional branch fits in [`OPTIONAL_BRANCH_BUDGET`]
    /// (and takes it).
    pub(super) fn take_optional_branch(&mut self) -> bool {
        let Some(left) = self.optional_branches_left.checked_sub(1) else {
            return false;
        };
        self.optional_branches_left = left;
        true
    }

    /// From now on, constants go before `anchor` (a terminator in a block
    /// that dominates everything emitted later). `n` is the kernel's point
    /// count (never negative).
    pub(super) fn set_const_anchor(&mut self, anchor: Inst, n: Value) {
        self.const_anchor = Some(anchor);
        let mut cursor = FuncCursor::new(self.b.func).at_inst(anchor);
        let sign = cursor.ins().iconst(types::I64, 63);
        let z64 = cursor.ins().ushr(n, sign);
        let z32 = cursor.ins().ireduce(types::I32, z64);
        self.opaque_zero = Some((z64, z32));
    }

    /// A branch on `x` whose two arms meet again at once. It computes
    /// nothing, but it is a use with a side effect: Cranelift's egraph
    /// elaborates each pure value at its first use, so `x` and what it
    /// depends on are pinned before the branch instead of being placed
    /// wherever a later use pulls them. Long straight-line kernels run
    /// markedly slower without such pins (measured: the precise `sin`/`cos`
    /// of fbm and the domain warp 1.45× slower).
    pub(super) fn order_anchor(&mut self, x: Value) {
        if !self.take_optional_branch() {
            return;
        }
        let bits = self.as_i(x);
        let any = self.b.ins().vany_true(bits);
        let taken = self.b.create_block();
        let not_taken = self.b.create_block();
        let join = self.b.create_block();
        self.b.ins().brif(any, taken, &[], not_taken, &[]);
        self.b.seal_block(taken);
        self.b.seal_block(not_taken);
        for arm in [taken, not_taken] {
            self.b.switch_to_block(arm);
            self.b.ins().jump(join, &[]);
        }
        self.b.seal_block(join);
        self.b.switch_to_block(join);
    }

    /// A splatted constant, emitted in the preheader.
    ///
    /// Cranelift's egraph re-places pure values at their uses and hoists an
    /// argument-less constant only one loop level above its use, which
    /// drags every computation reading it into the outer loop of a nested
    /// pair (a perlin warp before voronoi's 3×3 loop would rerun on every
    /// row). Deriving each constant from a runtime zero (`n >> 63`) gives it
    /// an argument defined outside all loops, so everything computed from
    /// it stays where the IR evaluates it. The constant itself is still
    /// rebuilt one level above its use, since Cranelift rematerialises the
    /// scalar `iconst`: a constant read inside a loop nested in the point
    /// loop (fbm's octaves) costs five instructions per four points, ~4%
    /// of fbm. Passing the scalars in as preheader block parameters moves
    /// them out but measured no faster (BENCHMARKS.md). f64 constants (read
    /// only inside the wide transcendental kernels, always together with a
    /// lane value) stay plain: built the same way, the sin accuracy test
    /// failed.
    fn splat_const(&mut self, key: ConstKey) -> Value {
        if let Some(v) = self.consts.get(&key) {
            return *v;
        }
        let (Some(anchor), Some((z64, z32))) = (self.const_anchor, self.opaque_zero) else {
            // Before the preheader exists constants are emitted in place.
            return self.uncached(key);
        };
        let mut cursor = FuncCursor::new(self.b.func).at_inst(anchor);
        let value = match key {
            ConstKey::F32(bits) => {
                let c = cursor.ins().iconst(types::I32, i64::from(bits));
                let s = cursor.ins().bor(z32, c);
                let v = cursor.ins().splat(I32X4, s);
                cursor.ins().bitcast(F32X4, MemFlagsData::new(), v)
            }
            ConstKey::I32(c) => {
                let c = cursor.ins().iconst(types::I32, i64::from(c));
                let s = cursor.ins().bor(z32, c);
                cursor.ins().splat(I32X4, s)
            }
            ConstKey::I64(c) => {
                let c = cursor.ins().iconst(types::I64, c);
                let s = cursor.ins().bor(z64, c);
                cursor.ins().splat(types::I64X2, s)
            }
            ConstKey::F64(bits) => {
                let s = cursor.ins().f64const(Ieee64::with_bits(bits));
                cursor.ins().splat(F64X2, s)
            }
        };
        self.consts.insert(key, value);
        value
    }

    fn uncached(&mut self, key: ConstKey) -> Value {
        match key {
            ConstKey::F32(bits) => {
                let s = self.b.ins().f32const(Ieee32::with_bits(bits));
                self.b.ins().splat(F32X4, s)
            }
            ConstKey::I32(c) => {
                let s = self.b.ins().iconst(types::I32, i64::from(c));
                self.b.ins().splat(I32X4, s)
            }
            ConstKey::I64(c) => {
                let s = self.b.ins().iconst(types::I64, c);
                self.b.ins().splat(types::I64X2, s)
            }
            ConstKey::F64(bits) => {
                let s = self.b.ins().f64const(Ieee64::with_bits(bits));
                self.b.ins().splat(F64X2, s)
            }
        }
    }

    /// `f32x4` splat of `c`.
    pub(super) fn f(&mut self, c: f32) -> Value {
        self.splat_const(ConstKey::F32(c.to_bits()))
    }

    /// `f32x4` splat of the float with these bits.
    pub(super) fn fbits(&mut self, bits: u32) -> Value {
        self.splat_const(ConstKey::F32(bits))
    }

    /// `i32x4` splat of `c`.
    pub(super) fn i(&mut self, c: i32) -> Value {
        self.splat_const(ConstKey::I32(c))
    }

    /// `i32x4` splat of the bit pattern `c`.
    pub(super) fn u(&mut self, c: u32) -> Value {
        self.i(c as i32)
    }

    /// `i64x2` splat of `c`.
    pub(super) fn splat_i64(&mut self, c: i64) -> Value {
        self.splat_const(ConstKey::I64(c))
    }

    /// `f64x2` splat of `c`.
    pub(super) fn d(&mut self, c: f64) -> Value {
        self.splat_const(ConstKey::F64(c.to_bits()))
    }

    pub(super) fn scalar_i32(&mut self, c: i32) -> Value {
        self.b.ins().iconst(types::I32, i64::from(c))
    }

    pub(super) fn ty(&self, v: Value) -> Type {
        self.b.func.dfg.value_type(v)
    }

    // ---- reinterpretation ------------------------------------------------

    pub(super) fn as_i(&mut self, x: Value) -> Value {
        if self.ty(x) == I32X4 {
            return x;
        }
        self.b.ins().bitcast(I32X4, MemFlagsData::new(), x)
    }

    pub(super) fn as_f(&mut self, x: Value) -> Value {
        if self.ty(x) == F32X4 {
            return x;
        }
        self.b.ins().bitcast(F32X4, MemFlagsData::new(), x)
    }

    /// Reinterprets as `to`, for casts that change the lane count.
    pub(super) fn cast_lanes(&mut self, to: Type, x: Value) -> Value {
        if self.ty(x) == to {
            return x;
        }
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        self.b.ins().bitcast(to, flags, x)
    }

    // ---- float arithmetic --------------------------------------------------

    pub(super) fn add(&mut self, a: Value, b: Value) -> Value {
        self.b.ins().fadd(a, b)
    }
    pub(super) fn sub(&mut self, a: Value, b: Value) -> Value {
        self.b.ins().fsub(a, b)
    }
    pub(super) fn mul(&mut self, a: Value, b: Value) -> Value {
        self.b.ins().fmul(a, b)
    }
    pub(super) fn div(&mut self, a: Value, b: Value) -> Value {
        self.b.ins().fdiv(a, b)
    }

    /// `a * b + c`, fused where the target has native vector FMA.
    pub(super) fn madd(&mut self, a: Value, b: Value, c: Value) -> Value {
        if self.features.fma {
            self.b.ins().fma(a, b, c)
        } else {
            let p = self.b.ins().fmul(a, b);
            self.b.ins().fadd(p, c)
        }
    }

    /// `a * b + k` with a constant `k`.
    pub(super) fn madd_k(&mut self, a: Value, b: Value, k: f32) -> Value {
        let k = self.f(k);
        self.madd(a, b, k)
    }

    pub(super) fn mul_k(&mut self, a: Value, k: f32) -> Value {
        let k = self.f(k);
        self.mul(a, k)
    }

    pub(super) fn add_k(&mut self, a: Value, k: f32) -> Value {
        let k = self.f(k);
        self.add(a, k)
    }

    /// Horner evaluation of `coeffs[0]*x^(n-1) + … + coeffs[n-1]`.
    pub(super) fn poly(&mut self, x: Value, coeffs: &[f32]) -> Value {
        let mut iter = coeffs.iter();
        let first = iter.next().copied().unwrap_or(0.0);
        let mut acc = self.f(first);
        for &c in iter {
            acc = self.madd_k(acc, x, c);
        }
        acc
    }

    // ---- bit manipulation on floats ----------------------------------------

    pub(super) fn fabs(&mut self, x: Value) -> Value {
        let m = self.fbits(ABS_MASK);
        self.b.ins().band(x, m)
    }

    pub(super) fn fneg(&mut self, x: Value) -> Value {
        let m = self.fbits(SIGN_BIT);
        self.b.ins().bxor(x, m)
    }

    /// The sign bit of `x` alone, as a float (`-0.0` or `+0.0`).
    pub(super) fn sign_of(&mut self, x: Value) -> Value {
        let m = self.fbits(SIGN_BIT);
        self.b.ins().band(x, m)
    }

    // ---- comparisons and selection -----------------------------------------

    /// Lane mask of `a cc b` for floats (an `i32x4`).
    pub(super) fn fcmp(&mut self, cc: FloatCC, a: Value, b: Value) -> Value {
        self.b.ins().fcmp(cc, a, b)
    }

    /// Lane mask of `a cc b` for ints.
    pub(super) fn icmp(&mut self, cc: IntCC, a: Value, b: Value) -> Value {
        self.b.ins().icmp(cc, a, b)
    }

    pub(super) fn fcmp_k(&mut self, cc: FloatCC, a: Value, k: f32) -> Value {
        let k = self.f(k);
        self.fcmp(cc, a, k)
    }

    /// Lanes of `a` where `mask` is set, of `b` elsewhere.
    pub(super) fn sel(&mut self, mask: Value, a: Value, b: Value) -> Value {
        let ty = self.ty(a);
        let mask_ty = self.ty(mask);
        let m = if mask_ty == ty {
            mask
        } else if mask_ty.lane_count() == ty.lane_count() {
            self.b.ins().bitcast(ty, MemFlagsData::new(), mask)
        } else {
            self.cast_lanes(ty, mask)
        };
        self.b.ins().bitselect(m, a, b)
    }

    /// `sel` with a constant float for the masked lanes.
    pub(super) fn sel_k(&mut self, mask: Value, k: f32, b: Value) -> Value {
        let k = self.f(k);
        self.sel(mask, k, b)
    }

    /// `(b < a) ? b : a` (BRIEF: compare + select, NaN rules shared).
    pub(super) fn fmin(&mut self, a: Value, b: Value) -> Value {
        let lt = self.fcmp(FloatCC::LessThan, b, a);
        self.sel(lt, b, a)
    }

    /// `(b > a) ? b : a`.
    pub(super) fn fmax(&mut self, a: Value, b: Value) -> Value {
        let gt = self.fcmp(FloatCC::GreaterThan, b, a);
        self.sel(gt, b, a)
    }

    /// Lanes where `x` is NaN.
    pub(super) fn is_nan(&mut self, x: Value) -> Value {
        self.fcmp(FloatCC::Unordered, x, x)
    }

    /// Lanes where `|x|` is infinite.
    pub(super) fn is_inf(&mut self, x: Value) -> Value {
        let a = self.fabs(x);
        self.fcmp_k(FloatCC::Equal, a, f32::INFINITY)
    }

    pub(super) fn and(&mut self, a: Value, b: Value) -> Value {
        self.b.ins().band(a, b)
    }
    pub(super) fn or(&mut self, a: Value, b: Value) -> Value {
        self.b.ins().bor(a, b)
    }
    pub(super) fn not(&mut self, a: Value) -> Value {
        self.b.ins().bnot(a)
    }

    /// `a & !b`.
    pub(super) fn and_not(&mut self, a: Value, b: Value) -> Value {
        let nb = self.b.ins().bnot(b);
        self.b.ins().band(a, nb)
    }

    // ---- ints ----------------------------------------------------------------

    pub(super) fn ishl(&mut self, x: Value, by: i32) -> Value {
        let s = self.scalar_i32(by);
        self.b.ins().ishl(x, s)
    }
    pub(super) fn ushr(&mut self, x: Value, by: i32) -> Value {
        let s = self.scalar_i32(by);
        self.b.ins().ushr(x, s)
    }
    pub(super) fn sshr(&mut self, x: Value, by: i32) -> Value {
        let s = self.scalar_i32(by);
        self.b.ins().sshr(x, s)
    }

    /// Float whose bits are `2^k` for an `i32x4` `k` in `[-126, 127]`.
    pub(super) fn pow2i(&mut self, k: Value) -> Value {
        let bias = self.i(127);
        let e = self.b.ins().iadd(k, bias);
        let bits = self.ishl(e, 23);
        self.as_f(bits)
    }

    /// `round(x)` to an integer-valued float and the same integer as `i32x4`,
    /// ties to even, for `|x| < 2^22`: adding 1.5·2^23 pushes the fraction out
    /// of the mantissa, so the low mantissa bits *are* the integer.
    pub(super) fn round_magic(&mut self, x: Value) -> (Value, Value) {
        const MAGIC: f32 = 12_582_912.0; // 1.5 * 2^23
        let m = self.f(MAGIC);
        let t = self.add(x, m);
        let kf = self.sub(t, m);
        let ti = self.as_i(t);
        let mi = self.i(MAGIC.to_bits() as i32);
        let k = self.b.ins().isub(ti, mi);
        (kf, k)
    }
}

/// A 16-byte shuffle immediate, for `shuffle` on `i8x16`.
pub(super) fn shuffle_mask(
    b: &mut FunctionBuilder<'_>,
    bytes: [u8; 16],
) -> cranelift_codegen::ir::Immediate {
    b.func
        .dfg
        .immediates
        .push(ConstantData::from(bytes.to_vec()))
}
