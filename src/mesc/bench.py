"""`mesc bench`: scenario-steps per second of the compiled engine and the plain-Python loop.

The game is the paper's pursuit-evasion game (3 pursuers, 1 evader, 10 obstacles, T = 5 ms,
full model), drawn from the shipped ``PEG_random`` scenario.  Both engines run in this
process, one after the other, so the ratio is measured under the same machine load.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time


def wide_vector_features() -> str | None:
    """The ``NUMBA_CPU_FEATURES`` value that lets LLVM use 512-bit vectors on this CPU
    (its own features, ``-prefer-256-bit``), or None where the CPU has no AVX-512."""
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features()
    if not features.get("avx512f"):
        return None
    return features.flatten() + ",-prefer-256-bit"


def every_imperfection(dt: float) -> dict:
    """The ``[sensing]``, ``[actuation]`` and ``[disturbance]`` tables of ``mesc bench
    --imperfections``: every imperfection on at once (:mod:`mesc.imperfections`), at levels
    where the game still plays (5 cm position noise, two samples of delay, 5 % dropout, a
    10 N m torque limit, a 3 m/s top speed, a 5 N correlated force), ``dt`` the sample time."""
    from .params import ActuationParams, DisturbanceParams, SensingParams

    return {
        "sensing": SensingParams(
            position_noise=0.05, velocity_noise=0.05, bias=0.02, delay=2 * dt, dropout=0.05
        ),
        "actuation": ActuationParams(torque_limit=10.0, wheel_speed_limit=30.0, torque_noise=0.5),
        "disturbance": DisturbanceParams(force_noise=5.0, force_correlation=0.5),
    }


def _games(games: int, steps: int, controller: str = "modified", imperfect: bool = False):
    from .scenario_file import shipped
    from .world import Batch

    base = shipped("PEG_random")
    sim = base.simulation.replace(duration=steps * base.simulation.dt, record_every=0)
    base = base.replace(simulation=sim, controller=base.controller.replace(kind=controller))
    if imperfect:
        tables = every_imperfection(base.simulation.dt)
        if tables["sensing"].delay > sim.duration:  # (games of one step: a delay of one)
            tables["sensing"] = tables["sensing"].replace(delay=sim.duration)
        base = base.replace(**tables)
    return Batch.from_scenarios([base.realize(i) for i in range(games)])


def _best_rate(batch, steps: int, repeats: int, block: int | None) -> float:
    """Scenario-steps/s of ``simulate`` on ``batch`` in blocks of ``block`` games (None:
    the default, up to 64), best of ``repeats`` runs."""
    from .engine import simulate

    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate(batch, check=False, block=block)
        best = min(best, time.perf_counter() - t0)
    return batch.size * steps / best


def lane_rate(
    games: int, steps: int, repeats: int = 3, controller: str = "modified"
) -> tuple[float, float]:
    """Scenario-steps/s of the driver on ``games`` PEG games of ``steps`` steps in blocks
    of up to 64 (best of ``repeats``) and the time of the first run (compile or cache
    load), in s."""
    from .engine import simulate

    batch = _games(games, steps, controller)
    t0 = time.perf_counter()
    simulate(batch, check=False)
    first = time.perf_counter() - t0
    return _best_rate(batch, steps, repeats, None), first


#: Longest the 512-bit child process may take (s): it compiles every kernel on its first run.
WIDE_TIMEOUT_S = 3600.0


def wide_lane_rate(
    games: int, steps: int, repeats: int = 3, controller: str = "modified"
) -> tuple[float, float] | None:
    """:func:`lane_rate` with 512-bit vectors, measured in a child process (the setting is
    numba's, for a whole process); None where the CPU has no AVX-512."""
    from .errors import MescError

    features = wide_vector_features()
    if features is None:
        return None
    code = (
        "from mesc.bench import lane_rate; "
        f"print(*lane_rate({int(games)}, {int(steps)}, {int(repeats)}, {controller!r}))"
    )
    try:
        out = subprocess.run(
            [sys.executable, "-c", code],
            env=dict(os.environ, NUMBA_CPU_FEATURES=features),
            capture_output=True,
            text=True,
            check=True,
            timeout=WIDE_TIMEOUT_S,
        )
        rate, first = (float(x) for x in out.stdout.split()[-2:])
    except subprocess.TimeoutExpired:
        raise MescError(
            f"the 512-bit measurement took more than {WIDE_TIMEOUT_S:g} s in its child process"
        ) from None
    except (subprocess.CalledProcessError, ValueError) as exc:
        tail = (getattr(exc, "stderr", "") or "").strip().splitlines()[-3:]
        raise MescError(
            "the 512-bit measurement failed in its child process: " + " | ".join(tail)
        ) from None
    return rate, first


def run_bench(
    games: int = 2000,
    steps: int = 4000,
    reference_steps: int = 1000,
    repeats: int = 3,
    wide: bool = False,
    controller: str = "modified",
    imperfections: bool = False,
) -> dict:
    """Measure the engines; return rates (scenario-steps/s), ratio and settings.

    The driver in blocks of up to 64 games is what ``simulate`` and sweeps use; a block of
    one is what a single (recorded) game runs.  ``controller``: the controller kind of the
    games (any registered kind).  With ``wide`` the blocks are also measured with 512-bit
    vectors (:func:`wide_lane_rate`).  With ``imperfections`` the same games are also run
    with every imperfection on (:func:`every_imperfection`), interleaved with the plain
    ones, and their rate and slowdown reported."""
    import numba

    from .controllers import get_controller
    from .engine import simulate
    from .reference import run_reference
    from .scenario_file import shipped

    base = shipped("PEG_random")
    dt = base.simulation.dt
    batch = _games(games, steps, controller)
    t0 = time.perf_counter()
    simulate(batch, check=False)  # compile (or load the cache) and warm up
    warm = time.perf_counter() - t0

    mesc_rate = None
    if get_controller(controller).name == "modified":
        engine_rate = _best_rate(batch, steps, repeats, None)
    else:
        # another kind is measured against the built-in MESC on the same games, the two
        # runs alternating, so that the machine's noise reaches both alike
        mesc_batch = _games(games, steps, "modified")
        simulate(mesc_batch, check=False)
        best = [float("inf"), float("inf")]
        for _ in range(repeats):
            for j, b in enumerate((batch, mesc_batch)):
                t0 = time.perf_counter()
                simulate(b, check=False)
                best[j] = min(best[j], time.perf_counter() - t0)
        engine_rate, mesc_rate = games * steps / best[0], games * steps / best[1]
    imperfect_rate = None
    if imperfections:
        noisy = _games(games, steps, controller, imperfect=True)
        simulate(noisy, check=False)  # compile or load, warm up
        # alternate the two so that a change of machine load hits both
        for _ in range(repeats):
            r_on = _best_rate(noisy, steps, 1, None)
            r_off = _best_rate(batch, steps, 1, None)
            imperfect_rate = max(imperfect_rate or 0.0, r_on)
            engine_rate = max(engine_rate, r_off)
    per_game_rate = _best_rate(batch, steps, repeats, 1)
    ref_game = base.realize(0).replace(
        simulation=base.simulation.replace(duration=reference_steps * dt)
    )
    best_ref = float("inf")
    for _ in range(max(1, repeats - 1)):
        t0 = time.perf_counter()
        run_reference(ref_game, reference_steps)
        best_ref = min(best_ref, time.perf_counter() - t0)
    ref_rate = reference_steps / best_ref
    wide_result = wide_lane_rate(games, steps, repeats, controller) if wide else None
    return {
        "game": "PEG_random (3 pursuers, 1 evader, 10 obstacles, dt 5 ms, full model)",
        "controller": controller,
        "wide_scenario_steps_per_s": wide_result[0] if wide_result else None,
        "wide_first_call_s": wide_result[1] if wide_result else None,
        "wide_requested": wide,
        "numba_cpu_features": os.environ.get("NUMBA_CPU_FEATURES"),
        "engine_scenario_steps_per_s": engine_rate,
        "mesc_scenario_steps_per_s": mesc_rate,
        "controller_vs_mesc": None if mesc_rate is None else engine_rate / mesc_rate,
        "imperfect_scenario_steps_per_s": imperfect_rate,
        "imperfect_slowdown": engine_rate / imperfect_rate if imperfect_rate else None,
        "per_game_scenario_steps_per_s": per_game_rate,
        "reference_scenario_steps_per_s": ref_rate,
        "ratio": engine_rate / ref_rate,
        "repeats": repeats,
        "engine_games": games,
        "engine_steps": steps,
        "reference_steps": reference_steps,
        "first_call_s": warm,
        "threads": numba.get_num_threads(),
        "cpus": os.cpu_count(),
    }


def format_bench(r: dict) -> str:
    """The benchmark as a small table."""
    return "\n".join(
        [
            f"game: {r['game']}, controller kind {r.get('controller', 'modified')!r}",
            f"threads: {r['threads']} (cpus: {r['cpus']})",
            "| engine | scenario-steps/s | measured on |",
            "|---|---|---|",
            f"| compiled driver, blocks of up to 64 games (mesc.driver) | {r['engine_scenario_steps_per_s'] / 1e6:.2f} M | {r['engine_games']} games x {r['engine_steps']} steps, best of {r.get('repeats', 3)} |",
            *_mesc_rows(r),
            f"| compiled driver, blocks of one game | {r['per_game_scenario_steps_per_s'] / 1e6:.2f} M | the same games |",
            f"| plain-Python loop (mesc.reference) | {r['reference_scenario_steps_per_s'] / 1e3:.2f} k | 1 game x {r['reference_steps']} steps |",
            f"| ratio (blocks of 64 / plain Python) | {r['ratio']:.0f}x | same process, same run |",
            *_wide_rows(r),
            *(
                [
                    f"| compiled driver, blocks of up to 64, every imperfection on "
                    f"(mesc.bench.every_imperfection) | "
                    f"{r['imperfect_scenario_steps_per_s'] / 1e6:.2f} M | the same games |",
                    f"| slowdown (imperfections off / on) | {r['imperfect_slowdown']:.2f}x | "
                    "same process, same run, interleaved |",
                ]
                if r.get("imperfect_scenario_steps_per_s")
                else []
            ),
            f"first call (compile or cache load, plus one run): {r['first_call_s']:.1f} s",
            *(
                ["NUMBA_CPU_FEATURES is set in this process: every row was measured with it"]
                if r.get("numba_cpu_features")
                else []
            ),
        ]
    )


def _mesc_rows(r: dict) -> list[str]:
    if r.get("mesc_scenario_steps_per_s") is None:
        return []
    return [
        f"| the built-in MESC (modified), blocks of up to 64 | "
        f"{r['mesc_scenario_steps_per_s'] / 1e6:.2f} M | the same games, runs alternating "
        "with the row above |",
        f"| {r['controller']} / MESC | {r['controller_vs_mesc']:.3f} | same process, same run |",
    ]


def _wide_rows(r: dict) -> list[str]:
    if not r.get("wide_requested"):
        return []
    if r["wide_scenario_steps_per_s"] is None:
        return ["| lane-major, 512-bit vectors | – | this CPU has no AVX-512 |"]
    rate = r["wide_scenario_steps_per_s"]
    ratio = rate / r["reference_scenario_steps_per_s"]
    return [
        f"| lane-major, 512-bit vectors (NUMBA_CPU_FEATURES=<host>,-prefer-256-bit) | "
        f"{rate / 1e6:.2f} M | the same games, in a child process (its first call "
        f"{r['wide_first_call_s']:.1f} s) |",
        f"| ratio (lane-major 512-bit / plain Python) | {ratio:.0f}x | against the plain-Python "
        "rate above |",
    ]


# ---------------------------------------------------------------- environments (--envs)

#: Batch sizes of ``mesc bench --envs``.
ENV_SIZES = (1, 64, 1024, 4096)


def _vector_env(num_envs: int, frame_skip: int, controller: str):
    import gymnasium as gym

    from . import envs  # noqa: F401 - registers mesc/Pursuit-v0

    return gym.make_vec(
        "mesc/Pursuit-v0", num_envs=num_envs, vectorization_mode="vector_entry_point",
        role="evader", opponent=controller, frame_skip=frame_skip,
    )  # fmt: skip


def env_rate(
    num_envs: int, frame_skip: int, seconds: float = 2.0, controller: str = "modified"
) -> dict:
    """Env-steps/s of ``gymnasium.make_vec("mesc/Pursuit-v0", num_envs=B)`` (an evader
    learner against pursuers on ``controller``) with uniform random actions, and the share
    of a step spent in the compiled driver.

    Steps for about ``seconds`` after a warm-up; an env-step is one step of one game
    (``frame_skip`` samples of 5 ms).  ``driver_share`` is the time spent inside
    :meth:`mesc.driver.Stepper.advance` during those steps divided by their time (the
    driver timed in place, with the caches as the rest of the step leaves them);
    ``driver_share_alone`` is the time of as many calls of ``advance`` in a loop of their
    own, with the same commands (the driver's caches warm), over the same step time."""
    import numpy as np

    env = _vector_env(num_envs, frame_skip, controller)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1.0, 1.0, size=(64, num_envs, 2)).astype(np.float32)
    for i in range(3):
        env.step(acts[i])
    game = env.unwrapped.game
    st = game.stepper
    advance = st.advance
    inside = [0.0]

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        live = advance(*args, **kwargs)
        inside[0] += time.perf_counter() - t0
        return live

    st.advance = timed  # an instance attribute: this env's stepper only
    n, t_env = 0, 0.0
    try:
        while t_env < seconds:
            t0 = time.perf_counter()
            for i in range(10):
                env.step(acts[(n + i) % 64])
            t_env += time.perf_counter() - t0
            n += 10
    finally:
        del st.advance
    fulls = []
    robot = env.unwrapped.robot
    for a in acts:  # the same commands as the steps gave (the learner's row, as step writes it)
        full = np.zeros((game.n_r, 2, num_envs))
        env.unwrapped._scaled(a, full[robot].T)
        fulls.append(full)
    t0 = time.perf_counter()
    for i in range(n):
        st.advance(fulls[i % 64], frame_skip, given=game.given)
    t_drv = time.perf_counter() - t0
    env.close()
    return {
        "num_envs": num_envs,
        "frame_skip": frame_skip,
        "steps": n,
        "env_steps_per_s": num_envs * n / t_env,
        "driver_share": inside[0] / t_env,
        "driver_share_alone": t_drv / t_env,
    }


