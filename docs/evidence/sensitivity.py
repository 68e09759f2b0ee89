"""Evidence for docs/interpretation.md, section 7: sensitivity of C1 and C2 to the free choices.

Run: ``.venv/bin/python docs/evidence/sensitivity.py`` (10 s on two cores
after compilation, 2 x 23 x 97 games of 200 s; ``--runs N`` sets the ensemble size, default 96).

Each choice the paper leaves open is varied one at a time from mesc's defaults (speed limit
2.5 m/s, turn-rate limit 3 rad/s, d_range 7.2 m, r_obs 7.55 m, heading 0, robot radius
0.3 m, obstacle radius 1 m). Every variant is run nominally and as an ensemble
(:mod:`mesc.ensemble`: starts jittered by N(0, 1 mm), headings by N(0, 1 mrad), seed 0); all
games of an experiment run as one batch. Prints, per variant, the nominal minima, the
ensemble medians of the three minima (pursuer-pursuer / pursuer-evader / pursuer-obstacle,
m) and the contact rate; games that blow up numerically are counted apart and left out.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

from mesc.ensemble import MINIMA, EnsembleSpec, variant_statistics
from mesc.experiments import scenario_c


def _robot(sc, **changes):
    return dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, **changes))


def _esc(sc, **changes):
    return dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, **changes))


def _headings(sc, rule: str):
    ex, ey = sc.evaders[0].position
    ps = []
    for p in sc.pursuers:
        h = {
            "at the evader": math.atan2(ey - p.position[1], ex - p.position[0]),
            "pi/4 (the evader's course)": math.pi / 4,
            "pi/2": math.pi / 2,
        }[rule]
        ps.append(dataclasses.replace(p, heading=h))
    return dataclasses.replace(sc, pursuers=tuple(ps))


def _obstacle_radius(sc, radius: float):
    obs = tuple(dataclasses.replace(o, radius=radius) for o in sc.obstacles)
    return dataclasses.replace(sc, obstacles=obs)


def variants(sc) -> list[tuple[str, str, object]]:
    """(choice, value, scenario) for every one-at-a-time variant of ``sc``."""
    out = [("mesc's defaults", "-", sc)]
    for v in (2.0, 3.0, 4.0, 6.0, math.inf):
        out.append(("speed limit (m/s; 2.5)", f"{v:g}", _robot(sc, speed_limit=v)))
    for w in (2.0, 5.0, 12.0, math.inf):
        out.append(("turn-rate limit (rad/s; 3)", f"{w:g}", _robot(sc, turn_rate_limit=w)))
    for d in (6.0, 9.0, 12.0, math.inf):
        out.append(("d_range (m; 7.2)", f"{d:g}", _esc(sc, d_range=d)))
    out.append(("r_obs (m; 7.55, a jump)", "8 = delta_ik (continuous)", _esc(sc, r_obs=8.0)))
    for rule in ("at the evader", "pi/4 (the evader's course)", "pi/2"):
        out.append(("initial pursuer heading (0)", rule, _headings(sc, rule)))
    for r in (0.2, 0.4, 0.5):
        out.append(("robot radius (m; 0.3)", f"{r:g}", _robot(sc, body_radius=r)))
    for r in (0.5, 1.4):
        out.append(("obstacle radius (m; 1)", f"{r:g}", _obstacle_radius(sc, r)))
    return out


def run(n: int, spec: EnsembleSpec) -> list[dict]:
    """Nominal and ensemble statistics of every variant of C``n``."""
    rows = variants(scenario_c(n))
    stats = variant_statistics([sc for _, _, sc in rows], spec)
    return [{"choice": c, "value": v, **st} for (c, v, _), st in zip(rows, stats, strict=True)]


def _cells(row: dict, runs: int) -> str:
    if row["nominal"] is None:
        nom = "diverged"
    else:
        nom = " / ".join(f"{x:.2f}" for x in row["nominal"]) + (
            "*" if row["nominal_contact"] else ""
        )
    e = row["ensemble"]
    ok = runs - row["diverged"]
    if ok == 0:
        return f"{nom} | all {runs} diverged | -"
    med = " / ".join(f"{e[k]['median']:.2f}" for k in MINIMA)
    c = e["contacts"]
    rate = f"{round(e['contact_rate'] * ok)}/{ok} ({c['pursuer_pursuer']}/{c['pursuer_evader']}/{c['pursuer_obstacle']})"
    if row["diverged"]:
        rate += f" ({row['diverged']} diverged)"
    return f"{nom} | {med} | {rate}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=96, help="ensemble size (default 96)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the jitter (default 0)")
    args = ap.parse_args()
    spec = EnsembleSpec(runs=args.runs, seed=args.seed)
    t0 = time.perf_counter()
    c1, c2 = run(1, spec), run(2, spec)
    print(
        f"ensembles of {spec.runs} games, starts N(0, {spec.position_jitter * 1e3:g} mm), "
        f"headings N(0, {spec.heading_jitter * 1e3:g} mrad), seed {spec.seed}; "
        "minima pp / pe / po (m), * = contact; contacts: games (pp/pe/po games)"
    )
    print(
        "| choice | value | C1 nominal | C1 ensemble medians | C1 contacts "
        "| C2 nominal | C2 ensemble medians | C2 contacts |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for a, b in zip(c1, c2, strict=True):
        print(f"| {a['choice']} | {a['value']} | {_cells(a, spec.runs)} | {_cells(b, spec.runs)} |")
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
