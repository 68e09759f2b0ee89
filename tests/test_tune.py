"""mesc tune: a tiny study end to end, determinism, --resume, two processes, held-out
games, bad input."""

from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest

from mesc import cli, shipped
from mesc.scenario_file import dumps
from mesc.sweep import game_seed
from mesc.tune import TuneSpec, holdout_seeds_disjoint, load_tune_file

pytest.importorskip("optuna")

TUNE = """
[tune]
trials = {trials}
games = 4
seed = 3
holdout = 6
holdout_seed = 4

[tune.parameters]
"controller.k_at" = {{ low = 1e-4, high = 1e-2, log = true }}
"controller.d_range" = {{ low = 4.0, high = 9.0 }}

[tune.objectives]
min_pursuer_evader_m = "minimize"

[tune.constraints]
collision_free = {{ min = 0.5 }}
"""
SHORT = ["--set", "simulation.duration=1", "--quiet"]


def _file(folder, trials: int = 3, tune: str = TUNE) -> str:
    path = folder / "study.toml"
    path.write_text(dumps(shipped("PEG_random")) + tune.format(trials=trials))
    return str(path)


def _trials(out) -> pd.DataFrame:
    return pd.read_parquet(out / "trials.parquet")


def test_a_tiny_study_runs_end_to_end_and_repeats_for_its_seed(tmp_path):
    f = _file(tmp_path)
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main(["tune", f, "--out", str(a), *SHORT]) == 0
    assert cli.main(["tune", f, "--out", str(b), *SHORT]) == 0
    ta, tb = _trials(a), _trials(b)
    assert len(ta) == 3 and set(ta["state"]) == {"COMPLETE"}
    cols = ["controller.k_at", "controller.d_range", "objective_min_pursuer_evader_m"]
    pd.testing.assert_frame_equal(ta[cols], tb[cols])
    assert ta["controller.k_at"].nunique() == 3  # the sampler varies the parameters
    for name in ("best.toml", "holdout.json", "report.md", "history.png", "tune.json"):
        assert (a / name).is_file(), name
    # best.toml runs as it is, with the best trial's values
    assert cli.main(["validate", str(a / "best.toml")]) == 0
    text = (a / "best.toml").read_text()
    assert "[tune]" not in text
    best = ta[ta["feasible"]].sort_values("objective_min_pursuer_evader_m").iloc[0]
    assert f"k_at = {float(best['controller.k_at'])!r}" in text
    report = (a / "report.md").read_text()
    assert "the scenario's own" in report and f"trial {best['trial']}" in report


def test_resume_ends_with_the_trials_of_an_uninterrupted_run(tmp_path):
    f = _file(tmp_path, trials=4)
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert cli.main(["tune", f, "--out", str(whole), *SHORT]) == 0
    assert cli.main(["tune", f, "--out", str(part), "--trials", "1", *SHORT]) == 0
    # a process killed during its second trial leaves it running in the study
    import optuna

    study = optuna.load_study(storage=f"sqlite:///{part / 'study.db'}", study_name="mesc-tune")
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    t = study.ask()
    t.set_user_attr("owner", f"{os.uname().nodename}:{dead}")
    assert cli.main(["tune", f, "--out", str(part), *SHORT]) == 2  # not without --resume
    assert cli.main(["tune", f, "--out", str(part), "--resume", "--trials", "3", *SHORT]) == 0
    tw, tp = _trials(whole), _trials(part)
    assert list(tp["state"]) == ["COMPLETE", "FAIL", "COMPLETE", "COMPLETE", "COMPLETE"]
    assert "interrupted" in tp["error"][1]
    done = tp[tp["state"] == "COMPLETE"].reset_index(drop=True)
    cols = ["controller.k_at", "controller.d_range", "objective_min_pursuer_evader_m"]
    pd.testing.assert_frame_equal(done[cols], tw[cols])


def test_two_processes_add_trials_to_one_study(tmp_path):
    f = _file(tmp_path, trials=2)
    url = f"sqlite:///{tmp_path / 'shared.db'}"
    cmd = [sys.executable, "-m", "mesc", "tune", f, "--storage", url, *SHORT]
    procs = [subprocess.Popen([*cmd, "--out", str(tmp_path / f"p{i}")]) for i in range(2)]
    assert [p.wait(timeout=600) for p in procs] == [0, 0]
    import optuna

    study = optuna.load_study(storage=url, study_name="mesc-tune")
    owners = {t.user_attrs["owner"] for t in study.trials}
    assert len(study.trials) == 4 and len(owners) == 2
    assert all(t.state.name == "COMPLETE" for t in study.trials)


