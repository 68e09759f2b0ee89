"""PettingZoo ``ParallelEnv`` over any mesc game: the view of one game of
:class:`~mesc.envs.multiagent.BatchedParallelEnv` (same agents, spaces, rewards, arguments).

Agents ``pursuer_0..`` and ``evader_0..`` (those in ``agents``, default all; the others
follow the scenario's laws at every 5 ms sample).  An action ``(a_x, a_y)`` in [-1, 1]^2
(float32) commands the earth-frame velocity ``a * v_max`` (``v_max`` the speed limit), held
for ``frame_skip`` samples and limited by magnitude to the speed limit as every command;
an agent left out of a step's actions commands zero.  Observations: :mod:`mesc.envs.layout`;
rewards: :class:`mesc.envs.Rewards`; the global state (``state()``, ``state_space``): every
robot's observation of the true state, concatenated (under imperfect sensing, ``[sensing]``,
the pursuers' own observations see their measurements).  An episode ends for every agent
on encirclement, a capture, a contact of the pursuers or a numerical blow-up (terminated)
or after ``max_cycles`` steps (truncated); ``infos[agent]["metrics"]`` then holds the game
metrics of ``mesc run``.  ``reset(seed=s)`` plays the game of seed ``s``; ``reset()`` draws a new game.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from pettingzoo import AECEnv, ParallelEnv

from ..errors import ParameterError
from ..params import ROW
from .multiagent import BatchedParallelEnv

#: Render modes that work here: "human" only where a display exists.
RENDER_MODES = ["rgb_array", "human"] if os.environ.get("DISPLAY") else ["rgb_array"]


def frame_of(game, lane: int) -> np.ndarray:
    """An RGB frame (400 x 400 x 3, uint8) of game ``lane`` of a GameBatch."""
    from .render import render_frame

    s = game.named_state()
    xy = np.stack([s["x"][lane], s["y"][lane]], axis=1)
    ocen, orad = game.obstacles()
    sc = game.template
    c = sc.controller
    d_range = None if game._st.W.P[ROW.d_range2, lane] == np.inf else c.d_range
    return render_frame(
        xy, s["theta"][lane], game.n_p, body_radius=sc.robot.body_radius,
        obstacles=ocen[lane], obstacle_radius=orad[lane], sensing_range=d_range,
        obstacle_ranges=((c.delta_ik, f"δ_ik {c.delta_ik:g} m"), (c.r_obs, f"r_obs {c.r_obs:g} m")),
        time=float(game.time()[lane]),
    )  # fmt: skip


def show(fig, frame: np.ndarray):
    """Draw ``frame`` in a matplotlib window (``fig``: (figure, image) or None)."""
    if not os.environ.get("DISPLAY"):
        raise ParameterError(
            "render_mode 'human' needs a display (DISPLAY is not set); use 'rgb_array'"
        )
    import matplotlib.pyplot as plt

    if fig is None:
        f, ax = plt.subplots(figsize=(5, 5), dpi=80)
        img = ax.imshow(frame)
        ax.set_axis_off()
        fig = (f, img)
    else:
        fig[1].set_data(frame)
    plt.pause(0.001)
    return fig


class MescParallelEnv(ParallelEnv):
    """A mesc game as a PettingZoo parallel environment (see the module docstring).

    Parameters
    ----------
    scenario : Scenario, str or None
        The game (None: :func:`mesc.envs.batched.default_scenario`).
    render_mode : {None, "rgb_array", "human"}
        ``"human"`` draws where a display exists.
    **kwargs
        Of :class:`~mesc.envs.multiagent.BatchedParallelEnv` (``agents``, ``frame_skip``,
        ``max_cycles``, ``rewards``, ...).
    """

    metadata = {
        "name": "mesc_pursuit_v0",
        "render_modes": RENDER_MODES,
        "render_fps": 20,
        "is_parallelizable": True,
    }

    def __init__(self, scenario=None, *, render_mode: str | None = None, **kwargs) -> None:
        if render_mode not in (None, "rgb_array", "human"):
            raise ParameterError(
                f"`render_mode` must be None, 'rgb_array' or 'human', got {render_mode!r}"
            )
        if "num_envs" in kwargs or "auto_reset" in kwargs:
            raise ParameterError(
                "a PettingZoo environment is one game: use BatchedParallelEnv for more"
            )
        self.env = BatchedParallelEnv(scenario, 1, auto_reset=False, **kwargs)
        self.possible_agents = list(self.env.possible_agents)
        self.agents: list[str] = []
        self.render_mode = render_mode
        self.state_space = self.env.state_space
        self.counts = self.env.counts
        self._rng: np.random.Generator | None = None
        self._fig: Any = None

    @property
    def game(self):
        """The simulator (:class:`~mesc.envs.batched.GameBatch` of one game)."""
        return self.env.game

    @property
    def template(self):
        """The scenario the games are drawn from."""
        return self.game.template

    def observation_space(self, agent: str):
        return self.env.observation_space(agent)

    def action_space(self, agent: str):
        return self.env.action_space(agent)

    @property
    def time(self) -> float:
        """The game's time (s)."""
        return 0.0 if self.game.stepper is None else float(self.game.time()[0])

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode: the game of ``seed``, or a new game drawn from the env's generator."""
        from gymnasium.utils import seeding

        if seed is not None or self._rng is None:
            self._rng, _ = seeding.np_random(seed)
        game_seed = seed if seed is not None else int(self._rng.integers(0, 2**31 - 1))
        obs, infos = self.env.reset(seed=[game_seed])
        self.agents = list(self.possible_agents)
        return {a: o[0] for a, o in obs.items()}, {a: {} for a in self.agents}

    def step(self, actions: dict):
        if self.game.stepper is None or not self.agents:
            raise ParameterError("call reset() before step() (and after the episode's end)")
        batched = {}
        for a, x in actions.items():
            if a not in self.possible_agents:
                raise ParameterError(f"no agent {a!r}; agents are {self.possible_agents}")
            u = np.asarray(x, dtype=np.float64)
            if u.shape != (2,) or not np.isfinite(u).all():
                raise ParameterError(
                    f"action of {a} must be two finite numbers in [-1, 1], got {x!r}"
                )
            batched[a] = u[None]
        obs, rew, term, trunc, info = self.env.step(batched)
        done = bool(term[self.possible_agents[0]][0] or trunc[self.possible_agents[0]][0])
        live = list(self.agents)
        g = self.game
        common: dict[str, Any] = {
            "t": float(g.time()[0]),
            "encircled": bool(g.encircled[0]),
            "captured": bool(g.captured[0]),
            "collision": bool(g.collided[0]),
            "diverged": bool(g.diverged[0]),
        }
        if done:
            common["metrics"] = g.metrics(0)
            self.agents = []
        return (
            {a: obs[a][0] for a in live},
            {a: float(rew[a][0]) for a in live},
            {a: bool(term[a][0]) for a in live},
            {a: bool(trunc[a][0]) for a in live},
            {a: dict(common) for a in live},
        )

    def state(self) -> np.ndarray:
        """Global state: every robot's observation of the true state, concatenated
        (float32, in [-1, 1])."""
        if self.game.stepper is None:
            raise ParameterError("call reset() first")
        return self.env.state()[0]

    def metrics(self) -> dict:
        """Game metrics of the episode so far (as ``metrics.json`` of ``mesc run``)."""
        if self.game.stepper is None:
            raise ParameterError("call reset() first")
        return self.game.metrics(0)

    def render(self):
        """An RGB frame (``rgb_array``) or a window (``human``) of the current state."""
        if self.render_mode is None or self.game.stepper is None:
            return None
        frame = frame_of(self.game, 0)
        if self.render_mode == "human":
            self._fig = show(self._fig, frame)
            return None
        return frame

    def close(self) -> None:
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig[0])
            self._fig = None

    def __getstate__(self) -> dict:
        d = self.__dict__.copy()
        d["_fig"] = None
        return d


