"""Train an evader against MESC pursuers with stable-baselines3 PPO on the batched env.

Needs torch and stable-baselines3 (not dependencies of mesc): ``sh
benchmarks/make_rl_venv.sh`` builds an environment with both. Usage::

    python examples/train_evader.py --steps 2000000 --num-envs 256 --out results/evader
    python examples/train_evader.py --smoke          # a few seconds: the test suite runs it

The task (:func:`task`): the environments' default game with the pursuers drawn close
around the evader (their box 20-40 m x 20-40 m, the evader at (30, 30) m), against the
robust MESC kind by default.  From the default game's starts (30-50 m away) the pursuers
catch an evader within the 50 s episode only rarely, whatever it does, so nothing is to be
learnt there; from these starts a standing evader is caught in most games, and how it
moves decides the game.

The batched environment (``mesc.envs.PursuitVectorEnv``, ``role="evader"``) steps every
game in one call; :class:`SB3VecEnv` adapts it to SB3's ``VecEnv`` (same-step autoreset:
the last observation of a finished game is in ``infos[i]["terminal_observation"]``).
After training, the policy and the untrained one are evaluated over seeded games:
escape rate (no encirclement or capture within the episode) and time to encirclement.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

import mesc.envs as me


class SB3VecEnv(VecEnv):
    """SB3 ``VecEnv`` over :class:`mesc.envs.PursuitVectorEnv` (same-step autoreset).

    Parameters
    ----------
    num_envs : int
        Games played together.
    seed : int
        Seed of the first reset: game ``i`` plays the game of seed ``seed + i``; each later
        reset plays the next ``num_envs`` seeds.  :meth:`seed` (``PPO(seed=...)`` calls it)
        sets it anew.
    **kwargs
        Of :class:`mesc.envs.PursuitVectorEnv`.
    """

    def __init__(self, num_envs: int, seed: int = 0, **kwargs) -> None:
        self.env = me.PursuitVectorEnv(num_envs, **kwargs)
        self.env.lanes.auto_reset = False  # restarts are done here, in the same step
        self._seed = seed
        self._actions = None
        self._ret = np.zeros(num_envs)
        self._len = np.zeros(num_envs, dtype=np.int64)
        super().__init__(num_envs, self.env.single_observation_space, self.env.single_action_space)

    def seed(self, seed: int | None = None) -> list[int]:
        """Seed the games of the next reset: game ``i`` plays the game of ``seed + i``.

        Parameters
        ----------
        seed : int, optional
            None draws one (from the operating system's entropy).

        Returns
        -------
        list of int
            The games' seeds.
        """
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**31 - 1 - self.num_envs))
        self._seed = int(seed)
        seeds = [self._seed + i for i in range(self.num_envs)]
        self._seeds = list(seeds)
        return seeds

    def reset(self):
        obs, _ = self.env.reset(seed=self._seed)
        self._seed += self.num_envs
        self._reset_seeds()  # SB3's record of the next reset's seeds: spent
        return obs

    def step_async(self, actions) -> None:
        self._actions = actions

    def step_wait(self):
        obs, rew, term, trunc, info = self.env.step(self._actions)
        done = term | trunc
        self._ret += rew
        self._len += 1
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        if done.any():
            lanes = np.flatnonzero(done)
            for b in lanes:
                infos[b]["terminal_observation"] = obs[b].copy()
                infos[b]["TimeLimit.truncated"] = bool(trunc[b] and not term[b])
                infos[b]["escaped"] = not bool(info["encircled"][b] or info["captured"][b])
                infos[b]["t"] = float(info["t"][b])
                infos[b]["episode"] = {"r": float(self._ret[b]), "l": int(self._len[b]), "t": 0.0}
            self._ret[lanes] = 0.0
            self._len[lanes] = 0
            self.env.lanes.reset_at(lanes)
            obs = self.env._obs()
        return obs, rew.astype(np.float32), done, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.env, attr_name)] * len(self._idx(indices))

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.env, method_name)(*args, **kwargs)] * len(self._idx(indices))

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._idx(indices))

    def _idx(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)


def task():
    """The training game: :func:`mesc.envs.batched.default_scenario` with the pursuers
    drawn in the box ``[20, 40] x [20, 40]`` m around the evader at (30, 30) m, 2 m clear of
    it and of each other (``random.min_separation``)."""
    import dataclasses

    from mesc.envs.batched import default_scenario

    sc = default_scenario()
    spec = dataclasses.replace(
        sc.random, pursuer_box=((20.0, 40.0), (20.0, 40.0)), min_separation=2.0
    )
    return sc.replace(name="evader_close", random=spec)


def evaluate(policy, games: int, seed: int, **kwargs) -> dict:
    """Escape rate and time to encirclement over ``games`` seeded games (``policy(obs)`` ->
    actions ``(B, 2)``), with 95 % Wilson intervals for the rate."""
    env = me.PursuitVectorEnv(games, **kwargs)
    env.lanes.auto_reset = False
    obs, _ = env.reset(seed=seed)
    live = np.ones(games, dtype=bool)
    caught_t = np.full(games, np.nan)
    while live.any():
        obs, _, term, trunc, info = env.step(policy(obs))
        won = (info["encircled"] | info["captured"]) & live
        caught_t[won] = info["t"][won]
        live &= ~(term | trunc)
    return _stats(caught_t)


def evaluate_flee(games: int, seed: int, **kwargs) -> dict:
    """The same statistics for the scenario's evader replaced by the ``Flee`` strategy
    (``mesc.envs.vector.with_opponent``), every robot on its law: the hand-made baseline."""
    from mesc.envs.batched import GameBatch, load
    from mesc.envs.vector import with_opponent

    kw = {k: v for k, v in kwargs.items() if k in ("frame_skip", "max_cycles")}
    kw.setdefault("max_cycles", 1000)
    sc = with_opponent(load(kwargs.get("scenario")), "pursuer", "flee")
    sc = with_opponent(sc, "evader", kwargs.get("opponent"))
    gb = GameBatch(sc, games, learners=[], **kw)
    gb.reset([seed + i for i in range(games)])  # the games of the seeds the evaluations use
    live = np.ones(games, dtype=bool)
    caught_t = np.full(games, np.nan)
    while live.any():
        gb.step(np.zeros((games, 0, 2)))
        out = gb.outcome()
        won = (gb.encircled | gb.captured) & live
        caught_t[won] = gb.time()[won]
        live &= ~(out["terminated"] | out["truncated"])
    return _stats(caught_t)


def _stats(caught_t: np.ndarray) -> dict:
    n = caught_t.size
    esc = float(np.mean(np.isnan(caught_t)))
    z = 1.96
    centre = (esc + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(esc * (1 - esc) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    t = caught_t[np.isfinite(caught_t)]
    sem = float(t.std(ddof=1) / np.sqrt(t.size)) if t.size > 1 else None
    return {
        "games": n,
        "escape_rate": esc,
        "escape_rate_ci95": [centre - half, centre + half],
        "mean_time_to_capture_s": float(t.mean()) if t.size else None,
        "mean_time_to_capture_ci95_s": [float(t.mean()) - 1.96 * sem, float(t.mean()) + 1.96 * sem]
        if sem
        else None,
    }


def plot_curve(curve, opponent: str, path) -> None:
    """The learning curve: mean return and escape share of the training episodes that
    ended in each rollout, against the env-steps, as a PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, ret, esc = (np.array(c) for c in zip(*curve, strict=True))
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=100)
    (h1,) = ax.plot(steps, ret, label="mean episode return")
    ax.set_xlabel("env-steps")
    ax.set_ylabel("return")
    ax2 = ax.twinx()
    (h2,) = ax2.plot(steps, esc, color="tab:orange", label="escape share")
    ax2.set_ylabel("escape share")
    ax2.set_ylim(-0.02, 1.02)
    ax.set_title(f"PPO evader vs {opponent} pursuers")
    ax.legend(handles=[h1, h2], loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2_000_000, help="env-steps of training")
    ap.add_argument("--num-envs", type=int, default=256)
    ap.add_argument("--eval-games", type=int, default=1000)
    ap.add_argument("--opponent", default="robust", help="controller kind of the pursuers")
    ap.add_argument(
        "--scenario", default=None, help="game file or shipped name (default: the close task)"
    )
    ap.add_argument("--out", default="results/train_evader")
    ap.add_argument("--smoke", action="store_true", help="a few seconds, for the tests")
    args = ap.parse_args(argv)
    from stable_baselines3 import PPO

    kw = dict(
        scenario=task() if args.scenario is None else args.scenario,
        role="evader",
        opponent=args.opponent,
        frame_skip=10,
    )
    if args.smoke:
        args.steps, args.num_envs, args.eval_games = 512, 16, 16
        kw["max_cycles"] = 20
    venv = SB3VecEnv(args.num_envs, seed=0, **kw)
    n_steps = 16 if args.smoke else 64
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=min(4096, n_steps * args.num_envs),
                n_epochs=2 if args.smoke else 5, learning_rate=3e-4, gamma=0.995, verbose=0, seed=0)  # fmt: skip
    untrained = evaluate(
        lambda o: model.predict(o, deterministic=True)[0], args.eval_games, 10_000, **kw
    )
    from stable_baselines3.common.callbacks import BaseCallback

    curve: list[tuple[int, float, float]] = []

    class Curve(BaseCallback):
        """Mean return and escape share of the episodes ended in each rollout."""

        def _on_rollout_start(self) -> None:
            self._eps: list = []

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    self._eps.append((info["episode"]["r"], info["escaped"]))
            return True

        def _on_rollout_end(self) -> None:
            if self._eps:
                r, e = zip(*self._eps, strict=True)
                curve.append((self.num_timesteps, float(np.mean(r)), float(np.mean(e))))

    t0 = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=Curve())
    train_s = time.perf_counter() - t0
    trained = evaluate(
        lambda o: model.predict(o, deterministic=True)[0], args.eval_games, 10_000, **kw
    )
    flee = evaluate_flee(args.eval_games, 10_000, **kw)
    result = {
        "train_s": train_s,
        "env_steps": args.steps,
        "untrained": untrained,
        "trained": trained,
        "flee": flee,
        "curve": curve,
    }
    if not args.smoke:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        model.save(out / "ppo_evader")
        (out / "result.json").write_text(json.dumps(result, indent=2))
        if curve:
            plot_curve(curve, args.opponent, out / "learning_curve.png")
    print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
