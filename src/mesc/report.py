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
from .ensemble import EnsembleSpec, markdown_table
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


def _ensemble_and_equal_gains(m: dict, settings: ExperimentSettings) -> None:
    """B's ensemble (modified ESC) and its equal-gains run, into ``m``."""
    from .experiments import run_b_equal_gains, run_ensemble_experiment

    if settings.ensemble is not None:
        m["ensemble"], _ = run_ensemble_experiment("B", settings)
    m["equal_gains"] = run_b_equal_gains(settings)


def _ensemble_c(
    name: str, m: dict, res, settings: ExperimentSettings, figures_dir: Path | None
) -> str | None:
    """C1/C2: pursuer speeds and the ensemble into ``m``; the band figure's file name."""
    from .experiments import pursuer_speeds, run_ensemble_experiment

    m["pursuer_speed"] = pursuer_speeds(res)
    if settings.ensemble is None:
        return None
    rec = settings.ensemble.record_every if figures_dir is not None else 0
    m["ensemble"], ens = run_ensemble_experiment(name, settings, record_every=rec)
    if figures_dir is None:
        return None
    from .ensemble_plots import plot_ensemble_bands

    fig_no = "12" if name == "C1" else "13"
    fig = plot_ensemble_bands(
        res, ens, PAPER[name], title=f"Scenario {name[1]}: nominal game and ensemble"
    )
    return _save(fig, figures_dir, f"fig{fig_no}e_{name}_ensemble.png")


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
            _ensemble_and_equal_gains(m, settings)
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
            band = _ensemble_c(name, m, res, settings, figures_dir)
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
                figs[name] += [band] if band else []
        else:
            raise ParameterError(
                f"`experiment` must be one of {', '.join(EXPERIMENTS)} or 'all', got {name!r}"
            )
        say(f"[{n}/{len(experiments)}] experiment {name} done in {time.perf_counter() - t0:.1f} s")
    return metrics, figs


#: One sentence per figure of the report: what it shows and how to read it.
FIGURE_NOTES = {
    "fig05": "Fig. 5: the robot's centre (blue) over its moving waypoint (orange) through the rows "
    "of Table III (numbered where each starts); the short spurs at the corners are the waypoint "
    "jumping k_way T = 0.985 s times the new command ahead, not the robot leaving its path.",
    "fig06": "Fig. 6: the robot's earth-frame v_x (blue) against the commanded v_x (orange); each "
    "step settles in about 2 s onto 0.985 of the command (green, the cruise factor k1 k_way T of "
    "the point-target autopilot, enlarged on the right), which is what the steady-state MSE measures.",
    "fig07": "Fig. 7: the same for v_y: the plateaus sit 1.5 % below the command by construction "
    "(k1 k_way T = 0.985); the brief overshoots come where the path turns a corner.",
    "fig08": "Fig. 8: standard ESC, first 80 s: every pursuer pair attracts from t = 0, so the "
    "pursuers first gather (pairs at 5 m within about 20 s, Fig. 10s) and then follow the evader "
    "together; right: the three pursuers around the evader over the last 10 % of the 2,500 s run, "
    "on the analytic radius (dash-dot) just inside δ_it (dashed).",
    "fig09": "Fig. 9: modified ESC, first 80 s: pairs farther apart than d_range = 7.2 m ignore each "
    "other, so each pursuer closes on the evader on its own and a pair locks at 5 m only once it is "
    "within range; right: the settled triangle at the end of the run, on the analytic radius.",
    "fig10": "Fig. 10: modified ESC, pursuer-pursuer distances (centre to centre): pairs 0-1 and 1-2 "
    "lock at δ_ij when they come within d_range (left), pair 0-2 only much later (right); the "
    "enlarged end shows all three at the analytic equilibrium, {pp_an} m.",
    "fig11": "Fig. 11: modified ESC, pursuer-evader distances: they fall from 19-25 m and settle at "
    "the analytic radius (dash-dot, {pe_an} m) rather than the desired δ_it = 3 m (dashed), see the "
    "enlarged end; the step in the long run is pair 0-2 coming within sensing range.",
    "fig10s": "Fig. 10 with the standard ESC (not in the paper): pursuer-pursuer distances for "
    "comparison with Fig. 10; all pairs attract from t = 0.",
    "fig11s": "Fig. 11 with the standard ESC (not in the paper): pursuer-evader distances for "
    "comparison with Fig. 11.",
    "a_C": "Fig. {n}a: robot paths over the obstacles (discs of radius 1 m, dashed safe distance "
    "δ_ik = 8 m, dotted detection range r_obs = 7.55 m, nearly the same circle); right: enlarged view "
    "of the obstacles some pursuer came within r_obs of, where the obstacle term acts (#k: the "
    "obstacle's index in the scenario file); loops are "
    "marked where a pursuer's heading turns a full circle within 10 s.",
    "b_C": "Fig. {n}b: distance of each pursuer to the evader (centre to centre), against the desired "
    "δ_it, the analytic equilibrium and contact.",
    "c_C": "Fig. {n}c: distance of each pursuer pair (centre to centre), against δ_ij, the analytic "
    "equilibrium and contact (two body radii, 0.6 m).",
    "d_C": "Fig. {n}d: each pursuer's distance to the nearest obstacle centre over the whole run "
    "(left) and enlarged around the closest approaches (right, the paper's enlarged view), against "
    "δ_ik, r_obs and contact (obstacle radius + body radius).",
    "e_C": "Fig. {n}e (not in the paper): the three minimum distances (centre to centre) over the "
    "ensemble of jittered starts (median, 10-90 % band and range) with the nominal game and the paper's minima "
    "marked: how far the paper's single run can be trusted where the game is chaotic.",
}


