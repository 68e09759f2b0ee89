"""The one simulation driver: the stage list of Fig. 4, compiled once per controller kind.

Every path runs games through the functions here: a recorded game and a 10,000-game sweep
(:func:`run`, a block of one or blocks of up to :data:`BLOCK` games on every core), and the
environments (:class:`Stepper`: the same stages, with the commands fed from outside).
The stages are :mod:`mesc.stages`; the wiring of one sample is :func:`_drive` (the loop)
and :func:`_observe`, in the order of the paper's Fig. 4::

    observe(k):   allocate -> move obstacles -> sense -> metrics
    drive(k):     evaders -> limit -> measure -> control -> unmeasure -> limit
                  -> autopilot -> actuate -> record -> disturb -> plant -> wheel limit
                  -> check, then observe(k + 1)
    control(k):   sense (on the measurements, if they differ) -> CONTROLLER

``measure``/``unmeasure``, ``actuate``, ``disturb`` and the wheel limit are the
imperfections (:mod:`mesc.imperfections`); each returns at once where no game of the block
has one.

``MOTION`` is the dispatch over the registered motion strategies
(:func:`mesc.evaders.motion_dispatch`), bound when the templates are compiled
(:func:`mesc._jit.specialise`), with every stage inlined into the loop.  The controller
is the one stage a kind brings: the loop is compiled once for every kind and calls the
kind's controller (:func:`_control`, with ``CONTROLLER``, the registered kind's stage of
:mod:`mesc.controllers`, bound and inlined) through its address, ``ctrl``
(:func:`control_address`), once a sample.  A new kind, or an edited plug-in, compiles its
controller alone, in seconds.  The templates below are plain Python over those names;
:func:`compiled` returns the compiled set.
"""

from __future__ import annotations

import math
from collections import namedtuple
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from . import stages as stg
from ._jit import address_of, function_at, jit, kernel, n_lanes, specialise, value_at
from .controllers import get_controller
from .errors import ParameterError
from .esc import esc_gradient
from .evaders import motion_dispatch
from .imperfections import (
    FLAG_POSITION,
    FLAG_VELOCITY,
    actuate,
    disturb,
    limit_wheels,
    measure,
    unmeasure,
)
from .params import ROW
from .stages import (
    Games,
    Record,
    allocate,
    autopilot,
    check_commit,
    evader_commands,
    integrate,
    limit_commands,
    make_block,
    move_obstacles,
    obstacles_move,
    record,
    record_rest,
    sense,
    store_block,
    update_metrics,
)

#: Most games advanced together in one block (a few vector registers of float64 per array;
#: more only costs cache).
BLOCK = 64


# ---------------------------------------------------------------- templates


def _observe(S, W, G, n_p, n_e, k):
    """The observation of sample ``k``: allocation, obstacles, sensing, online metrics."""
    t = k * W.P[ROW.dt, 0]
    allocate(S, W, n_p, n_e, t)
    move_obstacles(S, W, G, MOTION, n_p, n_e, k, t)  # noqa: F821 - bound by specialise
    if n_e == 1:  # one evader: the constant (see _control)
        sense(S, W, n_p, np.int64(1))
        update_metrics(S, W, n_p, np.int64(1), t)
    else:
        sense(S, W, n_p, n_e)
        update_metrics(S, W, n_p, n_e, t)


