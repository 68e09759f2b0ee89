"""VMAS ``simple_tag`` on CPU: env-steps/s with random actions (for ``mesc bench --envs``).

Runs in the benchmark's own environment (VMAS and torch are no dependencies of mesc)::

    python -m venv benchmarks/.venv-vmas
    benchmarks/.venv-vmas/bin/pip install vmas torch --index-url ...   # CPU wheels
    mesc bench --envs --vmas-python benchmarks/.venv-vmas/bin/python

Prints one JSON line: ``{"num_envs": B, "env_steps_per_s": ...}``; an env-step is one step
of one of the ``B`` vectorised games (VMAS's default ``simple_tag``: 3 adversaries, 1 agent,
2 landmarks), one torch thread.
"""

from __future__ import annotations

import argparse
import json
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--seconds", type=float, default=2.0)
    args = ap.parse_args()
    import torch
    import vmas

    torch.set_num_threads(1)
    env = vmas.make_env(
        "simple_tag", num_envs=args.num_envs, device="cpu", continuous_actions=True, seed=0
    )
    env.reset()
    n, t = 0, 0.0
    while t < args.seconds:
        acts = [env.get_random_action(a) for a in env.agents]
        t0 = time.perf_counter()
        env.step(acts)
        t += time.perf_counter() - t0
        n += 1
    print(json.dumps({"num_envs": args.num_envs, "env_steps_per_s": args.num_envs * n / t}))


if __name__ == "__main__":
    main()
