"""``gymnasium.make_vec("mesc/Pursuit-v0", num_envs=B, vectorization_mode="vector_entry_point")``.

:class:`PursuitVectorEnv` steps ``B`` games per call on the compiled driver
(:class:`~mesc.envs.batched.GameBatch`): one learning agent per game, every other robot on
the scenario's laws at every 5 ms sample.  Observations ``(B, D)`` float32 in [-1, 1]
(:mod:`mesc.envs.layout`), actions ``(B, 2)`` float32 in [-1, 1] (each axis times the speed
limit: the earth-frame velocity command, then limited to the speed limit by magnitude),
rewards of :class:`~mesc.envs.batched.Rewards`.  Next-step autoreset per game, one
generator per game (:mod:`mesc.envs.lanes`).  The infos (``t``, ``encircled``,
``captured``, ``collision``: arrays of ``B``) come with Gymnasium's masks ``_t``,
``_encircled``, ... as ``SyncVectorEnv`` gives them, so that a wrapper reads the same infos
on every vectorisation mode.

Roles (``role``): ``"pursuer"`` (pursuer ``learner`` learns; its teammates run the scenario's
controller kind; the evaders their motion, or the evader strategy ``opponent``: ``"flee"``,
``"random_walk"``) or ``"evader"`` (evader ``learner`` learns; the pursuers run the
scenario's controller kind, or the registered kind ``opponent``: ``"mesc"``, ``"robust"``,
``"true_esc"``, ``"pure_pursuit"``, ``"apollonius"``, ...).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..errors import ParameterError
from ..world import Scenario
from . import layout
from .batched import GameBatch, Rewards, actions_as_commands, load
from .lanes import Lanes

#: Episode length of the registered environments (steps; 50 s of game at frame_skip 10).
MAX_EPISODE_STEPS = 1000

ROLES = ("pursuer", "evader")


def with_opponent(sc: Scenario, role: str, opponent: str | None) -> Scenario:
    """The scenario with the opponents of a ``role`` learner replaced by ``opponent``:
    a controller kind for the pursuers (evader learner), an evader strategy for the
    evaders (pursuer learner); None keeps the scenario's."""
    if opponent is None:
        return sc
    if not isinstance(opponent, str):
        raise ParameterError(f"`opponent` must be a name or None, got {opponent!r}")
    if role == "evader":
        from ..controllers import get_controller

        kind = get_controller(opponent, where="opponent").name
        return sc.replace(controller=sc.controller.replace(kind=kind))
    from ..evaders import Flee, RandomWalk, strategy_of
    from ..world import Evader, Schedule

    vmax = sc.robot.speed_limit if math.isfinite(sc.robot.speed_limit) else 2.5
    strategies = {
        "flee": lambda: Flee(speed=0.6 * vmax, range=15.0),
        "random_walk": lambda: RandomWalk(speed=0.5 * vmax, period=2.0),
    }
    if opponent not in strategies:
        raise ParameterError(
            f"`opponent` of a pursuer learner must be one of {sorted(strategies)} or None, "
            f"got {opponent!r}"
        )
    evaders = []
    for e in sc.evaders:
        strategy = strategies[opponent]()
        # a strategy that sets the velocity itself (the random walk) takes no schedule
        spec = strategy_of(strategy)
        uses = spec is not None and spec.uses_motion
        motion = e.motion if uses else Schedule.constant((0.0, 0.0))
        evaders.append(Evader(e.position, motion, e.heading, e.speed, strategy))
    return sc.replace(evaders=tuple(evaders))


def learner_index(sc: Scenario, role: str, learner: int) -> int:
    """Engine index of the learning robot."""
    if role not in ROLES:
        raise ParameterError(f"`role` must be one of {ROLES}, got {role!r}")
    n = len(sc.pursuers) if role == "pursuer" else len(sc.evaders)
    if (
        isinstance(learner, bool)
        or not isinstance(learner, (int, np.integer))
        or not 0 <= learner < n
    ):
        raise ParameterError(f"`learner` must be a {role} index below {n}, got {learner!r}")
    return int(learner) if role == "pursuer" else len(sc.pursuers) + int(learner)


