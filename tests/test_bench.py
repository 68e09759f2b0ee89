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
