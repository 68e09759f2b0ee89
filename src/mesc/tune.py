"""``mesc tune``: parameters searched by Optuna over thousands of random games.

A scenario file's ``[tune]`` table names the parameters to search (by their scenario path,
as ``--set``), the objectives and constraints (from the per-game metrics a sweep writes),
the games per trial and the seeds (docs/tuning.md)::

    [tune]
    trials = 100          # trials of this run (a --resume adds to the study)
    games = 500           # games per trial: the same games for every trial
    seed = 0              # the tuning games' sweep seed and the sampler's seed
    holdout = 1000        # held-out games the result is re-evaluated on
    holdout_seed = 1      # their sweep seed (no game seed shared with the tuning games)

    [tune.parameters]
    "controller.k_at" = { low = 1e-4, high = 1e-2, log = true }
    "controller.kind" = { choices = ["modified", "robust"] }

    [tune.objectives]     # a rate (the share of games) or a median over the games
    encircled = "maximize"

    [tune.constraints]    # feasible when every one holds (Optuna's constraints)
    collision_free = { min = 0.99 }

Every trial plays the same games (common random numbers: the sweep of ``games`` games with
``seed``), so trials differ by their parameters only.  A metric is the share of games where
a boolean column of the sweep's table is true (``encircled``, ``collision_free``,
``success``, ``diverged``, ``collision_pursuer_obstacle``, ...), or the median of a number
column over the games where it is defined (``time_to_encircle_s``, ``min_pursuer_obstacle_m``,
...).  The sampler is Optuna's TPE (``sampler = "tpe"``, for one objective or several: what
Optuna recommends for budgets of hundreds of trials) or NSGA-II (``"nsga2"``); several
objectives give a Pareto front.  The study
lives in an Optuna RDB storage (SQLite ``study.db`` in the output folder, or ``--storage``):
``--resume`` goes on from the last finished trial, and several processes may work on one
study.  The sampler is seeded per trial from ``seed`` and the trial's number, so one
process gives the same trials for the same seed, interrupted and resumed or not.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import OutputError, ParameterError, ScenarioError

#: What ``mesc tune`` writes into its folder's marker (with the study and the results).
TUNE_JSON = "tune.json"
_TABLE = {"trials", "games", "seed", "holdout", "holdout_seed", "sampler", "parameters",
          "objectives", "constraints"}  # fmt: skip


@dataclass(frozen=True)
class Parameter:
    """A searched parameter: a float or integer range (``log`` scale or not), or choices."""

    key: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    integer: bool = False
    choices: tuple = ()

    def suggest(self, trial) -> Any:
        """The trial's value (Optuna's ``suggest_*``)."""
        if self.choices:
            return trial.suggest_categorical(self.key, list(self.choices))
        lo, hi = float(self.low or 0.0), float(self.high or 0.0)
        if self.integer:
            return trial.suggest_int(self.key, int(lo), int(hi), log=self.log)
        return trial.suggest_float(self.key, lo, hi, log=self.log)


@dataclass(frozen=True)
class TuneSpec:
    """A study: the parameters, objectives ``(metric, "maximize" | "minimize")`` and
    constraints ``(metric, "min" | "max", bound)``, the games and seeds."""

    parameters: tuple[Parameter, ...]
    objectives: tuple[tuple[str, str], ...]
    constraints: tuple[tuple[str, str, float], ...] = ()
    trials: int = 50
    games: int = 200
    seed: int = 0
    holdout: int = 1000
    holdout_seed: int = 1
    sampler: str = "tpe"

    def to_manifest(self) -> dict:
        """The JSON-able study (``tune.json``; a ``--resume`` must match it)."""
        return {
            "parameters": [p.__dict__ | {"choices": list(p.choices)} for p in self.parameters],
            "objectives": [list(o) for o in self.objectives],
            "constraints": [list(c) for c in self.constraints],
            "games": self.games,
            "seed": self.seed,
            "holdout": self.holdout,
            "holdout_seed": self.holdout_seed,
            "sampler": self.sampler,
        }


def _fail(source: str, key: str, what: str, value: Any) -> ScenarioError:
    return ScenarioError(f"{source}: `tune.{key}` must be {what}, got {value!r}")


def _count(source: str, table: dict, key: str, default: int, low: int) -> int:
    v = table.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise _fail(source, key, f"an integer >= {low}", v)
    return v


def parse_tune_table(table: Any, source: str, scenario) -> TuneSpec:
    """Validate a scenario file's ``[tune]`` table against its ``scenario``: every
    parameter path exists and takes both ends of its range (and its choices)."""
    from .sweep import apply_setting

    if not isinstance(table, dict):
        raise ScenarioError(f"{source}: `tune` must be a table, got {table!r}")
    unknown = sorted(set(table) - _TABLE)
    if unknown:
        raise ScenarioError(
            f"{source}: `tune.{unknown[0]}` is not a field of [tune] (known: "
            f"{', '.join(sorted(_TABLE))})"
        )
    params = []
    ptable = table.get("parameters", {})
    if not isinstance(ptable, dict) or not ptable:
        raise _fail(
            source, "parameters", "a table of parameter = { low, high } or { choices }", ptable
        )
    for key, spec in ptable.items():
        where = f"parameters.{key}"
        if not isinstance(spec, dict):
            raise _fail(source, where, "{ low = .., high = .. } or { choices = [..] }", spec)
        extra = set(spec) - {"low", "high", "log", "int", "choices"}
        if extra:
            raise _fail(source, where, "a table of low, high, log, int or choices", spec)
        if "choices" in spec:
            ch = spec["choices"]
            if not isinstance(ch, list) or not ch or set(spec) != {"choices"}:
                raise _fail(source, where, "{ choices = [a non-empty list] } alone", spec)
            p = Parameter(key, choices=tuple(ch))
            values = list(ch)
        else:
            lo: Any = spec.get("low")
            hi: Any = spec.get("high")
            log, integer = spec.get("log", False), spec.get("int", False)
            nums = all(isinstance(b, (int, float)) and not isinstance(b, bool) and math.isfinite(b)
                       for b in (lo, hi))  # fmt: skip
            if not nums or hi <= lo or not isinstance(log, bool) or not isinstance(integer, bool):
                raise _fail(source, where, "{ low, high } numbers with low < high", spec)
            if log and lo <= 0:
                raise _fail(source, where, "a range of positive numbers on a log scale", spec)
            if integer and not (float(lo).is_integer() and float(hi).is_integer()):
                raise _fail(source, where, "integer ends with int = true", spec)
            p = Parameter(key, float(lo), float(hi), log, integer)
            mid = math.sqrt(lo * hi) if log else (lo + hi) / 2
            values = [int(lo), int(hi)] if integer else [float(lo), float(hi), mid]
        for v in values:
            try:
                apply_setting(scenario, key, v)
            except (ParameterError, ScenarioError) as exc:
                raise ScenarioError(f"{source}: `tune.{where}`: {exc}") from None
        params.append(p)
    objectives = []
    otable = table.get("objectives", {})
    if not isinstance(otable, dict) or not otable:
        raise _fail(source, "objectives", 'a table of metric = "maximize" or "minimize"', otable)
    for metric, direction in otable.items():
        if direction not in ("maximize", "minimize"):
            raise _fail(source, f"objectives.{metric}", '"maximize" or "minimize"', direction)
        objectives.append((metric, direction))
    constraints = []
    ctable = table.get("constraints", {})
    if not isinstance(ctable, dict):
        raise _fail(
            source, "constraints", "a table of metric = { min = .. } or { max = .. }", ctable
        )
    for metric, bound in ctable.items():
        ok = isinstance(bound, dict) and len(bound) == 1 and set(bound) <= {"min", "max"}
        value = next(iter(bound.values())) if ok else None
        if not ok or isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _fail(
                source, f"constraints.{metric}", "{ min = number } or { max = number }", bound
            )
        constraints.append((metric, next(iter(bound)), float(value)))
    spec = TuneSpec(
        tuple(params), tuple(objectives), tuple(constraints),
        trials=_count(source, table, "trials", 50, 1),
        games=_count(source, table, "games", 200, 1),
        seed=_count(source, table, "seed", 0, 0),
        holdout=_count(source, table, "holdout", 1000, 1),
        holdout_seed=_count(source, table, "holdout_seed", 1, 0),
        sampler=table.get("sampler", "tpe"),
    )  # fmt: skip
    if spec.sampler not in ("tpe", "nsga2"):
        raise _fail(source, "sampler", '"tpe" or "nsga2"', spec.sampler)
    if spec.holdout_seed == spec.seed:
        raise _fail(
            source,
            "holdout_seed",
            f"another seed than `tune.seed` ({spec.seed})",
            spec.holdout_seed,
        )
    return spec


def load_tune_file(path: str | Path, settings: dict | None = None):
    """The scenario of a file and its ``[tune]`` study: ``(Scenario, TuneSpec)``."""
    import tomllib

    from .scenario_file import load_scenario, read_text, with_settings

    sc = load_scenario(path)
    if settings:
        sc = with_settings(sc, settings)
    table = tomllib.loads(read_text(Path(path))).get("tune") if Path(path).exists() else None
    if table is None:
        raise ScenarioError(f"{path}: no [tune] table (what to search: docs/tuning.md)")
    spec = parse_tune_table(table, str(path), sc)
    from .sweep import SweepSpec

    try:
        SweepSpec(sc, spec.games, spec.seed)
    except (ParameterError, ScenarioError) as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    return sc, spec


# ---------------------------------------------------------------- metrics of a trial


def game_metrics(cols: dict) -> dict[str, float]:
    """The metrics of a set of games from a sweep's table columns: per boolean column the
    share of games where it holds, per number column the median over the games where it is
    defined (NaN where none is)."""
    out: dict[str, float] = {}
    skip = {"row", "game", "grid_point", "seed"}
    for name, col in cols.items():
        if name in skip or name.startswith(("pursuer", "obstacle")):
            continue
        if isinstance(col, np.ma.MaskedArray):
            vals = np.asarray(col.compressed(), dtype=float)
        else:
            arr = np.asarray(col)
            if arr.dtype == bool:
                out[name] = float(arr.mean()) if arr.size else math.nan
                continue
            if arr.dtype.kind not in "fiu":
                continue
            vals = arr.astype(float)
        vals = vals[np.isfinite(vals)]
        out[name] = float(np.median(vals)) if vals.size else math.nan
    return out


def run_games(sc, games: int, seed: int, values: dict[str, Any], client: Any = None) -> dict:
    """The sweep's table columns of ``games`` games (sweep seed ``seed``) of ``sc`` with
    ``values`` set: one batch on every core (the sweep's own code), or with a Dask
    ``client`` blocks of them on its workers (the same games, the same columns)."""
    from .sweep import SweepSpec, _row_block, apply_setting

    for key, value in values.items():
        sc = apply_setting(sc, key, value)
    spec = SweepSpec(sc, games, seed, chunk_size=max(games, 1))
    if client is None:
        return _row_block(spec, range(games))
    return _columns_on(client, spec)


def _columns_on(client: Any, spec) -> dict:
    """:func:`run_games` on a Dask cluster: blocks of games on its workers, gathered in
    order; a Parquet null is a masked entry, as :func:`mesc.sweep._row_block` gives it."""
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    from .plugins import worker_modules
    from .sweep import run_rows, sweep_plugins

    mods = worker_modules(*sweep_plugins(spec))
    threads = max(1, sum(client.nthreads().values()))
    step = max(1, math.ceil(spec.total / threads))
    manifest = spec.to_manifest()
    with client.as_current():
        futures = [client.submit(run_rows, manifest, lo, lo + step, mods, pure=False)
                   for lo in range(0, spec.total, step)]  # fmt: skip
        parts = [pq.read_table(io.BytesIO(f.result())) for f in futures]
    table = pa.concat_tables(parts)
    cols: dict = {}
    for name in table.column_names:
        col = table.column(name)
        if col.null_count:
            values = col.to_numpy(zero_copy_only=False)
            mask = col.is_null().to_numpy(zero_copy_only=False)
            cols[name] = np.ma.MaskedArray(np.where(mask, np.nan, values).astype(float), mask=mask)
        else:
            cols[name] = col.to_numpy(zero_copy_only=False)
    return cols


def check_metrics(spec: TuneSpec, metrics: dict[str, float], source: str) -> None:
    """Refuse objectives and constraints that name no metric (with the list)."""
    for metric in [o[0] for o in spec.objectives] + [c[0] for c in spec.constraints]:
        if metric not in metrics:
            from difflib import get_close_matches

            near = get_close_matches(metric, list(metrics), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ScenarioError(
                f"{source}: `tune`: no metric {metric!r}{hint}; the metrics are "
                + ", ".join(sorted(metrics))
            )


def _violations(spec: TuneSpec, metrics: dict[str, float]) -> list[float]:
    """Optuna's constraint values: feasible where every one is <= 0."""
    out = []
    for metric, kind, bound in spec.constraints:
        v = metrics[metric]
        if not math.isfinite(v):
            out.append(math.inf)
        else:
            out.append(bound - v if kind == "min" else v - bound)
    return out


def _objective_values(spec: TuneSpec, metrics: dict[str, float]) -> list[float]:
    return [metrics[m] for m, _ in spec.objectives]


def _sampler(spec: TuneSpec, number: int):
    """The sampler of trial ``number``, seeded from the study's seed and the number (so a
    resumed study draws what an uninterrupted one draws)."""
    import optuna

    from .sweep import game_seed

    seed = game_seed(spec.seed, 1_000_003 + number)
    # the constraints reach the samplers through the trials (Trial.set_constraint)
    if spec.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed)


