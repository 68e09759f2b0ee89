"""SIGINT and SIGTERM at random moments: no leftovers, no orphans, resume completes.

The issue asks for 20 tries per signal and command; that takes minutes on a small machine,
so the suite runs ``MESC_SIGNAL_TRIES`` tries (default 2) and the full run is
``MESC_SIGNAL_TRIES=20 pytest tests/test_signals.py``.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

import mesc
from mesc.sweep import load_results, load_sweep_file, run_sweep

TRIES = int(os.environ.get("MESC_SIGNAL_TRIES", "2"))
RUN = ["run", "C1", "--set", "simulation.duration=3", "--animate", "--quiet"]
SWEEP = [
    "sweep", "PEG_random", "--count", "12", "--chunk-size", "4", "--seed", "3",
    "--set", "simulation.duration=4", "--quiet",
]  # fmt: skip


def _env() -> dict[str, str]:
    env = dict(os.environ)
    src = str(Path(mesc.__file__).parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "mesc", *args],
        cwd=cwd,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a shell job is
    )


def _children(pid: int) -> set[int]:
    """Processes whose parent is ``pid`` (read from /proc)."""
    kids = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.add(int(entry.name))
    return kids


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.add(pid)
    return alive


def _wait_gone(pids: set[int], seconds: float) -> set[int]:
    deadline = time.monotonic() + seconds
    while _alive(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return _alive(pids)


def _leftovers(root: Path) -> list[str]:
    return [str(p) for p in root.rglob("*") if ".tmp-" in p.name or ".old-" in p.name]


def _signal(proc: subprocess.Popen, sig: int) -> None:
    if sig == signal.SIGINT:
        os.killpg(proc.pid, sig)  # Ctrl-C reaches the whole process group
    else:
        proc.send_signal(sig)  # SIGTERM from `kill PID`: the parent only


def _timed(args: list[str], cwd: Path) -> float:
    t0 = time.monotonic()
    proc = _start(args, cwd)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    return time.monotonic() - t0


def _movie(folder: Path) -> bool:
    """The animation is there (MP4 where ffmpeg is installed, GIF otherwise)."""
    return (folder / "animation.gif").exists() or (folder / "animation.mp4").exists()


@pytest.fixture(scope="module")
def run_seconds(tmp_path_factory) -> float:
    root = tmp_path_factory.mktemp("full")
    seconds = _timed([*RUN, "--out", str(root / "o")], root)
    assert _movie(root / "o")
    return seconds


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_during_run_animate(sig, run_seconds, tmp_path):
    rng = random.Random(int(sig))
    for k in range(TRIES):
        root = tmp_path / f"try{k}"
        root.mkdir()
        (root / "o").mkdir()
        (root / "o" / "thesis.txt").write_text("keep me")  # refused: not mesc's folder
        proc = _start([*RUN, "--out", str(root / "o"), "--force"], root)
        time.sleep(rng.uniform(0.0, run_seconds))
        _signal(proc, sig)
        _, err = proc.communicate(timeout=120)
        assert _leftovers(root) == []
        names = sorted(p.name for p in (root / "o").iterdir())
        complete = _movie(root / "o") and "metrics.json" in names
        assert complete or names == ["thesis.txt"]  # all new, or the old folder as it was
        if proc.returncode == 0:
            assert complete
            continue
        # before the handlers are installed (interpreter start) the default action runs
        assert proc.returncode in (128 + sig, -sig), err
        assert "Traceback" not in err or proc.returncode == -sig
        if proc.returncode == 128 + sig:
            last = err.strip().splitlines()[-1]
            assert last.startswith(f"mesc: interrupted ({signal.Signals(sig).name})")
            assert ("complete before the signal" if complete else "nothing was written") in last


@pytest.fixture(scope="module")
def sweep_reference(tmp_path_factory):
    root = tmp_path_factory.mktemp("ref")
    spec = load_sweep_file(
        "PEG_random", count=12, seed=3, chunk_size=4, settings={"simulation.duration": 4}
    )
    run_sweep(spec, root / "ref")
    seconds = _timed([*SWEEP, "--workers", "2", "--out", str(root / "cli")], root)
    table = load_results(root / "ref")
    pd.testing.assert_frame_equal(load_results(root / "cli"), table)
    return table, seconds


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_during_sweep_with_workers(sig, sweep_reference, tmp_path):
    reference, seconds = sweep_reference
    rng = random.Random(100 + int(sig))
    for k in range(TRIES):
        root = tmp_path / f"try{k}"
        root.mkdir()
        out = root / "s"
        proc = _start([*SWEEP, "--workers", "2", "--out", str(out)], root)
        deadline = time.monotonic() + rng.uniform(0.0, seconds)
        kids: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            kids |= _children(proc.pid)
            time.sleep(0.05)
        _signal(proc, sig)
        _, err = proc.communicate(timeout=120)
        assert _wait_gone(kids, 10.0) == set(), "worker processes outlived the sweep"
        assert _leftovers(root) == []
        if proc.returncode == 0:
            pd.testing.assert_frame_equal(load_results(out), reference)
            continue
        assert proc.returncode in (128 + sig, -sig), err
        if proc.returncode == 128 + sig:
            last = err.strip().splitlines()[-1]
            assert last.startswith("mesc: interrupted") and "Traceback" not in err
            assert (
                ("kept" in last and "--resume" in last)
                or "nothing was written" in last
                or "is complete" in last
            )
        if out.exists():  # resume gives the rows of the uninterrupted sweep
            resumed = _start([*SWEEP, "--out", str(out), "--resume"], root)
            _, err = resumed.communicate(timeout=300)
            assert resumed.returncode == 0, err
            pd.testing.assert_frame_equal(load_results(out), reference)
            assert _leftovers(root) == []


def test_killed_parent_workers_exit_by_themselves(tmp_path):
    args = [*SWEEP, "--workers", "2", "--count", "400", "--out", str(tmp_path / "s")]
    proc = _start(args, tmp_path)
    kids: set[int] = set()
    deadline = time.monotonic() + 60
    while len(kids) < 2 and time.monotonic() < deadline:
        kids |= _children(proc.pid)
        time.sleep(0.1)
    assert len(kids) >= 2, "the workers did not start"
    time.sleep(1.0)
    proc.kill()  # kill -9: no handler runs in the parent
    proc.communicate(timeout=30)
    assert _wait_gone(kids, 5.0) == set(), "orphaned workers still running 5 s after kill -9"


_SIGNAL_WHILE_A_WORKER_STARTS = """
import os, signal, sys
import multiprocessing.util as util