def figure_note(name: str, values: dict | None = None) -> str:
    """The report's sentence for figure file ``name`` ("" if none); ``values`` fill it in."""
    key = name.split("_")[0]
    values = {"pp_an": "–", "pe_an": "–", **(values or {})}
    if key in FIGURE_NOTES:
        return FIGURE_NOTES[key].format(**values)
    if key[:5] in ("fig12", "fig13"):
        return FIGURE_NOTES.get(f"{key[5:]}_C", "").format(n=key[3:5], **values)
    return ""


def _figure_lines(names: list[str], values: dict | None = None) -> list[str]:
    out = []
    for f in names:
        out += [f"![{f}]({f})", ""]
        note = figure_note(f, values)
        if note:
            out += [f"*{note}*", ""]
    return out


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


def _equal_gains_rows(b: dict, pb: dict) -> list[str]:
    if "equal_gains" not in b:
        return []
    eg = b["equal_gains"]
    k = f"K_at = K_aa = {_fmt(eg['k_at'])}"
    return [
        _row(f"analytic equilibrium pursuer-pursuer (m), {k}", pb["final_pursuer_pursuer_m"], eg["analytic_pursuer_pursuer_m"]),
        _row(f"analytic equilibrium pursuer-evader (m), {k}", pb["final_pursuer_evader_m"], eg["analytic_pursuer_evader_m"]),
        _row(f"simulated final pursuer-pursuer (m), mean of pairs, {k}", pb["final_pursuer_pursuer_m"], eg["mean_final_pursuer_pursuer_m"]),
        _row(f"simulated final pursuer-evader (m), mean of pursuers, {k}", pb["final_pursuer_evader_m"], eg["mean_final_pursuer_evader_m"]),
    ]  # fmt: skip


def _equal_gains_text(b: dict) -> list[str]:
    if "equal_gains" not in b:
        return []
    eg = b["equal_gains"]
    settle = eg["settling_time_s"]
    return [
        "The paper's B numbers are the equilibrium of K_at = K_aa, not of Table IV's "
        f"K_at = {_fmt(eg['table_iv_k_at'])}: with equal gains the analytic "
        f"equilibrium is {eg['analytic_pursuer_pursuer_m']:.4f} / "
        f"{eg['analytic_pursuer_evader_m']:.4f} m (the paper's 5.032 / 2.905 to every "
        f"printed digit), and the simulated game with K_at = K_aa = {_fmt(eg['k_at'])} stays "
        f"within {100 * eg['settling_tolerance']:g} % of it from "
        f"{'–' if settle is None else _fmt(settle)} s on. Table IV's gains settle at "
        f"{b['modified']['analytic_pursuer_pursuer_m']:.4f} / "
        f"{b['modified']['analytic_pursuer_evader_m']:.4f} m instead.",
        "",
    ]


def _true_limit(sp: dict) -> str:
    """The robots' true speed limit of a ``pursuer_speed`` dict, in words."""
    wheel = sp.get("wheel_speed_limit_rad_s")
    if wheel is None:
        return "no true speed limit (actuation.wheel_speed_limit = inf, the paper's model)"
    return (
        f"the true speed limit (actuation.wheel_speed_limit) is {_fmt(wheel)} rad/s per "
        f"wheel, a top speed of {_fmt(sp['top_speed_m_s'])} m/s"
    )