# ---------------------------------------------------------------- the study


def _is_race(exc: BaseException) -> bool:
    """Whether ``exc`` is what a process loses when processes create the tables of a new
    study database at once (sqlalchemy: a duplicate row, a table that now exists, a lock)."""
    name, text = type(exc).__name__, str(exc)
    return type(exc).__module__.startswith("sqlalchemy") and (
        name == "IntegrityError"
        or (name == "OperationalError" and ("already exists" in text or "locked" in text))
    )


def _study(spec: TuneSpec, storage: Any, name: str):
    """The study ``name`` in ``storage``, created if it does not exist.  Processes that
    start together on a new storage race to create its tables: the loser retries."""
    import time

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    directions: list[Any] = [d for _, d in spec.objectives]
    for attempt in range(8):
        try:
            return optuna.create_study(
                storage=storage, study_name=name, directions=directions, load_if_exists=True
            )
        except Exception as exc:  # sqlalchemy's IntegrityError/OperationalError of the race
            race = _is_race(exc)
            if not race or attempt == 7:
                raise
            time.sleep(0.1 * 2**attempt)
    raise AssertionError("unreachable")


def _feasible(trial) -> bool:
    return all(c <= 0 for c in trial.user_attrs.get("constraints", []))


def _dominates(a: list[float], b: list[float], signs: list[float]) -> bool:
    return all(s * x >= s * y for x, y, s in zip(a, b, signs, strict=True)) and any(
        s * x > s * y for x, y, s in zip(a, b, signs, strict=True)
    )


