"""Plug-ins: your own pursuit law or evasion policy, compiled into the one driver.

A plug-in is a few numba-compilable functions of plain floats plus a frozen dataclass of
parameters.  :func:`pairwise_controller` and :func:`evader_strategy` wrap them into the
stage and motion-kernel contracts of :mod:`mesc.controllers` and :mod:`mesc.evaders`, so
a plug-in runs in every path the built-in kinds run in (a single game, lane-major blocks
of a batch or sweep, local and Dask workers, the environments' baseline policy) at the
same compiled speed.  ``docs/plugins.md`` walks through the shipped example
(``examples/plugin``).

Controller plug-ins: a *pairwise* law
-------------------------------------
The command of pursuer ``i`` (earth frame, m/s, before the speed limit) is a sum::

    u_i = target(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p)
          + sum over sensed neighbours j   neighbour(x, y, xj, yj, d, p)
          + sum over sensed obstacles k    obstacle(x, y, ox, oy, d, radius, p)

``(x, y)``, ``(vx, vy)``: the pursuer's position (m) and earth-frame velocity (m/s);
``(tx, ty)``, ``(tvx, tvy)``: its target's position and velocity (the feed-forward the
scenario's ``target_velocity`` selects); ``t``: time (s); ``d``: centre distance (m) to
the target, neighbour or obstacle;
``radius``: the obstacle's radius (m; a pursuer of another group counts as an obstacle of
the robots' body radius, as in eq. (31)); ``p``: the plug-in's parameters, a tuple of
floats read by name through :func:`rows` (``p[R.gain]``).  Each function returns a pair of
floats.

Sensing is the driver's (:func:`mesc.stages.sense`): neighbours are the pursuers of the same
group within ``controller.d_range`` (every pursuer with ``ignores_range``), obstacles those
within ``controller.r_obs``.  Terms are added in index order, so a game gives the same
numbers alone and in any block.  This is the form of the paper's ESC (eq. 30-31), of
potential-field and flocking laws; a law outside it (memory, neighbours' velocities) is
written as a stage, :class:`mesc.controllers.ControllerKind`.

Evader plug-ins
---------------
``command(x, y, X, Y, n_p, ln, base_vx, base_vy, p) -> (vx, vy)``: the evader at ``(x, y)``
(m) sees every pursuer ``X[j, ln], Y[j, ln]`` for ``j < n_p`` and its schedule's velocity
now (m/s); ``p`` its parameters (at most three float fields, by name through :func:`rows`).

Registration
------------
In Python, :func:`mesc.register_controller` / :func:`mesc.register_evader`.  From an
installed package, an entry point in the group ``mesc.controllers`` (or ``mesc.evaders``)
whose name is the kind's name and whose object is the kind (or a function returning it)::

    [project.entry-points."mesc.controllers"]
    khatib = "mesc_khatib:KHATIB"

Entry points are loaded when their name is first asked for, so a broken plug-in only
affects the scenarios that name it.  A scenario file never imports code: it can only name
registered kinds.
"""

from __future__ import annotations

import inspect
import math
import sys
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

import numpy as np
from numba.np.unsafe.ndarray import to_fixed_tuple

from ._jit import kernel, n_lanes, specialise
from .errors import ParameterError
from .params import ROW, field_rows
from .robot import earth_velocity
from .stages import target_feedforward

#: Entry-point groups of the two registries.
CONTROLLER_GROUP = "mesc.controllers"
EVADER_GROUP = "mesc.evaders"

#: Arguments of the three terms of a pairwise law, and of an evader command (in order).
TARGET_ARGS = ("x", "y", "vx", "vy", "tx", "ty", "tvx", "tvy", "d", "t", "p")
NEIGHBOUR_ARGS = ("x", "y", "xj", "yj", "d", "p")
OBSTACLE_ARGS = ("x", "y", "ox", "oy", "d", "radius", "p")
EVADER_ARGS = ("x", "y", "X", "Y", "n_p", "ln", "base_vx", "base_vy", "p")


def rows(params: type) -> Any:
    """Indices of a plug-in's parameters in ``p``, by field name (``p[rows(P).gain]``)."""
    return field_rows(params)


