//! The benchmark shaders written by hand in plain Rust with std `f32` math:
//! `F` and its hand-derived gradient `(F, F_u, F_v)`, the code a user would
//! otherwise write. The noise shaders port the prelude's algorithms (the
//! lattice hash's constants and permutation from `wrinkle_compiler::numeric`,
//! the same gradients, octave rotation and feature points); params are their
//! defaults, as constants.
//! `jit.rs` checks every function against the JIT before timing it.

use wrinkle_compiler::numeric::{HASH_AXES, hash_permute, hash_seed};

/// The seeds of channels 0, 1, 2 for 2D and 3D points.
const SEEDS_2D: [u32; 3] = [hash_seed(2, 0), hash_seed(2, 1), hash_seed(2, 2)];
const SEEDS_3D: [u32; 3] = [hash_seed(3, 0), hash_seed(3, 1), hash_seed(3, 2)];

/// `int(floor(x))`.
#[inline]
fn cell(x: f32) -> i32 {
    x.floor() as i32
}

#[inline]
fn unit(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Channel `c` of the hash of the 2D lattice point `(x, y)`.
#[inline]
fn hash2d(x: i32, y: i32, c: usize) -> f32 {
    let state = (x as u32)
        .wrapping_mul(HASH_AXES[0])
        .wrapping_add((y as u32).wrapping_mul(HASH_AXES[1]));
    unit(hash_permute(state.wrapping_add(SEEDS_2D[c])))
}

/// Channel `c` of the hash of the 3D lattice point `(x, y, z)`.
#[inline]
fn hash3d(x: i32, y: i32, z: i32, c: usize) -> f32 {
    let state = (x as u32)
        .wrapping_mul(HASH_AXES[0])
        .wrapping_add((y as u32).wrapping_mul(HASH_AXES[1]))
        .wrapping_add((z as u32).wrapping_mul(HASH_AXES[2]));
    unit(hash_permute(state.wrapping_add(SEEDS_3D[c])))
}

/// `smoothstep(e0, e1, x)` and its derivative in `x`.
#[inline]
fn smoothstep(e0: f32, e1: f32, x: f32) -> (f32, f32) {
    let t = (x - e0) / (e1 - e0);
    let (t, dt) = if t <= 0.0 {
        (0.0, 0.0)
    } else if t >= 1.0 {
        (1.0, 0.0)
    } else {
        (t, 1.0 / (e1 - e0))
    };
    (t * t * (3.0 - 2.0 * t), 6.0 * t * (1.0 - t) * dt)
}

/// GLSL `mod`.
#[inline]
fn fmod(x: f32, y: f32) -> f32 {
    x - y * (x / y).floor()
}

pub fn ripples(u: f32, v: f32) -> [f32; 3] {
    const FREQ: f32 = 40.0;
    const AMP: f32 = 0.01;
    let (x, y) = (u - 0.5, v - 0.5);
    let d = (x * x + y * y).sqrt();
    let (d_u, d_v) = if d > 0.0 { (x / d, y / d) } else { (0.0, 0.0) };
    let (s, c) = (d * FREQ).sin_cos();
    let e = (-3.0 * d).exp();
    let rings = s * e;
    let rings_d = (FREQ * c - 3.0 * s) * e;
    let (s17, c17) = (v * 17.0).sin_cos();
    let (s13, c13) = (u * 13.0).sin_cos();
    let (sa, ca) = (u * 23.0 + c17).sin_cos();
    let (sb, cb) = (v * 19.0 + s13).sin_cos();
    let waves = sa * cb;
    let waves_u = ca * cb * 23.0 - sa * sb * (13.0 * c13);
    let waves_v = ca * cb * (-17.0 * s17) - sa * sb * 19.0;
    [
        AMP * (rings + 0.5 * waves),
        AMP * (rings_d * d_u + 0.5 * waves_u),
        AMP * (rings_d * d_v + 0.5 * waves_v),
    ]
}

pub fn bricks(u: f32, v: f32) -> [f32; 3] {
    const SX: f32 = 0.25;
    const SY: f32 = 0.1;
    const MORTAR: f32 = 0.08;
    const DEPTH: f32 = 0.01;
    let ratio = SX / SY;
    let (px, py) = (u / SX, v / SY);
    let row = py.floor();
    let x = px + 0.5 * fmod(row, 2.0);
    let (qx, qy) = (fmod(x, 1.0), py - row);
    // ex depends on u only, ey on v only.
    let (ex, ex_u) = if 1.0 - qx < qx {
        ((1.0 - qx) * ratio, -ratio / SX)
    } else {
        (qx * ratio, ratio / SX)
    };
    let (ey, ey_v) = if 1.0 - qy < qy {
        (1.0 - qy, -1.0 / SY)
    } else {
        (qy, 1.0 / SY)
    };
    let (e, e_u, e_v) = if ey < ex {
        (ey, 0.0, ey_v)
    } else {
        (ex, ex_u, 0.0)
    };
    let (face, face_d) = smoothstep(0.0, MORTAR, e);
    let (bevel, bevel_d) = smoothstep(MORTAR, 3.0 * MORTAR, e);
    let h_d = DEPTH * (0.7 * face_d + 0.3 * bevel_d);
    [DEPTH * (0.7 * face + 0.3 * bevel), h_d * e_u, h_d * e_v]
}

#[inline]
fn fade(t: f32) -> (f32, f32) {
    let t1 = t - 1.0;
    (
        t * t * t * (t * (t * 6.0 - 15.0) + 10.0),
        30.0 * t * t * t1 * t1,
    )
}

/// The prelude's 2D perlin and its gradient: `(n, dn/dx, dn/dy)`.
#[inline]
fn perlin(px: f32, py: f32) -> (f32, f32, f32) {
    let (ix, iy) = (px.floor(), py.floor());
    let (fx, fy) = (px - ix, py - iy);
    let (x0, y0, x1, y1) = (cell(ix), cell(iy), cell(ix + 1.0), cell(iy + 1.0));
    let grad = |x: i32, y: i32| {
        let (s, c) = (std::f32::consts::TAU * hash2d(x, y, 0)).sin_cos();
        (c, s)
    };
    let g00 = grad(x0, y0);
    let g10 = grad(x1, y0);
    let g01 = grad(x0, y1);
    let g11 = grad(x1, y1);
    let n00 = g00.0 * fx + g00.1 * fy;
    let n10 = g10.0 * (fx - 1.0) + g10.1 * fy;
    let n01 = g01.0 * fx + g01.1 * (fy - 1.0);
    let n11 = g11.0 * (fx - 1.0) + g11.1 * (fy - 1.0);
    let (ux, dux) = fade(fx);
    let (uy, duy) = fade(fy);
    let a = n00 + (n10 - n00) * ux;
    let b = n01 + (n11 - n01) * ux;
    let a_x = g00.0 + (g10.0 - g00.0) * ux + (n10 - n00) * dux;
    let a_y = g00.1 + (g10.1 - g00.1) * ux;
    let b_x = g01.0 + (g11.0 - g01.0) * ux + (n11 - n01) * dux;
    let b_y = g01.1 + (g11.1 - g01.1) * ux;
    // The prelude's 1.4142135.
    const S: f32 = std::f32::consts::SQRT_2;
    (
        S * (a + (b - a) * uy),
        S * (a_x + (b_x - a_x) * uy),
        S * (a_y + (b_y - a_y) * uy + (b - a) * duy),
    )
}

/// The prelude's 2D `fbm(p, octaves)` (lacunarity 2, gain 0.5, rotated
/// octaves) and its gradient in `p`.
#[inline]
fn fbm(px: f32, py: f32, octaves: u32) -> (f32, f32, f32) {
    const LACUNARITY: f32 = 2.0;
    let (mut qx, mut qy) = (px, py);
    // dq/dp, row-major.
    let mut j = [1.0f32, 0.0, 0.0, 1.0];
    let (mut amp, mut total, mut total_x, mut total_y, mut norm) = (1.0f32, 0.0, 0.0, 0.0, 0.0);
    for _ in 0..octaves {
        let (n, n_x, n_y) = perlin(qx, qy);
        total += amp * n;
        total_x += amp * (n_x * j[0] + n_y * j[2]);
        total_y += amp * (n_x * j[1] + n_y * j[3]);
        norm += amp.abs();
        let (rx, ry) = (0.8 * qx - 0.6 * qy, 0.6 * qx + 0.8 * qy);
        qx = LACUNARITY * rx + 19.31;
        qy = LACUNARITY * ry - 7.17;
        j = [
            LACUNARITY * (0.8 * j[0] - 0.6 * j[2]),
            LACUNARITY * (0.8 * j[1] - 0.6 * j[3]),
            LACUNARITY * (0.6 * j[0] + 0.8 * j[2]),
            LACUNARITY * (0.6 * j[1] + 0.8 * j[3]),
        ];
        amp *= 0.5;
    }
    (total / norm, total_x / norm, total_y / norm)
}

pub fn fbm6(u: f32, v: f32) -> [f32; 3] {
    let (f, f_x, f_y) = fbm(u * 4.0, v * 4.0, 6);
    [0.05 * f, 0.05 * 4.0 * f_x, 0.05 * 4.0 * f_y]
}

pub fn worley(u: f32, v: f32) -> [f32; 3] {
    const SCALE: f32 = 8.0;
    let (px, py) = (u * SCALE, v * SCALE);
    let (ix, iy) = (px.floor(), py.floor());
    let (fx, fy) = (px - ix, py - iy);
    // F1, F2 and their gradients in p.
    let (mut f1, mut g1, mut f2, mut g2) = (8.0f32, (0.0f32, 0.0f32), 8.0f32, (0.0f32, 0.0f32));
    for y in -1..2 {
        for x in -1..2 {
            let (ox, oy) = (x as f32, y as f32);
            let (cx, cy) = (cell(ix + ox + -271.0), cell(iy + oy + 173.0));
            let feature_x = 0.5 + 0.8 * (hash2d(cx, cy, 0) - 0.5);
            let feature_y = 0.5 + 0.8 * (hash2d(cx, cy, 1) - 0.5);
            let (dx, dy) = (ox + feature_x - fx, oy + feature_y - fy);
            let d = (dx * dx + dy * dy).sqrt();
            let gd = if d > 0.0 {
                (-dx / d, -dy / d)
            } else {
                (0.0, 0.0)
            };
            let (m, gm) = if d > f1 { (d, gd) } else { (f1, g1) };
            if m < f2 {
                (f2, g2) = (m, gm);
            }
            if d < f1 {
                (f1, g1) = (d, gd);
            }
        }
    }
    const K: f32 = 0.02;
    [
        K * (f2 - f1),
        K * SCALE * (g2.0 - g1.0),
        K * SCALE * (g2.1 - g1.1),
    ]
}

pub fn warp(u: f32, v: f32) -> [f32; 3] {
    let (px, py) = (u * 3.0, v * 3.0);
    let (w1, w1_x, w1_y) = fbm(px, py, 4);
    let (w2, w2_x, w2_y) = fbm(px + 5.2, py + 1.3, 4);
    let (f, f_x, f_y) = fbm(px + 1.5 * w1, py + 1.5 * w2, 4);
    // q = p + 1.5 w; dq/du and dq/dv with p = 3 (u, v).
    let (qx_u, qy_u) = (3.0 + 1.5 * 3.0 * w1_x, 1.5 * 3.0 * w2_x);
    let (qx_v, qy_v) = (1.5 * 3.0 * w1_y, 3.0 + 1.5 * 3.0 * w2_y);
    [
        0.05 * f,
        0.05 * (f_x * qx_u + f_y * qy_u),
        0.05 * (f_x * qx_v + f_y * qy_v),
    ]
}

/// The benchmark's user-written value noise and its gradient.
#[inline]
fn vnoise(px: f32, py: f32) -> (f32, f32, f32) {
    let (ix, iy) = (px.floor(), py.floor());
    let (fx, fy) = (px - ix, py - iy);
    let (wx, wx_d) = (fx * fx * (3.0 - 2.0 * fx), 6.0 * fx * (1.0 - fx));
    let (wy, wy_d) = (fy * fy * (3.0 - 2.0 * fy), 6.0 * fy * (1.0 - fy));
    let (x0, y0, x1, y1) = (cell(ix), cell(iy), cell(ix + 1.0), cell(iy + 1.0));
    let a = hash2d(x0, y0, 0);
    let b = hash2d(x1, y0, 0);
    let c = hash2d(x0, y1, 0);
    let d = hash2d(x1, y1, 0);
    let lo = a + (b - a) * wx;
    let hi = c + (d - c) * wx;
    (
        lo + (hi - lo) * wy,
        ((b - a) + ((d - c) - (b - a)) * wy) * wx_d,
        (hi - lo) * wy_d,
    )
}

pub fn hash(u: f32, v: f32) -> [f32; 3] {
    let (mut qx, mut qy) = (u * 16.0, v * 16.0);
    let (mut s, mut s_u, mut s_v) = (0.0f32, 0.0f32, 0.0f32);
    let (mut amp, mut scale) = (0.5f32, 16.0f32);
    for _ in 0..6 {
        let (n, n_x, n_y) = vnoise(qx, qy);
        s += amp * n;
        s_u += amp * scale * n_x;
        s_v += amp * scale * n_y;
        qx = qx * 2.0 + 1.7;
        qy = qy * 2.0 + 9.2;
        scale *= 2.0;
        amp *= 0.5;
    }
    let (cx, cy) = (cell(u * 512.0), cell(v * 512.0));
    let sparkle = hash3d(cx, cy, 1, 0) * hash3d(cx, cy, 1, 1) * hash3d(cx, cy, 1, 2);
    [0.01 * s + 0.001 * sparkle, 0.01 * s_u, 0.01 * s_v]
}