def best_trials(study, spec: TuneSpec) -> list:
    """The best feasible finished trial (one objective) or the feasible Pareto set."""
    import optuna

    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    feasible = [t for t in done if _feasible(t) and all(math.isfinite(v) for v in t.values)]
    signs = [1.0 if d == "maximize" else -1.0 for _, d in spec.objectives]
    if not feasible:
        return []
    if len(signs) == 1:
        return [max(feasible, key=lambda t: (signs[0] * t.values[0], -t.number))]
    return [
        t for t in feasible
        if not any(_dominates(o.values, t.values, signs) for o in feasible if o is not t)
    ]  # fmt: skip


def _spread(trials: list, spec: TuneSpec, most: int = 8) -> list:
    """Up to ``most`` points of a Pareto set, spread along it (ordered by the first
    objective, its two ends included); a single best as it is."""
    if len(trials) <= 1:
        return trials
    sign = 1.0 if spec.objectives[0][1] == "maximize" else -1.0
    ordered = sorted(trials, key=lambda t: (-sign * t.values[0], t.number))
    if len(ordered) <= most:
        return ordered
    pick = sorted({round(i * (len(ordered) - 1) / (most - 1)) for i in range(most)})
    return [ordered[i] for i in pick]


def _best_infeasible(study, spec: TuneSpec) -> list:
    """The finished trial with the best first objective, feasible or not (none: [])."""
    done = [t for t in study.trials if t.values and all(math.isfinite(v) for v in t.values)]
    if not done:
        return []
    sign = 1.0 if spec.objectives[0][1] == "maximize" else -1.0
    return [max(done, key=lambda t: (sign * t.values[0], -t.number))]