@dataclass(frozen=True)
class PluginInfo:
    """Where a plug-in comes from (for its error messages and for worker processes).

    Attributes
    ----------
    module : str
        The module defining its functions (imported by worker processes, which register
        the plug-in again; ``"__main__"`` cannot be).
    entry_point : str
        ``"name = module:object"`` when it was loaded from an entry point, else ``""``.
    """

    module: str
    entry_point: str = ""

    def describe(self) -> str:
        """``"plug-in from module m"`` or ``"plug-in from entry point ..."``."""
        if self.entry_point:
            return f"plug-in from entry point {self.entry_point!r}"
        return f"plug-in from module {self.module!r}"


# ---------------------------------------------------------------- checks


def _check_params(name: str, params: Any, limit: int | None = None) -> None:
    if not (isinstance(params, type) and is_dataclass(params)):
        raise ParameterError(
            f"plug-in {name!r}: `params` must be a frozen dataclass class, got {params!r}"
        )
    if not params.__dataclass_params__.frozen:  # type: ignore[attr-defined]
        raise ParameterError(f"plug-in {name!r}: `params` {params.__name__} must be frozen")
    bad = [f.name for f in fields(params) if f.type not in ("float", float)]
    if bad:
        raise ParameterError(
            f"plug-in {name!r}: every field of {params.__name__} must be a float (the "
            f"kernels read floats), got {', '.join(bad)}"
        )
    n = len(fields(params))
    if limit is not None and n > limit:
        raise ParameterError(
            f"plug-in {name!r}: {params.__name__} may have at most {limit} fields, got {n}"
        )
    try:
        params()
    except Exception as exc:
        raise ParameterError(
            f"plug-in {name!r}: {params.__name__}() must work (every field needs a default), "
            f"got {type(exc).__name__}: {exc}"
        ) from None


def _check_function(name: str, role: str, func: Any, args: tuple[str, ...]) -> Any:
    """The plug-in's function ``func`` as a compiled kernel, after checking its arity."""
    py = getattr(func, "py_func", func)
    if not callable(py):
        raise ParameterError(f"plug-in {name!r}: `{role}` must be a function, got {func!r}")
    try:
        sig = inspect.signature(py)
    except (TypeError, ValueError):
        raise ParameterError(f"plug-in {name!r}: `{role}` has no readable signature") from None
    plain = [
        p
        for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty
    ]
    if len(plain) != len(args) or len(plain) != len(sig.parameters):
        raise ParameterError(
            f"plug-in {name!r}: `{role}` must take {len(args)} arguments "
            f"({', '.join(args)}), got ({', '.join(sig.parameters)})"
        )
    # cached by its code (mesc._jit.code_key), with a source file or without (exec)
    return kernel(py)


def _probe(name: str, role: str, func: Any, values: tuple) -> None:
    """Compile ``func`` for the float arguments the driver passes, and check it returns
    two floats: a plug-in that does not compile fails here, at registration, with its
    name, not deep inside the driver's compilation."""
    from numba import njit, types

    try:
        probe = njit(func.py_func)
        probe(*values)
        ret = next(iter(probe.overloads.values())).signature.return_type
    except Exception as exc:  # numba's typing errors span many lines: keep the first
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ParameterError(f"plug-in {name!r}: `{role}` does not compile: {first}") from None
    ok = isinstance(ret, (types.UniTuple, types.Tuple)) and len(ret) == 2
    if ok:
        ok = all(isinstance(r, (types.Float, types.Integer)) for r in ret)
    if not ok:
        raise ParameterError(f"plug-in {name!r}: `{role}` must return two floats, got {ret}")


def _module_of(*funcs: Any) -> str:
    for f in funcs:
        if f is not None:
            return getattr(getattr(f, "py_func", f), "__module__", "") or ""
    return ""


# ---------------------------------------------------------------- controller plug-ins


@kernel
def _zero_neighbour(x, y, xj, yj, d, p):
    return 0.0, 0.0


@kernel
def _zero_obstacle(x, y, ox, oy, d, radius, p):
    return 0.0, 0.0


