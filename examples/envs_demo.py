"""Run a random policy and the paper's MESC baseline in the mesc environments.

    .venv/bin/python examples/envs_demo.py

Trains nothing: it plays a few episodes of the PettingZoo environment over the paper's
random pursuit-evasion game (PEG_random) with each policy and prints the returns.
"""

import numpy as np

import mesc.envs as me


def play(policy_name: str, seed: int) -> tuple[dict, dict]:
    env = me.parallel_env("PEG_random", frame_skip=20)
    obs, _ = env.reset(seed=seed)
    if policy_name == "mesc":
        policies = me.default_policies(env)
    else:
        policies = {a: me.RandomPolicy(env, a, seed=seed) for a in env.possible_agents}
        policies.update(
            {a: p for a, p in me.default_policies(env).items() if a.startswith("evader")}
        )
    returns = dict.fromkeys(env.possible_agents, 0.0)
    info = {}
    while env.agents:
        actions = {a: policies[a](obs[a]) for a in env.agents}
        obs, rewards, _, _, info = env.step(actions)
        for a, r in rewards.items():
            returns[a] += r
    return returns, next(iter(info.values()))["metrics"]


if __name__ == "__main__":
    for name in ("random", "mesc"):
        for seed in range(3):
            ret, m = play(name, seed)
            pursuers = np.mean([v for a, v in ret.items() if a.startswith("pursuer")])
            print(
                f"{name:6s} seed {seed}: mean pursuer return {pursuers:8.2f}, evader return "
                f"{ret['evader_0']:8.2f}, ended at {m['duration_s']:6.1f} s, encircled {m['encircled']}, "
                f"collision {m['collision']}"
            )