def run_study(
    sc, spec: TuneSpec, storage: Any, name: str = "mesc-tune", *, trials: int | None = None,
    progress: Callable[[int, int, str], None] | None = None, client: Any = None,
) -> Any:  # fmt: skip
    """Run ``trials`` (default ``spec.trials``) more trials of the study ``name`` in
    ``storage``; every trial plays the same games.  A trial that fails (an error, or every
    game diverged) is recorded as failed with the reason, never dropped.  Returns the study."""
    import optuna

    study = _study(spec, storage, name)
    _fail_interrupted(study)
    n = spec.trials if trials is None else trials
    owner = _owner()
    for i in range(n):
        # the sampler's seed counts the trials that ran to their end (or failed on their
        # own), not those a killed process left: a resumed study draws what an
        # uninterrupted one draws
        number = sum(1 for t in study.trials if "interrupted" not in t.user_attrs)
        study.sampler = _sampler(spec, number)
        trial = study.ask()
        trial.set_user_attr("owner", owner)
        values = {p.key: p.suggest(trial) for p in spec.parameters}
        try:
            metrics = game_metrics(run_games(sc, spec.games, spec.seed, values, client))
        except (ParameterError, ScenarioError) as exc:
            trial.set_user_attr("error", str(exc))
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
            if progress:
                progress(i + 1, n, f"trial {trial.number} failed")
            continue
        for k, v in metrics.items():
            trial.set_user_attr(f"metric:{k}", v)
        if spec.constraints:
            trial.set_user_attr("constraints", _violations(spec, metrics))
            for (metric, kind, bound), v in zip(
                spec.constraints, _violations(spec, metrics), strict=True
            ):
                trial.set_constraint(f"{metric} {kind} {bound:g}", v)
        obj = _objective_values(spec, metrics)
        if not all(math.isfinite(v) for v in obj):
            trial.set_user_attr("error", "an objective is undefined (no game defines it)")
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
        else:
            study.tell(trial, obj)
        if progress:
            best = best_trials(study, spec)
            note = "" if not best else (
                f"best {spec.objectives[0][0]} {best[0].values[0]:.4g}" if len(best) == 1
                else f"{len(best)} on the Pareto front"
            )  # fmt: skip
            progress(i + 1, n, note)
    return study


