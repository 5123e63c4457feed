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

/// One round of the lattice hash: a PCG-style LCG step followed by an
/// xorshift–multiply output permutation with *fixed* shifts (PCG proper uses a
/// data-dependent shift, which SIMD lanes cannot do cheaply).
pub fn hash_round(x: u32) -> u32 {
    let s = x.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let w = (s ^ (s >> 16)).wrapping_mul(0x7feb_352d);
    let w = (w ^ (w >> 15)).wrapping_mul(0x846c_a68b);
    w ^ (w >> 16)
}

/// The starting state of hash channel `c` (0, 1 or 2): `hash_round` of a
/// channel-specific seed. Back ends may use these as constants.
pub const HASH_SEEDS: [u32; 3] = [0x2c1b_3c6d, 0x297a_2d39, 0x3a8d_4e5f];

pub fn hash_seed(channel: usize) -> u32 {
    hash_round(HASH_SEEDS.get(channel).copied().unwrap_or(0))
}

/// The integer hash of a lattice point for one output channel:
/// `h = seed(c); for each coordinate k: h = hash_round(h ^ k)`.
pub fn lattice_hash(cell: &[i32], channel: usize) -> u32 {
    let mut h = hash_seed(channel);
    for &k in cell {
        h = hash_round(h ^ (k as u32));
    }
    h
}

/// Maps a hash to [0, 1) exactly: the top 24 bits as a fraction.
pub fn hash_to_unit(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// The lattice cell of a float coordinate: `int(floor(x))`.
pub fn lattice_coord(x: f32) -> i32 {
    float_to_int(x.floor())
}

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
}