def _pairwise_stage(S, W, n_p, n_e, k, t, full, measured):
    """A pairwise plug-in's controller stage (contract in :mod:`mesc.controllers`): the
    target term, then the neighbour and obstacle terms in index order (the loops of
    :func:`mesc.esc.esc_gradient`, with the plug-in's terms in place of eq. (30)-(31)),
    summed in the pursuers' command rows of ``S.ux``, ``S.uy`` (the evaders' rows, which
    the feed-forward reads, are not written)."""
    nl = n_lanes(S.x)
    n_o = S.ox.shape[0]
    P = W.P
    for i in range(n_p):
        for ln in range(nl):
            ti = n_p if n_e == 1 else n_p + S.grp[i, ln]
            tvx, tvy = target_feedforward(S, W, i, ln, measured, full, n_e)
            vx, vy = earth_velocity(
                S.th[i, ln], S.q3[i, ln], S.q4[i, ln], P[ROW.axle_offset, ln], full
            )
            S.ux[i, ln], S.uy[i, ln] = TARGET(  # noqa: F821 - bound by specialise
                S.x[i, ln], S.y[i, ln], vx, vy, S.x[ti, ln], S.y[ti, ln], tvx, tvy,
                W.dpe_ownd[i, ln], t, to_fixed_tuple(W.KP[:, ln], NK),  # noqa: F821
            )  # fmt: skip
        if PAIRS:  # noqa: F821
            for j in range(n_p):
                lo, hi = min(i, j), max(i, j)
                if j == i or not W.pseen[lo, hi]:  # the gate is shut in every lane
                    continue
                for ln in range(nl):
                    d2 = W.dpp[lo, hi, ln]
                    d = W.dppd[lo, hi, ln]
                    same = (n_e == 1) or (S.grp[i, ln] == S.grp[j, ln])
                    pair = same & (d2 < P[ROW.d_range2, ln])
                    other = (not same) & (d2 < P[ROW.r_obs2, ln])
                    xi, yi, xj, yj = S.x[i, ln], S.y[i, ln], S.x[j, ln], S.y[j, ln]
                    p = to_fixed_tuple(W.KP[:, ln], NK)  # noqa: F821
                    ax, ay = NEIGHBOUR(xi, yi, xj, yj, d, p)  # noqa: F821
                    bx, by = OBSTACLE(xi, yi, xj, yj, d, P[ROW.body_radius, ln], p)  # noqa: F821
                    gx = S.ux[i, ln]
                    gy = S.uy[i, ln]
                    # a term or -0.0 added (x + -0.0 is x): see mesc._jit.kept
                    S.ux[i, ln] = gx + (ax if pair else (bx if other else -0.0))
                    S.uy[i, ln] = gy + (ay if pair else (by if other else -0.0))
        if OBSTACLES and n_o <= 63:  # noqa: F821
            # the obstacles in range, lane by lane, from the sensing stage's bit mask
            for ln in range(nl):
                mk = W.mk[i, ln]
                if mk == 0:
                    continue
                gx = S.ux[i, ln]
                gy = S.uy[i, ln]
                for o in range(n_o):
                    if (mk >> o) & 1:
                        dx = S.x[i, ln] - S.ox[o, ln]
                        dy = S.y[i, ln] - S.oy[o, ln]
                        bx, by = OBSTACLE(  # noqa: F821
                            S.x[i, ln], S.y[i, ln], S.ox[o, ln], S.oy[o, ln],
                            math.sqrt(dx * dx + dy * dy), W.orad[o, ln],
                            to_fixed_tuple(W.KP[:, ln], NK),  # noqa: F821
                        )  # fmt: skip
                        gx = gx + bx
                        gy = gy + by
                S.ux[i, ln] = gx
                S.uy[i, ln] = gy
        elif OBSTACLES:  # noqa: F821
            for o in range(n_o):
                for ln in range(nl):
                    dx = S.x[i, ln] - S.ox[o, ln]
                    dy = S.y[i, ln] - S.oy[o, ln]
                    d2 = dx * dx + dy * dy
                    if d2 < P[ROW.r_obs2, ln]:
                        bx, by = OBSTACLE(  # noqa: F821
                            S.x[i, ln], S.y[i, ln], S.ox[o, ln], S.oy[o, ln], math.sqrt(d2),
                            W.orad[o, ln], to_fixed_tuple(W.KP[:, ln], NK),  # noqa: F821
                        )  # fmt: skip
                        S.ux[i, ln] = S.ux[i, ln] + bx
                        S.uy[i, ln] = S.uy[i, ln] + by


