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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import MescError, ParameterError, ScenarioError
from .params import ROW
from .scenario_file import dumps, loads
from .world import Batch, Scenario

#: Parameters a sweep may vary: the packed, per-game ones.
VARIABLE_SECTIONS = ("robot", "controller")
MANIFEST = "sweep.json"


def game_seed(seed: int, index: int) -> int:
    """Seed of game ``index`` of a sweep with seed ``seed`` (a 32-bit integer)."""
    return int(
        np.random.SeedSequence([int(seed), int(index)]).generate_state(1, dtype=np.uint32)[0]
    )


def apply_setting(sc: Scenario, key: str, value: Any) -> Scenario:
    """``sc`` with one parameter changed, ``key`` like ``"controller.k_at"`` or ``"robot.speed_limit"``."""
    from dataclasses import fields

    from .controllers import get_controller
    from .scenario_file import _AP, _ESC

    section, _, name = key.partition(".")
    if section not in VARIABLE_SECTIONS or not name:
        raise ParameterError(
            f"`{key}` cannot be varied; expected robot.<field> or controller.<field>"
        )
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(f"`{key}` must be a number, got {value!r}")
    try:
        if section == "robot":
            if name not in sc.robot.to_dict():
                raise ParameterError(
                    f"`{key}` is not a robot parameter; expected one of {', '.join(sc.robot.to_dict())}"
                )
            return sc.replace(robot=sc.robot.replace(**{name: float(value)}))
        if name in _AP:
            return sc.replace(autopilot=sc.autopilot.replace(**{name: float(value)}))
        own = {f.name for f in fields(sc.controller.options)}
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
    """``["controller.k_at=0.0005", ...]`` -> ``{"controller.k_at": 0.0005}``."""
    out: dict[str, Any] = {}
    for item in pairs:
        key, eq, raw = item.partition("=")
        if not eq or not key:
            raise ParameterError(f"`--set` must be KEY=VALUE, got {item!r}")
        try:
            value: Any = float(raw)
        except ValueError:
            value = raw
        out[key.strip()] = value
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
        for key, values in self.grid.items():
            if not isinstance(values, list) or not values:
                raise ParameterError(f"`sweep.grid.{key}` must be a non-empty list, got {values!r}")
            apply_setting(self.scenario, key, values[0])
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
            apply_setting(self.scenario, key, float(bounds[0]))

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


def _row_block(spec: SweepSpec, rows: range) -> dict[str, np.ndarray]:
    """Simulate a block of rows; return the table columns (one entry per game)."""
    from .engine import simulate

    games, values = zip(*(spec.game(r) for r in rows), strict=True)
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
        cols[key] = np.array(vals, dtype=object if any(isinstance(v, str) for v in vals) else float)
    for i in range(n_p):
        cols[f"pursuer{i}_x0"] = np.array([g.pursuers[i].position[0] for g in games])
        cols[f"pursuer{i}_y0"] = np.array([g.pursuers[i].position[1] for g in games])
    n_o = res.batch.obs_pos.shape[1]
    for k in range(n_o):
        cols[f"obstacle{k}_x"] = res.batch.obs_pos[:, k, 0].copy()
        cols[f"obstacle{k}_y"] = res.batch.obs_pos[:, k, 1].copy()
    ok = res.status == 0
    for name, col in (("pursuer_pursuer", 0), ("pursuer_evader", 1), ("pursuer_obstacle", 2)):
        cols[f"min_{name}_m"] = np.where(
            np.isfinite(res.minima[:, col]), res.minima[:, col], np.nan
        )
        cols[f"min_{name}_t_s"] = res.minima_t[:, col].copy()
        cols[f"collision_{name}"] = np.isfinite(res.contact_t[:, col])
    pairs = list(itertools.combinations(range(n_p), 2))
    for i, j in pairs:
        cols[f"final_pp_{i}{j}_m"] = np.linalg.norm(pos[:, i] - pos[:, j], axis=1)
    tgt = res.group_final  # the allocation at the end (mesc.allocation)
    for i in range(n_p):
        ev = pos[np.arange(len(rows)), n_p + tgt[:, i]]
        cols[f"final_pe_{i}_m"] = np.linalg.norm(pos[:, i] - ev, axis=1)
    dij = res.batch.params[:, ROW.delta_ij]
    dit = res.batch.params[:, ROW.delta_it]
    if pairs:  # pairs of the same group only (with one evader: every pair)
        pp = np.stack([cols[f"final_pp_{i}{j}_m"] for i, j in pairs], axis=1)
        same = np.stack([tgt[:, i] == tgt[:, j] for i, j in pairs], axis=1)
        with np.errstate(invalid="ignore"):
            cols["formation_error_pursuer_pursuer_m"] = np.sqrt(
                np.sum(np.where(same, (pp - dij[:, None]) ** 2, 0.0), axis=1) / same.sum(axis=1)
            )
    pe = np.stack([cols[f"final_pe_{i}_m"] for i in range(n_p)], axis=1)
    cols["formation_error_pursuer_evader_m"] = np.sqrt(np.mean((pe - dit[:, None]) ** 2, axis=1))
    cols["collision_free"] = ok & ~np.any(np.isfinite(res.contact_t), axis=1)
    cols["encircled"] = ok & np.isfinite(res.encircle_t)
    cols["time_to_encircle_s"] = np.where(ok, res.encircle_t, np.nan)
    n_e = res.encircle_t_evader.shape[1]
    if n_e > 1:  # per evader, by the group chasing it
        for e in range(n_e):
            te = res.encircle_t_evader[:, e]
            cols[f"encircled_e{e}"] = ok & np.isfinite(te)
            cols[f"time_to_encircle_e{e}_s"] = np.where(ok, te, np.nan)
    cols["success"] = cols["collision_free"] & cols["encircled"]
    cols["diverged"] = ~ok
    cols["diverged_robot"] = res.fail_robot.copy()
    cols["diverged_t_s"] = res.fail_time.copy()
    # a diverged game has no valid metrics: blank them instead of writing garbage
    for key in list(cols):
        if key.startswith(("min_", "final_", "formation_")):
            cols[key] = np.where(ok, cols[key], np.nan)
    return cols