def test_held_out_games_share_no_seed_with_the_tuning_games(tmp_path):
    sc, spec = load_tune_file(_file(tmp_path))
    assert spec.games == 4 and spec.holdout == 6
    assert holdout_seeds_disjoint(spec)
    big = TuneSpec(
        spec.parameters, spec.objectives, games=2000, seed=0, holdout=2000, holdout_seed=1
    )
    assert holdout_seeds_disjoint(big)
    same = TuneSpec(spec.parameters, spec.objectives, games=5, seed=2, holdout=5, holdout_seed=2)
    assert not holdout_seeds_disjoint(same)  # the check can fail
    assert {game_seed(3, i) for i in range(4)}.isdisjoint({game_seed(4, i) for i in range(6)})


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (('"controller.k_at"', '"controller.k_att"'), "k_att"),
        (("low = 1e-4, high = 1e-2, log = true", "low = -1.0, high = 1e-2"), "k_at"),
        (
            ('min_pursuer_evader_m = "minimize"', 'min_pursuer_evadr_m = "minimize"'),
            "did you mean 'min_pursuer_evader_m'",
        ),
        (("holdout_seed = 4", "holdout_seed = 3"), "holdout_seed"),
        (
            ("collision_free = {{ min = 0.5 }}", "collision_free = {{ least = 0.5 }}"),
            "constraints.collision_free",
        ),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, change, expected):
    f = _file(tmp_path, tune=TUNE.replace(*change))
    out = tmp_path / "out"
    assert cli.main(["tune", f, "--out", str(out), *SHORT]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err and "study.toml" in err
    assert not out.exists()


def test_run_and_sweep_refuse_a_file_with_a_tune_table(tmp_path, capsys):
    f = _file(tmp_path)
    out = tmp_path / "out"
    assert cli.main(["run", f, "--out", str(out), "--quiet"]) == 2
    assert cli.main(["sweep", f, "--count", "2", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("mesc tune" in e and "[tune]" in e for e in err)
    assert not out.exists()
    assert cli.main(["validate", f]) == 0


def test_several_objectives_give_a_pareto_set_re_evaluated_on_held_out_games(tmp_path):
    import json

    two = TUNE.replace(
        'min_pursuer_evader_m = "minimize"',
        'min_pursuer_evader_m = "minimize"\nmin_pursuer_pursuer_m = "maximize"',
    )
    out = tmp_path / "out"
    assert cli.main(["tune", _file(tmp_path, trials=4, tune=two), "--out", str(out), *SHORT]) == 0
    assert (out / "pareto.png").is_file() and not (out / "best.toml").exists()
    summary = json.loads((out / "holdout.json").read_text())
    table = _trials(out)
    feasible = table[table["feasible"]]
    pareto = {b["trial"] for b in summary["best"]}
    assert pareto and pareto <= set(feasible["trial"])
    # no feasible trial dominates a Pareto one
    obj = feasible.set_index("trial")[
        ["objective_min_pursuer_evader_m", "objective_min_pursuer_pursuer_m"]
    ]
    for p in pareto:
        a, b = obj.loc[p]
        assert not (
            (obj.iloc[:, 0] <= a)
            & (obj.iloc[:, 1] >= b)
            & ((obj.iloc[:, 0] < a) | (obj.iloc[:, 1] > b))
        ).any()
    for b in summary["best"]:
        assert b["holdout"]["games"] == 6 and 0 <= b["holdout"]["success"]["rate"] <= 1
        assert cli.main(["validate", str(out / "pareto" / f"trial_{b['trial']}.toml")]) == 0
    assert summary["pareto_size"] == len(pareto)  # 4 trials: the whole set re-evaluated


def test_no_feasible_trial_writes_no_best_and_shows_the_closest(tmp_path, capsys):
    import json

    never = TUNE.replace("collision_free = {{ min = 0.5 }}", "diverged = {{ min = 0.5 }}")
    out = tmp_path / "out"
    assert cli.main(["tune", _file(tmp_path, tune=never), "--out", str(out), *SHORT]) == 0
    assert "no feasible trial" in capsys.readouterr().out
    assert not (out / "best.toml").exists()
    summary = json.loads((out / "holdout.json").read_text())
    assert len(summary["best"]) == 1 and summary["best"][0]["feasible"] is False
    table = _trials(out)
    assert not table["feasible"].any()
    closest = table.sort_values(["objective_min_pursuer_evader_m", "trial"]).iloc[0]
    assert summary["best"][0]["trial"] == closest["trial"]
    assert "(infeasible)" in (out / "report.md").read_text()


def test_resume_after_a_real_kill_during_a_trial(tmp_path):
    import signal
    import time

    import optuna

    f = _file(tmp_path, trials=3)
    out = tmp_path / "killed"
    url = f"sqlite:///{out / 'study.db'}"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mesc",
            "tune",
            f,
            "--out",
            str(out),
            *SHORT,
            "--set",
            "simulation.duration=20",
        ]  # fmt: skip
    )
    state = []
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
            if not (out / "study.db").exists():
                continue
            try:
                study = optuna.load_study(storage=url, study_name="mesc-tune")
            except Exception:  # the study is being created
                continue
            state = [t.state.name for t in study.trials]
            if state == ["COMPLETE", "RUNNING"]:
                proc.send_signal(signal.SIGKILL)
                break
    finally:
        proc.wait(timeout=60)
    if state != ["COMPLETE", "RUNNING"]:
        pytest.skip(f"the kill did not land during the second trial (saw {state})")
    assert proc.returncode == -signal.SIGKILL
    args = [*SHORT, "--set", "simulation.duration=20"]
    assert cli.main(["tune", f, "--out", str(out), "--resume", "--trials", "2", *args]) == 0
    whole = tmp_path / "whole"
    assert cli.main(["tune", f, "--out", str(whole), *args]) == 0
    tk = _trials(out)
    assert list(tk["state"]) == ["COMPLETE", "FAIL", "COMPLETE", "COMPLETE"]
    done = tk[tk["state"] == "COMPLETE"].reset_index(drop=True)
    cols = ["controller.k_at", "controller.d_range", "objective_min_pursuer_evader_m"]
    pd.testing.assert_frame_equal(done[cols], _trials(whole)[cols])


def test_a_storage_that_does_not_open_is_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "out"
    f = _file(tmp_path)
    assert cli.main(["tune", f, "--out", str(out), "--storage", "notaurl", *SHORT]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--storage" in err and "notaurl" in err
    assert not out.exists()


def test_a_journal_file_storage_gives_the_same_study(tmp_path):
    f = _file(tmp_path)
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main(["tune", f, "--out", str(a), *SHORT]) == 0
    journal = f"journal:{tmp_path / 'study.log'}"
    assert cli.main(["tune", f, "--out", str(b), "--storage", journal, *SHORT]) == 0
    assert (tmp_path / "study.log").stat().st_size > 0 and not (b / "study.db").exists()
    cols = ["controller.k_at", "controller.d_range", "objective_min_pursuer_evader_m"]
    pd.testing.assert_frame_equal(_trials(a)[cols], _trials(b)[cols])


def test_trials_on_a_dask_cluster_are_the_local_ones(tmp_path):
    import json

    distributed = pytest.importorskip("distributed")
    f = _file(tmp_path, trials=2)
    local, dask = tmp_path / "local", tmp_path / "dask"
    assert cli.main(["tune", f, "--out", str(local), *SHORT]) == 0
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True, dashboard_address=None
    ) as cluster:
        argv = ["tune", f, "--out", str(dask), "--scheduler", cluster.scheduler_address, *SHORT]
        assert cli.main(argv) == 0
    pd.testing.assert_frame_equal(
        _trials(local).drop(columns=["error"]), _trials(dask).drop(columns=["error"])
    )
    one, two = (json.loads((d / "holdout.json").read_text()) for d in (local, dask))
    assert one["best"] == two["best"] and one["baseline"] == two["baseline"]


def test_controller_kinds_are_compared_under_one_budget(tmp_path):
    kinds = TUNE.replace(
        '"controller.d_range" = {{ low = 4.0, high = 9.0 }}',
        '"controller.kind" = {{ choices = ["modified", "robust"] }}',
    )
    out = tmp_path / "out"
    assert cli.main(["tune", _file(tmp_path, trials=4, tune=kinds), "--out", str(out), *SHORT]) == 0
    table = _trials(out)
    assert set(table["state"]) == {"COMPLETE"}
    assert set(table["controller.kind"]) == {"modified", "robust"}  # both, from seed 3
    # best.toml names the best trial's kind as the file writes it
    best = table[table["feasible"]].sort_values(["objective_min_pursuer_evader_m", "trial"])
    kind = {"modified": "mesc", "robust": "robust"}[best.iloc[0]["controller.kind"]]
    assert f'kind = "{kind}"' in (out / "best.toml").read_text()