class PursuitVectorEnv(VectorEnv):
    """B mesc games with one learning agent each (see the module docstring).

    Parameters
    ----------
    num_envs : int
        Games ``B``.
    scenario : Scenario, str or None
        The game (None: :func:`mesc.envs.batched.default_scenario`).
    role : {"pursuer", "evader"}
        Who learns.
    learner : int
        Which pursuer or evader.
    opponent : str, optional
        Replaces the opponents' law (see the module docstring).
    frame_skip : int
        5 ms samples per step (default 10: 50 ms).
    max_cycles : int, optional
        Steps after which a game is truncated (default 1,000, the registered
        ``max_episode_steps``).
    max_episode_steps : int, optional
        What ``gymnasium.make_vec`` passes from the spec; used where ``max_cycles`` is not
        given.
    **kwargs
        Of :class:`~mesc.envs.batched.GameBatch` (``length_scale``, ``rewards``,
        ``terminate_on_encircle``, ``terminate_on_collision``, ``evader_sight``,
        ``encircle_tolerance``).
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scenario=None,
        *,
        role: str = "pursuer",
        learner: int = 0,
        opponent: str | None = None,
        frame_skip: int = 10,
        max_episode_steps: int | None = None,
        max_cycles: int | None = None,
        render_mode: str | None = None,
        **kwargs,
    ) -> None:
        if render_mode is not None:
            raise ParameterError(
                "the batched environment does not render; use gymnasium.make('mesc/Pursuit-v0', "
                f"render_mode='rgb_array') for frames, got render_mode={render_mode!r}"
            )
        # the env's own max_cycles wins over the spec's max_episode_steps (make_vec passes it)
        cycles = max_cycles if max_cycles is not None else max_episode_steps
        cycles = MAX_EPISODE_STEPS if cycles is None else cycles
        if "rewards" in kwargs and isinstance(kwargs["rewards"], dict):
            kwargs["rewards"] = Rewards(**kwargs["rewards"])
        sc = with_opponent(load(scenario), role, opponent)
        self.role, self.robot = role, learner_index(sc, role, learner)
        self.game = GameBatch(
            sc, num_envs, learners=[self.robot], frame_skip=frame_skip, max_cycles=cycles, **kwargs
        )
        self.lanes = Lanes(self.game, auto_reset=True)
        self.num_envs = self.game.num_envs
        g = self.game
        size = (
            layout.pursuer_size(g.n_p, g.n_e, g.n_o)
            if role == "pursuer"
            else layout.evader_size(g.n_p, g.n_o)
        )
        self.single_observation_space = spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None

    def _obs(self) -> np.ndarray:
        obs_p, obs_e = layout.observe(self.game, (self.robot,))
        return obs_p[:, 0] if self.robot < self.game.n_p else obs_e[:, 0]

    def _infos(self) -> dict:
        g = self.game
        return {
            "t": g.time(),
            "encircled": g.encircled.copy(),
            "captured": g.captured.copy(),
            "collision": g.collided.copy(),
        }

    def _vector_infos(self) -> dict:
        """:meth:`_infos` with the mask ``_key`` of every key (every game has every key),
        as ``SyncVectorEnv`` gives them for the single environments' infos."""
        infos = self._infos()
        every = np.ones(self.num_envs, dtype=np.bool_)
        return {**infos, **{f"_{k}": every.copy() for k in infos}}

    def reset(self, *, seed=None, options: dict | None = None):
        """Start every game: ``seed`` None, an int (game ``i`` gets ``seed + i``) or one per game."""
        self.lanes.reset(seed)
        return self._obs(), self._vector_infos()

    def _scaled(self, actions, out) -> None:
        """Actions ``(B, 2)`` in [-1, 1] as velocity commands (m/s) into ``out`` (B, 2)."""
        wrong = actions_as_commands(actions, self.game.vmax, out)
        if wrong:
            raise ParameterError(
                f"actions must be {self.num_envs} x 2 finite numbers in [-1, 1], {wrong}"
            )

    def commands(self, actions) -> np.ndarray:
        """Actions ``(B, 2)`` in [-1, 1] as velocity commands ``(B, 1, 2)`` (m/s)."""
        out = np.empty((self.num_envs, 1, 2))
        self._scaled(actions, out[:, 0])
        return out

    def step(self, actions):
        # the commands straight into the learner's row of the driver's (R, 2, B) commands
        self._scaled(actions, self.game.command_buffer[self.robot].T)
        out, _ = self.lanes.step(None)
        rew = out["rewards"][:, self.robot]
        return self._obs(), rew, out["terminated"], out["truncated"], self._vector_infos()

    def close_extras(self, **kwargs) -> None:
        self.game.stepper = None