def _drive(S0, W0, G, rec, n_e, k1, n_steps, full, euler, measured, hold, given, gu, idx,
           block, b0, b1, nz, tol, out, ctrl):  # fmt: skip
    """The driver loop of Fig. 4: advance blocks of games sample by sample.

    Two uses, one compiled function per controller kind (the loop compiled once):

    * ``b1 > b0``, a batch (:func:`run`): the blocks ``b0..b1-1`` of ``block`` lanes of
      the games ``idx`` of ``G`` are made (:func:`mesc.stages.make_block`), observed at
      t = 0 and run to ``n_steps`` (the commands computed at every sample, ``hold`` 0),
      their online outputs stored into ``out`` (:data:`Outputs`, game-major).  Without
      the GIL: :func:`run` calls it on every core, each thread on its own blocks.
    * ``b1 == b0``, the environments (:class:`Stepper`): the block ``S0, W0`` is advanced
      from its sample ``S0.k[0]`` to ``k1`` (observed); ``hold`` 1, the commands in
      ``S.ux``, ``S.uy`` are given and held (the sensing stage still runs at every sample,
      for the observations' measurements); 2, the motions and the controller compute them
      at every sample except for the robots ``r`` with ``given[r]`` (R,), which hold
      ``gu[r]`` (R, 2, nl) (learning agents among the baseline ones; the evaders' given
      commands are in place before the controller reads them).

    ``ctrl`` is the address of the kind's controller (:func:`control_address`), called
    once a sample (:func:`_through`): the loop is compiled once for every kind.

    At the last sample of a recorded game the commands and torques are computed and
    recorded, without a step.  Returns the number of live lanes (of the last block).
    """
    n_p = G.state.shape[1] - n_e
    n_r = G.state.shape[1]
    live = 1
    blocks = b1 > b0
    for blk in range(b0, b1 if blocks else b0 + 1):
        if blocks:
            lo = blk * block
            lanes = idx[lo : min(lo + block, idx.shape[0])]
            S, W = make_block(G, lanes, n_e, nz, tol[0], tol[1])
            OBSERVE(S, W, G, n_p, n_e, S.k[0])  # noqa: F821 - bound by specialise
            kk1 = n_steps
        else:
            S, W = S0, W0
            kk1 = k1
        dt = W.P[ROW.dt, 0]
        k = S.k[0]
        live = 1
        sp, wp = address_of(S), address_of(W)  # what the controller is handed (_through)
        # the evaders' commands (limited) are held in S.ux, S.uy until their schedules
        # change (evader_commands says when); nothing else writes those rows within this
        # call, and they are computed afresh at its first sample
        until = -math.inf
        while True:
            t = k * dt
            last = k >= kk1
            if last and not (rec.every > 0 and k == n_steps):
                break
            if hold != 1:
                if not t + 1e-9 * dt < until:
                    until = evader_commands(S, W, G, MOTION, n_p, n_e, t)  # noqa: F821
                    if hold == 2:
                        _give(S, given, gu, n_p, n_r)
                    limit_commands(S, W, n_p, n_r)
                fm = measure(S, W, n_p, n_e, k, full, measured)
                _through(ctrl, sp, wp, n_p, n_e, k, t, full, fm)
                unmeasure(S, W)
                if hold == 2:
                    _give(S, given, gu, 0, n_p)
                limit_commands(S, W, 0, n_p)
            elif W.imp[FLAG_POSITION] or W.imp[FLAG_VELOCITY]:
                # no controller reads them, but the sensors run at every sample: the delay
                # buffers and the held measurements stay a controlled game's (what the
                # environments' observations read, mesc.envs.batched.GameBatch.sensed)
                measure(S, W, n_p, n_e, k, full, measured)
                unmeasure(S, W)
            autopilot(S, W, full)
            actuate(S, W, k)
            record(S, W, rec, k)
            if last:
                break
            disturb(S, W, k)
            integrate(S, W, full, euler)
            limit_wheels(S, W, full)
            live = check_commit(S, W, full, k)
            k += 1
            S.k[0] = k
            if live == 0:
                break
            OBSERVE(S, W, G, n_p, n_e, k)  # noqa: F821
        if blocks:
            if live == 0:  # every game failed before the end: the rows after it
                record_rest(S, W, rec)
            store_block(S, W, n_e, out.final, out.minima, out.minima_t, out.contact_t,
                        out.status, out.fail_robot, out.fail_time, out.encircle_t,
                        out.encircle_t_evader, out.group_final)  # fmt: skip
    return live


@kernel
def _give(S, given, gu, r0, r1):
    """``S.ux, S.uy = gu`` in the rows ``r0..r1-1`` flagged in ``given``."""
    for r in range(r0, r1):
        if given[r]:
            for ln in range(n_lanes(S.x)):
                S.ux[r, ln] = gu[r, 0, ln]
                S.uy[r, ln] = gu[r, 1, ln]


def _control(S, W, n_p, n_e, k, t, full, fm):
    """The controller at sample ``k`` (time ``t``), from the measurements: the sensing
    stage again on the measured positions (where they differ from the true ones), then
    the kind's stage (``CONTROLLER``); ``fm`` the feed-forward mode of
    :func:`mesc.imperfections.measure`."""
    # with one evader the stages get n_e as the constant 1: their loops over lanes then
    # read its row, not each lane's target row through the groups (a gather per lane);
    # the same arithmetic, the same bits (the gain: docs/architecture.md).  np.int64(1),
    # not a literal 1: a literal is a numba signature of its own (a second compile of
    # each stage), and LLVM folds the constant once the stage is inlined
    if n_e == 1:
        if W.imp[FLAG_POSITION]:
            sense(S, W, n_p, np.int64(1))
        CONTROLLER(S, W, n_p, np.int64(1), k, t, full, fm)  # noqa: F821 - bound by specialise
    else:
        if W.imp[FLAG_POSITION]:
            sense(S, W, n_p, n_e)
        CONTROLLER(S, W, n_p, n_e, k, t, full, fm)  # noqa: F821


