"""Python mirrors of the corpus programs (one function per .bump file).

Each mirror follows its .bump line by line; `P` holds the param values
(defaults overridden by the eval line). Points are chosen away from the jumps
of floor/step/... by much more than the driver's finite-difference step, and
kinks are listed separately (flagged `kink`).
"""

from registry import Case, cases, picks, program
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