def single_env_rate(frame_skip: int = 1, seconds: float = 2.0) -> float:
    """Env-steps/s of the single-game PettingZoo environment (every agent acting, uniform
    random actions)."""
    import numpy as np

    from .envs import parallel_env

    env = parallel_env(frame_skip=frame_skip)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(3):  # warm up (a compile or cache load is not timed), as env_rate
        env.step({a: rng.uniform(-1.0, 1.0, 2).astype(np.float32) for a in env.agents})
    n, t = 0, 0.0
    while t < seconds:
        t0 = time.perf_counter()
        for _ in range(20):
            if not env.agents:
                env.reset()
            env.step({a: rng.uniform(-1.0, 1.0, 2).astype(np.float32) for a in env.agents})
        t += time.perf_counter() - t0
        n += 20
    return n / t


def vmas_rate(
    python: str, num_envs: int, frame_skip: int = 1, seconds: float = 2.0
) -> float | None:
    """Env-steps/s of VMAS ``simple_tag`` on CPU at ``num_envs`` (random actions), measured
    by ``benchmarks/bench_vmas.py`` in the Python ``python`` of the benchmark's own
    environment (VMAS and torch are no dependencies of mesc); None if it fails."""
    import json
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_vmas.py"
    if not script.exists():
        return None
    try:
        out = subprocess.run(
            [python, str(script), "--num-envs", str(num_envs), "--seconds", str(seconds)],
            capture_output=True, text=True, check=True, timeout=600,
        )  # fmt: skip
        return float(json.loads(out.stdout.strip().splitlines()[-1])["env_steps_per_s"])
    except (OSError, subprocess.SubprocessError, ValueError, KeyError, IndexError):
        return None


