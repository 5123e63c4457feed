"""Independent f64 reference semantics for the Wrinkle test corpus.

Nothing here calls Wrinkle: values are Python f64 (`math`), derivatives are
forward-mode dual numbers written from SPEC §6/§7 and the BRIEF's formulas
(closed-form chain rule per operation, with the §7 zero-tangent rules at
kinks). `expect.py` uses this module to mirror each corpus program.

Conventions: a scalar is a `D(value, d_u, d_v)`; a vector is a `V` of `D`s;
an int is a plain Python int kept in i32 range by the helpers `wrap`,
`idiv`, `imod`; a bool is a Python bool.
"""

import math
import struct

INF = math.inf
NAN = math.nan


def f32(x):
    """Rounds a Python float to the nearest f32 (inputs and literals are f32)."""
    if math.isnan(x) or math.isinf(x):
        return x
    try:
        return struct.unpack("f", struct.pack("f", x))[0]
    except OverflowError:
        return math.copysign(INF, x)


# ----------------------------------------------------------------- ints (i32)


def wrap(x):
    """Wraps a Python int to i32."""
    x &= 0xFFFFFFFF
    return x - (1 << 32) if x >= (1 << 31) else x


def idiv(a, b):
    """Floored int division; by zero is 0; MIN / -1 wraps."""
    if b == 0:
        return 0
    return wrap(a // b)


def imod(a, b):
    """Floored int modulo; by zero is 0."""
    if b == 0:
        return 0
    return wrap(a % b)


def to_int(x):
    """`int(x)` for a float value: toward zero, saturating, NaN -> 0."""
    if isinstance(x, D):
        x = x.v
    if math.isnan(x):
        return 0
    if x >= 2147483647.0:
        return 2147483647
    if x <= -2147483648.0:
        return -2147483648
    return int(math.trunc(x))


def to_float(i):
    """`float(i)` (nearest f32) or `float(b)`; a constant, tangent 0."""
    return D(f32(float(int(i))))


# ------------------------------------------------------------------- scalars


class D:
    """A dual number: value and the two tangents d/du, d/dv."""

    __slots__ = ("v", "du", "dv")

    def __init__(self, v, du=0.0, dv=0.0):
        self.v = float(v)
        self.du = float(du)
        self.dv = float(dv)

    def __repr__(self):
        return f"D({self.v}, {self.du}, {self.dv})"

    # Arithmetic: an int/float operand is a constant (int literals are floats).
    def __add__(self, o):
        if isinstance(o, V):
            return V.splat(self, len(o)) + o
        o = lift(o)
        return D(self.v + o.v, self.du + o.du, self.dv + o.dv)

    __radd__ = __add__

    def __sub__(self, o):
        if isinstance(o, V):
            return V.splat(self, len(o)) - o
        o = lift(o)
        return D(self.v - o.v, self.du - o.du, self.dv - o.dv)

    def __rsub__(self, o):
        return lift(o) - self

    def __mul__(self, o):
        if isinstance(o, V):
            return V.splat(self, len(o)) * o
        o = lift(o)
        return D(self.v * o.v, self.du * o.v + self.v * o.du, self.dv * o.v + self.v * o.dv)

    __rmul__ = __mul__

    def __truediv__(self, o):
        if isinstance(o, V):
            return V.splat(self, len(o)) / o
        o = lift(o)
        q = fdiv(self.v, o.v)
        # (a/b)' = (a' - q b') / b
        return D(q, fdiv(self.du - q * o.du, o.v), fdiv(self.dv - q * o.dv, o.v))

    def __rtruediv__(self, o):
        return lift(o) / self

    def __mod__(self, o):
        if isinstance(o, V):
            return V.splat(self, len(o)) % o
        return fmod_(self, o)

    def __rmod__(self, o):
        return fmod_(lift(o), self)

    def __neg__(self):
        return D(-self.v, -self.du, -self.dv)

    # Comparisons look at values only and give Python bools.
    def __lt__(self, o):
        return self.v < lift(o).v

    def __le__(self, o):
        return self.v <= lift(o).v

    def __gt__(self, o):
        return self.v > lift(o).v

    def __ge__(self, o):
        return self.v >= lift(o).v

    def eq(self, o):
        return self.v == lift(o).v

    def ne(self, o):
        return self.v != lift(o).v

    def chain(self, value, slope):
        """f(self) with f' = slope; a zero/undefined slope times 0 stays 0."""
        return D(value, mulz(slope, self.du), mulz(slope, self.dv))


def mulz(slope, tangent):
    """slope * tangent, with 0 * anything = 0 (a constant stays constant)."""
    if tangent == 0.0:
        return 0.0
    return slope * tangent


def fdiv(a, b):
    """IEEE division in f64."""
    try:
        return a / b
    except ZeroDivisionError:
        if a == 0.0 or math.isnan(a):
            return NAN
        return math.copysign(INF, a) * math.copysign(1.0, b)


def lift(x):
    if isinstance(x, D):
        return x
    if isinstance(x, bool):
        raise TypeError("bool used as a number")
    return D(f32(float(x)))


def const(x):
    """A float literal of the program (rounded to f32)."""
    return D(f32(x))


# Set by expect.py's self-check, which perturbs already-rounded inputs by
# less than an f32 ulp allows.
ROUND_INPUTS = [True]


def uv(u, v):
    """The entry point's arguments (f32 inputs) as seeded duals."""
    if ROUND_INPUTS[0]:
        u, v = f32(u), f32(v)
    return D(u, 1.0, 0.0), D(v, 0.0, 1.0)


def select(c, a, b):
    """`c ? a : b`: the value and tangent of the arm taken."""
    return a if c else b


# ------------------------------------------------------------------- vectors


class V:
    """A float vector (2 to 4 components) of duals."""

    __slots__ = ("c",)

    def __init__(self, comps):
        self.c = [lift(x) for x in comps]

    @staticmethod
    def splat(x, n):
        return V([lift(x)] * n)

    def __len__(self):
        return len(self.c)

    def __getitem__(self, i):
        return self.c[i]

    def __repr__(self):
        return f"V({self.c})"

    def sw(self, names):
        """Swizzle read: `p.sw('yx')`, `c.sw('rgb')`."""
        idx = {"x": 0, "y": 1, "z": 2, "w": 3, "r": 0, "g": 1, "b": 2, "a": 3}
        out = [self.c[idx[ch]] for ch in names]
        return out[0] if len(out) == 1 else V(out)

    def set(self, i, value):
        c = list(self.c)
        c[i] = lift(value)
        return V(c)

    def _zip(self, o, f):
        o = o if isinstance(o, V) else V.splat(o, len(self))
        assert len(o) == len(self)
        return V([f(a, b) for a, b in zip(self.c, o.c)])

    def __add__(self, o):
        return self._zip(o, lambda a, b: a + b)

    def __radd__(self, o):
        return V.splat(o, len(self)) + self

    def __sub__(self, o):
        return self._zip(o, lambda a, b: a - b)

    def __rsub__(self, o):
        return V.splat(o, len(self)) - self

    def __mul__(self, o):
        return self._zip(o, lambda a, b: a * b)

    def __rmul__(self, o):
        return V.splat(o, len(self)) * self

    def __truediv__(self, o):
        return self._zip(o, lambda a, b: a / b)

    def __rtruediv__(self, o):
        return V.splat(o, len(self)) / self

    def __mod__(self, o):
        return self._zip(o, fmod_)

    def __rmod__(self, o):
        return V.splat(o, len(self)) % self

    def __neg__(self):
        return V([-a for a in self.c])


def vec(*parts):
    """A constructor: `vec(x, y)`, `vec(v2, z)`, `vec(x, n=3)` for a splat."""
    comps = []
    for p in parts:
        if isinstance(p, V):
            comps.extend(p.c)
        else:
            comps.append(lift(p))
    return V(comps)


def splat(x, n):
    return V.splat(x, n)


def cw(f, *args):
    """Applies a scalar function componentwise, splatting scalar arguments."""
    n = max((len(a) for a in args if isinstance(a, V)), default=0)
    if n == 0:
        return f(*[lift(a) for a in args])
    vs = [a if isinstance(a, V) else V.splat(a, n) for a in args]
    return V([f(*[v.c[i] for v in vs]) for i in range(n)])


def wsum(x, weights=(1.0, 3.0, 7.0, 13.0)):
    """A weighted sum of components in the order a program writes it:
    `x.x + 3.0 * x.y + 7.0 * x.z + 13.0 * x.w` (a scalar passes through)."""
    if not isinstance(x, V):
        return x
    acc = x.c[0] * weights[0] if weights[0] != 1.0 else x.c[0]
    for comp, w in zip(x.c[1:], weights[1:]):
        acc = acc + comp * w
    return acc


# ---------------------------------------------------------------- builtins
# Scalar forms first (take D); the public names are componentwise wrappers.


def _abs(x):
    s = 1.0 if x.v > 0 else (-1.0 if x.v < 0 else 0.0)
    return D(abs(x.v), s * x.du, s * x.dv)


def _sign(x):
    return D(1.0 if x.v > 0 else (-1.0 if x.v < 0 else 0.0))


def _floor(x):
    return D(math.floor(x.v)) if math.isfinite(x.v) else D(x.v)


def _ceil(x):
    return D(math.ceil(x.v)) if math.isfinite(x.v) else D(x.v)


def _trunc(x):
    return D(math.trunc(x.v)) if math.isfinite(x.v) else D(x.v)


def _round(x):
    if not math.isfinite(x.v):
        return D(x.v)
    t = math.trunc(x.v)
    if abs(x.v - t) >= 0.5:
        t += 1.0 if x.v > 0 else -1.0
    return D(t)


def _fract(x):
    # Derivative 1 (SPEC §7).
    return D(x.v - math.floor(x.v), x.du, x.dv)


def fmod_(x, y):
    """Float `%`: x - y*floor(x/y); floor's tangent is 0."""
    x, y = lift(x), lift(y)
    fl = math.floor(x.v / y.v)
    return D(x.v - y.v * fl, x.du - y.du * fl, x.dv - y.dv * fl)


def _min(a, b):
    # value (b < a) ? b : a; tangent of a when a <= b
    return b if b.v < a.v else a


def _max(a, b):
    return b if b.v > a.v else a


def _clamp(x, lo, hi):
    value = _min(_max(x, lo), hi).v
    if x.v <= lo.v:
        t = lo
    elif x.v >= hi.v:
        t = hi
    else:
        t = x
    return D(value, t.du, t.dv)


def _saturate(x):
    return _clamp(x, D(0.0), D(1.0))


def _mix(a, b, t):
    return a + (b - a) * t


def _step(e, x):
    return D(1.0 if x.v >= e.v else 0.0)


def _smoothstep(e0, e1, x):
    t = _saturate((x - e0) / (e1 - e0))
    return t * t * (3.0 - 2.0 * t)


def _fma(a, b, c):
    return a * b + c


def _sqrt(x):
    if x.v < 0 or math.isnan(x.v):
        return D(NAN, NAN if x.du else 0.0, NAN if x.dv else 0.0)
    r = math.sqrt(x.v)
    if r == 0.0:
        return D(0.0)  # kink: tangent 0
    return x.chain(r, 0.5 / r)


def _inversesqrt(x):
    r = math.sqrt(x.v)
    return x.chain(1.0 / r, -0.5 / (r * x.v))


def _exp(x):
    e = math.exp(x.v)
    return x.chain(e, e)


def _exp2(x):
    e = 2.0**x.v
    return x.chain(e, e * math.log(2.0))


def _log(x):
    return x.chain(math.log(x.v), 1.0 / x.v)


def _log2(x):
    return x.chain(math.log2(x.v), 1.0 / (x.v * math.log(2.0)))


def cpow(x, y):
    """C99 pow in f64."""
    if y == 0.0:
        return 1.0
    if x == 0.0:
        return 0.0 if y > 0 else INF
    if x < 0.0:
        if y != math.floor(y):
            return NAN
        r = abs(x) ** y
        return -r if int(y) % 2 == 1 else r
    return x**y


def _pow(x, y):
    p = cpow(x.v, y.v)
    if x.v == 0.0:
        # Zero base: tangent 0 (SPEC §7).
        return D(p)
    # d/dx = y x^(y-1); d/dy = ln(x) x^y (only when y varies; for a negative
    # base y must be a constant integer for the value to be real).
    dx = y.v * cpow(x.v, y.v - 1.0)
    du = mulz(dx, x.du)
    dv = mulz(dx, x.dv)
    if y.du or y.dv:
        ly = math.log(x.v) * p
        du += mulz(ly, y.du)
        dv += mulz(ly, y.dv)
    return D(p, du, dv)


def _sin(x):
    return x.chain(math.sin(x.v), math.cos(x.v))


def _cos(x):
    return x.chain(math.cos(x.v), -math.sin(x.v))


def _tan(x):
    c = math.cos(x.v)
    return x.chain(math.tan(x.v), 1.0 / (c * c))


def _asin(x):
    v = math.asin(x.v)
    d = 1.0 - x.v * x.v
    return x.chain(v, 1.0 / math.sqrt(d)) if d > 0 else D(v)


def _acos(x):
    v = math.acos(x.v)
    d = 1.0 - x.v * x.v
    return x.chain(v, -1.0 / math.sqrt(d)) if d > 0 else D(v)


def _atan(x):
    return x.chain(math.atan(x.v), 1.0 / (1.0 + x.v * x.v))


def _atan2(y, x):
    r2 = x.v * x.v + y.v * y.v
    return D(math.atan2(y.v, x.v), (x.v * y.du - y.v * x.du) / r2, (x.v * y.dv - y.v * x.dv) / r2)


def _sinh(x):
    return x.chain(math.sinh(x.v), math.cosh(x.v))


def _cosh(x):
    return x.chain(math.cosh(x.v), math.sinh(x.v))


def _tanh(x):
    t = math.tanh(x.v)
    return x.chain(t, 1.0 - t * t)


RADIANS_PER_DEGREE = f32(math.pi / 180.0)
DEGREES_PER_RADIAN = f32(180.0 / math.pi)


def _radians(x):
    return x * D(RADIANS_PER_DEGREE)


def _degrees(x):
    return x * D(DEGREES_PER_RADIAN)


def _cwname(f):
    return lambda *args: cw(f, *args)


abs_ = _cwname(_abs)
sign = _cwname(_sign)
floor = _cwname(_floor)
ceil = _cwname(_ceil)
round_ = _cwname(_round)
trunc = _cwname(_trunc)
fract = _cwname(_fract)
min_ = _cwname(_min)
max_ = _cwname(_max)
clamp = _cwname(_clamp)
saturate = _cwname(_saturate)
mix = _cwname(_mix)
step = _cwname(_step)
smoothstep = _cwname(_smoothstep)
mod = _cwname(fmod_)
fma = _cwname(_fma)
sqrt = _cwname(_sqrt)
inversesqrt = _cwname(_inversesqrt)
exp = _cwname(_exp)
exp2 = _cwname(_exp2)
log = _cwname(_log)
log2 = _cwname(_log2)
pow_ = _cwname(_pow)
sin = _cwname(_sin)
cos = _cwname(_cos)
tan = _cwname(_tan)
asin = _cwname(_asin)
acos = _cwname(_acos)
atan = _cwname(_atan)
atan2 = _cwname(_atan2)
sinh = _cwname(_sinh)
cosh = _cwname(_cosh)
tanh = _cwname(_tanh)
radians = _cwname(_radians)
degrees = _cwname(_degrees)


def dot(a, b):
    if not isinstance(a, V):
        return lift(a) * lift(b)
    acc = a.c[0] * b.c[0]
    for x, y in zip(a.c[1:], b.c[1:]):
        acc = acc + x * y
    return acc


def length(x):
    if not isinstance(x, V):
        return _abs(lift(x))
    return _sqrt(dot(x, x))


def distance(a, b):
    return length(a - b)


def normalize(x):
    if not isinstance(x, V):
        return _sign(lift(x))
    n = length(x)
    if n.v > 0:
        return x / n
    return V([D(0.0)] * len(x))


def cross(a, b):
    a0, a1, a2 = a.c
    b0, b1, b2 = b.c
    return V([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


# -------------------------------------------------------------------- hashing
# A port of compiler/src/numeric.rs (hash_permute, HASH_AXES, hash_seed,
# lattice_hash).

M32 = 0xFFFFFFFF


def hash_permute(s):
    w = ((s ^ (s >> 16)) * 0x7FEB352D) & M32
    w = ((w ^ (w >> 15)) * 0x846CA68B) & M32
    return w ^ (w >> 16)


HASH_AXES = [0x04F69EC3, 0xEEFCA33F, 0x859E55F9]


def hash_seed(dims, channel):
    index = (dims - 1) * 3 + channel
    return hash_permute((0x2C1B3C6D + index * 0x9E3779B9) & M32)


def lattice_hash(cell, channel):
    state = hash_seed(len(cell), channel)
    for k, axis in zip(cell, HASH_AXES):
        state = (state + (k & M32) * axis) & M32
    return hash_permute(state)


def lattice_coord(x):
    """numeric::lattice_coord: floor(x) inside [-2^31, 2^31), else -2^31 (NaN too)."""
    if not math.isfinite(x):
        return -(2**31)
    f = math.floor(x)
    return f if -(2**31) <= f < 2**31 else -(2**31)


def hash_point(p, channels):
    comps = p.c if isinstance(p, V) else [lift(p)]
    cell = [lattice_coord(x.v) for x in comps]
    return [D((lattice_hash(cell, c) >> 8) * 2.0**-24) for c in range(channels)]


def hash_(p):
    return hash_point(p, 1)[0]


def hash2(p):
    return V(hash_point(p, 2))


def hash3(p):
    return V(hash_point(p, 3))