def _ensemble_lines(c: dict, pc: dict) -> list[str]:
    lines = []
    if "pursuer_speed" in c:
        sp = c["pursuer_speed"]
        lines += [
            f"Speeds (nominal game; limits used: {sp['limits_used']}): the command limit "
            f"(robot.speed_limit) caps the ESC command at "
            f"{_fmt(sp['speed_limit_m_s'])} m/s (commands at the limit for "
            f"{_fmt(sp['time_at_limit_s'])} pursuer-seconds); {_true_limit(sp)}; the "
            f"pursuers reach up to "
            f"{_fmt(sp['max_speed_m_s'])} m/s (faster than the command limit for "
            f"{_fmt(sp['time_above_limit_s'])} pursuer-seconds; fastest at "
            f"{_fmt(sp['max_speed_t_s'])} s), median {_fmt(sp['median_speed_m_s'])} m/s. "
            f"The turn-rate limit caps the autopilot's omega_c at "
            f"{_fmt(sp['turn_rate_limit_rad_s'])} rad/s; the pursuers turn at up to "
            f"{_fmt(sp['max_turn_rate_rad_s'])} rad/s.",
            "",
        ]
    if "ensemble" in c:
        lines += markdown_table(c, c["ensemble"], pc, paper_contact="0 (no collision)")
    return lines


#: The report's section headings (the summary links to them).
HEADINGS = {
    "A": "A. Modified BC with a moving waypoint (Section III.A, Table III, Figs. 5-7)",
    "B": "B. Standard vs modified ESC (Section III.B, Table IV, Figs. 8-11)",
    "C1": "C1. Pursuit-evasion game, scenario 1 (Section III.C, Tables V-VI, Fig. 12)",
    "C2": "C2. Pursuit-evasion game, scenario 2 (Section III.C, Tables V-VII, Fig. 13)",
}


def anchor(heading: str) -> str:
    """The link target of a Markdown heading as GitHub and mkdocs make it (lower case,
    punctuation dropped, spaces to hyphens)."""
    kept = "".join(ch for ch in heading.lower() if ch.isalnum() or ch in " -_")
    return "#" + kept.replace(" ", "-")


def _rel(ours, paper) -> float:
    """The relative difference of ``ours`` from ``paper`` (%)."""
    return 100.0 * (float(ours) - float(paper)) / float(paper)


def _link(name: str) -> str:
    return f"[{name}]({anchor(HEADINGS[name])})"


def _verdict(pct: list[float], within: float, plural: bool = False) -> str:
    """The verb: reproduces if every relative difference ``pct`` (%) is within ``within`` %."""
    if max(map(abs, pct)) <= within:
        return "reproduce" if plural else "reproduces"
    return "do not reproduce" if plural else "does not reproduce"


