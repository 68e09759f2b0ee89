"""Controller and evader plug-ins (docs/plugins.md): registration in Python and by entry
point, every path giving the same numbers, validation from files, and each error.

The shipped example ``examples/plugin`` is made "installed" the way ``pip install -e``
does it: a ``*.dist-info`` folder with its ``entry_points.txt`` on the path, next to the
package's sources; a second fake distribution holds the plug-ins that test the errors.
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

import mesc
from mesc import Evader, Pursuer, RandomSpec, Scenario, Schedule, SimulationDivergedError, simulate
from mesc.errors import ParameterError
from mesc.params import EscParams, SimulationParams
from mesc.plugins import PluginInfo, pairwise_controller
from mesc.sweep import SweepSpec, load_results, run_sweep
from mesc.world import Batch

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "plugin"

PROBE_MODULE = """
import math
from dataclasses import dataclass
from numba import njit

from mesc.plugins import pairwise_controller, rows


@dataclass(frozen=True)
class ProbeParams:
    gain: float = 0.5
    nan_after: float = math.inf  # s: from then on the command is NaN

R = rows(ProbeParams)


@njit
def probe_target(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p):
    if t >= p[R.nan_after]:
        return math.nan, 0.0
    return tvx + p[R.gain] * (tx - x), tvy + p[R.gain] * (ty - y)


PROBE = pairwise_controller("probe", ProbeParams, probe_target)


def badsig():  # an entry point that builds its kind when loaded: wrong arguments
    return pairwise_controller("badsig", ProbeParams, lambda x, y, p: (0.0, 0.0))


def nocompile():  # ... and a term numba cannot compile
    def target(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p):
        return object(), 0.0

    return pairwise_controller("nocompile", ProbeParams, target)
"""


def _dist(site: Path, name: str, groups: dict[str, dict[str, str]]) -> None:
    info = site / f"{name}-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1.0\n")
    text = ""
    for group, eps in groups.items():
        text += f"[{group}]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()) + "\n"
    (info / "entry_points.txt").write_text(text)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The example plug-in "installed", plus a distribution of test plug-ins; removed from
    the registries and the path afterwards (other test modules list the kinds)."""
    from mesc import controllers, evaders

    site = tmp_path_factory.mktemp("site")
    eps = tomllib_entry_points(EXAMPLE / "pyproject.toml")
    _dist(site, "mesc_khatib", eps)
    (site / "mesc_probe_plugin.py").write_text(PROBE_MODULE)
    _dist(
        site,
        "mesc_test_plugins",
        {
            "mesc.controllers": {
                "probe": "mesc_probe_plugin:PROBE",
                "broken": "mesc_no_such_module:KIND",
                "misnamed": "mesc_probe_plugin:PROBE",
                "badsig": "mesc_probe_plugin:badsig",
                "nocompile": "mesc_probe_plugin:nocompile",
            }
        },
    )
    paths = [str(site), str(EXAMPLE / "src")]
    sys.path[:0] = paths
    importlib.invalidate_caches()
    kinds_before, strategies_before = dict(controllers._KINDS), dict(evaders._STRATEGIES)
    yield site
    for p in paths:
        sys.path.remove(p)
    controllers._KINDS.clear()
    controllers._KINDS.update(kinds_before)
    evaders._STRATEGIES.clear()
    evaders._STRATEGIES.update(strategies_before)
    evaders._dispatch = None


def tomllib_entry_points(pyproject: Path) -> dict[str, dict[str, str]]:
    import tomllib

    return tomllib.loads(pyproject.read_text())["project"]["entry-points"]


def _env(site: Path) -> dict[str, str]:
    env = dict(os.environ)
    src = str(Path(mesc.__file__).parents[1])
    env["PYTHONPATH"] = os.pathsep.join([src, str(site), str(EXAMPLE / "src")])
    return env


def _mesc(site: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mesc", *args],
        cwd=cwd, env=_env(site), capture_output=True, text=True, timeout=900,
    )  # fmt: skip


