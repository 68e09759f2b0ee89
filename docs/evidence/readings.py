"""Evidence for docs/interpretation.md, sections 6 and 7: B's gains, the geometry and timing
of C1/C2, and readings of the paper tried and rejected.

Run: ``.venv/bin/python docs/evidence/readings.py`` (about 50 s on two cores
after compilation; ``--runs N`` sets the ensemble size, default 96).

Prints

1. B: the analytic equilibrium with Table IV's gains and with K_at = K_aa, the range of
   K_at / K_aa whose equilibrium rounds to the paper's (5.032, 2.905), how close the Table IV
   game comes to the paper's pair in its first 150 s, and the settling of the equal-gains game
   from four starts;
2. C1/C2 geometry: where the obstacles lie relative to the evader's line y = x, and how far
   the evader is from every obstacle at the paper's obstacle-minimum times;
3. timing: when a pursuer first comes within 5 m of the evader, per speed limit;
4. readings tried and rejected: nominal minima, ensemble medians and contacts of C1 and C2.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from mesc import Obstacle, formation_equilibrium, simulate
from mesc.ensemble import MINIMA, EnsembleSpec, jittered, minima_statistics, variant_statistics
from mesc.experiments import PAPER, ExperimentSettings, scenario_b, scenario_c
from mesc.metrics import distance_series


def _b_gains() -> None:
    sc = scenario_b("modified")
    esc = sc.controller
    pb = PAPER["B"]["modified"]
    paper = (pb["final_pursuer_pursuer_m"], pb["final_pursuer_evader_m"])
    print("## 1. B: gains and equilibrium")
    for label, e in (
        (f"Table IV (K_at = {esc.k_at:g}, K_aa = {esc.k_aa:g})", esc),
        (f"K_at = K_aa = {esc.k_aa:g}", dataclasses.replace(esc, k_at=esc.k_aa)),
    ):
        side, radius = formation_equilibrium(3, e)
        print(f"analytic equilibrium, {label}: side {side:.4f} m, radius {radius:.4f} m")
    ratios = np.round(np.arange(0.95, 1.06, 1e-4), 4)
    match = []
    for q in ratios:
        side, radius = formation_equilibrium(3, dataclasses.replace(esc, k_at=q * esc.k_aa))
        if (round(side, 3), round(radius, 3)) == paper:
            match.append(q)
    print(
        f"K_at / K_aa whose equilibrium rounds to the paper's {paper}: "
        f"{min(match):.4f} to {max(match):.4f} (grid step 1e-4)"
    )
    res = simulate(sc.replace(simulation=sc.simulation.replace(duration=150.0)), record_every=1)
    d = distance_series(res)
    dev = np.maximum(
        np.abs(d["pursuer_pursuer"] - paper[0]).max(axis=1),
        np.abs(d["pursuer_evader"][:, :, 0] - paper[1]).max(axis=1),
    )
    k = int(np.argmin(dev))
    print(
        f"Table IV game, first 150 s (every 5 ms): closest approach to the paper's pair, largest "
        f"deviation of the six distances {dev[k] * 1e3:.1f} mm at t = {res.t[k]:.2f} s"
    )
    starts = {
        "shipped B": [p.position for p in sc.pursuers],
        "rotated 90 deg": [(-y, x) for x, y in (p.position for p in sc.pursuers)],
        "one side (-15, 4), (-15, 0), (-15, -4)": [(-15.0, 4.0), (-15.0, 0.0), (-15.0, -4.0)],
        "far (-40, 30), (-45, -25), (10, -40)": [(-40.0, 30.0), (-45.0, -25.0), (10.0, -40.0)],
    }
    eq = dataclasses.replace(esc, k_at=esc.k_aa)
    side, radius = formation_equilibrium(3, eq)
    for label, pos in starts.items():
        ps = tuple(
            dataclasses.replace(p, position=q) for p, q in zip(sc.pursuers, pos, strict=True)
        )
        g = sc.replace(pursuers=ps, controller=eq, simulation=sc.simulation.replace(duration=300.0))
        r = simulate(g, record_every=1)
        d = distance_series(r)
        err = np.maximum(
            np.abs(d["pursuer_pursuer"] - side).max(axis=1),
            np.abs(d["pursuer_evader"][:, :, 0] - radius).max(axis=1),
        )
        cells = []
        for tol in (0.05, 0.005):
            bad = np.flatnonzero(err > tol)
            ts = r.t[bad[-1] + 1] if bad.size and bad[-1] + 1 < len(r.t) else math.nan
            cells.append(f"within {tol * 1e3:g} mm from {ts:.1f} s")
        print(f"K_at = K_aa, start {label}: " + ", ".join(cells))


def _geometry() -> None:
    print("\n## 2. C1/C2 geometry (evader from (30, 30) along y = x)")
    u = np.array([1.0, 1.0]) / math.sqrt(2.0)
    for n, t_paper, po_paper in ((1, 25.49, 2.425), (2, 42.4, 3.481)):
        sc = scenario_c(n, ExperimentSettings(duration_c=50.0))
        e0 = np.array(sc.evaders[0].position)
        for k, o in enumerate(sc.obstacles):
            rel = np.array(o.position) - e0
            along, across = rel @ u, rel[0] * u[1] - rel[1] * u[0]
            if abs(across) < 3.0 and along < 0:
                print(
                    f"C{n}: obstacle {k + 1} {o.position} lies {-along:.2f} m behind the evader's "
                    f"start, {abs(across):.2f} m off its line"
                )
        for i, p in enumerate(sc.pursuers):
            v = e0 - np.array(p.position)
            for k, o in enumerate(sc.obstacles):
                w = np.array(o.position) - np.array(p.position)
                s = (w @ v) / (v @ v)
                off = abs(w[0] * v[1] - w[1] * v[0]) / np.linalg.norm(v)
                if 0 < s < 1 and off < 1.3:
                    print(
                        f"C{n}: obstacle {k + 1} is {off:.2f} m off pursuer {i + 1}'s straight "
                        f"line to the evader's start"
                    )
        res = simulate(sc, record_every=1)
        j = int(round(t_paper / sc.simulation.dt))
        ev_sim = res.state[0, j, len(sc.pursuers), :2]
        ev_ideal = e0 + np.array(sc.evaders[0].motion.velocities[0]) * t_paper
        obs = np.array([o.position for o in sc.obstacles])
        for label, ev in (("simulated evader", ev_sim), ("ideal 1.2 m/s", ev_ideal)):
            dmin = np.linalg.norm(obs - ev, axis=1).min()
            print(
                f"C{n} at the paper's obstacle minimum t = {t_paper} s ({label}, at "
                f"({ev[0]:.2f}, {ev[1]:.2f})): nearest obstacle {dmin:.2f} m, so a pursuer "
                f"{po_paper} m from an obstacle is at least {dmin - po_paper:.2f} m from the evader"
            )


def _timing() -> None:
    print("\n## 3. timing: first time a pursuer is within 5 m of the evader (nominal C1, C2)")
    for vmax in (2.0, 2.5, 3.0, 4.0, 6.0, math.inf):
        cells = []
        for n in (1, 2):
            sc = scenario_c(n, ExperimentSettings(duration_c=60.0))
            sc = sc.replace(robot=dataclasses.replace(sc.robot, speed_limit=vmax))
            r = simulate(sc, record_every=4, check=False)
            if r.status[0]:
                cells.append(f"C{n} diverged at {r.fail_time[0]:.2f} s")
                continue
            pe = distance_series(r)["pursuer_evader"][:, :, 0].min(axis=1)
            hit = np.flatnonzero(pe < 5.0)
            cells.append(f"C{n} {r.t[hit[0]]:.1f} s" if hit.size else f"C{n} not in 60 s")
        print(f"speed limit {vmax:g} m/s: " + ", ".join(cells))


def _first_three_obstacles(n: int, spec: EnsembleSpec, chunk: int = 16) -> dict:
    """Eq. (31) over k = 1..3: only obstacles 1-3 repel; distances to all 10 measured."""
    sc = scenario_c(n)
    obs = np.array([o.position for o in sc.obstacles])
    radius = np.array([o.radius for o in sc.obstacles])
    body = sc.robot.body_radius
    reduced = sc.replace(obstacles=sc.obstacles[:3])
    games = [reduced, *jittered(reduced, spec)]
    mins = np.zeros((len(games), 3))
    contact = np.full((len(games), 3), np.nan)
    for c0 in range(0, len(games), chunk):
        r = simulate(games[c0 : c0 + chunk], record_every=2)
        for b in range(r.batch.size):
            pos = r.state[b, :, : len(sc.pursuers), :2]
            d = np.linalg.norm(pos[:, :, None, :] - obs[None, None], axis=-1)
            mins[c0 + b] = (r.minima[b, 0], r.minima[b, 1], d.min())
            contact[c0 + b, :2] = r.contact_t[b, :2]
            if np.any(d < radius + body):
                contact[c0 + b, 2] = 1.0
    return {
        "nominal": list(mins[0]),
        "nominal_contact": bool(np.any(np.isfinite(contact[0]))),
        "ensemble": minima_statistics(mins[1:], contact[1:]),
        "diverged": 0,
    }


def _swap_axes(sc):
    return sc.replace(
        obstacles=tuple(Obstacle((o.position[1], o.position[0]), o.radius) for o in sc.obstacles)
    )


def _cells(st: dict, runs: int) -> str:
    nom = (
        "diverged"
        if st["nominal"] is None
        else " / ".join(f"{x:.2f}" for x in st["nominal"]) + ("*" if st["nominal_contact"] else "")
    )
    e = st["ensemble"]
    ok = runs - st["diverged"]
    med = " / ".join(f"{e[k]['median']:.2f}" for k in MINIMA)
    c = e["contacts"]
    rate = f"{round(e['contact_rate'] * ok)}/{ok} ({c['pursuer_pursuer']}/{c['pursuer_evader']}/{c['pursuer_obstacle']})"
    return f"{nom} | {med} | {rate}"


def _rejected(spec: EnsembleSpec) -> None:
    print(
        f"\n## 4. readings (ensembles of {spec.runs}, N(0, 1 mm) / N(0, 1 mrad), seed "
        f"{spec.seed}); minima pp / pe / po (m), * = contact; contacts: games (pp/pe/po)"
    )
    print(
        "| reading | C1 nominal | C1 medians | C1 contacts | C2 nominal | C2 medians | C2 contacts |"
    )
    print("|---|---|---|---|---|---|---|")

    def esc(sc, **kw):
        return sc.replace(controller=dataclasses.replace(sc.controller, **kw))

    readings = {
        "mesc (eq. 31 over all 10 obstacles, r_obs 7.55)": lambda sc: sc,
        "r_obs = inf": lambda sc: esc(sc, r_obs=math.inf),
        "r_obs = 6": lambda sc: esc(sc, r_obs=6.0),
        "r_obs = 5": lambda sc: esc(sc, r_obs=5.0),
        "obstacle x and y swapped": _swap_axes,
    }
    for label, f in readings.items():
        st = [variant_statistics([f(scenario_c(n))], spec)[0] for n in (1, 2)]
        print(f"| {label} | {_cells(st[0], spec.runs)} | {_cells(st[1], spec.runs)} |")
    st = [_first_three_obstacles(n, spec) for n in (1, 2)]
    print(
        "| eq. (31) over k = 1..3 only (distances to all 10 obstacles, recorded every 10 ms) | "
        f"{_cells(st[0], spec.runs)} | {_cells(st[1], spec.runs)} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=96, help="ensemble size (default 96)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the jitter (default 0)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    _b_gains()
    _geometry()
    _timing()
    _rejected(EnsembleSpec(runs=args.runs, seed=args.seed))
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