def pairwise_controller(
    name: str,
    params: type,
    target: Any,
    neighbour: Any = None,
    obstacle: Any = None,
    *,
    ignores_range: bool = False,
    aliases: tuple[str, ...] = (),
    summary: str = "",
    reference: str = "",
    entry_point: str = "",
):
    """A :class:`~mesc.controllers.ControllerKind` from a pairwise law (module docstring).

    Parameters
    ----------
    name : str
        The kind's name in scenario files (``controller.kind``).
    params : type
        Frozen dataclass of the law's parameters (float fields with defaults, validated
        in ``__post_init__``); its fields are ``[controller]`` fields of a scenario file.
    target, neighbour, obstacle : function
        The three terms (numba-compilable; plain functions are compiled).  ``neighbour``
        and ``obstacle`` may be ``None`` (the law ignores them).
    ignores_range : bool
        Every pursuer pair of a group interacts (``d_range`` is not a gate).
    aliases, summary, reference : see :class:`~mesc.controllers.ControllerKind`.
    entry_point : str
        Set by the entry-point loader.
    """
    from .controllers import ControllerKind

    if not isinstance(name, str) or not name.isidentifier():
        raise ParameterError(f"controller kind name must be an identifier, got {name!r}")
    _check_params(name, params)
    from .params import AutopilotParams, EscParams

    shared = {f.name for f in (*fields(EscParams), *fields(AutopilotParams))}
    clash = sorted(shared & {f.name for f in fields(params)})
    if clash:
        raise ParameterError(
            f"plug-in {name!r}: {params.__name__} may not reuse the names of the shared "
            f"[controller] fields, got {', '.join(clash)}"
        )
    nk_rows = max(len(fields(params)), 1)
    p0 = (0.0,) * nk_rows  # the parameters reach the terms as a tuple (no array view)
    tk = _check_function(name, "target", target, TARGET_ARGS)
    _probe(name, "target", tk, (0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.4, 0.0, p0))
    nk = ok = None
    if neighbour is not None:
        nk = _check_function(name, "neighbour", neighbour, NEIGHBOUR_ARGS)
        _probe(name, "neighbour", nk, (0.0, 0.0, 1.0, 1.0, 1.4, p0))
    if obstacle is not None:
        ok = _check_function(name, "obstacle", obstacle, OBSTACLE_ARGS)
        _probe(name, "obstacle", ok, (0.0, 0.0, 1.0, 1.0, 1.4, 0.5, p0))
    tag = f"plugin_{name}"
    stage = specialise(
        _pairwise_stage, tag[:100], inline=True, TARGET=tk,
        NEIGHBOUR=nk if nk is not None else _zero_neighbour,
        OBSTACLE=ok if ok is not None else _zero_obstacle,
        PAIRS=nk is not None or ok is not None, OBSTACLES=ok is not None, NK=nk_rows,
    )  # fmt: skip
    return ControllerKind(
        name,
        params,
        stage,
        ignores_range=ignores_range,
        aliases=tuple(aliases),
        summary=summary,
        reference=reference,
        plugin=PluginInfo(_module_of(target, neighbour, obstacle), entry_point),
    )


# ---------------------------------------------------------------- evader plug-ins


def _evader_link(par, wp, n_wp, wpi, x, y, X, Y, n_p, ln, base_vx, base_vy):
    vx, vy = COMMAND(x, y, X, Y, n_p, ln, base_vx, base_vy, par)  # noqa: F821
    return vx, vy, wpi