def summary_lines(metrics: dict, within: float = 5.0) -> list[str]:
    """The report's opening verdict in words, each number and word computed from
    ``metrics``: a quantity "reproduces" where ours is within ``within`` % of the paper's.

    In the paper's experiments: A's settling times reproduce, B's formation with the
    equal gains, C's final formation; C's pursuer-obstacle minima do not, and C2's jittered
    ensemble touches where the paper says "no collision"."""
    paper = metrics["paper"]
    out = []
    if "A" in metrics:
        a, pa = metrics["A"], paper["A"]
        st = [_rel(a[f"settling_time_{k}_s"], pa[f"settling_time_{k}_s"]) for k in "xy"]
        ms = [_rel(a[f"mse_{k}"], pa[f"mse_{k}"]) for k in "xy"]
        out.append(
            f"- **{_link('A')}: the settling times {_verdict(st, within, True)}** (mean settling "
            f"time x {st[0]:+.1f} %, y {st[1]:+.1f} % from the paper's); the steady-state "
            f"mean-square errors {_verdict(ms, within, True)} (x {ms[0]:+.1f} %, y {ms[1]:+.1f} %: "
            f"{_fmt(a['mse_x'])} and {_fmt(a['mse_y'])} m²/s² against {_fmt(pa['mse_x'])} and "
            f"{_fmt(pa['mse_y'])})."
        )
    if "B" in metrics:
        b, pb = metrics["B"], paper["B"]["modified"]
        pair = ("pursuer_pursuer", "pursuer_evader")
        t4 = [_rel(b["modified"][f"analytic_{k}_m"], pb[f"final_{k}_m"]) for k in pair]
        text = (
            f"- **{_link('B')}**: with Table IV's gains the formation's equilibrium "
            f"{_verdict(t4, within)} the paper's {_fmt(pb['final_pursuer_pursuer_m'])} / "
            f"{_fmt(pb['final_pursuer_evader_m'])} m ({t4[0]:+.1f} % / {t4[1]:+.1f} %)"
        )
        if "equal_gains" in b:
            eg = b["equal_gains"]
            e = [_rel(eg[f"mean_final_{k}_m"], pb[f"final_{k}_m"]) for k in pair]
            text += (
                f"; with the equal gains K_at = K_aa = {_fmt(eg['k_at'])}, of which the "
                f"paper's numbers are the equilibrium, the simulated game **{_verdict(e, within)}"
                f"** them ({eg['mean_final_pursuer_pursuer_m']:.4f} / "
                f"{eg['mean_final_pursuer_evader_m']:.4f} m, {e[0]:+.1f} % / {e[1]:+.1f} %)"
            )
        out.append(text + ".")
    games = [n for n in ("C1", "C2") if n in metrics]
    if games:
        final = [
            _rel(float(np.mean(metrics[n][f"final_{k}_m"])), paper[n][f"final_{k}_m"])
            for n in games
            for k in ("pursuer_pursuer", "pursuer_evader")
        ]
        obst = {n: _rel(metrics[n]["min_pursuer_obstacle_m"], paper[n]["min_pursuer_obstacle_m"]) for n in games}  # fmt: skip
        text = (
            f"- **{' and '.join(map(_link, games))}: the final formation "
            f"{_verdict(final, within)}** (mean final distances at most {max(map(abs, final)):.1f} % "
            f"from the paper's ≈ 5 / ≈ 3 m); **the closest pursuer-obstacle distance "
            f"{_verdict(list(obst.values()), within)}** ("
            + ", ".join(f"{obst[n]:+.0f} % in {n}" for n in games)
            + ")"
        )
        outside = []  # the paper's value beyond the ensemble, on the side of the nominal game
        for n in games:
            e = metrics[n].get("ensemble", {}).get("min_pursuer_obstacle_m")
            if e is None or e["p10"] is None or abs(obst[n]) <= within:
                continue
            pv = paper[n]["min_pursuer_obstacle_m"]
            if (obst[n] > 0 and pv < e["p10"]) or (obst[n] < 0 and pv > e["p90"]):
                outside.append(n)
        if outside:
            runs = metrics[outside[0]]["ensemble"]["runs"]
            text += (
                ": systematic, not chaotic (the paper's value lies beyond the 10th-90th "
                f"percentiles of the {runs} jittered games in {' and '.join(outside)}; the "
                "paper's pursuers passed the obstacles while still far from the evader, "
                "docs/interpretation.md, section 7)"
            )
        others = [
            f"{n} {label} {_rel(metrics[n][f'min_{k}_m'], paper[n][f'min_{k}_m']):+.0f} %"
            for n in games
            for k, label in (("pursuer_pursuer", "pursuer-pursuer"), ("pursuer_evader", "pursuer-evader"))
        ]  # fmt: skip
        out.append(text + f". The other closest distances: {', '.join(others)}.")
    for n in games:
        c = metrics[n]
        e = c.get("ensemble")
        if e is None or not e["contact_rate"]:
            continue
        lo, hi = e["contact_rate_ci95"]
        hits = round(e["contact_rate"] * e["runs"])
        kinds = ", ".join(f"{v} {k.replace('_', '-')}" for k, v in e["contacts"].items() if v)
        nominal = "touches too" if c["collision"] else "has no contact"
        out.append(
            f'- **{_link(n)}: the paper\'s "no collision" does not hold for jittered starts**: '
            f"the nominal game {nominal}, but {hits} of the {e['runs']} games with starts "
            f"jittered by {e['position_jitter_m'] * 1e3:g} mm touch "
            f"({100 * e['contact_rate']:.1f} %, 95 % interval {100 * lo:.1f}-{100 * hi:.1f} %; "
            f"{kinds}): the game is sensitive to its start (docs/interpretation.md, sections 5 "
            "and 7)."
        )
    if not out:
        return []
    return [
        "## Summary",
        "",
        f'Ours "reproduces" a number of the paper where it is within {within:g} % of it.',
        "",
        *out,
        "",
        "The choices behind each number, and the command that remakes it, are in "
        "`docs/interpretation.md`.",
        "",
    ]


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
        f"limits on the commands: speed {esc_robot.speed_limit:g} m/s (the ESC command), turn rate "
        f"{esc_robot.turn_rate_limit:g} rad/s (the autopilot's omega_c) in B and C (not in the "
        "paper, see the interpretation notes; they cap commands, not the robots: the robots' "
        "true speed limit, actuation.wheel_speed_limit, and the speeds they reach are under "
        "C1 and C2); "
        "the scenario files are `mesc/scenarios/*.toml`.",
        "",
        *summary_lines(metrics),
    ]
    if "A" in metrics:
        a, pa = metrics["A"], paper["A"]
        lines += [
            f"## {HEADINGS['A']}",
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
        lines += _figure_lines(figs.get("A", []))
    if "B" in metrics:
        b, pb = metrics["B"], paper["B"]["modified"]
        mod, std = b["modified"], b["standard"]
        lines += [
            f"## {HEADINGS['B']}",
            "",
            "| quantity | paper | ours (modified) | difference |",
            "|---|---|---|---|",
            _row("equilibrium pursuer-pursuer distance (m), mean of pairs", pb["final_pursuer_pursuer_m"], float(np.mean(mod["final_pursuer_pursuer_m"]))),
            _row("equilibrium pursuer-evader distance (m), mean of pursuers", pb["final_pursuer_evader_m"], float(np.mean(mod["final_pursuer_evader_m"]))),
            _row("analytic equilibrium pursuer-pursuer (m)", pb["final_pursuer_pursuer_m"], mod["analytic_pursuer_pursuer_m"]),
            _row("analytic equilibrium pursuer-evader (m)", pb["final_pursuer_evader_m"], mod["analytic_pursuer_evader_m"]),
            *_equal_gains_rows(b, pb),
            "",
            *_equal_gains_text(b),
            "| game | final pursuer-pursuer (m) | final pursuer-evader (m) | min pursuer-pursuer (m @ s) | min pursuer-evader (m @ s) | duration (s) |",
            "|---|---|---|---|---|---|",
        ]  # fmt: skip
        for kind, g in (("standard", std), ("modified", mod)):
            lines.append(
                f"| {kind} | {_fmt(g['final_pursuer_pursuer_m'])} | {_fmt(g['final_pursuer_evader_m'])} | "
                f"{_fmt(g['min_pursuer_pursuer_m'])} @ {_fmt(g['min_pursuer_pursuer_t_s'])} | "
                f"{_fmt(g['min_pursuer_evader_m'])} @ {_fmt(g['min_pursuer_evader_t_s'])} | {_fmt(g['duration_s'])} |"
            )
        if "ensemble" in b:
            lines += ["", "Modified ESC, nominal game and ensemble:", ""]
            lines += markdown_table(mod, b["ensemble"], None)
        an = {"pp_an": _fmt(mod.get("analytic_pursuer_pursuer_m")), "pe_an": _fmt(mod.get("analytic_pursuer_evader_m"))}  # fmt: skip
        lines += [""] + _figure_lines(figs.get("B", []), an)
    for name in ("C1", "C2"):
        if name not in metrics:
            continue
        c, pc = metrics[name], paper[name]
        lines += [
            f"## {HEADINGS[name]}",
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
        lines += _ensemble_lines(c, pc)
        lines += _figure_lines(figs.get(name, []))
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
    ensemble: EnsembleSpec | None = EnsembleSpec(),  # noqa: B008 (frozen)
) -> dict:
    """Run experiments and write ``out/metrics.json``, figures and ``out/report.md``.

    Returns the metrics dictionary.  ``out`` is replaced as a whole only once everything
    has been written.  ``ensemble`` sets the jittered ensembles run beside B, C1 and C2
    (:mod:`mesc.ensemble`; ``None``: none).
    """
    if model not in MODELS:
        raise ParameterError(f"`model` must be one of {', '.join(MODELS)}, got {model!r}")
    for name in experiments:
        if name not in EXPERIMENTS:
            raise ParameterError(
                f"`experiment` must be one of {', '.join(EXPERIMENTS)} or 'all', got {name!r}"
            )
    settings = ExperimentSettings(model=model, ensemble=ensemble)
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
