"""Figures equivalent to the paper's Figs. 5-13.

matplotlib is imported lazily with the Agg backend; every function returns the figure
handle and never shows it.  Nothing here runs inside the simulation loop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .metrics import distance_series
from .params import P_DIK, P_ROBS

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
        ax.add_patch(plt.Circle(c, p[P_DIK], fill=False, ls="--", lw=0.6, color="0.5"))
        ax.add_patch(plt.Circle(c, np.sqrt(p[P_ROBS]), fill=False, ls=":", lw=0.6, color="0.6"))
        if np.any(batch.obs_vel[b, k]):
            end = c + batch.obs_vel[b, k] * (result.t[-1] if t_max is None else t_max)
            ax.plot([c[0], end[0]], [c[1], end[1]], color="0.5", lw=0.8)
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
