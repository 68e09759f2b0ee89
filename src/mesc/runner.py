"""`mesc run` and `mesc validate`: one user scenario, end to end."""

from __future__ import annotations

import io
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ._output import atomic_folder
from .engine import Result, simulate
from .errors import ParameterError
from .metrics import game_metrics
from .report import _jsonable
from .scenario_file import dumps, load_scenario, with_settings, written_kind
from .trajectory import save_dataset, to_dataset
from .world import Scenario


def run_scenario(scenario: Scenario | str | Path, seed: int | None = None) -> Result:
    """Load (if a path), realize with ``seed`` (default: the file's) and simulate one game."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    return simulate(sc.realize(seed))


def describe(sc: Scenario, kind: str | None = None) -> str:
    """One line describing a scenario (what `mesc validate` prints); ``kind``: the
    controller kind as the file wrote it (an alias), shown with the registered name."""
    drawn = ""
    if sc.random is not None:
        drawn = f", random: {len(sc.random.pursuers)} pursuer(s) and {sc.random.obstacles} obstacle(s) drawn"
    if sc.allocation.rule != "fixed":
        drawn += f", allocation {sc.allocation.rule} every {sc.allocation.period:g} s"
    moving = sum(1 for o in sc.obstacles if o.velocity != (0.0, 0.0))
    moving_txt = f" ({moving} moving)" if moving else ""
    timing = (
        f"model {sc.simulation.model}, {sc.simulation.duration:g} s at dt = {sc.simulation.dt:g} s"
    )
    if sc.kind == "autopilot" and not sc.pursuers:
        # no game: the robots follow their schedules, no controller acts (names as in
        # Scenario.robot_names)
        return (
            f"{sc.name} ({sc.kind}): {len(sc.evaders)} robot(s) following velocity schedules, "
            f"{len(sc.obstacles)} obstacle(s){moving_txt}; {timing}"
        )
    written = sc.controller.kind
    if kind is not None and kind != written:
        written = f"{kind} ({written})"
    return (
        f"{sc.name} ({sc.kind}): {len(sc.pursuers)} pursuer(s), {len(sc.evaders)} evader(s), "
        f"{len(sc.obstacles)} obstacle(s){moving_txt}{drawn}; controller {written}, {timing}"
    )


def load_with_settings(
    scenario: Scenario | str | Path, settings: dict[str, Any] | None = None
) -> Scenario:
    """Load ``scenario`` (a path or shipped name; a :class:`Scenario` as is) and apply
    ``settings`` (``{"simulation.duration": 20}``, see :func:`~mesc.scenario_file.with_settings`)."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    return with_settings(sc, settings) if settings else sc


def _memory_bytes() -> int | None:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_record_size(game: Scenario, doubles_per_sample: int = 40) -> None:
    """Refuse a recorded run whose trajectory would not fit in half of this machine's memory.

    ``doubles_per_sample`` is what one robot's sample costs end to end (recorded state,
    commands and torques, the derived states, the dataset and the figures).
    """
    sim = game.simulation
    if not sim.record_every:
        return
    n_rec = sim.n_steps // sim.record_every + 1
    robots = len(game.pursuers) + len(game.evaders)
    need = n_rec * max(robots, 1) * doubles_per_sample * 8
    memory = _memory_bytes()
    if memory is not None and need > memory // 2:
        raise ParameterError(
            f"`simulation.duration` = {sim.duration:g} s records {n_rec:,} samples of {robots} "
            f"robot(s) (about {need / 2**30:,.1f} GiB), more than half of this machine's "
            f"memory ({memory / 2**30:,.1f} GiB); shorten it or raise `simulation.record_every`"
        )


def _metrics(result: Result, sc: Scenario) -> dict:
    if sc.kind == "autopilot":
        from .experiments import metrics_a

        return metrics_a(result, 0)
    return game_metrics(result, 0)


def run_to_folder(
    scenario: Scenario | str | Path,
    out: str | Path,
    *,
    seed: int | None = None,
    animate: bool = False,
    progress: Callable[[str], None] | None = None,
    settings: dict | None = None,
    html: bool = False,
    force: bool = False,
    mcap: bool = False,
) -> dict:
    """Run one game and write ``metrics.json``, ``trajectory.nc``, ``scenario.toml``, figures
    (only the first and the last with ``simulation.record_every = 0``).

    ``scenario.toml`` is the concrete game that ran (random draws filled in), so
    ``mesc run DIR/scenario.toml`` repeats it exactly.  ``settings`` overrides any field
    (``{"controller.k_at": 0.0005, "simulation.duration": 20}``).  With ``animate`` an
    ``animation.gif`` is added, with ``html`` ``replay.html``, with ``mcap``
    ``trajectory.mcap`` (:func:`mesc.robotics.write_mcap`).  ``out`` is checked (and its temporary sibling created)
    before the game runs: an existing folder is replaced only if mesc wrote it or
    ``force`` is given, never the current folder or one holding the scenario file.
    Nothing is left behind if the run fails.
    """
    import matplotlib.pyplot as plt

    from . import plotting
    from ._output import provenance, write_bytes

    say = progress or (lambda msg: None)
    if not isinstance(scenario, Scenario):
        from .scenario_file import refuse_tune_table

        refuse_tune_table(scenario, "mesc run")
    sc = load_with_settings(scenario, settings)
    protect = []
    if not isinstance(scenario, Scenario) and Path(scenario).exists():
        protect.append(Path(scenario))
    game = sc.realize(seed)
    check_record_size(game)
    recorded = game.simulation.record_every > 0
    if not recorded and (animate or html or mcap):
        flag = "--animate" if animate else "--html" if html else "--mcap"
        raise ParameterError(
            "`simulation.record_every` = 0 records no trajectory, which "
            f"{flag} {'writes' if flag == '--mcap' else 'draws'}; set it to 1 or more"
        )
    with atomic_folder(out, force=force, protect=protect) as tmp:
        kind = None if isinstance(scenario, Scenario) else written_kind(scenario, settings)
        say(f"running {describe(game, kind)}")
        result = simulate(game)
        metrics = _metrics(result, game)
        final = Path(out)

        def write(name: str, data: bytes) -> None:  # a full disk: one line naming the file
            write_bytes(tmp / name, data, final / name)

        write(
            "metrics.json",
            (json.dumps(_jsonable(metrics), indent=2, allow_nan=False) + "\n").encode(),
        )
        write("scenario.toml", dumps(game).encode())
        if not recorded:  # the metrics are online: they need no recording
            say("no trajectory recorded (simulation.record_every = 0): no trajectory.nc, figures")
            return metrics
        say("writing trajectory.nc")
        ds = to_dataset(result, 0, game, metrics)
        save_dataset(ds, tmp / "trajectory.nc", provenance(), shown=final / "trajectory.nc")
        for name, fig in plotting.game_figures(result).items():
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=110)
            plt.close(fig)
            write(f"{name}.png", buf.getvalue())
        if animate:
            movie = "animation.mp4" if plotting.ffmpeg_path() else "animation.gif"
            say(f"rendering {movie}")
            plotting.animate_game(result, tmp / movie)
        if html:
            from .replay import write_replay

            say("writing replay.html")
            write_replay(tmp / "trajectory.nc", tmp / "replay.html")
        if mcap:
            from .robotics import write_mcap

            say("writing trajectory.mcap")
            write_mcap(ds, tmp / "trajectory.mcap")
    return metrics
