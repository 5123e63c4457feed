"""Python mirrors of the corpus programs (one function per .bump file).

Each mirror follows its .bump line by line; `P` holds the param values
(defaults overridden by the eval line). Points are chosen away from the jumps
of floor/step/... by much more than the driver's finite-difference step, and
kinks are listed separately (flagged `kink`).
"""

# mark_bug(func, "what is wrong", pick=N) flags cases as known compiler bugs.
from registry import Case, cases, mark_bug, picks, program  # noqa: F401
import math

from wref import *  # noqa: F401,F403

# Generic points: away from integers and halves after the programs' scalings.
A = (0.3137, 0.7261)
B = (0.8213, 0.2119)
C = (-0.4411, 1.6127)
PTS = [A, B, C]


def weigh(p):
    return wsum(p)


# ---------------------------------------------------------------- builtins_arith


@program("builtins_arith.bump", {"pick": 0})
def builtins_arith(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    x = 4.0 * u - 2.0
    p2 = vec(x, 3.0 * v - 1.5)
    p3 = vec(x * v, 2.5 * u - const(1.7) * v, -x - 0.25)
    p4 = vec(p2, p3.sw("yz")) * 1.75
    def each(f):
        return f(x) + weigh(f(p2)) + weigh(f(p3)) + weigh(f(p4))
    if pick == 0:
        return each(abs_)
    if pick == 1:
        return each(sign) + u
    if pick == 2:
        return each(floor)
    if pick == 3:
        return each(ceil)
    if pick == 4:
        halves = weigh(round_(vec(2.5, -2.5, const(0.49999997), -0.5)))
        return each(round_) + halves
    if pick == 5:
        return each(trunc)
    if pick == 6:
        return each(fract)
    return to_float(3 + 10 * -1 + 100 * 0 + 1000 * 4) + v


picks(builtins_arith, [(k, PTS) for k in range(8)], [(0, 0.5, 0.5), (1, 0.5, 0.5), (6, 0.5, 0.5)])


# ---------------------------------------------------------------- builtins_minmax


@program("builtins_minmax.bump", {"pick": 0})
def builtins_minmax(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    x = 4.0 * u - 2.0
    y = 3.0 * v - 1.5
    a3 = vec(x, y, x * y)
    b3 = vec(y, 0.5 * x + 0.25, 1.0 - y)
    a4 = vec(a3, u - v)
    b4 = vec(b3, 0.1)
    if pick == 0:
        return (min_(x, y) + min_(x, 0.25) + weigh(min_(a3, b3)) + weigh(min_(a3, 0.1))
                + weigh(min_(0.1, a3)) + weigh(min_(a4, b4)) + weigh(min_(a3.sw("xy"), b3.sw("zx"))))
    if pick == 1:
        return (max_(x, y) + max_(x, 0.25) + weigh(max_(a3, b3)) + weigh(max_(a3, 0.1))
                + weigh(max_(0.1, a3)) + weigh(max_(a4, b4)) + weigh(max_(a3.sw("xy"), b3.sw("zx"))))
    if pick == 2:
        return (clamp(x, -0.5, 0.5) + weigh(clamp(a3, 0.0, 1.0)) + weigh(clamp(a3, b3 - 1.0, b3 + 1.0))
                + weigh(clamp(a4, -1.0, b4 * b4 - 0.5)) + weigh(clamp(a3.sw("xy"), vec(-0.3, 0.2), 0.6)))
    if pick == 3:
        return (saturate(x) + saturate(0.3 * x + 0.5) + weigh(saturate(a3)) + weigh(saturate(a4 * 0.5 + 0.5))
                + weigh(saturate(b3.sw("xy"))))
    if pick == 4:
        return (mix(x, y, u) + mix(1.0, 3.0, 0.75) + weigh(mix(a3, b3, v)) + weigh(mix(a3, b3, b3 * 0.5))
                + weigh(mix(a4, splat(2.0, 4), 0.25)) + weigh(mix(0.5, a3.sw("xy"), v))
                + weigh(mix(a3.sw("xy"), 2.0, u)))
    if pick == 5:
        return (step(0.5, v) + 2.0 * step(x, y) + weigh(step(0.5, a3)) + weigh(step(a3, b3))
                + weigh(step(a3, 0.0)) + weigh(step(a4, b4)) + weigh(step(vec(0.0, 1.0), b3.sw("xy"))) + u)
    if pick == 6:
        return (smoothstep(0.0, 1.0, u) + smoothstep(-1.0, 2.0, x) + weigh(smoothstep(-2.0, 2.0, a3))
                + weigh(smoothstep(b3 - 2.0, b3 + 2.0, a3)) + weigh(smoothstep(0.0, 1.0, a4))
                + weigh(smoothstep(vec(-1.0, -2.0), 2.5, b3.sw("xz"))))
    if pick == 7:
        return (mod(x, 0.75) + mod(-x, -0.7) + weigh(mod(a3, 0.6)) + weigh(mod(a3, b3 * b3 + 1.0))
                + weigh(mod(a4, vec(0.3, -0.45, 1.1, 0.07))) + weigh(mod(2.0, b3.sw("xy") + 3.0))
                + to_float(imod(-7, 3)))
    return fma(x, y, u) + weigh(fma(a3, b3, 0.5)) + weigh(fma(a4, 2.0, a4)) + weigh(fma(0.5, a3.sw("yz"), b3.sw("xy")))


picks(builtins_minmax, [(k, PTS) for k in range(9)])


# ---------------------------------------------------------------- builtins_powers


@program("builtins_powers.bump", {"pick": 0})
def builtins_powers(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    x = 4.0 * u - 2.0
    q3 = vec(u + 1.0, v + 0.5, u * v + 2.0)
    q4 = vec(q3, u * u + 0.25)
    s3 = vec(0.5 * x, 0.3 * v - 0.2, u - v)
    if pick == 0:
        return sqrt(q3[0]) + weigh(sqrt(q3)) + weigh(sqrt(q4)) + weigh(sqrt(q3.sw("yz")))
    if pick == 1:
        return inversesqrt(q3[0]) + weigh(inversesqrt(q3)) + weigh(inversesqrt(q4)) + weigh(inversesqrt(q3.sw("zx")))
    if pick == 2:
        return exp(x) + weigh(exp(s3)) + weigh(exp(q4 * 0.5)) + weigh(exp(s3.sw("xy")))
    if pick == 3:
        return exp2(x) + weigh(exp2(s3)) + weigh(exp2(q4 * 0.5)) + weigh(exp2(s3.sw("zy")))
    if pick == 4:
        return log(q3[0]) + weigh(log(q3)) + weigh(log(q4)) + weigh(log(q3.sw("xy")))
    if pick == 5:
        return log2(q3[0]) + weigh(log2(q3)) + weigh(log2(q4)) + weigh(log2(q3.sw("yx")))
    if pick == 6:
        return (pow_(q3[0], 2.5) + weigh(pow_(q3, 2.0)) + weigh(pow_(q3, q3.sw("yzx"))) + weigh(pow_(2.0, s3))
                + pow_(q3[1], -1.5) + weigh(pow_(q4, vec(0.5, 1.5, -0.5, 3.0))))
    return (pow_(x, 3.0) + pow_(x, 2.0) + pow_(-2.0, 3.0) + pow_(q3[0], 0.0) + pow_(x, 0.0) + pow_(x, -1.0)
            + weigh(pow_(s3, 3.0)) + weigh(pow_(vec(-2.0, -3.0), vec(2.0, -2.0))))


picks(builtins_powers, [(k, PTS) for k in range(8)])


# ---------------------------------------------------------------- builtins_trig


@program("builtins_trig.bump", {"pick": 0})
def builtins_trig(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    x = 4.0 * u - 2.0
    t3 = vec(0.9 * u - 0.3, 0.5 * v - 0.4, 0.3 * u * v)
    t4 = vec(t3, 0.7 * u - 0.2 * v)
    uv2 = vec(u, v)
    if pick == 0:
        return sin(x) + weigh(sin(t3 * 5.0)) + weigh(sin(t4)) + weigh(sin(uv2 * 9.0))
    if pick == 1:
        return cos(x) + weigh(cos(t3 * 5.0)) + weigh(cos(t4)) + weigh(cos(uv2 * 9.0))
    if pick == 2:
        return tan(0.5 * x) + weigh(tan(t3)) + weigh(tan(t4 * 1.5)) + weigh(tan(t3.sw("zy")))
    if pick == 3:
        return asin(t3[0]) + weigh(asin(t3)) + weigh(asin(t4)) + weigh(asin(t3.sw("yx")))
    if pick == 4:
        return acos(t3[0]) + weigh(acos(t3)) + weigh(acos(t4)) + weigh(acos(t3.sw("xz")))
    if pick == 5:
        return atan(x) + weigh(atan(t3 * 4.0)) + weigh(atan(t4)) + weigh(atan(vec(x, 3.0 * v)))
    if pick == 6:
        return (atan2(v - 0.5, u - 0.5) + atan2(x, -1.5) + weigh(atan2(t3, t3.sw("yzx") + 0.05))
                + weigh(atan2(t4, vec(-0.5, 0.5, -1.0, 2.0))) + weigh(atan2(vec(-1.0, 1.0), t3.sw("xy") - 0.9)))
    if pick == 7:
        return sinh(x) + weigh(sinh(t3 * 3.0)) + weigh(sinh(t4)) + weigh(sinh(uv2))
    if pick == 8:
        return cosh(x) + weigh(cosh(t3 * 3.0)) + weigh(cosh(t4)) + weigh(cosh(uv2))
    if pick == 9:
        return tanh(x) + weigh(tanh(t3 * 3.0)) + weigh(tanh(t4)) + weigh(tanh(uv2))
    if pick == 10:
        return radians(x * 90.0) + weigh(radians(t3 * 180.0)) + weigh(radians(t4)) + radians(180.0)
    return degrees(x) + weigh(degrees(t3)) + weigh(degrees(t4)) + degrees(const(3.14159265))


picks(builtins_trig, [(k, PTS) for k in range(12)])


# ---------------------------------------------------------------- builtins_geometry


@program("builtins_geometry.bump", {"pick": 0})
def builtins_geometry(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    x = 4.0 * u - 2.0
    a2 = vec(u, v) - 0.5
    b2 = vec(v * v, 1.0 - u)
    a3 = vec(a2, u * v - 0.1)
    b3 = vec(0.3 - v, 2.0 * u, 0.5)
    a4 = vec(a3, sin(2.0 * u))
    b4 = vec(b3.sw("zxy"), v - 0.25)
    if pick == 0:
        return dot(x, v) + dot(a2, b2) + 2.0 * dot(a3, b3) + 5.0 * dot(a4, b4) + dot(a3, vec(1.0, 2.0, 3.0))
    if pick == 1:
        return length(x) + length(a2) + 2.0 * length(a3) + 5.0 * length(a4) + length(vec(3.0, 4.0, 12.0))
    if pick == 2:
        return (distance(x, v) + distance(a2, b2) + 2.0 * distance(a3, b3) + 5.0 * distance(a4, b4)
                + distance(vec(1.0, 2.0), vec(4.0, 6.0)))
    if pick == 3:
        return (normalize(x) + weigh(normalize(a2)) + weigh(normalize(a3)) + weigh(normalize(a4))
                + weigh(normalize(b3 - a3)) + normalize(-3.5) + u)
    return weigh(cross(a3, b3)) + weigh(cross(b3, a3)) * 0.5 + weigh(cross(vec(1.0, 0.0, 0.0), vec(0.0, 1.0, 0.0)))


picks(builtins_geometry, [(k, PTS) for k in range(5)])


# ---------------------------------------------------------------- builtins_hash


@program("builtins_hash.bump", {"pick": 0, "scale": 7.3})
def builtins_hash(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    p = vec(u, v) * P["scale"] - 3.1
    q = vec(p, u * 2.7 - v * 11.3)
    if pick == 0:
        return hash_(p[0]) + 3.0 * hash_(p) + 7.0 * hash_(q) + 0.125 * u
    if pick == 1:
        return weigh(hash2(p[1])) + 10.0 * weigh(hash2(p)) + 100.0 * weigh(hash2(q)) + 0.125 * u
    if pick == 2:
        return weigh(hash3(q[2])) + 10.0 * weigh(hash3(p)) + 100.0 * weigh(hash3(q)) + 0.125 * u
    if pick == 4:
        return (hash_(vec(3.0e9, -5.0e9)) + 3.0 * hash_(-1.0e30)
                + 7.0 * hash_(vec(2147483520.0, 2147483648.0))
                + weigh(hash3(vec(-2147483904.0, 0.5, 1.0e20))) + 0.125 * u)
    return (hash_(vec(1.0e6, -3.0e6)) + 3.0 * hash_(vec(-1.0, 0.0, 1.0)) + 7.0 * hash_(-0.5)
            + weigh(hash3(vec(123456.0, -654321.0))) + 0.125 * u)


picks(builtins_hash, [(k, PTS) for k in range(5)])
cases(builtins_hash, (0.3137, 0.7261, {"pick": 0, "scale": 23.9}), (0.8213, 0.2119, {"pick": 2, "scale": 41.3}))


# ---------------------------------------------------------------- operators


@program("operators.bump", {"pick": 0})
def operators(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    a = 4.0 * u - 2.0
    b = 3.0 * v - 1.5
    p = vec(a, b, u * v)
    q = vec(b, 0.5, a - b)
    if pick == 0:
        return (a + b * u - v / (b + 3.0) - a * b / (1.0 + u * u) + -a - -b + 2.0 - 1.0 - 0.5
                + a / 2.0 / (u + 3.0) + a * 2.0 * v - lift(8.0) / 4.0 / 2.0)
    if pick == 1:
        r = (p + q * 2.0 - 1.0 + 0.5 * p - q / 4.0 + (1.0 - p) * u + p / (q * q + 1.0)
             + 2.0 / (p * p + 1.0) - -q + p * q)
        return r[0] + 3.0 * r[1] + 7.0 * r[2]
    if pick == 2:
        m = a % 0.7 + -a % 0.7 + a % -0.7 + b % (u + 2.0) + a * 2.0 % 0.7
        mv = p % 0.3 + (q + 5.0) % vec(0.4, -0.9, 1.3) + 2.0 % (q * q + 1.5)
        return m + mv[0] + 3.0 * mv[1] + 7.0 * mv[2]
    if pick == 3:
        lt, le, gt, ge = a < b, a <= b, a > b, a >= b
        s = 0.0
        s += 1.0 if lt else 0.0
        s += 2.0 if le else 0.0
        s += 4.0 if gt else 0.0
        s += 8.0 if ge else 0.0
        s += 16.0 if (a.eq(a) and a.ne(b)) else 0.0
        s += 32.0 if (lt or gt) else 0.0
        s += 64.0 if not lt else 0.0
        s += 128.0 if lt == le else 0.0
        s += 256.0 if lt != gt else 0.0
        s += 512.0 if (True or (False and False)) else 0.0
        s += 1024.0 if ((True or False) and False) else 0.0
        s += 2048.0 if ((not (lt and gt)) or False) else 0.0
        s += 4096.0 if ((a - 1.0 < b * 2.0) == True) else 0.0  # noqa: E712
        s = D(s)
        return s + u * s
    n = -p
    return n[0] + 3.0 * n[1] + 7.0 * n[2] - -u


picks(operators, [(k, PTS) for k in range(5)])


# ---------------------------------------------------------------- nonfinite


@program("nonfinite.bump", {"pick": 0})
def nonfinite(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    nan = D(NAN)
    if pick == 10:
        return min_(u, nan) + 3.0 * max_(v, nan)
    if pick == 11:
        return min_(nan, u) + v
    if pick == 12:
        return u + sign(nan) + step(nan, v) + step(v, nan)
    if pick == 13:
        return v + D(NAN)  # clamp(NaN, 0, 1)
    if pick == 14:
        # max(x, NaN) = x, so clamp(x, NaN, hi) = min(x, hi); min(x, NaN) = x.
        return min_(max_(u, nan), 2.0) + 3.0 * min_(max_(v, -1.0), nan)
    if pick == 15:
        return u + INF  # C99 pow(-inf, 0.5) = +inf
    if pick == 16:
        return v - INF  # C99 pow(-0, -1) = -inf
    k = [INF, -INF, NAN, NAN, -INF, NAN, NAN, INF, INF, NAN][pick]
    # Every constant is constant: tangent 0 whatever its value.
    return (v if pick in (1, 5, 7, 9) else u) + k


picks(nonfinite, [(k, [A]) for k in range(17)])


# ---------------------------------------------------------------- int_literals


@program("int_literals.bump", {"pick": 0})
def int_literals(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]

    def twice(x):
        return 2 * lift(x)

    def scaled(p, k):
        return p * k

    if pick == 0:
        p = vec(u, v) * 3 + 1 - 2 * vec(v, u) / 4
        return u * 2 + 1 - 3 / (u + 2) + p[0] + 5 * p[1] + 3 * v - -2 * u + u * 5
    if pick == 1:
        s = 0.0
        s += 1.0 if u < 1 else 0.0
        s += 2.0 if 0 > v.v else 0.0
        s += 4.0 if u >= -1 else 0.0
        s += 8.0 if v.ne(0) else 0.0
        s += 16.0 if 2 <= (u * 10).v else 0.0
        return D(s) * (u + v)
    if pick == 2:
        c = clamp(vec(u, v) * 4 - 1, 0, 1)
        return (pow_(u + 1, 2) + clamp(u * 3, 0, 1) + mix(0, 1, v) + max_(u, 0) + atan2(1, u + 2)
                + smoothstep(0, 1, v) + step(1, v + 0.5) + twice(3) + c[0] + 3 * c[1] + min_(v, 1) + mod(u, 1)
                + dot(scaled(vec(1, 2), 3), vec(u, v)))
    if pick == 3:
        a = vec(1, 2, u)
        b = splat(0, 2)
        c = vec(u, 1, -2, 3)
        d = vec(vec(4, v), 5)
        return (a[0] + 3 * a[1] + 7 * a[2] + b[0] + b[1] + c[0] + 3 * c[1] + 7 * c[2] + 13 * c[3]
                + d[0] + d[1] * 3 + d[2] * 7)
    if pick == 4:
        x = lift(1)
        y = lift(-2)
        y = y + 3
        y = y * 2
        z = lift(3)
        z = z - 1
        z = z / 4
        w = vec(u, v)
        w = w.set(0, 2)
        w = w.set(1, w[1] + 1)
        return x + y * u + z * v + w[0] * u + w[1] * 3
    if pick == 5:
        if u > 0.9:
            return lift(1)
        t = lift(-1) if u < 0.0 else u
        w = lift(2) if v > 0.5 else v
        return t + w * 3 + (lift(1) if u > 0.5 else lift(0.25)) + 1
    if pick == 6:
        return u * idiv(7, 2) + v * imod(-7, 3) + idiv(1 - 8, 2) * u
    return lift(1)


picks(int_literals, [(k, PTS) for k in range(8)])
cases(int_literals, (0.95, 0.3, {"pick": 5}), (0.6, 0.4, {"pick": 5}))


# ---------------------------------------------------------------- int_semantics


@program("int_semantics.bump", {"pick": 0, "a": 7, "b": -3, "zero": 0})
def int_semantics(u, v, P):
    u, v = uv(u, v)
    pick, a, b, zero = P["pick"], P["a"], P["b"], P["zero"]
    BIG = 2147483647
    i = to_int(floor(u * 8.0))
    if pick == 0:
        return (to_float(idiv(a, b)) + 10.0 * to_float(imod(a, b)) + 100.0 * to_float(idiv(-a, -b))
                + 1000.0 * to_float(imod(-a, -b)) + 10000.0 * to_float(idiv(-a, b))
                + 100000.0 * to_float(imod(-a, b)) + u)
    if pick == 1:
        big = wrap(BIG - 7 + a)
        mn = wrap(-big - 1)
        s = to_float(imod(wrap(big + a), 1000)).v + 1000.0 * to_float(imod(wrap(big * 3), 1000)).v
        s += 1.0e6 if wrap(big + 1) == mn else 0.0
        s += 2.0e6 if wrap(-mn) == mn else 0.0
        s += 4.0e6 if wrap(mn - 1) == big else 0.0
        s += 8.0e6 if idiv(wrap(BIG + 1), 65536) == -32768 else 0.0
        return D(s) + v
    if pick == 2:
        mn = wrap(-BIG - 1)
        m1 = wrap(b + 2)
        s = (to_float(idiv(a, zero)).v + 2.0 * to_float(imod(a, zero)).v + 4.0 * to_float(idiv(b, a - 7)).v
             + 8.0 * to_float(imod(b, a - 7)).v)
        s += 16.0 if idiv(mn, m1) == mn else 0.0
        s += 32.0 if imod(mn, m1) == 0 else 0.0
        s += 64.0 if (idiv(a, 0) == 0 and imod(a, 0) == 0) else 0.0
        return D(s) + u
    if pick == 3:
        j = wrap(i * i - 3 * i)
        return to_float(idiv(j, 2)) + 10.0 * to_float(imod(j, 3)) + 100.0 * to_float(i) + u * to_float(j)
    if pick == 4:
        def isign(x):
            return (x > 0) - (x < 0)
        return (to_float(abs(b)) + 10.0 * to_float(isign(b)) + 100.0 * to_float(min(a, b))
                + 1000.0 * to_float(max(a, b)) + 10000.0 * to_float(min(max(i, 2), 4))
                + 100000.0 * to_float(isign(zero)) + to_float(wrap(abs(-BIG - 1))) / 4294967296.0)
    if pick == 5:
        k = wrap(a - b) if a > b else wrap(b - a)
        m = wrap(i * 10) if i >= 3 else wrap(-i)
        return to_float(k) + 100.0 * to_float(m) + v * to_float(wrap(k + m))
    if pick == 6:
        ok = 0
        for n in range(-9, 10):
            for d in range(-4, 5):
                if n == idiv(n, d) * d + imod(n, d) or d == 0:
                    ok += 1
        return to_float(ok) + u
    if pick == 7:
        n = idiv(wrap(-a), 2)
        m = wrap(wrap(a - 10) * b)
        w = wrap(BIG + a)
        return to_float(n) + 100.0 * to_float(m) + to_float(imod(w, 1000)) * 10000.0 + u
    return to_float(wrap(a * 1000003 + b)) * 0.001 + u


picks(int_semantics, [(k, PTS) for k in range(9)])
cases(
    int_semantics,
    (0.3137, 0.7261, {"pick": 0, "a": -11, "b": 4}),
    (0.3137, 0.7261, {"pick": 0, "a": 12, "b": 4}),
    (0.3137, 0.7261, {"pick": 1, "a": 100}),
    (0.3137, 0.7261, {"pick": 2, "a": -5, "b": -1, "zero": 0}),
    (0.3137, 0.7261, {"pick": 4, "a": -2, "b": 9, "zero": 5}),
    (0.3137, 0.7261, {"pick": 8, "a": 9999, "b": -12345}),
    (0.3137, 0.7261, {"pick": 7, "a": -9, "b": 4}),
)


# ---------------------------------------------------------------- conversions


@program("conversions.bump", {"pick": 0, "big": 16777217})
def conversions(u, v, P):
    u, v = uv(u, v)
    pick, big = P["pick"], P["big"]
    nan = D(NAN)
    if pick == 0:
        return to_float(to_int(nan)) + to_float(to_int(NAN)) + u
    if pick == 1:
        hi = to_int((u * 1.0e20).v)
        lo = to_int((-1.0e20 * u).v)
        s = 0.0
        s += 1.0 if hi == 2147483647 else 0.0
        s += 2.0 if lo == -2147483648 else 0.0
        s += 4.0 if to_int(1.0e20) == 2147483647 else 0.0
        s += 8.0 if to_int(-INF) == -2147483648 else 0.0
        s += 16.0 if to_int(INF) == 2147483647 else 0.0
        return D(s) + to_float(hi) / 65536.0 + v
    if pick == 2:
        return (to_float(to_int(-2.7)) + 10.0 * to_float(to_int(2.7)) + 100.0 * to_float(to_int(-0.5))
                + 1000.0 * to_float(to_int(u * 10.0)) + 10000.0 * to_float(to_int(-7.0 * v)) + u)
    if pick == 3:
        return (to_float(big) - 16777216.0 + to_float(big + 2) - 16777218.0
                + to_float(2147483647) / lift(2147483648.0) + v)
    if pick == 4:
        return (to_float(True) + 2.0 * to_float(False) + 4.0 * to_float(1) + 8.0 * to_float(0)
                + 16.0 * to_float(u > 0.5) + 32.0 * to_float(v > 0.5) + u)
    if pick == 5:
        return to_float(idiv(-7, 2)) + u
    return to_float(to_int(u * 10.0)) * 0.1 + u * u


picks(conversions, [(k, PTS) for k in range(7)])
cases(conversions, (0.3137, 0.7261, {"pick": 3, "big": 33554435}))


# ---------------------------------------------------------------- swizzles


@program("swizzles.bump", {"pick": 0})
def swizzles(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    p = vec(u, v, u * v, u - 2.0 * v)
    if pick == 0:
        return (p[0] + 3.0 * p[1] + 7.0 * p[2] + 13.0 * p[3] + weigh(p.sw("yx")) + weigh(p.sw("wzy"))
                + weigh(p.sw("wzyx")) + weigh(p.sw("xxxx")) + weigh(p.sw("zw")) + weigh(p.sw("yyx")))
    if pick == 1:
        c = vec(0.25, u, v * v, 2.0)
        return (c.sw("r") + 3.0 * c.sw("g") + 7.0 * c.sw("b") + 13.0 * c.sw("a") + weigh(c.sw("bgr"))
                + weigh(c.sw("abgr")) + weigh(c.sw("ga")) + weigh(c.sw("rrg")))
    if pick == 2:
        return (weigh((p * 2.0 + 1.0).sw("zx")) + weigh(p.sw("wzyx").sw("yx")) + vec(u, v, 5.0)[2]
                + weigh(vec(u, v).sw("yxy")) + (p.sw("xy") * p.sw("zw"))[1]
                + weigh(normalize(p.sw("xyz") + 1.0).sw("zy")))
    if pick == 3:
        a = vec(u, v)
        a = a.set(0, a[1] * 2.0)
        a = a.set(1, a[1] + u)
        b = vec(u, v, 1.0)
        b = b.set(2, b[2] - v)
        b = b.set(0, b[0] * 3.0)
        b = b.set(1, b[1] / 2.0)
        b = b.set(1, b[1] + b[0])
        c = splat(0.0, 4)
        c = c.set(3, u)
        c = c.set(0, c[3] * c[3])
        c = c.set(2, c[2] + (c[0] + v))
        c = c.set(1, c[1] - 1.0)
        d = vec(1.0, 2.0, 3.0, 4.0)
        d = d.set(1, u)
        d = d.set(3, d[3] * v)
        d = d.set(0, d[0] + d[1])
        return weigh(a) + weigh(b) + weigh(c) + weigh(d)
    q = vec(u, v, 0.0)
    for k in range(0, 3):
        if k == 1:
            q = q.set(2, q[2] + q[0] * q[1])
        else:
            q = q.set(0, q[0] + 0.5 * v)
    return weigh(q)


picks(swizzles, [(k, PTS) for k in range(5)])


# ---------------------------------------------------------------- control_flow


def cf_band(x):
    if x < 0.2:
        return x * x
    if x < 0.5:
        return 2.0 * x
    if x < 0.8:
        return sin(x)
    return 1.0 - x


@program("control_flow.bump")
def control_flow(u, v, P):
    u, v = uv(u, v)
    t = -u if u < 0.0 else (u * u if u < 0.5 else 3.0 * u)
    w = vec(v, 1.0) if v > 1.0 else vec(1.0, v * v)
    s = t + w[0] * 3.0 + w[1]
    if u > v:
        if v > 0.5:
            s = s + 10.0 * u
        else:
            s = s - v * v
    else:
        s = s + cf_band(v - u) + cf_band(u * v + 0.3)
    if u > 10.0:
        s = lift(0.0)
    return s + cf_band(u) + (v if u < v else u) * 1.0


cases(control_flow, A, B, C, (0.1, 0.05), (0.6, 0.55), (0.7, 0.1), (0.15, 0.9), (0.35, 0.45), (0.9, 0.3), (-0.3, 1.3))


# ---------------------------------------------------------------- loops


def loop_range(a, b):
    """`for i in a..b`: clamp(b - a, 0, 1024) iterations from a (no overflow)."""
    n = min(max(b - a, 0), 1024)
    return [a + k for k in range(n)]


@program("loops.bump", {"pick": 0, "start": 0, "end": 5})
def loops(u, v, P):
    u, v = uv(u, v)
    pick, start, end = P["pick"], P["start"], P["end"]
    if pick == 0:
        s = lift(0.0)
        for i in loop_range(start, end):
            s = s + sin(u * to_float(i) + v)
        return s
    if pick == 1:
        count = 0
        total = 0
        for i in loop_range(start, end):
            count = wrap(count + 1)
            total = wrap(total + i)
        return to_float(count) + to_float(total) * 0.001 + u * to_float(count)
    if pick == 2:
        count = 0
        count += 1 * len(loop_range(3, 3))
        count += 100 * len(loop_range(5, 2))
        count += 1000 * len(loop_range(0, 5000))
        count += 1000000 * len(loop_range(-2147483648, 2147483647))
        count += 1000000000 * len(loop_range(2147483646, 2147483647))
        return to_float(wrap(count)) + v
    if pick == 3:
        s = lift(0.0)
        for i in range(0, 4):
            for j in range(i, 4):
                s = s + to_float(i * 4 + j) * u + v * v
        return s
    if pick == 4:
        total = 0
        for i in loop_range(start, wrap(start + 100000)):
            total = wrap(total + i)
        return to_float(total) * 0.001 + u
    if pick == 5:
        p = vec(u, v)
        for i in range(0, 6):
            p = vec(p[0] * 0.9 + 0.1 * sin(p[1] * 3.0), p[1] * 0.8 + 0.2 * cos(p[0] * 2.0 + to_float(i)))
        return p[0] + 3.0 * p[1]
    if pick == 6:
        m = 3
        count = 0
        for i in loop_range(0, 3):
            m += 1
            count += 1
        return to_float(count) + to_float(m) * 10.0 + u
    prod = lift(1.0)
    inv = lift(0.0)
    for i in range(1, 5):
        prod = prod * (u + to_float(i) * v)
        inv = u * v
    return prod + inv


picks(loops, [(k, [A, B]) for k in range(8)])
cases(
    loops,
    (0.3137, 0.7261, {"pick": 0, "start": -3, "end": 4}),
    (0.3137, 0.7261, {"pick": 0, "start": 4, "end": -3}),
    (0.3137, 0.7261, {"pick": 0, "start": 2, "end": 2}),
    (0.3137, 0.7261, {"pick": 1, "start": -3, "end": 4}),
    (0.3137, 0.7261, {"pick": 1, "start": 4, "end": -3}),
    (0.3137, 0.7261, {"pick": 1, "start": 7, "end": 7}),
    (0.3137, 0.7261, {"pick": 1, "start": -5000, "end": 5000}),
    (0.3137, 0.7261, {"pick": 1, "start": 0, "end": 1024}),
    (0.3137, 0.7261, {"pick": 1, "start": 0, "end": 1025}),
    (0.3137, 0.7261, {"pick": 4, "start": -300}),
    (0.3137, 0.7261, {"pick": 4, "start": 4000}),
)


# ---------------------------------------------------------------- returns_in_loops


@program("returns_in_loops.bump", {"pick": 0, "limit": 10})
def returns_in_loops(u, v, P):
    u, v = uv(u, v)
    pick, limit = P["pick"], P["limit"]

    def first_above(x, t):
        for i in range(0, limit):
            y = x * to_float(i)
            if y > t:
                return y + to_float(i)
        return lift(-1.0)

    def nested(u, v):
        for i in range(5):
            for j in range(5):
                if to_float(i + j) * u > v:
                    return to_float(i * 10 + j) + u * v
        return u

    def in_else(x):
        if x > 0.5:
            return x * x
        s = x
        for i in range(4):
            s = s + 0.125
            if s > 0.5:
                return s * 3.0
        return -x

    def after(u, v):
        s = lift(0.0)
        for i in range(10):
            s = s + 1.0
            if s > u * 10.0:
                return s * v
            s = s + 0.5
        return s * 100.0

    if pick == 0:
        return first_above(u + 0.1, v)
    if pick == 1:
        return nested(u, v)
    if pick == 2:
        return in_else(u) + 10.0 * in_else(v * 0.3)
    if pick == 3:
        return after(u, v)
    if pick == 4:
        if v > 0.0:
            for i in range(8):
                if to_float(i) * 0.1 > u:
                    return to_float(i) + v * u
        return u - v
    for i in range(3):
        if i == 2:
            return to_float(i) * u + first_above(v, 0.5)
    return lift(0.0)


picks(returns_in_loops, [(k, PTS) for k in range(6)])
cases(
    returns_in_loops,
    (0.3137, 0.7261, {"pick": 0, "limit": 2}),
    (0.3137, 0.7261, {"pick": 0, "limit": 0}),
    (0.05, 0.9, {"pick": 1}),
    (0.3137, 0.1, {"pick": 1}),
    (0.7, 0.5, {"pick": 2}),
    (1.5, 0.5, {"pick": 3}),
    (1.37, 0.5, {"pick": 3}),
    (0.95, -0.5, {"pick": 4}),
    (0.95, 0.5, {"pick": 4}),
)


# ---------------------------------------------------------------- shadowing


@program("shadowing.bump", {"x": 0.25})
def shadowing(u, v, P):
    u, v = uv(u, v)
    xp = lift(P["x"])
    K = lift(2.0)

    def f(x):
        y = x * 2.0
        return y + x

    s = xp
    x1 = u
    s = s + x1 * 10.0
    x2 = x1 + 1.0
    s = s + x2 * 100.0
    x3 = x2 * v
    s = s + x3 * 1000.0
    s = s + x2
    s = s + x1 * x1
    s = s + xp
    if v > 0.0:
        s = s + v * 3.0
    else:
        s = s + (-v) * 5.0
    for i in range(2):
        s = s + (xp + to_float(i) * u)
    s = s + (K + u) * 7.0
    s = s + u  # t = s; t += u; s = t
    return s + K + f(v)


cases(shadowing, A, B, (0.3137, -0.7261), (0.3137, 0.7261, {"x": -1.5}))


# ---------------------------------------------------------------- kinks


@program("kinks.bump", {"pick": 0})
def kinks(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    du = u - 0.5
    dv = v - 0.5
    if pick == 0:
        return abs_(du) + weigh(abs_(vec(du, dv))) + 0.25 * v
    if pick == 1:
        return sqrt(du) + weigh(sqrt(vec(du, v * v))) + sqrt(du * du) + 0.25 * v
    if pick == 2:
        return (length(vec(du, dv)) + 2.0 * length(vec(du, dv, du * dv)) + distance(vec(u, v), splat(0.5, 2))
                + 3.0 * distance(vec(u, v, 1.0), vec(0.5, 0.5, 1.0)) + 5.0 * length(vec(du, dv, 0.0, du)) + u * v)
    if pick == 3:
        return weigh(normalize(vec(du, dv))) + weigh(normalize(vec(du, dv, du - dv))) + u * v
    if pick == 4:
        return (pow_(du, 0.5) + 3.0 * pow_(du, 2.0) + 7.0 * pow_(du, v) + 13.0 * pow_(du, 0.0)
                + weigh(pow_(vec(du, 0.0), vec(1.5, v))) + 0.25 * u)
    if pick == 5:
        return asin(u + 0.5) + 3.0 * acos(v - 0.5) + 7.0 * acos(u + 0.5) + 13.0 * asin(v - 0.5) + u * v
    if pick == 6:
        return (floor(u * 4.0) + ceil(v * 4.0) + round_(u * 5.0) + trunc(v * 2.0) + sign(du) + step(0.5, u)
                + step(v, 0.5) + 3.0 * fract(u * 4.0) + 7.0 * fract(v * 2.0) + mod(u, 0.5) + 11.0 * (v % 0.25))
    if pick == 7:
        return (min_(u, v) + 3.0 * max_(v, u) + 7.0 * min_(vec(v, u), vec(u, v))[0]
                + 13.0 * max_(vec(u, 1.0), vec(v, 0.0))[0])
    if pick == 8:
        return (clamp(u, 0.5, 1.0) + 3.0 * clamp(v, 0.0, 0.5) + 7.0 * clamp(u, v, 2.0) + 13.0 * clamp(v, -1.0, u)
                + 17.0 * saturate(du) + 19.0 * saturate(v + 0.5))
    if pick == 9:
        return (u * 2.0 if u > 0.5 else v * 3.0) + (u * 5.0 if u >= 0.5 else v * 7.0)
    if pick == 10:
        return (smoothstep(0.0, 0.5, u) + 3.0 * smoothstep(0.5, 1.0, v)
                + 7.0 * smoothstep(splat(0.0, 2), splat(0.5, 2), vec(u, v))[1])
    if pick == 11:
        return length(du) + 3.0 * normalize(dv) + 7.0 * distance(u, 0.5) + u * v
    if pick == 12:
        s = lift(0.0)
        for i in range(5):
            s = s + weigh(abs_(vec(u, v) - 0.125 * to_float(i)))
        return s
    if pick == 13:
        return sqrt(abs_(du)) + abs_(abs_(dv) - 0.0) + length(vec(abs_(du), 0.0)) + sqrt(length(vec(du, dv)))
    if pick == 14:
        return exp(abs_(du)) + log(1.0 + abs_(dv)) + inversesqrt(1.0 + abs_(du))
    z = vec(du, dv, du + dv)
    return weigh(normalize(z)) + length(cross(z, vec(1.0, 2.0, 3.0))) + length(z) * 4.0 + u


# Smooth points (the sqrt/pow/asin picks need arguments in their domains).
KINK_SMOOTH = {
    0: PTS, 1: [(0.8213, 0.7261)], 2: PTS, 3: PTS, 4: [(0.8213, 0.7261)], 5: [(0.2137, 0.7261), (0.1, 0.3)],
    6: [(0.3137, 0.7061), (0.8213, 0.2119)], 7: PTS, 8: PTS, 9: PTS, 10: PTS, 11: PTS, 12: PTS,
    13: [(0.8213, 0.7261), (0.3137, 0.2119)], 14: PTS, 15: PTS,
}
KINK_AT = {
    0: [(0.5, 0.5)], 1: [(0.5, 0.0), (0.5, 0.7261)], 2: [(0.5, 0.5)], 3: [(0.5, 0.5)], 4: [(0.5, 0.7261), (0.5, 0.0)],
    5: [(0.5, -0.5), (0.5, 1.5)], 6: [(0.5, 0.5), (0.25, 0.75)], 7: [(0.5, 0.5), (0.3137, 0.3137)], 8: [(0.5, 0.5), (1.0, 0.5)],
    9: [(0.5, 0.7261)], 10: [(0.5, 0.5), (0.0, 1.0)], 11: [(0.5, 0.5)], 12: [(0.25, 0.375), (0.5, 0.5)],
    13: [(0.5, 0.5), (0.5, 0.7261)], 14: [(0.5, 0.5)], 15: [(0.5, 0.5)],
}
for k in range(16):
    for (uu, vv) in KINK_SMOOTH[k]:
        kinks.prog.cases.append(Case(uu, vv, {"pick": k}))
    for (uu, vv) in KINK_AT[k]:
        kinks.prog.cases.append(Case(uu, vv, {"pick": k}, kink=True))


# ---------------------------------------------------------------- functions


@program("functions.bump", {"gain": 1.5})
def functions(u, v, P):
    u, v = uv(u, v)
    gain = lift(P["gain"])
    OFFSET = 0.25

    def f(*args):
        if len(args) == 2:
            return lift(args[0]) * lift(args[1]) * gain
        (x,) = args
        if isinstance(x, int):
            return to_float(x) * 100.0
        if isinstance(x, V) and len(x) == 2:
            return x[0] + 3.0 * x[1]
        if isinstance(x, V):
            return f(x.sw("xy")) + 7.0 * x[2]
        return x * 2.0 + OFFSET

    def g(x):
        return vec(f(x), f(x, x))

    def chain3(x):
        return sin(x) + x * x

    def chain2(x):
        return chain3(x * 2.0) * chain3(x)

    def chain1(x):
        return chain2(x) + 1.0

    def many(a, b, c, d, n):
        s = a
        for i in range(n):
            s = s + dot(b, d.sw("xy")) * to_float(i) + c[2] * d[3]
        return s

    def scaled(p):
        return p * gain + OFFSET

    p = vec(u, v)
    return (f(u) + f(3) + f(lift(3.0)) + f(p) + f(vec(p, 1.0)) + f(u, v) + f(2, 3) + g(v)[1] + 3.0 * g(u)[0]
            + chain1(u) + chain1(v * 2.0) + many(u, p, splat(v, 3), vec(1.0, 2.0, u, v), 4)
            + scaled(p)[0] * scaled(p.sw("yx"))[1] + f(f(f(u))))


cases(functions, A, B, C, (0.3137, 0.7261, {"gain": -0.75}))


# ---------------------------------------------------------------- consts


@program("consts.bump", {"p": 3.0})
def consts(u, v, P):
    u, v = uv(u, v)
    A_ = lift(1.5)
    B_ = A_ * 2.0 + 1
    V_ = vec(A_, B_, 0.25)
    W_ = V_.sw("xy") * 2.0
    S_ = sqrt(B_) + sin(lift(0.5)) + length(W_)
    N_ = 3 * 4 - 1
    M_ = idiv(N_, 2) + imod(N_, 4) + idiv(-N_, 4)
    T_ = to_float(N_) * 0.5
    Q_ = lift(0.125) + 1.0
    V4 = vec(V_, S_)
    FLAG = N_ > 10 and A_ < B_
    H_ = hash_(vec(3.5, -2.5))
    CL = clamp(V_, 0.5, 2.0)
    NEG = -W_.sw("yx")
    s = A_ * u + B_ * v + V_[0] * V_[1] * V_[2] + S_ + to_float(M_) + T_ + Q_ + dot(V4, vec(u, v, 1.0, u * v))
    if FLAG:
        s = s + 1.0
    s = s + H_ + CL[0] + 3.0 * CL[1] + 7.0 * CL[2] + NEG[0] * u + NEG[1] * v + lift(P["p"])
    for i in range(N_):
        s = s + W_[0] * 0.01 * to_float(i)
    return s


cases(consts, A, B, C, (0.3137, 0.7261, {"p": -2.5}))


# ---------------------------------------------------------------- params


@program("params.bump", {"f": 0.5, "i": 3, "v2": (0.25, -0.5), "v3": (1.0, 2.0, 3.0),
                          "v4": (0.1, 0.2, 0.3, 0.4), "six": 6.0, "fromc": 1.5, "count": 3})
def params(u, v, P):
    u, v = uv(u, v)
    f = lift(P["f"])
    i = P["i"]
    v2, v3, v4 = vec(*P["v2"]), vec(*P["v3"]), vec(*P["v4"])
    q = vec(u, v) + v2
    s = f * q[0] + to_float(i) * q[1] + dot(v3, vec(u, v, 1.0)) + v4[0] + 3.0 * v4[1] + 7.0 * v4[2] + 13.0 * v4[3]
    s = s + lift(P["six"]) * u + lift(P["fromc"]) * v
    for k in range(P["count"]):
        s = s + v4[3] * u * v
    return s + sin(v3[2] * u) * to_float(i)


cases(
    params,
    A,
    B,
    (0.3137, 0.7261, {"f": 0.9, "i": -7}),
    (0.3137, 0.7261, {"v2": (0.5, 0.75), "v3": (-1.0, 0.5, 2.5)}),
    (0.3137, 0.7261, {"v4": (1.0, 0.0, 0.5, 0.25), "count": 17}),
    (0.8213, 0.2119, {"six": -2.0, "fromc": 10.0, "count": 0, "i": 10, "f": 0.0}),
)


# ---------------------------------------------------------------- syntax


@program("syntax.bump")
def syntax(u, v, P):
    u, v = uv(u, v)
    s = lift(1.0) * u + 0.5 * v + lift(2e-3) * lift(1.0e3) * u + 2.5
    for i in range(8):
        s = s + 0.01 * to_float(i) * v
    for i in range(2, 4):
        s = s + u
    neg = u + -v
    flag = u > 0.5
    flag = flag or v > 2.0
    same = flag == (u > 0.5)
    if same:
        s = s + 100.0
    deep = (((u + 1.0) * 2.0 - v) / 3.0 + 0.5) * v
    p = vec(0.1, 15.0, u)
    return s + neg + deep + (p[0] * p[1] * p[2] + v)


cases(syntax, A, B, C, (0.75, 0.25))


# ---------------------------------------------------------------- activity


@program("activity.bump", {"pick": 0, "flip": 1})
def activity(u, v, P):
    u, v = uv(u, v)
    pick, flip = P["pick"], P["flip"]
    if pick == 0:
        s = lift(0.0)
        for i in range(4):
            s = u * u if i == 1 else s * 2.0 + 0.5
        return s
    if pick == 1:
        a, b, c = lift(1.0), lift(2.0), v
        for i in range(5):
            t = a
            a = b
            b = c
            c = t * u + 0.25
        return a + 3.0 * b + 7.0 * c
    if pick == 2:
        s = lift(3.0)
        if flip == 1:
            s = s * sin(u)
        return s + v
    if pick == 3:
        p = splat(0.0, 3)
        p = p.set(1, u)
        p = p.set(2, p[1] * v)
        p = p.set(0, p[0] + p[2] * p[2])
        q = p.sw("zyx")
        return q[0] + 3.0 * q[1] + 7.0 * q[2]
    if pick == 4:
        i = to_int(u * 10.0)
        k = floor(v * 10.0)
        s = to_float(i) * v + k * u
        for j in range(3):
            s = s + to_float(j) * u + to_float(i + j) * to_float(to_int(v * 7.0))
        return s
    if pick == 5:
        return lift(2.0) + lift(1.5) + v
    if pick == 6:
        s = lift(1.0)
        for j in range(6):
            if j > 3.5:
                s = s * (u + v)
        return s
    s = u
    for j in range(3):
        s = lift(4.0) if j == 2 else s * v
    return s + u


picks(activity, [(k, PTS) for k in range(8)])
cases(activity, (0.3137, 0.7261, {"pick": 2, "flip": 0}))


# ---------------------------------------------------------------- spec_ripples


@program("spec_ripples.bump", {"freq": 40.0, "amp": 0.01})
def spec_ripples(u, v, P):
    u, v = uv(u, v)
    freq, amp = lift(P["freq"]), lift(P["amp"])

    def ring(d):
        return sin(d * freq) * exp(-3.0 * d)

    d = length(vec(u, v) - 0.5)
    return amp * ring(d)


# (0.3, 0.7) is the point `wrinkle eval examples/ripples.bump --at 0.3,0.7` uses.
cases(spec_ripples, (0.3, 0.7), A, B, C, (0.3137, 0.7261, {"freq": 7.5, "amp": 2.0}), (0.5, 0.5, {}))
spec_ripples.prog.cases[-1].kink = True


# ---------------------------------------------------------------- int_literal_ternary


@program("int_literal_ternary.bump")
def int_literal_ternary(u, v, P):
    u, v = uv(u, v)
    t = lift(1.0) if u > 0.5 else lift(2.0)
    return t + u + (lift(3.0) if v > 0.5 else lift(-4.0)) * v


cases(int_literal_ternary, A, B)


# ---------------------------------------------------------------- inlining


@program("inlining.bump", {"k": 0.5, "pick": 0})
def inlining(u, v, P):
    u, v = uv(u, v)
    k, pick = lift(P["k"]), P["pick"]

    def scale(a):
        return a * k

    def swap_names(u, v):
        t = v * 2.0
        s = u - t
        return s * t

    def find(x):
        for i in range(10):
            if to_float(i) * 0.1 > x:
                return to_float(i) + x
        return lift(99.0)

    def twice_find(x):
        return find(x) + find(x * 0.5)

    if pick == 0:
        return scale(u) + 100.0 * 0.001 * v
    if pick == 1:
        return swap_names(v, u) + 7.0 + 9.0 * u + swap_names(u, v)
    if pick == 2:
        s = lift(0.0)
        for j in range(3):
            s = s + find(u + to_float(j) * 0.25)
        return s + twice_find(v)
    if pick == 3:
        return find(find(u) * 0.05) + scale(scale(scale(v)))
    if pick == 4:
        # Each operation rounded to f32, as the program computes it.
        a = f32(f32(1.0e8 + 1.0) - 1.0e8)
        b = f32(f32(16777217.0) - 16777216.0)
        c = f32(f32(f32(0.1) + f32(0.2)) - f32(0.3))
        return D(f32(f32(a + b) + f32(c * 1.0e8))) + u
    return find(lift(2.0)) + find(lift(-1.0)) + v


picks(inlining, [(k, PTS) for k in range(6)])
cases(inlining, (0.3137, 0.7261, {"pick": 0, "k": -3.0}), (0.07, 0.94, {"pick": 2}))


# ---------------------------------------------------------------- signed_zero


@program("signed_zero.bump", {"pick": 0})
def signed_zero(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    # +0.0 and -0.0 as IEEE has them; sign_of_inverse(x) is +1 for +0, -1 for -0.
    z = 0.0

    def soi(x):
        return lift(1.0 if math.copysign(1.0, x) > 0 else -1.0)

    if pick == 0:
        return soi(0.0 - z) + v
    if pick == 1:
        return soi(-z + 0.0) + v
    if pick == 2:
        return soi(-z) + 3.0 * soi(z * -1.0 - 0.0) + v
    if pick == 3:
        # min(a, b) = b < a ? b : a: with +0 and -0 equal, a is returned.
        return soi(z) + 3.0 * soi(-z) + v
    if pick == 4:
        return soi(z * -z) + 3.0 * soi(-0.0) + v
    # floor(-0.0) is -0.0.
    return soi(abs(-z)) + 3.0 * soi(-0.0) + 7.0 * soi(-z * -z) + v


picks(signed_zero, [(k, [A]) for k in range(6)])


# ---------------------------------------------------------------- value_semantics


@program("value_semantics.bump")
def value_semantics(u, v, P):
    u, v = uv(u, v)
    a = vec(u, v)
    b = a.set(0, 5.0)
    c = a.set(1, 0.0)
    d = c
    c = c.set(0, 9.0)
    for i in range(max(to_int(u * 10.0), 0)):
        a = a.set(1, a[1] + 1.0)
    return a[0] + 10.0 * a[1] + 100.0 * b[0] + 1000.0 * b[1] + 10000.0 * c[1] + 1.0e5 * d[0] + 1.0e6 * c[0]


cases(value_semantics, (0.25, 0.5), A, B, (-0.4411, 0.7261))


# ---------------------------------------------------------------- prelude_noise
# Mirrors of compiler/src/prelude/{noise,fractal,worley}.bump.


def _wr_fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def _wr_grad2(cell):
    a = const(6.2831855) * hash_(cell)
    return vec(cos(a), sin(a))


def _wr_grad3(cell):
    h = hash_(cell) * 4096.0
    z = (floor(h) + 0.5) * const(0.00048828125) - 1.0
    a = const(6.2831855) * fract(h)
    r = sqrt(1.0 - z * z)
    return vec(r * cos(a), r * sin(a), z)


def _wr_period(period):
    return max_(round_(period), 1.0)


def _wr_perlin_cell2(f, c0, c1):
    n00 = dot(_wr_grad2(c0), f)
    n10 = dot(_wr_grad2(vec(c1[0], c0[1])), f - vec(1.0, 0.0))
    n01 = dot(_wr_grad2(vec(c0[0], c1[1])), f - vec(0.0, 1.0))
    n11 = dot(_wr_grad2(c1), f - 1.0)
    w = _wr_fade(f)
    return const(1.4142135) * mix(mix(n00, n10, w[0]), mix(n01, n11, w[0]), w[1])


def _wr_perlin_cell3(f, c0, c1):
    def corner(x, y, z):
        return vec((c1 if x else c0)[0], (c1 if y else c0)[1], (c1 if z else c0)[2])

    n = {}
    for x in (0, 1):
        for y in (0, 1):
            for z in (0, 1):
                n[(x, y, z)] = dot(_wr_grad3(corner(x, y, z)), f - vec(float(x), float(y), float(z)))
    w = _wr_fade(f)
    z0 = mix(mix(n[(0, 0, 0)], n[(1, 0, 0)], w[0]), mix(n[(0, 1, 0)], n[(1, 1, 0)], w[0]), w[1])
    z1 = mix(mix(n[(0, 0, 1)], n[(1, 0, 1)], w[0]), mix(n[(0, 1, 1)], n[(1, 1, 1)], w[0]), w[1])
    return const(1.1547005) * mix(z0, z1, w[2])


def perlin(p, period=None):
    i = floor(p)
    cell = _wr_perlin_cell2 if len(p) == 2 else _wr_perlin_cell3
    if period is None:
        return cell(p - i, i, i + 1.0)
    per = _wr_period(period)
    return cell(p - i, mod(i, per), mod(i + 1.0, per))


def value_noise2(p):
    i = floor(p) + vec(-419.0, 577.0)
    w = _wr_fade(p - floor(p))
    a = hash_(i)
    b = hash_(i + vec(1.0, 0.0))
    c = hash_(i + vec(0.0, 1.0))
    d = hash_(i + 1.0)
    return 2.0 * mix(mix(a, b, w[0]), mix(c, d, w[0]), w[1]) - 1.0


def _wr_octave2(q, lacunarity):
    r = vec(0.8 * q[0] - 0.6 * q[1], 0.6 * q[0] + 0.8 * q[1])
    return lacunarity * r + vec(19.31, -7.17)


def fbm2(p, octaves, lacunarity=2.0, gain=0.5, noise=None):
    noise = noise or perlin
    q = p
    amp = lift(1.0)
    total = lift(0.0)
    norm = lift(0.0)
    for k in loop_range(0, octaves):
        # _wr_octave_perlin: an octave whose point is past 2^64 counts as 0.
        reach = abs(q[0].v) <= 2.0**64 and abs(q[1].v) <= 2.0**64
        total = total + amp * (noise(q) if reach else lift(0.0))
        norm = norm + abs_(amp)
        q = _wr_octave2(q, lift(lacunarity))
        amp = amp * gain
        if norm.v > 4294967296.0:
            # fbm's exact rescaling for gains above 1.
            total, norm, amp = total * 2.0**-32, norm * 2.0**-32, amp * 2.0**-32
    if norm <= 0.0:
        return lift(0.0)
    return total / norm


def _wr_feature2(key):
    return 0.5 + 0.8 * (hash2(key + vec(-271.0, 173.0)) - 0.5)


def worley2(p):
    i = floor(p)
    f = p - i
    f1 = lift(8.0)
    f2 = lift(8.0)
    for y in range(-1, 2):
        for x in range(-1, 2):
            o = vec(float(x), float(y))
            key = i + o
            d = length(o + _wr_feature2(key) - f)
            f2 = min_(f2, max_(f1, d))
            f1 = min_(f1, d)
    return vec(f1, f2)


@program("prelude_noise.bump", {"pick": 0, "scale": 3.7}, tolerance=1e-5)
def prelude_noise(u, v, P):
    u, v = uv(u, v)
    pick = P["pick"]
    p = vec(u, v) * P["scale"] - vec(1.3, -0.6)
    if pick == 0:
        return perlin(p)
    if pick == 1:
        return perlin(vec(p, u * v * 2.3 - 0.4))
    if pick == 2:
        per = vec(4.0, 3.0)
        return perlin(p, per) - perlin(p + vec(8.0, -3.0), per) + 0.5 * perlin(p, per)
    if pick == 3:
        return value_noise2(p)
    if pick == 4:
        return fbm2(p, 4)
    if pick == 5:
        w = worley2(p)
        return w[0] + 3.0 * w[1]
    return perlin(vec(u, v) * 4.0) + 3.0 * perlin(vec(u, v, 0.5) * 4.0)


picks(
    prelude_noise,
    [(k, PTS) for k in range(5)] + [(5, [A, B, (-0.3, 1.2)]), (6, [(0.25, 0.75), (0.5, -0.5), (0.3137, 0.7261)])],
)
cases(prelude_noise, (0.3137, 0.7261, {"pick": 4, "scale": 5.5}), (0.8213, 0.2119, {"pick": 0, "scale": 40.0}))


# ---------------------------------------------------------------- syntax_crlf


@program("syntax_crlf.bump")
def syntax_crlf(u, v, P):
    u, v = uv(u, v)
    up = u > 0.5
    n = 3
    if up == (v > 0.5):
        n += 10
    s = to_float(n)
    if not up:
        s = s + u * v
    return s + u


cases(syntax_crlf, A, B, (0.75, 0.8), (0.25, 0.1))


# ---------------------------------------------------------------- prelude_shadow


@program("prelude_shadow.bump")
def prelude_shadow(u, v, P):
    u, v = uv(u, v)

    def user_perlin2(p):
        return sin(p[0] * 1.7) * p[1]

    def f_int_float(a, b):
        return to_float(a) * 10.0 + b

    p = vec(u, v)
    return (user_perlin2(p) + v * 3.0 + perlin(vec(u, v, 0.3) * 2.5) + f_int_float(1, u) + (u + 2.0)
            + fbm2(p * 1.5, 3, noise=user_perlin2))


cases(prelude_shadow, A, B, C)
