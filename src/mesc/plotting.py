"""Figures equivalent to the paper's Figs. 5-13, and the animation of a game.

Every function is a function of a :class:`~mesc.engine.Result` (nothing here runs inside
the simulation loop); matplotlib is imported lazily with the Agg backend and figures are
returned, never shown.  Each figure frames the data that matters, carries a complete legend
(robots by role and index, obstacles with radius, ranges, start/end markers), reference
lines (desired, analytic equilibrium, contact) and a one-line caption stating what is
measured.  Above a handful of robots, distance plots show the minimum, median and band over
robots instead of one line each, so figure time and memory grow linearly with the team.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .params import ROW

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from .engine import Result

#: Up to this many curves a distance plot draws one line each; above, min/median/band.
HANDFUL = 6
#: Points per curve kept in figures (longer series are decimated evenly).
MAX_POINTS = 4000
#: A path panel keeps x and y to the same scale up to this ratio of its data's sides.
MAX_ASPECT = 6.0


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _colors(result: Result, b: int = 0) -> list[str]:
    from .envs.render import robot_colors

    n_p = result.batch.n_pursuers
    group = None
    if result.group_final is not None:
        group = result.group_final[b]
    return robot_colors(n_p, result.batch.n_robots - n_p, group)


def _is_autopilot(result: Result, b: int) -> bool:
    sc = None if result.batch.scenarios is None else result.batch.scenarios[b]
    return sc is not None and sc.kind == "autopilot"


def robot_label(result: Result, r: int, b: int = 0) -> str:
    """Name of robot ``r`` in figures: its name in the batch (``"pursuer 0"``, ...;
    ``"robot"`` in an autopilot test, see :attr:`mesc.world.Scenario.robot_names`), the
    same as in ``trajectory.nc`` and the replay."""
    return result.batch.names[r]


def _caption(fig, text: str) -> None:
    """A one-line (wrapped) caption under the figure; the layout leaves room for it."""
    lines = textwrap.wrap(text, int(fig.get_figwidth() * 15))
    h = (0.16 * len(lines) + 0.08) / fig.get_figheight()
    fig.text(0.5, 0.012, "\n".join(lines), ha="center", va="bottom", fontsize=8.5, style="italic", color="0.25")  # fmt: skip
    fig.get_layout_engine().set(rect=(0, h, 1, 1 - h))


def _keep(n: int, max_points: int = MAX_POINTS) -> slice:
    return slice(None, None, max(1, int(math.ceil(n / max_points))))


def analytic_equilibrium(result: Result, b: int = 0) -> tuple[float | None, float | None]:
    """Analytic (pursuer-pursuer, pursuer-evader) equilibrium distances (m) of game ``b``.

    :func:`mesc.esc.formation_equilibrium` for the largest group, for the paper's standard
    and modified laws and groups of at most :data:`HANDFUL` pursuers (a regular polygon);
    ``(None, None)`` otherwise.
    """
    from .esc import formation_equilibrium

    n_p = result.batch.n_pursuers
    sc = result.scenario(b)
    if n_p == 0 or sc is None or sc.controller.kind not in ("standard", "modified"):
        return None, None
    esc = sc.controller
    group = result.group_final[b]
    n = int(np.bincount(group, minlength=1).max())
    if n > HANDFUL:
        return None, None
    side, radius = formation_equilibrium(n, esc)
    ok = [x if x is not None and math.isfinite(x) else None for x in (side, radius)]
    return (ok[0] if n > 1 else None), ok[1]


def _frame(ax, pts, pad: float = 0.06, min_span: float = 4.0) -> bool:
    """Limits that contain every finite point of ``pts`` (N, 2), padded.

    Equal aspect unless the data are more than :data:`MAX_ASPECT` times wider than high (or
    the reverse); returns whether the aspect is equal.
    """
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if not pts.size:
        return False
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, min_span)
    c = (lo + hi) / 2
    half = span / 2 * (1 + 2 * pad)
    ax.set_xlim(c[0] - half[0], c[0] + half[0])
    ax.set_ylim(c[1] - half[1], c[1] + half[1])
    ratio = span[0] / span[1]
    if 1 / MAX_ASPECT <= ratio <= MAX_ASPECT:
        ax.set_aspect("equal", adjustable="box")
        return True
    return False


# ------------------------------------------------------------------ experiment A


def plot_path_vs_waypoint(result: Result, robot: int = 0, b: int = 0) -> Figure:
    """Fig. 5: robot path over the path of its moving waypoint (eq. 19-20).

    The waypoint is ``(x, y) + k_way T v_cmd``: where the command changes (a row of Table
    III) it jumps to ``k_way T`` times the new command ahead of the robot, which draws the
    spurs at the corners; the numbers mark the segment starts.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 6.5), layout="constrained")
    keep = _keep(len(result.t), 20000)
    pos = result.state[b, keep, robot, :2]
    wp = result.waypoints()[b, keep, robot]
    kwt = float(result.batch.params[b, ROW.k_way] * result.batch.simulation.dt)
    name = robot_label(result, robot, b)
    ax.plot(wp[:, 0], wp[:, 1], color="tab:orange", lw=3, alpha=0.6, label="waypoint, eq. (19-20)")
    ax.plot(pos[:, 0], pos[:, 1], color="tab:blue", lw=1.2, label=f"{name} (centre)")
    ax.plot(*pos[0], "o", color="k", ms=6, mfc="none", label="start")
    ax.plot(*pos[-1], "s", color="k", ms=6, mfc="none", label="end")
    n_p = result.batch.n_pursuers
    e = robot - n_p
    if 0 <= e < result.batch.sched_t.shape[1]:
        starts = result.batch.sched_t[b, e, : result.batch.sched_n[b, e]]
        t_full = result.t
        for s, t0 in enumerate(starts[1:], 2):
            k = int(np.searchsorted(t_full, t0 - 1e-9))
            if k < len(t_full):
                xy = result.state[b, k, robot, :2]
                ax.annotate(
                    str(s), xy, xytext=(4, 4), textcoords="offset points", fontsize=7, color="0.3"
                )
        ax.plot([], [], " ", label="2, 3, ...: start of Table III row")
    ax.plot(
        [],
        [],
        " ",
        label=f"spurs: waypoint jumps {kwt:g} s x the new command ahead",
    )
    _frame(ax, np.concatenate([pos, wp]))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    # above the axes: inside, any corner covers part of the closed path (rows 8-9)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside upper center", ncols=3, fontsize=8)
    ax.set_title("Fig. 5: modified BC with a moving-point waypoint")
    _caption(
        fig,
        f"Path of the {name}'s centre and of its waypoint (x, y) + k_way T v_cmd "
        f"(k_way T = {kwt:g} s); spurs at the corners are the waypoint jumping with each "
        "new command, not the robot.",
    )
    return fig


