"""The registry of controller kinds: how the pursuers' commands are computed.

A controller kind is a record (:class:`ControllerKind`): the name scenario files use, a
frozen dataclass of its own parameters (``[controller]`` fields beyond the shared
potentials of :class:`mesc.params.EscParams`), and its *stage*, a compiled kernel that
writes every pursuer's velocity command of a block of games (:mod:`mesc.stages`).  The
one driver (:mod:`mesc.driver`) is compiled once per kind with that stage in place, so a
kind runs in every path (single game, batch, sweep, Dask, environments) at compiled speed,
and adding a kind touches only its own module and one line of :data:`BUILTIN`.

The stage's contract (every argument positional)::

    stage(S, W, n_p, n_e, k, t, full, measured) -> None

``S`` (:data:`mesc.stages.BlockState`) and ``W`` (:data:`mesc.stages.BlockWork`) hold the
block; the sensing stage has filled ``W.dpp``/``W.dppd`` (pursuer pairs), ``W.dpe_own``/
``W.dpe_ownd`` (each pursuer to its target), ``W.mk`` (obstacles within ``r_obs``) and
``W.pseen``; the evaders' commands of this sample are in the rows ``n_p..`` of ``S.ux``,
``S.uy``.  The stage writes rows ``0..n_p-1`` of ``S.ux``, ``S.uy`` (m/s, earth frame, before
the speed limit, which the driver applies to every command), for every lane ``ln`` of
``range(n_lanes(S.x))`` (:func:`mesc._jit.n_lanes`: ``S.x.shape[1]`` works too, but a
block of one game then runs the stage's loops as for any number of lanes), reading the shared parameters ``W.P[ROW.<name>, ln]``
(:data:`mesc.params.ROW`) and its own ``W.KP[<its rows>.<name>, ln]``
(:func:`mesc.params.field_rows`).  ``k``, ``t``: the sample and its time (s); ``full``: the
full robot model; ``measured``: ``target_velocity = "measured"``
(:func:`mesc.stages.target_feedforward` gives the feed-forward).  ``n_e``: the number of
evaders; the driver passes the constant 1 for games of one evader (so that a test
``n_e == 1`` in a loop over lanes is decided when the loop is compiled).  A kind with memory
declares ``state_size`` columns and keeps them in ``S.z[i, c, ln]`` (zero at t = 0).
The lanes must not interact (lane ``ln`` alone gives the same numbers).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, fields
from typing import Any

from .errors import ParameterError

#: Modules that register the built-in kinds (imported on first use of the registry).
BUILTIN = (
    "mesc.esc",  # standard, modified: the paper's ESC, eq. (29)-(31)
    "mesc.robust",
    "mesc.true_esc",
    "mesc.pure_pursuit",
    "mesc.apollonius",
)


@dataclass(frozen=True)
class ControllerKind:
    """A registered controller kind.

    Attributes
    ----------
    name : str
        The name in scenario files and ``EscParams.kind``.
    params : type
        Frozen dataclass of the kind's own parameters (float fields are packed for the
        stage; may have no fields).
    stage : numba dispatcher
        The compiled stage (see the module docstring for its contract).
    state_size : int
        Columns of per-pursuer memory in ``S.z`` (0: none).
    ignores_range : bool
        The kind ignores ``d_range`` (every pursuer pair interacts: the standard ESC).
    aliases : tuple of str
        Other names accepted in files (``"esc"`` for ``"standard"``).
    summary : str
        One line for listings.
    reference : str
        Where the law is published.
    plugin : mesc.plugins.PluginInfo or None
        Where a plug-in comes from (``None`` for the built-in kinds).
    """

    name: str
    params: type
    stage: Any
    state_size: int = 0
    ignores_range: bool = False
    aliases: tuple[str, ...] = ()
    summary: str = ""
    reference: str = ""
    plugin: Any = None

    @property
    def rows(self) -> int:
        """Rows of the kind's packed parameters (at least one)."""
        return max(sum(1 for f in fields(self.params) if f.type in ("float", float)), 1)


_KINDS: dict[str, ControllerKind] = {}
_ALIASES: dict[str, str] = {}
_loaded = False


