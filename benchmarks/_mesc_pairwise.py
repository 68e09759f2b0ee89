"""The paper's modified ESC, eq. (29)-(31), written as a pairwise plug-in (docs/plugins.md):
the "plug-in as costly as MESC" of ``plugin_rate.py``.  Importing it registers the kind
``mesc_pairwise``; its defaults are the Table V gains of PEG_random."""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

import mesc
from mesc.plugins import rows


@dataclass(frozen=True)
class PairwiseEscParams:
    """Eq. (29)-(31)'s gains and distances under names of the plug-in's own."""

    gain: float = 10.0
    gain_at: float = 0.0009
    gain_aa: float = 0.012
    gain_ao: float = 0.048
    dist_it: float = 3.0
    dist_ij: float = 5.0
    dist_ik: float = 8.0


R = rows(PairwiseEscParams)


@njit
def target(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p):
    c = p[R.gain] * p[R.gain_at] * (d - p[R.dist_it])
    return tvx - c * (x - tx), tvy - c * (y - ty)


@njit
def neighbour(x, y, xj, yj, d, p):
    c = p[R.gain] * p[R.gain_aa] * (d - p[R.dist_ij])
    return -c * (x - xj), -c * (y - yj)


@njit
def obstacle(x, y, ox, oy, d, radius, p):
    c = p[R.gain] * p[R.gain_ao] * (d - p[R.dist_ik])
    return -c * (x - ox), -c * (y - oy)


if "mesc_pairwise" not in mesc.controllers.kinds():
    mesc.register_controller(
        "mesc_pairwise", PairwiseEscParams, target, neighbour, obstacle,
        summary="eq. (29)-(31) as a pairwise plug-in (benchmark)",
        reference="the paper, Section II.C",
    )  # fmt: skip