def _game(duration: float = 4.0, shift: float = 0.0) -> Scenario:
    """Khatib pursuers against the nearest-pursuer escape, near an obstacle: every term of
    both plug-ins acts (pursuers within d_range of each other and rho0, an obstacle within
    r_obs, the evader within range of a pursuer)."""
    from mesc_khatib import KhatibParams, NearestEscapeParams

    from mesc import Obstacle

    return Scenario(
        (Pursuer((24.0 + shift, 25.0)), Pursuer((25.5, 24.0)), Pursuer((22.0, 31.0))),
        (
            Evader(
                (30.0, 30.0),
                Schedule.constant((0.6, 0.6)),
                strategy=NearestEscapeParams(speed=1.2, range=9.0),
            ),
        ),
        (Obstacle((26.0, 27.5), radius=0.8),),
        controller=EscParams(kind="khatib", options=KhatibParams(eta=3.0, rho0=2.5)),
        simulation=SimulationParams(duration=duration, record_every=0),
        seed=5,
    ).realize()


def _bits(x) -> np.ndarray:
    x = np.asarray(x)
    return x.view(np.uint64) if x.dtype == np.float64 else x


# ---------------------------------------------------------------- every path


def test_entry_point_plugins_load_when_named(site):
    assert "khatib" in mesc.controllers.kinds()  # listed before it is loaded
    kind = mesc.get_controller("khatib")
    assert kind.plugin is not None and "mesc_khatib:KHATIB" in kind.plugin.entry_point
    from mesc.evaders import strategy_named

    assert strategy_named("nearest_escape").plugin.module == "mesc_khatib"


def test_the_kind_x_path_matrix_includes_the_plugin(site):
    """The driver's matrix test (single game, one lane of 64, env stepper, sweep row) run
    on the plug-in controller."""
    from test_matrix import test_same_game_on_every_path

    mesc.get_controller("khatib")
    test_same_game_on_every_path("khatib", "schedule", "full")


