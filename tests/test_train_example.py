"""The training example's smoke version (a few seconds; needs stable-baselines3 and torch)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("gymnasium")


def test_train_evader_smoke():
    path = Path(__file__).resolve().parents[1] / "examples" / "train_evader.py"
    spec = importlib.util.spec_from_file_location("train_evader", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--smoke"])
    for key in ("untrained", "trained", "flee"):
        assert out[key]["games"] == 16 and 0.0 <= out[key]["escape_rate"] <= 1.0
        lo, hi = out[key]["escape_rate_ci95"]
        assert lo <= out[key]["escape_rate"] <= hi
