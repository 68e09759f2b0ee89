"""The one place that decides how kernels are compiled and where compiled code is cached.

Every compiled function of mesc is made by one of the decorators here:

* :data:`kernel` -- a small pure function (a law, a stage), inlined into its callers;
* :func:`jit` -- a function called from Python (a driver, a batch entry point);
* :func:`specialise` -- a copy of a template function whose free names (the stages it
  composes: a controller kind, the motion dispatch) are bound to given kernels, compiled
  under its own name.  This is how one driver serves every registered controller kind.

No stale code: numba's on-disk cache only checks the source file of the function itself, so
a cached driver would keep running an old copy of a kernel edited in another file.  The cache
therefore lives in a directory named by a hash of the source of every module of the package
(:data:`SOURCE_HASH`); editing any of them selects a fresh directory, and everything is
compiled anew on the next run.  Specialisations also carry in their name a hash of the
source files of the kernels bound into them (a plug-in's module, for instance).

Options: no fast-math (bit-stable results); ``error_model="numpy"``: a float division by
zero gives inf/nan (caught by the blow-up check) instead of a Python exception, which keeps
branches out of the loops.
"""

from __future__ import annotations

import hashlib
import inspect
import os
import sys
import types
from pathlib import Path

import numba
from numba import njit

_PACKAGE = Path(__file__).resolve().parent


def _source_hash(paths) -> str:
    h = hashlib.sha256()
    for p in sorted(paths):
        h.update(str(p.relative_to(_PACKAGE)).encode() if p.is_relative_to(_PACKAGE) else b"")
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


#: Hash of the source of every module of the package (names the cache directory).
SOURCE_HASH = _source_hash(_PACKAGE.rglob("*.py"))


