"""Every registered controller kind x every evader strategy x both robot models, on every
path (in the style of scipy's ``test_ivp``): a single game, one lane of a 64-game batch,
the environment stepper driven by the kind's own policy, a lane of the batched
environments' simulator, and a sweep row give the same numbers, bit for bit -- or the path
refuses with an error."""

from __future__ import annotations

import numpy as np
import pytest

from mesc import Evader, Obstacle, Pursuer, RandomSpec, Scenario, Schedule, simulate
from mesc.controllers import kinds
from mesc.envs.batched import GameBatch
from mesc.envs.core import GameStepper
from mesc.evaders import Flee, RandomWalk, Waypoints
from mesc.params import EscParams, SimulationParams
from mesc.sweep import SweepSpec, _row_block
from mesc.world import Batch

STRATEGIES = {
    "schedule": lambda: Evader((30.0, 30.0), Schedule((0.0, 0.6), ((0.8, 0.8), (1.0, -0.2)))),
    "waypoints": lambda: Evader(
        (30.0, 30.0), strategy=Waypoints(((34.0, 31.0), (33.0, 36.0)), speed=1.2, reach=0.5)
    ),
    "flee": lambda: Evader((30.0, 30.0), Schedule.constant((0.5, 0.5)), strategy=Flee(1.5, 30.0)),
    "random_walk": lambda: Evader((30.0, 30.0), strategy=RandomWalk(1.0, period=0.4)),
}
FIELDS = ("final_state", "minima", "minima_t", "contact_t", "status", "encircle_t")


def _game(kind: str, strategy: str, model: str, shift: float = 0.0) -> Scenario:
    """A short game in which every term acts: pursuers within d_range of each other, an
    obstacle within r_obs, the evader's strategy switching within the run."""
    return Scenario(
        (Pursuer((24.0 + shift, 25.0)), Pursuer((27.0, 21.0 - shift)), Pursuer((22.0, 31.0))),
        (STRATEGIES[strategy](),),
        (Obstacle((26.0, 27.5), radius=0.8), Obstacle((33.0, 24.0), velocity=(-0.3, 0.2))),
        controller=EscParams(kind=kind),
        simulation=SimulationParams(duration=1.0, model=model, record_every=0),
        seed=5,
    ).realize()


def _bits(x) -> np.ndarray:
    x = np.asarray(x)
    return x.view(np.uint64) if x.dtype == np.float64 else x


CASES = [(k, s, m) for k in kinds() for s in STRATEGIES for m in ("full", "reduced")]


@pytest.mark.parametrize(("kind", "strategy", "model"), CASES)
def test_same_game_on_every_path(kind, strategy, model):
    game = _game(kind, strategy, model)
    single = simulate(game, check=False)
    assert single.status[0] == 0 and np.isfinite(single.final_state).all()

    # one lane of a 64-game batch: the other games differ, lane 37 is this one
    others = [_game(kind, strategy, model, shift=0.05 * (b + 1)) for b in range(63)]
    batch = simulate(Batch.from_scenarios(others[:37] + [game] + others[37:]), check=False)
    for name in FIELDS:
        np.testing.assert_array_equal(
            _bits(getattr(batch, name)[37]), _bits(getattr(single, name)[0]), err_msg=name
        )

    # the environment stepper, every sample commanded by the kind's own policy
    st = GameStepper(game)
    while st.k < st.n_steps:
        assert st.advance(st.baseline(), 1) == -1
    np.testing.assert_array_equal(_bits(st.state), _bits(single.final_state[0]))
    out = st._outputs()
    for name in ("minima", "minima_t", "contact_t", "encircle_t"):
        np.testing.assert_array_equal(_bits(out[name][0]), _bits(getattr(single, name)[0]))

    # the batched environment's simulator with no learner: lane 1 of two games per call
    gb = GameBatch(game, 2, learners=[], frame_skip=1)
    gb.reset([0, 0])
    for _ in range(gb.max_cycles):
        gb.step(np.zeros((2, 0, 2)))
    np.testing.assert_array_equal(_bits(gb.native_state()[1]), _bits(single.final_state[0]))
    np.testing.assert_array_equal(_bits(gb.stepper.outputs()["minima"][1]), _bits(single.minima[0]))

    # a sweep row: the template draws pursuer 1, the row is the game of its seed
    template = game.replace(
        random=RandomSpec(pursuers=(1,), pursuer_box=((26.0, 28.0), (20.0, 22.0)))
    )
    spec = SweepSpec(template, count=2, seed=3)
    rows = _row_block(spec, range(2))
    for r in range(2):
        alone = simulate(spec.game(r)[0], check=False)
        assert rows["min_pursuer_pursuer_m"][r] == alone.minima[0, 0]
        assert rows["min_pursuer_obstacle_m"][r] == alone.minima[0, 2]
        # (the table's norm, over the rows of a block)
        pos = alone.final_state[:, :, :2]
        assert rows["final_pe_0_m"][r] == np.linalg.norm(pos[:, 0] - pos[:, 3], axis=1)[0]


