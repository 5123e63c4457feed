//! Hand-built test programs and their references in plain Rust f32.

use super::{FnBuilder, param};
use wrinkle_compiler::ir::{BinaryOp, Builtin, ConstValue, ExprId, Module, Param, Type};
use wrinkle_compiler::numeric;

/// Params of [`waves_module`]: amp, freq, octaves, center, tint.
#[derive(Clone, Debug)]
pub struct WavesParams {
    pub amp: f32,
    pub freq: f32,
    pub octaves: i32,
    pub center: [f32; 2],
    pub tint: [f32; 3],
}

impl WavesParams {
    pub fn defaults() -> Self {
        WavesParams {
            amp: 0.01,
            freq: 40.0,
            octaves: 3,
            center: [0.5, 0.5],
            tint: [0.2, 0.3, 0.6],
        }
    }

    pub fn values(&self) -> Vec<ConstValue> {
        vec![
            ConstValue::Float(vec![self.amp]),
            ConstValue::Float(vec![self.freq]),
            ConstValue::Int(self.octaves),
            ConstValue::Float(self.center.to_vec()),
            ConstValue::Float(self.tint.to_vec()),
        ]
    }

    pub fn params(&self) -> Vec<Param> {
        let names = ["amp", "freq", "octaves", "center", "tint"];
        names
            .iter()
            .zip(self.values())
            .map(|(name, value)| param(name, value))
            .collect()
    }
}

/// `F = amp * Σ_{k < octaves} ±sin(freq * (p·d_k) + k) / (k + 1)` with
/// `p = (u, v) - center`, `d_k = (cos k, sin k)`, the sign `-` for odd k;
/// `height_grad` returns `(F, F_u, F_v)` by the chain rule.
fn waves_function(name: &str, params: &[Param], gradient: bool) -> wrinkle_compiler::ir::Function {
    let ret_ty = if gradient { Type::Vec3 } else { Type::Float };
    let mut b = FnBuilder::entry(name, ret_ty).with_params(params);
    let f = b.local("f", Type::Float);
    let fu = b.local("fu", Type::Float);
    let fv = b.local("fv", Type::Float);
    let zero = b.float(0.0);
    for local in [f, fu, fv] {
        b.store(local, zero);
    }
    let u = b.u();
    let v = b.v();
    let center = b.declared_param(3);
    let cx = b.extract(center, 0);
    let cy = b.extract(center, 1);
    let px = b.sub(u, cx);
    let px = b.named(px, "px");
    let py = b.sub(v, cy);
    let start = b.int(0);
    let octaves = b.declared_param(2);
    b.for_range("k", start, octaves, |b, k| {
        let k_int = b.load(k);
        let kf = b.convert(k_int, Type::Float);
        let c = b.call(Builtin::Cos, &[kf]);
        let s = b.call(Builtin::Sin, &[kf]);
        let pc = b.mul(px, c);
        let ps = b.mul(py, s);
        let proj = b.add(pc, ps);
        let freq = b.declared_param(1);
        let scaled = b.mul(freq, proj);
        let phase = b.add(scaled, kf);
        let phase = b.named(phase, "phase");
        let amp = b.declared_param(0);
        let one = b.float(1.0);
        let k1 = b.add(kf, one);
        let weight = b.binary(BinaryOp::Div, amp, k1);
        let w = b.local("w", Type::Float);
        b.store(w, weight);
        let two = b.int(2);
        let parity = b.binary(BinaryOp::Mod, k_int, two);
        let one_i = b.int(1);
        let odd = b.binary(BinaryOp::Eq, parity, one_i);
        b.if_else(
            odd,
            |b| {
                let current = b.load(w);
                let negated = b.neg(current);
                b.store(w, negated);
            },
            |_| {},
        );
        let w_value = b.load(w);
        let sin_phase = b.call(Builtin::Sin, &[phase]);
        let term = b.mul(w_value, sin_phase);
        let f_now = b.load(f);
        let f_next = b.add(f_now, term);
        b.store(f, f_next);
        let cos_phase = b.call(Builtin::Cos, &[phase]);
        let wc = b.mul(w_value, cos_phase);
        let slope = b.mul(wc, freq);
        let du = b.mul(slope, c);
        let dv = b.mul(slope, s);
        let fu_now = b.load(fu);
        let fu_next = b.add(fu_now, du);
        b.store(fu, fu_next);
        let fv_now = b.load(fv);
        let fv_next = b.add(fv_now, dv);
        b.store(fv, fv_next);
    });
    let f_final = b.load(f);
    if gradient {
        let fu_final = b.load(fu);
        let fv_final = b.load(fv);
        let grad = b.compose(&[f_final, fu_final, fv_final]);
        b.finish(grad)
    } else {
        b.finish(f_final)
    }
}

