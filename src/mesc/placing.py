"""Random placement by rejection sampling: the drawing law of
:meth:`mesc.world.Scenario.placements`, compiled, for one game or many at once.

A game's points are drawn one at a time, each uniform in its box (x, then y, each
``lo + (hi - lo) * u`` with ``u`` the next double of the game's stream, as NumPy's
``Generator.uniform``), and kept when it is clear of everything placed before it: the fixed
objects, then the points kept.  The streams are the games' ``numpy.random.default_rng(seed)``
doubles (:func:`mesc._pcg64.default_doubles`); :func:`place` consumes them.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit
from ._pcg64 import default_doubles

#: Exit codes of :func:`place` per game (else the index of the point that failed).
PLACED, OUT_OF_DRAWS = -1, -2


@jit
def place(streams, fixed, fixed_r, boxes, radii, sep, max_tries, out, status):
    """Draw the points of every game.

    Parameters
    ----------
    streams : (n, M) float
        Each game's uniform doubles in [0, 1), in the order drawn.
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
        Written: :data:`PLACED`, :data:`OUT_OF_DRAWS` (the stream was too short: draw a
        longer one) or the index of the point that could not be placed.
    """
    n, m = streams.shape
    for b in range(n):
        used = 0
        status[b] = PLACED
        for i in range(boxes.shape[0]):
            x0 = boxes[i, 0]
            y0 = boxes[i, 2]
            wx = boxes[i, 1] - x0
            wy = boxes[i, 3] - y0
            kept = False
            for _ in range(max_tries):
                if used + 2 > m:
                    status[b] = OUT_OF_DRAWS
                    break
                px = x0 + wx * streams[b, used]
                py = y0 + wy * streams[b, used + 1]
                used += 2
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
                if status[b] == PLACED:
                    status[b] = i
                break


def draw(seeds, fixed, fixed_r, boxes, radii, sep: float, max_tries: int):
    """The points of the games of ``seeds`` (n,): ``(points (n, N, 2), status (n,))``, as
    :func:`place` (never :data:`OUT_OF_DRAWS`: a game whose stream ran short is drawn
    again with a longer one, the same doubles first)."""
    seeds = [int(s) for s in seeds]
    n, n_pts = len(seeds), len(radii)
    fixed = np.asarray(fixed, dtype=float).reshape(-1, 2)
    fixed_r = np.asarray(fixed_r, dtype=float).reshape(-1)
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    out = np.zeros((n, n_pts, 2))
    status = np.full(n, PLACED, dtype=np.int64)
    if n_pts == 0:
        return out, status
    # rejections are rare where the boxes have room: twice the points' doubles plus some
    # cover nearly every game; the few others are redrawn longer
    width = 2 * n_pts + 16
    todo = np.arange(n)
    while todo.size:
        streams = default_doubles([seeds[b] for b in todo], width)
        o = np.zeros((todo.size, n_pts, 2))
        s = np.empty(todo.size, dtype=np.int64)
        place(streams, fixed, fixed_r, boxes, radii, float(sep), int(max_tries), o, s)
        out[todo], status[todo] = o, s
        todo = todo[s == OUT_OF_DRAWS]
        # enough for every try of every point: the answer is final at this width
        width = min(4 * width, 2 * n_pts * int(max_tries))
    return out, status
