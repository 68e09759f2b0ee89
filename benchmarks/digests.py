"""Digests of the engine's numbers on a fixed set of games: compare two source trees bit for bit.

    PYTHONPATH=OLD/src python benchmarks/digests.py > old.txt
    PYTHONPATH=NEW/src python benchmarks/digests.py > new.txt && diff old.txt new.txt

One line per case: its name and a SHA-256 of every array ``mesc.simulate`` returns
(recorded states, commands, torques, groups, obstacles, the online metrics).  Cases: the
paper's games (A, B, C1, C2), a blow-up, a mixed batch of kinds and models in blocks of
any size and of one game, and a batch with every imperfection on.
"""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np

import mesc
from mesc.engine import simulate

#: Controller kinds of the mixed batch (each compiles drivers of its own: a few, for speed).
KINDS = ("modified", "robust")


def digest(result) -> str:
    h = hashlib.sha256()
    for name in sorted(vars(result)):
        v = getattr(result, name)
        if isinstance(v, np.ndarray) and v.dtype != object:
            h.update(name.encode())
            h.update(np.ascontiguousarray(v).tobytes())
    return h.hexdigest()[:16]


def _short(sc, duration: float, every: int = 1):
    return sc.replace(simulation=sc.simulation.replace(duration=duration, record_every=every))


def cases():
    yield "A", simulate(_short(mesc.shipped("A"), 5.0)), {}
    yield "B_modified", simulate(_short(mesc.shipped("B_modified"), 5.0)), {}
    yield "C1", simulate(_short(mesc.shipped("C1"), 20.0)), {}
    yield "C2", simulate(_short(mesc.shipped("C2"), 20.0)), {}
    c1 = _short(mesc.shipped("C1"), 5.0)
    gains = dataclasses.replace(c1.controller, k_at=50.0, k_aa=50.0)
    yield "blowup", simulate(c1.replace(controller=gains)), {}
    rnd = mesc.shipped("PEG_random")
    games = []
    for i, kind in enumerate(KINDS * 3):
        g = _short(rnd.realize(i), 3.0, 10)
        g = g.replace(controller=dataclasses.replace(g.controller, kind=kind, options=None))
        games.append(g)
    yield "mixed_blocks", simulate(games, block=4), {}
    yield "mixed_single", simulate(games, block=1), {}
    noisy = []
    for i in range(6):
        g = _short(rnd.realize(100 + i), 3.0, 10)
        noisy.append(
            g.replace(
                sensing=dataclasses.replace(
                    g.sensing,
                    position_noise=0.05,
                    velocity_noise=0.05,
                    delay=0.005 * (i % 3),
                    dropout=0.05,
                    bias=0.02,
                ),
                actuation=dataclasses.replace(g.actuation, torque_noise=0.01, torque_limit=2.0),
                disturbance=dataclasses.replace(g.disturbance, force_noise=0.1),
            )  # fmt: skip
        )
    yield "noisy", simulate(noisy, block=3), {}


def main() -> None:
    for name, res, _ in cases():
        results = res if isinstance(res, list) else [res]
        print(name, " ".join(digest(r) for r in results), flush=True)


if __name__ == "__main__":
    main()