#: The signature of a kind's controller called through its address (:func:`_control_at`):
#: the block's addresses (:func:`mesc._jit.address_of`), ``n_p``, ``n_e``, ``k``, ``t``,
#: ``full``, the feed-forward mode.
_AT = numba.types.none(
    numba.types.voidptr, numba.types.voidptr, numba.types.int64, numba.types.int64,
    numba.types.int64, numba.types.float64, numba.types.boolean, numba.types.int64,
)  # fmt: skip
_AT_TYPE = numba.types.FunctionType(_AT)


@kernel
def _through(ctrl, sp, wp, n_p, n_e, k, t, full, fm):
    """The kind's controller (:func:`_control_at`) called through its address ``ctrl``,
    with the block's addresses ``sp``, ``wp``."""
    function_at(ctrl, _AT_TYPE)(sp, wp, n_p, n_e, k, t, full, fm)


def _control_at(sp, wp, n_p, n_e, k, t, full, fm):
    """The kind's :func:`_control` (``KIND_CONTROL``) on the block at the addresses ``sp``,
    ``wp`` (of the named-tuple types ``STATE``, ``WORK``): compiled on its own, with its
    stage inlined, and called through its address by the loops (:func:`control_address`)."""
    S = value_at(sp, STATE)  # noqa: F821 - bound by specialise
    W = value_at(wp, WORK)  # noqa: F821
    KIND_CONTROL(S, W, n_p, n_e, k, t, full, fm)  # noqa: F821


def _commands(S, W, G, n_p, n_e, full, measured, raw, ctrl):
    """The commands the evaders' motions and the controller (at the address ``ctrl``) give
    at the block's sample: evaders' raw commands into ``raw`` (E, 2, nl), then limited into
    ``S.ux``; the pursuers' commands (before the limit) into ``S.ux``, ``S.uy``."""
    k = S.k[0]
    t = k * W.P[ROW.dt, 0]
    n_r = S.x.shape[0]
    evader_commands(S, W, G, MOTION, n_p, n_e, t)  # noqa: F821
    for e in range(n_e):
        for ln in range(n_lanes(S.x)):
            raw[e, 0, ln] = S.ux[n_p + e, ln]
            raw[e, 1, ln] = S.uy[n_p + e, ln]
    limit_commands(S, W, n_p, n_r)
    fm = measure(S, W, n_p, n_e, k, full, measured)
    _through(ctrl, address_of(S), address_of(W), n_p, n_e, k, t, full, fm)
    unmeasure(S, W)


@jit
def _limit_all(S, W):
    limit_commands(S, W, 0, S.x.shape[0])


# ---------------------------------------------------------------- compiled sets

_compiled: dict = {}
_observes: dict = {}


def observe_stage(motion=None):
    """The observation stage (:func:`_observe`) with the motion dispatch bound, compiled as
    a function of its own: shared by every controller kind (the environments observe a
    restarted lane with it)."""
    motion = motion_dispatch() if motion is None else motion
    if motion not in _observes:
        _observes[motion] = specialise(
            _observe, "observe", loop=True, MOTION=motion, piece="the observation stage"
        )
    return _observes[motion]


#: The compiled functions a game runs with (:func:`compiled`): the observation stage, the
#: driver loop of batches (:func:`_drive`) and the baseline commands (:func:`_commands`),
#: each compiled once for every controller kind (the loop and the commands take the kind's
#: :func:`control_address`).
Driver = namedtuple("Driver", ["observe", "drive", "commands"])

#: The online outputs of a batch, game-major (:func:`run`; :func:`mesc.stages.store_block`).
Outputs = namedtuple(
    "Outputs",
    ["final", "minima", "minima_t", "contact_t", "status", "fail_robot", "fail_time",
     "encircle_t", "encircle_t_evader", "group_final"],
)  # fmt: skip


def compiled(kind: str) -> Driver:
    """The compiled driver functions (:data:`Driver`) a game of ``kind`` runs with: the
    same for every kind (``kind`` is checked), compiled on first use and cached on disk
    under the key of the code each reaches (:func:`mesc._jit.code_key`); what is the
    kind's own is its :func:`control_stage`."""
    get_controller(kind)
    motion = motion_dispatch()
    if motion not in _compiled:
        commands = specialise(_commands, "commands", MOTION=motion, piece="the baseline commands")
        _compiled[motion] = Driver(observe_stage(motion), shared_loop(), commands)
    return _compiled[motion]


_shared: dict = {}


