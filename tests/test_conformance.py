"""mesc's files and interfaces as the field's own readers and checkers see them (issue #35).

* ``trajectory.nc``: the CF rules read off the file directly, ``cf_xarray``, and the CF
  checker ``cfchecks`` where it is installed (it needs the udunits2 system library);
* the sweeps' Parquet chunks: nulls for what did not happen, as DuckDB and Polars read them;
  chunks written before (NaN) still read by ``load_results``, ``summarize``, ``--resume``;
* PettingZoo's ``env`` / ``parallel_env`` / ``raw_env`` and its ``max_cycles_test``,
  ``api_test``, ``render_test``;
* Gymnasium: ``make`` in a fresh interpreter, the vector env's ``_key`` info masks;
* the SB3 adapter of ``examples/train_evader.py`` seeds its games (needs stable-baselines3).
"""

from __future__ import annotations

import ctypes.util
import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mesc
from mesc import cli

DATA = Path(__file__).with_name("data")
#: The CF tables cfchecks reads (it downloads them, and this machine has no network): an
#: excerpt of the standard name table (the entries mesc uses, verbatim) and empty area type
#: and region tables (mesc uses neither).
CF_TABLES = DATA / "cf"
#: A trajectory written by the code before the CF layout (commit 613c55e): names in the
#: ``robot`` coordinate, time in "s" (C1, 1 s, every 20th sample).
OLD_TRAJECTORY = DATA / "trajectory_613c55e.nc"
NAMES = ["pursuer 0", "pursuer 1", "pursuer 2", "evader 0"]


@pytest.fixture(scope="module")
def c1_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cf") / "c1"
    argv = ["run", "C1", "--set", "simulation.duration=2", "--out", str(out), "--quiet"]
    assert cli.main(argv) == 0
    return out / "trajectory.nc"


# ----------------------------------------------------------------------------- CF


def _attrs(var) -> dict:
    return {k: var.attrs[k] for k in var.attrs}


def test_trajectory_file_follows_the_cf_rules(c1_run):
    """Read with h5netcdf's netCDF4-style API: what is in the file, nothing decoded."""
    import h5netcdf.legacyapi as nc

    with nc.Dataset(c1_run, "r") as f:
        assert f.Conventions == "CF-1.10"
        variables = dict(f.variables)
        # coordinate variables (named as their dimension): numeric, strictly increasing,
        # no missing values
        coords = [v for k, v in variables.items() if v.dimensions == (k,)]
        assert {v.name for v in coords} == {"time", "robot", "obstacle"}
        for v in coords:
            values = v[:]
            assert values.dtype.kind in "fiu", v.name
            assert np.all(np.diff(values) > 0), v.name
            assert "_FillValue" not in v.ncattrs() and "missing_value" not in v.ncattrs()
        time = variables["time"]
        assert (time.standard_name, time.axis) == ("time", "T")
        assert time.units == mesc.trajectory.TIME_UNITS and " since " in time.units
        assert time[0] == 0.0 and np.isclose(time[-1], 2.0, rtol=0, atol=1e-12)
        assert list(variables["robot"][:]) == [0, 1, 2, 3]
        # the names: an auxiliary coordinate of CF's text type (chars, length last)
        name = variables["robot_name"]
        assert name.standard_name == "platform_name"
        assert name.dimensions[0] == "robot" and name.dtype.kind == "S"
        chars = np.asarray(name[:])
        assert [b"".join(row).decode().rstrip("\x00") for row in chars] == NAMES
        # every variable: a long_name, units where it has a unit (every number here)
        for key, v in variables.items():
            assert v.getncattr("long_name"), key
            if v.dtype.kind in "fiu":
                assert "units" in v.ncattrs(), key
        # the robot variables name their auxiliary coordinates; x and y are axes X and Y
        assert (variables["x"].axis, variables["y"].axis) == ("X", "Y")
        for key, v in variables.items():
            if v.dimensions == ("time", "robot") and key not in ("x", "y"):
                assert set(v.coordinates.split()) == {"x", "y", "robot_name", "role"}, key
        assert variables["role"].long_name.startswith("role")
        assert variables["obstacle"].units == "1" and variables["obstacle"].long_name