def plot_velocity_tracking(result: Result, axis: str, robot: int = 0, b: int = 0) -> Figure:
    """Figs. 6-7: robot earth-frame velocity on one axis against the commanded one.

    The point-target autopilot cruises at ``k1 k_way T`` times the command (0.985 with the
    paper's gains, docs/interpretation.md section 2): the thin line and the inset show it,
    so the gap of the plateaus is not read as a steady-state error.
    """
    plt = _plt()
    if axis not in ("x", "y"):
        from .errors import ParameterError

        raise ParameterError(f"`axis` must be 'x' or 'y', got {axis!r}")
    st = result.states()
    k = 0 if axis == "x" else 1
    p = result.batch.params[b]
    cruise = float(p[ROW.k1] * p[ROW.k_way] * result.batch.simulation.dt)
    keep = _keep(len(result.t), 20000)
    t = result.t[keep]
    cmd = result.command[b, keep, robot, k]
    vel = st["v" + axis][b, keep, robot]
    name = robot_label(result, robot, b)
    fig, (ax, ins) = plt.subplots(
        1, 2, figsize=(12, 4.8), layout="constrained", gridspec_kw={"width_ratios": [3, 1]}
    )
    ax.plot(t, cmd, color="tab:orange", lw=2.2, label=f"command v_{axis} (Table III)")
    ax.plot(
        t,
        cruise * cmd,
        color="tab:green",
        lw=3,
        alpha=0.45,
        label=f"{cruise:.3f} x command (cruise)",
    )
    ax.plot(t, vel, color="tab:blue", lw=1, label=f"{name} v_{axis}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"v_{axis} (m/s)")
    ax.grid(True, alpha=0.3)
    ax.set_xlim(t[0], t[-1])
    # "best": a fixed corner hides a plateau (the first one of Fig. 6, the one enlarged)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(f"Fig. {6 if axis == 'x' else 7}: robot velocity on the {axis}-axis (earth frame)")
    # inset: the end of the plateau with the largest command
    big = int(np.argmax(np.abs(cmd)))
    if abs(cmd[big]) > 0:
        same = np.flatnonzero(np.abs(cmd - cmd[big]) > 1e-9)
        after = same[same > big]
        end = int(after[0]) if after.size else len(t)
        before = same[same < big]
        start = int(before[-1]) + 1 if before.size else 0
        a = start + (end - start) // 2
        ins.plot(t[a:end], cmd[a:end], color="tab:orange", lw=2.2)
        ins.plot(t[a:end], cruise * cmd[a:end], color="tab:green", lw=3, alpha=0.45)
        ins.plot(t[a:end], vel[a:end], color="tab:blue", lw=1)
        lo = min(cruise * cmd[big], cmd[big])
        hi = max(cruise * cmd[big], cmd[big])
        gap = hi - lo
        ins.set_ylim(lo - 1.5 * gap, hi + 1.5 * gap)
        ins.grid(True, alpha=0.3)
        ins.set_xlabel("time (s)")
        ins.set_title(
            f"enlarged plateau (t = {t[a]:.0f}-{t[end - 1]:.0f} s):\n"
            f"{100 * (1 - cruise):.1f} % below the command",
            fontsize=9,
        )
        # the box only: connectors to the panel beside it would cross the main plot's data
        (x0, x1), (y0, y1) = ins.get_xlim(), ins.get_ylim()
        ax.indicate_inset((x0, y0, x1 - x0, y1 - y0), edgecolor="0.5")
    else:
        ins.set_visible(False)
    _caption(
        fig,
        f"Earth-frame velocity of the {name} (from its state) against the commanded velocity "
        f"(m/s); plateaus sit at k1 k_way T = {cruise:.3f} of the command because the "
        "waypoint is a point target (docs/interpretation.md section 2), not a steady-state error.",
    )
    return fig


# ------------------------------------------------------------------ trajectories


def _obstacle_handles(ax, result: Result, b: int, t_end: float, plt, with_ranges: bool = True):
    batch = result.batch
    p = batch.params[b]
    handles: list[Line2D] = []
    n_o = batch.obs_pos.shape[1]
    if not n_o:
        return handles
    dik, robs = float(p[ROW.delta_ik]), float(p[ROW.r_obs])
    for k in range(n_o):
        c = batch.obs_pos[b, k]
        ax.add_patch(plt.Circle(c, batch.obs_radius[b, k], color="0.35", zorder=2))
        if with_ranges:
            ax.add_patch(plt.Circle(c, dik, fill=False, ls="--", lw=0.7, color="0.6"))
            if math.isfinite(robs):  # (inf: every obstacle detected, no circle)
                ax.add_patch(plt.Circle(c, robs, fill=False, ls=":", lw=1.0, color="0.1"))
        path = result.obstacles[b, result.t <= t_end + 1e-9, k]
        if len(path) and np.any(path != path[0]):  # as the motion stage moved it
            ax.plot(path[:, 0], path[:, 1], color="0.5", lw=0.8)
    from matplotlib.lines import Line2D

    radii = np.unique(np.round(batch.obs_radius[b], 6))
    rtxt = ", ".join(f"{r:g}" for r in radii)
    moves = result.obstacles[b]
    moving = bool(len(moves) and np.any(moves != moves[:1]))
    where = " at t = 0" if moving else ""
    handles.append(
        Line2D(
            [],
            [],
            ls="",
            marker="o",
            ms=8,
            color="0.35",
            label=f"obstacle{where} (radius {rtxt} m)",
        )
    )
    if with_ranges:
        handles.append(
            Line2D([], [], ls="--", lw=0.7, color="0.6", label=f"safe distance δ_ik = {dik:g} m")
        )
        if math.isfinite(robs):
            handles.append(
                Line2D([], [], ls=":", lw=1.0, color="0.1", label=f"detection r_obs = {robs:g} m")
            )
    if moving:
        handles.append(Line2D([], [], color="0.5", lw=0.8, label="obstacle path"))
    return handles


def _draw_paths(ax, result: Result, b: int, keep, plt, cols, lw_scale: float = 1.0):
    """Robot paths with start/end markers; returns legend handles."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    batch = result.batch
    n_p, n_r = batch.n_pursuers, batch.n_robots
    pos = result.state[b, keep, :, :2]
    handles = []
    if n_p > HANDFUL:
        segs = [pos[:, i] for i in range(n_p)]
        pc = cols[:n_p]
        ax.add_collection(LineCollection(segs, colors=pc, lw=0.6, alpha=0.55, zorder=3))
        ax.scatter(pos[0, :n_p, 0], pos[0, :n_p, 1], s=6, c="none", edgecolors=pc, lw=0.6)
        ax.scatter(pos[-1, :n_p, 0], pos[-1, :n_p, 1], s=6, marker="s", c=pc, zorder=4)
        uniq = list(dict.fromkeys(pc))
        for u in uniq[:6]:
            idx = [i for i in range(n_p) if pc[i] == u]
            txt = (
                f"pursuers ({len(idx)})"
                if len(uniq) == 1
                else f"pursuers of one group ({len(idx)})"
            )
            handles.append(Line2D([], [], color=u, lw=1, label=txt))
    else:
        for i in range(n_p):
            # wider lines for lower indices, drawn first: a path under another shows its edge
            lw = lw_scale * (1.0 + 0.9 * (n_p - 1 - i) / max(1, n_p - 1))
            label = batch.names[i]
            if n_r - n_p > 1 and result.group_final is not None:
                label += f" (ends on {batch.names[n_p + int(result.group_final[b, i])]})"
            (h,) = ax.plot(pos[:, i, 0], pos[:, i, 1], color=cols[i], lw=lw, label=label, zorder=3)
            handles.append(h)
            ax.plot(*pos[0, i], "o", color=cols[i], ms=5, mfc="white", zorder=4)
            ax.plot(*pos[-1, i], "s", color=cols[i], ms=5, zorder=5)
    ev_styles = ("--", "-.", (0, (5, 1, 1, 1)), ":")
    for e in range(n_r - n_p):
        r = n_p + e
        (h,) = ax.plot(
            pos[:, r, 0],
            pos[:, r, 1],
            color=cols[r],
            lw=1.7,
            ls=ev_styles[e % len(ev_styles)],
            label=robot_label(result, r, b),
            zorder=4,
        )
        handles.append(h)
        ax.plot(*pos[0, r], "o", color=cols[r], ms=6, mfc="white", zorder=5)
        ax.plot(*pos[-1, r], "*", color=cols[r], ms=11, mec="k", mew=0.5, zorder=6)
    handles += [
        Line2D([], [], ls="", marker="o", color="k", mfc="white", label="start"),
        Line2D([], [], ls="", marker="s", color="k", label="end (pursuer)"),
    ]
    if n_r > n_p:
        handles.append(Line2D([], [], ls="", marker="*", ms=10, color="k", label="end (evader)"))
    return handles


def _interacting_obstacles(result: Result, b: int, keep) -> tuple[np.ndarray, np.ndarray]:
    """Obstacles some pursuer came within ``r_obs`` of (the obstacle term acted).

    Returns their indices and their centres at the closest approach, (n, 2) (m).
    """
    batch = result.batch
    n_p, n_o = batch.n_pursuers, batch.obs_pos.shape[1]
    if not n_o or not n_p:
        return np.zeros(0, dtype=int), np.zeros((0, 2))
    pos = result.state[b, keep, :n_p, :2]
    robs = float(batch.params[b, ROW.r_obs])
    idx, where = [], []
    for k in range(n_o):
        c = result.obstacles[b, keep, k]
        d = np.linalg.norm(pos - c[:, None, :], axis=-1)
        if d.size and np.isfinite(d).any() and np.nanmin(d) < robs:
            idx.append(k)
            where.append(c[np.nanargmin(np.nanmin(d, axis=1))])
    return np.array(idx, dtype=int), np.array(where).reshape(-1, 2)


def find_loops(result: Result, b: int = 0, window_s: float = 10.0) -> list[tuple]:
    """Pursuers whose heading turns a full circle within ``window_s``: the loops of a path.

    Returns ``(pursuer, t_start, t_end, x, y)`` per looping pursuer: the times (s) the loops
    span and the centre of the tightest one.
    """
    t = result.t
    if t.size < 3 or result.batch.n_pursuers > HANDFUL:
        return []
    w = max(1, int(round(window_s / (t[1] - t[0]))))
    out = []
    for i in range(result.batch.n_pursuers):
        th = result.state[b, :, i, 2]
        ok = np.isfinite(th)
        if ok.sum() <= w:
            continue
        th = np.unwrap(th[ok])
        turn = np.abs(th[w:] - th[:-w])
        k = np.flatnonzero(turn > 2 * np.pi)
        if k.size:
            tt = t[ok]
            best = int(np.argmax(turn))
            idx = np.flatnonzero(ok)[best : best + w]
            x, y = np.nanmean(result.state[b, idx, i, :2], axis=0)
            out.append(
                (i, float(tt[k[0]]), float(tt[min(k[-1] + w, len(tt) - 1)]), float(x), float(y))
            )
    return out


def plot_trajectories(
    result: Result,
    b: int = 0,
    title: str = "Trajectories",
    t_max: float | None = None,
    detail: str | None = "auto",
) -> Figure:
    """Figs. 8, 9, 12a, 13a: pursuer and evader paths, obstacles with radius and ranges.

    Parameters
    ----------
    title : str
        Figure title.
    t_max : float, optional
        Cut the paths at this time (s), as the paper's Figs. 8-9 show the first 80 s.
    detail : {"auto", "obstacles", "formation", None}
        A second panel: ``"obstacles"`` enlarges the obstacles that some pursuer came
        within ``r_obs`` of; ``"formation"`` shows the pursuers around the evader at the end
        of the run (its frame) with the desired and analytic radii; ``"auto"`` picks the
        first if some obstacle acted, else the second where there is one evader.

    Obstacles are discs of their radius, the dashed circle is the safe distance ``delta_ik``
    and the dotted one the detection range ``r_obs`` (eq. 31).  The main panel is framed on
    the robot paths.
    """
    plt = _plt()
    batch = result.batch
    n_p, n_r = batch.n_pursuers, batch.n_robots
    t_end = float(result.t[-1]) if t_max is None else float(t_max)
    mask = np.flatnonzero(result.t <= t_end + 1e-9)
    keep = mask[_keep(len(mask))]
    cols = _colors(result, b)
    pos = result.state[b, keep, :, :2]
    near, near_at = _interacting_obstacles(result, b, keep)
    if detail == "auto":
        detail = "obstacles" if near.size else ("formation" if n_r - n_p == 1 and n_p else None)
    if detail == "obstacles" and not near.size:
        detail = None
    # main panel's shape follows the data
    pts = pos.reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    span = np.maximum(np.ptp(pts, axis=0), 4.0) if pts.size else np.array([1.0, 1.0])
    aspect = float(min(span[0] / span[1], 3.0))
    if aspect >= 1:
        w_main = min(9.0, 5.5 * aspect)
        h = max(3.2, w_main / aspect)
    else:
        h = 6.0
        w_main = max(3.5, h * aspect)
    hd = max(h, 4.2)
    legend_w = 2.3
    if detail:
        fig, (ax, az) = plt.subplots(
            1,
            2,
            figsize=(w_main + hd + legend_w + 0.6, hd + 1.3),
            layout="constrained",
            gridspec_kw={"width_ratios": [w_main, hd]},
        )
    else:
        fig, ax = plt.subplots(figsize=(w_main + legend_w + 0.6, h + 1.3), layout="constrained")
        az = None
    handles = _obstacle_handles(ax, result, b, t_end, plt)
    handles = _draw_paths(ax, result, b, keep, plt, cols) + handles
    equal = _frame(ax, pts)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title(title if equal else f"{title}\n(x and y not to the same scale)")
    note = ""
    if detail == "obstacles":
        _obstacle_handles(az, result, b, t_end, plt)
        _draw_paths(az, result, b, keep, plt, cols)
        c = np.concatenate([batch.obs_pos[b, near], near_at])
        # index labels (the order of the scenario file) on the obstacles the title counts;
        # the others in view are drawn unlabelled
        for k in near:
            xy = batch.obs_pos[b, k]
            r_k = float(batch.obs_radius[b, k])
            az.annotate(
                f"#{k}",
                (xy[0], xy[1] - r_k),
                xytext=(0, -2),
                textcoords="offset points",
                ha="center",
                va="top",
                fontsize=7,
                color="0.3",
                annotation_clip=True,
            )
        moved = np.linalg.norm(near_at - batch.obs_pos[b, near], axis=1) > 1e-6
        for k, xy in zip(near[moved], near_at[moved], strict=True):
            az.add_patch(plt.Circle(xy, batch.obs_radius[b, k], color="0.35", alpha=0.35, ls="--"))
            az.annotate(
                f"#{k} closest approach",
                xy,
                xytext=(6, -10),
                textcoords="offset points",
                fontsize=7,
            )
        dik = float(batch.params[b, ROW.delta_ik])
        box = np.concatenate([near_at - dik - 2, near_at + dik + 2]) if near_at.size else c
        _frame(az, box, pad=0.0)
        ax.indicate_inset_zoom(az, edgecolor="0.4")
        named = ", ".join(f"#{k}" for k in near)
        plural = "obstacle" if near.size == 1 else "obstacles"
        az.set_title(
            f"enlarged: the {near.size} {plural} a pursuer came within r_obs of ({named})",
            fontsize=10,
        )
        az.grid(True, alpha=0.3)
        az.set_xlabel("x (m)")
        note = "; right: enlarged view where the obstacle term acts (#k: obstacle index in the scenario file)"
    elif detail == "formation":
        ev = n_p
        settle = result.t >= 0.9 * result.t[-1]
        rel = result.state[b, settle, :n_p, :2] - result.state[b, settle, ev : ev + 1, :2]
        rel = rel[_keep(len(rel))]
        side, radius = analytic_equilibrium(result, b)
        dit = float(batch.params[b, ROW.delta_it])
        from matplotlib.lines import Line2D

        az.add_patch(plt.Circle((0, 0), dit, fill=False, ls="--", color="k", lw=0.8))
        hz = [Line2D([], [], ls="--", color="k", lw=0.8, label=f"desired δ_it = {dit:g} m")]
        if radius is not None:
            az.add_patch(plt.Circle((0, 0), radius, fill=False, ls="-.", color="tab:purple"))
            hz.append(
                Line2D([], [], ls="-.", color="tab:purple", label=f"analytic r = {radius:.3f} m")
            )
        if n_p <= HANDFUL:
            for i in range(n_p):
                az.plot(rel[:, i, 0], rel[:, i, 1], color=cols[i], lw=0.8)
                az.plot(*rel[-1, i], "s", color=cols[i], ms=5)
        else:
            from matplotlib.collections import LineCollection

            trails = [rel[:, i] for i in range(n_p)]
            az.add_collection(LineCollection(trails, colors=cols[:n_p], lw=0.5, alpha=0.5))
            az.scatter(rel[-1, :, 0], rel[-1, :, 1], s=8, marker="s", c=cols[:n_p])
        if 2 < n_p <= HANDFUL:
            order = np.argsort(np.arctan2(rel[-1, :, 1], rel[-1, :, 0]))
            ring = rel[-1, np.r_[order, order[:1]]]
            az.plot(ring[:, 0], ring[:, 1], color="0.6", lw=0.6)
            sides = np.linalg.norm(np.diff(ring, axis=0), axis=1)
            txt = f"sides {', '.join(f'{x:.2f}' for x in sides)} m\ndesired δ_ij = {float(batch.params[b, ROW.delta_ij]):g} m"
            if side is not None:
                txt += f", analytic {side:.3f} m"
            az.text(0.02, 0.02, txt, transform=az.transAxes, fontsize=7.5, va="bottom")
        az.plot(0, 0, "*", color=cols[ev], ms=12, mec="k", mew=0.5)
        _frame(az, np.concatenate([rel.reshape(-1, 2), [[-dit, -dit], [dit, dit]]]), pad=0.12)
        az.grid(True, alpha=0.3)
        t0 = float(result.t[settle][0])
        az.set_title(f"formation, last 10 % of the run (t ≥ {t0:g} s; evader at 0)", fontsize=10)
        az.set_xlabel("x - x_evader (m)")
        az.set_ylabel("y - y_evader (m)")
        az.legend(handles=hz, fontsize=8, loc="upper right")
        note = "; right: pursuers relative to the evader over the last part of the run"
    loops = [lp for lp in find_loops(result, b) if lp[1] <= t_end]
    if loops:
        target = az if detail == "obstacles" else ax
        for n, (i, t0, t1, x, y) in enumerate(loops):
            target.annotate(
                f"{batch.names[i]} loops\n(t = {t0:.0f}-{t1:.0f} s)",
                (x, y),
                xytext=(0.03, 0.93 - 0.09 * n),
                textcoords="axes fraction",
                va="top",
                fontsize=7.5,
                color=cols[i],
                arrowprops={"arrowstyle": "->", "color": cols[i], "lw": 0.8},
            )
        note += "; loops: heading turned a full circle within 10 s"
    fig.legend(handles=handles, loc="outside right upper", fontsize=8)
    what = f"first {t_end:g} s" if t_max is not None else f"{t_end:g} s"
    obs_txt = (
        "; obstacles drawn at their radius with the safe distance δ_ik and detection range r_obs"
        if batch.obs_pos.shape[1]
        else ""
    )
    _caption(fig, f"Paths of the robot centres ({what}); o start, s/* end{obs_txt}{note}.")
    return fig


# ------------------------------------------------------------------ distances


def _nearest_fellow(pos: np.ndarray) -> np.ndarray:
    """Per sample, each pursuer's distance to its nearest fellow pursuer: (T, P) from (T, P, 2).

    A k-d tree per sample: time and memory linear in the pursuers (no (P, P) matrix)."""
    from scipy.spatial import cKDTree

    t_n, n = pos.shape[:2]
    out = np.full((t_n, n), np.nan)
    for k in range(t_n):
        p = pos[k]
        if not np.all(np.isfinite(p)):
            continue
        d, _ = cKDTree(p).query(p, k=2)
        out[k] = d[:, 1]
    return out


def distance_curves(result: Result, which: str, b: int = 0, max_points: int = MAX_POINTS) -> dict:
    """The curves a distance figure draws, decimated to ``max_points`` samples.

    Returns
    -------
    dict
        ``t`` (T,), ``curves`` (T, C) and ``labels`` (C,) when there are at most
        :data:`HANDFUL` curves; otherwise ``t`` and ``stats``: ``min``, ``p10``, ``median``,
        ``p90``, ``max`` (T,) over robots, with ``what`` naming the population.  Distances
        are centre to centre (m).  Above a handful of pursuers the pursuer-pursuer
        distances are each pursuer's distance to its nearest fellow (whose minimum is the
        minimum over pairs).
    """
    import itertools

    from .errors import ParameterError

    batch = result.batch
    n_p, n_r = batch.n_pursuers, batch.n_robots
    keep = _keep(len(result.t), max_points)
    t = result.t[keep]
    pos = result.state[b, keep, :, :2]
    names = batch.names
    group = None
    if result.group is not None and result.group.shape[1] == len(result.t):
        group = result.group[b, keep]
    out: dict = {"t": t}
    if which == "pursuer_pursuer":
        pairs = list(itertools.combinations(range(n_p), 2))
        if len(pairs) <= HANDFUL:
            out["curves"] = np.stack(
                [np.linalg.norm(pos[:, i] - pos[:, j], axis=-1) for i, j in pairs], axis=1
            ) if pairs else np.zeros((len(t), 0))  # fmt: skip
            out["labels"] = [f"pursuers {i}-{j}" for i, j in pairs]
            return out
        vals = _nearest_fellow(pos[:, :n_p])
        out["what"] = f"each of {n_p} pursuers' distance to its nearest fellow"
    elif which == "pursuer_evader":
        n_e = n_r - n_p
        pe = np.linalg.norm(pos[:, :n_p, None, :] - pos[:, None, n_p:, :], axis=-1)
        if n_p * n_e <= HANDFUL:
            out["curves"] = pe.reshape(len(t), -1)
            out["labels"] = [
                f"{names[i]} - {names[n_p + e]}" for i in range(n_p) for e in range(n_e)
            ]
            return out
        if group is not None:
            vals = np.take_along_axis(pe, group[:, :, None], axis=2)[:, :, 0]
            chased = "the evader it chases"
        else:
            vals = pe.min(axis=2)
            chased = "its nearest evader"
        if n_p <= HANDFUL:
            out["curves"] = vals
            out["labels"] = [f"{names[i]} to {chased}" for i in range(n_p)]
            return out
        out["what"] = f"each of {n_p} pursuers' distance to {chased}"
    elif which == "nearest_obstacle":
        n_o = batch.obs_pos.shape[1]
        vals = np.full((len(t), n_p), np.inf)
        for k in range(n_o):
            c = result.obstacles[b, keep, k]
            vals = np.minimum(vals, np.linalg.norm(pos[:, :n_p] - c[:, None, :], axis=-1))
        if n_p <= HANDFUL:
            out["curves"] = vals
            out["labels"] = [names[i] for i in range(n_p)]
            return out
        out["what"] = f"each of {n_p} pursuers' distance to its nearest obstacle"
    else:
        raise ParameterError(
            f"`which` must be 'pursuer_pursuer', 'pursuer_evader' or 'nearest_obstacle', got {which!r}"
        )
    with np.errstate(all="ignore"):
        q = np.nanpercentile(vals, [0, 10, 50, 90, 100], axis=1) if vals.size else None
    if q is None:
        q = np.full((5, len(t)), np.nan)
    out["stats"] = dict(zip(("min", "p10", "median", "p90", "max"), q, strict=True))
    return out


def _tail(data: dict, mask) -> dict:
    out = {"t": data["t"][mask]}
    if "curves" in data:
        out.update(curves=data["curves"][mask], labels=data["labels"])
    else:
        out["stats"] = {k: v[mask] for k, v in data["stats"].items()}
    return out


def _draw_curves(ax, data: dict, cols) -> list:
    hs = []
    t = data["t"]
    if "curves" in data:
        n = data["curves"].shape[1]
        for c in range(n):
            lw = 1.0 + 0.9 * (n - 1 - c) / max(1, n - 1)
            (h,) = ax.plot(
                t, data["curves"][:, c], lw=lw, color=cols[c % len(cols)], label=data["labels"][c]
            )
            hs.append(h)
    else:
        s = data["stats"]
        hs.append(
            ax.fill_between(
                t, s["min"], s["max"], color="tab:blue", alpha=0.15, lw=0, label="min-max"
            )
        )
        hs.append(
            ax.fill_between(
                t, s["p10"], s["p90"], color="tab:blue", alpha=0.3, lw=0, label="10-90 %"
            )
        )
        (h,) = ax.plot(t, s["median"], color="tab:blue", lw=1.2, label="median")
        hs.append(h)
        (h,) = ax.plot(t, s["min"], color="navy", lw=0.8, label="minimum")
        hs.append(h)
    return hs  # fmt: skip


def plot_distances(
    result: Result,
    which: str,
    b: int = 0,
    reference: float | None = None,
    title: str | None = None,
    *,
    transient: float | None = None,
) -> Figure:
    """Figs. 10, 11, 12b-d, 13b-d: distances against time.

    Parameters
    ----------
    which : {"pursuer_pursuer", "pursuer_evader", "nearest_obstacle"}
        Which distances to draw: one line per pair / pursuer up to :data:`HANDFUL` curves,
        else the minimum, median and 10-90 % / min-max bands over pursuers.
    reference : float, optional
        The desired distance (``delta_ij`` or ``delta_it``); default from the parameters.
    title : str, optional
        Figure title.
    transient : float, optional
        Length (s) of a left panel on the start of a long run; default 100 s for runs
        longer than 400 s.  ``nearest_obstacle`` instead gets an enlarged panel around the
        closest approach (the paper's "enlarged view").

    Lines: desired distance (dashed), analytic equilibrium of :func:`analytic_equilibrium`
    (dash-dot), contact distance (red, sum of radii).
    """
    plt = _plt()
    data = distance_curves(result, which, b)
    batch = result.batch
    p = batch.params[b]
    body = float(p[ROW.body_radius])
    side, radius = analytic_equilibrium(result, b)
    cols = _colors(result, b)
    refs = []  # (value, style, colour, label)
    if which == "pursuer_pursuer":
        ref = float(p[ROW.delta_ij]) if reference is None else reference
        refs.append((ref, "--", "k", f"desired δ_ij = {ref:g} m"))
        if side is not None:
            refs.append((side, "-.", "tab:purple", f"analytic equilibrium {side:.3f} m"))
        refs.append((2 * body, ":", "tab:red", f"contact 2 r_body = {2 * body:g} m"))
        what = "between pursuers"
    elif which == "pursuer_evader":
        ref = float(p[ROW.delta_it]) if reference is None else reference
        refs.append((ref, "--", "k", f"desired δ_it = {ref:g} m"))
        if radius is not None:
            refs.append((radius, "-.", "tab:purple", f"analytic equilibrium {radius:.3f} m"))
        refs.append((2 * body, ":", "tab:red", f"contact 2 r_body = {2 * body:g} m"))
        several = batch.n_robots - batch.n_pursuers > 1
        what = "between each pursuer and " + ("the evader it chases" if several else "the evader")
    else:
        dik, robs = float(p[ROW.delta_ik]), float(p[ROW.r_obs])
        r_o = float(np.max(batch.obs_radius[b])) if batch.obs_pos.shape[1] else 0.0
        refs.append((dik, "--", "0.6", f"safe distance δ_ik = {dik:g} m"))
        if math.isfinite(robs):
            refs.append((robs, ":", "0.1", f"detection r_obs = {robs:g} m"))
        refs.append(
            (r_o + body, ":", "tab:red", f"contact: obstacle radius + r_body = {r_o + body:g} m")
        )
        what = "from each pursuer to the nearest obstacle"
    t = data["t"]
    long_run = t.size and t[-1] > 400.0
    if transient is None and long_run and which != "nearest_obstacle":
        transient = 100.0
    two = (transient is not None and t.size and t[-1] > transient) or (
        which == "nearest_obstacle" and t.size > 1
    )
    if two:
        fig, (ax0, ax1) = plt.subplots(
            1, 2, figsize=(12.5, 4.6), layout="constrained", gridspec_kw={"width_ratios": [1, 1.4]}
        )
        axes = [ax0, ax1]
    else:
        fig, ax0 = plt.subplots(figsize=(9, 4.6), layout="constrained")
        axes = [ax0]
    handles = []
    for n, ax in enumerate(axes):
        hs = _draw_curves(ax, data, cols)
        rh = [ax.axhline(v, ls=ls, color=c, lw=1.0, label=lab, zorder=1) for v, ls, c, lab in refs]
        if n == 0:
            handles = hs + rh
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
        if t.size > 1:
            ax.set_xlim(t[0], t[-1])
    axes[0].set_ylabel("distance, centre to centre (m)")
    finite = np.concatenate(
        [data["curves"].ravel() if "curves" in data else data["stats"]["max"], [r[0] for r in refs]]
    )
    finite = finite[np.isfinite(finite)]
    top = float(finite.max()) * 1.05 if finite.size else 1.0
    for ax in axes:
        ax.set_ylim(0, top)
    if two and which == "nearest_obstacle":
        # enlarged view around the closest approach (Figs. 12d / 13d)
        lo = data["curves"] if "curves" in data else data["stats"]["min"][:, None]
        low = np.nanmin(np.where(np.isfinite(lo), lo, np.nan), axis=1)
        y_top = max(float(p[ROW.delta_ik]) * 1.5, 2.5 * float(np.nanmin(low)))
        close = np.flatnonzero(low < y_top)
        if close.size:
            pad = 0.05 * (t[-1] - t[0])
            axes[1].set_xlim(max(t[0], t[close[0]] - pad), min(t[-1], t[close[-1]] + pad))
        axes[1].set_ylim(0, y_top)
        axes[1].set_title("enlarged view: close to obstacles", fontsize=10)
        axes[0].set_title("whole run", fontsize=10)
    elif two:
        axes[0].set_xlim(t[0], transient)
        axes[0].set_title(f"first {transient:g} s", fontsize=10)
        axes[1].set_title(f"whole run ({t[-1]:g} s)", fontsize=10)
        # inset: the settled end of the run against the desired and analytic distances
        tail = t >= t[0] + 0.7 * (t[-1] - t[0])
        vals = data["curves"][tail] if "curves" in data else data["stats"]["median"][tail]
        near = [r[0] for r in refs[:-1]]
        pool = np.concatenate([vals[np.isfinite(vals)].ravel(), near])
        if pool.size:
            lo, hi = float(pool.min()), float(pool.max())
            gap = max(hi - lo, 0.05)
            ins = axes[1].inset_axes([0.45, 0.4, 0.52, 0.45])
            _draw_curves(ins, _tail(data, tail), cols)
            for v, ls, c, _ in refs[:-1]:
                ins.axhline(v, ls=ls, color=c, lw=1.0)
            ins.set_ylim(lo - 0.3 * gap, hi + 0.3 * gap)
            ins.set_xlim(t[tail][0], t[-1])
            ins.tick_params(labelsize=7)
            ins.grid(True, alpha=0.3)
            ins.set_title("settled (last 30 %)", fontsize=7)
            axes[1].indicate_inset_zoom(ins, edgecolor="0.5")
    col = {"pursuer_pursuer": 0, "pursuer_evader": 1, "nearest_obstacle": 2}[which]
    m, mt = float(result.minima[b, col]), float(result.minima_t[b, col])
    # the engine's minimum is over every pair: with several evaders, also an evader the
    # pursuer does not chase (then below every curve drawn)
    closest_note = (
        " (any pair)" if which == "pursuer_evader" and batch.n_robots - batch.n_pursuers > 1 else ""
    )
    if math.isfinite(m) and math.isfinite(mt):  # the engine's minimum, over every sample T
        target = axes[1] if (two and which == "nearest_obstacle") else axes[0]
        if two and which != "nearest_obstacle" and transient is not None and mt > transient:
            target = axes[1]
        (h,) = target.plot(
            [mt],
            [m],
            "x",
            color="k",
            ms=8,
            mew=1.5,
            zorder=6,
            clip_on=False,
            label=f"closest: {m:.3f} m at {mt:.2f} s{closest_note}",
        )
        handles.append(h)
    fig.suptitle(title or which.replace("_", "-") + " distance")
    fig.legend(handles=handles, loc="outside right upper", fontsize=8)
    pop = data.get("what")
    extra = f"; bands over {pop}" if pop else ""
    extra = extra.replace("each of ", "the ").replace(
        "pursuers' distance", "pursuers, each one's distance"
    )
    _caption(fig, f"Distance {what}, centre to centre (m){extra}; contact when below the red line.")
    return fig


def game_figures(result: Result, b: int = 0) -> dict[str, Figure]:
    """Figures of game ``b`` keyed by name (what ``mesc run`` writes; nothing is shown).

    An autopilot test (experiment A) gives ``path_vs_waypoint``, ``velocity_x`` and
    ``velocity_y``; a game gives ``trajectories`` and, where they exist,
    ``pursuer_pursuer``, ``pursuer_evader`` and ``nearest_obstacle``.
    """
    sc = None if result.batch.scenarios is None else result.batch.scenarios[b]
    if _is_autopilot(result, b):
        return {
            "path_vs_waypoint": plot_path_vs_waypoint(result, b=b),
            "velocity_x": plot_velocity_tracking(result, "x", b=b),
            "velocity_y": plot_velocity_tracking(result, "y", b=b),
        }
    name = sc.name if sc else "game"
    figs = {"trajectories": plot_trajectories(result, b, title=f"{name}: trajectories")}
    n_p = result.batch.n_pursuers
    if n_p > 1:
        figs["pursuer_pursuer"] = plot_distances(
            result, "pursuer_pursuer", b, title=f"{name}: distance between pursuers"
        )
    if n_p and result.batch.n_robots > n_p:
        figs["pursuer_evader"] = plot_distances(
            result, "pursuer_evader", b, title=f"{name}: distance pursuers-evader"
        )
    if result.batch.obs_pos.shape[1] and n_p:
        figs["nearest_obstacle"] = plot_distances(
            result, "nearest_obstacle", b, title=f"{name}: distance to the nearest obstacle"
        )
    return figs


# ------------------------------------------------------------------ animation


def _windows(pos: np.ndarray, frames: np.ndarray, smooth: int, min_half: float, margin: float):
    """A square window per frame containing every robot, smoothed over ``smooth`` frames."""
    from .envs.render import auto_window

    win = np.array([auto_window(pos[k], min_half, margin) for k in frames])
    if smooth > 1 and len(win) > 1:
        from scipy.ndimage import maximum_filter1d, uniform_filter1d

        c = uniform_filter1d(win[:, :2], smooth, axis=0, mode="nearest")
        hw = maximum_filter1d(win[:, 2], smooth, mode="nearest")
        hw = uniform_filter1d(hw, max(1, smooth // 2), mode="nearest")
        # the smoothed window must still contain every robot
        for n, k in enumerate(frames):
            p = pos[k]
            p = p[np.all(np.isfinite(p), axis=1)]
            need = float(np.max(np.abs(p - c[n]))) + margin if p.size else 0.0
            hw[n] = max(hw[n], need, min_half)
        win = np.column_stack([c, hw])
    return win


def animation_frames(
    result: Result,
    b: int = 0,
    *,
    seconds_per_frame: float | None = None,
    trail_s: float = 20.0,
    view: str = "team",
    max_frames: int = 600,
    size: tuple[int, int] = (480, 480),
    min_half_width: float = 10.0,
    supersample: int = 2,
):
    """Frames of game ``b``: a generator of ``(t, rgb)`` with ``rgb`` (H, W, 3) uint8.

    ``seconds_per_frame`` (simulated s between frames) defaults to 1 s, or more where the
    game would give over ``max_frames`` frames (B's 2,500 s: one frame every 4.2 s), which
    bounds the time and the memory of the GIF writer.  ``view="team"`` (alias ``"follow"``) moves a square window that contains every robot at
    every frame (smoothed zoom); ``"fixed"`` shows the whole game.  Each frame has the
    obstacles with ``delta_ik`` and ``r_obs``, the pursuers' sensing circles (``d_range``,
    modified ESC), trails, a legend, a clock and a scale bar (:func:`mesc.envs.render.render_frame`).
    """
    from .envs.render import render_frame, robot_colors
    from .errors import ParameterError

    if view not in ("team", "follow", "fixed"):
        raise ParameterError(f"`view` must be 'team', 'follow' or 'fixed', got {view!r}")
    if result.t.size < 2:
        raise ParameterError("the result has no recorded trajectory to animate (record_every = 0)")
    if seconds_per_frame is None:
        seconds_per_frame = max(1.0, float(result.t[-1] - result.t[0]) / max(1, max_frames - 1))
    if not (seconds_per_frame > 0):
        raise ParameterError(f"`seconds_per_frame` must be positive, got {seconds_per_frame!r}")
    batch = result.batch
    n_p, n_r = batch.n_pursuers, batch.n_robots
    p = batch.params[b]
    body = float(p[ROW.body_radius])
    d_range = float(np.sqrt(p[ROW.d_range2])) if np.isfinite(p[ROW.d_range2]) else None
    pos = result.state[b, :, :, :2]
    th = result.state[b, :, :, 2]
    dt_rec = float(result.t[1] - result.t[0])
    step = max(1, int(round(seconds_per_frame / dt_rec)))
    frames = np.arange(0, len(result.t), step)
    trail = max(1, int(round(trail_s / dt_rec)))
    tstep = max(1, trail // 60)  # at most ~60 points per trail
    n_o = batch.obs_pos.shape[1]
    ranges: tuple[tuple[float, str], ...] = ()
    if n_o:
        ranges = tuple(
            (r, f"{name} {r:g} m")
            for r, name in ((float(p[ROW.delta_ik]), "δ_ik"), (float(p[ROW.r_obs]), "r_obs"))
            if math.isfinite(r)
        )
    if view == "fixed":
        pts = pos.reshape(-1, 2)
        from .envs.render import auto_window

        win = np.tile(auto_window(pts, min_half_width, 6.0), (len(frames), 1))
    else:
        win = _windows(pos, frames, max(1, int(round(5.0 / (step * dt_rec)))), min_half_width, 4.0)
    grouped = n_r - n_p > 1 and result.group is not None and result.group.shape[1] == len(result.t)
    cols = robot_colors(n_p, n_r - n_p)
    for n, k in enumerate(frames):
        t = float(result.t[k])
        if grouped:
            cols = robot_colors(n_p, n_r - n_p, result.group[b, k])
        obs = result.obstacles[b, k] if n_o else None
        lo = max(0, int(k) - trail)
        img = render_frame(
            pos[k],
            th[k],
            n_p,
            body_radius=body,
            obstacles=obs,
            obstacle_radius=batch.obs_radius[b] if n_o else None,
            window=tuple(win[n]),
            size=size,
            sensing_range=d_range,
            obstacle_ranges=ranges,
            trails=pos[lo : k + 1 : tstep] if k > lo else None,
            colors=cols,
            time=t,
            supersample=supersample,
            evader_label="robot" if _is_autopilot(result, b) else "evader",
        )
        yield t, img


def ffmpeg_path() -> str | None:
    """The ffmpeg executable on the PATH, or None (MP4 needs it; GIF does not)."""
    import shutil

    return shutil.which("ffmpeg")


def animate_game(
    result: Result, path: str | Path | None = None, b: int = 0, *, fps: int = 15, **options
):
    """Animate game ``b`` into ``path``: MP4 (``.mp4``, needs ffmpeg) or GIF (other suffix).

    ``options`` go to :func:`animation_frames` (``seconds_per_frame``, ``trail_s``,
    ``view``, ``size``, ...).  Frames are drawn with Pillow and streamed to the writer (GIF:
    Pillow with one palette per frame; MP4: an ffmpeg pipe), about 10-20 ms a frame.

    Returns
    -------
    pathlib.Path or list of ndarray
        The file written, or the frames when ``path`` is None.
    """
    from .errors import ParameterError

    frames = animation_frames(result, b, **options)
    if path is None:
        return [img for _, img in frames]
    path = Path(path)
    if path.suffix.lower() == ".mp4":
        import subprocess

        exe = ffmpeg_path()
        if exe is None:
            raise ParameterError("MP4 needs ffmpeg on the PATH; write a .gif instead")
        first_t, first = next(frames)
        h, w = first.shape[:2]
        cmd = [
            exe, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
            "-s", f"{w}x{h}", "-r", str(fps), "-i", "-", "-vcodec", "libx264", "-preset", "veryfast",
            "-pix_fmt", "yuv420p", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", str(path),
        ]  # fmt: skip
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE)
        assert proc.stdin is not None  # stdin=PIPE
        try:
            proc.stdin.write(first.tobytes())
            for _, img in frames:
                proc.stdin.write(img.tobytes())
        finally:
            proc.stdin.close()
            rc = proc.wait()
        if rc != 0:
            raise ParameterError(f"ffmpeg failed writing {path} (exit code {rc})")
        return path
    from PIL import Image

    def paletted():
        for _, img in frames:
            yield Image.fromarray(img).quantize(
                colors=128, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE
            )

    seq = paletted()
    first = next(seq)
    first.save(path, save_all=True, append_images=seq, duration=int(round(1000 / fps)), loop=0, optimize=False)  # fmt: skip
    return path