def shared_loop(lanes: int = 0, stepping: bool = False):
    """The driver loop (:func:`_drive`), compiled once for every controller kind (the
    kind's controller is its argument ``ctrl``, :func:`control_address`).

    ``lanes`` 0: blocks of any size; 1: a block of one game (compiled with the lane count
    known, see :func:`mesc._jit.specialise`: the same arithmetic in the same order, the
    same bits, tested).  ``stepping``: the environments' loop (:class:`Stepper`), compiled
    without reference counting: with it, every call from Python wrapped each of the
    block's 120 arrays in a memory record, 11 us more per environment step.  A Stepper
    never asks it to make blocks (``b1 == b0``), the one thing that needs the counting."""
    motion = motion_dispatch()
    if (motion, lanes, stepping) not in _shared:
        name = ("step" if stepping else "drive") + ("1" if lanes else "")
        what = "the environments' driver loop" if stepping else "the driver loop"
        one = " (one game a block)" if lanes else " (blocks of games)"
        _shared[motion, lanes, stepping] = drive_loop(
            name, lanes=lanes, loop=stepping, piece=f"{what}{one}"
        )
    return _shared[motion, lanes, stepping]


def compiled_single(kind: str):
    """The driver loop of blocks of one game (:func:`shared_loop` with ``lanes`` 1; the
    same for every kind, ``kind`` is checked)."""
    get_controller(kind)
    return shared_loop(1)


def step_loop(kind: str, lanes: int = 0):
    """The environments' driver loop (:func:`shared_loop` with ``stepping``; ``lanes`` 1:
    for a Stepper of one game; the same for every kind, ``kind`` is checked)."""
    get_controller(kind)
    return shared_loop(lanes, stepping=True)


def drive_loop(
    name: str, *, lanes: int = 0, observe_parts: dict | None = None, piece: str | None = None,
    loop: bool = False, **bindings,
):  # fmt: skip
    """The driver loop (:func:`_drive`), compiled as ``name``.

    The motion dispatch and the observe stage (inlined: a call per sample would pass every
    array of the block) are bound; ``lanes`` as in :func:`mesc._jit.specialise`, ``loop``
    without reference counting.  ``observe_parts`` rebind names of the observe stage
    (``allocate``, ``update_metrics``) and ``bindings`` those of the loop (``OBSERVE``):
    ``benchmarks/stage_cost.py`` leaves a stage out that way."""
    motion = motion_dispatch()
    parts = dict(observe_parts or {})
    inline_name = f"observe_in_{name}" if parts else "observe_in"
    observe = specialise(_observe, inline_name, inline=True, MOTION=motion, **parts)
    bind = {"MOTION": motion, "OBSERVE": observe, **bindings}
    return specialise(_drive, name, lanes=lanes, piece=piece, loop=loop, **bind)


def _control_of(stage, tag: str):
    """The controller template (``_control``) with the kind's ``stage`` bound, inlined."""
    return specialise(_control, f"control_in_{tag}", inline=True, CONTROLLER=stage)


_controls: dict = {}
_addresses: dict = {}


def control_stage(kind: str, lanes: int = 0, state=None, work=None, stage=None):
    """The kind's controller (:func:`_control_at`, its stage, or ``stage``, bound) for
    blocks of ``lanes`` lanes (0: any) of the numba types ``state``, ``work`` (default: a
    PEG game's block), compiled on its own (its own cache entry, keyed by the code of the
    kind's law): what a new kind, or an edited plug-in, compiles, in a few seconds."""
    spec = get_controller(kind)
    stage = spec.stage if stage is None else stage
    if state is None or work is None:
        state, work = _default_block_types()
    key = (stage, lanes, state, work)
    if key not in _controls:
        tag = getattr(stage, "__name__", spec.name)
        one = " (one game a block)" if lanes else ""
        _controls[key] = specialise(
            _control_at, f"control_{tag}{'_lanes1' if lanes else ''}", lanes=lanes,
            pointer=True, KIND_CONTROL=_control_of(stage, tag), STATE=state, WORK=work,
            piece=f"the controller of {spec.name!r}'s stage {tag}{one}",
        )  # fmt: skip
    return _controls[key]


def _default_block_types():
    """The numba types of a block (of a PEG game): the same for every game."""
    from .engine import Batch
    from .scenario_file import shipped

    batch = Batch.from_scenarios([shipped("PEG_random").realize(0)])
    S, W = make_block(games_of(batch), np.zeros(1, dtype=np.int64), 1, 0, 1.0, 1.0)
    return numba.typeof(S), numba.typeof(W)


