//! The one implementation of every operation's semantics, on untyped slots.
//!
//! A [`Slot`] holds any language value in four 32-bit lanes (floats as their
//! bits, an int as its bits, a bool as 0/1, all in lane 0 for scalars). The
//! type travels separately: the interpreter knows it statically from the
//! validated IR, and the public [`super::Value`] functions pass the operand
//! type. Keeping values uniform avoids the partial-width copies of a tagged
//! enum (which stalled store forwarding and halved the interpreter's speed)
//! and lets cheap componentwise operations run on all four lanes at once.
//!
//! Lanes at or beyond a value's width hold unspecified bits; every operation
//! whose result depends on the width (dot, length, hashes, transcendentals
//! that are too costly to compute four times) reads only `width` lanes.

use crate::ir::{BinaryOp, Builtin, Type, UnaryOp};
use crate::numeric;

/// `radians(x) = x * RADIANS_PER_DEGREE`: π/180 rounded once to f32.
pub const RADIANS_PER_DEGREE: f32 = (std::f64::consts::PI / 180.0) as f32;
/// `degrees(x) = x * DEGREES_PER_RADIAN`: 180/π rounded once to f32.
pub const DEGREES_PER_RADIAN: f32 = (180.0 / std::f64::consts::PI) as f32;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(align(16))]
pub(crate) struct Slot(pub [u32; 4]);

impl Slot {
    #[inline(always)]
    pub fn floats(self) -> [f32; 4] {
        self.0.map(f32::from_bits)
    }

    #[inline(always)]
    pub fn from_floats(v: [f32; 4]) -> Slot {
        Slot(v.map(f32::to_bits))
    }

    #[inline(always)]
    pub fn float(x: f32) -> Slot {
        Slot([x.to_bits(), 0, 0, 0])
    }

    #[inline(always)]
    pub fn int(i: i32) -> Slot {
        Slot([i as u32, 0, 0, 0])
    }

    #[inline(always)]
    pub fn boolean(b: bool) -> Slot {
        Slot([u32::from(b), 0, 0, 0])
    }

    /// Lane `index` (0..4). A `match`, not an index, so the slot's array is
    /// never addressed dynamically and can stay in registers.
    #[inline(always)]
    pub fn lane(self, index: u8) -> Option<u32> {
        let [x, y, z, w] = self.0;
        match index {
            0 => Some(x),
            1 => Some(y),
            2 => Some(z),
            3 => Some(w),
            _ => None,
        }
    }

    #[inline(always)]
    pub fn as_f32(self) -> f32 {
        f32::from_bits(self.0[0])
    }

    #[inline(always)]
    pub fn as_i32(self) -> i32 {
        self.0[0] as i32
    }

    #[inline(always)]
    pub fn as_bool(self) -> bool {
        self.0[0] != 0
    }
}

// Componentwise helpers. `map*` run on all four lanes (cheap operations that
// vectorise); `map*_w` on the first `width` lanes only (costly libm calls).

#[inline(always)]
fn map(a: Slot, f: impl Fn(f32) -> f32) -> Slot {
    Slot::from_floats(a.floats().map(f))
}

#[inline(always)]
fn map2(a: Slot, b: Slot, f: impl Fn(f32, f32) -> f32) -> Slot {
    let (x, y) = (a.floats(), b.floats());
    let mut out = [0.0; 4];
    for (o, (&x, &y)) in out.iter_mut().zip(x.iter().zip(&y)) {
        *o = f(x, y);
    }
    Slot::from_floats(out)
}

#[inline(always)]
fn map3(a: Slot, b: Slot, c: Slot, f: impl Fn(f32, f32, f32) -> f32) -> Slot {
    let (x, y, z) = (a.floats(), b.floats(), c.floats());
    let mut out = [0.0; 4];
    for (o, ((&x, &y), &z)) in out.iter_mut().zip(x.iter().zip(&y).zip(&z)) {
        *o = f(x, y, z);
    }
    Slot::from_floats(out)
}

#[inline(always)]
fn map_w(a: Slot, width: usize, f: impl Fn(f32) -> f32) -> Slot {
    let mut out = [0u32; 4];
    for (o, x) in out.iter_mut().zip(a.0).take(width) {
        *o = f(f32::from_bits(x)).to_bits();
    }
    Slot(out)
}

#[inline(always)]
fn map2_w(a: Slot, b: Slot, width: usize, f: impl Fn(f32, f32) -> f32) -> Slot {
    let mut out = [0u32; 4];
    for ((o, x), y) in out.iter_mut().zip(a.0).zip(b.0).take(width) {
        *o = f(f32::from_bits(x), f32::from_bits(y)).to_bits();
    }
    Slot(out)
}

// The shared scalar formulas (BRIEF "Semantics decisions").

#[inline(always)]
pub fn fmin(a: f32, b: f32) -> f32 {
    if b < a { b } else { a }
}