/// `albedo = tint * (0.5 + 0.5 * hash3(vec3(8p, 1.5)))`.
fn waves_albedo(params: &[Param]) -> wrinkle_compiler::ir::Function {
    let mut b = FnBuilder::entry("albedo", Type::Vec3).with_params(params);
    let u = b.u();
    let v = b.v();
    let center = b.declared_param(3);
    let cx = b.extract(center, 0);
    let cy = b.extract(center, 1);
    let px = b.sub(u, cx);
    let py = b.sub(v, cy);
    let eight = b.float(8.0);
    let x = b.mul(px, eight);
    let y = b.mul(py, eight);
    let z = b.float(1.5);
    let point = b.compose(&[x, y, z]);
    let noise = b.call(Builtin::Hash3, &[point]);
    let half = b.float(0.5);
    let halves = b.splat(half, Type::Vec3);
    let scaled = b.mul(halves, noise);
    let shade = b.add(halves, scaled);
    let tint = b.declared_param(4);
    let rgb = b.mul(tint, shade);
    b.finish(rgb)
}

pub fn waves_module() -> Module {
    let params = WavesParams::defaults().params();
    Module {
        height: waves_function("height", &params, false),
        height_grad: waves_function("height_grad", &params, true),
        albedo: Some(waves_albedo(&params)),
        params,
    }
}

/// [`waves_module`]'s `(F, F_u, F_v)` in f32, operation for operation.
pub fn waves_reference(u: f32, v: f32, p: &WavesParams) -> [f32; 3] {
    let (mut f, mut fu, mut fv) = (0.0f32, 0.0f32, 0.0f32);
    let px = u - p.center[0];
    let py = v - p.center[1];
    for k in 0..p.octaves.clamp(0, 1024) {
        let kf = k as f32;
        let (c, s) = (kf.cos(), kf.sin());
        let phase = p.freq * (px * c + py * s) + kf;
        let mut w = p.amp / (kf + 1.0);
        if numeric::int_mod(k, 2) == 1 {
            w = -w;
        }
        f += w * phase.sin();
        let slope = w * phase.cos() * p.freq;
        fu += slope * c;
        fv += slope * s;
    }
    [f, fu, fv]
}

pub fn waves_albedo_reference(u: f32, v: f32, p: &WavesParams) -> [f32; 3] {
    let point = [(u - p.center[0]) * 8.0, (v - p.center[1]) * 8.0, 1.5];
    let noise = numeric::hash_point(&point, 3);
    std::array::from_fn(|c| p.tint[c] * (0.5 + 0.5 * noise[c]))
}

