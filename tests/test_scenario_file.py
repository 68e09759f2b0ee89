"""Scenario files: round trip, shipped files, one test per validation rule."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import mesc
from mesc import cli
from mesc.errors import ScenarioError
from mesc.scenario_file import dumps, loads, shipped, shipped_names

ROOT = Path(__file__).resolve().parents[1]

BASE = """
name = "t"
[[pursuers]]
position = [0.0, 0.0]
[[pursuers]]
position = [10.0, 0.0]
[[evaders]]
position = [20.0, 20.0]
velocity = [1.0, 0.0]
[[obstacles]]
position = [40.0, 40.0]
radius = 1.0
"""


def test_round_trip_of_every_shipped_scenario():
    for name in shipped_names():
        sc = shipped(name)
        assert loads(dumps(sc)) == sc, name


def test_round_trip_of_the_documented_example_and_docs_match_the_file():
    text = (ROOT / "examples" / "my_game.toml").read_text()
    sc = loads(text, "my_game.toml")
    assert loads(dumps(sc)) == sc
    doc = (ROOT / "docs" / "scenarios.md").read_text()
    block = re.search(r"<!-- example:begin -->\n```toml\n(.*?)```\n<!-- example:end -->", doc, re.S)
    assert block is not None and block.group(1) == text


def test_shipped_files_hold_the_paper_tables():
    c1 = shipped("C1")
    assert [p.position for p in c1.pursuers] == [(0.0, 0.0), (18.0, 12.0), (-15.0, 13.0)]
    assert c1.obstacles[2].position == (28.7868, 28.7868)
    assert c1.evaders[0].motion.velocities == ((0.8485, 0.8485),)
    assert c1.controller.k_ao == 0.048 and c1.controller.r_obs == 7.55
    c2 = shipped("C2")
    assert c2.obstacles[7].position == (70.2350, 79.7749)
    b = shipped("B_modified")
    assert (b.controller.k_at, b.controller.k_aa, b.controller.d_range) == (0.0002, 0.01, 7.2)
    assert shipped("B_standard").controller.kind == "standard"
    a = shipped("A")
    assert a.kind == "autopilot" and len(a.evaders[0].motion.times) == 11
    assert a.evaders[0].motion.at(185.0) == (-1.273, -1.273)


def test_random_draws_are_deterministic_and_keep_apart():
    sc = shipped("PEG_random")
    g1, g2, g3 = sc.realize(), sc.realize(), sc.realize(seed=1)
    assert g1 == g2 and g1 != g3
    assert g1.pursuers[0].position == (0.0, 0.0)
    assert len(g1.obstacles) == 10 and g1.random is None
    pts = [p.position for p in g1.pursuers] + [o.position for o in g1.obstacles]
    radii = [0.3] * 3 + [1.0] * 10
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            assert np.hypot(*np.subtract(pts[i], pts[j])) >= radii[i] + radii[j] + 1.0 - 1e-12
    for p in g1.pursuers[1:]:
        assert -20 <= p.position[0] <= 20 and -5 <= p.position[1] <= 15


def _rejection_oracle(sc, seed, rejected=None):
    """Plain rejection sampling with ``Generator.uniform`` per coordinate, in Python (the
    rejected draws counted into the list ``rejected``, where given)."""
    spec = sc.random
    body = sc.robot.body_radius
    rng = np.random.default_rng(seed)
    placed = [(p.position, body) for i, p in enumerate(sc.pursuers) if i not in spec.pursuers]
    placed += [(e.position, body) for e in sc.evaders] + [
        (o.position, o.radius) for o in sc.obstacles
    ]
    want = []
    for box, radius, n in (
        (spec.pursuer_box, body, len(spec.pursuers)),
        (spec.obstacle_box, spec.obstacle_radius, spec.obstacles),
    ):
        for _ in range(n):
            while True:
                pt = (float(rng.uniform(*box[0])), float(rng.uniform(*box[1])))
                if all(
                    np.hypot(*np.subtract(pt, q)) >= radius + r + spec.min_separation
                    for q, r in placed
                ):
                    break
                if rejected is not None:
                    rejected.append(1)
            placed.append((pt, radius))
            want.append(pt)
    return want


def test_random_draws_are_rejection_sampling_with_rng_uniform():
    """The draw is plain rejection sampling with ``Generator.uniform`` per coordinate (the
    engine draws the stream in blocks; a seed's game must not depend on that)."""
    sc = shipped("PEG_random")
    for seed in (0, 7, 123456, 2**31 - 2, 2**40 + 3):
        g = sc.realize(seed)
        got = [p.position for p in g.pursuers[1:]] + [o.position for o in g.obstacles]
        assert got == _rejection_oracle(sc, seed)  # the same numbers, not close ones


def test_placements_of_many_seeds_equal_the_oracle_also_with_many_rejections():
    """:meth:`Scenario.placements_of` (one compiled pass, each game drawing from its own
    generator as it goes) gives each seed's own draw, where rejections are rare
    (PEG_random) and where they are many (a crowded box), also for seeds beyond int64
    (seeded by NumPy)."""
    from mesc.world import RandomSpec

    peg = shipped("PEG_random")
    crowded = peg.replace(
        random=RandomSpec(
            pursuers=(1, 2), pursuer_box=((-3.0, 3.0), (-2.0, 2.0)), obstacles=12,
            obstacle_box=((10.0, 22.0), (10.0, 22.0)), obstacle_radius=1.0,
            min_separation=0.5,
        )
    )  # fmt: skip
    big = [2**63, 2**63 + 7, 2**64 + 9, 2**100]
    for sc, seeds in ((peg, list(range(200)) + big), (crowded, list(range(60)) + big)):
        rejected: list[int] = []
        pts_p, pts_o = sc.placements_of(seeds)
        for j, seed in enumerate(seeds):
            want = _rejection_oracle(sc, seed, rejected)
            got = [tuple(p) for p in pts_p[j].tolist()] + [tuple(p) for p in pts_o[j].tolist()]
            assert got == want, seed
            assert sc.placements(seed) == (
                want[: len(sc.random.pursuers)],
                want[len(sc.random.pursuers) :],
            )
        if sc is crowded:  # many rejections: streams far longer than the points' doubles
            assert len(rejected) > 20 * len(seeds), len(rejected)


def test_same_file_and_seed_give_bit_identical_trajectories():
    sc = shipped("PEG_random").replace(
        simulation=shipped("PEG_random").simulation.replace(duration=5.0)
    )
    r1 = mesc.simulate(sc.realize(3))
    r2 = mesc.simulate(loads(dumps(sc)).realize(3))
    assert np.array_equal(r1.state, r2.state) and np.array_equal(r1.torque, r2.torque)


def _err(text: str) -> str:
    with pytest.raises(ScenarioError) as exc:
        loads(text, "bad.toml").realize()
    msg = str(exc.value)
    assert msg.startswith("bad.toml: ")
    return msg


@pytest.mark.parametrize(
    "old, new, fragments",
    [
        ('name = "t"', 'name = "t"\ncolour = "red"', ["unknown key `colour`"]),
        (
            'name = "t"',
            'name = "t"\n[robot]\nmas = 62.0',
            ["unknown key `robot.mas`", "did you mean `mass`"],
        ),
        (
            'name = "t"',
            'name = "t"\n[controller]\nk_att = 0.1',
            ["`controller.k_att`", "did you mean `k_at`"],
        ),
        (
            "position = [10.0, 0.0]",
            "position = [10.0, 0.0]\nspeeed = 1.0",
            ["unknown key `pursuers[1].speeed`", "`speed`"],
        ),
        (
            "position = [10.0, 0.0]",
            "position = [10.0, nan]",
            ["`pursuers[1].position[1]`", "finite", "nan"],
        ),
        (
            "position = [10.0, 0.0]",
            "position = [10.0, inf]",
            ["`pursuers[1].position[1]`", "finite", "inf"],
        ),
        (
            "position = [10.0, 0.0]",
            "position = [10.0]",
            ["`pursuers[1].position`", "pair of numbers", "[10.0]"],
        ),
        (
            "position = [10.0, 0.0]",
            'position = ["a", 0.0]',
            ["`pursuers[1].position[0]`", "must be a number", "'a'"],
        ),
        (
            'name = "t"',
            'name = "t"\n[simulation]\ndt = 0.0',
            ["`simulation.dt`", "positive", "0.0"],
        ),
        (
            'name = "t"',
            'name = "t"\n[simulation]\ndt = -0.1',
            ["`simulation.dt`", "positive", "-0.1"],
        ),
        (
            'name = "t"',
            'name = "t"\n[simulation]\ndt = 2.0\nduration = 1.0',
            ["`simulation.dt`", "smaller than", "2.0"],
        ),
        (
            'name = "t"',
            'name = "t"\n[simulation]\nmodel = "exact"',
            ["`simulation.model`", "'full'", "'exact'"],
        ),
        ('name = "t"', 'name = "t"\n[robot]\nmass = -62.0', ["`robot.mass`", "positive", "-62.0"]),
        ('name = "t"', 'name = "t"\n[robot]\nmass = inf', ["`robot.mass`", "finite", "inf"]),
        ('name = "t"', 'name = "t"\n[robot]\ninertia = 0.0', ["`robot.inertia`", "positive"]),
        (
            'name = "t"',
            'name = "t"\n[robot]\nbody_radius = -0.3',
            ["`robot.body_radius`", "positive"],
        ),
        ('name = "t"', 'name = "t"\n[controller]\nk = 0.0', ["`controller.k`", "positive", "0.0"]),
        (
            'name = "t"',
            'name = "t"\n[controller]\nk4 = -1.48',
            ["`controller.k4`", "positive", "-1.48"],
        ),
        (
            'name = "t"',
            'name = "t"\n[controller]\nkind = "pid"',
            ["`controller.kind`", "'mesc'", "'pid'"],
        ),
        ('name = "t"', 'name = "t"\n[controller]\nd_range = nan', ["`controller.d_range`", "nan"]),
        ("radius = 1.0", "radius = 0.0", ["`obstacles[0].radius`", "positive", "0.0"]),
        (
            "position = [40.0, 40.0]",
            "position = [10.5, 0.0]",
            ["`pursuers[1].position`", "inside obstacles[0]"],
        ),
        (
            "position = [10.0, 0.0]",
            "position = [0.2, 0.0]",
            ["`pursuers[1].position`", "on pursuers[0]"],
        ),
        (
            "velocity = [1.0, 0.0]",
            "velocity = [1.0, 0.0]\nschedule = [[0.0, 1.0, 0.0]]",
            ["`evaders[0]`", "exactly one"],
        ),
        (
            "velocity = [1.0, 0.0]",
            "schedule = [[1.0, 1.0, 0.0]]",
            ["`evaders[0].schedule[0][0]`", "must be 0", "1.0"],
        ),
        (
            "velocity = [1.0, 0.0]",
            "schedule = [[0.0, 1.0, 0.0], [0.0, 2.0, 0.0]]",
            ["`evaders[0].schedule[1][0]`", "later"],
        ),
        (
            "velocity = [1.0, 0.0]",
            "schedule = [[0.0, 1.0]]",
            ["`evaders[0].schedule[0]`", "[t, vx, vy]"],
        ),
        (
            "[[pursuers]]\nposition = [10.0, 0.0]",
            "[[pursuers]]\nheading = 1.0",
            ["`pursuers[1].position`", "missing"],
        ),
        (
            "position = [10.0, 0.0]",
            "position = [10.0, 0.0]\ntarget = 3",
            ["`pursuers[1].target`", "evader index", "3"],
        ),
        (
            'name = "t"',
            'name = "t"\n[random]\npursuers = [1]\npursuer_box = [[1.0, 0.0], [0.0, 1.0]]',
            ["`random.pursuer_box`", "min < max"],
        ),
        (
            'name = "t"',
            'name = "t"\n[random]\npursuers = [5]\npursuer_box = [[0.0, 1.0], [0.0, 1.0]]',
            ["`random.pursuers`", "5"],
        ),
        (
            'name = "t"',
            'name = "t"\n[random]\nobstacles = 50\nobstacle_box = [[0.0, 3.0], [0.0, 3.0]]\nmax_tries = 20',
            ["could not place", "min_separation"],
        ),
    ],
)
def test_each_validation_rule_names_field_value_and_expectation(old, new, fragments):
    assert old in BASE
    msg = _err(BASE.replace(old, new, 1))
    for fragment in fragments:
        assert fragment in msg, (fragment, msg)


def test_no_pursuers_or_no_evader_are_rejected():
    no_p = BASE.replace(
        "[[pursuers]]\nposition = [0.0, 0.0]\n[[pursuers]]\nposition = [10.0, 0.0]\n", ""
    )
    assert "at least one pursuer" in _err(no_p)
    no_e = BASE.replace("[[evaders]]\nposition = [20.0, 20.0]\nvelocity = [1.0, 0.0]\n", "")
    assert "at least one evader" in _err(no_e)


def test_invalid_toml_is_a_clean_error():
    assert "not valid TOML" in _err("name = ")


def test_cli_validate_ok_and_bad(tmp_path, capsys):
    good = tmp_path / "good.toml"
    good.write_text(BASE)
    assert cli.main(["validate", str(good)]) == 0
    assert capsys.readouterr().out.startswith("ok: t (game): 2 pursuer(s)")
    bad = tmp_path / "bad.toml"
    bad.write_text(BASE.replace("radius = 1.0", "radius = -1.0"))
    assert cli.main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: `obstacles[0].radius` must be positive, got -1.0" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert cli.main(["validate", str(tmp_path / "missing.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err
