"""Ready-made policies on the environments' observations: the paper's MESC and evader motions.

They make the paper's controller a baseline for learned policies::

    env = mesc.envs.parallel_env(scenario="C1")
    obs, _ = env.reset(seed=0)
    policies = mesc.envs.default_policies(env)
    actions = {a: policies[a](obs[a]) for a in env.agents}
"""

from __future__ import annotations

import math

import numpy as np

from ..esc import attraction_repulsion, esc_law
from . import layout


class MescPolicy:
    """The (modified) ESC of eq. (29)-(31) computed from a pursuer's observation.

    It uses only what the observation holds (masked pursuers and obstacles are exactly the
    ones the gates of eq. 30-31 exclude) and returns eq. (29) before the speed limit, which
    the environment applies to every command, as the engine does; with one control period
    per step it reproduces ``mesc run`` exactly.
    """

    def __init__(self, env, agent: str) -> None:
        sc = env.scenario_now
        self.esc = sc.controller
        idx = env.possible_agents.index(agent)
        self.target = sc.pursuers[idx].target
        # fellow pursuers in observation order; those of other groups count as obstacles
        self.same = [
            sc.pursuers[j].target == self.target for j in range(len(sc.pursuers)) if j != idx
        ]
        self.n_p, self.n_e, self.n_o = env.counts

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        c = self.esc
        o = layout.SELF + layout.EVADER * self.target
        # positions relative to the pursuer: x_i - x_j = -(x_j - x_i), exactly
        dx, dy = -obs[o], -obs[o + 1]
        h = attraction_repulsion(math.sqrt(dx * dx + dy * dy), c.delta_it)
        gx, gy = c.k_at * dx * h, c.k_at * dy * h
        base = layout.SELF + layout.EVADER * self.n_e
        for j in range(self.n_p - 1):
            q = base + layout.MATE * j
            if obs[q + 4] > 0.5:
                dx, dy = -obs[q], -obs[q + 1]
                if self.same[j]:
                    g = c.k_aa * attraction_repulsion(math.sqrt(dx * dx + dy * dy), c.delta_ij)
                else:
                    g = c.k_ao * attraction_repulsion(math.sqrt(dx * dx + dy * dy), c.delta_ik)
                gx += dx * g
                gy += dy * g
        base += layout.MATE * (self.n_p - 1)
        for k in range(self.n_o):
            q = base + layout.OBSTACLE * k
            if obs[q + 3] > 0.5:
                dx, dy = -obs[q], -obs[q + 1]
                g = attraction_repulsion(math.sqrt(dx * dx + dy * dy), c.delta_ik)
                gx += c.k_ao * dx * g
                gy += c.k_ao * dy * g
        if c.target_velocity == "measured":
            vtx, vty = obs[o + 2], obs[o + 3]
        else:
            vtx, vty = obs[o + 4], obs[o + 5]
        return np.array(esc_law(gx, gy, vtx, vty, c.k))


class MotionPolicy:
    """An evader following its scenario's strategy (:mod:`mesc.evaders`): its schedule,
    waypoints or flee rule, computed from the current state exactly as the engine does."""

    def __init__(self, env, agent: str) -> None:
        self.env = env
        self.e = env.possible_agents.index(agent) - env.counts[0]
        self.wp_idx = np.zeros(1, dtype=np.int64)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        env = self.env
        if env.time == 0.0:  # a new episode
            self.wp_idx[0] = 0
        return strategy_command(env, self.e, self.wp_idx)


def strategy_command(env, e: int, wp_idx: np.ndarray) -> np.ndarray:
    """Command (m/s, before the speed limit) of evader ``e`` under its strategy at the env's
    time; ``wp_idx`` (1,) is its waypoint counter, advanced here."""
    from ..evaders import evader_command

    st = env._stepper
    b = st.batch
    motion = env.scenario_now.evaders[e].motion
    vx, vy = motion.at(env.time + 1e-9 * env.dt)
    return np.array(
        evader_command(
            b.evader_kind[0, e], b.evader_par[0, e], b.waypoints[0, e], b.waypoints_n[0, e],
            wp_idx, st.n_p + e, st.state, st.n_p, vx, vy,
        ),
        dtype=np.float64,
    )  # fmt: skip


class RandomPolicy:
    """Uniform random commands from the agent's action space (seeded)."""

    def __init__(self, env, agent: str, seed: int | None = None) -> None:
        self.space = env.action_space(agent)
        self.space.seed(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.space.sample()


def default_policies(env) -> dict:
    """MESC for every pursuer, the scenario's motion for every evader."""
    return {
        a: (MescPolicy(env, a) if a.startswith("pursuer") else MotionPolicy(env, a))
        for a in env.possible_agents
    }
