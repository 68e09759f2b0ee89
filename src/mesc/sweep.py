"""Monte Carlo sweeps: many random games (and parameter grids), chunked, resumable.

Game ``i`` of a sweep with seed ``S`` uses the seed ``game_seed(S, i)`` for its random
draws (and for the ``ranges`` of a ``[sweep]`` table), so any single game can be re-run alone
with ``mesc run SCENARIO --seed <seed> [--set key=value ...]``.  With a grid, every grid
point runs the same ``N`` games (common random numbers).  Rows are written to Parquet in
chunks, each chunk atomically (temporary file, then rename); a rerun with ``resume`` skips
the chunks already on disk, so a killed sweep completes without losing or duplicating a game.
Results do not depend on the chunk size, the number of workers or the scheduler: a game's
row depends on its seed and parameters only.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._output import write_atomic
from .errors import MescError, OutputError, ParameterError, ScenarioError
from .params import ROW
from .scenario_file import IMPERFECTIONS, dumps, loads
from .world import Batch, Scenario

#: Parameters a sweep may vary: the packed, per-game ones.
VARIABLE_SECTIONS = ("robot", "controller", "sensing", "actuation", "disturbance")
MANIFEST = "sweep.json"


def column_name(key: str) -> str:
    """Table column of a swept parameter: ``"controller.k_at"`` -> ``"controller_k_at"``.

    Column names are valid SQL identifiers (letters, digits, ``_``), so the Parquet files
    can be queried without quoting (``SELECT controller_k_at FROM 'chunks/*.parquet'``).
    """
    return key.replace(".", "_")


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def game_seed(seed: int, index: int) -> int:
    """Seed of game ``index`` of a sweep with seed ``seed`` (a 32-bit integer)."""
    return int(
        np.random.SeedSequence([int(seed), int(index)]).generate_state(1, dtype=np.uint32)[0]
    )


def apply_setting(sc: Scenario, key: str, value: Any) -> Scenario:
    """``sc`` with one parameter changed, ``key`` like ``"controller.k_at"`` or ``"robot.speed_limit"``."""
    import difflib
    from dataclasses import fields

    from .controllers import get_controller
    from .scenario_file import _AP, _ESC

    own = {f.name for f in fields(sc.controller.options)}

    def known_of(section: str) -> set[str]:
        if section == "robot":
            return set(sc.robot.to_dict())
        if section in IMPERFECTIONS:
            return {f.name for f in fields(IMPERFECTIONS[section][0])}
        return set(_AP) | set(_ESC) | own

    section, _, name = key.partition(".")
    if section not in VARIABLE_SECTIONS or not name:
        close = difflib.get_close_matches(section, VARIABLE_SECTIONS, n=1)
        # a section spelled wrong, not another section's field of the same name
        hint = (
            f"; did you mean `{close[0]}.{name}`?"
            if close and name and name in known_of(close[0])
            else ""
        )
        raise ParameterError(
            f"`{key}` cannot be varied per game; expected "
            f"{', '.join(s + '.<field>' for s in VARIABLE_SECTIONS)}{hint}"
        )
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(f"`{key}` must be a number, got {value!r}")
    known = known_of(section)
    if name not in known:
        close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
        hint = (
            f"; did you mean `{section}.{close[0]}`?"
            if close
            else f"; expected one of {', '.join(sorted(known))}"
        )
        raise ParameterError(f"`{key}` is not a {section} parameter{hint}")
    if isinstance(value, float) and math.isfinite(value) and abs(value) > 1e9:
        raise ParameterError(f"`{key}` must be at most 1e9 in magnitude, got {value!r}")
    try:
        if section == "robot":
            return sc.replace(robot=sc.robot.replace(**{name: float(value)}))
        if section in IMPERFECTIONS:
            if isinstance(value, str):
                raise ParameterError(f"`{key}` must be a number, got {value!r}")
            table = getattr(sc, section)
            return sc.replace(**{section: table.replace(**{name: float(value)})})
        if name in _AP:
            return sc.replace(autopilot=sc.autopilot.replace(**{name: float(value)}))
        if name in _ESC or name in own:
            if name == "kind":
                kind = get_controller(str(value), where=key).name
                return sc.replace(controller=sc.controller.replace(kind=kind))
            return sc.replace(
                controller=sc.controller.replace(
                    **{name: float(value) if not isinstance(value, str) else value}
                )
            )
    except (TypeError, ValueError) as exc:
        if isinstance(exc, MescError):
            raise
        raise ParameterError(f"`{key}` = {value!r} is not valid: {exc}") from None
    raise ParameterError(f"`{key}` is not a controller parameter")


def parse_settings(pairs: Sequence[str]) -> dict[str, Any]:
    """``["controller.k_at=0.0005", ...]`` -> ``{"controller.k_at": 0.0005}``.

    A value is read as a TOML value (``20``, ``1e-3``, ``[2, 3]``, ``true``, ``"esc"``),
    else taken as text (``controller.kind=esc``).
    """
    import tomllib

    out: dict[str, Any] = {}
    for item in pairs:
        key, eq, raw = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ParameterError(f"`--set` must be KEY=VALUE, got {item!r}")
        try:
            value: Any = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        out[key] = value
    return out


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs.

    Attributes
    ----------
    scenario : Scenario
        The template (its ``[random]`` section says what each game draws).
    count : int
        Games per grid point.
    seed : int
        Sweep seed; game ``i`` uses ``game_seed(seed, i)``.
    grid : dict
        ``{"controller.k_at": [..], ...}``: every combination is a grid point.
    ranges : dict
        ``{"controller.k_at": [lo, hi], ...}``: drawn uniformly per game from its seed.
    chunk_size : int
        Games per Parquet chunk.
    encircle_tolerance : (float, float)
        Tolerances (m) of the encirclement test (pursuer-evader, pursuer-pursuer).
    """

    scenario: Scenario
    count: int
    seed: int = 0
    grid: dict[str, list] = field(default_factory=dict)
    ranges: dict[str, list] = field(default_factory=dict)
    chunk_size: int = 1000
    encircle_tolerance: tuple[float, float] = (1.0, 0.25)

    def __post_init__(self) -> None:
        for name in ("count", "chunk_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParameterError(f"`{name}` must be a positive integer, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError(f"`seed` must be a non-negative integer, got {self.seed!r}")
        tol = self.encircle_tolerance
        if (
            not isinstance(tol, tuple)
            or len(tol) != 2
            or not all(_is_number(t) and math.isfinite(t) and t > 0 for t in tol)
        ):
            raise ParameterError(
                f"`encircle_tolerance` (--tol-pe, --tol-pp) must be two positive distances (m), "
                f"got {tol!r}"
            )
        if self.scenario.kind == "autopilot":
            raise ParameterError(
                f"a sweep runs pursuit-evasion games, and {self.scenario.name!r} is an "
                'autopilot test (kind = "autopilot", experiment A): run it with `mesc run`'
            )
        for key, values in self.grid.items():
            if not isinstance(values, list) or not values:
                raise ParameterError(f"`sweep.grid.{key}` must be a non-empty list, got {values!r}")
            for value in values:
                apply_setting(self.scenario, key, value)
        for key, bounds in self.ranges.items():
            if (
                not isinstance(bounds, list)
                or len(bounds) != 2
                or not all(isinstance(b, (int, float)) and math.isfinite(b) for b in bounds)
                or bounds[1] < bounds[0]
            ):
                raise ParameterError(
                    f"`sweep.ranges.{key}` must be [low, high] with low <= high, got {bounds!r}"
                )
            lo, hi = float(bounds[0]), float(bounds[1])
            apply_setting(self.scenario, key, lo)
            apply_setting(self.scenario, key, hi)
            # a value between them, as a draw gives (a field of discrete values, such as
            # sensing.delay in multiples of dt, cannot be drawn from a range)
            if hi > lo:
                try:
                    apply_setting(self.scenario, key, lo + (hi - lo) * (math.sqrt(2.0) - 1.0))
                except (ParameterError, ScenarioError) as exc:
                    raise ParameterError(
                        f"`sweep.ranges.{key}` draws values in [{lo:g}, {hi:g}], and a value "
                        f"between them is refused ({exc}); list the values in `sweep.grid`"
                    ) from None
        names = [column_name(k) for k in list(self.grid) + list(self.ranges)]
        if len(set(names)) != len(names):
            raise ParameterError("a parameter is both in `sweep.grid` and `sweep.ranges`")

    @property
    def grid_points(self) -> list[dict[str, Any]]:
        """Every combination of the grid (one empty point when there is no grid)."""
        keys = list(self.grid)
        return [
            dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(self.grid[k] for k in keys))
        ]

    @property
    def total(self) -> int:
        """Total number of games (grid points x count)."""
        return len(self.grid_points) * self.count

    def to_manifest(self) -> dict:
        """The JSON-able description of the sweep (``sweep.json`` less its provenance)."""
        return {
            "scenario_toml": dumps(self.scenario),
            "count": self.count,
            "seed": self.seed,
            "grid": self.grid,
            "ranges": self.ranges,
            "chunk_size": self.chunk_size,
            "encircle_tolerance": list(self.encircle_tolerance),
        }

    @classmethod
    def from_manifest(cls, data: dict) -> SweepSpec:
        """Inverse of :meth:`to_manifest`."""
        return cls(
            loads(data["scenario_toml"], "sweep.json"), int(data["count"]), int(data["seed"]),
            dict(data["grid"]), dict(data["ranges"]), int(data["chunk_size"]),
            tuple(data["encircle_tolerance"]),
        )  # fmt: skip

    def game(self, row: int) -> tuple[Scenario, dict[str, Any]]:
        """The concrete game of table row ``row`` and the parameter values it used."""
        point = self.grid_points[row // self.count]
        index = row % self.count
        seed = game_seed(self.seed, index)
        values: dict[str, Any] = dict(point)
        if self.ranges:
            rng = np.random.default_rng([seed, 1])  # a stream apart from the position draws
            for key, (lo, hi) in self.ranges.items():
                values[key] = float(rng.uniform(lo, hi))
        sc = self.scenario
        for key, value in values.items():
            sc = apply_setting(sc, key, value)
        return sc.realize(seed), values


def sweep_plugins(spec: SweepSpec) -> tuple[list[str], list[str]]:
    """The controller kinds and evader strategies a sweep runs (the scenario's, and a
    ``controller.kind`` grid axis's)."""
    from .controllers import get_controller
    from .evaders import strategy_of

    kinds = [spec.scenario.controller.kind, *map(str, spec.grid.get("controller.kind", []))]
    names = list(dict.fromkeys(get_controller(k).name for k in kinds))
    strategies = []
    movers: list[Any] = [*spec.scenario.evaders, *spec.scenario.obstacles]
    for mover in movers:
        strat = strategy_of(mover.strategy)
        if strat is not None and strat.name not in strategies:
            strategies.append(strat.name)
    return names, strategies


def _game_of_row(spec: SweepSpec, row: int) -> tuple[Scenario, dict[str, Any]]:
    """:meth:`SweepSpec.game`, an error naming the game (its row, grid point and seed)."""
    try:
        return spec.game(row)
    except (ParameterError, ScenarioError) as exc:
        seed = game_seed(spec.seed, row % spec.count)
        raise ScenarioError(
            f"game {row % spec.count} of grid point {row // spec.count} (row {row}, seed "
            f"{seed}): {exc}"
        ) from None


def _missing(values: Any, present: np.ndarray) -> np.ma.MaskedArray:
    """A table column whose entries where ``present`` is False are missing: written as
    Parquet nulls (NaN stays for a value computed as NaN)."""
    return np.ma.MaskedArray(np.asarray(values), mask=~np.asarray(present, dtype=bool))


def _row_block(spec: SweepSpec, rows: range) -> dict[str, np.ndarray]:
    """Simulate a block of rows; return the table columns (one entry per game).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    rows : range
        Its table rows to run.

    Returns
    -------
    dict of str to ndarray
        The columns.  What did not happen or has no value is a masked entry
        (:class:`numpy.ma.MaskedArray`, a Parquet null): a time to encircle of a game not
        encircled, the robot and time of a divergence of a game that did not diverge, a
        minimum distance of a pair that does not exist (no obstacle), the pursuer-pursuer
        formation error where no two pursuers chase the same evader, and every metric of
        a diverged game.
    """
    from .engine import simulate

    games, values = zip(*(_game_of_row(spec, r) for r in rows), strict=True)
    res = simulate(
        Batch.from_scenarios(list(games)),
        record_every=0,
        check=False,
        encircle_tolerance=spec.encircle_tolerance,
    )
    n_p = res.batch.n_pursuers
    pos = res.final_state[:, :, :2]
    cols: dict[str, Any] = {
        "row": np.array(list(rows), dtype=np.int64),
        "game": np.array([r % spec.count for r in rows], dtype=np.int64),
        "grid_point": np.array([r // spec.count for r in rows], dtype=np.int64),
        "seed": np.array([game_seed(spec.seed, r % spec.count) for r in rows], dtype=np.int64),
    }
    for key in list(spec.grid) + list(spec.ranges):
        vals = [v[key] for v in values]
        cols[column_name(key)] = np.array(
            vals, dtype=object if any(isinstance(v, str) for v in vals) else float
        )
    for i in range(n_p):
        cols[f"pursuer{i}_x0"] = np.array([g.pursuers[i].position[0] for g in games])
        cols[f"pursuer{i}_y0"] = np.array([g.pursuers[i].position[1] for g in games])
    n_o = res.batch.obs_pos.shape[1]
    for k in range(n_o):
        cols[f"obstacle{k}_x"] = res.batch.obs_pos[:, k, 0].copy()
        cols[f"obstacle{k}_y"] = res.batch.obs_pos[:, k, 1].copy()
    ok = res.status == 0
    for name, col in (("pursuer_pursuer", 0), ("pursuer_evader", 1), ("pursuer_obstacle", 2)):
        pair = ok & np.isfinite(res.minima[:, col])  # no such pair (no obstacle): no minimum
        cols[f"min_{name}_m"] = _missing(np.where(pair, res.minima[:, col], np.nan), pair)
        cols[f"min_{name}_t_s"] = _missing(np.where(pair, res.minima_t[:, col], np.nan), pair)
        cols[f"collision_{name}"] = np.isfinite(res.contact_t[:, col])
    pairs = list(itertools.combinations(range(n_p), 2))
    # a diverged game has no valid metrics: missing, instead of garbage
    final_pp = {(i, j): np.linalg.norm(pos[:, i] - pos[:, j], axis=1) for i, j in pairs}
    for (i, j), d in final_pp.items():
        cols[f"final_pp_{i}{j}_m"] = _missing(np.where(ok, d, np.nan), ok)
    tgt = np.asarray(res.group_final)  # the allocation at the end (mesc.allocation)
    final_pe = []
    for i in range(n_p):
        ev = pos[np.arange(len(rows)), n_p + tgt[:, i]]
        final_pe.append(np.linalg.norm(pos[:, i] - ev, axis=1))
        cols[f"final_pe_{i}_m"] = _missing(np.where(ok, final_pe[-1], np.nan), ok)
    dij = res.batch.params[:, ROW.delta_ij]
    dit = res.batch.params[:, ROW.delta_it]
    if pairs:  # pairs of the same group only (with one evader: every pair)
        pp = np.stack([final_pp[p] for p in pairs], axis=1)
        same = np.stack([tgt[:, i] == tgt[:, j] for i, j in pairs], axis=1)
        grouped = ok & same.any(axis=1)  # else no two pursuers chase the same evader
        with np.errstate(invalid="ignore", divide="ignore"):
            err = np.sqrt(
                np.sum(np.where(same, (pp - dij[:, None]) ** 2, 0.0), axis=1) / same.sum(axis=1)
            )
        cols["formation_error_pursuer_pursuer_m"] = _missing(
            np.where(grouped, err, np.nan), grouped
        )
    pe = np.stack(final_pe, axis=1)
    err = np.sqrt(np.mean((pe - dit[:, None]) ** 2, axis=1))
    cols["formation_error_pursuer_evader_m"] = _missing(np.where(ok, err, np.nan), ok)
    cols["collision_free"] = ok & ~np.any(np.isfinite(res.contact_t), axis=1)
    cols["encircled"] = ok & np.isfinite(res.encircle_t)
    # null for a game not encircled (SQL's avg() and Polars' mean() then skip it)
    cols["time_to_encircle_s"] = _missing(
        np.where(cols["encircled"], res.encircle_t, np.nan), cols["encircled"]
    )
    encircle_te = np.asarray(res.encircle_t_evader)
    n_e = encircle_te.shape[1]
    if n_e > 1:  # per evader, by the group chasing it
        for e in range(n_e):
            te = encircle_te[:, e]
            cols[f"encircled_e{e}"] = ok & np.isfinite(te)
            cols[f"time_to_encircle_e{e}_s"] = _missing(
                np.where(cols[f"encircled_e{e}"], te, np.nan), cols[f"encircled_e{e}"]
            )
    cols["success"] = cols["collision_free"] & cols["encircled"]
    cols["diverged"] = ~ok
    # null for a game that did not diverge
    cols["diverged_robot"] = _missing(res.fail_robot, ~ok)
    cols["diverged_t_s"] = _missing(res.fail_time, ~ok)
    cols["diverged_command"] = res.status == 2  # a non-finite command, not the state
    return cols


def run_rows(manifest: dict, lo: int, hi: int, plugins: Sequence[str] = ()) -> bytes:
    """Run table rows ``lo`` to ``hi - 1`` of a sweep; Parquet bytes (what workers return).

    ``plugins``: modules to import first, whose import registers the Python-registered
    plug-ins the sweep names (:func:`mesc.plugins.worker_modules`)."""
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    from .plugins import import_modules

    import_modules(list(plugins))
    spec = SweepSpec.from_manifest(manifest)
    table = pa.table(_row_block(spec, range(lo, min(hi, spec.total))))
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


def run_chunk(manifest: dict, chunk: int) -> bytes:
    """Run chunk ``chunk`` of a sweep and return it as Parquet bytes."""
    size = int(manifest["chunk_size"])
    return run_rows(manifest, chunk * size, (chunk + 1) * size)


def _chunk_path(out: Path, chunk: int) -> Path:
    return out / "chunks" / f"chunk-{chunk:06d}.parquet"


def _done_chunks(out: Path, n_chunks: int) -> set[int]:
    import pyarrow.parquet as pq

    done = set()
    for p in (out / "chunks").glob("chunk-*.parquet"):  # not a loop over every chunk index
        c = int(p.stem.split("-")[1]) if p.stem.split("-")[1].isdigit() else -1
        if 0 <= c < n_chunks and p == _chunk_path(out, c):
            try:
                pq.read_metadata(p)
                done.add(c)
            except Exception:  # a damaged chunk is simply run again
                p.unlink()
    return done


def _chunk_rows(spec: SweepSpec, chunk: int) -> range:
    lo = chunk * spec.chunk_size
    return range(lo, min(lo + spec.chunk_size, spec.total))


def chunks_on_disk(out: str | Path, spec: SweepSpec) -> int | None:
    """Games of ``spec`` whose chunk is complete in ``out`` (``None``: no sweep folder)."""
    import pyarrow.parquet as pq

    out = Path(out)
    if not (out / MANIFEST).exists():
        return None
    games = 0
    for p in (out / "chunks").glob("chunk-*.parquet"):
        try:
            games += pq.read_metadata(p).num_rows
        except Exception:  # a damaged chunk is not kept (a resume runs it again)
            pass
    return games


def _watch_parent(ppid: int, period: float) -> None:
    while True:
        time.sleep(period)
        if os.getppid() != ppid:  # the parent died (even by kill -9): stop at once
            os._exit(1)


def _init_worker(ppid: int, period: float = 0.5) -> None:
    import signal
    import threading

    import numba

    numba.set_num_threads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    threading.Thread(target=_watch_parent, args=(ppid, period), daemon=True).start()


def _flatten(doc: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(doc, dict):
        out: dict[str, Any] = {}
        for k, v in doc.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(doc, list) and any(isinstance(v, dict) for v in doc):
        out = {}
        for i, v in enumerate(doc):
            out.update(_flatten(v, f"{prefix}[{i}]"))
        return out
    return {prefix: doc}


def manifest_differences(old: dict, new: dict) -> list[str]:
    """Fields in which two sweep manifests differ (``count``, ``simulation.duration``, ...)."""
    import tomllib

    diffs = []
    for key in sorted((set(old) | set(new)) - {"provenance"}):
        a, b = old.get(key), new.get(key)
        if key == "scenario_toml" and isinstance(a, str) and isinstance(b, str):
            try:
                fa, fb = _flatten(tomllib.loads(a)), _flatten(tomllib.loads(b))
            except tomllib.TOMLDecodeError:
                diffs.append("scenario")
                continue
            for k in sorted(set(fa) | set(fb)):
                if fa.get(k) != fb.get(k):
                    diffs.append(f"{k} ({fa.get(k)!r} there, {fb.get(k)!r} here)")
        elif a != b:
            diffs.append(f"{key} ({a!r} there, {b!r} here)")
    return diffs


def _noisy(sc: Scenario) -> bool:
    """The scenario draws random numbers while it runs (sensing, actuation or disturbance
    noise, bias, dropout)."""
    s, a, d = sc.sensing, sc.actuation, sc.disturbance
    return (s.position_noise, s.velocity_noise, s.bias, s.dropout, a.torque_noise,
            d.force_noise) != (0.0,) * 6  # fmt: skip


def is_identical(spec: SweepSpec) -> bool:
    """Whether every game of a grid point is the same (the scenario draws nothing)."""
    if spec.ranges or spec.count < 2:
        return False
    if any(key.partition(".")[0] in IMPERFECTIONS for key in spec.grid) or _noisy(spec.scenario):
        return False  # the noise differs from game to game (it is keyed by the game's seed)
    g0 = spec.scenario.realize(game_seed(spec.seed, 0)).replace(seed=0)
    g1 = spec.scenario.realize(game_seed(spec.seed, 1)).replace(seed=0)
    return g0 == g1


def _open_sweep(out: Path, spec: SweepSpec, manifest: dict, resume: bool) -> str:
    """Check ``out`` against ``spec`` (resume) or create it with its manifest; returns
    "new" or "empty" (it was an empty folder) when it was made now, else ""."""
    from ._output import MARKER, check_out, json_restored, json_text, provenance

    empty = out.is_dir() and not out.is_symlink() and not any(out.iterdir())
    if (out.exists() or out.is_symlink()) and not (empty and not resume):
        if not out.is_dir():
            raise OutputError(f"`--out` must be a folder, got the file {str(out)!r}")
        man = out / MANIFEST
        if not man.exists():
            raise OutputError(
                f"`--out` {str(out)!r} exists and is not a sweep folder (no {MANIFEST})"
            )
        if not resume:
            raise OutputError(
                f"`--out` {str(out)!r} holds a sweep; use --resume to continue it or choose a new folder"
            )
        try:
            old = json_restored(json.loads(man.read_text(encoding="utf-8")))
        except (OSError, ValueError) as exc:
            raise OutputError(f"{str(man)!r}: cannot read the sweep manifest ({exc})") from None
        diffs = manifest_differences(old, manifest) if isinstance(old, dict) else ["everything"]
        if diffs:
            raise ParameterError(
                f"`--resume`: {str(out)!r} holds another sweep; its {MANIFEST} differs in "
                + "; ".join(diffs[:5])
                + (f" and {len(diffs) - 5} more" if len(diffs) > 5 else "")
            )
        (out / "chunks").mkdir(exist_ok=True)
        return ""
    if resume:
        raise OutputError(
            f"`--resume`: {str(out)!r} does not exist, so there is nothing to resume "
            "(drop --resume to start the sweep)"
        )
    check_out(out)
    from ._output import _mkdir_tmp

    tmp = _mkdir_tmp(out)
    try:
        (tmp / "chunks").mkdir()
        (tmp / MARKER).write_text("This folder was written by mesc sweep.\n")
        data = {**manifest, "provenance": provenance()}
        write_atomic(tmp / MANIFEST, (json_text(data) + "\n").encode())
        tmp.rename(out)  # (over the user's empty folder, if that was it)
        return "empty" if empty else "new"
    except BaseException as exc:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            raise OutputError(f"`--out` {str(out)!r}: cannot create it ({exc.strerror})") from None
        raise


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    resume: bool = False,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int, float], None] | None = None,
    allow_identical: bool = True,
    block_size: int = 256,
) -> Path:
    """Run a sweep into folder ``out`` (``sweep.json`` + ``chunks/*.parquet``).

    Every argument is checked, and the scheduler reached, before anything is written.

    Parameters
    ----------
    resume : bool
        Continue a sweep whose folder exists (its manifest must match ``spec``; the error
        names the fields that differ).  Without it an existing folder is an error.
    workers : int
        Local worker processes (1: in this process, numba using every core).  Workers
        exit by themselves within a second if this process dies.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:port``): blocks run there.
    progress : callable, optional
        Called as ``progress(games_done, games_total, elapsed_s)`` once all checks have
        passed and after each block of games.
    allow_identical : bool
        Run even if the scenario draws nothing, so that every game of a grid point is the
        same (``False``: a :class:`~mesc.errors.ParameterError`).
    block_size : int
        Games per unit of work (the progress step); chunks are assembled from blocks.
    """
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    from ._output import provenance
    from .plugins import worker_modules

    out = Path(out)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"`workers` must be a positive integer, got {workers!r}")
    if isinstance(block_size, bool) or not isinstance(block_size, int) or block_size < 1:
        raise ParameterError(f"`block_size` must be a positive integer, got {block_size!r}")
    if not allow_identical and is_identical(spec):
        raise ParameterError(
            f"the scenario {spec.scenario.name!r} draws nothing (no [random] section, no "
            "sweep.ranges): all games of a grid point would be identical; add randomness, "
            "use --count 1, or pass --allow-identical"
        )
    if not str(out).strip():
        raise OutputError("`--out` must name a folder, got an empty string")
    manifest = spec.to_manifest()
    # worker processes register the Python-registered plug-ins by importing their modules;
    # one defined in __main__ cannot be, and is refused here rather than run as unknown
    mods = worker_modules(*sweep_plugins(spec)) if scheduler is not None or workers > 1 else []
    client = None if scheduler is None else dask_client(scheduler)
    created = ""
    try:
        created = _open_sweep(out, spec, manifest, resume)
        n_chunks = math.ceil(spec.total / spec.chunk_size)
        for stale in (out / "chunks").glob(".chunk-*.tmp-*"):
            stale.unlink()
        done = _done_chunks(out, n_chunks)
        todo = (c for c in range(n_chunks) if c not in done)  # lazily: n_chunks may be huge
        t0 = time.perf_counter()
        games_done = sum(len(_chunk_rows(spec, c)) for c in done)
        meta = {
            b"mesc_provenance": json.dumps(provenance()).encode(),
            b"mesc_sweep_seed": str(spec.seed).encode(),
        }
        pending: dict[int, int] = {}  # blocks still to come, per chunk under way
        parts: dict[int, list[tuple[int, bytes]]] = {}

        def blocks() -> Iterator[tuple[int, int, int]]:  # (chunk, lo, hi), lazily
            for c in todo:
                rows = _chunk_rows(spec, c)
                starts = range(rows.start, rows.stop, block_size)
                pending[c], parts[c] = len(starts), []
                for lo in starts:
                    yield c, lo, min(lo + block_size, rows.stop)

        if progress:
            progress(games_done, spec.total, 0.0)

        def finished(block: tuple[int, int, int], data: bytes) -> None:
            nonlocal games_done
            c, lo, hi = block
            parts[c].append((lo, data))
            pending[c] -= 1
            if pending[c] == 0:
                tables = [pq.read_table(io.BytesIO(d)) for _, d in sorted(parts.pop(c))]
                table = pa.concat_tables(tables)
                table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})
                buf = io.BytesIO()
                pq.write_table(table, buf)
                write_atomic(_chunk_path(out, c), buf.getvalue())
            games_done += hi - lo
            if progress:
                progress(games_done, spec.total, time.perf_counter() - t0)

        if client is not None:
            _run_dask(client, manifest, blocks(), finished, mods)
        elif workers > 1:
            _run_pool(manifest, blocks(), workers, finished, mods)
        else:
            for c, lo, hi in blocks():
                finished((c, lo, hi), run_rows(manifest, lo, hi))
    except Exception:
        # an error before the first chunk (a game that cannot be drawn, a blow-up of the
        # engine): the folder made now holds nothing to resume, so it goes (an interrupt
        # keeps it, and says so)
        if created and not any((out / "chunks").glob("chunk-*")):
            _remove_sweep_folder(out, keep=created == "empty")
        raise
    finally:
        if client is not None:
            client.close()
    return out