def run_env_bench(
    sizes=ENV_SIZES,
    seconds: float = 2.0,
    controller: str = "modified",
    vmas_python: str | None = None,
) -> dict:
    """``mesc bench --envs``: env-steps/s of the batched environment at each B in ``sizes``
    with one 5 ms sample per step (``frame_skip=1``) and at the default decision period
    (``frame_skip=10``), of the single PettingZoo environment, and of VMAS ``simple_tag``
    (where ``vmas_python`` is given), all in this run."""
    import numba

    t0 = time.perf_counter()
    _vector_env(1, 1, controller).reset(seed=0)  # compile or load the cache
    first = time.perf_counter() - t0
    rows = [env_rate(b, fs, seconds, controller) for fs in (1, 10) for b in sizes]
    single = single_env_rate(1, seconds)
    vmas = {b: vmas_rate(vmas_python, b, 1, seconds) for b in sizes} if vmas_python else {}
    return {
        "game": "default env game (PEG_random, all starts drawn): 3 pursuers on the controller "
        "kind, 1 learning evader, 10 obstacles, dt 5 ms, full model",
        "controller": controller,
        "rows": rows,
        "single_env_steps_per_s": single,
        "vmas_env_steps_per_s": vmas,
        "first_call_s": first,
        "threads": numba.get_num_threads(),
        "cpus": os.cpu_count(),
    }