spawn = util.spawnv_passfds
SIG = getattr(signal, os.environ.get("MESC_TEST_SIGNAL", "SIGTERM"))


def spawn_then_signal(path, args, passfds):
    pid = spawn(path, args, passfds)
    if any("spawn_main" in os.fsdecode(a) for a in args):  # a worker, not the tracker
        print(pid, file=sys.stdout, flush=True)
        # the signal lands after the worker process exists, before the parent has sent it
        # what it needs to start (the window of the flaky interruption tests)
        os.kill(os.getpid(), SIG)
    return pid


util.spawnv_passfds = spawn_then_signal
from mesc.cli import entry

sys.argv = ["mesc", *sys.argv[1:]]
entry()
"""


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_signal_while_a_worker_starts_leaves_no_traceback_and_no_worker(sig, tmp_path):
    """A signal while the pool starts a worker (spawn) waits until the worker is started
    and known to the clean-up: without that the half-started worker read a closed pipe
    and printed ``EOFError: Ran out of input`` on the shared stderr (and ran on alone).
    A Ctrl-C while the first workers start is not lost either (it was ignored there, and
    the sweep ran to its end)."""
    out = tmp_path / "s"
    proc = subprocess.Popen(
        [sys.executable, "-c", _SIGNAL_WHILE_A_WORKER_STARTS, *SWEEP, "--workers", "2",
         "--out", str(out)],
        cwd=tmp_path, env=dict(_env(), MESC_TEST_SIGNAL=sig), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    stdout, err = proc.communicate(timeout=120)
    workers = {int(line) for line in stdout.split()}
    assert workers, "no worker was started"
    assert proc.returncode == 128 + getattr(signal, sig), err
    assert "Traceback" not in err, err
    assert err.strip().splitlines()[-1].startswith(f"mesc: interrupted ({sig})"), err
    assert _wait_gone(workers, 10.0) == set(), "a worker outlived the sweep"
    assert _leftovers(tmp_path) == []


def test_ctrl_c_while_a_worker_is_sending_a_result_exits_cleanly(tmp_path):
    """A worker killed between a result's header and its body (results over 16 KiB are two
    writes) left the pool's manager thread reading for ever, since the parent holds the
    pipe's write end too: the exit then waited 10 s and skipped multiprocessing's clean-up,
    and the resource tracker's leaked-semaphore warning was the last line on stderr (the
    failed CI run of stop 25).  The pool now closes that end once its workers are gone."""
    script = Path(__file__).with_name("stalled_worker.py")
    proc = subprocess.Popen(
        [sys.executable, str(script)], cwd=tmp_path, env=_env(), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "stalled"
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, out + err
    assert "leaked" not in err and "Traceback" not in err, err