def _load_builtin() -> None:
    global _loaded
    if not _loaded:
        _loaded = True
        for mod in BUILTIN:
            importlib.import_module(mod)


def register_controller(
    kind: ControllerKind | str,
    params: type | None = None,
    target: Any = None,
    neighbour: Any = None,
    obstacle: Any = None,
    *,
    replace: bool = False,
    **options: Any,
) -> ControllerKind:
    """Register a controller kind: a :class:`ControllerKind`, or a pairwise plug-in law.

    ``register_controller(kind)`` registers a kind built elsewhere (the built-in modules,
    :func:`mesc.plugins.pairwise_controller`); ``register_controller(name, params, target,
    neighbour, obstacle, **options)`` builds a pairwise plug-in first (its contract and
    ``options`` in :mod:`mesc.plugins`).  A name already registered is refused unless
    ``replace``.  Returns the registered kind.
    """
    if isinstance(kind, str):
        from .plugins import pairwise_controller

        if params is None or target is None:
            raise ParameterError(
                f"plug-in {kind!r}: register_controller(name, params, target, ...) needs "
                "the parameter dataclass and the target term"
            )
        kind = pairwise_controller(kind, params, target, neighbour, obstacle, **options)
    elif params is not None or target is not None or options:
        raise ParameterError("register_controller(kind) takes a ControllerKind alone")
    if not isinstance(kind, ControllerKind):
        raise ParameterError(f"`kind` must be a ControllerKind, got {type(kind).__name__}")
    if not kind.name.isidentifier():
        raise ParameterError(f"controller kind name must be an identifier, got {kind.name!r}")
    _load_builtin()
    for n in (kind.name, *kind.aliases):
        if (n in _KINDS or n in _ALIASES) and not replace:
            raise ParameterError(f"controller kind {n!r} is already registered")
    _KINDS[kind.name] = kind
    for a in kind.aliases:
        _ALIASES[a] = kind.name
    return kind


def _from_entry_point(name: str) -> ControllerKind | None:
    """The installed plug-in named ``name`` (group ``mesc.controllers``), loaded and
    registered on first use; ``None`` if there is none."""
    from .plugins import CONTROLLER_GROUP, entry_points, load_entry_point

    ep = entry_points(CONTROLLER_GROUP).get(name)
    if ep is None:
        return None
    kind = load_entry_point(CONTROLLER_GROUP, ep)
    if not isinstance(kind, ControllerKind):
        raise ParameterError(
            f"plug-in {name!r} (entry point {ep.value!r}) must give a ControllerKind, "
            f"got {type(kind).__name__}"
        )
    return register_controller(kind, replace=True)


def get_controller(name: str, where: str = "controller.kind") -> ControllerKind:
    """The kind registered under ``name`` (or an alias), loading an installed plug-in of
    that name; an unknown name lists the kinds."""
    _load_builtin()
    if isinstance(name, str):
        name = _ALIASES.get(name, name)
        if name in _KINDS:
            return _KINDS[name]
        found = _from_entry_point(name)
        if found is not None:
            return found
    aliases = ", ".join(f"{a!r} ({k!r})" for a, k in _ALIASES.items())
    raise ParameterError(
        f"`{where}` must be a registered controller kind ({', '.join(map(repr, kinds()))}) "
        f"or an alias ({aliases}), got {name!r}"
    )


def canonical(name: str) -> str:
    """The registered name of ``name`` (resolves aliases)."""
    return get_controller(name).name


def kinds() -> list[str]:
    """Names of the registered kinds, in registration order, then the installed plug-ins
    not loaded yet."""
    from .plugins import CONTROLLER_GROUP, entry_points

    _load_builtin()
    return list(_KINDS) + [n for n in entry_points(CONTROLLER_GROUP) if n not in _KINDS]


def owners_of(field_name: str) -> list[str]:
    """The kinds whose own parameters include ``field_name``."""
    _load_builtin()
    return [k.name for k in _KINDS.values() if field_name in {f.name for f in fields(k.params)}]


def file_name(name: str) -> str:
    """The name written in files for kind ``name`` (the first alias, else the name)."""
    kind = get_controller(name)
    return kind.aliases[0] if kind.aliases else kind.name
