"""B games stepped together: the compiled driver with the learners' commands fed from outside.

:class:`GameBatch` is the simulator of every environment of :mod:`mesc.envs`: one block of
``B`` games ("lanes") of :class:`mesc.driver.Stepper`, advanced by one call per environment
step, with the observations, rewards and episode ends of all games and agents computed as
arrays ``(B, agents, ...)`` -- no Python loop over games or agents in a step.  The single-game
environments are views of a batch of one.

Roles: the robots flagged in ``learners`` hold the commands given from outside over the
step; every other robot follows the scenario's controller kind (pursuers) or evader motion
(evaders), recomputed by the driver at every 5 ms sample exactly as in :func:`mesc.simulate`
(:meth:`mesc.driver.Stepper.advance` with ``given``).  With no learners a batch *is*
:func:`mesc.simulate`, bit for bit.

Games restart lane by lane (:meth:`GameBatch.reset_lanes`): a finished game's lane is
filled with a newly drawn game while the others go on.  The block has one clock, so a
restarted game starts at the block's current sample; everything a game computes from its
own clock is shifted by its start time (balanced allocation, scheduled motions, the times
of the online metrics), so a restarted game of a time-invariant scenario (motions that are
constant velocities or strategies, static obstacles, a controller kind without a clock)
gives the same numbers as the same game started alone, bit for bit (tested).  Two
exceptions, documented in ``docs/envs.md``: a scheduled motion switches on the shifted
time (equal to within rounding), and the true-ESC dither ``cos(w t)`` keeps the block's
clock (its phase at the start of a restarted game is not zero).

Imperfect sensing (``[sensing]``, :mod:`mesc.imperfections`): the pursuers' observations
are built from what their controller measures (:meth:`GameBatch.sensed`), the evaders'
from the true state.  A restarted game's noise is drawn on its own clock (``W.k0``: the
same numbers as the game started alone), and its sensors start as a game's at sample 0
(:func:`_start_sensors`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from .._jit import jit, n_lanes
from .._validate import distance_pair
from ..driver import Stepper, compiled, games_of
from ..errors import ParameterError
from ..imperfections import FLAG_POSITION, FLAG_VELOCITY, measure, unmeasure
from ..metrics import block_formation_errors, formation_error_block
from ..params import ROW
from ..robot import earth_velocity, from_native
from ..stages import make_block
from ..world import Batch, Scenario

#: Samples an open-ended block may run (the games end by the environments' own rules).
OPEN_STEPS = 2**62

#: State fields of a block that are not per lane.
_BLOCK_STATE = {"k"}
#: Work fields that are not per lane (the others, parameters and what the sensing stage
#: found, are copied lane by lane when a lane restarts).
_BLOCK_WORK = {"idx", "moving", "pseen", "pos2", "grp1", "alloc", "imp"}
#: State fields holding times (s) on the block's clock.
_TIMES = ("mins_t", "contact_t", "last_out", "last_out_e", "fail_t", "t_end", "next_alloc")


def default_scenario() -> Scenario:
    """The environments' default game: the paper's Table V game with random starts.

    ``PEG_random`` (3 pursuers, 1 evader on its constant velocity, 10 obstacles of 1 m)
    with every pursuer drawn (pursuer 0 too: no fixed start) and 50 s of game time, i.e.
    1,000 steps of 50 ms.  Every seed gives another game.
    """
    from ..scenario_file import shipped

    base = shipped("PEG_random")
    assert base.random is not None  # the shipped file has its [random] section
    return base.replace(
        name="pursuit_random",
        description="Table V game, every pursuer and obstacle drawn (mesc.envs default)",
        simulation=base.simulation.replace(duration=50.0, record_every=0),
        random=dataclasses.replace(base.random, pursuers=(0, 1, 2)),
    )


def load(scenario) -> Scenario:
    """A scenario from a Scenario, a file path or a shipped name (None: the default)."""
    if scenario is None:
        return default_scenario()
    if isinstance(scenario, Scenario):
        sc = scenario
    else:
        from ..scenario_file import load_scenario

        sc = load_scenario(scenario)
    if sc.kind != "game":
        raise ParameterError(f"`scenario` must be a game (kind = 'game'), got kind {sc.kind!r}")
    return sc


def bounded(d: np.ndarray, scale: float) -> np.ndarray:
    """Relative vectors ``d`` (..., 2) (m) squashed into the unit disc: ``d / (scale + |d|)``.

    Linear near the agent (slope ``1 / scale``), monotone in the distance, below 1 in norm
    whatever the arena size."""
    n = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])
    return d / (scale + n)[..., None]


@dataclasses.dataclass(frozen=True)
class Rewards:
    """Reward weights (dimensionless; see ``docs/envs.md``).

    Attributes
    ----------
    formation : float
        Weight of the dense formation term: a pursuer gets ``-formation * q / max_cycles``
        per step, with ``q = e / (e + length_scale)`` in [0, 1) of its formation error ``e``
        (m), so that a whole episode's dense return lies in ``[-formation, 0]``.
    encircle : float
        Paid once to every pursuer when the game is encircled or an evader is caught
        (a pursuer-evader contact); the evaders pay it.
    collision : float
        Paid once by every pursuer on a contact of pursuers with each other or with an
        obstacle; the evaders get it.
    """

    formation: float = 1.0
    encircle: float = 1.0
    collision: float = 1.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"reward weight `{f.name}` must be a finite number, got {v!r}")


class GameBatch:
    """``num_envs`` games of one scenario, stepped together (see the module docstring).

    Parameters
    ----------
    scenario : Scenario, str or None
        The game template (file path, shipped name or Scenario; None: :func:`default_scenario`).
        Each game is ``scenario.realize(seed)``.
    num_envs : int
        Games ``B`` stepped per call.
    learners : sequence of int, optional
        Robot indices (engine order: pursuers, then evaders) whose commands are given to
        :meth:`step`; default every robot.  The others follow the scenario's laws.
    frame_skip : int
        Control samples of ``dt`` (5 ms in the paper's games) per step, the command held.
    max_cycles : int, optional
        Steps after which a game is truncated (default: the scenario's duration in steps).
        A random walk is drawn for the longer of the scenario's duration and ``max_cycles``
        steps (the template's ``simulation.duration`` is then the latter).
    length_scale : float
        The distance (m) of the bounded observations and of the formation reward.
    rewards : Rewards, optional
        Reward weights.
    terminate_on_encircle, terminate_on_collision : bool
        Whether encirclement (or a capture) and a contact of the pursuers end a game.
    evader_sight : float
        Range (m) within which an evader sees a pursuer (default: everywhere).
    encircle_tolerance : (float, float)
        As :func:`mesc.simulate` (m).
    """

    def __init__(
        self,
        scenario=None,
        num_envs: int = 1,
        *,
        learners: Sequence[int] | None = None,
        frame_skip: int = 10,
        max_cycles: int | None = None,
        length_scale: float = 10.0,
        rewards: Rewards | None = None,
        terminate_on_encircle: bool = True,
        terminate_on_collision: bool = True,
        evader_sight: float = math.inf,
        encircle_tolerance: tuple[float, float] = (1.0, 0.25),
    ) -> None:
        self.template = load(scenario)
        sc = self.template
        if not _count(num_envs):
            raise ParameterError(f"`num_envs` must be a positive integer, got {num_envs!r}")
        if not _count(frame_skip):
            raise ParameterError(f"`frame_skip` must be a positive integer, got {frame_skip!r}")
        if max_cycles is not None and not _count(max_cycles):
            raise ParameterError(f"`max_cycles` must be a positive integer, got {max_cycles!r}")
        if not (isinstance(length_scale, (int, float)) and 0 < length_scale < math.inf):
            raise ParameterError(
                f"`length_scale` must be a positive number (m), got {length_scale!r}"
            )
        if not (isinstance(evader_sight, (int, float)) and evader_sight > 0):
            raise ParameterError(
                f"`evader_sight` must be a positive number (m), got {evader_sight!r}"
            )
        self.num_envs = int(num_envs)
        self.frame_skip = int(frame_skip)
        self.dt = sc.simulation.dt
        self.step_s = self.frame_skip * self.dt
        self.max_cycles = (
            int(max_cycles)
            if max_cycles is not None
            else max(1, math.ceil(sc.simulation.n_steps / self.frame_skip))
        )
        horizon = self.max_cycles * self.step_s
        if sc.draws_motions and horizon > sc.simulation.duration:
            # a random walk is drawn for the game's duration: draw it for the whole episode
            # (a walk that ended would leave the mover on its last leg)
            self.template = sc = sc.replace(simulation=sc.simulation.replace(duration=horizon))
        self.length_scale = float(length_scale)
        self.rewards = Rewards() if rewards is None else rewards
        if not isinstance(self.rewards, Rewards):
            raise ParameterError(
                f"`rewards` must be a mesc.envs.Rewards, got {type(rewards).__name__}"
            )
        self.terminate_on_encircle = bool(terminate_on_encircle)
        self.terminate_on_collision = bool(terminate_on_collision)
        self.evader_sight2 = float(evader_sight) ** 2
        self.tol = distance_pair("encircle_tolerance", encircle_tolerance)
        self.n_p, self.n_e = len(sc.pursuers), len(sc.evaders)
        self.n_o = len(sc.obstacles) + (sc.random.obstacles if sc.random else 0)
        self.n_r = self.n_p + self.n_e
        lrn = list(range(self.n_r)) if learners is None else [int(i) for i in learners]
        if len(set(lrn)) != len(lrn) or any(not 0 <= i < self.n_r for i in lrn):
            raise ParameterError(
                f"`learners` must be distinct robot indices below {self.n_r}, got {list(learners or [])}"
            )
        self.learners = np.array(sorted(lrn), dtype=np.int64)
        self.given = np.zeros(self.n_r, dtype=bool)
        self.given[self.learners] = True
        vmax = sc.robot.speed_limit
        #: Speed (m/s) of a full action: the robots' speed limit (2.5 m/s where it is off).
        self.vmax = float(vmax) if math.isfinite(vmax) else 2.5
        wmax = sc.robot.turn_rate_limit
        self.wmax = float(wmax) if math.isfinite(wmax) else 3.0
        self.stepper: Stepper | None = None
        self.seeds = np.zeros(self.num_envs, dtype=np.int64)
        self._proto_cache: tuple | None | bool = False  # _proto(): False until first used

    def __getstate__(self) -> dict:
        # the stepper holds compiled functions: pickle its arrays, rebuild it on load
        d = self.__dict__.copy()
        st = d.pop("stepper")
        d.pop("_observe_fn", None)
        d["_snapshot"] = None if st is None else (st.batch, st.G, st.S, st.W)
        return d

    def __setstate__(self, d: dict) -> None:
        snap = d.pop("_snapshot")
        self.__dict__.update(d)
        self.stepper = None
        if snap is not None:
            batch, G, S, W = snap
            st = Stepper(batch, self.tol, n_steps=OPEN_STEPS)
            st.G, st.S, st.W = G, S, W
            self.stepper = st
            self._observe_fn = compiled(st.kind)[0]

    # ------------------------------------------------------------------ games

    def _realize(self, seeds) -> list[Scenario]:
        return [self.template.realize(int(s)) for s in seeds]

    def _games_of(self, seeds: np.ndarray):
        """The driver's arrays of the games of ``seeds`` (n,): what
        ``games_of(Batch.from_scenarios(self._realize(seeds)))`` gives, bit for bit.

        Where the template draws only positions (no random walk: every game of it packs
        alike but for the drawn pursuers' and obstacles' positions and the seed that keys
        the imperfections' noise), the games are one packed game with those entries
        replaced (:meth:`mesc.world.Scenario.placements_of`): a restart then costs the draws,
        not a scenario's objects (a test checks the two ways agree)."""
        proto = self._proto()
        if proto is None:
            return games_of(Batch.from_scenarios(self._realize(seeds)))
        G1, rows_p, rows_o = proto
        n = seeds.shape[0]
        G = type(G1)(*(np.repeat(a, n, axis=0) for a in G1))
        pts_p, pts_o = self.template.placements_of(seeds)
        # the native state's first columns are the pose's (robot.to_native)
        G.state[:, rows_p, :2] = pts_p
        G.obs_pos[:, rows_o] = pts_o
        G.params[:, ROW.noise_seed] = seeds.astype(float)
        return G

    def _proto(self):
        """``(games, pursuer rows, obstacle rows)``: one packed game of the template and
        where its drawn positions go; None where the template draws more than positions."""
        if self._proto_cache is False:  # not looked at yet
            tpl = self.template
            if tpl.draws_motions:
                self._proto_cache = None
            else:
                spec = tpl.random
                rows_p = np.asarray(spec.pursuers if spec else (), dtype=np.int64)
                n_fixed = len(tpl.obstacles)
                rows_o = np.arange(n_fixed, n_fixed + (spec.obstacles if spec else 0))
                G1 = games_of(Batch.from_scenarios([tpl.realize(0)]))
                self._proto_cache = (G1, rows_p, rows_o)
        return self._proto_cache

    def reset(self, seeds: Sequence[int]) -> None:
        """Start every lane over with the games of ``seeds`` (B,), at sample 0."""
        arr = np.asarray(seeds, dtype=np.int64).reshape(-1)
        if arr.shape != (self.num_envs,):
            raise ParameterError(f"`seeds` must hold {self.num_envs} seeds, got {arr.shape[0]}")
        self.seeds = arr.copy()
        batch = Batch.from_scenarios(self._realize(arr))
        self.stepper = Stepper(batch, self.tol, n_steps=OPEN_STEPS)
        self._observe_fn = compiled(self.stepper.kind)[0]
        self.k0 = np.zeros(self.num_envs, dtype=np.int64)  # start sample of each lane's game
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self._flags_seen = np.zeros((self.num_envs, 3), dtype=bool)  # encircle/capture, contact
        self.baseline_k = -1
        self._full = np.zeros((self.n_r, 2, self.num_envs))  # the learners' rows are written
        B = self.num_envs
        #: Each game's flags after the last step, (B,) bool (updated in place).
        self.encircled, self.captured = np.zeros(B, dtype=bool), np.zeros(B, dtype=bool)
        self.collided, self.diverged = np.zeros(B, dtype=bool), np.zeros(B, dtype=bool)
        self._update_flags()

    def reset_lanes(self, lanes, seeds) -> None:
        """Restart the games of ``lanes`` with the games of ``seeds``, at the block's sample."""
        st = self._st
        lanes = lane_indices(lanes, self.num_envs)
        if lanes.size == 0:
            return
        seeds = np.asarray(seeds, dtype=np.int64).reshape(-1)
        if seeds.shape != lanes.shape:
            raise ParameterError(
                f"`seeds` must hold one seed per lane ({lanes.size}), got {seeds.shape[0]}"
            )
        sub = self._games_of(seeds)
        k = st.k
        t0 = k * self.dt
        G, sub = _fit(st.G, sub)
        # the lanes as a slice where they are a run (all of them at a synchronised
        # truncation): a slice assigns several times faster than an index array
        at = lanes
        if (
            lanes.size > 1
            and lanes[-1] - lanes[0] == lanes.size - 1
            and (np.diff(lanes) == 1).all()
        ):
            at = slice(int(lanes[0]), int(lanes[-1]) + 1)
        for name, arr in zip(G._fields, G, strict=True):
            arr[at] = getattr(sub, name)
        if t0 > 0.0:  # schedules on the game's clock: shift them to its start
            G.sched_t[lanes] += t0
        st.G = G
        S1, W1 = make_block(G, lanes, self.n_e, st.spec.state_size, st.tol[0], st.tol[1])
        S1.next_alloc[:] = t0
        S1.k[0] = k
        self._observe_fn(S1, W1, G, self.n_p, self.n_e, k)
        if W1.imp[FLAG_POSITION] or W1.imp[FLAG_VELOCITY]:
            _start_sensors(S1, W1, self.n_p, st.full)
        S, W = st.S, st.W
        if S1.bufx.shape[0] != S.bufx.shape[0]:
            raise ParameterError(
                f"a restarted game's sensing delay needs {S1.bufx.shape[0]} samples of "
                f"history, the running block keeps {S.bufx.shape[0]}: every game of a batched "
                "environment must have the same sensing.delay"
            )
        for name, new in zip(S1._fields, S1, strict=True):
            if name not in _BLOCK_STATE:
                getattr(S, name)[..., at] = new
        for name, new in zip(W1._fields, W1, strict=True):
            if name not in _BLOCK_WORK:
                getattr(W, name)[..., at] = new
        W.k0[lanes] = k  # the games' own clock: their random draws are those of a game alone
        W.moving[0] |= W1.moving[0]
        W.imp[:] |= W1.imp  # the imperfections some lane has: the block's or the new ones
        W.pseen[:] |= W1.pseen  # "in some lane": the block's lanes or the new ones
        S.k[1] = int(np.count_nonzero(S.active))
        self.seeds[lanes] = seeds
        self.k0[lanes] = k
        self.steps[lanes] = 0
        self._flags_seen[lanes] = False
        self.baseline_k = -1
        self._update_flags()

    @property
    def _st(self) -> Stepper:
        if self.stepper is None:
            raise ParameterError("call reset() before stepping or observing the environment")
        return self.stepper

    def games(self, lanes=None) -> list[Scenario]:
        """The concrete games now in the lanes (the realised scenarios)."""
        lanes = range(self.num_envs) if lanes is None else lanes
        return [self.template.realize(int(self.seeds[b])) for b in lanes]

    # ------------------------------------------------------------------ stepping

    def baseline(self) -> np.ndarray:
        """What the scenario's laws command now, ``(B, R, 2)`` (m/s, before the speed
        limit): the controller kind for the pursuers, the motions for the evaders."""
        st = self._st
        if self.baseline_k != st.k:
            self._baseline = np.ascontiguousarray(st.commands().transpose(2, 0, 1))
            self.baseline_k = st.k
        return self._baseline

    @property
    def command_buffer(self) -> np.ndarray:
        """The commands the learners hold over the next step, ``(R, 2, B)`` (m/s; rows of
        :attr:`learners`), as :meth:`step` writes them; a caller may write the learners'
        rows itself and call ``step(None)`` (one copy less per step)."""
        self._st  # noqa: B018 - raises before reset()
        return self._full

    def step(self, commands: np.ndarray | None) -> None:
        """Advance every lane by one step, the learners holding ``commands``
        ``(B, L, 2)`` (m/s; the speed limit applies), ``L = len(learners)``; None: the
        learners' rows of :attr:`command_buffer` as they are."""
        st = self._st
        full = self._full
        n_l = self.learners.size
        if commands is not None:
            u = np.asarray(commands, dtype=np.float64)
            if u.shape != (self.num_envs, n_l, 2):
                raise ParameterError(
                    f"commands must have shape (B, learners, 2) = ({self.num_envs}, {n_l}, 2), got {u.shape}"
                )
            if not _put_commands(u, self.learners, full):
                raise ParameterError("commands must be finite (m/s)")
        if n_l == self.n_r:
            st.advance(full, self.frame_skip)
        else:
            st.advance(full, self.frame_skip, given=self.given)
        self.baseline_k = -1
        self._update_flags(tick=True)

    # ------------------------------------------------------------------ what the games show

    def time(self) -> np.ndarray:
        """Each game's own time (s), ``(B,)``."""
        return (self._st.k - self.k0) * self.dt

    def _update_flags(self, tick: bool = False) -> None:
        """The games' flags now (``encircled``, ``captured``, ``collided``, ``diverged``,
        (B,) bool, updated in place: one compiled call, not four NumPy expressions), and
        with ``tick`` one more step counted in :attr:`steps`."""
        st = self._st
        S = st.S
        _flags(
            S.last_out, S.active, S.contact_t, st.k * self.dt, self.steps, tick,
            self.encircled, self.captured, self.collided, self.diverged,
        )  # fmt: skip

    def native_state(self) -> np.ndarray:
        """Native robot states, ``(B, R, 6)`` (see :mod:`mesc.robot`)."""
        S = self._st.S
        return np.stack([S.x, S.y, S.th, S.q3, S.q4, S.q5], axis=-1).transpose(1, 0, 2)

    def named_state(self) -> dict[str, np.ndarray]:
        """Robot states as named arrays ``(B, R)``: x, y, theta, v, omega, vx, vy."""
        st = self._st
        return from_native(
            self.native_state(), st.W.P[ROW.axle_offset][:, None], st.batch.simulation.model
        )

    def sensed(self) -> tuple[np.ndarray, ...]:
        """What the pursuers' controller measures at the block's sample ``k``.

        Returns ``(x, y, ox, oy, vx, vy)``: robot positions (R, B) and obstacle centres
        (K, B) (m), and the evaders' earth-frame velocities (E, B) (m/s) where the
        controller feeds forward a measured one (``controller.target_velocity =
        "measured"`` with a sensing imperfection on it; else ``vx, vy`` are empty (0, B):
        the true velocities stand).  Without a sensing imperfection: the block's true
        arrays themselves.

        This is the sensing stage (:func:`mesc.imperfections.measure`) run at ``k``: an
        observation returned after a step describes the state at the start of the next
        control sample, and this is the measurement the controller gets at that sample
        when the block advances.  The stage is a function of the true state at ``k``,
        the delay buffers of the samples before and the held measurement, and writes only
        the buffer slot of ``k`` and the hold, with that same measurement; so the
        controller's own call at ``k`` gives the same numbers (idempotent, tested), and
        the block's true state is put back.  (Where the controller feeds forward the
        evader's command, the stage's target-velocity part here measures the command held
        from the sample before, unused: the controller's call at ``k`` rewrites the buffer
        slot before reading it, and the hold unless the sample drops out, when both calls
        keep the same hold.)
        """
        st = self._st
        S, W = st.S, st.W
        vel = bool(st.measured and W.imp[FLAG_VELOCITY])
        none = np.empty((0, self.num_envs))
        if not (W.imp[FLAG_POSITION] or vel):
            return S.x, S.y, S.ox, S.oy, none, none
        x, y = np.empty_like(S.x), np.empty_like(S.y)
        ox, oy = np.empty_like(S.ox), np.empty_like(S.oy)
        vx, vy = np.empty((self.n_e, self.num_envs)), np.empty((self.n_e, self.num_envs))
        _sense_now(S, W, self.n_p, self.n_e, st.full, st.measured, x, y, ox, oy, vx, vy)
        return (x, y, ox, oy) + ((vx, vy) if vel else (none, none))

    def obstacles(self) -> tuple[np.ndarray, np.ndarray]:
        """Obstacle centres ``(B, K, 2)`` (m) now and radii ``(B, K)`` (m)."""
        S, W = self._st.S, self._st.W
        return np.stack([S.ox.T, S.oy.T], axis=-1), W.orad.T

    def groups(self) -> np.ndarray:
        """Evader index each pursuer chases now, ``(B, P)``."""
        return self._st.S.grp.T

    def formation_errors(self) -> np.ndarray:
        """Each pursuer's formation error (m), ``(B, P)``: ``|d_target - delta_it|`` plus
        ``|d_nearest fellow - delta_ij|`` where it has fellows
        (:func:`mesc.metrics.formation_error_block`, the one definition)."""
        st = self._st
        err = np.empty((self.n_p, self.num_envs))
        block_formation_errors(
            st.S.x, st.S.y, st.S.grp, st.W.P[ROW.delta_it], st.W.P[ROW.delta_ij], err
        )
        return np.ascontiguousarray(err.T)

    def outcome(self) -> dict[str, np.ndarray]:
        """Rewards ``(B, R)`` of this step, and terminated, truncated ``(B,)``; how many
        games ended (either) in :attr:`n_ended`.

        Call once after each :meth:`step` (the one-off rewards are paid on the step the
        event is first seen)."""
        r, st = self.rewards, self._st
        S, W = st.S, st.W
        B = self.num_envs
        rew = np.empty((B, self.n_r))
        term = np.empty(B, dtype=np.bool_)
        trunc = np.empty(B, dtype=np.bool_)
        self.n_ended = _outcome(
            S.x, S.y, S.grp, W.P[ROW.delta_it], W.P[ROW.delta_ij], self.length_scale,
            self.encircled, self.captured, self.collided, self.diverged, self._flags_seen,
            self.steps, self.max_cycles, r.formation / self.max_cycles, r.encircle,
            r.collision, self.terminate_on_encircle, self.terminate_on_collision, rew, term,
            trunc,
        )  # fmt: skip
        return {"rewards": rew, "terminated": term, "truncated": trunc}

    def metrics(self, lane: int) -> dict:
        """The game metrics of lane ``lane`` so far (the keys of ``metrics.json``), on the
        game's own clock."""
        from ..engine import Result
        from ..metrics import game_metrics

        st = self._st
        out = st.outputs()
        t0 = self.k0[lane] * self.dt
        one = {name: np.asarray(v)[lane : lane + 1].copy() for name, v in out.items()}
        for name in ("minima_t", "contact_t", "fail_time"):
            one[name] = one[name] - t0
        for name in ("encircle_t", "encircle_t_evader"):
            one[name] = np.where(one[name] >= t0, one[name] - t0, one[name])
        batch = Batch.from_scenarios(self.games([lane]))
        empty = np.zeros((1, 0, self.n_r, 6))
        res = Result(
            t=np.zeros(0), state=empty, command=empty[..., :2], torque=empty[..., :2],
            batch=batch, encircle_tolerance=self.tol,
            group=np.zeros((1, 0, self.n_p), dtype=np.int64),
            obstacles=np.zeros((1, 0, self.n_o, 2)), **one,
        )  # fmt: skip
        m = game_metrics(res)
        m["duration_s"] = float(self.time()[lane])
        return m


@jit
def _sense_now(S, W, n_p, n_e, full, measured, x, y, ox, oy, vx, vy):
    """The sensing stage at the block's sample (:meth:`GameBatch.sensed`): the measured
    positions into ``x, y`` (R, nl) and ``ox, oy`` (K, nl) (m), the measured target
    velocities (when the stage measures them) into ``vx, vy`` (E, nl) (m/s); the true
    state back in ``S``."""
    fm = measure(S, W, n_p, n_e, S.k[0], full, measured)
    x[:, :] = S.x
    y[:, :] = S.y
    ox[:, :] = S.ox
    oy[:, :] = S.oy
    if fm == 2:
        vx[:, :] = W.mvx
        vy[:, :] = W.mvy
    unmeasure(S, W)


@jit
def _start_sensors(S, W, n_p, full):
    """The sensors of games that start at a later sample of the block (restarted lanes,
    ``S`` their block) as a game's at sample 0: the positions' delay buffer holds the
    positions at the start (what a game measures before ``t = delay``), the holds the
    first measurement without its noise (overwritten at the game's first sample, which
    never drops out).  (The evaders' delayed feed-forward reads its buffer on the game's
    own clock, :func:`mesc.imperfections.measure`: before ``t = delay`` the game's first
    sample, whether the evader's velocity or its command.)"""
    depth, n_r, nl = S.bufx.shape[0], S.x.shape[0], n_lanes(S.x)
    for ln in range(nl):
        for j in range(S.hx.shape[0]):
            px = S.x[j, ln] if j < n_r else S.ox[j - n_r, ln]
            py = S.y[j, ln] if j < n_r else S.oy[j - n_r, ln]
            for d in range(depth):
                S.bufx[d, j, ln] = px
                S.bufy[d, j, ln] = py
            S.hx[j, ln] = px + (W.bx[j, ln] if j < n_r else 0.0)
            S.hy[j, ln] = py + (W.by[j, ln] if j < n_r else 0.0)
        for e in range(S.hvx.shape[0]):
            r = n_p + e
            vx, vy = earth_velocity(
                S.th[r, ln], S.q3[r, ln], S.q4[r, ln], W.P[ROW.axle_offset, ln], full
            )
            S.hvx[e, ln] = vx
            S.hvy[e, ln] = vy


@jit
def _outcome(x, y, grp, d_it, d_ij, L, encircled, captured, collided, diverged, seen, steps,
             max_cycles, w_dense, w_win, w_col, on_win, on_col, rew, term, trunc):  # fmt: skip
    """One step's rewards ``rew`` (B, R), terminations and truncations (B,) of the block's
    games, from their flags of this sample (:func:`_flags`; the events first seen now are
    marked in ``seen`` (B, 3)); returns how many games ended (terminated or truncated).

    Term by term over the games (inner loops over ``B``, so that they vectorise), each
    game's arithmetic that of a game-by-game loop."""
    n_p, nb = grp.shape
    n_r = x.shape[0]
    q = np.empty((n_p, nb))
    one = np.empty(nb)
    ended = 0
    for b in range(nb):
        win = encircled[b] or captured[b]
        col = collided[b]
        div = diverged[b]
        new_win = win and not seen[b, 0]
        new_col = col and not seen[b, 1]
        seen[b, 0] |= win
        seen[b, 1] |= col
        seen[b, 2] |= div
        one[b] = (w_win if new_win else 0.0) - (w_col if new_col else 0.0)
        term[b] = div or (on_win and win) or (on_col and col)
        trunc[b] = steps[b] >= max_cycles and not term[b]
        ended += 1 if term[b] or trunc[b] else 0
    formation_error_block(x, y, grp, d_it, d_ij, q, np.empty(nb))
    for i in range(n_p):
        for b in range(nb):
            e = q[i, b]
            q[i, b] = e / (e + L)
            rew[b, i] = -w_dense * q[i, b] + one[b]
    for e in range(n_r - n_p):
        for b in range(nb):
            s = 0.0
            n = 0
            for i in range(n_p):
                s += q[i, b] if grp[i, b] == e else 0.0
                n += 1 if grp[i, b] == e else 0
            mean = -w_dense * s / n if n > 0 else 0.0
            rew[b, n_p + e] = -(mean + one[b])
    return ended


@jit
def _put_commands(u, rows, full):
    """The learners' commands ``u`` (B, L, 2) (m/s) into the rows ``rows`` (L,) of the
    driver's commands ``full`` (R, 2, B); False, with nothing written, if one is not
    finite."""
    nb, n_l = u.shape[0], u.shape[1]
    for b in range(nb):
        for i in range(n_l):
            if not (math.isfinite(u[b, i, 0]) and math.isfinite(u[b, i, 1])):
                return False
    for i in range(n_l):
        r = rows[i]
        for b in range(nb):
            full[r, 0, b] = u[b, i, 0]
            full[r, 1, b] = u[b, i, 1]
    return True


@jit
def scale_actions(a, vmax, out):
    """``out[b] = clip(a[b], -1, 1) * vmax``: the environments' actions ``a`` (B, 2) in
    [-1, 1] (each axis times the speed of a full action) as commands (B, 2) (m/s), in one
    compiled pass (NumPy's clip and product cost more than the arithmetic
    at these sizes; the same numbers, the sign of a zero kept); False, with nothing
    written, if an action is not finite."""
    for b in range(a.shape[0]):
        if not (math.isfinite(a[b, 0]) and math.isfinite(a[b, 1])):
            return False
    for b in range(a.shape[0]):
        for q in range(2):
            v = np.float64(a[b, q])
            v = v if v > -1.0 else -1.0
            v = v if v < 1.0 else 1.0
            out[b, q] = v * vmax
    return True


def actions_as_commands(actions, vmax: float, out: np.ndarray) -> str:
    """The environments' actions ``(B, 2)`` in [-1, 1] (an array, a list or a torch
    tensor) as velocity commands (m/s) into ``out`` (B, 2), by :func:`scale_actions`:
    float32 actions as they come (the action space's dtype), any other as float64.  Returns
    ``""``, or what is wrong (nothing written) unless the actions are ``B x 2`` finite
    numbers: "got shape ...", "got a non-finite value"."""
    if hasattr(actions, "detach"):  # a torch tensor
        actions = actions.detach().cpu().numpy()
    a = np.asarray(actions)
    nb = out.shape[0]
    if a.shape != (nb, 2):
        return f"got shape {a.shape}"
    if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        return f"got {a.dtype} values"
    if a.dtype != np.float32:
        a = a.astype(np.float64, copy=False)
    return "" if scale_actions(a, vmax, out) else "got a non-finite value"


@jit
def _flags(last_out, active, contact_t, t_now, steps, tick, encircled, captured, collided,
           diverged):  # fmt: skip
    """The games' flags at ``t_now`` (s) into the (B,) bool arrays: encircled (the last
    sample outside the tolerances lies before now, game live), an evader captured, a
    contact of a pursuer (with a pursuer or an obstacle), blown up; with ``tick``, one
    more step in ``steps`` (B,)."""
    for b in range(last_out.shape[0]):
        steps[b] += 1 if tick else 0
        encircled[b] = last_out[b] < t_now and active[b]
        captured[b] = math.isfinite(contact_t[1, b])
        collided[b] = math.isfinite(contact_t[0, b]) or math.isfinite(contact_t[2, b])
        diverged[b] = not active[b]


def lane_indices(lanes, n: int) -> np.ndarray:
    """``lanes`` (an int or a sequence of ints) as distinct game indices ``0 <= b < n``
    (int64); a ParameterError naming what is wrong otherwise."""
    arr = np.asarray(lanes).reshape(-1)
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ParameterError(f"`lanes` must be game indices (integers), got {lanes!r}")
    arr = arr.astype(np.int64)
    bad = arr[(arr < 0) | (arr >= n)]
    if bad.size:
        raise ParameterError(f"`lanes` must be game indices below {n}, got {int(bad[0])}")
    if np.unique(arr).size != arr.size:
        raise ParameterError(f"`lanes` must be distinct, got {arr.tolist()}")
    return arr


def _count(n) -> bool:
    return bool(isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1)


def _fit(G, sub):
    """``G`` with room for the games ``sub`` (more schedule segments or waypoints: the
    arrays grow, padded as :class:`mesc.world.Batch` pads them)."""
    grow = {}
    pads = {"sched_t": np.inf}
    for name in ("mwps", "sched_t", "sched_v"):
        a, b = getattr(G, name), getattr(sub, name)
        if b.shape[2] > a.shape[2]:
            shape = list(a.shape)
            shape[2] = b.shape[2]
            big = np.full(shape, pads.get(name, 0.0))
            big[:, :, : a.shape[2]] = a
            grow[name] = big
        if b.shape[2] < a.shape[2]:
            shape = list(b.shape)
            shape[2] = a.shape[2]
            pad = np.full(shape, pads.get(name, 0.0))
            pad[:, :, : b.shape[2]] = b
            sub = sub._replace(**{name: pad})
    if sub.kparams.shape[1] != G.kparams.shape[1]:  # one kind per block: cannot happen
        raise ParameterError("a restarted game has other controller parameters than its block")
    return (G._replace(**grow) if grow else G), sub