def format_env_bench(r: dict) -> str:
    """The environment benchmark as a small table."""
    lines = [
        f"game: {r['game']}, controller kind {r['controller']!r}",
        f"threads: {r['threads']} (cpus: {r['cpus']}); an env-step is one step of one game",
        "| environment | B | frame_skip | env-steps/s | compiled driver share of a step "
        "(in place / alone) | vs VMAS simple_tag |",
        "|---|---|---|---|---|---|",
    ]
    vmas = r.get("vmas_env_steps_per_s") or {}
    for row in r["rows"]:
        v = vmas.get(row["num_envs"]) if row["frame_skip"] == 1 else None
        lines.append(
            f"| make_vec('mesc/Pursuit-v0') | {row['num_envs']} | {row['frame_skip']} | "
            f"{row['env_steps_per_s']:,.0f} | {100 * row['driver_share']:.0f} % / "
            f"{100 * row['driver_share_alone']:.0f} % | "
            + (f"{row['env_steps_per_s'] / v:.1f}x ({v:,.0f}/s) |" if v else "– |")
        )
    lines.append(
        f"| parallel_env (PettingZoo, one game, every agent acting) | 1 | 1 | "
        f"{r['single_env_steps_per_s']:,.0f} | – | – |"
    )
    lines.append(f"first call (compile or cache load): {r['first_call_s']:.1f} s")
    return "\n".join(lines)


