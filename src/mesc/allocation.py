"""Task allocation of pursuers to evaders (beyond the paper, which has one evader).

Rules (``[allocation] rule = ...`` in a scenario file, :class:`Allocation` in Python):

``fixed``
    each pursuer chases the evader its ``target`` names, for the whole game (the paper's
    setting, and the default);
``balanced``
    balanced groups by optimal assignment on distance: with ``N`` pursuers and ``M``
    evaders every evader gets ``N // M`` pursuers and ``N % M`` of them one more, and among
    all such assignments the one with the least total pursuer-evader distance is chosen
    (Hungarian algorithm on the slot-expanded cost matrix).  It is computed at ``t = 0``
    and again every ``period`` seconds (``inf``: never again) on the current positions.

Each group runs its own MESC around its evader: the pair term of eq. (30) couples pursuers
of the same group only, and pursuers of other groups enter the obstacle term of eq. (31)
at their current positions, like moving obstacles.  With one evader every pursuer is in
the same group and the law is the paper's.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from . import _validate as v
from ._jit import jit, kernel
from .errors import ScenarioError

RULES = ("fixed", "balanced")
#: Offset that makes every mandatory slot cheaper than any optional one (m).
_MANDATORY = 1.0e7


@dataclass(frozen=True)
class Allocation:
    """How pursuers are assigned to evaders.

    Parameters
    ----------
    rule : {"fixed", "balanced"}
        See the module docstring.
    period : float
        Re-allocation period (s) of the ``balanced`` rule; ``inf`` allocates once, at t = 0.
    """

    rule: str = "fixed"
    period: float = math.inf

    def __post_init__(self) -> None:
        if self.rule not in RULES:
            raise ScenarioError(
                f"`allocation.rule` must be one of {', '.join(map(repr, RULES))}, got {self.rule!r}"
            )
        v.positive_or_inf("allocation.period", self.period)
        if self.rule == "fixed" and self.period != math.inf:
            raise ScenarioError(
                f"`allocation.period` applies to rule 'balanced' only, got {self.period!r} "
                "with rule 'fixed'"
            )


#: Scratch of the assignment (allocated once per block: the stages allocate nothing).
AllocWork = namedtuple("AllocWork", ["cost", "owner", "col", "u", "vv", "p", "way", "minv", "used"])


@jit
def workspace(n_p, n_e):
    """The scratch :func:`allocate_balanced` needs for ``n_p`` pursuers and ``n_e`` evaders."""
    m = max(n_e * (n_p // n_e + 1), 1)
    return AllocWork(
        np.zeros((max(n_p, 1), m)), np.zeros(m, dtype=np.int64),
        np.zeros(max(n_p, 1), dtype=np.int64), np.zeros(max(n_p, 1) + 1), np.zeros(m + 1),
        np.zeros(m + 1, dtype=np.int64), np.zeros(m + 1, dtype=np.int64), np.zeros(m + 1),
        np.zeros(m + 1, dtype=np.bool_),
    )  # fmt: skip


@kernel
def hungarian(cost, out, ws):
    """Minimum-cost assignment of every row to a distinct column (rows <= columns).

    ``cost`` (n, m) with ``n <= m``; writes the column of each row into ``out`` (n,).
    O(n^2 m) shortest augmenting paths with potentials (Kuhn-Munkres).  ``ws``: the scratch
    of :func:`workspace` (the stages run where nothing may be allocated).
    """
    n, m = cost.shape
    u = ws.u[: n + 1]
    vv = ws.vv[: m + 1]
    p = ws.p[: m + 1]
    way = ws.way[: m + 1]
    minv = ws.minv[: m + 1]
    used = ws.used[: m + 1]
    u[:] = 0.0
    vv[:] = 0.0
    p[:] = 0
    way[:] = 0
    for i in range(1, n + 1):
        p[0] = i
        j0 = 0
        minv[:] = np.inf
        used[:] = False
        while True:
            used[j0] = True
            i0 = p[j0]
            delta = np.inf
            j1 = 0
            for j in range(1, m + 1):
                if not used[j]:
                    cur = cost[i0 - 1, j - 1] - u[i0] - vv[j]
                    if cur < minv[j]:
                        minv[j] = cur
                        way[j] = j0
                    if minv[j] < delta:
                        delta = minv[j]
                        j1 = j
            for j in range(m + 1):
                if used[j]:
                    u[p[j]] += delta
                    vv[j] -= delta
                else:
                    minv[j] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while True:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
            if j0 == 0:
                break
    for j in range(1, m + 1):
        if p[j] != 0:
            out[p[j] - 1] = j - 1


@kernel
def allocate_balanced(st, n_p, n_e, out, ws):
    """Balanced optimal assignment of the pursuers (rows ``0..n_p-1`` of ``st``) to the
    evaders (rows ``n_p..n_p+n_e-1``), on current positions; evader index per pursuer into
    ``out`` (n_p,).  ``ws``: the scratch of :func:`workspace`."""
    base = n_p // n_e
    extra = n_p % n_e
    n_slots = n_e * base + (n_e if extra > 0 else 0)
    cost = ws.cost[:, :n_slots]
    owner = ws.owner[:n_slots]
    for i in range(n_p):
        c = 0
        for e in range(n_e):
            dx = st[i, 0] - st[n_p + e, 0]
            dy = st[i, 1] - st[n_p + e, 1]
            d = math.sqrt(dx * dx + dy * dy)
            for _ in range(base):  # every evader's first N // M slots must be filled
                cost[i, c] = d - _MANDATORY
                owner[c] = e
                c += 1
            if extra > 0:  # one optional slot each; N % M of them get used
                cost[i, c] = d
                owner[c] = e
                c += 1
    col = ws.col
    hungarian(cost, col, ws)
    for i in range(n_p):
        out[i] = owner[col[i]]


@jit
def _allocate(st, n_p, n_e, out, ws):
    allocate_balanced(st, n_p, n_e, out, ws)


def allocate(pursuers, evaders) -> np.ndarray:
    """Balanced optimal assignment (rule ``balanced``) of pursuers to evaders.

    Parameters
    ----------
    pursuers : array_like, shape (N, 2)
        Pursuer positions (m).
    evaders : array_like, shape (M, 2)
        Evader positions (m).

    Returns
    -------
    ndarray of int, shape (N,)
        The evader index of each pursuer.
    """
    p = np.asarray(pursuers, dtype=float)
    e = np.asarray(evaders, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0:
        raise ScenarioError(f"`pursuers` must have shape (N, 2) with N >= 1, got {p.shape}")
    if e.ndim != 2 or e.shape[1] != 2 or len(e) == 0:
        raise ScenarioError(f"`evaders` must have shape (M, 2) with M >= 1, got {e.shape}")
    for name, arr in (("pursuers", p), ("evaders", e)):
        if not np.all(np.isfinite(arr)):
            raise ScenarioError(f"`{name}` must hold finite positions (m), got {arr.tolist()!r}")
    with np.errstate(over="ignore"):
        dist = np.linalg.norm(p[:, None, :] - e[None, :, :], axis=2)
    if not np.all(np.isfinite(dist)):
        raise ScenarioError("pursuer-evader distances overflow; positions must be below ~1e150 m")
    st = np.ascontiguousarray(np.vstack([p, e]))
    out = np.empty(len(p), dtype=np.int64)
    _allocate(st, len(p), len(e), out, workspace(len(p), len(e)))
    return out