def dask_client(scheduler: str) -> Any:
    """A client of the Dask scheduler at ``scheduler`` (``tcp://host:port``), not made the
    process-wide default; an error naming the address when it is not one or is not there."""
    try:
        from distributed import Client
    except ImportError:
        raise MescError(
            "`--scheduler` needs the optional Dask extra: pip install 'mesc[dask]'"
        ) from None
    try:
        # a bad address fails here (a Client that failed on it hangs 20 s when collected)
        from distributed.comm import parse_address
        from distributed.comm.registry import get_backend

        get_backend(parse_address(scheduler)[0])
    except (ValueError, TypeError) as exc:
        raise MescError(f"`--scheduler`: not a Dask scheduler address: {exc}") from None
    try:
        return Client(scheduler, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise MescError(
            f"`--scheduler`: cannot reach the Dask scheduler at {scheduler!r} ({exc})"
        ) from None


def _remove_sweep_folder(out: Path, keep: bool) -> None:
    """Remove a sweep folder this run made, which holds only its manifest and marker
    (``keep``: the folder itself stays, empty as the user made it)."""
    from ._output import MARKER

    for name in (MANIFEST, MARKER):
        (out / name).unlink(missing_ok=True)
    for stale in (out / "chunks").glob(".chunk-*"):
        stale.unlink(missing_ok=True)
    try:
        (out / "chunks").rmdir()
        if not keep:
            out.rmdir()
    except OSError:
        pass  # something else is there now: leave it


def _run_dask(
    client: Any, manifest: dict, blocks: Iterator, finished: Callable, mods: list[str]
) -> None:
    """Run ``blocks`` on a Dask cluster, a bounded number of them in flight."""
    from distributed import as_completed

    window = max(8, 4 * sum(client.nthreads().values()))
    todo = iter(blocks)
    futures: dict[Any, tuple[int, int, int]] = {}

    def submit() -> Any:
        block = next(todo, None)
        if block is None:
            return None
        fut = client.submit(run_rows, manifest, block[1], block[2], mods, pure=False)
        futures[fut] = block
        return fut

    with client.as_current():  # the client is not made the process-wide default
        ac = as_completed([f for f in (submit() for _ in range(window)) if f is not None])
        for fut in ac:
            finished(futures.pop(fut), fut.result())
            nxt = submit()
            if nxt is not None:
                ac.add(nxt)


def _run_pool(
    manifest: dict, blocks: Iterator, workers: int, finished: Callable, mods: list[str]
) -> None:
    """Run ``blocks`` in local worker processes, a bounded number in flight; on any
    exception (Ctrl-C, SIGTERM, a failed block) stop the workers at once."""
    import multiprocessing as mp
    import signal
    import threading
    from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait

    from ._output import critical

    ctx = mp.get_context("spawn")
    others = {p.pid for p in mp.active_children()}  # the caller's own, left alone
    pool = ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_init_worker, initargs=(os.getpid(),)
    )
    todo = iter(blocks)
    running: dict[Future, tuple[int, int, int]] = {}

    def fill(n: int) -> None:
        # a submit may start a worker process: a signal is not let in while one starts
        # (the CLI's handler waits until the section ends), else the worker is left
        # half-started, unknown to the clean-up below, and prints the parent's broken
        # pipe ("EOFError: Ran out of input") as a traceback on the shared stderr
        with critical():
            for block in itertools.islice(todo, n):
                running[pool.submit(run_rows, manifest, block[1], block[2], mods)] = block

    main = threading.current_thread() is threading.main_thread()
    try:
        # the workers start while SIGINT is blocked, and a process keeps its signal mask
        # across exec: Ctrl-C (sent to the whole process group) is the parent's to handle,
        # even before a worker has started (from its start on it ignores SIGINT,
        # _init_worker, which also drops one pending).  In the parent a Ctrl-C in that
        # window stays pending and is delivered when the mask is restored: not lost, as
        # it was when SIGINT was ignored here (where there are no signal masks, it still is)
        masks = main and hasattr(signal, "pthread_sigmask")
        old_mask: set = set()
        old_handler: Any = None
        if masks:
            old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        elif main:
            old_handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            fill(2 * workers)
        finally:
            if masks:
                signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
            elif main:
                signal.signal(signal.SIGINT, old_handler)
        while running:
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: running[f]):
                finished(running.pop(fut), fut.result())
            fill(2 * workers - len(running))
    except BaseException:
        # every worker, also one a signal caught between its start and its registration
        # in the pool (it would be waited for at exit, for ever)
        procs = [p for p in mp.active_children() if p.pid not in others]
        for proc in procs:
            proc.terminate()
        # the pool's manager thread closes its wake-up pipe once it sees the workers gone,
        # and concurrent.futures' exit handler writes to that pipe: CPython 3.11 races the
        # two ("OSError: [Errno 9] Bad file descriptor" at exit), so the thread is let end
        # first (taken before the shutdown, which forgets it)
        manager = getattr(pool, "_executor_manager_thread", None)  # private: best effort
        results = getattr(pool, "_result_queue", None)
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.join(5)
        writer = getattr(results, "_writer", None)  # private too: best effort
        if writer is not None:
            # a worker killed between the header and the body of a result (over 16 KiB:
            # two writes) leaves the manager thread reading for ever, as this process
            # holds the pipe's write end too: closed, the read ends (EOFError, handled)
            writer.close()
        if manager is not None:
            manager.join(5)
        raise
    pool.shutdown(wait=True)


