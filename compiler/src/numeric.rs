//! Scalar reference semantics shared by the interpreter and constant folding.
//!
//! Every back end must reproduce these bit for bit where the language says so
//! (integer arithmetic, conversions, hashing) and within SPEC §9's tolerance
//! for transcendental float functions.

/// Floored int division: `-7 / 2 == -4`; by zero yields 0; `MIN / -1` wraps.
pub fn int_div(a: i32, b: i32) -> i32 {
    if b == 0 {
        return 0;
    }
    let q = a.wrapping_div(b);
    // Truncated quotient rounds toward zero; step down when the signs differ
    // and the division was inexact.
    if (a.wrapping_rem(b) != 0) && ((a < 0) != (b < 0)) {
        q.wrapping_sub(1)
    } else {
        q
    }
}

/// Floored int modulo: the result has the sign of `b`; by zero yields 0.
pub fn int_mod(a: i32, b: i32) -> i32 {
    if b == 0 {
        return 0;
    }
    let r = a.wrapping_rem(b);
    if r != 0 && ((r < 0) != (b < 0)) {
        r.wrapping_add(b)
    } else {
        r
    }
}

/// Floored float modulo `x - y * floor(x / y)` (GLSL `mod`), computed in f32
/// exactly as written so every back end can match it.
pub fn float_mod(x: f32, y: f32) -> f32 {
    x - y * (x / y).floor()
}

/// `int(x)`: toward zero, saturating at the i32 range, NaN → 0.
pub fn float_to_int(x: f32) -> i32 {
    // Rust's `as` already has exactly these semantics.
    x as i32
}

/// `round`: half away from zero.
pub fn round_half_away(x: f32) -> f32 {
    x.round()
}

/// `sign`, with `sign(0) == 0` (and `sign(NaN) == 0`).
pub fn float_sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The lattice hash's output permutation: PCG's xorshift–multiply idea with
/// *fixed* shifts (PCG proper shifts by a data-dependent amount, which SIMD
/// lanes cannot do cheaply), in the two-multiply form of Wellons'
/// `lowbias32`. A bijection of `u32` with full avalanche.
#[inline]
pub const fn hash_permute(s: u32) -> u32 {
    let w = (s ^ (s >> 16)).wrapping_mul(0x7feb_352d);
    let w = (w ^ (w >> 15)).wrapping_mul(0x846c_a68b);
    w ^ (w >> 16)
}

/// The odd multiplier of each lattice axis (x, y, z). The state below is
/// linear in the cell, so it repeats along the vectors it maps to 0 (mod
/// 2³²); these were picked, from random odd triples, for the longest such
/// vectors: 52,281 cells on the shortest pair of axes (x, y) and 1,607
/// cells in 3D. `docs/language.md` (Hashes) states the consequence.
pub const HASH_AXES: [u32; 3] = [0x04f6_9ec3, 0xeefc_a33f, 0x859e_55f9];

/// The starting state for a point of `dims` coordinates (1 to 3) and output
/// channel `channel` (0 to 2): distinct for every pair, so `hash(x)`,
/// `hash(vec2(x, 0))` and the channels of `hash3` are unrelated.
pub const fn hash_seed(dims: usize, channel: usize) -> u32 {
    let index = (dims.saturating_sub(1) * 3 + channel) as u32;
    hash_permute(0x2c1b_3c6d_u32.wrapping_add(index.wrapping_mul(0x9e37_79b9)))
}

/// The integer hash of a lattice point for one output channel: a PCG-style
/// linear state, `seed + Σ k_i · HASH_AXES[i]` (wrapping), through the output
/// permutation. The state is shared by every channel up to its seed, and the
/// products by every lattice corner with the same coordinate, so a noise's
/// corners cost one permutation each.
pub fn lattice_hash(cell: &[i32], channel: usize) -> u32 {
    let mut state = hash_seed(cell.len(), channel);
    for (&k, &axis) in cell.iter().zip(&HASH_AXES) {
        state = state.wrapping_add((k as u32).wrapping_mul(axis));
    }
    hash_permute(state)
}