def evader_strategy(
    name: str, params: type, command: Any, *, uses_motion: bool = False, entry_point: str = ""
):
    """A :class:`~mesc.evaders.MotionStrategy` from an evader command (module docstring).

    Parameters
    ----------
    name : str
        Its table name in scenario files (``[evaders.<name>]``).
    params : type
        Frozen dataclass of at most three float parameters with defaults.
    command : function
        ``command(x, y, X, Y, n_p, ln, base_vx, base_vy, p) -> (vx, vy)``.
    uses_motion : bool
        The strategy reads the evader's schedule (``velocity`` / ``schedule`` in the file,
        passed as ``base_vx``, ``base_vy``).
    """
    from .evaders import MotionStrategy

    if not isinstance(name, str) or not name.isidentifier():
        raise ParameterError(f"evader strategy name must be an identifier, got {name!r}")
    _check_params(name, params, limit=3)
    ck = _check_function(name, "command", command, EVADER_ARGS)
    pos = np.zeros((2, 1))
    _probe(name, "command", ck, (1.0, 1.0, pos, pos, 2, 0, 0.0, 0.0, np.zeros(3)))
    link = specialise(_evader_link, f"evader_{name}"[:100], inline=True, COMMAND=ck)
    names = [f.name for f in fields(params)]

    def pack(obj):
        values = [float(getattr(obj, n)) for n in names]
        return tuple(values + [0.0] * (3 - len(values))), []

    return MotionStrategy(
        name,
        params,
        link,
        pack,
        uses_motion=uses_motion,
        plugin=PluginInfo(_module_of(command), entry_point),
    )


# ---------------------------------------------------------------- entry points


def entry_points(group: str) -> dict[str, Any]:
    """The installed entry points of ``group``, by name."""
    from importlib.metadata import entry_points as eps

    return {ep.name: ep for ep in eps(group=group)}


def load_entry_point(group: str, ep: Any) -> Any:
    """Load one entry point: its object (a kind or strategy, or a function returning
    one), checked to carry the entry point's name; failures name the plug-in."""
    what = f"{ep.name} = {ep.value}"
    dist = getattr(getattr(ep, "dist", None), "name", None)
    where = f"plug-in {ep.name!r} (entry point {what!r}" + (f" of {dist})" if dist else ")")
    try:
        obj = ep.load()
        if not hasattr(obj, "name") and callable(obj):
            obj = obj()
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    except Exception as exc:
        raise ParameterError(
            f"{where} failed to load: {type(exc).__name__}: {exc}".splitlines()[0]
        ) from None
    if getattr(obj, "name", None) != ep.name:
        raise ParameterError(
            f"{where} must give a {'controller kind' if group == CONTROLLER_GROUP else 'motion strategy'}"
            f" named {ep.name!r}, got {obj!r}"[:300]
        )
    if getattr(obj, "plugin", None) is not None:
        from dataclasses import replace

        obj = replace(obj, plugin=replace(obj.plugin, entry_point=what))
    return obj


# ---------------------------------------------------------------- worker processes


def worker_modules(kind_names: list[str], strategy_names: list[str]) -> list[str]:
    """Modules a worker process must import to have the Python-registered plug-ins among
    ``kind_names`` / ``strategy_names`` (entry points load by themselves).

    Raises :class:`ParameterError` for a plug-in defined in ``__main__`` (a notebook or a
    script): a worker process cannot import it.
    """
    from .controllers import get_controller
    from .evaders import strategy_named

    mods: list[str] = []
    items: list[tuple[str, Any]] = [("controller kind", get_controller(n)) for n in kind_names]
    items += [("evader strategy", strategy_named(n)) for n in strategy_names]
    for what, obj in items:
        info = getattr(obj, "plugin", None)
        if info is None or info.entry_point:
            continue
        if info.module in ("", "__main__") or info.module not in sys.modules:
            raise ParameterError(
                f"{what} {obj.name!r} was registered in {info.module or 'an unnamed module'}, "
                "which worker processes cannot import: run with --workers 1 (no Dask), or "
                "define it in an importable module or an installed package (an entry point)"
            )
        if info.module not in mods:
            mods.append(info.module)
    return mods


def import_modules(mods: list[str]) -> None:
    """Import ``mods`` (in a worker process: their registrations run)."""
    import importlib

    for m in mods:
        importlib.import_module(m)
