"""Ready-made policies: the scenario's own controller kind and evader motions as baselines.

They make the paper's controller (and every registered kind) a baseline for learned
policies::

    env = mesc.envs.parallel_env(scenario="C1")
    obs, _ = env.reset(seed=0)
    policies = mesc.envs.default_policies(env)
    actions = {a: policies[a](obs[a]) for a in env.agents}

The baselines are computed by the engine's own stages on the simulator's state
(:meth:`mesc.envs.core.GameStepper.baseline`), not re-derived from the observation: the
same law, whatever the kind, so that with one control period per step they reproduce
``mesc run`` exactly.  They return commands before the speed limit, which the environment
applies to every action, as the engine does.
"""

from __future__ import annotations

import numpy as np


class KindPolicy:
    """A pursuer driven by the scenario's controller kind (``controller.kind``: the MESC of
    eq. (29)-(31), the robust or perturbation-based ESC, pure pursuit, ...)."""

    def __init__(self, env, agent: str) -> None:
        self.env = env
        self.index = env.possible_agents.index(agent)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.env._stepper.baseline()[self.index].copy()


#: The paper's MESC policy is the kind policy of a ``mesc`` scenario.
MescPolicy = KindPolicy


class MotionPolicy:
    """An evader following its scenario's motion (:mod:`mesc.evaders`): its schedule,
    waypoints or flee rule, computed by the engine's motion stage."""

    def __init__(self, env, agent: str) -> None:
        self.env = env
        self.index = env.possible_agents.index(agent)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.env._stepper.baseline()[self.index].copy()


class RandomPolicy:
    """Uniform random commands from the agent's action space (seeded)."""

    def __init__(self, env, agent: str, seed: int | None = None) -> None:
        self.space = env.action_space(agent)
        self.space.seed(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.space.sample()


def default_policies(env) -> dict:
    """The scenario's controller kind for every pursuer, its motion for every evader."""
    return {
        a: (KindPolicy(env, a) if a.startswith("pursuer") else MotionPolicy(env, a))
        for a in env.possible_agents
    }