# ---------------------------------------------------------------- compile time


def compile_kind(kind: str) -> None:
    """Compile (or load from the cache) every driver piece of controller ``kind`` that the
    paths use: a game alone (the one-lane loop), a batch (blocks of any size), and the
    environments' stepping (a :class:`mesc.driver.Stepper` of one game and of two, with the
    kind's baseline commands)."""
    import dataclasses

    from .driver import Stepper
    from .engine import simulate
    from .experiments import scenario_c
    from .params import SimulationParams
    from .world import Batch

    sc = scenario_c(1).replace(simulation=SimulationParams(duration=0.05))
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind, options=None))
    simulate(sc)  # a block of one game (mesc.driver.compiled_single)
    simulate([sc, sc], block=2)  # blocks of any number of games
    for games in ([sc], [sc, sc]):
        st = Stepper(Batch.from_scenarios(games))
        st.advance(st.commands(), 1)


_COMPILE_CHILD = r"""
import json, resource, sys, time
from mesc import _jit
from mesc.bench import compile_kind
_jit.compile_messages(False)
t0 = time.perf_counter()
compile_kind(sys.argv[1])
total = time.perf_counter() - t0
print(json.dumps({"pieces": _jit.REPORTER.lines, "seconds": total,
                  "peak_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run_compile_bench(kinds: tuple[str, ...] | None = None) -> dict:
    """``mesc bench --compile``: the built-in kinds' pieces compiled into an empty temporary
    cache, a kind after the other (each in a fresh process; the later kinds find the
    stages they share with the earlier ones in the cache), then every kind again from the
    full cache.  Returns each process's compiled pieces (name, seconds), its time and peak
    memory."""
    import json
    import tempfile

    from .controllers import BUILTIN, get_controller
    from .controllers import kinds as all_kinds

    if kinds is None:
        kinds = tuple(
            k for k in all_kinds() if getattr(get_controller(k).stage, "__module__", "") in BUILTIN
        )
        seen, unique = set(), []
        for k in kinds:  # one per stage (an alias kind shares its stage's drivers)
            if get_controller(k).stage not in seen:
                seen.add(get_controller(k).stage)
                unique.append(k)
        kinds = tuple(unique)
    rows = []
    with tempfile.TemporaryDirectory(prefix="mesc-compile-") as cache:
        env = dict(os.environ, MESC_CACHE_DIR=cache)
        for phase in ("empty", "cached"):
            for kind in kinds:
                out = subprocess.run(
                    [sys.executable, "-c", _COMPILE_CHILD, kind], env=env, capture_output=True,
                    text=True, check=True, timeout=1800,
                )  # fmt: skip
                r = json.loads(out.stdout.strip().splitlines()[-1])
                rows.append({"kind": kind, "cache": phase, **r})
    return {"rows": rows, "python": sys.executable}


def format_compile_bench(r: dict) -> str:
    """The compile benchmark as a table: a row per compiled piece, a total per process."""
    lines = [
        "| kind | cache at start | piece compiled | seconds | process peak memory |",
        "|---|---|---|---|---|",
    ]
    first = r["rows"][0]["kind"] if r["rows"] else None
    for row in r["rows"]:
        # the first pass fills one cache a kind after the other: the first kind finds it
        # empty, the later ones find what the kinds before them compiled
        if row["cache"] != "empty":
            where = "full"
        elif row["kind"] == first:
            where = "empty"
        else:
            where = "the kinds above"
        for name, sec in row["pieces"]:
            lines.append(f"| {row['kind']} | {where} | {name} | {sec:.1f} | |")
        lines.append(
            f"| {row['kind']} | {where} | **all of the kind's paths** | **{row['seconds']:.1f}** "
            f"| {row['peak_MB']:,.0f} MB |"
        )
    return "\n".join(lines)
