"""Gymnasium ``mesc/Pursuit-v0``: one learning pursuer among MESC teammates.

The learner is pursuer ``learner`` (default 0); the other pursuers follow
:class:`~mesc.envs.policies.MescPolicy`, the evaders their scenario motion.  Observation,
action and reward are the learner's in :mod:`mesc.envs.parallel`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from .parallel import RENDER_MODES, MescParallelEnv
from .policies import default_policies


class PursuitEnv(gym.Env):
    """Single-agent view of a mesc game (see the module docstring)."""

    metadata = {"render_modes": RENDER_MODES, "render_fps": 10}

    def __init__(
        self, scenario="C1", learner: int = 0, render_mode: str | None = None, **kwargs
    ) -> None:
        self.game = MescParallelEnv(scenario, render_mode=render_mode, **kwargs)
        self.agent = f"pursuer_{learner}"
        if self.agent not in self.game.possible_agents:
            from ..errors import ParameterError

            raise ParameterError(
                f"`learner` must be a pursuer index below {self.game.counts[0]}, got {learner!r}"
            )
        self.observation_space = self.game.observation_space(self.agent)
        self.action_space = self.game.action_space(self.agent)
        self.render_mode = render_mode
        self._others: dict[str, Any] = {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**31 - 1))
        obs, infos = self.game.reset(seed=seed, options=options)
        self._others = {a: p for a, p in default_policies(self.game).items() if a != self.agent}
        self._obs = obs
        return obs[self.agent], infos[self.agent]

    def step(self, action):
        actions = {a: p(self._obs[a]) for a, p in self._others.items() if a in self.game.agents}
        actions[self.agent] = np.asarray(action, dtype=np.float64)
        obs, rew, term, trunc, info = self.game.step(actions)
        self._obs = obs
        return (
            obs[self.agent],
            rew[self.agent],
            term[self.agent],
            trunc[self.agent],
            info[self.agent],
        )

    def render(self):
        return self.game.render()

    def close(self) -> None:
        self.game.close()