def test_cf_xarray_finds_axes_coordinates_and_standard_names(c1_run):
    import cf_xarray  # noqa: F401  (the .cf accessor)
    import xarray as xr

    with xr.open_dataset(c1_run) as ds:
        assert ds.cf["T"].name == "time"
        assert ds.cf.axes == {"T": ["time"], "X": ["x"], "Y": ["y"]}
        assert ds.cf.standard_names == {"time": ["time"], "platform_name": ["robot_name"]}
        assert list(ds.cf["platform_name"].values) == NAMES
        assert ds.cf["X"].dims == ("time", "robot")
        # elapsed time, from the decoded dates
        elapsed = (ds.cf["T"] - ds.cf["T"][0]) / np.timedelta64(1, "s")
        np.testing.assert_allclose(elapsed[[0, -1]], [0.0, 2.0], rtol=0, atol=1e-9)
    # mesc's own view (names as the robot coordinate) keeps the same CF attributes
    ds = mesc.load_trajectory(c1_run)
    assert ds.cf.axes == {"T": ["time"], "X": ["x"], "Y": ["y"]}
    assert ds.cf.standard_names == {"time": ["time"], "platform_name": ["robot"]}
    assert list(ds["robot"].values) == NAMES and ds["time"].dtype == np.float64


def _cfchecks(path: Path, tmp_path: Path) -> dict[str, list[str]]:
    """The fatal errors, errors and warnings (``"variable: message"``) that ``cfchecks
    PATH`` gives (its default: the newest CF version it knows), with the local tables."""
    from cfchecker.cfchecks import CFChecker

    checker = CFChecker(
        cfStandardNamesXML=str(CF_TABLES / "cf-standard-name-table.xml"),
        cfAreaTypesXML=str(CF_TABLES / "area-type-table.xml"),
        cfRegionNamesXML=str(CF_TABLES / "standardized-region-list.xml"),
        cacheDir=str(tmp_path),
        silent=True,
    )
    results = checker.checker(str(path))
    found: dict[str, list[str]] = {"ERROR": [], "WARN": [], "FATAL": []}
    for where, res in [("global", results["global"]), *results["variables"].items()]:
        for cat in found:
            found[cat] += [f"{where}: {m}" for m in res[cat]]
    return found


def _needs_cfchecks() -> None:
    # the library first: cfchecker's units package loads it when imported
    if ctypes.util.find_library("udunits2") is None:
        pytest.skip(
            "cfchecks needs the udunits2 system library: apt-get install libudunits2-0 "
            "(README, development)"
        )
    pytest.importorskip(
        "cfchecker.cfchecks",
        reason="cfchecks not installed: pip install -e '.[dev]' (see the README)",
    )


def test_cfchecks_finds_no_error_but_the_version_it_does_not_know(c1_run, tmp_path):
    """cfchecker 4.1 knows CF up to 1.8: of a CF-1.10 file it reports that, and nothing else;
    the same file declared CF-1.8 has no error and no warning."""
    _needs_cfchecks()
    found = _cfchecks(c1_run, tmp_path)
    assert found["FATAL"] == [] and found["WARN"] == []
    assert found["ERROR"] == [
        "global: (2.6.1): This netCDF file does not appear to contain CF Convention data."
    ]
    import netCDF4

    as18 = tmp_path / "cf18.nc"
    shutil.copy(c1_run, as18)
    with netCDF4.Dataset(as18, "a") as f:
        f.Conventions = "CF-1.8"
    assert _cfchecks(as18, tmp_path) == {"ERROR": [], "WARN": [], "FATAL": []}


def test_cfchecks_rejects_the_layout_before(tmp_path):
    """The check can fail: the file of the earlier layout (a string coordinate variable,
    names without long_name) crashes cfchecks 4.1, as the issue reported, or fails it."""
    _needs_cfchecks()
    old = tmp_path / "old.nc"
    shutil.copy(OLD_TRAJECTORY, old)
    try:
        found = _cfchecks(old, tmp_path)
    except TypeError:  # numpy.diff of the names, in its monotonicity check
        return
    assert found["ERROR"]


def _game():
    sc = mesc.shipped("C1")
    return sc.replace(simulation=sc.simulation.replace(duration=1.0, record_every=20))


