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
``range(S.x.shape[1])``, reading the shared parameters ``W.P[ROW.<name>, ln]``
(:data:`mesc.params.ROW`) and its own ``W.KP[<its rows>.<name>, ln]``
(:func:`mesc.params.field_rows`).  ``k``, ``t``: the sample and its time (s); ``full``: the
full robot model; ``measured``: ``target_velocity = "measured"``
(:func:`mesc.stages.target_feedforward` gives the feed-forward).  A kind with memory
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
    """

    name: str
    params: type
    stage: Any
    state_size: int = 0
    ignores_range: bool = False
    aliases: tuple[str, ...] = ()
    summary: str = ""
    reference: str = ""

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


def register_controller(kind: ControllerKind, *, replace: bool = False) -> ControllerKind:
    """Register a controller kind (a built-in module or a plug-in calls this once).

    A name already registered is refused unless ``replace``.
    """
    if not isinstance(kind, ControllerKind):
        raise ParameterError(f"`kind` must be a ControllerKind, got {type(kind).__name__}")
    if not kind.name.isidentifier():
        raise ParameterError(f"controller kind name must be an identifier, got {kind.name!r}")
    for n in (kind.name, *kind.aliases):
        if (n in _KINDS or n in _ALIASES) and not replace:
            raise ParameterError(f"controller kind {n!r} is already registered")
    _KINDS[kind.name] = kind
    for a in kind.aliases:
        _ALIASES[a] = kind.name
    return kind


def get_controller(name: str, where: str = "controller.kind") -> ControllerKind:
    """The kind registered under ``name`` (or an alias); an unknown name lists the kinds."""
    _load_builtin()
    if isinstance(name, str):
        name = _ALIASES.get(name, name)
        if name in _KINDS:
            return _KINDS[name]
    raise ParameterError(
        f"`{where}` must be a registered controller kind ({', '.join(map(repr, kinds()))}), "
        f"got {name!r}"
    )


def canonical(name: str) -> str:
    """The registered name of ``name`` (resolves aliases)."""
    return get_controller(name).name


def kinds() -> list[str]:
    """Names of the registered kinds, in registration order."""
    _load_builtin()
    return list(_KINDS)


def owners_of(field_name: str) -> list[str]:
    """The kinds whose own parameters include ``field_name``."""
    _load_builtin()
    return [k.name for k in _KINDS.values() if field_name in {f.name for f in fields(k.params)}]


def file_name(name: str) -> str:
    """The name written in files for kind ``name`` (the first alias, else the name)."""
    kind = get_controller(name)
    return kind.aliases[0] if kind.aliases else kind.name
