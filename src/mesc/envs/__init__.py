"""Environments for learning and benchmarking policies on mesc games (extra ``mesc[rl]``).

* :func:`parallel_env`: a PettingZoo ``ParallelEnv`` over any scenario;
* ``gymnasium.make("mesc/Pursuit-v0")``: one learning pursuer, teammates on MESC, the evader
  on its scenario motion (:class:`PursuitEnv`);
* :mod:`mesc.envs.policies`: the paper's MESC and the evader motions as policies.

See ``docs/envs.md``.
"""

from __future__ import annotations

from .parallel import parallel_env
from .policies import KindPolicy, MescPolicy, MotionPolicy, RandomPolicy, default_policies

__all__ = [
    "MescPolicy",
    "MotionPolicy",
    "PursuitEnv",
    "RandomPolicy",
    "KindPolicy",
    "default_policies",
    "parallel_env",
]


def __getattr__(name: str):
    if name == "PursuitEnv":
        from .gym_env import PursuitEnv

        return PursuitEnv
    raise AttributeError(name)


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # the core package does not need it
        return
    if "mesc/Pursuit-v0" not in gymnasium.registry:
        gymnasium.register(id="mesc/Pursuit-v0", entry_point="mesc.envs.gym_env:PursuitEnv")


_register()