/// Blinn's normal, BRIEF's formula, in f32.
pub fn blinn_reference(
    n: [f32; 3],
    dpdu: [f32; 3],
    dpdv: [f32; 3],
    f_u: f32,
    f_v: f32,
) -> [f32; 3] {
    let dot = |a: [f32; 3], b: [f32; 3]| (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2];
    let normalize = |a: [f32; 3]| {
        let len = dot(a, a).sqrt();
        if len > 0.0 {
            a.map(|x| x / len)
        } else {
            [0.0; 3]
        }
    };
    let cross = |a: [f32; 3], b: [f32; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let nn = normalize(n);
    let area = dot(cross(dpdu, dpdv), cross(dpdu, dpdv)).sqrt();
    let cu = cross(nn, dpdu);
    let cv = cross(nn, dpdv);
    normalize(std::array::from_fn(|k| {
        (nn[k] * area - f_v * cu[k]) + f_u * cv[k]
    }))
}

/// One probe: three functions computing up to seven values from (u, v).
pub struct Probe {
    pub module: Module,
    /// The seven reference values: height, height_grad xyz, albedo xyz.
    pub reference: fn(f32, f32) -> [f32; 7],
    /// Which of the seven must match bit for bit (the rest: SPEC tolerance).
    pub exact: [bool; 7],
    /// Where to evaluate it.
    pub points: Vec<[f32; 2]>,
}

fn probe_module(
    height: impl FnOnce(&mut FnBuilder) -> ExprId,
    grad: impl FnOnce(&mut FnBuilder) -> [ExprId; 3],
    albedo: impl FnOnce(&mut FnBuilder) -> [ExprId; 3],
) -> Module {
    let mut b = FnBuilder::entry("height", Type::Float);
    let h = height(&mut b);
    let height = b.finish(h);
    let mut b = FnBuilder::entry("height_grad", Type::Vec3);
    let g = grad(&mut b);
    let g = b.compose(&g);
    let height_grad = b.finish(g);
    let mut b = FnBuilder::entry("albedo", Type::Vec3);
    let a = albedo(&mut b);
    let a = b.compose(&a);
    let albedo = b.finish(a);
    Module {
        params: Vec::new(),
        height,
        height_grad,
        albedo: Some(albedo),
    }
}

/// `for i in int(u)..int(v)`: the iteration count, the wrapping sum of
/// `i` and the last `i` (0 when none), as floats.
fn counting_loop(b: &mut FnBuilder) -> [ExprId; 3] {
    let (start, end) = ints(b);
    let count = b.local("count", Type::Int);
    let sum = b.local("sum", Type::Int);
    let last = b.local("last", Type::Int);
    let zero = b.int(0);
    for local in [count, sum, last] {
        b.store(local, zero);
    }
    b.for_range("i", start, end, |b, i| {
        let i = b.load(i);
        let current = b.load(count);
        let one = b.int(1);
        let next = b.add(current, one);
        b.store(count, next);
        let partial = b.load(sum);
        let total = b.add(partial, i);
        b.store(sum, total);
        b.store(last, i);
    });
    [count, sum, last].map(|local| {
        let value = b.load(local);
        as_float(b, value)
    })
}

fn ints(b: &mut FnBuilder) -> (ExprId, ExprId) {
    let u = b.u();
    let v = b.v();
    (b.convert(u, Type::Int), b.convert(v, Type::Int))
}

fn as_float(b: &mut FnBuilder, e: ExprId) -> ExprId {
    b.convert(e, Type::Float)
}

/// Probes of the semantics WGSL's builtins would get wrong.
pub fn semantic_probes() -> Vec<Probe> {
    vec![
        // Integer division family and conversions.
        Probe {
            module: probe_module(
                |b| {
                    let (a, c) = ints(b);
                    let q = b.binary(BinaryOp::Div, a, c);
                    as_float(b, q)
                },
                |b| {
                    let (a, c) = ints(b);
                    let r = b.binary(BinaryOp::Mod, a, c);
                    let r = as_float(b, r);
                    let u = b.u();
                    let v = b.v();
                    let m = b.binary(BinaryOp::Mod, u, v);
                    let round = b.call(Builtin::Round, &[u]);
                    [r, m, round]
                },
                |b| {
                    let (a, c) = ints(b);
                    let a_f = as_float(b, a);
                    let u = b.u();
                    let sign = b.call(Builtin::Sign, &[u]);
                    let prod = b.mul(a, c);
                    let prod = as_float(b, prod);
                    [a_f, sign, prod]
                },
            ),
            reference: |u, v| {
                let (a, c) = (numeric::float_to_int(u), numeric::float_to_int(v));
                [
                    numeric::int_div(a, c) as f32,
                    numeric::int_mod(a, c) as f32,
                    numeric::float_mod(u, v),
                    numeric::round_half_away(u),
                    a as f32,
                    numeric::float_sign(u),
                    a.wrapping_mul(c) as f32,
                ]
            },
            exact: [true, true, false, true, true, true, true],
            points: probe_points(),
        },
        // min/max by compare and select, pow, atan2, fract, int abs.
        Probe {
            module: probe_module(
                |b| {
                    let u = b.u();
                    let v = b.v();
                    b.call(Builtin::Pow, &[u, v])
                },
                |b| {
                    let u = b.u();
                    let v = b.v();
                    [
                        b.call(Builtin::Atan2, &[u, v]),
                        b.call(Builtin::Min, &[u, v]),
                        b.call(Builtin::Max, &[u, v]),
                    ]
                },
                |b| {
                    let u = b.u();
                    let v = b.v();
                    let fract = b.call(Builtin::Fract, &[u]);
                    let (a, _) = ints(b);
                    let abs = b.call(Builtin::Abs, &[a]);
                    let abs = as_float(b, abs);
                    let uv = b.compose(&[u, v]);
                    let n = b.call(Builtin::Normalize, &[uv]);
                    let nx = b.extract(n, 0);
                    [fract, abs, nx]
                },
            ),
            reference: |u, v| {
                let min = if v < u { v } else { u };
                let max = if v > u { v } else { u };
                let len = (u * u + v * v).sqrt();
                let nx = if len > 0.0 { u / len } else { 0.0 };
                [
                    u.powf(v),
                    u.atan2(v),
                    min,
                    max,
                    u - u.floor(),
                    numeric::float_to_int(u).wrapping_abs() as f32,
                    nx,
                ]
            },
            exact: [false, false, true, true, true, true, false],
            points: probe_points(),
        },
        // The lattice hash, bit for bit.
        Probe {
            module: probe_module(
                |b| {
                    let u = b.u();
                    b.call(Builtin::Hash, &[u])
                },
                |b| {
                    let u = b.u();
                    let v = b.v();
                    let w = b.add(u, v);
                    let p = b.compose(&[u, v, w]);
                    let h = b.call(Builtin::Hash3, &[p]);
                    [b.extract(h, 0), b.extract(h, 1), b.extract(h, 2)]
                },
                |b| {
                    let u = b.u();
                    let v = b.v();
                    let p = b.compose(&[u, v]);
                    let h = b.call(Builtin::Hash2, &[p]);
                    let h1 = b.call(Builtin::Hash, &[p]);
                    [b.extract(h, 0), b.extract(h, 1), h1]
                },
            ),
            reference: |u, v| {
                let h = numeric::hash_point(&[u], 1);
                let h3 = numeric::hash_point(&[u, v, u + v], 3);
                let h2 = numeric::hash_point(&[u, v], 2);
                let h1 = numeric::hash_point(&[u, v], 1);
                [h[0], h3[0], h3[1], h3[2], h2[0], h2[1], h1[0]]
            },
            exact: [true; 7],
            points: probe_points(),
        },
        // Trigonometry (polynomials in the back end) against Rust's libm.
        Probe {
            module: probe_module(
                |b| {
                    let u = b.u();
                    b.call(Builtin::Sin, &[u])
                },
                |b| {
                    let u = b.u();
                    [
                        b.call(Builtin::Cos, &[u]),
                        b.call(Builtin::Tan, &[u]),
                        b.call(Builtin::Atan, &[u]),
                    ]
                },
                |b| {
                    let u = b.u();
                    let v = b.v();
                    [
                        b.call(Builtin::Asin, &[v]),
                        b.call(Builtin::Acos, &[v]),
                        b.call(Builtin::Atan2, &[v, u]),
                    ]
                },
            ),
            reference: |u, v| {
                [
                    u.sin(),
                    u.cos(),
                    u.tan(),
                    u.atan(),
                    v.asin(),
                    v.acos(),
                    v.atan2(u),
                ]
            },
            exact: [false; 7],
            points: trig_points(),
        },
        // Loop trip counts, `clamp(b - a, 0, 1024)` without i32 overflow.
        Probe {
            module: probe_module(
                |b| {
                    let [count, _, _] = counting_loop(b);
                    count
                },
                counting_loop,
                |b| {
                    let (a, _) = ints(b);
                    let n = b.local("n", Type::Int);
                    let zero = b.int(0);
                    b.store(n, zero);
                    let three = b.int(3);
                    b.for_range("i", zero, three, |b, i| {
                        let start = b.load(i);
                        b.for_range("j", start, a, |b, _| {
                            let current = b.load(n);
                            let one = b.int(1);
                            let next = b.add(current, one);
                            b.store(n, next);
                        });
                    });
                    let n = b.load(n);
                    let n = as_float(b, n);
                    let zero = b.float(0.0);
                    [n, zero, zero]
                },
            ),
            reference: |u, v| {
                let (a, b) = (numeric::float_to_int(u), numeric::float_to_int(v));
                let trips = |a: i32, b: i32| (i64::from(b) - i64::from(a)).clamp(0, 1024) as i32;
                let count = trips(a, b);
                let (mut sum, mut last) = (0i32, 0i32);
                for k in 0..count {
                    sum = sum.wrapping_add(a.wrapping_add(k));
                    last = a.wrapping_add(k);
                }
                let nested: i32 = (0..3).map(|i| trips(i, a)).sum();
                [
                    count as f32,
                    count as f32,
                    sum as f32,
                    last as f32,
                    nested as f32,
                    0.0,
                    0.0,
                ]
            },
            exact: [true; 7],
            points: vec![
                [i32::MIN as f32, 3e9],
                [3e9, 3e9],
                [-2147483648.0, -2147483520.0],
                [2147483520.0, 3e9],
                [0.0, 2000.0],
                [5.0, 3.0],
                [-3.0, 4.0],
                [7.0, 7.0],
                [2.0, -5.0],
                [1500.0, -1500.0],
                [f32::NAN, 10.0],
            ],
        },
        // Exponentials and logarithms (the targets' builtins).
        Probe {
            module: probe_module(
                |b| {
                    let v = b.v();
                    b.call(Builtin::Exp, &[v])
                },
                |b| {
                    let u = b.u();
                    let v = b.v();
                    let au = b.call(Builtin::Abs, &[u]);
                    [
                        b.call(Builtin::Log, &[au]),
                        b.call(Builtin::Exp2, &[v]),
                        b.call(Builtin::Log2, &[au]),
                    ]
                },
                |b| {
                    let v = b.v();
                    [
                        b.call(Builtin::Sinh, &[v]),
                        b.call(Builtin::Cosh, &[v]),
                        b.call(Builtin::Tanh, &[v]),
                    ]
                },
            ),
            reference: |u, v| {
                [
                    v.exp(),
                    u.abs().ln(),
                    v.exp2(),
                    u.abs().log2(),
                    v.sinh(),
                    v.cosh(),
                    v.tanh(),
                ]
            },
            exact: [false; 7],
            points: exp_points(),
        },
    ]
}

/// u across several periods (up to ±300), v across [-1.1, 1.1], and the
/// special values.
pub fn trig_points() -> Vec<[f32; 2]> {
    let mut points = vec![
        [0.0, 0.0],
        [-0.0, -0.0],
        [f32::INFINITY, 1.0],
        [f32::NEG_INFINITY, -1.0],
        [f32::NAN, f32::NAN],
        [1.0, 0.5],
        [-1.0, -0.5],
        [1e-20, 1e-20],
        [std::f32::consts::FRAC_PI_2, 0.9999],
        [std::f32::consts::PI, -0.9999],
        [0.0, f32::INFINITY],
        [f32::INFINITY, f32::INFINITY],
        [f32::NEG_INFINITY, f32::INFINITY],
        [-0.0, 1.0],
        [-1.0, 0.0],
        [-1.0, -0.0],
    ];
    for k in 0..400 {
        let t = k as f32 / 399.0;
        let u = (t - 0.5) * 600.0 + 0.0137 * k as f32;
        let v = ((k * 37) % 221) as f32 / 100.0 - 1.1;
        points.push([u, v]);
        points.push([u * 0.01, v * 0.5]);
    }
    points
}

/// v in [-20, 20] for exp and the hyperbolics, |u| over many magnitudes.
pub fn exp_points() -> Vec<[f32; 2]> {
    let mut points = vec![
        [1.0, 0.0],
        [0.5, 0.5],
        [2.0, -0.5],
        [1e-3, 1e-3],
        [1e6, 15.0],
    ];
    for k in 0..200 {
        let t = k as f32 / 199.0;
        let v = (t - 0.5) * 40.0;
        let u = 10f32.powf((t - 0.5) * 12.0) * if k % 2 == 0 { 1.0 } else { -1.0 };
        points.push([u, v]);
    }
    points
}

/// Inputs for the semantic probes: signs, zero divisors, `MIN / -1`,
/// halves, out-of-range and non-finite conversions, negative bases.
pub fn probe_points() -> Vec<[f32; 2]> {
    let mut points = vec![
        [7.0, 2.0],
        [-7.0, 2.0],
        [7.0, -2.0],
        [-7.0, -2.0],
        [5.0, 0.0],
        [-5.0, 0.0],
        [0.0, 0.0],
        [-0.0, 0.0],
        [0.0, -0.0],
        [i32::MIN as f32, -1.0],
        [i32::MIN as f32, 1.0],
        [2.5, 3.0],
        [-2.5, -3.0],
        [0.5, 2.0],
        [-0.5, 2.0],
        [0.49999997, 1.0],
        [-0.49999997, 1.0],
        [1.5, 0.5],
        [3e9, 2.0],
        [-3e9, 2.0],
        [2147483520.0, 1.0],
        [2147483648.0, 1.0],
        [f32::NAN, 1.0],
        [f32::INFINITY, 1.0],
        [f32::NEG_INFINITY, -1.0],
        [-2.0, 3.0],
        [-2.0, 2.0],
        [-2.0, 0.5],
        [0.0, 3.0],
        [0.0, -2.0],
        [1.0, f32::NAN],
        [-1.0, f32::INFINITY],
        [f32::NAN, 0.0],
        [0.75, -1.25],
        [-0.3, 0.5],
        [123.456, -7.5],
        [-1e-3, 1e3],
        [46341.0, 46341.0],
    ];
    for i in -6..6 {
        for j in -6..6 {
            points.push([i as f32 * 0.73 + 0.1, j as f32 * 0.41 - 0.05]);
        }
    }
    points
}