def test_the_plugins_give_the_same_numbers_on_every_path(site, tmp_path):
    """A game of both plug-ins: alone, as lane 5 of a batch, in the environment stepper,
    as sweep rows with --workers 2 and on a local Dask cluster, and by ``mesc run`` of its
    file in another process (which loads the plug-ins from their entry points)."""
    from mesc.envs.core import GameStepper
    from mesc.scenario_file import dump_scenario

    mesc.get_controller("khatib")
    game = _game()
    single = simulate(game, check=False)
    assert single.status[0] == 0
    # the plug-ins act: the evader leaves its schedule, the pursuers avoid the obstacle
    assert single.minima[0, 2] < 7.55 and single.minima[0, 1] < 9.0

    others = [_game(shift=0.07 * (b + 1)) for b in range(11)]
    batch = simulate(Batch.from_scenarios(others[:5] + [game] + others[5:]), check=False)
    for name in ("final_state", "minima", "minima_t", "contact_t", "status"):
        np.testing.assert_array_equal(
            _bits(getattr(batch, name)[5]), _bits(getattr(single, name)[0])
        )

    st = GameStepper(game)
    while st.k < st.n_steps:
        assert st.advance(st.baseline(), 1) == -1
    np.testing.assert_array_equal(_bits(st.state), _bits(single.final_state[0]))

    template = game.replace(
        random=RandomSpec(pursuers=(1,), pursuer_box=((25.0, 26.0), (23.5, 24.5)))
    )

    def spec():
        return SweepSpec(template, count=4, seed=2, chunk_size=2)

    run_sweep(spec(), tmp_path / "one")
    run_sweep(spec(), tmp_path / "two", workers=2)
    one, two = load_results(tmp_path / "one"), load_results(tmp_path / "two")
    import pandas as pd

    pd.testing.assert_frame_equal(one, two)
    alone = simulate(spec().game(3)[0], check=False)
    assert one["min_pursuer_obstacle_m"][3] == alone.minima[0, 2]
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, host="127.0.0.1", processes=True, dashboard_address=None
    ) as cluster:
        run_sweep(spec(), tmp_path / "dask", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(one, load_results(tmp_path / "dask"))

    recorded = game.replace(simulation=game.simulation.replace(record_every=4))
    dump_scenario(recorded, tmp_path / "game.toml")
    proc = _mesc(site, "run", "game.toml", "--out", "run", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["min_pursuer_obstacle_m"] == pytest.approx(single.minima[0, 2], abs=0, rel=0)
    assert metrics["min_pursuer_evader_m"] == pytest.approx(single.minima[0, 1], abs=0, rel=0)


def test_python_registration_runs_and_refuses_workers_it_cannot_reach(site, tmp_path):
    """``mesc.register_controller`` of a kind from ``__main__``: it runs in this process;
    a sweep with worker processes (which cannot import ``__main__``) is refused before
    anything is written."""
    from mesc_khatib import KHATIB

    kind = replace(KHATIB, name="khatib_main", plugin=PluginInfo("__main__"))
    mesc.register_controller(kind)
    game = _game().replace(
        controller=_game().controller.replace(
            kind="khatib_main", options=_game().controller.options
        )
    )
    # the same stage as the installed khatib: the same numbers
    np.testing.assert_array_equal(
        simulate(game, check=False).final_state, simulate(_game(), check=False).final_state
    )
    template = game.replace(random=RandomSpec(pursuers=(1,), pursuer_box=((25, 26), (23, 24))))
    with pytest.raises(ParameterError, match="khatib_main.*__main__.*--workers 1"):
        run_sweep(SweepSpec(template, count=2, seed=0), tmp_path / "s", workers=2)
    assert not (tmp_path / "s").exists()


# ---------------------------------------------------------------- files and errors


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


GAME = """
name = "g"
[simulation]
duration = 2.0
[controller]
{controller}
[[pursuers]]
position = [0.0, 0.0]
[[pursuers]]
position = [3.0, 1.0]
[[evaders]]
position = [10.0, 10.0]
velocity = [0.5, 0.5]
"""


@pytest.mark.parametrize(
    ("controller", "needle"),
    [
        ('kind = "khatib"\nk_att = -1.0', "controller.k_att"),
        ('kind = "khatib"\nk_att = "fast"', "controller.k_att"),
        ('kind = "khatib"\nno_such = 1.0', "no_such"),
        ('kind = "khatibb"', "'khatib'"),  # the unknown kind lists the registered ones
        ('kind = "broken"', "mesc_no_such_module"),  # its import fails: named
        ('kind = "misnamed"', "misnamed"),  # its object carries another name
        ('kind = "badsig"', "`target` must take 11 arguments"),
        ('kind = "nocompile"', "`target` does not compile"),
    ],
)
def test_validate_checks_plugin_fields_from_a_file(site, tmp_path, controller, needle):
    path = _write(tmp_path / "bad.toml", GAME.format(controller=controller))
    proc = _mesc(site, "validate", str(path), cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert needle in lines[0] and "bad.toml" in lines[0], lines[0]


def test_validate_accepts_the_example_files(site, tmp_path):
    for name in ("khatib_game.toml", "compare.toml"):
        proc = _mesc(site, "validate", str(EXAMPLE / name), cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr


def test_a_non_finite_command_names_the_plugin_robot_and_time(site, tmp_path):
    """The probe plug-in returns NaN from t = 1 s: exit 2, one line naming the plug-in,
    the pursuer and the time; no output folder."""
    path = _write(tmp_path / "nan.toml", GAME.format(controller='kind = "probe"\nnan_after = 1.0'))
    proc = _mesc(site, "run", str(path), "--out", "out", "--quiet", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line and "Traceback" not in line, line
    assert "controller kind 'probe'" in line and "mesc_probe_plugin:PROBE" in line, line
    assert "pursuer 0" in line and "t = 1.000 s" in line, line
    assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nan.toml"]


def test_a_non_finite_command_in_python_and_in_a_sweep_row(site, tmp_path):
    from mesc.scenario_file import load_scenario

    path = _write(tmp_path / "nan.toml", GAME.format(controller='kind = "probe"\nnan_after = 0.5'))
    sc = load_scenario(path)
    with pytest.raises(SimulationDivergedError, match=r"'probe'.*pursuer 0.*t = 0\.500 s") as err:
        simulate(sc)
    assert err.value.source is not None and err.value.time == 0.5
    res = simulate(sc, check=False)
    assert res.status[0] == 2 and res.fail_robot[0] == 0
    ok = simulate(sc.replace(controller=sc.controller.replace(nan_after=float("inf"))))
    assert ok.status[0] == 0
    template = sc.replace(random=RandomSpec(pursuers=(1,), pursuer_box=((2, 4), (0, 2))))
    run_sweep(SweepSpec(template, count=2, seed=0), tmp_path / "s")
    rows = load_results(tmp_path / "s")
    assert rows["diverged"].all() and rows["diverged_command"].all()
    assert (rows["diverged_t_s"] == 0.5).all() and (rows["diverged_robot"] == 0).all()


@dataclass(frozen=True)
class _P:
    gain: float = 1.0


def _ok(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p):
    return p[0] * (tx - x), p[0] * (ty - y)


def _three(x, y, p):
    return 0.0, 0.0


def _string(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p):
    return "fast", 1.0


def _one(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p):
    return x


def _untyped(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p):
    return object(), 0.0


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"target": _three}, "`target` must take 11 arguments"),
        ({"target": _string}, "`target` must return two floats"),
        ({"target": _one}, "`target` must return two floats"),
        ({"target": _untyped}, "`target` does not compile"),
        ({"target": _ok, "neighbour": _ok}, "`neighbour` must take 6 arguments"),
        ({"target": _ok, "params": int}, "frozen dataclass"),
        ({"target": _ok, "params": EscParams}, "must be a float"),
    ],
)
def test_registration_errors_name_the_plugin(kwargs, needle):
    args = {"params": _P, **kwargs}
    with pytest.raises(ParameterError, match="plug-in 'bad_law'") as err:
        pairwise_controller("bad_law", args.pop("params"), **args)
    assert needle in str(err.value)
    assert "bad_law" not in mesc.controllers.kinds()


def test_registration_refuses_taken_names_and_shared_fields():
    @dataclass(frozen=True)
    class Clash:
        k_at: float = 1.0

    with pytest.raises(ParameterError, match="shared.*k_at"):
        pairwise_controller("clash_law", Clash, _ok)
    kind = pairwise_controller("modified", _P, _ok)
    with pytest.raises(ParameterError, match="'modified' is already registered"):
        mesc.register_controller(kind)


def test_evader_registration_in_python(site):
    """``mesc.register_evader``: at most three parameters, a checked signature."""

    @dataclass(frozen=True)
    class Four:
        a: float = 1.0
        b: float = 1.0
        c: float = 1.0
        d: float = 1.0

    def command(x, y, X, Y, n_p, ln, base_vx, base_vy, p):
        return base_vx, base_vy

    with pytest.raises(ParameterError, match="at most 3 fields"):
        mesc.register_evader("four", Four, command)
    with pytest.raises(ParameterError, match="`command` must take 9 arguments"):
        mesc.register_evader("short", _P, _ok)
    strat = mesc.register_evader("cruise_py", _P, command, uses_motion=True)
    assert strat.name in mesc.evaders.strategies() and strat.plugin.module == __name__


def test_the_error_docs_plugins_shows_is_what_mesc_prints(site, tmp_path):
    """docs/plugins.md's unknown-kind error, remade by ``mesc validate`` of the example game
    with the name misspelt ("..." in the docs stands for what a reader's list holds)."""
    import re

    doc = (ROOT / "docs" / "plugins.md").read_text().splitlines()
    i = doc.index("$ mesc validate bad.toml")
    shown = doc[i + 1]
    text = (EXAMPLE / "khatib_game.toml").read_text().replace('kind = "khatib"', 'kind = "khatibb"')
    (tmp_path / "bad.toml").write_text(text)
    proc = _mesc(site, "validate", "bad.toml", cwd=tmp_path)
    assert proc.returncode == 2
    pattern = ".*".join(re.escape(part) for part in shown.split("..."))
    assert re.fullmatch(pattern, proc.stderr.strip()), (shown, proc.stderr)