/// Maps a hash to [0, 1) exactly: the top 24 bits as a fraction.
pub fn hash_to_unit(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// The lattice cell of a float coordinate: `int(floor(x))` where `floor(x)`
/// lies in [−2³¹, 2³¹); every other coordinate (|x| ≥ 2³¹, ±inf, NaN) is
/// cell −2³¹. Unlike `int`, which saturates and maps NaN to 0, this is what
/// x86's `cvttps2dq` computes on its own: the JIT converts each lattice
/// coordinate in one instruction instead of seven.
pub fn lattice_coord(x: f32) -> i32 {
    let f = x.floor();
    if (-TWO_POW_31..TWO_POW_31).contains(&f) {
        f as i32
    } else {
        i32::MIN
    }
}

/// 2³¹ as an f32 (exact): the bound of the i32 range in float conversions.
pub const TWO_POW_31: f32 = 2_147_483_648.0;

/// `hash`/`hash2`/`hash3` of point `p` (1 to 3 coordinates) for `channels`
/// outputs.
pub fn hash_point(p: &[f32], channels: usize) -> Vec<f32> {
    let cell: Vec<i32> = p.iter().map(|&x| lattice_coord(x)).collect();
    (0..channels)
        .map(|c| hash_to_unit(lattice_hash(&cell, c)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floored_int_division_and_modulo() {
        for a in -20..=20 {
            for b in [-7, -3, -1, 1, 2, 5] {
                let q = int_div(a, b);
                let r = int_mod(a, b);
                assert_eq!(a, q * b + r, "{a} {b}");
                assert!(r == 0 || (r < 0) == (b < 0), "{a} % {b} = {r}");
            }
        }
        assert_eq!(int_div(-7, 2), -4);
        assert_eq!(int_mod(-7, 2), 1);
        assert_eq!(int_div(7, 0), 0);
        assert_eq!(int_mod(7, 0), 0);
        assert_eq!(int_div(i32::MIN, -1), i32::MIN);
        assert_eq!(int_mod(i32::MIN, -1), 0);
    }

    #[test]
    fn conversions() {
        assert_eq!(float_to_int(f32::NAN), 0);
        assert_eq!(float_to_int(1e20), i32::MAX);
        assert_eq!(float_to_int(-1e20), i32::MIN);
        assert_eq!(float_to_int(-2.7), -2);
        assert_eq!(round_half_away(-2.5), -3.0);
        assert_eq!(round_half_away(2.5), 3.0);
        assert_eq!(float_mod(-0.25, 1.0), 0.75);
    }

    #[test]
    fn hash_is_in_unit_interval_and_channels_differ() {
        let mut sum = 0.0;
        for i in -500..500 {
            let h = hash_point(&[i as f32 + 0.5, 3.0], 3);
            for &x in &h {
                assert!((0.0..1.0).contains(&x));
            }
            assert_ne!(h[0], h[1]);
            sum += h[0];
        }
        let mean = sum / 1000.0;
        assert!((mean - 0.5).abs() < 0.05, "mean {mean}");
        // The same cell hashes the same wherever inside it the point lies.
        assert_eq!(hash_point(&[2.1, -3.9], 1), hash_point(&[2.9, -3.0001], 1));
    }
    /// The inverse of an odd `a` mod 2³² (Newton's iteration).
    fn inverse(a: u32) -> u32 {
        let mut x = a;
        for _ in 0..5 {
            x = x.wrapping_mul(2u32.wrapping_sub(a.wrapping_mul(x)));
        }
        x
    }

    /// The linear state repeats only along long lattice vectors: none with
    /// all components within ±1000 maps to 0 in 3D, nor any within ±30000
    /// on a pair of axes (the search solves for the last component).
    #[test]
    fn hash_state_has_no_short_period() {
        let [kx, ky, kz] = HASH_AXES;
        for (k0, k1) in [(kx, ky), (kx, kz), (ky, kz)] {
            let inv = inverse(k1);
            for a in 1..=30_000i32 {
                let b = (a as u32).wrapping_mul(k0).wrapping_neg().wrapping_mul(inv) as i32;
                assert!(b.unsigned_abs() > 30_000, "period ({a}, {b})");
            }
        }
        let inv = inverse(kz);
        for a in 0..=1000i32 {
            for b in -1000..=1000i32 {
                let partial = (a as u32)
                    .wrapping_mul(kx)
                    .wrapping_add((b as u32).wrapping_mul(ky));
                let c = partial.wrapping_neg().wrapping_mul(inv) as i32;
                assert!(
                    (a == 0 && b == 0) || c.unsigned_abs() > 1000,
                    "period ({a}, {b}, {c})"
                );
            }
        }
    }

    #[test]
    fn hash_seeds_differ_by_dimension_and_channel() {
        let mut seeds: Vec<u32> = (1..=3)
            .flat_map(|dims| (0..3).map(move |c| hash_seed(dims, c)))
            .collect();
        seeds.sort_unstable();
        seeds.dedup();
        assert_eq!(seeds.len(), 9);
        assert_ne!(hash_point(&[5.5], 1), hash_point(&[5.5, 0.0], 1));
        assert_ne!(hash_point(&[5.5, 2.0], 1), hash_point(&[5.5, 2.0, 0.0], 1));
    }

    /// Neighbouring cells and channels share no bits: over a 200×200
    /// block each output bit flips between neighbours (or between channels)
    /// with probability 1/2 within sampling error.
    #[test]
    fn hash_avalanches_between_neighbours() {
        let mut flips = [[0u32; 32]; 3];
        let mut n = 0u32;
        for y in -100..100 {
            for x in -100..100 {
                let h = lattice_hash(&[x, y, 7], 0);
                let pairs = [
                    lattice_hash(&[x + 1, y, 7], 0),
                    lattice_hash(&[x, y, 8], 0),
                    lattice_hash(&[x, y, 7], 1),
                ];
                for (count, other) in flips.iter_mut().zip(pairs) {
                    for (bit, c) in count.iter_mut().enumerate() {
                        *c += ((h ^ other) >> bit) & 1;
                    }
                }
                n += 1;
            }
        }
        for count in &flips {
            for &c in count {
                let p = f64::from(c) / f64::from(n);
                assert!((p - 0.5).abs() < 0.01, "bit flips with p = {p}");
            }
        }
    }

    #[test]
    fn lattice_coordinates_outside_i32_share_one_cell() {
        assert_eq!(lattice_coord(-0.5), -1);
        assert_eq!(lattice_coord(2.0), 2);
        assert_eq!(lattice_coord(-2_147_483_648.0), i32::MIN);
        assert_eq!(lattice_coord(2_147_483_520.0), 2_147_483_520);
        for x in [
            2_147_483_648.0,
            1e30,
            -2_147_483_904.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ] {
            assert_eq!(lattice_coord(x), i32::MIN, "{x}");
        }
    }
}
