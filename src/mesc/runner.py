"""`mesc run` and `mesc validate`: one user scenario, end to end."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from ._output import atomic_folder
from .engine import Result, simulate
from .report import _jsonable
from .scenario_file import dumps, load_scenario
from .trajectory import save_dataset
from .world import Scenario


def run_scenario(scenario: Scenario | str | Path, seed: int | None = None) -> Result:
    """Load (if a path), realize with ``seed`` (default: the file's) and simulate one game."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    return simulate(sc.realize(seed))


def describe(sc: Scenario) -> str:
    """One line describing a scenario (what `mesc validate` prints)."""
    drawn = ""
    if sc.random is not None:
        drawn = f", random: {len(sc.random.pursuers)} pursuer(s) and {sc.random.obstacles} obstacle(s) drawn"
    if sc.allocation.rule != "fixed":
        drawn += f", allocation {sc.allocation.rule} every {sc.allocation.period:g} s"
    moving = sum(1 for o in sc.obstacles if o.velocity != (0.0, 0.0))
    moving_txt = f" ({moving} moving)" if moving else ""
    return (
        f"{sc.name} ({sc.kind}): {len(sc.pursuers)} pursuer(s), {len(sc.evaders)} evader(s), "
        f"{len(sc.obstacles)} obstacle(s){moving_txt}{drawn}; controller {sc.controller.kind}, model "
        f"{sc.simulation.model}, {sc.simulation.duration:g} s at dt = {sc.simulation.dt:g} s"
    )


def run_to_folder(
    scenario: Scenario | str | Path,
    out: str | Path,
    *,
    seed: int | None = None,
    animate: bool = False,
    progress: Callable[[str], None] | None = None,
    settings: dict | None = None,
) -> dict:
    """Run one game and write ``metrics.json``, ``trajectory.nc``, ``scenario.toml``, figures.

    ``scenario.toml`` is the concrete game that ran (random draws filled in), so
    ``mesc run DIR/scenario.toml`` repeats it exactly.  ``settings`` overrides parameters
    (``{"controller.k_at": 0.0005}``), as a sweep's grid does.  With ``animate`` an
    ``animation.gif`` is added.  Nothing is left behind if the run fails.
    """
    import matplotlib.pyplot as plt

    say = progress or (lambda msg: None)
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if settings:
        from .sweep import apply_setting

        for key, value in settings.items():
            sc = apply_setting(sc, key, value)
    game = sc.realize(seed)
    say(f"running {describe(game)}")
    result = simulate(game)
    from .experiments import result_metrics
    from .plotting import animate_game, game_figures
    from .trajectory import to_dataset

    metrics = result_metrics(result)
    with atomic_folder(out) as tmp:
        (tmp / "metrics.json").write_text(
            json.dumps(_jsonable(metrics), indent=2, allow_nan=False) + "\n"
        )
        (tmp / "scenario.toml").write_text(dumps(game))
        say("writing trajectory.nc")
        save_dataset(to_dataset(result, 0, game, metrics), tmp / "trajectory.nc")
        for name, fig in game_figures(result).items():
            fig.savefig(tmp / f"{name}.png", dpi=110)
            plt.close(fig)
        if animate:
            say("rendering animation.gif")
            anim = animate_game(result, str(tmp / "animation.gif"))
            plt.close(anim._fig)
    return metrics