def test_a_stepper_refuses_a_batch_mixing_kinds():
    from mesc.driver import Stepper
    from mesc.errors import ParameterError

    batch = Batch.from_scenarios(
        [_game("modified", "schedule", "full"), _game("pure_pursuit", "schedule", "full")]
    )
    with pytest.raises(ParameterError, match="one controller kind"):
        Stepper(batch)


def test_an_unknown_kind_lists_the_registered_ones():
    from mesc.errors import ParameterError

    with pytest.raises(ParameterError, match="registered controller kind.*'pure_pursuit'"):
        EscParams(kind="no_such_law")


def test_new_kinds_in_a_dask_sweep_give_the_local_rows(tmp_path):
    """pure_pursuit and apollonius as a sweep grid: a local Dask cluster writes the rows of
    the local run (the workers find the kinds in the registry)."""
    import pandas as pd

    distributed = pytest.importorskip("distributed")
    from mesc.sweep import load_results, run_sweep

    template = _game("modified", "schedule", "full").replace(
        random=RandomSpec(pursuers=(1,), pursuer_box=((26.0, 28.0), (20.0, 22.0)))
    )

    def spec():
        return SweepSpec(
            template, count=3, seed=1, chunk_size=2,
            grid={"controller.kind": ["pure_pursuit", "apollonius"]},
        )  # fmt: skip

    run_sweep(spec(), tmp_path / "local")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True, dashboard_address=None
    ) as cluster:
        run_sweep(spec(), tmp_path / "dask", scheduler=cluster.scheduler_address)
    local = load_results(tmp_path / "local").reset_index(drop=True)
    dask = load_results(tmp_path / "dask").reset_index(drop=True)
    assert set(local["controller_kind"]) == {"pure_pursuit", "apollonius"}
    pd.testing.assert_frame_equal(local, dask)


def test_packed_rows_round_trip_the_dataclasses():
    """The packed layout is derived from the dataclass fields: pack then unpack gives the
    same parameters back, and every row name is a field or a documented derived row."""
    from mesc.params import ROW, AutopilotParams, RobotParams, pack, unpack

    esc = EscParams(kind="robust", k_at=0.002, d_range=6.5)
    robot, ap, sim = RobotParams(mass=50.0), AutopilotParams(k4=2.0), SimulationParams(dt=0.01)
    back = unpack(pack(robot, ap, esc, sim), kind="robust", options=esc.options)
    assert back["robot"] == robot and back["autopilot"] == ap and back["controller"] == esc
    assert back["simulation"].dt == sim.dt
    assert pack(robot, ap, esc, sim)[ROW.d_range2] == 6.5**2
    assert len(set(ROW)) == len(ROW)


def test_absurd_values_in_code_are_refused_naming_the_field():
    from mesc.errors import MescError

    with pytest.raises(MescError, match=r"`controller\.k_at` must be at most"):
        EscParams(k_at=1e308)
    with pytest.raises(MescError, match=r"`heading` must be at most 1e\+06 rad"):
        Pursuer((0.0, 0.0), heading=1e308)
