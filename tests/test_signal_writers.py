"""A signal that lands inside a writer is honoured: exit 130/143, nothing half-written.

A SIGINT that arrives while h5py, Arrow or matplotlib runs a finaliser (a ``__del__`` or a
weakref callback) raises the handler's exception inside it, where Python cannot raise it:
it printed "Exception ignored in ..." and the run went on, wrote every file and exited 0.
``tests/signal_landing.py`` lands the signal at a chosen Python call inside each writer
(NetCDF, PNG, GIF/MP4, HTML, Parquet), sent from a finaliser or at the call itself;
each is tried at two depths, so the test does not depend on a timer.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import mesc

RUN = ["run", "C1", "--set", "simulation.duration=1", "--quiet"]
SWEEP = [
    "sweep", "PEG_random", "--count", "4", "--chunk-size", "2",
    "--set", "simulation.duration=2", "--quiet",
]  # fmt: skip
#: writer -> (the function the signal lands in, the command, the depths tried)
WRITERS = {
    "netcdf": ("mesc.runner:save_dataset", RUN, (3, 300)),
    "png": ("matplotlib.figure:Figure.savefig", RUN, (3, 300)),
    "movie": ("mesc.plotting:animate_game", [*RUN, "--animate"], (3, 300)),
    "html": ("mesc.replay:write_replay", [*RUN, "--html"], (3, 300)),
    "parquet": ("pyarrow.parquet:write_table", SWEEP, (2, 8)),
}
CASES = [
    pytest.param(w, mode, k, id=f"{w}-{mode}-{k}")
    for w, (_, _, depths) in WRITERS.items()
    for mode in ("finaliser", "call")
    for k in depths
]


def _land(sig: int, mode: str, k: int, writer: str, tmp: Path) -> subprocess.CompletedProcess:
    target, args, _ = WRITERS[writer]
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(mesc.__file__).parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    script = Path(__file__).with_name("signal_landing.py")
    cmd = [sys.executable, str(script), str(int(sig)), mode, str(k), target, str(tmp / "landed")]
    return subprocess.run(
        [*cmd, "--", *args, "--out", str(tmp / "o")],
        cwd=tmp, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def _check(proc: subprocess.CompletedProcess, sig: int, writer: str, tmp: Path) -> None:
    assert (tmp / "landed").read_text().strip(), "the signal did not land in the writer"
    err = proc.stderr
    assert proc.returncode == 128 + sig, err
    assert "Exception ignored" not in err and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"mesc: interrupted ({signal.Signals(sig).name})"), last
    assert [p.name for p in tmp.rglob("*") if ".tmp-" in p.name or ".old-" in p.name] == []
    if writer == "parquet":  # the chunk being written is not put in place; the sweep stops
        assert sorted((tmp / "o" / "chunks").glob("*.parquet")) == []
        assert "kept 0 of 4 games" in last
    else:
        assert not (tmp / "o").exists()
        assert "nothing was written" in last


@pytest.mark.parametrize(("writer", "mode", "k"), CASES)
def test_sigint_inside_each_writer(writer, mode, k, tmp_path):
    proc = _land(signal.SIGINT, mode, k, writer, tmp_path)
    _check(proc, signal.SIGINT, writer, tmp_path)


@pytest.mark.parametrize("writer", ["netcdf", "parquet"])
def test_sigterm_in_a_finaliser(writer, tmp_path):
    proc = _land(signal.SIGTERM, "finaliser", WRITERS[writer][2][-1], writer, tmp_path)
    _check(proc, signal.SIGTERM, writer, tmp_path)