def _owner() -> str:
    import os
    import socket

    return f"{socket.gethostname()}:{os.getpid()}"


def _fail_interrupted(study) -> None:
    """Mark as failed ("interrupted") the running trials of processes of this machine that
    have ended (a kill, a crash): they would never finish.  Trials of live processes, and of
    other machines, are left to their owners."""
    import socket

    import optuna

    from ._output import _pid_alive

    host = socket.gethostname()
    for t in study.trials:
        if t.state != optuna.trial.TrialState.RUNNING:
            continue
        who, _, pid = str(t.user_attrs.get("owner", "")).rpartition(":")
        if who == host and pid.isdigit() and not _pid_alive(int(pid)):
            study._storage.set_trial_user_attr(t._trial_id, "interrupted", True)
            study._storage.set_trial_user_attr(
                t._trial_id, "error", "interrupted: its process ended during the trial"
            )
            study._storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL)


def holdout_seeds_disjoint(spec: TuneSpec) -> bool:
    """Whether the held-out games share no game seed with the tuning games."""
    from .sweep import game_seed

    tuning = {game_seed(spec.seed, i) for i in range(spec.games)}
    return not any(game_seed(spec.holdout_seed, i) in tuning for i in range(spec.holdout))


def evaluate_holdout(sc, spec: TuneSpec, values: dict[str, Any], client: Any = None) -> dict:
    """Rates with Wilson intervals and medians of the held-out games with ``values``."""
    from .summary import wilson_interval

    cols = run_games(sc, spec.holdout, spec.holdout_seed, values, client)
    out: dict = {"games": spec.holdout}
    for name in ("encircled", "collision_free", "success", "diverged"):
        k = int(np.asarray(cols[name]).sum())
        lo, hi = wilson_interval(k, spec.holdout)
        out[name] = {"rate": k / spec.holdout, "ci95": [lo, hi], "count": k}
    metrics = game_metrics(cols)
    out["metrics"] = metrics
    t = np.asarray(cols["time_to_encircle_s"].compressed(), dtype=float)
    out["time_to_encircle_s"] = {
        "median": float(np.median(t)) if t.size else None,
        "q25": float(np.quantile(t, 0.25)) if t.size else None,
        "q75": float(np.quantile(t, 0.75)) if t.size else None,
        "n": int(t.size),
    }
    return out


def baseline_values(sc, spec: TuneSpec) -> dict[str, Any]:
    """The scenario's own values of the searched parameters."""
    from .scenario_file import _setting_path, to_document

    out = {}
    for p in spec.parameters:
        node: Any = to_document(sc)
        for part in _setting_path(p.key):
            node = node[part]
        out[p.key] = node
    return out


def metric_names(sc) -> list[str]:
    """The metrics a trial has (those of one game of ``sc``, cut to two samples)."""
    short = sc.replace(simulation=sc.simulation.replace(duration=2 * sc.simulation.dt))
    return sorted(game_metrics(run_games(short, 1, 0, {})))