def run_chunk(manifest: dict, chunk: int) -> bytes:
    """Run chunk ``chunk`` of a sweep and return it as Parquet bytes (for workers)."""
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    spec = SweepSpec.from_manifest(manifest)
    lo = chunk * spec.chunk_size
    rows = range(lo, min(lo + spec.chunk_size, spec.total))
    table = pa.table(_row_block(spec, rows))
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


def _chunk_path(out: Path, chunk: int) -> Path:
    return out / "chunks" / f"chunk-{chunk:06d}.parquet"


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _done_chunks(out: Path, n_chunks: int) -> set[int]:
    import pyarrow.parquet as pq

    done = set()
    for c in range(n_chunks):
        p = _chunk_path(out, c)
        if p.exists():
            try:
                pq.read_metadata(p)
                done.add(c)
            except Exception:  # a damaged chunk is simply run again
                p.unlink()
    return done


def _init_worker() -> None:
    import numba

    numba.set_num_threads(1)


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    resume: bool = False,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> Path:
    """Run a sweep into folder ``out`` (``sweep.json`` + ``chunks/*.parquet``).

    Parameters
    ----------
    resume : bool
        Continue a sweep whose folder exists (its manifest must match ``spec``).
    workers : int
        Local worker processes (1: in this process, numba using every core).
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:port``): chunks run there.
    progress : callable, optional
        Called as ``progress(games_done, games_total, elapsed_s)`` after each chunk.
    """
    out = Path(out)
    manifest = spec.to_manifest()
    n_chunks = math.ceil(spec.total / spec.chunk_size)
    if out.exists():
        man = out / MANIFEST
        if not resume:
            raise ParameterError(
                f"`--out` {str(out)!r} exists; use --resume to continue it or choose a new folder"
            )
        if not man.exists():
            raise ParameterError(f"`--out` {str(out)!r} is not a sweep folder (no {MANIFEST})")
        if json.loads(man.read_text()) != manifest:
            raise ParameterError(
                f"`--resume`: {str(out)!r} holds another sweep (its {MANIFEST} differs from this one)"
            )
    else:
        (out / "chunks").mkdir(parents=True)
        _write_atomic(out / MANIFEST, (json.dumps(manifest, indent=1) + "\n").encode())
    for stale in (out / "chunks").glob(".chunk-*.tmp-*"):
        stale.unlink()
    done = _done_chunks(out, n_chunks)
    todo = [c for c in range(n_chunks) if c not in done]
    t0 = time.perf_counter()
    games_done = sum(min(spec.chunk_size, spec.total - c * spec.chunk_size) for c in done)

    def finished(c: int, data: bytes) -> None:
        nonlocal games_done
        _write_atomic(_chunk_path(out, c), data)
        games_done += min(spec.chunk_size, spec.total - c * spec.chunk_size)
        if progress:
            progress(games_done, spec.total, time.perf_counter() - t0)

    if scheduler is not None:
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise MescError(
                "`--scheduler` needs the optional Dask extra: pip install 'mesc[dask]'"
            ) from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise MescError(f"cannot reach the Dask scheduler at {scheduler!r} ({exc})") from None
        try:
            futures = {client.submit(run_chunk, manifest, c, pure=False): c for c in todo}
            for fut in as_completed(futures):
                finished(futures[fut], fut.result())
        finally:
            client.close()
    elif workers > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(
            workers, mp_context=mp.get_context("spawn"), initializer=_init_worker
        ) as pool:
            futs = {pool.submit(run_chunk, manifest, c): c for c in todo}
            for fut in as_completed(futs):
                finished(futs[fut], fut.result())
    else:
        for c in todo:
            finished(c, run_chunk(manifest, c))
    return out


def load_results(out: str | Path):
    """The whole table of a sweep folder as a :class:`pandas.DataFrame`, ordered by row."""
    import pandas as pd

    out = Path(out)
    files = sorted((out / "chunks").glob("chunk-*.parquet"))
    if not files:
        raise MescError(f"{out}: no sweep results (no chunks/chunk-*.parquet)")
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    return df.sort_values("row").reset_index(drop=True)


def load_sweep_file(path: str | Path, **options) -> SweepSpec:
    """A :class:`SweepSpec` from a scenario file, its ``[sweep]`` table giving grid/ranges.

    ``options`` are the other :class:`SweepSpec` fields (``count``, ``seed``, ...).
    """
    import tomllib

    from .scenario_file import load_scenario

    sc = load_scenario(path)
    p = Path(path)
    table = None
    if p.exists():
        table = tomllib.loads(p.read_text(encoding="utf-8")).get("sweep")
    grid, ranges = parse_sweep_table(table, str(path))
    try:
        return SweepSpec(sc, grid=grid, ranges=ranges, **options)
    except ParameterError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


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
