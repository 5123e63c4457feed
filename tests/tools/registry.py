"""The registry of corpus programs: which file, which mirror, which points."""

from dataclasses import dataclass, field

PROGRAMS = []


@dataclass
class Case:
    u: float
    v: float
    params: dict = field(default_factory=dict)
    # A point at a kink: the driver skips its finite-difference cross-check.
    kink: bool = False
    # A known compiler bug: the driver counts this line as a visible skip.
    bug: str = ""


@dataclass
class Program:
    name: str
    func: object
    cases: list
    defaults: dict
    tolerance: float = None


def program(name, defaults=None, tolerance=None):
    """Decorator: `@program("x.bump", {"pick": 0})` then `.cases = [...]` via `cases()`."""

    def register(func):
        prog = Program(name=name, func=func, cases=[], defaults=defaults or {}, tolerance=tolerance)
        PROGRAMS.append(prog)
        func.prog = prog
        return func

    return register


def cases(func, *items):
    """Adds cases: tuples (u, v), (u, v, params) or Case objects."""
    for it in items:
        if isinstance(it, Case):
            func.prog.cases.append(it)
        elif len(it) == 2:
            func.prog.cases.append(Case(it[0], it[1]))
        else:
            func.prog.cases.append(Case(it[0], it[1], dict(it[2])))


def picks(func, picks_and_points, kink_points=()):
    """Cases for every `pick` value at every point; `kink_points` are (pick, u, v)."""
    for pick, points in picks_and_points:
        for u, v in points:
            func.prog.cases.append(Case(u, v, {"pick": pick}))
    for pick, u, v in kink_points:
        func.prog.cases.append(Case(u, v, {"pick": pick}, kink=True))


def mark_bug(func, text, **match):
    """Marks the cases whose params include `match` as a known compiler bug."""
    hit = 0
    for c in func.prog.cases:
        if all(c.params.get(k) == val for k, val in match.items()):
            c.bug = text
            hit += 1
    assert hit, f"mark_bug matched no case of {func.prog.name}"
