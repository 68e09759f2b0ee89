"""Random placement by rejection sampling: the drawing law of
:meth:`mesc.world.Scenario.placements`, compiled, for one game or many at once.

A game's points are drawn one at a time, each uniform in its box (x, then y, each
``lo + (hi - lo) * u`` with ``u`` the next double of the game's generator, as NumPy's
``Generator.uniform``), and kept when it is clear of everything placed before it: the fixed
objects, then the points kept.  The generators are the games' ``numpy.random.default_rng(seed)``
(:func:`mesc._pcg64.seed_states`), drawn from as the points need them
(:func:`mesc._pcg64.next_double`).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit
from ._pcg64 import next_double, seed_states

#: Status of a game placed by :func:`place` (else the index of the point that failed).
PLACED = -1


@jit
def place(states, fixed, fixed_r, boxes, radii, sep, max_tries, out, status):
    """Draw the points of every game.

    Parameters
    ----------
    states : (n, 4) uint64
        Each game's generator (:func:`mesc._pcg64.seed_states`), not changed.
    fixed : (F, 2), fixed_r : (F,) float
        The objects placed already (m): centres and radii.
    boxes : (N, 4) float
        Each point's box ``x_min, x_max, y_min, y_max`` (m).
    radii : (N,) float
        Each point's radius (m).
    sep : float
        Clearance kept, surface to surface (m).
    max_tries : int
        Draws per point before giving up.
    out : (n, N, 2) float
        The points (m), written.
    status : (n,) int
        Written: :data:`PLACED` or the index of the point that could not be placed.
    """
    for b in range(states.shape[0]):
        sh, sl, ih, il = states[b, 0], states[b, 1], states[b, 2], states[b, 3]
        status[b] = PLACED
        for i in range(boxes.shape[0]):
            x0 = boxes[i, 0]
            y0 = boxes[i, 2]
            wx = boxes[i, 1] - x0
            wy = boxes[i, 3] - y0
            kept = False
            for _ in range(max_tries):
                sh, sl, u = next_double(sh, sl, ih, il)
                px = x0 + wx * u
                sh, sl, u = next_double(sh, sl, ih, il)
                py = y0 + wy * u
                clear = True
                for q in range(fixed_r.shape[0]):
                    if math.hypot(px - fixed[q, 0], py - fixed[q, 1]) < radii[i] + fixed_r[q] + sep:
                        clear = False
                        break
                for q in range(i if clear else 0):
                    if math.hypot(px - out[b, q, 0], py - out[b, q, 1]) < radii[i] + radii[q] + sep:
                        clear = False
                        break
                if clear:
                    out[b, i, 0] = px
                    out[b, i, 1] = py
                    kept = True
                    break
            if not kept:
                status[b] = i
                break


def draw(seeds, fixed, fixed_r, boxes, radii, sep: float, max_tries: int):
    """The points of the games of ``seeds`` (n,): ``(points (n, N, 2), status (n,))``, as
    :func:`place`."""
    states = seed_states(seeds)
    n, n_pts = states.shape[0], len(radii)
    out = np.zeros((n, n_pts, 2))
    status = np.full(n, PLACED, dtype=np.int64)
    if n_pts:
        place(
            states, np.asarray(fixed, dtype=float).reshape(-1, 2),
            np.asarray(fixed_r, dtype=float).reshape(-1), np.asarray(boxes, dtype=float).reshape(-1, 4),
            np.asarray(radii, dtype=float).reshape(-1), float(sep), int(max_tries), out, status,
        )  # fmt: skip
    return out, status