def load_results(out: str | Path):
    """The whole table of a sweep folder as a :class:`pandas.DataFrame`, ordered by row.

    Parameters
    ----------
    out : str or Path
        The sweep folder.

    Returns
    -------
    pandas.DataFrame
        A row per game.  A missing value (a Parquet null: what did not happen, see
        ``docs/montecarlo.md``) is NaN, as in chunks written before nulls were (which also
        gave ``diverged_robot = -1`` to a game that did not diverge: NaN here too).

    Raises
    ------
    MescError
        No chunk, or a damaged one.
    """
    import pandas as pd

    out = Path(out)
    files = sorted((out / "chunks").glob("chunk-*.parquet"))
    if not files:
        raise MescError(f"{out}: no sweep results (no chunks/chunk-*.parquet)")
    tables = []
    for f in files:
        try:
            tables.append(pd.read_parquet(f))
        except Exception as exc:  # pyarrow's errors of a damaged file have no common base
            raise MescError(
                f"{str(f)!r}: cannot read this chunk ({type(exc).__name__}: {exc}); "
                "`mesc sweep ... --resume` runs a damaged chunk again"
            ) from None
    df = pd.concat(tables, ignore_index=True)
    if "diverged_robot" in df and "diverged" in df:  # old chunks: -1, not null
        df["diverged_robot"] = df["diverged_robot"].where(df["diverged"].astype(bool))
    return df.sort_values("row").reset_index(drop=True)


