"""Gymnasium ``mesc/Pursuit-v0``: one learning agent in one game.

A view of a batch of one game (:class:`~mesc.envs.vector.PursuitVectorEnv`, same arguments,
spaces, rewards and roles): ``reset(seed=s)`` plays the game of seed ``s``, ``reset()``
draws a new game from the environment's generator.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ..errors import ParameterError
from .parallel import RENDER_MODES, frame_of
from .vector import PursuitVectorEnv


class PursuitEnv(gym.Env):
    """One mesc game with one learning agent (see :mod:`mesc.envs.vector` for the arguments).

    ``render_mode="rgb_array"`` gives a 400 x 400 RGB frame of the game (``"human"`` where a
    display exists).
    """

    metadata: dict[str, Any] = {"render_modes": RENDER_MODES, "render_fps": 20}

    def __init__(self, scenario=None, *, render_mode: str | None = None, **kwargs) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ParameterError(
                f"`render_mode` must be None or one of {RENDER_MODES} here, got {render_mode!r}"
            )
        self.vec = PursuitVectorEnv(1, scenario, **kwargs)
        self.observation_space = self.vec.single_observation_space
        self.action_space = self.vec.single_action_space
        self.render_mode = render_mode
        self._fig: Any = None

    @property
    def game(self):
        """The simulator (:class:`~mesc.envs.batched.GameBatch` of one game)."""
        return self.vec.game

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        game_seed = seed if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        obs, _ = self.vec.reset(seed=[game_seed])
        return obs[0], {k: v[0].item() for k, v in self.vec._infos().items()}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ParameterError(f"an action is two numbers in [-1, 1], got shape {a.shape}")
        lanes = self.vec.lanes
        out, _ = lanes.step(self.vec.commands(a[None]))
        lanes.pending[:] = False  # a single environment is reset by its user
        obs = self.vec._obs()[0]
        info: dict[str, Any] = {k: v[0].item() for k, v in self.vec._infos().items()}
        term, trunc = bool(out["terminated"][0]), bool(out["truncated"][0])
        if term or trunc:
            info["metrics"] = self.game.metrics(0)
        return obs, float(out["rewards"][0, self.vec.robot]), term, trunc, info

    def render(self):
        if self.render_mode is None:
            return None
        frame = frame_of(self.game, 0)
        if self.render_mode == "human":
            from .parallel import show

            self._fig = show(self._fig, frame)
            return None
        return frame

    def close(self) -> None:
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig[0])
            self._fig = None
