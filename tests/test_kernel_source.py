"""The kernels' loops stay free of write-back selects (mesc._jit.kept), and kept() is the
identity on the values it is used on."""

import ast
import math
import re
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from numba import njit

import mesc
from mesc._jit import kept, kernel, n_lanes, specialise

SRC = Path(mesc.__file__).resolve().parent


#: ``a[i] = new if c else a[i]``, ``a[i] = min(a[i], new)``: LLVM stores the unchanged
#: value conditionally, with masked stores, several times slower on AMD cores.  The
#: unchanged value may be the element itself or a local loaded from it earlier in the
#: same function (``x = a[i]`` ... ``a[i] = new if c else x``).
def _is_element(e: ast.expr, element: str, loaded: dict[str, str]) -> bool:
    """Whether ``e`` is ``element`` itself or a local last loaded from it."""
    return ast.unparse(e) == element or (isinstance(e, ast.Name) and loaded.get(e.id) == element)


def write_back_selects(text: str) -> set[str]:
    """The stripped source lines of ``text`` that store a select (or min/max) of the
    element they store to."""
    lines = text.splitlines()
    found = set()
    for fn in ast.walk(ast.parse(text)):
        if not isinstance(fn, ast.FunctionDef):
            continue
        loaded: dict[str, str] = {}  # local name -> the element it was last loaded from
        # the assignments in source order, the loops' bodies included
        body = sorted(
            (n for n in ast.walk(fn) if isinstance(n, ast.Assign | ast.AugAssign)),
            key=lambda n: (n.lineno, n.col_offset),
        )
        for node in body:
            if isinstance(node, ast.AugAssign):
                if isinstance(node.target, ast.Name):
                    loaded.pop(node.target.id, None)  # no longer the element's value
                continue
            if len(node.targets) != 1:
                continue
            target, value = node.targets[0], node.value
            if isinstance(target, ast.Name):
                if isinstance(value, ast.Subscript):
                    loaded[target.id] = ast.unparse(value)
                else:
                    loaded.pop(target.id, None)
                continue
            if not isinstance(target, ast.Subscript):
                continue
            t = ast.unparse(target)
            arms: list[ast.expr] = []
            if isinstance(value, ast.IfExp):
                arms = [value.body, value.orelse]
            elif isinstance(value, ast.Call) and getattr(value.func, "id", "") in ("min", "max"):
                arms = list(value.args)
            hit = any(_is_element(e, t, loaded) for e in arms)
            if hit:
                found.add(lines[node.lineno - 1].strip())
    return found


#: The ones left, each off the hot path or without an exact rewrite.
ALLOWED = {
    # the dropout holds the last measurement (positions and velocities may be -0.0, which
    # kept() would make +0.0); the positions' pass loads both values first (measured
    # vectorised: 0.30 ns per object and game), the velocities are one row of each block
    ("imperfections.py", "X[r, ln] = hx if drop else x"),
    ("imperfections.py", "Y[r, ln] = hy if drop else y"),
    ("imperfections.py", "W.mvx[e, ln] = S.hvx[e, ln] if drop else W.mvx[e, ln]"),
    ("imperfections.py", "W.mvy[e, ln] = S.hvy[e, ln] if drop else W.mvy[e, ln]"),
    # the wheel limit keeps the velocities of the robots within it (velocities may be
    # -0.0); loaded before the select, only with actuation.wheel_speed_limit on, measured
    # near its arithmetic (the sincos of each robot's heading; docs/robustness.md, Cost)
    ("imperfections.py", "W.n3[r, ln] = (v * c - a * w * s if full else v) if over else n3"),
    ("imperfections.py", "W.n4[r, ln] = (v * s + a * w * c if full else w) if over else n4"),
    ("imperfections.py", "W.n5[r, ln] = w if (over and full) else n5"),
    # only once some lane of the block has stopped
    ("stages.py", "old[r, ln] = new[r, ln] if active[ln] else old[r, ln]"),
    # integers (x + 0 folds away) and no faster form measured
    ("stages.py", "W.fb[ln] = r if (not good and W.fb[ln] < 0) else W.fb[ln]"),
    # once per block, when it is made
    ("stages.py", "c_po[ln] = max(c_po[ln], reach2[o, ln])"),
}


def test_kernels_have_no_write_back_selects_but_the_listed_ones():
    found = set()
    for path in sorted(SRC.rglob("*.py")):
        text = path.read_text()
        if "@kernel" not in text and "@jit" not in text:
            continue  # plain Python (figures, files): no compiled loops
        found |= {(path.name, line) for line in write_back_selects(text)}
    assert found - ALLOWED == set(), "use kept() or add `term if c else -0.0` (mesc._jit.kept)"
    # the check finds what it is meant to find (and the list is not stale)
    assert found == ALLOWED


