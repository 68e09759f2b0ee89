"""Seeding and restarting of the lanes of a :class:`~mesc.envs.batched.GameBatch`.

Shared by the batched environments (:mod:`mesc.envs.vector`, :mod:`mesc.envs.multiagent`).
Each lane has its own random generator, seeded as Gymnasium seeds an environment
(``gymnasium.utils.seeding.np_random``): a seeded start plays the game of that seed, and
every later start draws a new game seed from the lane's generator -- what a single
environment does on ``reset(seed=s)`` and then ``reset()``.  A game that ends is restarted
on the next step (Gymnasium's "next-step" autoreset): that step returns its first
observation, a zero reward and no episode end, and ignores its action.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from .batched import GameBatch, lane_indices

#: Game seeds are drawn below this bound (as the single environments draw them).
SEED_BOUND = 2**31 - 1


def lane_seeds(seed, n: int) -> list[int | None]:
    """Per-lane seeds from ``seed``: None, an int (lane ``i`` gets ``seed + i``, as
    Gymnasium's vector environments) or a sequence of ``n`` ints or None."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        if seed < 0:
            raise ParameterError(f"`seed` must be non-negative, got {seed!r}")
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, str | bytes) or not hasattr(seed, "__iter__"):
        raise ParameterError(
            f"`seed` must be None, a non-negative integer or a sequence of {n} of them, "
            f"got {seed!r}"
        )
    seeds = list(seed)
    if len(seeds) != n:
        raise ParameterError(f"`seed` must hold {n} seeds (one per game), got {len(seeds)}")
    for s in seeds:
        if s is not None and (isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0):
            raise ParameterError(f"every seed must be a non-negative integer or None, got {s!r}")
    return [None if s is None else int(s) for s in seeds]


class Lanes:
    """A game batch with per-lane generators and next-step restarts.

    Parameters
    ----------
    batch : GameBatch
        The games.
    auto_reset : bool
        Restart a finished game on the next step (else the lane runs on frozen in its end).
    """

    def __init__(self, batch: GameBatch, auto_reset: bool = True) -> None:
        self.batch = batch
        self.auto_reset = bool(auto_reset)
        n = batch.num_envs
        self.rngs: list[np.random.Generator | None] = [None] * n
        self.pending = np.zeros(n, dtype=bool)
        self.n_pending = 0  # lanes pending
        self.started = False

    def _game_seed(self, lane: int, seed: int | None) -> int:
        if seed is not None or self.rngs[lane] is None:
            from gymnasium.utils import seeding  # (not at every restart: it costs a lookup)

            self.rngs[lane], _ = seeding.np_random(seed)
            if seed is not None:
                return seed
        rng = self.rngs[lane]
        assert rng is not None
        return int(rng.integers(0, SEED_BOUND))

    def reset(self, seed=None) -> None:
        """Start every game (sample 0 of the block)."""
        n = self.batch.num_envs
        per = lane_seeds(seed, n)
        games = [self._game_seed(b, per[b]) for b in range(n)]
        self.batch.reset(games)
        self.pending[:] = False
        self.n_pending = 0
        self.started = True

    def reset_at(self, lanes, seed=None) -> None:
        """Restart the games of ``lanes`` now (``seed``: as :func:`lane_seeds`)."""
        lanes = lane_indices(lanes, self.batch.num_envs)
        per = lane_seeds(seed, lanes.size)
        games = [self._game_seed(int(b), per[i]) for i, b in enumerate(lanes)]
        self.batch.reset_lanes(lanes, games)
        self.pending[lanes] = False
        self.n_pending = int(np.count_nonzero(self.pending))

    def step(self, commands: np.ndarray) -> tuple[dict, np.ndarray]:
        """Advance every lane; returns the outcome (see :meth:`GameBatch.outcome`) with the
        restarted lanes' entries zeroed, and the mask of the lanes restarted now."""
        if not self.started:
            raise ParameterError("call reset() before step()")
        gb = self.batch
        gb.step(commands)
        out = gb.outcome()
        restarted, n_end = self.pending, gb.n_ended
        if self.n_pending:
            self.pending = np.zeros_like(restarted)  # (restarted stays this step's mask)
            self.reset_at(np.flatnonzero(restarted))
            out["rewards"][restarted] = 0.0
            out["terminated"][restarted] = False
            out["truncated"][restarted] = False
            n_end = int(np.count_nonzero(out["terminated"] | out["truncated"]))
        if self.auto_reset:
            self.pending = out["terminated"] | out["truncated"]
            self.n_pending = n_end
        else:
            self.pending = np.zeros_like(restarted)
        return out, restarted
