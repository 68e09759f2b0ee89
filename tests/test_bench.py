"""`mesc bench`: what it reports (never how fast: speed is not asserted in tests)."""

import subprocess
import sys

import llvmlite.binding as llvm

from mesc.bench import format_bench, run_bench, wide_vector_features


def test_bench_reports_every_engine_and_the_ratio_of_the_same_run():
    r = run_bench(games=20, steps=50, reference_steps=20, repeats=1)
    for key in ("engine", "per_game", "reference"):
        assert r[f"{key}_scenario_steps_per_s"] > 0
    assert r["ratio"] == r["engine_scenario_steps_per_s"] / r["reference_scenario_steps_per_s"]
    text = format_bench(r)
    assert "blocks of up to 64" in text and "plain-Python" in text and "512-bit" not in text
    assert r["mesc_scenario_steps_per_s"] is None and "/ MESC" not in text  # it is MESC


def test_bench_runs_any_registered_kind_and_refuses_an_unknown_one():
    r = run_bench(games=4, steps=20, reference_steps=5, repeats=1, controller="pure_pursuit")
    assert r["controller"] == "pure_pursuit" and r["engine_scenario_steps_per_s"] > 0
    # measured beside the built-in MESC on the same games, in the same run
    mesc_rate = r["mesc_scenario_steps_per_s"]
    assert mesc_rate > 0 and r["controller_vs_mesc"] == r["engine_scenario_steps_per_s"] / mesc_rate
    assert "pure_pursuit / MESC" in format_bench(r)
    out = subprocess.run(
        [sys.executable, "-m", "mesc.cli", "bench", "--controller", "nope"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and "'nope'" in out.stderr and "pure_pursuit" in out.stderr


def test_wide_vector_setting_is_the_hosts_features_without_the_256_bit_preference():
    value = wide_vector_features()
    if not llvm.get_host_cpu_features().get("avx512f"):
        assert value is None
    else:
        assert value.endswith(",-prefer-256-bit")
        assert "+avx512f" in value.split(",")


def test_cli_bench_options_are_validated():
    out = subprocess.run(
        [sys.executable, "-m", "mesc.cli", "bench", "--games", "0"], capture_output=True, text=True
    )
    assert out.returncode == 2 and "--games" in out.stderr and "Traceback" not in out.stderr


def test_a_failing_512_bit_child_is_a_clear_error(monkeypatch):
    import pytest

    from mesc import bench
    from mesc.errors import MescError

    monkeypatch.setattr(bench, "wide_vector_features", lambda: "+avx512f,-prefer-256-bit")
    monkeypatch.setattr(bench.sys, "executable", "false")
    with pytest.raises(MescError, match="512-bit measurement failed in its child process"):
        bench.wide_lane_rate(4, 5, 1)


def test_compile_bench_runs_each_kind_in_a_fresh_process_on_one_empty_cache(monkeypatch):
    """`mesc bench --compile`: a process per kind and phase (empty cache, then full), all
    on one new temporary cache; the table has a row per compiled piece and a total per
    process (the children are faked here: a real one compiles for a minute)."""
    import json
    import os
    from types import SimpleNamespace

    from mesc import bench

    calls = []

    def fake_run(cmd, env, **kw):
        calls.append((cmd[-1], env["MESC_CACHE_DIR"], os.listdir(env["MESC_CACHE_DIR"])))
        pieces = [["the driver", 12.5]] if len(calls) <= 2 else []
        out = {"pieces": pieces, "seconds": 13.0 if pieces else 0.5, "peak_MB": 500.0}
        return SimpleNamespace(stdout=json.dumps(out) + "\n")

    monkeypatch.setattr(bench.subprocess, "run", fake_run)
    r = bench.run_compile_bench(("modified", "robust"))
    assert [c[0] for c in calls] == ["modified", "robust", "modified", "robust"]
    assert len({c[1] for c in calls}) == 1 and calls[0][2] == []  # one cache, empty at first
    assert not os.path.exists(calls[0][1])  # removed afterwards
    text = bench.format_compile_bench(r)
    assert text.count("| the driver | 12.5 |") == 2
    assert "| modified | full | **all of the kind's paths** | **0.5** | 500 MB |" in text
    assert "| modified | empty | the driver |" in text  # the first kind: an empty cache
    assert "| robust | the kinds above | the driver |" in text  # what they compiled cached
    # the built-in kinds by default, one per stage (standard and modified share theirs)
    monkeypatch.setattr(bench.subprocess, "run", fake_run)
    calls.clear()
    bench.run_compile_bench()
    kinds = [c[0] for c in calls[: len(calls) // 2]]
    assert len(kinds) == len(set(kinds)) and len(kinds) == 5
    assert not ({"standard", "modified"} <= set(kinds))