def control_address(kind: str, lanes: int, S, W, stage=None) -> np.int64:
    """The address of the kind's :func:`control_stage` compiled for blocks like ``S``, ``W``
    (of ``lanes`` lanes, 0: any): the ``ctrl`` argument of the driver's loops and
    commands, which call it once a sample (for a block of games: once a block-step).

    An integer, not numba's first-class function argument: that one costs 5 us a call
    from Python to unbox (a sixth of an environment step of one game).  The compiled
    function stays alive in this module's table."""
    disp = control_stage(kind, lanes, numba.typeof(S), numba.typeof(W), stage)
    if disp not in _addresses:
        disp.compile(_AT.args)
        cres = disp.overloads[_AT.args]
        name = cres.fndesc.llvm_cfunc_wrapper_name
        _addresses[disp] = np.int64(cres.library.get_pointer_to_function(name))
    return _addresses[disp]


def games_of(batch) -> Games:
    """The batch's arrays as the drivers take them (native states at t = 0)."""
    from .robot import to_native

    sim = batch.simulation
    state = np.empty((batch.size, batch.n_robots, 6))
    for b in range(batch.size):
        state[b] = to_native(batch.pose[b], float(batch.params[b, ROW.axle_offset]), sim.model)
    return Games(
        state, batch.target, batch.params, batch.kparams, batch.mkind, batch.mpar, batch.mwps,
        batch.mwps_n, batch.sched_t, batch.sched_v, batch.sched_n, batch.obs_pos,
        batch.obs_radius,
    )  # fmt: skip


def block_size(n_games: int) -> int:
    """Lanes per block for ``n_games``: up to :data:`BLOCK`, and at least one block per
    core while there are enough games (the numbers do not depend on it)."""
    return max(1, min(BLOCK, math.ceil(n_games / numba.get_num_threads())))


#: No robot holds given commands (the batch's and a Stepper's ``given``, ``gu``).
_NO_GIVEN = np.zeros(0, dtype=np.bool_)
_NO_GU = np.zeros((0, 2, 0))
#: No games to make blocks of (a Stepper's ``idx``).
_NO_IDX = np.zeros(0, dtype=np.int64)


def _outputs(bsz: int, n_r: int, n_e: int, target) -> dict:
    """The online outputs of ``bsz`` games before they run (:data:`Outputs`' fields)."""
    return {
        "final": np.zeros((bsz, n_r, 6)),
        "minima": np.full((bsz, 3), np.inf),
        "minima_t": np.full((bsz, 3), np.nan),
        "contact_t": np.full((bsz, 3), np.nan),
        "status": np.zeros(bsz, dtype=np.int64),
        "fail_robot": np.full(bsz, -1, dtype=np.int64),
        "fail_time": np.full(bsz, np.nan),
        "encircle_t": np.full(bsz, np.nan),
        "encircle_t_evader": np.full((bsz, n_e), np.nan),
        "group_final": np.ascontiguousarray(target, dtype=np.int64).copy(),
    }