def test_the_write_back_check_sees_each_form():
    def hits(src: str) -> set[str]:
        return write_back_selects("def f(W, acc, x, d2, pair, c):\n" + src)

    assert hits("    W.gx[i, ln] = gx + t if pair else W.gx[i, ln]\n")
    assert hits("    W.gx[i, ln] = W.gx[i, ln] if pair else gx\n")
    assert hits("    acc[0, ln] = min(acc[0, ln], d2)\n")
    assert hits("    old = acc[0, ln]\n    acc[0, ln] = d2 if c else old\n")
    assert not hits("    acc[0, ln] = min(kept(acc[0, ln]), d2)\n")
    # a local loaded from another element, or loaded and then replaced, is a plain select
    assert not hits("    old = acc[1, ln]\n    acc[0, ln] = d2 if c else old\n")
    assert not hits("    old = acc[0, ln]\n    old = 2.0 * d2\n    acc[0, ln] = d2 if c else old\n")
    assert not hits("    old = acc[0, ln]\n    old += d2\n    acc[0, ln] = d2 if c else old\n")


@njit
def _kept_all(a):
    out = np.empty_like(a)
    for i in range(a.size):
        out[i] = kept(a[i])
    return out


@njit
def _plus(a, z):
    """``a + z`` element by element, ``z`` given at run time (a constant would be folded)."""
    out = np.empty_like(a)
    for i in range(a.size):
        out[i] = a[i] + z[i]
    return out


@given(st.lists(st.floats(allow_nan=False, allow_infinity=True, allow_subnormal=True), min_size=1))
def test_kept_is_the_identity_bit_for_bit_except_on_minus_zero(xs):
    a = np.array(xs, dtype=float)
    a = a[~((a == 0.0) & np.signbit(a))]  # -0.0 excluded: kept() makes it +0.0 (documented)
    a = np.concatenate([a, [np.nan, -np.nan, math.inf, -math.inf, 0.0, 5e-324]])  # quiet NaNs
    assert np.array_equal(_kept_all(a).view(np.int64), a.view(np.int64))
    # the conditional term's neutral element: x + -0.0 is x for every x, -0.0 included
    b = np.concatenate([a, [-0.0]])
    assert np.array_equal(_plus(b, np.full_like(b, -0.0)).view(np.int64), b.view(np.int64))
    assert not np.signbit(_kept_all(np.array([-0.0]))[0])  # the caveat: -0.0 becomes +0.0


#: A loop bound read off an array's lane axis, not from n_lanes().
LANE_BOUND = re.compile(
    r"\bln in range\([\w.]+\.shape\[1\]\)|\bnl\s*=\s*[\w.]+\.shape\[1\]|\bnl\s*=\s*S\.x\.shape\s*$"
)

#: Loops over lanes run once per block (when it is made), where the bound does not matter.
ONCE_PER_BLOCK = {
    ("imperfections.py", "for ln in range(P.shape[1]):"),
    ("imperfections.py", "for ln in range(bx.shape[1]):"),
}


def test_kernels_read_the_lane_count_from_n_lanes():
    """A block of one game runs its kernels compiled with the lane count known
    (mesc.driver.compiled_single): a loop bound taken from an array's shape stays a loop."""
    found = set()
    for path in sorted(SRC.rglob("*.py")):
        text = path.read_text()
        if "@kernel" not in text:
            continue
        for line in text.splitlines():
            if LANE_BOUND.search(line):
                found.add((path.name, line.strip()))
    assert found == ONCE_PER_BLOCK, "use range(n_lanes(S.x)) (mesc._jit.n_lanes)"
    assert LANE_BOUND.search("        for ln in range(S.x.shape[1]):")
    assert LANE_BOUND.search("    nl = S.x.shape[1]")
    assert LANE_BOUND.search("    n_r, nl = S.x.shape")
    assert not LANE_BOUND.search("    nl = n_lanes(S.x)")


@kernel
def _lanes_inner(a):
    return n_lanes(a)


@kernel
def _lanes_outer(a):
    return _lanes_inner(a) * 10


def _lanes_template(a):
    return OUTER(a)  # noqa: F821 - bound by specialise


def test_specialise_with_lanes_binds_the_count_in_every_kernel_called():
    """``lanes=1`` reaches n_lanes through a bound kernel and the kernel it calls; the
    originals (and a copy without ``lanes``) still read the array."""
    a = np.zeros((2, 5))
    one = specialise(_lanes_template, "lanes_test_one", lanes=1, OUTER=_lanes_outer)
    any_ = specialise(_lanes_template, "lanes_test_any", OUTER=_lanes_outer)
    assert one(a) == 10
    assert any_(a) == 50
    assert _lanes_outer(a) == 50
