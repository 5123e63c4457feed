#!/usr/bin/env python3
"""Computes the `// eval` expectations of tests/shaders/ok/*.bump, independently of Wrinkle.

Each corpus program is mirrored here by a Python function F(u, v, P) written
with `wref` (f64 values from `math`, derivatives by forward-mode dual numbers:
the closed-form chain rule of each operation plus SPEC §7's zero-tangent
rules). For every point without a `kink` flag the script also checks the dual
tangents against f64 central differences of the same Python function, so a
slip in a mirror shows up here before it becomes a wrong expectation.

Usage (from the repository root):
    python3 tests/tools/expect.py            # rewrite the eval blocks
    python3 tests/tools/expect.py --check    # exit 1 if any file is stale
    python3 tests/tools/expect.py NAME...    # only these programs

In each .bump file the block after the line `// expectations: tests/tools/expect.py`
is generated: every following line that starts with `// eval`, `// known-bug`
or `// tolerance` is replaced.
"""

import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import programs  # noqa: E402  (registers every program)
from registry import PROGRAMS, Case  # noqa: E402
import wref  # noqa: E402
from wref import D, V  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
OK_DIR = os.path.join(ROOT, "tests", "shaders", "ok")
MARKER = "// expectations: tests/tools/expect.py"


def fmt(x):
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0.0:
        return "0"
    s = "%.10g" % x
    return s


def fmt_param(value):
    if isinstance(value, (tuple, list)):
        return ",".join(fmt_param(x) for x in value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value)) if value != int(value) else str(int(value))


def as_scalar(result):
    if isinstance(result, V):
        raise TypeError("height must return a float")
    if not isinstance(result, D):
        raise TypeError(f"height returned {result!r}")
    return result


def value_only(func, u, v, params):
    return as_scalar(func(u, v, params)).v


def central(func, u, v, params, along_u):
    """f64 central difference of the mirror, for the self-check."""
    h = 1e-6 * max(1.0, abs(u if along_u else v))
    wref.ROUND_INPUTS[0] = False
    try:
        if along_u:
            a, b = value_only(func, u + h, v, params), value_only(func, u - h, v, params)
        else:
            a, b = value_only(func, u, v + h, params), value_only(func, u, v - h, params)
    finally:
        wref.ROUND_INPUTS[0] = True
    return (a - b) / (2 * h)


def self_check(prog, case, params, d):
    """Dual tangents vs f64 central differences (smooth points only)."""
    problems = []
    if case.kink or not math.isfinite(d.v):
        return problems
    # The mirror takes the f32-rounded input; differentiate around it.
    from wref import f32

    u, v = f32(case.u), f32(case.v)
    for name, along_u, got in (("F_u", True, d.du), ("F_v", False, d.dv)):
        fd = central(prog.func, u, v, params, along_u)
        # f64 rounding of F, amplified by 1/(2h), for large F.
        noise = 1e-9 * abs(d.v)
        if not math.isfinite(got) or abs(fd - got) > 1e-5 * max(1.0, abs(got)) + noise:
            problems.append(f"{prog.name}: {case.u},{case.v} {case.params}: dual {name}={got} vs central {fd}")
    return problems


def render_case(prog, case):
    params = dict(prog.defaults)
    params.update(case.params)
    d = as_scalar(prog.func(case.u, case.v, params))
    head = "// eval"
    if case.params:
        items = [f"{k}={fmt_param(val)}" for k, val in case.params.items()]
        sep = "; " if any("," in it for it in items) else ", "
        head += "[" + sep.join(items) + "]"
    line = f"{head}: {fmt_param_point(case.u)}, {fmt_param_point(case.v)} => {fmt(d.v)}, {fmt(d.du)}, {fmt(d.dv)}"
    if case.kink:
        line += " // kink"
    lines = []
    if case.bug:
        lines.append(f"// known-bug: {case.bug}")
    lines.append(line)
    return lines, self_check(prog, case, params, d)


def fmt_param_point(x):
    return repr(float(x)) if x != int(x) else str(int(x))


def regenerate(prog, check_only):
    path = os.path.join(OK_DIR, prog.name)
    with open(path, encoding="utf-8", newline="") as f:
        text = f.read()
    newline = "\r\n" if "\r\n" in text else "\n"
    old = text.split(newline)
    try:
        at = [line.lstrip("\ufeff") for line in old].index(MARKER)
    except ValueError:
        return [f"{prog.name}: no `{MARKER}` line"], False
    end = at + 1
    while end < len(old) and old[end].startswith(("// eval", "// known-bug", "// tolerance")):
        end += 1
    block = []
    problems = []
    if prog.tolerance is not None:
        block.append(f"// tolerance: {prog.tolerance:g}")
    for case in prog.cases:
        lines, p = render_case(prog, case)
        block.extend(lines)
        problems.extend(p)
    new = old[: at + 1] + block + old[end:]
    changed = new != old
    if changed and not check_only:
        with open(path, "w", encoding="utf-8", newline="") as f:
            f.write(newline.join(new))
    return problems, changed


def main(argv):
    check_only = "--check" in argv
    names = [a for a in argv if not a.startswith("--")]
    problems = []
    stale = []
    seen = set()
    for prog in PROGRAMS:
        seen.add(prog.name)
        if names and prog.name not in names and prog.name.removesuffix(".bump") not in names:
            continue
        p, changed = regenerate(prog, check_only)
        problems.extend(p)
        if changed:
            stale.append(prog.name)
    on_disk = {n for n in os.listdir(OK_DIR) if n.endswith(".bump")}
    # A file may keep hand-written expectations instead (its marker line
    # says "// expectations: by hand").
    by_hand = {
        n for n in on_disk
        if "// expectations: by hand" in open(os.path.join(OK_DIR, n), encoding="utf-8").read()
    }
    for missing in sorted(on_disk - seen - by_hand):
        problems.append(f"{missing}: no mirror in tests/tools/programs.py")
    for p in problems:
        print("PROBLEM:", p)
    if check_only:
        for s in stale:
            print("stale:", s)
    else:
        for s in stale:
            print("updated:", s)
    total = sum(len(p.cases) for p in PROGRAMS)
    print(f"{len(PROGRAMS)} programs, {total} eval lines")
    return 1 if problems or (check_only and stale) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))


__all__ = ["Case"]