def cache_root() -> Path:
    """Parent of the cache directories: ``$MESC_CACHE_DIR``, else the user cache folder."""
    env = os.environ.get("MESC_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mesc"


#: Where compiled kernels of this source tree are cached.
CACHE_DIR = cache_root() / f"numba-{SOURCE_HASH}-py{sys.version_info[0]}{sys.version_info[1]}"


def _cached(options: dict):
    def deco(func):
        # numba picks the cache directory when the dispatcher is made: point it at ours
        # for this decoration only, so that a user's own numba code is not affected
        old = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = str(CACHE_DIR)
        try:
            return njit(cache=True, nogil=True, error_model="numpy", **options)(func)
        finally:
            numba.config.CACHE_DIR = old

    return deco


#: Decorator for kernels: laws and stages, inlined into the driver that composes them (so
#: that the loops over lanes vectorise as if written in one function).
kernel = _cached({"inline": "always"})

#: Decorator for compiled entry points called from Python.
jit = _cached({})


@kernel
def kept(x):
    """``x`` unchanged, in a form the compiler stores unconditionally: for the branch of a
    select that writes an array's own value back, ``a[i] = new if c else kept(a[i])``.

    Written ``a[i] = new if c else a[i]`` (or ``min(a[i], new)``), LLVM drops the store of
    the unchanged value and vectorises the loop with masked stores (``vmaskmovpd``), which
    are microcoded on AMD cores: the sensing stage's obstacle loop took 1.8 us a 64-game
    block-step with them, 0.8 without.  ``x + 0.0`` is ``x`` bit for bit (a quiet NaN
    keeps its payload) except for -0.0, which it makes +0.0: use it only on values that
    are never -0.0 (squared distances, times, NaN, inf).  To add a term under a condition,
    add ``term if c else -0.0`` instead (``x + -0.0`` is ``x`` for every ``x``).
    """
    return x + 0.0


#: Lanes of the blocks a kernel is compiled for: 0, any number (read off the arrays);
#: :func:`specialise` with ``lanes`` binds it in a copy of :func:`n_lanes` (a constant, not a
#: tuning knob: the loops over lanes of a block of one game then compile to straight code).
LANES = 0


@kernel
def n_lanes(a):
    """The lanes of a block, from one of its ``(rows, nl)`` arrays: ``a.shape[1]``, or the
    constant the driver was compiled for (:func:`specialise` ``lanes``).

    Every kernel's loop over lanes reads its bound here.  Unknown to the compiler, a loop of
    one iteration still pays for the vector loop, its checks and its remainder: a C1 game
    alone ran 4.4x slower than with the bound known (1.1 us a sample, 0.26 us)."""
    return a.shape[1] if LANES == 0 else LANES


def _kernel_names(code) -> set:
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= _kernel_names(c)
    return names


def _is_kernel(value) -> bool:
    return (
        isinstance(value, numba.core.registry.CPUDispatcher)
        and value.targetoptions.get("inline") == "always"
    )


def _fixed_lanes(func, lanes: int, memo: dict):
    """A copy of the function or kernel ``func`` in which every kernel it calls, directly
    or through others, is such a copy, and :func:`n_lanes` returns ``lanes``."""
    key = id(func)
    if key in memo:
        return memo[key]
    py = getattr(func, "py_func", func)
    glb = dict(py.__globals__)
    if py is n_lanes.py_func:
        glb["LANES"] = lanes
    copy = types.FunctionType(py.__code__, glb, py.__name__, py.__defaults__, py.__closure__)
    copy.__qualname__ = f"{py.__qualname__}_lanes{lanes}"
    copy.__module__ = py.__module__
    copy.__doc__ = py.__doc__
    out = kernel(copy) if _is_kernel(func) else copy
    memo[key] = out  # before the callees: a kernel reached twice is copied once
    for name in _kernel_names(py.__code__):
        if _is_kernel(glb.get(name)):
            glb[name] = _fixed_lanes(glb[name], lanes, memo)
    return out


#: Decorator for the batch entry point that runs blocks of games on several threads.
jit_parallel = _cached({"parallel": True})

#: Decorator for a driver loop: it only reads and writes the arrays it is given (a block
#: allocated by its caller), so it is compiled without reference counting.  numba counts
#: references to every array taken from a block's named tuple, and those counts (an atomic
#: operation each) cost more than a sample of a single game.
jit_loop = _cached({"_nrt": False})


def file_hash(*funcs) -> str:
    """Short hash of the source files defining ``funcs`` (compiled or plain functions)."""
    paths = set()
    codes = []
    for f in funcs:
        py = getattr(f, "py_func", f)
        try:
            paths.add(Path(inspect.getfile(py)).resolve())
        except (TypeError, OSError):  # built in, or defined interactively
            paths.add(Path(f"<{getattr(py, '__qualname__', repr(py))}>"))
        code = getattr(py, "__code__", None)
        if code is not None:  # a function without a file (exec, a notebook) has its code
            codes.append(code.co_code + repr(code.co_consts).encode())
    h = hashlib.sha256()
    for p in sorted(paths, key=str):
        h.update(str(p).encode())
        if p.exists():
            h.update(p.read_bytes())
    for c in sorted(codes):
        h.update(c)
    return h.hexdigest()[:10]


def specialise(
    template, name: str, parallel: bool = False, inline: bool = False, loop: bool = False,
    lanes: int = 0, **bindings,
):  # fmt: skip
    """Compile a copy of ``template`` with its free global names bound to ``bindings``.

    Parameters
    ----------
    template : function
        A plain Python function written against global names that are not defined in its
        module (the stages it composes).
    name : str
        A name unique to this set of bindings (a Python identifier); the compiled copy is
        cached under it.
    parallel : bool
        Compile with ``parallel=True`` (a ``prange`` over blocks).
    inline : bool
        Compile as a :data:`kernel` (inlined into its callers).
    loop : bool
        Compile as a :data:`jit_loop` (no reference counting).
    lanes : int
        0: for blocks of any number of lanes.  Else only for blocks of exactly ``lanes``
        (the caller's promise: :func:`n_lanes` returns it in the copy's kernels and in
        every kernel bound or called, directly or not, which are copied for it).
    **bindings
        Global name -> kernel (or constant).

    Returns
    -------
    numba dispatcher
    """
    glb = dict(template.__globals__)
    glb.update(bindings)
    if lanes:
        memo: dict = {}
        for key in _kernel_names(template.__code__) | set(bindings):
            if _is_kernel(glb.get(key)):
                glb[key] = _fixed_lanes(glb[key], lanes, memo)
    func = types.FunctionType(
        template.__code__, glb, name, template.__defaults__, template.__closure__
    )
    func.__qualname__ = name
    func.__module__ = template.__module__
    func.__doc__ = template.__doc__
    deco = kernel if inline else jit_parallel if parallel else jit_loop if loop else jit
    return deco(func)