def load_sweep_file(
    path: str | Path, *, settings: dict[str, Any] | None = None, **options: Any
) -> SweepSpec:
    """A :class:`SweepSpec` from a scenario file, its ``[sweep]`` table giving grid/ranges.

    ``settings`` change fields of the scenario (as ``--set``, see
    :func:`mesc.scenario_file.with_settings`); ``options`` are the other
    :class:`SweepSpec` fields (``count``, ``seed``, ...).
    """
    import tomllib

    from .scenario_file import load_scenario, read_text, refuse_tune_table, with_settings

    refuse_tune_table(path, "mesc sweep")
    sc = load_scenario(path)
    if settings:
        sc = with_settings(sc, settings)
    p = Path(path)
    table = None
    if p.exists():
        table = tomllib.loads(read_text(p)).get("sweep")
    grid, ranges = parse_sweep_table(table, str(path))
    varied = {
        column_name(k): (name, k) for name, t in (("grid", grid), ("ranges", ranges)) for k in t
    }
    for key in settings or {}:
        if column_name(key) in varied:
            name, k = varied[column_name(key)]
            raise ScenarioError(
                f"{path}: `--set {key}` sets a parameter that `sweep.{name}.{k}` varies "
                "(the sweep would not use it); drop one of them"
            )
    try:
        return SweepSpec(sc, grid=grid, ranges=ranges, **options)
    except (ParameterError, ScenarioError) as exc:
        text = str(exc)
        raise ScenarioError(text if text.startswith(f"{path}:") else f"{path}: {text}") from None


def parse_sweep_table(table: Any, source: str) -> tuple[dict, dict]:
    """Validate a scenario file's ``[sweep]`` table: ``grid`` and ``ranges`` of parameters."""
    if table is None:
        return {}, {}
    if not isinstance(table, dict) or set(table) - {"grid", "ranges"}:
        raise ScenarioError(
            f"{source}: `sweep` must be a table with `grid` and/or `ranges`, got {table!r}"
        )
    grid = table.get("grid", {})
    ranges = table.get("ranges", {})
    for name, t in (("grid", grid), ("ranges", ranges)):
        if not isinstance(t, dict):
            raise ScenarioError(
                f"{source}: `sweep.{name}` must be a table of parameter = values, got {t!r}"
            )
    return dict(grid), dict(ranges)