def parallel_env(scenario=None, **kwargs) -> MescParallelEnv:
    """A PettingZoo ``ParallelEnv`` over a scenario.

    Parameters
    ----------
    scenario : Scenario, str or None
        A file path, a shipped name, a Scenario, or None for the random-start default.
    **kwargs
        Of :class:`MescParallelEnv` (``render_mode``, ``agents``, ``frame_skip``,
        ``max_cycles``, ...).

    Returns
    -------
    MescParallelEnv
    """
    return MescParallelEnv(scenario, **kwargs)


def raw_env(scenario=None, **kwargs) -> AECEnv:
    """The same game as a PettingZoo AEC environment, unwrapped.

    PettingZoo's trio (``env``, ``parallel_env``, ``raw_env``): the agents act in turn, a
    step of the game after the last one (``parallel_to_aec`` of :func:`parallel_env`).

    Parameters
    ----------
    scenario : Scenario, str or None
        As :func:`parallel_env`.
    **kwargs
        As :func:`parallel_env`.

    Returns
    -------
    pettingzoo.AECEnv
    """
    from pettingzoo.utils.conversions import parallel_to_aec_wrapper

    return parallel_to_aec_wrapper(parallel_env(scenario, **kwargs))


def env(scenario=None, **kwargs) -> AECEnv:
    """The AEC environment as PettingZoo's own are made: :func:`raw_env` in PettingZoo's
    ``OrderEnforcingWrapper`` (an error for a step before ``reset``).

    Parameters
    ----------
    scenario : Scenario, str or None
        As :func:`parallel_env`.
    **kwargs
        As :func:`parallel_env`.

    Returns
    -------
    pettingzoo.AECEnv
    """
    from pettingzoo.utils.wrappers import OrderEnforcingWrapper

    return OrderEnforcingWrapper(raw_env(scenario, **kwargs))
