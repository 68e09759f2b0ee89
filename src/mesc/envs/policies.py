"""Ready-made policies: the scenario's own controller kind and evader motions as baselines.

They make the paper's controller (and every registered kind) a baseline for learned
policies::

    env = mesc.envs.parallel_env("C1")
    obs, _ = env.reset(seed=0)
    policies = mesc.envs.default_policies(env)
    actions = {a: policies[a](obs[a]) for a in env.agents}

The baselines are computed by the engine's own stages on the simulator's state
(:meth:`mesc.envs.batched.GameBatch.baseline`), not re-derived from the observation: the
same law, whatever the kind.  They return the command as an action: limited to the speed
limit, divided by it (so within [-1, 1]); the environment multiplies it back, which is exact
to the last bit or two of each command.  To have opponents follow their law *exactly* and at
every 5 ms sample, leave them out of the acting agents instead (``agents=`` of
:func:`mesc.envs.parallel_env`, the roles of ``mesc/Pursuit-v0``).

On a batched environment (:class:`~mesc.envs.BatchedParallelEnv`) a policy returns the
actions of every game, ``(B, 2)``; on a single game ``(2,)``.
"""

from __future__ import annotations

import numpy as np


def _game(env):
    return env.game


def _batched(env) -> bool:
    from .multiagent import BatchedParallelEnv

    return isinstance(env, BatchedParallelEnv)


class KindPolicy:
    """A robot driven by the scenario's law: the controller kind (``controller.kind``: the
    MESC of eq. (29)-(31), robust or perturbation-based ESC, pure pursuit, ...) for a
    pursuer, its motion for an evader."""

    def __init__(self, env, agent: str) -> None:
        from .multiagent import agent_names

        g = _game(env)
        self.env = env
        self.index = agent_names(g.n_p, g.n_e).index(agent)
        self.batched = _batched(env)

    def __call__(self, obs=None) -> np.ndarray:
        g = _game(self.env)
        u = g.baseline()[:, self.index]  # (B, 2) m/s, before the limit
        sp = np.hypot(u[:, 0], u[:, 1])
        vmax = g.vmax
        scale = np.where(sp > vmax, vmax / np.where(sp > 0, sp, 1.0), 1.0)
        a = (u * scale[:, None] / vmax).astype(np.float32).clip(-1.0, 1.0)
        return a if self.batched else a[0]


#: The paper's MESC policy is the kind policy of a ``mesc`` scenario.
MescPolicy = KindPolicy

#: An evader on its scenario motion (schedule, waypoints, flee, ...).
MotionPolicy = KindPolicy


class RandomPolicy:
    """Uniform random actions (seeded)."""

    def __init__(self, env, agent: str, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)
        self.n = env.num_envs if _batched(env) else None

    def __call__(self, obs=None) -> np.ndarray:
        shape = (2,) if self.n is None else (self.n, 2)
        return self.rng.uniform(-1.0, 1.0, size=shape).astype(np.float32)


def default_policies(env) -> dict:
    """The scenario's law for every acting agent (controller kind or evader motion)."""
    return {a: KindPolicy(env, a) for a in env.possible_agents}