# ---------------------------------------------------------------- the command


def _open(out: Path, manifest: dict, resume: bool) -> None:
    """Create ``out`` with its marker and ``tune.json``, or check it for ``--resume``."""
    import json

    from ._output import MARKER, check_out, json_restored, json_text, provenance, write_atomic

    if out.exists() or out.is_symlink():
        man = out / TUNE_JSON
        if not out.is_dir() or not man.exists():
            raise OutputError(
                f"`--out` {str(out)!r} exists and is not a tune folder (no {TUNE_JSON})"
            )
        if not resume:
            raise OutputError(
                f"`--out` {str(out)!r} holds a study; use --resume to continue it or choose a new folder"
            )
        try:
            old = json_restored(json.loads(man.read_text(encoding="utf-8")))
        except (OSError, ValueError) as exc:
            raise OutputError(f"{str(man)!r}: cannot read it ({exc})") from None
        old.pop("provenance", None)
        if old != json_restored(json.loads(json_text(manifest))):
            raise ParameterError(
                f"`--resume`: {str(out)!r} holds another study (its {TUNE_JSON} differs: the "
                "scenario, the parameters, objectives, constraints, games or seeds)"
            )
        return
    if resume:
        raise OutputError(f"`--resume`: {str(out)!r} does not exist, so there is nothing to resume")
    check_out(out)
    from ._output import _mkdir_tmp

    tmp = _mkdir_tmp(out)  # made whole beside it, then renamed: never half a folder
    try:
        (tmp / MARKER).write_text("This folder was written by mesc tune.\n")
        text = json_text({**manifest, "provenance": provenance()}) + "\n"
        write_atomic(tmp / TUNE_JSON, text.encode())
        tmp.rename(out)
    except BaseException as exc:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            raise OutputError(f"`--out` {str(out)!r}: cannot create it ({exc.strerror})") from None
        raise


def run_tune(
    path: str | Path, out: str | Path, *, storage: str | None = None, resume: bool = False,
    trials: int | None = None, settings: dict | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    say: Callable[[str], None] | None = None, scheduler: str | None = None,
) -> dict:  # fmt: skip
    """``mesc tune``: run the study of the file's ``[tune]`` table into ``out`` and write
    its results (``best.toml``, ``trials.parquet``, ``holdout.json``, figures, ``report.md``).

    Everything is checked before anything is written: the table, the parameters' ranges
    against the scenario, the metrics the objectives and constraints name.  Returns the
    summary written to ``holdout.json``.
    """
    from .scenario_file import dumps

    say = say or (lambda m: None)
    sc, spec = load_tune_file(path, settings)
    check_metrics(spec, dict.fromkeys(metric_names(sc), 0.0), str(path))
    if not holdout_seeds_disjoint(spec):  # pragma: no cover - 32-bit seeds: never seen
        raise ScenarioError(f"{path}: `tune.holdout_seed` gives a game seed of a tuning game")
    out = Path(out)
    manifest = {"scenario_toml": dumps(sc), **spec.to_manifest()}
    opened = None
    if storage is not None:  # a storage that does not open: said before the folder is made
        try:
            opened = open_storage(storage)
        except Exception as exc:  # a bad URL, a missing driver, a server that is not there
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            raise OutputError(
                f"`--storage` {storage!r}: cannot open it ({type(exc).__name__}: {first})"
            ) from None
    client = None
    if scheduler is not None:
        from .sweep import dask_client

        client = dask_client(scheduler)
    try:
        _open(out, manifest, resume)
        url = opened or f"sqlite:///{(out / 'study.db').resolve()}"
        study = run_study(sc, spec, url, trials=trials, progress=progress, client=client)
        say("re-evaluating on the held-out games")
        return write_results(study, sc, spec, out, client)
    finally:
        if client is not None:
            client.close()


def open_storage(storage: str) -> Any:
    """The Optuna storage ``storage`` names: ``journal:PATH`` (Optuna's journal file, for
    processes on one machine or a shared file system) or an RDB URL (``sqlite:///...``,
    ``postgresql://...``)."""
    import time

    import optuna

    if storage.startswith("journal:"):
        from optuna.storages.journal import JournalFileBackend

        return optuna.storages.JournalStorage(JournalFileBackend(storage[len("journal:") :]))
    for attempt in range(8):
        try:
            return optuna.storages.get_storage(storage)
        except Exception as exc:  # processes opening a new database race to make its tables
            race = _is_race(exc)
            if not race or attempt == 7:
                raise
            time.sleep(0.1 * 2**attempt)
    raise AssertionError("unreachable")