def test_old_trajectory_files_read_and_replay_as_new_ones(tmp_path):
    """A file of the earlier layout and one of the CF layout, of the same game, give the same
    dataset through load_trajectory and the same replay page data."""
    import xarray as xr

    from mesc.replay import replay_data
    from mesc.trajectory import save_dataset, to_dataset

    sc = _game()
    res = mesc.simulate(sc)
    ds = to_dataset(res, 0, sc, mesc.game_metrics(res))
    save_dataset(ds, tmp_path / "new.nc")
    new = mesc.load_trajectory(tmp_path / "new.nc")
    old = mesc.load_trajectory(OLD_TRAJECTORY)
    # the CF file reads back as the dataset it was written from (global attributes aside)
    xr.testing.assert_identical(new.drop_attrs(deep=False), ds.drop_attrs(deep=False))
    assert new.attrs["Conventions"] == "CF-1.10"
    for key in ("time", "robot", "role", "x", "y", "theta", "target", "obstacle_x"):
        np.testing.assert_array_equal(old[key].values, new[key].values, err_msg=key)
    assert old["time"].attrs["units"] == "s"  # an old file keeps its own attributes
    assert replay_data(old) == replay_data(new)
    assert replay_data(new)["names"] == NAMES


def test_mesc_replay_reads_an_old_file(tmp_path):
    run = tmp_path / "old_run"
    run.mkdir()
    shutil.copy(OLD_TRAJECTORY, run / "trajectory.nc")
    assert cli.main(["replay", str(run), "--out", str(tmp_path / "r.html")]) == 0
    assert (
        '"names":["pursuer 0","pursuer 1","pursuer 2","evader 0"]'
        in (tmp_path / "r.html").read_text()
    )


# ------------------------------------------------------------------------ Parquet


def _sweep_spec():
    from mesc.sweep import SweepSpec

    # the random game cut at 150 s: about half the games end encircled (median 152 s)
    sc = mesc.shipped("PEG_random")
    sc = sc.replace(simulation=sc.simulation.replace(duration=150.0))
    return SweepSpec(sc, count=12, seed=0, chunk_size=6)


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    from mesc.sweep import run_sweep

    return run_sweep(_sweep_spec(), tmp_path_factory.mktemp("nulls") / "s")


def _encircle_times(sweep_dir) -> tuple[np.ndarray, np.ndarray]:
    """(encircled, time to encircle) per game, from pyarrow's read of the chunks."""
    import pyarrow.parquet as pq

    t = pq.read_table(sweep_dir / "chunks").sort_by("row")
    return (
        t.column("encircled").to_numpy(),
        t.column("time_to_encircle_s").to_numpy(zero_copy_only=False),
    )


def test_duckdb_mean_time_to_encircle_is_the_mean_over_encircled_games(sweep_dir):
    import duckdb

    encircled, t = _encircle_times(sweep_dir)
    assert 0 < encircled.sum() < encircled.size  # some games encircled, some not
    glob = str(sweep_dir / "chunks" / "*.parquet")
    con = duckdb.connect()
    mean, n, nulls, nans = con.execute(
        "SELECT avg(time_to_encircle_s), count(time_to_encircle_s), "
        "count(*) FILTER (WHERE time_to_encircle_s IS NULL), "
        "count(*) FILTER (WHERE isnan(time_to_encircle_s)) "
        f"FROM '{glob}'"
    ).fetchone()
    (over_encircled,) = con.execute(
        f"SELECT avg(time_to_encircle_s) FROM '{glob}' WHERE encircled"
    ).fetchone()
    assert mean == over_encircled and np.isfinite(mean)
    assert n == encircled.sum() and nulls == (~encircled).sum() and nans == 0
    # the same mean as numpy's over the encircled games (summation order: rounding only)
    assert mean == pytest.approx(float(np.mean(t[encircled])), rel=1e-14)
    assert np.all(np.isfinite(t[encircled]))
    # no game diverged: its robot and time are nulls, not -1 and NaN
    nulls_robot, nulls_t = con.execute(
        "SELECT count(*) FILTER (WHERE diverged_robot IS NULL), "
        f"count(*) FILTER (WHERE diverged_t_s IS NULL) FROM '{glob}' WHERE NOT diverged"
    ).fetchone()
    assert nulls_robot == nulls_t == encircled.size


