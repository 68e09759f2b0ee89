"""The one place that decides how kernels are compiled and where compiled code is cached.

Every compiled function of mesc is made by one of the decorators here:

* :data:`kernel` -- a small pure function (a law, a stage), compiled once on its own and
  inlined by LLVM into the callers it is linked into (``forceinline``), so that the loops
  over lanes of a driver fuse and vectorise as if written in one function;
* :func:`jit` -- a function called from Python (a driver, a batch entry point);
* :func:`specialise` -- a copy of a template function whose free names (the stages it
  composes: a controller kind, the motion dispatch) are bound to given kernels, compiled
  under its own name.  This is how one driver serves every registered controller kind.

**The cache is keyed by the code a function reaches** (:func:`code_key`): its own bytecode
and constants, the constants and globals it reads, and, recursively, the keys of the
compiled functions it calls.  An edit of a module without compiled code (the CLI, the
plots) changes no key and recompiles nothing; an edit of one kind's law changes the keys of
that law and of what calls it (that kind's driver), not the shared stages nor the other
kinds; an edit of a shared stage changes the keys of every driver that reaches it.  The
key names the cache entry (``CACHE_DIR/<module>.<name>-<key>.pyXY.nbi``), so a second
checkout or virtual environment of the same source finds its entries, and two versions
of a function keep theirs side by side.  numba's own cache checks only the source file of
the function itself (a cached driver would keep running an old copy of a kernel edited in
another file); that check is replaced here, the rest of numba's cache is used as it is
(its index also checks numba's version and the CPU).

Options: no fast-math (bit-stable results); ``error_model="numpy"``: a float division by
zero gives inf/nan (caught by the blow-up check) instead of a Python exception, which keeps
branches out of the loops.
"""

from __future__ import annotations

import hashlib
import sys
import time
import types
from pathlib import Path

import numba
import numpy as np
from numba.core import cgutils
from numba.core import event as _event
from numba.core.caching import (
    CompileResultCacheImpl,
    FunctionCache,
    IndexDataCacheFile,
    _CacheLocator,
)
from numba.core.registry import CPUDispatcher
from numba.extending import intrinsic


