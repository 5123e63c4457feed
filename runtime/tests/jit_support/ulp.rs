//! Stepping an f32 by whole ulps, for measuring how far a program's output
//! moves when its input moves by its last bits (its conditioning). Shared
//! with the root crate's `tests/differential.rs` through `#[path]`.

/// `x` moved by `steps` ulps (away from zero for positive steps); from
/// zero, to the `steps`-th subnormal of the sign of `steps`.
pub fn nudge(x: f32, steps: i32) -> f32 {
    if x == 0.0 {
        return f32::from_bits(steps.unsigned_abs()) * steps.signum() as f32;
    }
    f32::from_bits((x.to_bits() as i64 + steps as i64 * x.signum() as i64) as u32)
}