def test_polars_drops_the_nulls(sweep_dir):
    import polars as pl

    encircled, t = _encircle_times(sweep_dir)
    df = pl.read_parquet(sweep_dir / "chunks" / "*.parquet")
    col = df["time_to_encircle_s"]
    assert col.null_count() == (~encircled).sum() and col.is_nan().sum() == 0
    assert col.drop_nulls().mean() == pytest.approx(float(np.mean(t[encircled])), rel=1e-14)
    assert df["diverged_t_s"].null_count() == df.height  # no game diverged
    # a pair that does not exist (no pursuer-obstacle pair without obstacles) has no
    # minimum: here every game has obstacles, so every minimum is there
    assert df["min_pursuer_obstacle_m"].null_count() == 0


def _as_old_chunk(path: Path) -> None:
    """Rewrite a chunk as mesc wrote them before nulls: NaN, and -1 for diverged_robot."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    t = pq.read_table(path)
    cols = []
    for name, col in zip(t.column_names, t.columns, strict=True):
        if col.null_count:
            fill = -1 if name == "diverged_robot" else float("nan")
            col = pc.fill_null(col, pa.scalar(fill, col.type))
        cols.append(col)
    old = pa.table(cols, names=t.column_names).replace_schema_metadata(t.schema.metadata)
    assert sum(c.null_count for c in old.columns) == 0
    pq.write_table(old, path)


def test_resume_and_summarize_read_chunks_written_before_nulls(sweep_dir, tmp_path):
    from mesc.summary import summarize
    from mesc.sweep import load_results, run_sweep

    old = tmp_path / "old"
    shutil.copytree(sweep_dir, old)
    first, second = sorted((old / "chunks").glob("chunk-*.parquet"))
    for chunk in (first, second):
        _as_old_chunk(chunk)
    assert load_results(old).equals(load_results(sweep_dir))
    # an old chunk and one that --resume writes now, side by side
    second.unlink()
    run_sweep(_sweep_spec(), old, resume=True)
    mixed = load_results(old)
    assert mixed.equals(load_results(sweep_dir))
    assert mixed["diverged_robot"].isna().all()  # -1 of the old chunk read as missing
    s_old, text_old = summarize(old, write=False)
    s_new, text_new = summarize(sweep_dir, write=False)
    assert json.dumps(s_old) == json.dumps(s_new) and text_old == text_new
    assert s_new[0]["time_to_encircle_s"]["n"] == int(_encircle_times(sweep_dir)[0].sum())


# --------------------------------------------------------------------- PettingZoo


def test_pettingzoo_trio_and_its_tests():
    from pettingzoo import AECEnv
    from pettingzoo.test import api_test, max_cycles_test, render_test
    from pettingzoo.utils.wrappers import OrderEnforcingWrapper

    import mesc.envs as me

    max_cycles_test(me)
    api_test(me.env(frame_skip=20), num_cycles=200)
    render_test(lambda render_mode=None: me.env(frame_skip=20, render_mode=render_mode))
    raw = me.raw_env(frame_skip=20)
    assert isinstance(raw, AECEnv) and not isinstance(raw, OrderEnforcingWrapper)
    assert isinstance(me.env(), OrderEnforcingWrapper)
    assert raw.possible_agents == me.parallel_env().possible_agents
    wrapped = me.env(frame_skip=20)
    with pytest.raises(AssertionError, match="reset"):  # the wrapper's order check
        wrapped.step(np.zeros(2, dtype=np.float32))


# ---------------------------------------------------------------------- Gymnasium


def test_gymnasium_make_in_a_fresh_interpreter():
    """Gymnasium (>= 1.0: no plug-in entry points) imports the module named before the
    id: no ``import mesc.envs`` in the user's code."""
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'mesc.envs' not in sys.modules\n"
        "env = gym.make('mesc.envs:mesc/Pursuit-v0')\n"
        "obs, info = env.reset(seed=3)\n"
        "assert obs.shape == env.observation_space.shape\n"
        "assert env.spec.id == 'mesc/Pursuit-v0' and env.spec.max_episode_steps == 1000\n"
        "vec = gym.make_vec('mesc.envs:mesc/Pursuit-v0', num_envs=2,\n"
        "                   vectorization_mode='vector_entry_point')\n"
        "print(type(env.unwrapped).__name__, type(vec.unwrapped).__name__)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["PursuitEnv", "PursuitVectorEnv"]


