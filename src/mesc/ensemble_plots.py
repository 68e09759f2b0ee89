"""The ensemble band figure: distance curves of a jittered ensemble beside the nominal game.

matplotlib is imported lazily with the Agg backend; the function returns the figure and
never shows it.
"""

from __future__ import annotations

import textwrap
from typing import TYPE_CHECKING

import numpy as np

from .errors import ParameterError
from .metrics import distance_series

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from .engine import Result

#: Panels of the figure: (key of the minimum in metrics.json, label).
_PANELS = (
    ("min_pursuer_pursuer_m", "closest pursuer pair (m)"),
    ("min_pursuer_evader_m", "closest pursuer to the evader (m)"),
    ("min_pursuer_obstacle_m", "closest pursuer to an obstacle (m)"),
)


def closest_distances(result: Result, b: int) -> np.ndarray:
    """Closest pursuer-pursuer, pursuer-evader and pursuer-obstacle distance of game ``b``.

    Returns
    -------
    ndarray, shape (T, 3)
        At each recorded sample, the minimum over pairs of each kind (m; ``inf`` where no
        such pair exists).
    """
    d = distance_series(result, b)
    t = len(result.t)

    def low(x: np.ndarray) -> np.ndarray:
        x = x.reshape(t, -1)
        return x.min(axis=1) if x.shape[1] else np.full(t, np.inf)

    return np.stack(
        [low(d["pursuer_pursuer"]), low(d["pursuer_evader"]), low(d["pursuer_obstacle"])], axis=1
    )


def plot_ensemble_bands(
    nominal: Result, ensemble: Result, paper: dict | None = None, title: str = ""
) -> Figure:
    """Closest distances over time: the ensemble as bands, the nominal game, the paper's minima.

    Parameters
    ----------
    nominal : Result
        The nominal game (game 0), recorded.
    ensemble : Result
        The ensemble's batch (:func:`mesc.ensemble.run_ensemble`), recorded.
    paper : dict, optional
        The paper's numbers keyed like ``metrics.json`` (``min_pursuer_pursuer_m`` and
        ``min_pursuer_pursuer_t_s`` etc.); each minimum given is marked with its time.
    title : str
        Figure title.

    Returns
    -------
    Figure
        Three panels (pursuer-pursuer, pursuer-evader, pursuer-obstacle): the ensemble's
        range (min-max, light) and 10-90 % band (dark) at each sample, its median, the
        nominal curve, and the paper's minimum as a marker.
    """
    if len(nominal.t) == 0 or len(ensemble.t) == 0:
        raise ParameterError("the band figure needs recorded runs (record_every > 0)")
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    paper = paper or {}
    curves = np.stack([closest_distances(ensemble, b) for b in range(ensemble.batch.size)])
    nom = closest_distances(nominal, 0)
    t = ensemble.t
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    cut = False
    for k, (ax, (key, label)) in enumerate(zip(axes, _PANELS, strict=True)):
        c = curves[:, :, k]
        if not np.all(np.isfinite(c)):
            ax.set_visible(False)
            continue
        lo, p10, med, p90, hi = np.percentile(c, (0, 10, 50, 90, 100), axis=0)
        n = ensemble.batch.size
        ax.fill_between(
            t, lo, hi, color="tab:blue", alpha=0.15, lw=0, label=f"ensemble range ({n} games)"
        )
        ax.fill_between(t, p10, p90, color="tab:blue", alpha=0.35, lw=0, label="ensemble 10-90 %")
        ax.plot(t, med, color="tab:blue", lw=1.0, label="ensemble median")
        ax.plot(nominal.t, nom[:, k], color="k", lw=0.9, ls="--", label="nominal")
        if paper.get(key) is not None:
            tp = paper.get(key[: -len("_m")] + "_t_s")
            ax.axhline(paper[key], color="tab:red", lw=0.8, ls=":")
            at = "" if tp is None else f" at {tp:g} s"
            ax.plot(
                [] if tp is None else [tp],
                [] if tp is None else [paper[key]],
                "o",
                ls=":",
                lw=0.8,
                color="tab:red",
                ms=6,
                label=f"paper's minimum: {paper[key]:g} m{at}",
            )
        ax.set_ylabel(label)
        top = float(np.nanmax(hi))
        cut = cut or top > 20.0
        ax.set_ylim(0.0, min(top, 20.0) * 1.05)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    n = ensemble.batch.size
    text = (
        "At each recorded sample, the closest pair of each kind, centre to centre (m): bands over "
        f"{n} games with jittered pursuer starts, dashed the nominal game; red dot and dotted line: "
        "the paper's minimum, its time and level" + ("; y axes cut at 21 m." if cut else ".")
    )
    lines = textwrap.wrap(text, 120)
    fig.text(0.5, 0.008, "\n".join(lines), ha="center", va="bottom", fontsize=8.5, style="italic", color="0.25")  # fmt: skip
    fig.tight_layout(rect=(0, (0.16 * len(lines) + 0.1) / fig.get_figheight(), 1, 1))
    return fig
