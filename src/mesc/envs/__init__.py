"""Environments for learning and benchmarking policies on mesc games (extra ``mesc[rl]``).

* ``gymnasium.make("mesc/Pursuit-v0")``: one learning agent (:class:`PursuitEnv`), a pursuer
  among teammates on the scenario's controller kind or the evader against pursuers on any
  registered kind (``role=``, ``opponent=``);
* ``gymnasium.make_vec("mesc/Pursuit-v0", num_envs=B)``: ``B`` such games stepped together on
  the compiled driver (:class:`PursuitVectorEnv`, a ``gymnasium.vector.VectorEnv``);
* :func:`parallel_env`: a PettingZoo ``ParallelEnv`` over any game, :func:`env` and
  :func:`raw_env` the same as an AEC environment (PettingZoo's trio: this module passes
  ``pettingzoo.test.max_cycles_test``);
* :class:`BatchedParallelEnv`: ``B`` games with every agent's data batched (VMAS style);
* :mod:`mesc.envs.policies`: the scenario's laws as baseline policies.

All are views of :class:`~mesc.envs.batched.GameBatch`.  See ``docs/envs.md``.
"""

from __future__ import annotations

from .batched import GameBatch, Rewards, default_scenario
from .multiagent import BatchedParallelEnv
from .policies import KindPolicy, MescPolicy, MotionPolicy, RandomPolicy, default_policies

__all__ = [
    "BatchedParallelEnv",
    "GameBatch",
    "KindPolicy",
    "MescParallelEnv",
    "MescPolicy",
    "MotionPolicy",
    "PursuitEnv",
    "PursuitVectorEnv",
    "RandomPolicy",
    "Rewards",
    "default_policies",
    "default_scenario",
    "env",
    "parallel_env",
    "raw_env",
]


def __getattr__(name: str):
    # these import gymnasium / pettingzoo (the extra mesc[rl]): only when asked for, so that
    # the core package (figures use mesc.envs.render) runs without them
    if name in ("MescParallelEnv", "parallel_env", "raw_env", "env"):
        from . import parallel

        return getattr(parallel, name)
    if name == "PursuitEnv":
        from .gym_env import PursuitEnv

        return PursuitEnv
    if name == "PursuitVectorEnv":
        from .vector import PursuitVectorEnv

        return PursuitVectorEnv
    raise AttributeError(name)


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # the core package does not need it
        return
    if "mesc/Pursuit-v0" not in gymnasium.registry:
        gymnasium.register(
            id="mesc/Pursuit-v0",
            entry_point="mesc.envs.gym_env:PursuitEnv",
            vector_entry_point="mesc.envs.vector:PursuitVectorEnv",
            max_episode_steps=1000,
        )


_register()
