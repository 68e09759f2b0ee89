"""`mesc reproduce`: run the paper's experiments, write metrics.json, figures and report.md.

Output is written to a temporary sibling folder and renamed into place at the end, so a
failed or interrupted run leaves no half-written folder behind.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ._output import atomic_folder
from .errors import ParameterError
from .experiments import PAPER, ExperimentSettings, run_a, run_b, run_c, scenario_c
from .params import MODELS
from .scenario_file import shipped_path

EXPERIMENTS = ("A", "B", "C1", "C2")


def _save(fig, folder: Path, name: str) -> str:
    import matplotlib.pyplot as plt

    fig.savefig(folder / name, dpi=110)
    plt.close(fig)
    return name


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        if not math.isfinite(x):
            raise ParameterError(f"refusing to write a non-finite number to metrics.json ({x!r})")
        return x
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def run_experiments(
    experiments: Sequence[str],
    settings: ExperimentSettings,
    figures_dir: Path | None,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict, dict[str, list[str]]]:
    """Run the named experiments; return (metrics, figure file names per experiment)."""
    from . import plotting as pl

    say = progress or (lambda msg: None)
    metrics: dict = {}
    figs: dict[str, list[str]] = {}
    for n, name in enumerate(experiments, 1):
        t0 = time.perf_counter()
        say(f"[{n}/{len(experiments)}] experiment {name} ...")
        if name == "A":
            m, res = run_a(settings)
            # A once more with the robot of the ESC experiments (turn-rate bound on).
            esc_robot = settings.robot or scenario_c(1, settings).robot
            limited = ExperimentSettings(
                model=settings.model, autopilot=settings.autopilot, robot_a=esc_robot
            )
            m_lim, _ = run_a(limited)
            metrics["A"] = m
            metrics["A_turn_rate_limited"] = {
                k: m_lim[k] for k in ("settling_time_x_s", "settling_time_y_s", "mse_x", "mse_y")
            }
            metrics["A_turn_rate_limited"]["turn_rate_limit_rad_s"] = esc_robot.turn_rate_limit
            if figures_dir is not None:
                figs["A"] = [
                    _save(pl.plot_path_vs_waypoint(res), figures_dir, "fig05_path_vs_waypoint.png"),
                    _save(pl.plot_velocity_tracking(res, "x"), figures_dir, "fig06_velocity_x.png"),
                    _save(pl.plot_velocity_tracking(res, "y"), figures_dir, "fig07_velocity_y.png"),
                ]
        elif name == "B":
            m, results = run_b(settings)
            metrics["B"] = m
            if figures_dir is not None:
                esc_b = results["modified"].batch.params[0]
                from .params import ROW

                figs["B"] = [
                    _save(pl.plot_trajectories(results["standard"], title="Experiment B: standard ESC (first 80 s)", t_max=80), figures_dir, "fig08_B_standard_trajectories.png"),
                    _save(pl.plot_trajectories(results["modified"], title="Experiment B: modified ESC (first 80 s)", t_max=80), figures_dir, "fig09_B_modified_trajectories.png"),
                    _save(pl.plot_distances(results["modified"], "pursuer_pursuer", reference=esc_b[ROW.delta_ij], title="Experiment B (modified ESC): distance between pursuers"), figures_dir, "fig10_B_pursuer_pursuer.png"),
                    _save(pl.plot_distances(results["modified"], "pursuer_evader", reference=esc_b[ROW.delta_it], title="Experiment B (modified ESC): distance pursuer-evader"), figures_dir, "fig11_B_pursuer_evader.png"),
                    _save(pl.plot_distances(results["standard"], "pursuer_pursuer", reference=esc_b[ROW.delta_ij], title="Experiment B (standard ESC): distance between pursuers"), figures_dir, "fig10s_B_standard_pursuer_pursuer.png"),
                    _save(pl.plot_distances(results["standard"], "pursuer_evader", reference=esc_b[ROW.delta_it], title="Experiment B (standard ESC): distance pursuer-evader"), figures_dir, "fig11s_B_standard_pursuer_evader.png"),
                ]  # fmt: skip
        elif name in ("C1", "C2"):
            m, res = run_c(int(name[1]), settings)
            metrics[name] = m
            if figures_dir is not None:
                from .params import ROW

                fig_no = "12" if name == "C1" else "13"
                p = res.batch.params[0]
                figs[name] = [
                    _save(pl.plot_trajectories(res, title=f"Scenario {name[1]}: trajectories"), figures_dir, f"fig{fig_no}a_{name}_trajectories.png"),
                    _save(pl.plot_distances(res, "pursuer_evader", reference=p[ROW.delta_it], title=f"Scenario {name[1]}: distance pursuers-evader"), figures_dir, f"fig{fig_no}b_{name}_pursuer_evader.png"),
                    _save(pl.plot_distances(res, "pursuer_pursuer", reference=p[ROW.delta_ij], title=f"Scenario {name[1]}: distance between pursuers"), figures_dir, f"fig{fig_no}c_{name}_pursuer_pursuer.png"),
                    _save(pl.plot_distances(res, "nearest_obstacle", title=f"Scenario {name[1]}: distance to the nearest obstacle"), figures_dir, f"fig{fig_no}d_{name}_nearest_obstacle.png"),
                ]  # fmt: skip
        else:
            raise ParameterError(
                f"`experiment` must be one of {', '.join(EXPERIMENTS)} or 'all', got {name!r}"
            )
        say(f"[{n}/{len(experiments)}] experiment {name} done in {time.perf_counter() - t0:.1f} s")
    return metrics, figs


def _fmt(x) -> str:
    if x is None:
        return "–"
    if isinstance(x, str):
        return x
    if isinstance(x, (list, tuple)):
        return ", ".join(_fmt(v) for v in x)
    x = float(x)
    if x != 0 and (abs(x) < 1e-2 or abs(x) >= 1e4):
        return f"{x:.4e}"
    return f"{x:.4g}" if abs(x) >= 100 else f"{x:.4f}".rstrip("0").rstrip(".")


def _row(label: str, paper, ours) -> str:
    diff = "–"
    if (
        isinstance(paper, (int, float))
        and isinstance(ours, (int, float))
        and not isinstance(paper, bool)
    ):
        d = float(ours) - float(paper)
        rel = f" ({100 * d / paper:+.1f} %)" if paper else ""
        diff = f"{_fmt(d)}{rel}"
    return f"| {label} | {_fmt(paper)} | {_fmt(ours)} | {diff} |"


def report_markdown(metrics: dict, figs: dict[str, list[str]], settings: ExperimentSettings) -> str:
    """The side-by-side report: every number of Section III, paper vs ours."""
    paper = metrics["paper"]
    esc_robot = settings.robot or scenario_c(1, settings).robot
    lines = [
        "# mesc reproduction report",
        "",
        "Paper: *Modified Extremum Seeking Control for Target Tracking and Formation Control in "
        "Pursuit-Evasion Game*.  Every number of Section III beside ours; the choices behind "
        "ours are in `docs/interpretation.md`.",
        "",
        f"Plant model: **{metrics['settings']['model']}**; sampling time T = 0.005 s, RK4; "
        f"robot speed limit {esc_robot.speed_limit:g} m/s, turn-rate limit "
        f"{esc_robot.turn_rate_limit:g} rad/s in B and C (not in the paper, see the "
        "interpretation notes); the scenario files are `mesc/scenarios/*.toml`.",
        "",
    ]
    if "A" in metrics:
        a, pa = metrics["A"], paper["A"]
        lines += [
            "## A. Modified BC with a moving waypoint (Section III.A, Table III, Figs. 5-7)",
            "",
            "| quantity | paper | ours | difference |",
            "|---|---|---|---|",
            _row("mean settling time, x (s)", pa["settling_time_x_s"], a["settling_time_x_s"]),
            _row("mean settling time, y (s)", pa["settling_time_y_s"], a["settling_time_y_s"]),
            _row("mean-square steady-state error, x (m²/s²)", pa["mse_x"], a["mse_x"]),
            _row("mean-square steady-state error, y (m²/s²)", pa["mse_y"], a["mse_y"]),
            _row("k_way", pa["k_way"], a["k_way"]),
            "",
            "The paper quotes k_way = 197 in Section II.B and 238 in Section III.A; ours is 197 "
            "(238 drives the robot at 1.19 times the command, see the interpretation notes).",
            "",
        ]
        if "A_turn_rate_limited" in metrics:
            al = metrics["A_turn_rate_limited"]
            lines += [
                f"With the turn-rate limit of the ESC experiments ({_fmt(al['turn_rate_limit_rad_s'])} rad/s) "
                f"experiment A gives settling times {_fmt(al['settling_time_x_s'])} s (x) and "
                f"{_fmt(al['settling_time_y_s'])} s (y), MSE {_fmt(al['mse_x'])} (x) and {_fmt(al['mse_y'])} (y).",
                "",
            ]
        lines += [f"![{f}]({f})" for f in figs.get("A", [])] + [""]
    if "B" in metrics:
        b, pb = metrics["B"], paper["B"]["modified"]
        mod, std = b["modified"], b["standard"]
        lines += [
            "## B. Standard vs modified ESC (Section III.B, Table IV, Figs. 8-11)",
            "",
            "| quantity | paper | ours (modified) | difference |",
            "|---|---|---|---|",
            _row("equilibrium pursuer-pursuer distance (m), mean of pairs", pb["final_pursuer_pursuer_m"], float(np.mean(mod["final_pursuer_pursuer_m"]))),
            _row("equilibrium pursuer-evader distance (m), mean of pursuers", pb["final_pursuer_evader_m"], float(np.mean(mod["final_pursuer_evader_m"]))),
            _row("analytic equilibrium pursuer-pursuer (m)", pb["final_pursuer_pursuer_m"], mod["analytic_pursuer_pursuer_m"]),
            _row("analytic equilibrium pursuer-evader (m)", pb["final_pursuer_evader_m"], mod["analytic_pursuer_evader_m"]),
            "",
            "| game | final pursuer-pursuer (m) | final pursuer-evader (m) | min pursuer-pursuer (m @ s) | min pursuer-evader (m @ s) | duration (s) |",
            "|---|---|---|---|---|---|",
        ]  # fmt: skip
        for kind, g in (("standard", std), ("modified", mod)):
            lines.append(
                f"| {kind} | {_fmt(g['final_pursuer_pursuer_m'])} | {_fmt(g['final_pursuer_evader_m'])} | "
                f"{_fmt(g['min_pursuer_pursuer_m'])} @ {_fmt(g['min_pursuer_pursuer_t_s'])} | "
                f"{_fmt(g['min_pursuer_evader_m'])} @ {_fmt(g['min_pursuer_evader_t_s'])} | {_fmt(g['duration_s'])} |"
            )
        lines += [""] + [f"![{f}]({f})" for f in figs.get("B", [])] + [""]
    for name in ("C1", "C2"):
        if name not in metrics:
            continue
        c, pc = metrics[name], paper[name]
        fig_no = "12" if name == "C1" else "13"
        lines += [
            f"## {name}. Pursuit-evasion game, scenario {name[1]} (Section III.C, Tables V-{'VI' if name == 'C1' else 'VII'}, Fig. {fig_no})",
            "",
            "| quantity | paper | ours | difference |",
            "|---|---|---|---|",
            _row("min pursuer-pursuer distance (m)", pc["min_pursuer_pursuer_m"], c["min_pursuer_pursuer_m"]),
            _row("  time of it (s)", pc["min_pursuer_pursuer_t_s"], c["min_pursuer_pursuer_t_s"]),
            _row("min pursuer-evader distance (m)", pc["min_pursuer_evader_m"], c["min_pursuer_evader_m"]),
            _row("  time of it (s)", pc["min_pursuer_evader_t_s"], c["min_pursuer_evader_t_s"]),
            _row("min pursuer-obstacle distance (m)", pc["min_pursuer_obstacle_m"], c["min_pursuer_obstacle_m"]),
            _row("  time of it (s)", pc["min_pursuer_obstacle_t_s"], c["min_pursuer_obstacle_t_s"]),
            _row("final pursuer-pursuer distance (m), each pair (paper: ≈ 5)", pc["final_pursuer_pursuer_m"], c["final_pursuer_pursuer_m"]),
            _row("final pursuer-pursuer distance (m), mean", pc["final_pursuer_pursuer_m"], float(np.mean(c["final_pursuer_pursuer_m"]))),
            _row("final pursuer-evader distance (m), each pursuer (paper: ≈ 3)", pc["final_pursuer_evader_m"], c["final_pursuer_evader_m"]),
            _row("final pursuer-evader distance (m), mean", pc["final_pursuer_evader_m"], float(np.mean(c["final_pursuer_evader_m"]))),
            f"| collision (robot radius {esc_robot.body_radius:g} m, obstacle radius 1 m) | no | {'yes' if c['collision'] else 'no'} | – |",
            f"| duration (s) | not given | {_fmt(c['duration_s'])} | – |",
            "",
        ]  # fmt: skip
        lines += [f"![{f}]({f})" for f in figs.get(name, [])] + [""]
    if "C1" in metrics and "C2" in metrics:
        lines += [
            "## Abstract and conclusion (closest distances over both scenarios)",
            "",
            "| quantity | paper | ours | difference |",
            "|---|---|---|---|",
        ]
        for key, label in (
            ("pursuer_pursuer", "closest pursuer-pursuer (m)"),
            ("pursuer_evader", "closest pursuer-evader (m)"),
            ("pursuer_obstacle", "closest pursuer-obstacle (m)"),
        ):
            ours = min(metrics["C1"][f"min_{key}_m"], metrics["C2"][f"min_{key}_m"])
            lines.append(_row(label, paper["abstract"][f"min_{key}_m"], ours))
        lines.append("")
    return "\n".join(lines)


def reproduce(
    out: str | Path,
    experiments: Sequence[str] = EXPERIMENTS,
    model: str = "full",
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Run experiments and write ``out/metrics.json``, figures and ``out/report.md``.

    Returns the metrics dictionary.  ``out`` is replaced as a whole only once everything
    has been written.
    """
    if model not in MODELS:
        raise ParameterError(f"`model` must be one of {', '.join(MODELS)}, got {model!r}")
    for name in experiments:
        if name not in EXPERIMENTS:
            raise ParameterError(
                f"`experiment` must be one of {', '.join(EXPERIMENTS)} or 'all', got {name!r}"
            )
    settings = ExperimentSettings(model=model)
    with atomic_folder(out) as tmp:
        metrics, figs = run_experiments(list(experiments), settings, tmp, progress)
        metrics["paper"] = {k: v for k, v in PAPER.items() if k in metrics or k == "abstract"}
        metrics["settings"] = {
            "model": model,
            "scenario_files": {
                name: str(shipped_path(f))
                for name, f in (("A", "A"), ("B", "B_modified"), ("C1", "C1"), ("C2", "C2"))
                if name in experiments
            },
        }
        (tmp / "metrics.json").write_text(
            json.dumps(_jsonable(metrics), indent=2, allow_nan=False) + "\n"
        )
        (tmp / "report.md").write_text(report_markdown(metrics, figs, settings) + "\n")
    return metrics


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
