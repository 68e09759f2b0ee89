"""PettingZoo ``ParallelEnv`` over any mesc scenario.

Agents ``pursuer_0..`` and ``evader_0..``; an action is the agent's desired earth-frame
velocity ``(v_x, v_y)`` (m/s), executed by the backstepping autopilot on the robot
dynamics for ``frame_skip`` control periods (every command is clipped by magnitude to the
robot speed limit, as in the engine).  Observations: :mod:`mesc.envs.layout`.

Rewards (per step, documented in ``docs/envs.md``), with ``e`` a pursuer's formation error
``|d_target - delta_it| + |d_nearest_pursuer - delta_ij|`` (m):

* pursuer: ``-w_formation * e * step_s``, ``-collision_penalty`` on the step a contact
  (any pursuer with a pursuer, an evader or an obstacle) first happens, ``+encircle_bonus``
  on the step the game becomes encircled;
* evader: ``+w_formation * (mean e of the pursuers chasing it) * step_s``,
  ``-encircle_bonus`` when encircled, ``+collision_penalty`` on a pursuers' contact.

Episodes terminate (every agent) on encirclement or on a contact (each can be switched off),
or on a numerical blow-up; they are truncated at the scenario's duration.
"""

from __future__ import annotations

import functools
import os
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..params import ROW
from ..world import Scenario
from . import layout
from .core import GameStepper

RENDER_MODES = ["rgb_array", "human"] if os.environ.get("DISPLAY") else ["rgb_array"]