def test_vector_infos_carry_the_masks_sync_vector_env_gives():
    """The same games in SyncVectorEnv (of the single env) and the batched vector env: the
    same infos with the same ``_key`` masks; what a wrapper reading them (DictInfoToList)
    makes of them is the same.  At an episode's end the single env adds its ``metrics``
    (the batched env does not compute them: ``env.game.metrics(b)``)."""
    import gymnasium as gym
    from gymnasium.wrappers.vector import DictInfoToList

    import mesc.envs  # noqa: F401  (registers mesc/Pursuit-v0)

    kw = dict(frame_skip=10, max_cycles=5)
    sync = gym.make_vec("mesc/Pursuit-v0", num_envs=3, vectorization_mode="sync", **kw)
    vec = gym.make_vec("mesc/Pursuit-v0", num_envs=3, vectorization_mode="vector_entry_point", **kw)

    def same(a: dict, b: dict) -> None:
        assert sorted(a) == sorted(b)
        for k in a:
            assert a[k].dtype == b[k].dtype, k
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)

    (o1, i1), (o2, i2) = sync.reset(seed=7), vec.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    same(i1, i2)
    assert set(i2) == {"t", "encircled", "captured", "collision"} | {
        "_t",
        "_encircled",
        "_captured",
        "_collision",
    }
    actions = np.random.default_rng(0).uniform(-1, 1, (7, 3, 2)).astype(np.float32)
    ends = 0
    for a in actions:
        s1, s2 = sync.step(a), vec.step(a)
        for x, y in zip(s1[:4], s2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        done = s1[2] | s1[3]
        if done.any():
            ends += 1
            np.testing.assert_array_equal(s1[4]["_metrics"], done)
            s1[4].pop("metrics"), s1[4].pop("_metrics")
        same(s1[4], s2[4])
    assert ends == 1  # the episodes of 5 steps ended once (the 6th step restarts them)
    sync.close(), vec.close()
    # a wrapper that reads the masks: one dict per game, the same on both
    lists = []
    for mode in ("sync", "vector_entry_point"):
        env = DictInfoToList(gym.make_vec("mesc/Pursuit-v0", 2, vectorization_mode=mode, **kw))
        _, infos = env.reset(seed=1)
        _, *_, step_infos = env.step(np.zeros((2, 2), np.float32))
        lists.append((infos, step_infos))
        env.close()
    assert lists[0] == lists[1]
    assert set(lists[1][1][0]) == {"t", "encircled", "captured", "collision"}


# ---------------------------------------------------------------------------- SB3


def _train_example():
    path = Path(__file__).resolve().parents[1] / "examples" / "train_evader.py"
    spec = importlib.util.spec_from_file_location("train_evader", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_sb3_adapter_seeds_its_games():
    """``SB3VecEnv.seed`` (which ``PPO(seed=...)`` calls) decides the training games: two
    seeds differ, one seed repeats."""
    pytest.importorskip(
        "stable_baselines3",
        reason="needs stable-baselines3 and torch: sh benchmarks/make_rl_venv.sh, then run "
        "with benchmarks/.venv-rl/bin/python -m pytest",
    )
    ex = _train_example()

    def first(seed: int) -> np.ndarray:
        env = ex.SB3VecEnv(2)
        assert env.seed(seed) == [seed, seed + 1]
        return env.reset()

    a, b, again = first(123), first(999), first(123)
    assert not np.array_equal(a, b) and not np.array_equal(a[0], a[1])
    np.testing.assert_array_equal(a, again)
    # the next reset goes on to new games, the same after the same seed
    env1, env2 = ex.SB3VecEnv(2), ex.SB3VecEnv(2)
    env1.seed(5), env2.seed(5)
    env1.reset(), env2.reset()
    np.testing.assert_array_equal(env1.reset(), env2.reset())
    # through PPO: the model's seed is the games' seed
    from stable_baselines3 import PPO

    def ppo_first(seed: int) -> np.ndarray:
        model = PPO("MlpPolicy", ex.SB3VecEnv(2), n_steps=8, batch_size=16, seed=seed)
        return model.get_env().reset()

    np.testing.assert_array_equal(ppo_first(123), a)
    np.testing.assert_array_equal(ppo_first(999), b)