def trials_table(study, spec: TuneSpec):
    """Every trial: number, state, parameters, objective values, metrics, feasibility,
    error (a :class:`pandas.DataFrame`)."""
    import pandas as pd

    rows = []
    for t in study.trials:
        row: dict[str, Any] = {"trial": t.number, "state": t.state.name}
        for p in spec.parameters:
            row[p.key] = t.params.get(p.key)
        for j, (metric, _) in enumerate(spec.objectives):
            row[f"objective_{metric}"] = t.values[j] if t.values else None
        for k, v in t.user_attrs.items():
            if k.startswith("metric:"):
                row[k[len("metric:") :]] = v
        row["feasible"] = _feasible(t) if t.values else False
        row["error"] = t.user_attrs.get("error")
        rows.append(row)
    return pd.DataFrame(rows)


def _rate_text(r: dict) -> str:
    return f"{100 * r['rate']:.1f} % ({100 * r['ci95'][0]:.1f}-{100 * r['ci95'][1]:.1f})"


def write_results(study, sc, spec: TuneSpec, out: Path, client: Any = None) -> dict:
    """The held-out re-evaluation (the best or the Pareto set, and the scenario's own
    values) and the files of a finished study."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ._output import json_text, write_atomic
    from .scenario_file import dumps
    from .sweep import apply_setting

    best = best_trials(study, spec)
    # no feasible trial: what came closest (the best objective) is still re-evaluated,
    # flagged as infeasible (what the study found, whatever it is)
    shown = _spread(best, spec) if best else _best_infeasible(study, spec)
    base_values = baseline_values(sc, spec)
    summary: dict = {
        "objectives": [list(o) for o in spec.objectives],
        "constraints": [list(c) for c in spec.constraints],
        "trials": len(study.trials),
        "finished": sum(1 for t in study.trials if t.values),
        "failed": sum(1 for t in study.trials if t.state.name == "FAIL"),
        "pareto_size": len(best) if len(spec.objectives) > 1 else None,
        "baseline": {
            "values": base_values,
            "holdout": evaluate_holdout(sc, spec, base_values, client),
        },
        "best": [
            {
                "trial": t.number,
                "values": dict(t.params),
                "tuning": list(t.values),
                "feasible": bool(best),
                "holdout": evaluate_holdout(sc, spec, dict(t.params), client),
            }
            for t in shown
        ],  # fmt: skip
    }
    table = trials_table(study, spec)
    buf = io.BytesIO()
    table.to_parquet(buf, index=False)
    write_atomic(out / "trials.parquet", buf.getvalue())

    def scenario_of(trial) -> str:
        chosen = sc
        for k, v in trial.params.items():
            chosen = apply_setting(chosen, k, v)
        return dumps(chosen)

    if best and len(spec.objectives) == 1:
        write_atomic(out / "best.toml", scenario_of(best[0]).encode())
    elif best:  # a Pareto set: a scenario per point re-evaluated, the user chooses
        (out / "pareto").mkdir(exist_ok=True)
        for t in shown:
            write_atomic(out / "pareto" / f"trial_{t.number}.toml", scenario_of(t).encode())
    # figures: the optimisation history, the Pareto front, the parameter importances
    figs = {}
    fig, ax = plt.subplots(figsize=(6, 3.5))
    done = [t for t in study.trials if t.values]
    for j, (metric, direction) in enumerate(spec.objectives[:1]):
        xs = [t.number for t in done]
        ys = [t.values[j] for t in done]
        ax.plot(xs, ys, "o", ms=3, label=metric)
        run = np.maximum.accumulate(ys) if direction == "maximize" else np.minimum.accumulate(ys)
        ax.step(xs, run, where="post", label=f"best so far ({direction})")
        ax.set_xlabel("trial")
        ax.set_ylabel(metric)
    ax.legend(fontsize=8)
    figs["history"] = fig
    if len(spec.objectives) > 1:
        fig, ax = plt.subplots(figsize=(5, 4))
        (m0, _), (m1, _) = spec.objectives[:2]
        ax.plot([t.values[0] for t in done], [t.values[1] for t in done], ".", color="0.6",
                label="trials (tuning games)")  # fmt: skip
        ax.plot([t.values[0] for t in best], [t.values[1] for t in best], "o", label="Pareto set")
        ho = [b["holdout"]["metrics"] for b in summary["best"]]
        ax.plot([h[m0] for h in ho], [h[m1] for h in ho], "x", label="Pareto set, held-out")
        own = summary["baseline"]["holdout"]["metrics"]
        ax.plot([own[m0]], [own[m1]], "*", ms=10, label="the scenario's own, held-out")
        ax.set_xlabel(m0)
        ax.set_ylabel(m1)
        ax.legend(fontsize=8)
        figs["pareto"] = fig
    importances = {}
    if len(done) >= 4 and spec.parameters:
        import warnings

        import optuna

        sign = -1.0 if spec.objectives[0][1] == "maximize" else 1.0  # PED-ANOVA: low is good
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # its notes on small studies
            try:
                importances = optuna.importance.get_param_importances(
                    study,
                    evaluator=optuna.importance.PedAnovaImportanceEvaluator(),
                    target=lambda t: sign * t.values[0],
                )
            except (RuntimeError, ValueError):  # too few distinct trials
                importances = {}
    summary["importances"] = dict(importances)
    if importances:
        fig, ax = plt.subplots(figsize=(5, 0.5 + 0.4 * len(importances)))
        ax.barh(list(importances), list(importances.values()))
        ax.set_xlabel(f"importance for {spec.objectives[0][0]} (PED-ANOVA)")
        figs["importances"] = fig
    for name, fig in figs.items():
        fig.tight_layout()
        b = io.BytesIO()
        fig.savefig(b, format="png", dpi=110)
        plt.close(fig)
        write_atomic(out / f"{name}.png", b.getvalue())
    write_atomic(out / "holdout.json", (json_text(summary) + "\n").encode())
    write_atomic(out / "report.md", report_text(summary, spec, list(figs)).encode())
    return summary


def report_text(summary: dict, spec: TuneSpec, figures: list[str]) -> str:
    """``report.md``: the study, the best (or Pareto) values beside the scenario's own on
    the same held-out games."""
    lines = [
        "# mesc tune",
        "",
        f"{summary['trials']} trials ({summary['finished']} finished, {summary['failed']} failed) "
        f"of {spec.games} games each (sweep seed {spec.seed}); objectives: "
        + ", ".join(f"{d} {m}" for m, d in spec.objectives)
        + (
            ("; constraints: " + ", ".join(f"{m} {k} {b:g}" for m, k, b in spec.constraints))
            if spec.constraints
            else ""
        )  # fmt: skip
        + ".",
        "",
        f"Held-out: {spec.holdout} other games (sweep seed {spec.holdout_seed}, no game seed "
        "shared with the tuning games); rates with 95 % Wilson intervals.",
        "",
        *(
            [
                f"{summary['pareto_size']} trials on the Pareto front of the tuning games; "
                f"{len(summary['best'])} of them, spread along it, re-evaluated (their scenarios: "
                "`pareto/trial_N.toml`).",
                "",
            ]
            if summary.get("pareto_size")
            else []
        ),  # fmt: skip
        "| values | P(encircled) | P(collision-free) | P(success) | median time to encircle (s) |",
        "|---|---|---|---|---|",
    ]
    rows = [("the scenario's own: " + _values_text(summary["baseline"]["values"]),
             summary["baseline"]["holdout"])]  # fmt: skip
    rows += [(f"trial {b['trial']}{'' if b['feasible'] else ' (infeasible)'}: "
              + _values_text(b["values"]), b["holdout"]) for b in summary["best"]]  # fmt: skip
    for label, h in rows:
        t = h["time_to_encircle_s"]["median"]
        lines.append(
            f"| {label} | {_rate_text(h['encircled'])} | {_rate_text(h['collision_free'])} | "
            f"{_rate_text(h['success'])} | {'-' if t is None else f'{t:.1f}'} |"
        )
    if not summary["best"] or not summary["best"][0]["feasible"]:
        lines += [
            "",
            "No finished trial met the constraints: no best values (best.toml not written); "
            "the trial with the best objective is shown, flagged infeasible.",
        ]
    lines += [""] + [f"![{f}]({f}.png)" for f in figures] + [""]
    return "\n".join(lines)


def _values_text(values: dict) -> str:
    return ", ".join(f"`{k}` = {v:.4g}" if isinstance(v, float) else f"`{k}` = {v}"
                     for k, v in values.items())  # fmt: skip