def _load(scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    from ..scenario_file import load_scenario

    return load_scenario(scenario)


class MescParallelEnv:
    """A mesc game as a PettingZoo parallel environment (see the module docstring)."""

    metadata = {
        "name": "mesc_pursuit_v0",
        "render_modes": ["rgb_array", "human"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario="C1",
        *,
        frame_skip: int = 10,
        render_mode: str | None = None,
        terminate_on_encircle: bool = True,
        terminate_on_collision: bool = True,
        w_formation: float = 0.1,
        collision_penalty: float = 10.0,
        encircle_bonus: float = 10.0,
        encircle_tolerance: tuple[float, float] = (1.0, 0.25),
    ) -> None:
        self.template = _load(scenario)
        if self.template.kind != "game":
            raise ParameterError(
                f"`scenario` must be a game (kind = 'game'), got kind {self.template.kind!r}"
            )
        if isinstance(frame_skip, bool) or not isinstance(frame_skip, int) or frame_skip < 1:
            raise ParameterError(f"`frame_skip` must be a positive integer, got {frame_skip!r}")
        if render_mode not in (None, "rgb_array", "human"):
            raise ParameterError(
                f"`render_mode` must be None, 'rgb_array' or 'human', got {render_mode!r}"
            )
        if render_mode == "human" and not os.environ.get("DISPLAY"):
            raise ParameterError(
                "`render_mode` 'human' needs a display (DISPLAY is not set); use 'rgb_array'"
            )
        self.frame_skip = frame_skip
        self.render_mode = render_mode
        self.terminate_on_encircle = terminate_on_encircle
        self.terminate_on_collision = terminate_on_collision
        self.w_formation = float(w_formation)
        self.collision_penalty = float(collision_penalty)
        self.encircle_bonus = float(encircle_bonus)
        self.encircle_tolerance = encircle_tolerance
        sc = self.template
        self.counts = (
            len(sc.pursuers),
            len(sc.evaders),
            len(sc.obstacles) + (sc.random.obstacles if sc.random else 0),
        )
        n_p, n_e, _ = self.counts
        self.possible_agents = [f"pursuer_{i}" for i in range(n_p)] + [
            f"evader_{j}" for j in range(n_e)
        ]
        self.agents: list[str] = []
        self.dt = sc.simulation.dt
        self.scenario_now = sc.realize()
        self._stepper: GameStepper | None = None
        self._fig = None
        self._spaces_obs = {}
        self._spaces_act = {}
        from gymnasium import spaces

        vmax = sc.robot.speed_limit if np.isfinite(sc.robot.speed_limit) else 10.0
        n_o = self.counts[2]
        for a in self.possible_agents:
            size = (
                layout.pursuer_size(n_p, n_e, n_o)
                if a.startswith("pursuer")
                else layout.evader_size(n_p, n_o)
            )
            self._spaces_obs[a] = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
            self._spaces_act[a] = spaces.Box(-vmax, vmax, shape=(2,), dtype=np.float64)

    # -- PettingZoo API ------------------------------------------------------------------
    @functools.cache  # noqa: B019 - the same space object every call
    def observation_space(self, agent: str):
        return self._spaces_obs[agent]

    @functools.cache  # noqa: B019
    def action_space(self, agent: str):
        return self._spaces_act[agent]

    @property
    def unwrapped(self):
        return self

    @property
    def time(self) -> float:
        """Simulation time (s)."""
        return 0.0 if self._stepper is None else self._stepper.t

    @property
    def num_agents(self) -> int:
        return len(self.agents)

    @property
    def max_num_agents(self) -> int:
        return len(self.possible_agents)

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``seed`` draws the scenario's random section (default: its seed)."""
        self.scenario_now = self.template.realize(seed)
        self._stepper = GameStepper(self.scenario_now, self.encircle_tolerance)
        st = self._stepper
        from ..stages import clip_speed

        # what the evaders' motions command at t = 0, as observed "latest command"
        base = st.baseline()
        vmax = self.scenario_now.robot.speed_limit
        self._last_cmd = np.zeros((st.n_r, 2))
        for r in range(st.n_p, st.n_r):
            self._last_cmd[r] = clip_speed(base[r, 0], base[r, 1], vmax)
        self.agents = list(self.possible_agents)
        self._done_bonus = False
        self._done_contact = False
        return self._observations(), {a: {} for a in self.agents}

    def _observations(self) -> dict:
        obs = layout.observe(self._stepper, self._last_cmd)
        return {a: obs[i] for i, a in enumerate(self.possible_agents) if a in self.agents}

    def _errors(self) -> np.ndarray:
        from ..metrics import formation_errors

        c = self.scenario_now.controller
        st = self._stepper
        assert st is not None  # only step() calls it, after its reset() check
        return formation_errors(st.state[:, :2], st.target, st.n_p, c.delta_it, c.delta_ij)

    def step(self, actions: dict):
        if self._stepper is None:
            raise ParameterError("call reset() before step()")
        st = self._stepper
        cmd = self._last_cmd.copy()
        for i, a in enumerate(self.possible_agents):
            if a in actions and a in self.agents:
                u = np.asarray(actions[a], dtype=np.float64).reshape(-1)
                if u.shape != (2,) or not np.all(np.isfinite(u)):
                    raise ParameterError(
                        f"action of {a} must be two finite numbers (v_x, v_y), got {actions[a]!r}"
                    )
                cmd[i] = u
        bad = st.advance(cmd, min(self.frame_skip, max(st.n_steps - st.k, 1)))
        self._last_cmd = st.command.copy()
        err = self._errors()
        step_s = self.frame_skip * self.dt
        rewards = {}
        new_contact = st.collided and not self._done_contact
        new_enc = st.encircled and not self._done_bonus
        self._done_contact |= new_contact
        self._done_bonus |= new_enc
        n_p = st.n_p
        for i, a in enumerate(self.possible_agents):
            if a not in self.agents:
                continue
            if i < n_p:
                r = -self.w_formation * err[i] * step_s
                r -= self.collision_penalty * new_contact
                r += self.encircle_bonus * new_enc
            else:
                chasing = [k for k in range(n_p) if st.target[k] == i - n_p]
                r = self.w_formation * (float(np.mean(err[chasing])) if chasing else 0.0) * step_s
                r -= self.encircle_bonus * new_enc
                r += self.collision_penalty * new_contact
            rewards[a] = float(r)
        end = (
            bad >= 0
            or (self.terminate_on_encircle and st.encircled)
            or (self.terminate_on_collision and st.collided)
        )
        trunc = st.k >= st.n_steps
        terminations = {a: bool(end) for a in self.agents}
        truncations = {a: bool(trunc and not end) for a in self.agents}
        infos: dict[str, dict[str, Any]] = {
            a: {"t": st.t, "diverged_robot": bad} for a in self.agents
        }
        obs = self._observations()
        if end or trunc:
            infos = {a: {**infos[a], "metrics": st.metrics()} for a in self.agents}
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def metrics(self) -> dict:
        """Game metrics of the episode so far (as ``metrics.json`` of ``mesc run``)."""
        if self._stepper is None:
            raise ParameterError("call reset() first")
        return self._stepper.metrics()

    def render(self):
        """An RGB frame (``rgb_array``) or a window (``human``) of the current state."""
        if self.render_mode is None or self._stepper is None:
            return None
        from .render import render_frame

        st = self._stepper
        s = st.named_state()
        xy = np.stack([s["x"], s["y"]], axis=1)
        c = self.scenario_now.controller
        d_range = None if st.p[ROW.d_range2] == np.inf else c.d_range
        frame = render_frame(
            xy, s["theta"], st.n_p, body_radius=self.scenario_now.robot.body_radius,
            obstacles=st.obstacles_now(), obstacle_radius=st.obs_r, sensing_range=d_range,
            obstacle_ranges=((c.delta_ik, f"δ_ik {c.delta_ik:g} m"), (c.r_obs, f"r_obs {c.r_obs:g} m")),
            time=st.t,
        )  # fmt: skip
        if self.render_mode == "human":
            import matplotlib.pyplot as plt

            if self._fig is None:
                self._fig, self._ax = plt.subplots(figsize=(5, 5), dpi=80)
                self._img = self._ax.imshow(frame)
                self._ax.set_axis_off()
            else:
                self._img.set_data(frame)
            plt.pause(0.001)
            return None
        return frame

    def close(self) -> None:
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None

    def state(self) -> np.ndarray:
        """Global state: every robot's native state, flattened (R * 6,)."""
        if self._stepper is None:
            raise ParameterError("call reset() first")
        return self._stepper.state.reshape(-1).copy()


def _make_parallel_base():
    from pettingzoo import ParallelEnv

    return type("MescParallelEnv", (MescParallelEnv, ParallelEnv), {})


def parallel_env(scenario="C1", **kwargs):
    """A PettingZoo ``ParallelEnv`` over a scenario (file path, shipped name or Scenario)."""
    return _make_parallel_base()(scenario, **kwargs)
