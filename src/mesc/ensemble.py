"""Ensembles of jittered games: how robust a game's outcome is to tiny changes of its start.

The closed loop of the paper's games is chaotic (docs/interpretation.md, section 5): one
trajectory's minimum distances can move by metres when a start moves by a millimetre.  An
ensemble runs a scenario many times with every pursuer's start position shifted by
``N(0, position_jitter)`` per axis and its heading by ``N(0, heading_jitter)`` (the evaders
and obstacles are left where they are), all in one compiled batch, and summarises each
minimum by its median and 10th / 90th percentiles and the games by their contact rate.

The draws come from a :class:`numpy.random.Generator` seeded by :attr:`EnsembleSpec.seed`;
the same spec gives the same ensemble.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import _validate as v
from .engine import Result, simulate
from .errors import ParameterError
from .world import Scenario

#: The three minima of ``Result.minima`` (columns), as keyed in ``metrics.json``.
MINIMA = ("min_pursuer_pursuer_m", "min_pursuer_evader_m", "min_pursuer_obstacle_m")


@dataclass(frozen=True)
class EnsembleSpec:
    """Size, jitter and seed of an ensemble of jittered games.

    Attributes
    ----------
    runs : int
        Number of jittered games (the nominal game is not one of them). Default 96: the
        contact rate of C2 (about a quarter) is then known to about +-9 % (95 %); 24 games
        leave +-17 %.
    position_jitter : float
        Standard deviation (m) of the Gaussian shift of each pursuer's start, per axis.
        Default 0.001.
    heading_jitter : float
        Standard deviation (rad) of the Gaussian shift of each pursuer's initial heading.
        Default 0.001.
    seed : int
        Seed of the :class:`numpy.random.Generator` that draws the shifts. Default 0.
    record_every : int
        Recording interval (samples) of ensembles run for the band figure
        (:func:`mesc.ensemble_plots.plot_ensemble_bands`); the statistics do not depend on
        it. Default 20 (0.1 s).
    """

    runs: int = 96
    position_jitter: float = 1e-3
    heading_jitter: float = 1e-3
    seed: int = 0
    record_every: int = 20

    def __post_init__(self) -> None:
        if isinstance(self.runs, bool) or not isinstance(self.runs, (int, np.integer)):
            raise ParameterError(f"`ensemble.runs` must be a positive integer, got {self.runs!r}")
        if self.runs < 1:
            raise ParameterError(f"`ensemble.runs` must be a positive integer, got {self.runs!r}")
        v.non_negative("ensemble.position_jitter", self.position_jitter)
        v.non_negative("ensemble.heading_jitter", self.heading_jitter)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ParameterError(
                f"`ensemble.seed` must be a non-negative integer, got {self.seed!r}"
            )
        if self.seed < 0:
            raise ParameterError(
                f"`ensemble.seed` must be a non-negative integer, got {self.seed!r}"
            )
        r = self.record_every
        if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 1:
            raise ParameterError(
                f"`ensemble.record_every` must be a positive integer, got {self.record_every!r}"
            )


def jittered(scenario: Scenario, spec: EnsembleSpec) -> list[Scenario]:
    """The ensemble's games: ``spec.runs`` copies of ``scenario`` with jittered pursuers.

    Parameters
    ----------
    scenario : Scenario
        The nominal game; one with random draws (``[random]``, random walks) is realized
        first (:meth:`~mesc.world.Scenario.realize`, from its own seed), so that every member
        jitters the same concrete game.
    spec : EnsembleSpec
        Size, jitter and seed.

    Returns
    -------
    list of Scenario
        Game ``m`` has pursuer ``i`` at ``position + spec.position_jitter * z`` with
        ``z ~ N(0, I_2)`` and heading ``heading + spec.heading_jitter * w``, ``w ~ N(0, 1)``,
        all drawn in that order from ``numpy.random.default_rng(spec.seed)``.
    """
    scenario = scenario.realize()
    rng = np.random.default_rng(spec.seed)
    n_p = len(scenario.pursuers)
    dpos = rng.standard_normal((spec.runs, n_p, 2)) * spec.position_jitter
    dhead = rng.standard_normal((spec.runs, n_p)) * spec.heading_jitter
    games = []
    for m in range(spec.runs):
        pursuers = tuple(
            dataclasses.replace(
                p,
                position=(p.position[0] + dpos[m, i, 0], p.position[1] + dpos[m, i, 1]),
                heading=p.heading + dhead[m, i],
            )
            for i, p in enumerate(scenario.pursuers)
        )
        games.append(dataclasses.replace(scenario, pursuers=pursuers))
    return games


def run_ensemble(scenario: Scenario, spec: EnsembleSpec, record_every: int = 0) -> Result:
    """Run the ensemble of ``scenario`` as one batch.

    Parameters
    ----------
    scenario : Scenario
        The nominal game.
    spec : EnsembleSpec
        Size, jitter and seed.
    record_every : int
        Record every this many samples (0: nothing; the minima and contacts are computed
        online at every sample either way, and are the same bit for bit).

    Returns
    -------
    Result
        The batch of ``spec.runs`` games (blown-up games raise, as in :func:`simulate`).

    Notes
    -----
    The games run a game per block (the single games' driver; the same numbers as in
    blocks of many, bit for bit): a paper ensemble (96 games) takes a fraction of a second
    either way, and the driver for blocks of many games would first be compiled for about
    a minute on a cold cache (docs/architecture.md#compile-time-and-the-cache).
    """
    return simulate(jittered(scenario, spec), record_every=record_every, block=1)


def _wilson(hits: int, n: int, z: float = 1.959963984540054) -> list[float] | None:
    """95 % Wilson score interval of a proportion ``hits / n``."""
    if n == 0:
        return None
    p = hits / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [0.0 if hits == 0 else centre - half, 1.0 if hits == n else centre + half]


def _quantiles(x: np.ndarray) -> dict:
    x = np.asarray(x, dtype=float)
    finite = x[np.isfinite(x)]
    if finite.size == 0:
        return {"median": None, "p10": None, "p90": None}
    p10, med, p90 = np.percentile(finite, (10.0, 50.0, 90.0))
    return {"median": float(med), "p10": float(p10), "p90": float(p90)}


def ensemble_statistics(result: Result, spec: EnsembleSpec) -> dict:
    """Statistics of an ensemble (the ``"ensemble"`` entry of ``metrics.json``).

    Parameters
    ----------
    result : Result
        The ensemble's batch, as returned by :func:`run_ensemble`.
    spec : EnsembleSpec
        The spec it was run with.

    Returns
    -------
    dict
        ``runs``, ``position_jitter_m``, ``heading_jitter_rad``, ``seed``;
        ``contact_rate``: the fraction of games in which a pursuer touched another
        pursuer, an evader or an obstacle (``Result.contact_t``); ``contacts``: the number
        of games with each kind of contact; for each minimum (``min_pursuer_pursuer_m``,
        ``min_pursuer_evader_m``, ``min_pursuer_obstacle_m``) its ``median``, ``p10`` and
        ``p90`` over the games (``numpy.percentile``, linear interpolation; ``None`` where
        no such pair exists); the same for the mean final pursuer-pursuer and
        pursuer-evader distances (``final_pursuer_pursuer_m``, ``final_pursuer_evader_m``).
    """
    n = result.batch.size
    if n != spec.runs:
        raise ParameterError(f"the result has {n} games, the spec {spec.runs} runs")
    out: dict = {
        "runs": int(n),
        "position_jitter_m": float(spec.position_jitter),
        "heading_jitter_rad": float(spec.heading_jitter),
        "seed": int(spec.seed),
    }
    out.update(minima_statistics(result.minima, result.contact_t))
    pp, pe = _final_means(result)
    out["final_pursuer_pursuer_m"] = _quantiles(pp)
    out["final_pursuer_evader_m"] = _quantiles(pe)
    return out


def minima_statistics(minima: np.ndarray, contact_t: np.ndarray) -> dict:
    """Contact rate and quantiles of the minima of a set of games.

    Parameters
    ----------
    minima, contact_t : ndarray, shape (G, 3)
        ``Result.minima`` and ``Result.contact_t`` of the games (or of a subset of rows).

    Returns
    -------
    dict
        ``contact_rate``, its 95 % Wilson interval ``contact_rate_ci95`` ([low, high]),
        ``contacts`` (games per kind of contact) and, for each of
        :data:`MINIMA`, ``median``, ``p10`` and ``p90`` (see :func:`ensemble_statistics`).
    """
    minima = np.asarray(minima, dtype=float)
    touched = np.isfinite(np.asarray(contact_t, dtype=float))
    if minima.ndim != 2 or minima.shape[1] != 3 or touched.shape != minima.shape:
        raise ParameterError(
            f"`minima` and `contact_t` must both have shape (games, 3), got {minima.shape} "
            f"and {touched.shape}"
        )
    hits = int(np.any(touched, axis=1).sum())
    out: dict = {
        "contact_rate": hits / len(minima) if len(minima) else None,
        "contact_rate_ci95": _wilson(hits, len(minima)),
        "contacts": {
            "pursuer_pursuer": int(touched[:, 0].sum()),
            "pursuer_evader": int(touched[:, 1].sum()),
            "pursuer_obstacle": int(touched[:, 2].sum()),
        },
    }
    for col, key in enumerate(MINIMA):
        out[key] = _quantiles(minima[:, col])
    return out


def _final_means(result: Result) -> tuple[np.ndarray, np.ndarray]:
    """Mean final pursuer-pursuer and pursuer-target distance of every game (m)."""
    n_p = result.batch.n_pursuers
    pos = result.final_state[:, :, :2]
    i, j = np.triu_indices(n_p, 1)
    pp = np.linalg.norm(pos[:, i] - pos[:, j], axis=-1)
    tgt = result.batch.target
    ev = np.take_along_axis(pos[:, n_p:], tgt[:, :, None], axis=1)
    pe = np.linalg.norm(pos[:, :n_p] - ev, axis=-1)
    return (
        pp.mean(axis=1) if pp.size else np.full(len(pos), math.nan),
        pe.mean(axis=1) if pe.size else np.full(len(pos), math.nan),
    )


def _fmt(x) -> str:
    return "–" if x is None else f"{float(x):.3f}"


def _side(value: float, low: float, high: float) -> str:
    if value < low:
        return "no: below p10"
    if value > high:
        return "no: above p90"
    return "yes"


def markdown_table(
    nominal: dict, ensemble: dict, paper: dict | None, paper_contact: str = "–"
) -> list[str]:
    """Lines of the report's ensemble table: each minimum, paper vs nominal vs ensemble.

    Parameters
    ----------
    nominal : dict
        The nominal game's metrics (:func:`mesc.metrics.game_metrics`).
    ensemble : dict
        :func:`ensemble_statistics` of its ensemble.
    paper : dict or None
        The paper's numbers for the experiment, keyed like ``nominal`` (missing keys: "–").
    paper_contact : str
        What the paper says about contacts, for the contact-rate row.
    """
    paper = paper or {}
    lines = [
        f"Ensemble: {ensemble['runs']} games with the pursuers' starts shifted by "
        f"N(0, {ensemble['position_jitter_m'] * 1e3:g} mm) per axis and their headings by "
        f"N(0, {ensemble['heading_jitter_rad'] * 1e3:g} mrad) (seed {ensemble['seed']}); "
        "p10 / p90 are the 10th and 90th percentiles over the games.",
        "",
        "| minimum (m) | paper | nominal | ensemble median | p10 | p90 | paper within p10-p90 |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, label in zip(
        MINIMA, ("pursuer-pursuer", "pursuer-evader", "pursuer-obstacle"), strict=True
    ):
        e = ensemble[key]
        if nominal.get(key) is None and e["median"] is None:
            continue
        pv = paper.get(key)
        inside = "–" if pv is None or e["median"] is None else _side(pv, e["p10"], e["p90"])
        lines.append(
            f"| {label} | {_fmt(pv)} | {_fmt(nominal.get(key))} | "
            f"{_fmt(e['median'])} | {_fmt(e['p10'])} | {_fmt(e['p90'])} | {inside} |"
        )
    c = ensemble["contacts"]
    n = ensemble["runs"]
    lo, hi = ensemble["contact_rate_ci95"]
    lines += [
        "",
        "| contacts | paper | nominal | ensemble rate | 95 % interval (Wilson) | games with a contact, by pair |",
        "|---|---|---|---|---|---|",
        f"| games with any contact | {paper_contact} | "
        f"{'yes' if nominal.get('collision') else 'no'} | {ensemble['contact_rate']:.3f} "
        f"({round(ensemble['contact_rate'] * n)} of {n}) | {lo:.3f}-{hi:.3f} | "
        f"pursuer-pursuer {c['pursuer_pursuer']}, pursuer-evader {c['pursuer_evader']}, "
        f"pursuer-obstacle {c['pursuer_obstacle']} |",
        "",
    ]  # fmt: skip
    return lines


def variant_statistics(scenarios: list[Scenario], spec: EnsembleSpec) -> list[dict]:
    """Run each scenario nominally and as an ensemble, all as one batch.

    For studies of one choice at a time: the scenarios must share their simulation
    settings and robot, evader and obstacle counts (one batch); games that blow up
    numerically are counted, not raised, and left out of the statistics.

    Parameters
    ----------
    scenarios : list of Scenario
        The variants.
    spec : EnsembleSpec
        Ensemble size, jitter and seed (the same draws for every variant).

    Returns
    -------
    list of dict
        Per variant: ``nominal`` (the three minima, m, or ``None`` if it blew up),
        ``nominal_contact`` (bool), ``ensemble`` (:func:`minima_statistics` of the games
        that finished) and ``diverged`` (how many ensemble games blew up).
    """
    games: list[Scenario] = []
    for sc in scenarios:
        games += [sc, *jittered(sc, spec)]
    res = simulate(games, record_every=0, check=False, block=1)  # as run_ensemble
    size = 1 + spec.runs
    out = []
    for n in range(len(scenarios)):
        sl = slice(n * size, (n + 1) * size)
        ok = res.status[sl] == 0
        mins, contact = res.minima[sl], res.contact_t[sl]
        out.append(
            {
                "nominal": [float(x) for x in mins[0]] if ok[0] else None,
                "nominal_contact": bool(np.any(np.isfinite(contact[0]))),
                "ensemble": minima_statistics(mins[1:][ok[1:]], contact[1:][ok[1:]]),
                "diverged": int((~ok[1:]).sum()),
            }
        )
    return out
