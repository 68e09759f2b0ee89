"""A batched multi-agent API in the style of VMAS: dicts of agent -> ``(B, ...)`` arrays.

:class:`BatchedParallelEnv` steps ``B`` games per call on the compiled driver.  Agents are
``pursuer_0..`` and ``evader_0..``; those listed in ``agents`` act (default: all), the others
follow the scenario's laws at every sample (the controller kind, the evader motions).  The
spaces of one agent in one game are those of the PettingZoo environment
(:func:`mesc.envs.parallel_env`, the view of one game of this class)::

    env = mesc.envs.BatchedParallelEnv(num_envs=1024)
    obs, infos = env.reset(seed=0)                   # obs["pursuer_0"].shape == (1024, D)
    actions = {a: np.random.uniform(-1, 1, (1024, 2)) for a in env.agents}
    obs, rewards, terminations, truncations, infos = env.step(actions)

With ``auto_reset`` (default) a game that ended restarts on the next step (that step returns
its first observation, a zero reward, no end); otherwise call :meth:`reset_at`.
With ``device="cpu"`` (and torch installed) the arrays are returned as torch tensors sharing
memory with the NumPy arrays (no copy).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import ParameterError
from . import layout
from .batched import GameBatch, Rewards, actions_as_commands, load
from .lanes import Lanes


def agent_names(n_p: int, n_e: int) -> list[str]:
    """``pursuer_0..``, then ``evader_0..`` (engine order)."""
    return [f"pursuer_{i}" for i in range(n_p)] + [f"evader_{j}" for j in range(n_e)]


class BatchedParallelEnv:
    """B mesc games, every agent's data batched (see the module docstring).

    Parameters
    ----------
    scenario : Scenario, str or None
        The game (None: :func:`mesc.envs.batched.default_scenario`).
    num_envs : int
        Games ``B``.
    agents : sequence of str, optional
        The acting agents (default all); the others follow the scenario's laws.
    auto_reset : bool
        Restart finished games on the next step.
    device : {None, "cpu"}
        ``"cpu"``: return torch tensors (zero-copy views of the arrays).
    **kwargs
        Of :class:`~mesc.envs.batched.GameBatch` (``frame_skip``, ``max_cycles``,
        ``length_scale``, ``rewards``, ``terminate_on_encircle``, ...).
    """

    def __init__(
        self,
        scenario=None,
        num_envs: int = 1,
        *,
        agents: Sequence[str] | None = None,
        auto_reset: bool = True,
        device: str | None = None,
        **kwargs,
    ) -> None:
        sc = load(scenario)
        names = agent_names(len(sc.pursuers), len(sc.evaders))
        acting = list(names) if agents is None else list(agents)
        unknown = [a for a in acting if a not in names]
        if unknown or len(set(acting)) != len(acting) or not acting:
            raise ParameterError(f"`agents` must be distinct names among {names}, got {acting}")
        if device not in (None, "cpu"):
            raise ParameterError(f"`device` must be None or 'cpu', got {device!r}")
        if device == "cpu":
            try:
                import torch  # noqa: F401
            except ImportError:
                raise ParameterError("device='cpu' needs torch (pip install torch)") from None
        self.device = device
        if "rewards" in kwargs and isinstance(kwargs["rewards"], dict):
            kwargs["rewards"] = Rewards(**kwargs["rewards"])
        self.possible_agents = [a for a in names if a in acting]
        self.robots = np.array([names.index(a) for a in self.possible_agents], dtype=np.int64)
        self.game = GameBatch(sc, num_envs, learners=self.robots.tolist(), **kwargs)
        self.lanes = Lanes(self.game, auto_reset=auto_reset)
        self.num_envs = self.game.num_envs
        self.agents = list(self.possible_agents)
        from gymnasium import spaces

        g = self.game
        self._obs_spaces = {
            a: spaces.Box(-1.0, 1.0, shape=(self._obs_size(a),), dtype=np.float32)
            for a in self.possible_agents
        }
        self._act_spaces = {
            a: spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32) for a in self.possible_agents
        }
        n_state = sum(self._obs_size(a) for a in names)
        self.state_space = spaces.Box(-1.0, 1.0, shape=(n_state,), dtype=np.float32)
        self.counts = (g.n_p, g.n_e, g.n_o)

    def _obs_size(self, agent: str) -> int:
        g = self.game
        if agent.startswith("pursuer"):
            return layout.pursuer_size(g.n_p, g.n_e, g.n_o)
        return layout.evader_size(g.n_p, g.n_o)

    def observation_space(self, agent: str):
        """The observation space of ``agent`` in one game (a float32 Box in [-1, 1])."""
        return self._obs_spaces[agent]

    def action_space(self, agent: str):
        """The action space of ``agent`` in one game (float32 Box [-1, 1]^2)."""
        return self._act_spaces[agent]

    # ------------------------------------------------------------------ data

    def _out(self, x):
        if self.device is None:
            return x
        import torch

        return torch.from_numpy(np.ascontiguousarray(x))

    def _observe(self) -> dict:
        obs_p, obs_e = layout.observe(self.game, self.robots)
        n_p, k = self.game.n_p, int(np.count_nonzero(self.robots < self.game.n_p))
        obs = {}
        for i, (a, r) in enumerate(zip(self.possible_agents, self.robots, strict=True)):
            obs[a] = self._out(obs_p[:, i] if r < n_p else obs_e[:, i - k])
        return obs

    def _infos(self) -> dict:
        g = self.game
        common = {
            "t": g.time(),
            "encircled": g.encircled.copy(),
            "captured": g.captured.copy(),
            "collision": g.collided.copy(),
            "diverged": g.diverged.copy(),
        }
        return {a: common for a in self.possible_agents}

    def state(self) -> np.ndarray:
        """The global state of every game, ``(B, S)`` float32: every robot's observation
        (pursuers, then evaders), concatenated, built from the true state (a centralised
        critic's privileged view: no sensing imperfection)."""
        obs_p, obs_e = layout.observe(self.game, true_state=True)
        b = self.num_envs
        return np.concatenate([obs_p.reshape(b, -1), obs_e.reshape(b, -1)], axis=1)

    # ------------------------------------------------------------------ API

    def reset(self, seed=None, options: dict | None = None):
        """Start every game: ``seed`` None, an int (game ``i`` gets ``seed + i``) or one per game.

        Returns ``(observations, infos)``, each a dict by agent."""
        self.lanes.reset(seed)
        self.agents = list(self.possible_agents)
        return self._observe(), self._infos()

    def reset_at(self, lanes, seed=None):
        """Restart the games ``lanes`` now; returns the observations of every game."""
        self.lanes.reset_at(lanes, seed)
        return self._observe()

    def commands(self, actions: dict) -> np.ndarray:
        """Actions (agent -> ``(B, 2)`` in [-1, 1]) as commands ``(B, L, 2)`` (m/s); an
        agent left out commands zero."""
        u = np.zeros((self.num_envs, len(self.possible_agents), 2))
        for i, a in enumerate(self.possible_agents):
            if a not in actions:
                continue
            wrong = actions_as_commands(actions[a], self.game.vmax, u[:, i])
            if wrong:
                raise ParameterError(
                    f"action of {a} must be {self.num_envs} x 2 finite numbers in [-1, 1], {wrong}"
                )
        unknown = set(actions) - set(self.possible_agents)
        if unknown:
            raise ParameterError(
                f"actions for unknown agents {sorted(unknown)}; agents are {self.possible_agents}"
            )
        return u

    def step(self, actions: dict):
        """One step of every game: ``(obs, rewards, terminations, truncations, infos)``,
        dicts by agent of ``(B, ...)`` arrays (the ends are the game's, for every agent)."""
        out, _ = self.lanes.step(self.commands(actions))
        obs = self._observe()
        rew = {
            a: self._out(out["rewards"][:, r])
            for a, r in zip(self.possible_agents, self.robots, strict=True)
        }
        term = {a: self._out(out["terminated"]) for a in self.possible_agents}
        trunc = {a: self._out(out["truncated"]) for a in self.possible_agents}
        return obs, rew, term, trunc, self._infos()

    def close(self) -> None:
        """Release the games."""
        self.game.stepper = None