def _on_threads(drive, S0, W0, args: tuple, nz: int, tol: tuple, outs, ctrl) -> None:
    """A batch through ``drive`` (a :func:`_drive`): its blocks (``args`` ends with the
    games ``idx`` and the block size), split in contiguous runs of blocks over
    ``numba.get_num_threads()`` threads (a few runs per thread, for the balance).  The
    loop releases the GIL, and each block writes only its own games' rows, so the numbers
    do not depend on the split."""
    idx, lanes = args[-2], args[-1]
    n_blocks = -(-len(idx) // lanes)
    threads = min(numba.get_num_threads(), n_blocks)
    if threads <= 1:
        drive(S0, W0, *args, 0, n_blocks, nz, tol, outs, ctrl)
        return
    cuts = np.linspace(0, n_blocks, min(n_blocks, 4 * threads) + 1).astype(np.int64)
    with ThreadPoolExecutor(threads) as pool:
        jobs = [
            pool.submit(drive, S0, W0, *args, int(a), int(b), nz, tol, outs, ctrl)
            for a, b in zip(cuts[:-1], cuts[1:], strict=True)
            if b > a
        ]
        for job in jobs:
            job.result()


def run(batch, *, record_every: int, tol: tuple[float, float], block: int | None = None):
    """Run every game of ``batch`` (grouped by controller kind and feed-forward) through the
    driver; returns the raw outputs as a dict of arrays (see :class:`mesc.engine.Result`)."""
    sim = batch.simulation
    n_steps = sim.n_steps
    bsz, n_r, n_p, n_e = batch.size, batch.n_robots, batch.n_pursuers, batch.n_evaders
    n_o = batch.n_obstacles
    n_rec = n_steps // record_every + 1 if record_every else 0
    G = games_of(batch)
    # static obstacles are recorded once: one row, viewed over the time axis at the end
    n_rec_o = n_rec if n_rec and n_o and obstacles_move(G, n_e) else min(n_rec, 1)
    # unfilled: the record stage writes every row (NaN after a game's failure), so the
    # memory is written once, not filled first (a 100 s game records 7 MB)
    rec = Record(
        int(record_every),
        np.empty((bsz, n_rec, n_r, 6)),
        np.empty((bsz, n_rec, n_r, 2)),
        np.empty((bsz, n_rec, n_r, 2)),
        np.empty((bsz, n_rec, n_p), dtype=np.int64),
        np.empty((bsz, n_rec_o, n_o, 2)),
    )
    outs = Outputs(**_outputs(bsz, n_r, n_e, batch.target))
    full = sim.model == "full"
    euler = sim.integrator == "euler"
    groups: dict = {}
    for b in range(bsz):
        groups.setdefault((batch.kinds[b], bool(batch.measured[b])), []).append(b)
    for (kind, measured), members in groups.items():
        spec = get_controller(kind)
        idx = np.asarray(members, dtype=np.int64)
        lanes = block or block_size(len(idx))
        # a block of one game: the loop compiled for exactly one lane
        one = 1 if lanes == 1 else 0
        drive = shared_loop(one)
        # the loop's own block argument, unused by a batch (it makes its blocks): one of
        # the batch's, so that the types are the environments' (one compiled signature)
        S0, W0 = make_block(G, idx[:1], n_e, spec.state_size, 1.0, 1.0)
        ctrl = control_address(kind, one, S0, W0)
        args = (
            G, rec, n_e, np.int64(0), n_steps, full, euler, measured, np.int64(0), _NO_GIVEN,
            _NO_GU, idx, lanes,
        )  # fmt: skip
        _on_threads(
            drive, S0, W0, args, spec.state_size, (float(tol[0]), float(tol[1])), outs, ctrl
        )
    out = outs._asdict()
    out["final_state"] = out.pop("final")
    out["minima"] = np.sqrt(out["minima"])
    out["t"] = np.arange(n_rec) * record_every * sim.dt
    out["state"], out["command"], out["torque"], out["group"] = (
        rec.state,
        rec.command,
        rec.torque,
        rec.group,
    )
    out["obstacles"] = (
        rec.obstacles
        if n_rec_o == n_rec
        else np.broadcast_to(rec.obstacles, (bsz, n_rec, n_o, 2))  # read-only, no copy
    )
    return out


# ---------------------------------------------------------------- stepping from outside


class Stepper:
    """A block of games advanced by commands given from outside (the environments).

    The same stages as :func:`run`: :meth:`commands` computes what the evaders' motions
    and the controller kind would command now (the baseline policies); :meth:`advance`
    holds the given commands (limited by the speed limit, as every command) for some
    samples.  With the baseline's commands and one sample per call it gives the numbers of
    :func:`mesc.engine.simulate` bit for bit.

    Parameters
    ----------
    batch : Batch
        The games (one controller kind and feed-forward setting for all).
    tol : (float, float)
        Encirclement tolerances (m).
    n_steps : int, optional
        Samples the games may run (default: the scenario's duration; the batched
        environments, which restart games lane by lane, run an open-ended block).
    """

    def __init__(self, batch, tol=(1.0, 0.25), n_steps: int | None = None) -> None:
        kinds = set(zip(batch.kinds, map(bool, batch.measured), strict=True))
        if len(kinds) != 1:
            raise ParameterError(
                "a Stepper needs one controller kind and one target_velocity for all its games,"
                f" got {sorted(kinds)}"
            )
        ((kind, measured),) = kinds
        self.batch = batch
        self.kind = kind
        self.measured = measured
        self.spec = get_controller(kind)
        self.G = games_of(batch)
        self.n_p, self.n_e = batch.n_pursuers, batch.n_evaders
        self.full = batch.simulation.model == "full"
        self.euler = batch.simulation.integrator == "euler"
        self.n_steps = batch.simulation.n_steps if n_steps is None else int(n_steps)
        self.dt = batch.simulation.dt
        self._no_given = _NO_GIVEN
        self._no_gu = _NO_GU
        self.tol = (float(tol[0]), float(tol[1]))
        self._observe, _, self._commands = compiled(kind)
        # one game: its loop compiled for one lane
        self._lanes = 1 if batch.size == 1 else 0
        self._drive = step_loop(kind, lanes=self._lanes)
        # the loop's batch arguments, unused when stepping (types as a batch's: one
        # compiled signature for both)
        self._outs = Outputs(**_outputs(0, batch.n_robots, self.n_e, batch.target[:0]))
        self._rec = Record(
            0, np.zeros((0, 0, 1, 6)), np.zeros((0, 0, 1, 2)), np.zeros((0, 0, 1, 2)),
            np.zeros((0, 0, 1), dtype=np.int64), np.zeros((0, 0, 1, 2)),
        )  # fmt: skip
        self.reset(np.arange(batch.size))

    def reset(self, idx=None) -> None:
        """Start the games over (all, or the lanes ``idx``... of a new batch: all)."""
        lanes = np.arange(self.batch.size, dtype=np.int64)
        self.S, self.W = make_block(
            self.G, lanes, self.n_e, self.spec.state_size, self.tol[0], self.tol[1]
        )
        self._z_after: tuple | None = None
        self._observe(self.S, self.W, self.G, self.n_p, self.n_e, np.int64(0))
        self.raw = np.zeros((self.n_e, 2, self.batch.size))
        self._ctrl = control_address(self.kind, self._lanes, self.S, self.W)

    @property
    def k(self) -> int:
        """The sample the games are at."""
        return int(self.S.k[0])

    @property
    def t(self) -> float:
        """Time (s)."""
        return self.k * self.dt

    def commands(self) -> np.ndarray:
        """What the baseline would command now, ``(R, 2, B)`` (m/s, before the limit): the
        evaders' motions (strategy or schedule) and the controller kind's stage."""
        S = self.S
        # a query: the controller's memory (S.z) is left as it was.  Where the driver then
        # runs the controller itself (advance with `given`) it advances the memory once, as
        # in a game; where the commands are given (the query's are the baseline's), the
        # memory after the query is the sample's (kept for advance)
        z = S.z.copy()
        self._commands(
            S, self.W, self.G, self.n_p, self.n_e, self.full, self.measured, self.raw, self._ctrl
        )
        self._z_after = (self.k, S.z.copy())
        S.z[:] = z
        out = np.empty((self.batch.n_robots, 2, self.batch.size))
        out[: self.n_p, 0] = S.ux[: self.n_p]
        out[: self.n_p, 1] = S.uy[: self.n_p]
        out[self.n_p :] = self.raw
        return out

    def advance(self, commands: np.ndarray, n_samples: int = 1, given=None) -> int:
        """Hold ``commands`` (R, 2, B) (m/s; limited here) for ``n_samples`` samples;
        returns the number of live games.

        ``given`` (R,) bool, optional: only the robots flagged hold their ``commands``; the
        others follow the evaders' motions and the controller kind, recomputed at every
        sample as in :func:`run` (learning agents among baseline opponents).
        """
        S = self.S
        k1 = min(self.k + int(n_samples), self.n_steps)
        if given is None:
            S.ux[:] = commands[:, 0]
            S.uy[:] = commands[:, 1]
            _limit_all(S, self.W)
            hold, flags, gu = 1, self._no_given, self._no_gu
            if self._z_after is not None and self._z_after[0] == self.k:
                S.z[:] = self._z_after[1]  # the controller's memory as the query left it
        else:
            hold = 2
            flags = np.ascontiguousarray(given, dtype=np.bool_)
            gu = np.ascontiguousarray(commands, dtype=np.float64)
            if (
                flags.shape != (self.batch.n_robots,)
                or gu.shape != S.ux.shape[:1] + (2,) + S.ux.shape[1:]
            ):
                raise ParameterError(
                    f"`given` must be (R,) = ({self.batch.n_robots},) and `commands` (R, 2, B), "
                    f"got {flags.shape} and {gu.shape}"
                )
        self._z_after = None
        live = self._drive(
            S, self.W, self.G, self._rec, self.n_e, k1, self.n_steps, self.full,
            self.euler, self.measured, hold, flags, gu, _NO_IDX, 1, 0, 0, 0, self.tol,
            self._outs, self._ctrl,
        )  # fmt: skip
        return int(live)

    def outputs(self) -> dict:
        """The online outputs so far (as :func:`run` returns them)."""
        out = _outputs(self.batch.size, self.batch.n_robots, self.n_e, self.batch.target)
        store_block(self.S, self.W, self.n_e, *out.values())
        out["final_state"] = out.pop("final")
        out["minima"] = np.sqrt(out["minima"])
        return out


# ---------------------------------------------------------------- NumPy-level helpers


def _block_at(positions, n_p, obstacles, obstacle_radius, group, esc, robot, velocity):
    """A block of one game with robots at ``positions`` (R, 2) at rest, evaders commanding
    ``velocity`` (E, 2), obstacles at ``obstacles`` (K, 2), observed at t = 0."""
    from .params import AutopilotParams, RobotParams, SimulationParams, pack, pack_fields

    x = np.asarray(positions, dtype=float).reshape(-1, 2)
    n_r = len(x)
    n_e = n_r - n_p
    obs = np.zeros((0, 2)) if obstacles is None else np.asarray(obstacles, float).reshape(-1, 2)
    n_o = len(obs)
    rad = np.ones(n_o) if obstacle_radius is None else np.broadcast_to(obstacle_radius, (n_o,))
    grp = np.zeros(n_p, dtype=np.int64) if group is None else np.asarray(group, dtype=np.int64)
    vel = np.zeros((n_e, 2)) if velocity is None else np.asarray(velocity, float).reshape(n_e, 2)
    state = np.zeros((1, n_r, 6))
    state[0, :, :2] = x
    spec = get_controller(esc.kind)
    p = pack(
        robot or RobotParams(), AutopilotParams(), esc, SimulationParams(),
        ignores_range=spec.ignores_range,
    )  # fmt: skip
    kp = pack_fields(esc.options)
    n_m = n_e + n_o
    sched_v = np.zeros((1, n_m, 1, 2))
    sched_v[0, :n_e, 0] = vel
    G = Games(
        state, grp[None].copy(), p[None], kp[None], np.zeros((1, n_m), dtype=np.int64),
        np.zeros((1, n_m, 3)), np.zeros((1, n_m, 1, 2)), np.zeros((1, n_m), dtype=np.int64),
        np.zeros((1, n_m, 1)), sched_v, np.ones((1, n_m), dtype=np.int64), obs[None].copy(),
        np.array(rad, dtype=float)[None].copy(),
    )  # fmt: skip
    S, W = make_block(G, np.array([0]), n_e, spec.state_size, 1.0, 1.0)
    return G, S, W, n_e


def controller_command(
    esc, positions, n_pursuers: int, obstacles=None, *, obstacle_radius=None, group=None,
    robot=None, evader_velocity=None,
) -> np.ndarray:  # fmt: skip
    """What the controller kind of ``esc`` commands at the given positions, ``(P, 2)``
    (m/s, before the speed limit), computed by the kind's own stage on a block of one game.

    Parameters
    ----------
    esc : EscParams
        The controller (kind and parameters).
    positions : array_like, shape (R, 2)
        Robot positions (m): ``n_pursuers`` pursuers, then the evaders (all at rest).
    obstacles : array_like, shape (K, 2), optional
        Obstacle centres (m), radii ``obstacle_radius`` (default 1 m).
    group : array_like of int, shape (P,), optional
        Evader index each pursuer chases (default all 0).
    robot : RobotParams, optional
        Robot sizes (the default robot).
    evader_velocity : array_like, shape (E, 2), optional
        The evaders' commands (the feed-forward of ``target_velocity = "command"``).
    """
    G, S, W, n_e = _block_at(
        positions, n_pursuers, obstacles, obstacle_radius, group, esc, robot, evader_velocity
    )
    observe, _, commands = compiled(esc.kind)
    observe(S, W, G, n_pursuers, n_e, np.int64(0))
    commands(S, W, G, n_pursuers, n_e, True, esc.target_velocity == "measured",
             np.zeros((n_e, 2, 1)), control_address(esc.kind, 1, S, W))  # fmt: skip
    return np.stack([S.ux[:n_pursuers, 0], S.uy[:n_pursuers, 0]], axis=1)


def esc_gradient_now(pursuers, target, obstacles, esc, group=None) -> np.ndarray:
    """``grad_{x^i} J`` of eq. (30)-(31) at the given positions, shape ``(N, 2)``, from the
    engine's own :func:`mesc.esc.esc_gradient` on a block of one game.  ``target`` (2,) is
    one evader, or (E, 2) several with ``group`` (N,) the evader each pursuer chases."""
    x = np.asarray(pursuers, dtype=float).reshape(-1, 2)
    tg = np.asarray(target, dtype=float).reshape(-1, 2)
    n_p = len(x)
    G, S, W, n_e = _block_at(np.vstack([x, tg]), n_p, obstacles, None, group, esc, None, None)
    _gradient_block(S, W, n_p, n_e)
    return np.stack([W.gx[:, 0], W.gy[:, 0]], axis=1)


@jit
def _gradient_block(S, W, n_p, n_e):
    stg.sense(S, W, n_p, n_e)
    esc_gradient(S, W, n_p, n_e)
