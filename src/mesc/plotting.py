"""Figures equivalent to the paper's Figs. 5-13.

matplotlib is imported lazily with the Agg backend; every function returns the figure
handle and never shows it.  Nothing here runs inside the simulation loop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .metrics import distance_series
from .params import ROW

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from .engine import Result


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_path_vs_waypoint(result: Result, robot: int = 0, b: int = 0) -> Figure:
    """Fig. 5: robot path over the path of its moving waypoint (eq. 19-20)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    pos = result.state[b, :, robot, :2]
    wp = result.waypoints()[b, :, robot]
    ax.plot(wp[:, 0], wp[:, 1], color="tab:orange", lw=3, alpha=0.6, label="waypoint (eq. 19-20)")
    ax.plot(pos[:, 0], pos[:, 1], color="tab:blue", lw=1.2, label="robot")
    ax.plot(*pos[0], "ko", ms=4, label="start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title("Modified BC with a moving-point waypoint")
    fig.tight_layout()
    return fig


def plot_velocity_tracking(result: Result, axis: str, robot: int = 0, b: int = 0) -> Figure:
    """Figs. 6-7: robot earth-frame velocity on one axis against the commanded one."""
    plt = _plt()
    if axis not in ("x", "y"):
        from .errors import ParameterError

        raise ParameterError(f"`axis` must be 'x' or 'y', got {axis!r}")
    st = result.states()
    k = 0 if axis == "x" else 1
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(
        result.t,
        result.command[b, :, robot, k],
        color="tab:orange",
        lw=2,
        label=f"command v_{axis}",
    )
    ax.plot(result.t, st["v" + axis][b, :, robot], color="tab:blue", lw=1, label=f"robot v_{axis}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"v_{axis} (m/s)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title(f"Robot velocity on the {axis}-axis (earth frame)")
    fig.tight_layout()
    return fig


def plot_trajectories(
    result: Result, b: int = 0, title: str = "Trajectories", t_max: float | None = None
) -> Figure:
    """Figs. 8, 9, 12a, 13a: pursuer and evader paths, obstacles with radius and ranges.

    Obstacles are filled discs of their radius; the dashed circle is the safe distance
    ``delta_ik`` and the dotted one the detection range ``r_obs`` (eq. 31).  ``t_max``
    (s) cuts the paths (long runs).
    """
    plt = _plt()
    batch = result.batch
    n_p = batch.n_pursuers
    keep = slice(None) if t_max is None else result.t <= t_max
    pos = result.state[b, keep, :, :2]
    fig, ax = plt.subplots(figsize=(7.5, 7))
    p = batch.params[b]
    for k in range(batch.obs_pos.shape[1]):
        c = batch.obs_pos[b, k]
        ax.add_patch(plt.Circle(c, batch.obs_radius[b, k], color="0.4", alpha=0.8))
        ax.add_patch(plt.Circle(c, p[ROW.delta_ik], fill=False, ls="--", lw=0.6, color="0.5"))
        ax.add_patch(plt.Circle(c, p[ROW.r_obs], fill=False, ls=":", lw=0.6, color="0.6"))
        path = result.obstacles[b, keep, k]
        if len(path) and np.any(path != path[0]):
            ax.plot(path[:, 0], path[:, 1], color="0.5", lw=0.8)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for r in range(batch.n_robots):
        evader = r >= n_p
        name = batch.names[r]
        col = "black" if evader else colors[r % len(colors)]
        ax.plot(
            pos[:, r, 0],
            pos[:, r, 1],
            color=col,
            lw=1.6 if evader else 1.1,
            ls="--" if evader else "-",
            label=name,
        )
        ax.plot(*pos[0, r], "o", color=col, ms=4)
        ax.plot(*pos[-1, r], "*" if evader else "s", color=col, ms=8 if evader else 5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def plot_distances(
    result: Result, which: str, b: int = 0, reference: float | None = None, title: str | None = None
) -> Figure:
    """Figs. 10, 11, 12b-d, 13b-d: distances against time.

    Parameters
    ----------
    which : {"pursuer_pursuer", "pursuer_evader", "nearest_obstacle"}
        Which distances to draw (one line per pair / pursuer).
    reference : float, optional
        A desired distance drawn as a horizontal line (``delta_ij`` or ``delta_it``).
    """
    plt = _plt()
    ds = distance_series(result, b)
    n_p = result.batch.n_pursuers
    fig, ax = plt.subplots(figsize=(8, 4))
    if which == "pursuer_pursuer":
        for col, (i, j) in enumerate(ds["pairs"]):
            ax.plot(result.t, ds["pursuer_pursuer"][:, col], lw=1, label=f"pursuers {i}-{j}")
    elif which == "pursuer_evader":
        pe = ds["pursuer_evader"]
        for i in range(n_p):
            for e in range(pe.shape[2]):
                ax.plot(result.t, pe[:, i, e], lw=1, label=f"pursuer {i} - evader {e}")
    elif which == "nearest_obstacle":
        for i in range(n_p):
            ax.plot(result.t, ds["nearest_obstacle"][:, i], lw=1, label=f"pursuer {i}")
        finite = ds["nearest_obstacle"][np.isfinite(ds["nearest_obstacle"])]
        if finite.size:  # enlarged view around the closest approach, as Figs. 12d / 13d
            ax.set_ylim(0, max(15.0, 2.5 * float(finite.min())))
    else:
        from .errors import ParameterError

        raise ParameterError(
            f"`which` must be 'pursuer_pursuer', 'pursuer_evader' or 'nearest_obstacle', got {which!r}"
        )
    if reference is not None:
        ax.axhline(reference, color="k", ls="--", lw=0.8, label=f"desired {reference:g} m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or which.replace("_", "-") + " distance")
    fig.tight_layout()
    return fig


def animate_game(
    result: Result,
    path: str | None = None,
    b: int = 0,
    *,
    fps: int = 15,
    seconds_per_frame: float = 1.0,
    trail_s: float = 20.0,
    view: str = "follow",
    half_width: float = 22.0,
    dpi: int = 70,
):
    """Animate game ``b``: robots with heading, trails, obstacles and sensing radii.

    Parameters
    ----------
    path : str, optional
        Write a GIF there (matplotlib's Pillow writer, no external binary).
    seconds_per_frame : float
        Simulated seconds between frames.
    trail_s : float
        Length of the trails (s).
    view : {"follow", "fixed"}
        ``"follow"`` keeps a square window centred on the evaders (``2 half_width`` wide,
        wider if several evaders are apart; the encirclement is visible); ``"fixed"`` shows
        the whole game.  With several evaders the pursuers are coloured by the evader they
        chase at each frame (:mod:`mesc.allocation`).

    Returns
    -------
    matplotlib.animation.FuncAnimation
    """
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    from .errors import ParameterError

    if view not in ("follow", "fixed"):
        raise ParameterError(f"`view` must be 'follow' or 'fixed', got {view!r}")
    if result.t.size < 2:
        raise ParameterError("the result has no recorded trajectory to animate (record_every = 0)")
    batch = result.batch
    n_p = batch.n_pursuers
    p = batch.params[b]
    from .params import ROW

    body = p[ROW.body_radius]
    d_range = float(np.sqrt(p[ROW.d_range2])) if np.isfinite(p[ROW.d_range2]) else None
    r_obs = float(p[ROW.r_obs])
    pos = result.state[b, :, :, :2]
    th = result.state[b, :, :, 2]
    dt_rec = float(result.t[1] - result.t[0])
    step = max(1, int(round(seconds_per_frame / dt_rec)))
    frames = list(range(0, len(result.t), step))
    trail = max(1, int(round(trail_s / dt_rec)))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    obs_patches = []
    for k in range(batch.obs_pos.shape[1]):
        disc = plt.Circle(batch.obs_pos[b, k], batch.obs_radius[b, k], color="0.35")
        rng = plt.Circle(batch.obs_pos[b, k], r_obs, fill=False, ls=":", lw=0.6, color="0.5")
        ax.add_patch(disc)
        ax.add_patch(rng)
        obs_patches.append((k, disc, rng))
    trails, bodies, arrows, ranges = [], [], [], []
    scale = max(1.0, half_width / 12.0)
    n_e = batch.n_robots - n_p
    grouped = n_e > 1 and result.group is not None and result.group.shape[1] == len(result.t)
    for r in range(batch.n_robots):
        if grouped:  # evader e and its group share colour e
            col = colors[(r - n_p if r >= n_p else 0) % len(colors)]
        else:
            col = "black" if r >= n_p else colors[r % len(colors)]
        (tr,) = ax.plot([], [], color=col, lw=1, alpha=0.7)
        trails.append(tr)
        circ = plt.Circle(pos[0, r], body * scale, color=col, zorder=3)
        ax.add_patch(circ)
        bodies.append(circ)
        (ar,) = ax.plot([], [], color=col, lw=2, zorder=4)
        arrows.append(ar)
        if r < n_p and d_range is not None:
            sens = plt.Circle(pos[0, r], d_range, fill=False, ls="--", lw=0.5, color=col, alpha=0.6)
            ax.add_patch(sens)
            ranges.append((r, sens))
    title = ax.set_title("")
    if view == "fixed":
        lo = np.nanmin(pos.reshape(-1, 2), axis=0) - 10
        hi = np.nanmax(pos.reshape(-1, 2), axis=0) + 10
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])

    def update(k: int):
        t = result.t[k]
        for kk, disc, rng in obs_patches:
            c = result.obstacles[b, k, kk]
            disc.center = c
            rng.center = c
        for r in range(batch.n_robots):
            s = slice(max(0, k - trail), k + 1)
            trails[r].set_data(pos[s, r, 0], pos[s, r, 1])
            bodies[r].center = pos[k, r]
            head = pos[k, r] + 3 * body * scale * np.array([np.cos(th[k, r]), np.sin(th[k, r])])
            arrows[r].set_data([pos[k, r, 0], head[0]], [pos[k, r, 1], head[1]])
        for r, sens in ranges:
            sens.center = pos[k, r]
        if grouped:
            for r in range(n_p):
                col = colors[int(result.group[b, k, r]) % len(colors)]
                trails[r].set_color(col)
                bodies[r].set_color(col)
                arrows[r].set_color(col)
        if view == "follow":
            ev = pos[k, n_p:] if batch.n_robots > n_p else pos[k]
            lo, hi = ev.min(axis=0), ev.max(axis=0)
            c = (lo + hi) / 2
            w = max(half_width, float(np.max(hi - lo)) / 2 + 12.0)
            ax.set_xlim(c[0] - w, c[0] + w)
            ax.set_ylim(c[1] - w, c[1] + w)
        title.set_text(f"t = {t:6.1f} s")
        return [*trails, *bodies, *arrows, title]

    anim = FuncAnimation(fig, update, frames=frames, blit=False, interval=1000 / fps)
    if path is not None:
        anim.save(path, writer=PillowWriter(fps=fps), dpi=dpi)
    return anim


def game_figures(result: Result, b: int = 0) -> dict:
    """Figures of game ``b`` (matplotlib figures keyed by name; nothing is shown)."""
    sc = result.scenario(b)
    if sc is not None and sc.kind == "autopilot":
        return {
            "path_vs_waypoint": plot_path_vs_waypoint(result, b=b),
            "velocity_x": plot_velocity_tracking(result, "x", b=b),
            "velocity_y": plot_velocity_tracking(result, "y", b=b),
        }
    figs = {
        "trajectories": plot_trajectories(
            result, b, title=f"{sc.name if sc else 'game'}: trajectories"
        )
    }
    if result.batch.n_pursuers > 1:
        figs["pursuer_pursuer"] = plot_distances(result, "pursuer_pursuer", b)
    if result.batch.n_pursuers:
        figs["pursuer_evader"] = plot_distances(result, "pursuer_evader", b)
    if result.batch.obs_pos.shape[1] and result.batch.n_pursuers:
        figs["nearest_obstacle"] = plot_distances(result, "nearest_obstacle", b)
    return figs