def cache_root() -> Path:
    """Parent of the cache directories: ``$MESC_CACHE_DIR``, else the user cache folder."""
    import os

    env = os.environ.get("MESC_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mesc"


#: Where compiled functions are cached: one folder for every checkout of mesc and every
#: plug-in (the entries are keyed by the code they reach, :func:`code_key`).
CACHE_DIR = cache_root() / f"numba-py{sys.version_info[0]}{sys.version_info[1]}"


# ---------------------------------------------------------------- the key of a function

_KEYS: dict[int, tuple[object, str]] = {}
#: Modules whose functions numba implements itself (its version is in the cache's index):
#: the key records their names only.  Any other module a function reads (mesc's, a
#: plug-in's helpers) contributes the attributes the function names.
_LIBRARIES = frozenset({"numpy", "numba", "math", "cmath", "operator", "llvmlite", "scipy"})


def _code_bytes(code: types.CodeType, h, doc) -> None:
    """The parts of a code object that decide what it computes (not its file, line numbers
    or docstring, so that moving a function or editing its docstring keeps its key)."""
    h.update(code.co_code)
    h.update(repr((code.co_names, code.co_varnames, code.co_freevars, code.co_argcount,
                   code.co_kwonlyargcount, code.co_flags)).encode())  # fmt: skip
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            _code_bytes(c, h, None)
        elif doc is not None and c is doc:
            continue
        else:
            h.update(f"{type(c).__name__}:{c!r};".encode())


def _names(code: types.CodeType) -> set[str]:
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= _names(c)
    return names


def _value_key(v, names: set[str], depth: int = 0) -> str:
    """What a global (or closure cell, or default) read by compiled code contributes to the
    key: numba freezes numbers, tuples and arrays into the code, and calls the compiled
    functions it finds."""
    if isinstance(v, CPUDispatcher):
        return "D" + code_key(v)
    if isinstance(v, types.FunctionType):
        return "F" + code_key(v)
    if isinstance(v, (bool, int, float, complex, str, bytes, type(None))):
        return f"{type(v).__name__}:{v!r}"
    if isinstance(v, np.ndarray):
        return (
            f"A{v.dtype}{v.shape}" + hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()
        )
    if isinstance(v, np.generic):
        return f"{type(v).__name__}:{v!r}"
    if isinstance(v, tuple) and depth < 4:
        return (
            f"T{type(v).__qualname__}(" + ",".join(_value_key(x, names, depth + 1) for x in v) + ")"
        )
    if isinstance(v, types.ModuleType):
        if v.__name__.split(".")[0] in _LIBRARIES:
            return "M" + v.__name__  # numba compiles their functions: its version covers it
        # mesc's or a plug-in's module: the attributes the code may read of it (``stg.sense``)
        parts = [
            f"{n}={_value_key(getattr(v, n), names, depth + 1)}"
            for n in sorted(names)
            if depth < 1 and hasattr(v, n) and not isinstance(getattr(v, n), types.ModuleType)
        ]
        return f"M{v.__name__}[" + ";".join(parts) + "]"
    if isinstance(v, type):
        return f"C{v.__module__}.{v.__qualname__}{getattr(v, '_fields', '')}"
    defn = getattr(v, "_defn", None)  # a numba intrinsic: the code that generates it
    if isinstance(defn, types.FunctionType):
        return "I" + code_key(defn)
    text = repr(v)
    return f"O{type(v).__qualname__}" + ("" if " at 0x" in text else text)


def code_key(func) -> str:
    """The key of a compiled (or plain) function: a hash of the code it reaches.

    Its bytecode and constants, its defaults and closure, the values of the globals it
    reads, and recursively the keys of the functions it calls (through globals or the
    attributes of mesc modules it reads); for a dispatcher also its compile options (a
    kernel and its Python-callable twin share their code, not their entry)."""
    key = _reach_key(getattr(func, "py_func", func))
    opts = getattr(func, "targetoptions", None)
    if not opts:
        return key
    h = hashlib.sha256(key.encode())
    h.update(repr(sorted((k, repr(v)) for k, v in opts.items())).encode())
    return h.hexdigest()[:20]


def _reach_key(py) -> str:
    """:func:`code_key` of a plain function: computed once per function and process
    (functions are not edited in place)."""
    hit = _KEYS.get(id(py))
    if hit is not None and hit[0] is py:
        return hit[1]
    _KEYS[id(py)] = (py, "recursive:" + py.__qualname__)  # a cycle sees the name only
    h = hashlib.sha256()
    h.update(py.__qualname__.encode())
    code = py.__code__
    _code_bytes(code, h, py.__doc__)
    names = _names(code)
    glb = py.__globals__
    builtins = glb.get("__builtins__")
    for n in sorted(names):
        if n in glb:
            h.update(f"{n}={_value_key(glb[n], names)};".encode())
        elif isinstance(builtins, dict) and n in builtins:
            h.update(f"{n}=builtin;".encode())
    for cell in py.__closure__ or ():
        h.update(_value_key(cell.cell_contents, names).encode())
    for d in py.__defaults__ or ():
        h.update(_value_key(d, names).encode())
    key = h.hexdigest()[:20]
    _KEYS[id(py)] = (py, key)
    return key


# ---------------------------------------------------------------- numba's cache, keyed by it


class _Locator(_CacheLocator):
    """Where a function's entry lives: :data:`CACHE_DIR`, whatever the source's path."""

    def __init__(self, py_func, key: str) -> None:
        self._py_file = getattr(py_func.__code__, "co_filename", "<unknown>")
        self._key = key

    def get_cache_path(self) -> str:
        return str(CACHE_DIR)

    def get_source_stamp(self):
        return self._key

    def get_disambiguator(self) -> str:
        return self._key

    @classmethod
    def from_function(cls, py_func, py_file):  # pragma: no cover - not for numba's lookup
        return None


class _Impl(CompileResultCacheImpl):
    def __init__(self, py_func, key: str) -> None:  # noqa: D107 - numba's, without its lookup
        self._lineno = py_func.__code__.co_firstlineno
        self._locator = _Locator(py_func, key)
        module = (py_func.__module__ or "mod").removeprefix("mesc.")
        name = f"{module}.{py_func.__qualname__}"[:120]
        self._filename_base = self.get_filename_base(name, getattr(sys, "abiflags", ""))


class CodeCache(FunctionCache):
    """numba's per-function cache with the entry named by :func:`code_key`, computed on the
    first look-up (when every name the function reads is bound)."""

    def __init__(self, dispatcher) -> None:  # numba's __init__ looks the file up at once
        self._py_func = dispatcher.py_func
        self._name = repr(self._py_func)
        self._dispatcher = dispatcher
        self._cache_file = None
        self.enable()

    def _ready(self) -> None:
        if self._cache_file is None:
            key = code_key(self._dispatcher)
            self._impl = _Impl(self._py_func, key)
            self._cache_path = self._impl.locator.get_cache_path()
            self._cache_file = IndexDataCacheFile(
                cache_path=self._cache_path,
                filename_base=self._impl.filename_base,
                source_stamp=key,
            )

    @property
    def cache_path(self) -> str:
        self._ready()
        return self._cache_path

    @property
    def index_path(self) -> Path:
        """The entry's index file (exists once something was saved)."""
        self._ready()
        return Path(self._cache_file._index_path)

    def saved(self) -> list:
        """The index keys (signature, CPU, code) of the entries saved for this function."""
        self._ready()
        return list(self._cache_file._load_index())

    def load_overload(self, sig, target_context):
        self._ready()
        return super().load_overload(sig, target_context)

    def save_overload(self, sig, data):
        self._ready()
        try:
            super().save_overload(sig, data)
        except ReferenceError:
            # an entry saved by another process for a signature with a dispatcher among
            # its argument types (the motion dispatch a stage is handed) cannot be pickled
            # again once that dispatcher is gone; such an entry never matches another
            # process's dispatcher anyway: start the index afresh
            self._cache_file.flush()
            super().save_overload(sig, data)

    def flush(self) -> None:
        self._ready()
        super().flush()


# ---------------------------------------------------------------- saying what is compiled


class _Reporter(_event.Listener):
    """Prints one line to stderr for each mesc function compiled from Python (not loaded
    from the cache): its name and how long it took, callees included.  numba sends the
    compile event only for a real compile; the functions compiled inside it (the stages a
    driver links in) are part of its line."""

    def __init__(self) -> None:
        self.depth = 0
        self.t0 = 0.0
        self.enabled = True
        self.lines: list[tuple[str, float]] = []  # every top-level compile of this process

    def on_start(self, event) -> None:
        if self.depth == 0:
            self.t0 = time.perf_counter()
        self.depth += 1

    def on_end(self, event) -> None:
        self.depth -= 1
        if self.depth:
            return
        disp = event.data["dispatcher"]
        if not getattr(disp, "_mesc", False) or event.data.get("exc_details"):
            return
        dt = time.perf_counter() - self.t0
        piece = getattr(disp, "_mesc_piece", None) or disp.py_func.__name__
        self.lines.append((piece, dt))
        if self.enabled:
            print(f"mesc: compiled {piece} in {dt:.1f} s", file=sys.stderr, flush=True)


#: The compile reporter of this process (:func:`compile_messages` turns its lines off).
REPORTER = _Reporter()
_event.register("numba:compile", REPORTER)


def compile_messages(on: bool) -> None:
    """Print (or not) the line of each compiled piece on stderr (``--quiet`` turns it off)."""
    REPORTER.enabled = bool(on)


# ---------------------------------------------------------------- the decorators


class KernelDispatcher(CPUDispatcher):
    """A kernel's dispatcher: compiled without Python or C wrappers (it is only linked
    into compiled callers, which LLVM inlines it into); a call from Python (a test, a
    NumPy-level helper) runs a twin compiled with them."""

    def __call__(self, *args, **kwargs):
        twin = self.__dict__.get("_twin")
        if twin is None:
            # with wrappers, and with reference counting (a wrapper boxes what it returns)
            drop = ("no_cpython_wrapper", "no_cfunc_wrapper", "nopython", "forceinline", "_nrt")
            opts = {k: v for k, v in self.targetoptions.items() if k not in drop}
            twin = _make(self.py_func, opts, CPUDispatcher)
            self._twin = twin
        return twin(*args, **kwargs)


def _make(func, options: dict, cls=CPUDispatcher):
    """A numba dispatcher of ``func`` whose cache is keyed by :func:`code_key`."""
    if getattr(numba.config, "DISABLE_JIT", False):
        return func
    opts = {"nopython": True, "boundscheck": None, "nogil": True, "error_model": "numpy"}
    opts.update(options)
    disp = cls(py_func=func, locals={}, targetoptions=opts)
    disp._cache = CodeCache(disp)
    disp._mesc = True
    return disp


def _cached(options: dict, cls=CPUDispatcher):
    def deco(func):
        return _make(func, options, cls)

    return deco


#: Decorator for kernels: laws and stages.  Compiled once each (and cached); LLVM inlines
#: them into the driver that links them (``forceinline``), so that the loops over lanes
#: fuse and vectorise as if written in one function.  Without reference counting (they
#: only read and write the arrays they are given) and without Python wrappers (a kernel's
#: wrapper would unbox the block's 91 arrays: most of a small kernel's compile time).
kernel = _cached(
    {"forceinline": True, "_nrt": False, "no_cpython_wrapper": True, "no_cfunc_wrapper": True},
    KernelDispatcher,
)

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


def _is_kernel(value) -> bool:
    return isinstance(value, KernelDispatcher)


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
    for name in _names(py.__code__):
        if _is_kernel(glb.get(name)):
            glb[name] = _fixed_lanes(glb[name], lanes, memo)
    return out


#: Decorator for a driver loop: it only reads and writes the arrays it is given (a block
#: allocated by its caller), so it is compiled without reference counting.  numba counts
#: references to every array taken from a block's named tuple, and those counts (an atomic
#: operation each) cost more than a sample of a single game.
jit_loop = _cached({"_nrt": False})


@intrinsic
def address_of(typingctx, value):
    """A pointer (``voidptr``) to a copy of ``value`` (a block's named tuple of arrays) in
    the caller's frame: what a stage called through its address is handed, 2 words instead
    of the tuple's hundreds (passed by value, they made a call 0.45 us, twice a sample of a
    game; through the pointer, a few ns).  The copy lives as long as the calling function."""

    def codegen(context, builder, signature, args):
        slot = cgutils.alloca_once_value(builder, args[0])
        return builder.bitcast(slot, cgutils.voidptr_t)

    return numba.types.voidptr(value), codegen


@intrinsic
def value_at(typingctx, ptr, ty):
    """The value of numba type ``ty`` that :func:`address_of` stored at ``ptr``."""
    target = ty.instance_type

    def codegen(context, builder, signature, args):
        slot = builder.bitcast(args[0], context.get_value_type(target).as_pointer())
        return builder.load(slot)

    return target(ptr, ty), codegen


@intrinsic
def function_at(typingctx, addr, fty):
    """The first-class function of numba type ``fty`` (a ``FunctionType``) whose C wrapper
    is at ``addr`` (int64): a compiled function handed to a loop as a plain integer, which
    a call from Python unboxes for nothing (numba's own first-class function argument costs
    about 5 us a call to unbox, a sixth of an environment step)."""
    target = fty.instance_type

    def codegen(context, builder, signature, args):
        fn = cgutils.create_struct_proxy(target)(context, builder)
        fn.c_addr = builder.inttoptr(args[0], cgutils.voidptr_t)
        fn.py_addr = cgutils.get_null_value(cgutils.voidptr_t)
        fn.jit_addr = cgutils.get_null_value(cgutils.voidptr_t)  # null: call the C wrapper
        return fn._getvalue()

    return target(addr, fty), codegen


#: Decorator for a stage called through its address (a first-class function argument:
#: :func:`mesc.driver.control_pointer`): with its C wrapper (the address numba passes),
#: without a Python one, without reference counting; its callees are inlined into it.
jit_pointer = _cached({"_nrt": False, "no_cpython_wrapper": True})


def specialise(
    template, name: str, inline: bool = False, loop: bool = False, lanes: int = 0,
    piece: str | None = None, pointer: bool = False, **bindings,
):  # fmt: skip
    """Compile a copy of ``template`` with its free global names bound to ``bindings``.

    Parameters
    ----------
    template : function
        A plain Python function written against global names that are not defined in its
        module (the stages it composes).
    name : str
        A name for this set of bindings (a Python identifier): the compiled copy's name in
        messages and in the cache (whose entries are keyed by the code it reaches).
    inline : bool
        Compile as a :data:`kernel` (inlined into its callers).
    loop : bool
        Compile as a :data:`jit_loop` (no reference counting).
    pointer : bool
        Compile as a :data:`jit_pointer` (called through its address).
    lanes : int
        0: for blocks of any number of lanes.  Else only for blocks of exactly ``lanes``
        (the caller's promise: :func:`n_lanes` returns it in the copy's kernels and in
        every kernel bound or called, directly or not, which are copied for it).
    piece : str, optional
        What the compile message calls it (default ``name``).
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
        for key in _names(template.__code__) | set(bindings):
            if _is_kernel(glb.get(key)):
                glb[key] = _fixed_lanes(glb[key], lanes, memo)
    func = types.FunctionType(
        template.__code__, glb, name, template.__defaults__, template.__closure__
    )
    func.__qualname__ = name
    func.__module__ = template.__module__
    func.__doc__ = template.__doc__
    deco = kernel if inline else jit_loop if loop else jit_pointer if pointer else jit
    out = deco(func)
    if piece is not None and isinstance(out, CPUDispatcher):
        out._mesc_piece = piece  # type: ignore[attr-defined]
    return out