#[inline(always)]
pub fn fmax(a: f32, b: f32) -> f32 {
    if b > a { b } else { a }
}

#[inline(always)]
pub fn fclamp(x: f32, lo: f32, hi: f32) -> f32 {
    fmin(fmax(x, lo), hi)
}

#[inline(always)]
fn imin(a: i32, b: i32) -> i32 {
    if b < a { b } else { a }
}

#[inline(always)]
fn imax(a: i32, b: i32) -> i32 {
    if b > a { b } else { a }
}

#[inline(always)]
pub fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = fclamp((x - e0) / (e1 - e0), 0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[inline(always)]
fn step(edge: f32, x: f32) -> f32 {
    if x >= edge { 1.0 } else { 0.0 }
}

/// `((a0*b0 + a1*b1) + a2*b2) + a3*b3` over the first `width` lanes.
#[inline(always)]
fn dot(a: Slot, b: Slot, width: usize) -> f32 {
    let ([a0, a1, a2, a3], [b0, b1, b2, b3]) = (a.floats(), b.floats());
    match width {
        1 => a0 * b0,
        2 => a0 * b0 + a1 * b1,
        3 => (a0 * b0 + a1 * b1) + a2 * b2,
        _ => ((a0 * b0 + a1 * b1) + a2 * b2) + a3 * b3,
    }
}

/// `length`; for a float `abs(x)`, so it cannot overflow through `x*x`.
#[inline(always)]
fn length(a: Slot, ty: Type) -> f32 {
    if ty == Type::Float {
        a.as_f32().abs()
    } else {
        dot(a, a, ty.width()).sqrt()
    }
}

fn hash(p: Slot, width: usize, channels: usize) -> Slot {
    let mut cell = [0i32; 3];
    for (c, x) in cell.iter_mut().zip(p.0).take(width) {
        *c = numeric::lattice_coord(f32::from_bits(x));
    }
    let cell = cell.get(..width).unwrap_or(&[]);
    let mut out = [0u32; 4];
    for (channel, o) in out.iter_mut().enumerate().take(channels) {
        *o = numeric::hash_to_unit(numeric::lattice_hash(cell, channel)).to_bits();
    }
    Slot(out)
}

/// `op a` for `a` of type `ty` (checked with [`crate::valid::unary_result`]).
#[inline(always)]
pub fn unary(op: UnaryOp, ty: Type, a: Slot) -> Slot {
    match (op, ty) {
        (UnaryOp::Neg, Type::Int) => Slot::int(a.as_i32().wrapping_neg()),
        (UnaryOp::Neg, _) => map(a, |x| -x),
        (UnaryOp::Not, _) => Slot::boolean(!a.as_bool()),
    }
}

/// `a op b` for operands of type `ty` (checked with [`crate::valid::binary_result`]).
#[inline(always)]
pub fn binary(op: BinaryOp, ty: Type, a: Slot, b: Slot) -> Slot {
    match ty {
        Type::Int => {
            let (x, y) = (a.as_i32(), b.as_i32());
            match op {
                BinaryOp::Add => Slot::int(x.wrapping_add(y)),
                BinaryOp::Sub => Slot::int(x.wrapping_sub(y)),
                BinaryOp::Mul => Slot::int(x.wrapping_mul(y)),
                BinaryOp::Div => Slot::int(numeric::int_div(x, y)),
                BinaryOp::Mod => Slot::int(numeric::int_mod(x, y)),
                BinaryOp::Eq => Slot::boolean(x == y),
                BinaryOp::Ne => Slot::boolean(x != y),
                BinaryOp::Lt => Slot::boolean(x < y),
                BinaryOp::Le => Slot::boolean(x <= y),
                BinaryOp::Gt => Slot::boolean(x > y),
                BinaryOp::Ge => Slot::boolean(x >= y),
                BinaryOp::And | BinaryOp::Or => Slot::default(),
            }
        }
        Type::Bool => {
            let (x, y) = (a.as_bool(), b.as_bool());
            match op {
                BinaryOp::Eq => Slot::boolean(x == y),
                BinaryOp::Ne => Slot::boolean(x != y),
                BinaryOp::And => Slot::boolean(x && y),
                BinaryOp::Or => Slot::boolean(x || y),
                _ => Slot::default(),
            }
        }
        _ => {
            let (x, y) = (a.as_f32(), b.as_f32());
            match op {
                BinaryOp::Add => map2(a, b, |p, q| p + q),
                BinaryOp::Sub => map2(a, b, |p, q| p - q),
                BinaryOp::Mul => map2(a, b, |p, q| p * q),
                BinaryOp::Div => map2(a, b, |p, q| p / q),
                BinaryOp::Mod => map2(a, b, numeric::float_mod),
                BinaryOp::Eq => Slot::boolean(x == y),
                BinaryOp::Ne => Slot::boolean(x != y),
                BinaryOp::Lt => Slot::boolean(x < y),
                BinaryOp::Le => Slot::boolean(x <= y),
                BinaryOp::Gt => Slot::boolean(x > y),
                BinaryOp::Ge => Slot::boolean(x >= y),
                BinaryOp::And | BinaryOp::Or => Slot::default(),
            }
        }
    }
}

/// (Checked with [`crate::valid::convert_defined`].)
/// int→float nearest; float→int toward zero, saturating, NaN→0; bool→0/1;
/// same type is the identity.
#[inline(always)]
pub fn convert(from: Type, to: Type, a: Slot) -> Slot {
    match (from, to) {
        (Type::Int, Type::Float) => Slot::float(a.as_i32() as f32),
        (Type::Float, Type::Int) => Slot::int(numeric::float_to_int(a.as_f32())),
        (Type::Bool, Type::Float) => Slot::float(if a.as_bool() { 1.0 } else { 0.0 }),
        (Type::Bool, Type::Int) => Slot::int(i32::from(a.as_bool())),
        _ => a,
    }
}

/// `b(x, y, z)` (unused operands ignored) for operands of type `ty`
/// (checked with [`crate::valid::builtin_result`]).
#[inline(always)]
pub fn builtin(b: Builtin, ty: Type, x: Slot, y: Slot, z: Slot) -> Slot {
    let width = ty.width();
    let int = ty == Type::Int;
    match b {
        Builtin::Abs if int => Slot::int(x.as_i32().wrapping_abs()),
        Builtin::Abs => map(x, f32::abs),
        Builtin::Sign if int => Slot::int(x.as_i32().signum()),
        Builtin::Sign => map(x, numeric::float_sign),
        Builtin::Floor => map(x, f32::floor),
        Builtin::Ceil => map(x, f32::ceil),
        Builtin::Round => map(x, numeric::round_half_away),
        Builtin::Trunc => map(x, f32::trunc),
        Builtin::Fract => map(x, |a| a - a.floor()),
        Builtin::Min if int => Slot::int(imin(x.as_i32(), y.as_i32())),
        Builtin::Min => map2(x, y, fmin),
        Builtin::Max if int => Slot::int(imax(x.as_i32(), y.as_i32())),
        Builtin::Max => map2(x, y, fmax),
        Builtin::Clamp if int => Slot::int(imin(imax(x.as_i32(), y.as_i32()), z.as_i32())),
        Builtin::Clamp => map3(x, y, z, fclamp),
        Builtin::Saturate => map(x, |a| fclamp(a, 0.0, 1.0)),
        Builtin::Mix => map3(x, y, z, |a, b, t| a + (b - a) * t),
        Builtin::Step => map2(x, y, step),
        Builtin::Smoothstep => map3(x, y, z, smoothstep),
        Builtin::Fma => map3(x, y, z, |a, b, c| a * b + c),
        Builtin::Sqrt => map(x, f32::sqrt),
        Builtin::InverseSqrt => map(x, |a| 1.0 / a.sqrt()),
        Builtin::Exp => map_w(x, width, f32::exp),
        Builtin::Exp2 => map_w(x, width, f32::exp2),
        Builtin::Log => map_w(x, width, f32::ln),
        Builtin::Log2 => map_w(x, width, f32::log2),
        Builtin::Pow => map2_w(x, y, width, f32::powf),
        Builtin::Sin => map_w(x, width, f32::sin),
        Builtin::Cos => map_w(x, width, f32::cos),
        Builtin::Tan => map_w(x, width, f32::tan),
        Builtin::Asin => map_w(x, width, f32::asin),
        Builtin::Acos => map_w(x, width, f32::acos),
        Builtin::Atan => map_w(x, width, f32::atan),
        Builtin::Atan2 => map2_w(x, y, width, f32::atan2),
        Builtin::Sinh => map_w(x, width, f32::sinh),
        Builtin::Cosh => map_w(x, width, f32::cosh),
        Builtin::Tanh => map_w(x, width, f32::tanh),
        Builtin::Radians => map(x, |a| a * RADIANS_PER_DEGREE),
        Builtin::Degrees => map(x, |a| a * DEGREES_PER_RADIAN),
        Builtin::Dot => Slot::float(dot(x, y, width)),
        Builtin::Length => Slot::float(length(x, ty)),
        Builtin::Distance => Slot::float(length(map2(x, y, |a, b| a - b), ty)),
        Builtin::Normalize if ty == Type::Float => Slot::float(numeric::float_sign(x.as_f32())),
        Builtin::Normalize => {
            let len = length(x, ty);
            if len > 0.0 {
                map(x, |a| a / len)
            } else {
                Slot::default()
            }
        }
        Builtin::Cross => {
            let ([a0, a1, a2, _], [b0, b1, b2, _]) = (x.floats(), y.floats());
            Slot::from_floats([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0, 0.0])
        }
        Builtin::Hash => hash(x, width, 1),
        Builtin::Hash2 => hash(x, width, 2),
        Builtin::Hash3 => hash(x, width, 3),
    }
}
