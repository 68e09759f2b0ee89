"""Output folders that never lose a user's files, and the provenance written into them.

A folder is written into a temporary sibling (``.NAME.tmp-PID-XXXX``) and renamed into place
at the end.  An existing folder is replaced only if mesc wrote it (it holds the marker file
:data:`MARKER`, which lists the files written) and holds nothing else (a file the user put
there since), or the caller forces it; the current folder, its parents, the home folder
and a folder holding the scenario being run are never replaced.  On any failure
(``KeyboardInterrupt`` and the CLI's SIGTERM included) the temporary folder is removed.
"""

from __future__ import annotations

import contextvars
import datetime
import math
import os
import platform
import secrets
import shlex
import shutil
import sys
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import OutputError

#: Name of the file that marks a folder as written by mesc (safe to replace), and lists
#: the files written, one per line after :data:`_FILES`.
MARKER = ".mesc-output"
_FILES = "files:"
#: The HTML replay ``mesc replay FOLDER`` writes into a run folder (its first line).
REPLAY_NAME = "replay.html"
REPLAY_TAG = '<!DOCTYPE html><meta name="generator" content="mesc replay">'
#: The MCAP file ``mesc export FOLDER`` writes into a run folder (:mod:`mesc.robotics`).
MCAP_NAME = "trajectory.mcap"
#: The start of the ``library`` of an MCAP file mesc wrote (its header record).
MCAP_LIBRARY = "mesc "


def _files_under(folder: Path) -> list[str]:
    """The files under ``folder`` (relative POSIX paths, sorted), the marker left out."""
    out = []
    for root, _dirs, files in os.walk(folder):
        for f in files:
            rel = (Path(root) / f).relative_to(folder).as_posix()
            if rel != MARKER:
                out.append(rel)
    return sorted(out)


def is_replay(path: Path) -> bool:
    """Whether ``path`` is a file ``mesc replay`` wrote (its first line is the tag)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return f.read(len(REPLAY_TAG)) == REPLAY_TAG
    except OSError:
        return False


def is_mesc_mcap(path: Path) -> bool:
    """Whether ``path`` is an MCAP file mesc wrote: MCAP's magic, then a header record
    (opcode 1, its length, the profile and the library as length-prefixed strings) whose
    library starts with :data:`MCAP_LIBRARY`."""
    try:
        with open(path, "rb") as f:
            head = f.read(512)
    except OSError:
        return False
    magic = b"\x89MCAP0\r\n"
    if not head.startswith(magic) or len(head) < len(magic) + 13 or head[8] != 1:
        return False
    at = len(magic) + 9
    n = int.from_bytes(head[at : at + 4], "little")
    at += 4 + n
    m = int.from_bytes(head[at : at + 4], "little")
    return head[at + 4 : at + 4 + m].decode("utf-8", "replace").startswith(MCAP_LIBRARY)


def check_file_out(
    path: Path, kind: str, ours: Callable[[Path], bool], refusal: str,
    source: Path | None = None, doing: str = "read",
) -> None:  # fmt: skip
    """Refuse an output file (``--out`` of ``mesc replay``, ``mesc export``) that is a
    folder, the file being read (``source``), a symbolic link, or an existing file that
    ``ours`` does not recognise as mesc's (a user's file is never replaced): ``kind``
    names the file to write ("HTML", "MCAP"), ``refusal`` ends the last message, ``doing``
    says what is done with ``source`` ("replayed")."""
    shown = f"`--out` {str(path)!r}"
    if path.is_dir():
        raise OutputError(f"{shown} is a folder; name the {kind} file to write")
    if source is not None and path.exists() and path.resolve() == source.resolve():
        raise OutputError(f"{shown} is the trajectory being {doing}")
    if path.is_symlink():
        raise OutputError(f"{shown} is a symbolic link; name the file itself")
    if path.exists() and not ours(path):
        raise OutputError(f"{shown} exists and {refusal}")


def foreign_files(folder: Path) -> list[str]:
    """The files of a folder mesc wrote that its marker does not list (a user's, put there
    since), the replay ``mesc replay`` and the MCAP file ``mesc export`` wrote into it
    excepted; empty for a marker without a list (written before mesc kept one)."""
    try:
        lines = (folder / MARKER).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return []
    if _FILES not in lines:
        return []
    listed = set(lines[lines.index(_FILES) + 1 :])
    return [
        f
        for f in _files_under(folder)
        if f not in listed
        and not (f == REPLAY_NAME and is_replay(folder / f))
        and not (f == MCAP_NAME and is_mesc_mcap(folder / f))
    ]


_FORCE: contextvars.ContextVar[bool] = contextvars.ContextVar("mesc_force_replace", default=False)

_COMMAND: contextvars.ContextVar[list[str] | None] = contextvars.ContextVar(
    "mesc_command", default=None
)


@contextmanager
def command_line(argv: Iterable[str]) -> Iterator[None]:
    """Within the block, :func:`provenance` records ``argv`` as the command (the CLI's)."""
    token = _COMMAND.set(list(argv))
    try:
        yield
    finally:
        _COMMAND.reset(token)


#: Folders this process has put in place (what an interruption message can say was kept).
committed: list[Path] = []
#: ``depth``/``pending``: :func:`critical` sections; ``received``: the signal the CLI's
#: handler took (0: none), kept after its exception is raised, which can be lost.
_critical = {"depth": 0, "pending": 0, "received": 0}


def defer_signal(signum: int) -> bool:
    """For a signal handler: note that ``signum`` arrived (:func:`honour_signal`); inside
    :func:`critical`, return ``True`` (the handler then returns; the interruption is raised
    when the section ends)."""
    _critical["received"] = signum
    if _critical["depth"]:
        _critical["pending"] = signum
        return True
    return False


def received_signal() -> int:
    """The signal the CLI's handler took since :func:`clear_signal` (0: none)."""
    return _critical["received"]


def clear_signal() -> None:
    """Forget a signal taken (the CLI, at the start and end of a command)."""
    _critical["received"] = _critical["pending"] = 0


def honour_signal() -> None:
    """Raise :class:`~mesc.errors.Terminated` if a signal arrived, before anything is put in
    place.

    The handler's exception is lost where the signal lands in a finaliser (a ``__del__``
    or a weakref callback of h5py, Arrow or matplotlib run while a file is written): Python
    prints it as "Exception ignored" and the writer goes on.  Every rename into place
    (:func:`atomic_folder`, :func:`write_atomic`) asks first, so an interruption is
    honoured wherever it landed."""
    from .errors import Terminated

    if _critical["received"]:
        raise Terminated(_critical["received"])


@contextmanager
def critical() -> Iterator[None]:
    """A section that a SIGINT/SIGTERM handler honouring :func:`defer_signal` does not
    cut in two (the renames that put a folder in place)."""
    from .errors import Terminated

    _critical["depth"] += 1
    try:
        yield
    finally:
        _critical["depth"] -= 1
        if not _critical["depth"] and _critical["pending"]:
            signum, _critical["pending"] = _critical["pending"], 0
            raise Terminated(signum)


@contextmanager
def force_replace(enabled: bool = True) -> Iterator[None]:
    """Within the block, :func:`atomic_folder` may replace a folder mesc did not write."""
    token = _FORCE.set(enabled)
    try:
        yield
    finally:
        _FORCE.reset(token)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return True


def remove_stale(parent: Path, name: str) -> None:
    """Remove ``.NAME.tmp-PID-*`` / ``.NAME.old-PID-*`` siblings left by a killed process."""
    try:
        entries = list(parent.glob(f".{name}.tmp-*")) + list(parent.glob(f".{name}.old-*"))
    except OSError:
        return
    for p in entries:
        pid = p.name.rsplit(".", 1)[-1].split("-")[1:2]
        if pid and pid[0].isdigit() and not _pid_alive(int(pid[0])):
            shutil.rmtree(p, ignore_errors=True)


def check_out(out: str | Path, *, force: bool = False, protect: Iterable[str | Path] = ()) -> Path:
    """Check that ``out`` may be written (and replaced); return it as a :class:`Path`.

    Raises :class:`~mesc.errors.OutputError` (naming the path and the reason) if ``out`` is
    empty, the current folder or one of its parents, the home folder or one of its parents,
    an existing top-level folder or mount point, a file or a symbolic link, a folder holding
    one of ``protect`` (the scenario being run); unless ``force``, also if it is an existing
    folder that holds a sweep, that mesc did not write (no :data:`MARKER` file) or that
    holds files its marker does not list (:func:`foreign_files`).
    """
    text = str(out)
    if not text.strip():
        raise OutputError("`--out` must name a folder, got an empty string")
    if "\x00" in text:
        raise OutputError(f"`--out` {text!r}: a path cannot contain a NUL character")
    path = Path(out)
    try:
        full = path.resolve()
        cwd = Path.cwd().resolve()
    except (OSError, RuntimeError) as exc:
        raise OutputError(f"`--out` {text!r}: cannot resolve the path ({exc})") from None
    if full == cwd or full in cwd.parents:
        raise OutputError(
            f"`--out` {text!r} is the current folder or one of its parents; choose a new folder"
        )
    home = Path.home().resolve()
    if full == home or full in home.parents or full.parent == full:
        raise OutputError(f"`--out` {text!r} is the home or root folder; choose a new folder")
    if full.is_dir() and (full.parent.parent == full.parent or os.path.ismount(full)):
        raise OutputError(
            f"`--out` {text!r} is a top-level folder or a mount point; choose a new folder"
        )
    for p in protect:
        try:
            pf = Path(p).resolve()
        except (OSError, RuntimeError):
            continue
        if full == pf or full in pf.parents:
            raise OutputError(
                f"`--out` {text!r} holds the scenario file {str(p)!r}; choose another folder"
            )
    if path.is_symlink():
        raise OutputError(f"`--out` {text!r} is a symbolic link; name the folder itself")
    if path.exists() and not path.is_dir():
        raise OutputError(f"`--out` must be a folder, got the file {text!r}")
    if path.is_dir() and not (force or _FORCE.get()):
        try:
            names = [q.name for q in path.iterdir()]
        except OSError as exc:
            raise OutputError(
                f"`--out` {text!r}: cannot read the folder ({exc.strerror})"
            ) from None
        if "sweep.json" in names:
            raise OutputError(
                f"`--out` {text!r} holds a sweep (sweep.json and its chunks, "
                f"{_count(_files_under(path))}); choose a new folder, or pass --force to "
                "delete them all and replace the folder"
            )
        if names and MARKER not in names:
            files = _files_under(path)
            held = f"it holds {shown_files(files)}" if files else "it holds only folders"
            raise OutputError(
                f"`--out` {text!r} exists and was not written by mesc (no {MARKER} file; "
                f"{held}); choose a new folder, or pass --force to delete everything in it"
            )
        extra = foreign_files(path) if names else []
        if extra:
            raise OutputError(
                f"`--out` {text!r} holds files mesc did not write ({shown_files(extra)}); move "
                "them, choose a new folder, or pass --force to delete them with the folder"
            )
    return path


def _count(files: list[str]) -> str:
    return f"{len(files)} file{'s' * (len(files) != 1)}"


def shown_files(files: list[str], first: int = 3) -> str:
    """``files`` for a message: the first few by name, then how many more."""
    more = len(files) - first
    return ", ".join(files[:first]) + (f" and {more} more" if more > 0 else "")


#: What :func:`atomic_folder` removed when it replaced a folder (by the folder's resolved
#: path): the files mesc did not write (a user's, under ``--force``), and those an
#: earlier run of mesc wrote that the new folder no longer has.
removed: dict[Path, tuple[list[str], list[str]]] = {}


def removal_note(out: str | Path) -> str:
    """What replacing ``out`` removed, for a message ("" if nothing)."""
    theirs, ours = removed.get(Path(out).resolve(), ([], []))
    parts = []
    if theirs:
        parts.append(f"--force deleted {_count(theirs)} mesc did not write: {shown_files(theirs)}")
    if ours:
        parts.append(f"removed {shown_files(ours)} of the earlier run")
    return "; ".join(parts)


def _removed_by_replacing(out: Path, tmp: Path) -> tuple[list[str], list[str]]:
    """The files of ``out`` that replacing it by ``tmp`` removes: (not mesc's, mesc's)."""
    if not out.is_dir():
        return [], []
    new = set(_files_under(tmp))
    gone = [f for f in _files_under(out) if f not in new]
    if not (out / MARKER).exists():
        return gone, []
    theirs = set(foreign_files(out))
    return [f for f in gone if f in theirs], [f for f in gone if f not in theirs]


def _missing_parents(out: Path) -> list[Path]:
    """The parents of ``out`` that do not exist yet, the deepest first."""
    missing = []
    for parent in out.absolute().parents:
        if parent.exists():
            break
        missing.append(parent)
    return missing


def _remove_empty(folders: list[Path]) -> None:
    for folder in folders:  # the deepest first
        try:
            folder.rmdir()
        except OSError:
            break


def _mkdir_tmp(out: Path) -> Path:
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        os.mkdir(tmp)  # mode 0o777 & ~umask (mkdtemp would give 0700)
    except OSError as exc:
        where = out.parent if exc.filename in (None, str(tmp)) else exc.filename
        raise OutputError(
            f"`--out` {str(out)!r}: cannot create a folder in {str(where)!r} ({exc.strerror})"
        ) from None
    return tmp


@contextmanager
def atomic_folder(
    out: str | Path, *, force: bool = False, protect: Iterable[str | Path] = ()
) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``out`` as a whole if the block succeeds.

    ``out`` is checked first (:func:`check_out`, with ``force`` and ``protect``), and again
    before the rename.  The finished folder holds the marker file :data:`MARKER`.  On any
    exception (``KeyboardInterrupt`` included) the temporary folder is removed and ``out``
    is left as it was.
    """
    protect = tuple(protect)
    out = check_out(out, force=force, protect=protect)
    remove_stale(out.parent, out.name)
    created = _missing_parents(out)
    try:
        tmp = _mkdir_tmp(out)
    except BaseException:
        _remove_empty(created)
        raise
    old = None
    try:
        (tmp / MARKER).write_text(
            "This folder was written by mesc; mesc may replace it as a whole.\n"
        )
        yield tmp
        (tmp / MARKER).write_text(
            "This folder was written by mesc; mesc may replace it as a whole while it holds\n"
            "only the files listed here.\n" + "\n".join([_FILES, *_files_under(tmp)]) + "\n"
        )
        check_out(out, force=force, protect=protect)
        gone = _removed_by_replacing(out, tmp)
        honour_signal()
        with critical():
            try:
                if out.exists():
                    old = out.with_name(f".{out.name}.old-{tmp.name.split('.tmp-', 1)[1]}")
                    out.rename(old)
                tmp.rename(out)
            except OSError as exc:
                if old is not None and not out.exists():
                    old.rename(out)
                    old = None
                raise OutputError(
                    f"`--out` {str(out)!r}: cannot rename into place ({exc.strerror})"
                ) from None
            committed.append(out)
            removed[out.resolve()] = gone
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(created)  # the parents this call created, if still empty
        raise


def json_safe(obj):
    """``obj`` (dicts, lists, numbers, text) as standard JSON can hold it: NaN as null, an
    infinity as the text ``"inf"`` or ``"-inf"`` (Python would write bare ``NaN`` and
    ``Infinity``, which other JSON readers refuse).  :func:`json_restored` undoes the
    infinities."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def json_text(obj, indent: int = 1) -> str:
    """``obj`` as standard JSON text (:func:`json_safe`: no bare ``NaN``/``Infinity``)."""
    import json

    return json.dumps(json_safe(obj), indent=indent, allow_nan=False)


def size_text(n: float) -> str:
    """A size in bytes for a message: ``"3.2 MB"``."""
    for unit in ("bytes", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1000
    raise AssertionError  # unreachable


def _free_bytes(path: Path) -> int | None:
    for folder in (path, *path.parents):
        try:
            return shutil.disk_usage(folder).free
        except OSError:
            continue
    return None


def no_space(path: Path, needed: int, shown: str | Path | None = None) -> OutputError:
    """The one-line error for a file that does not fit on its device: which file, how much
    it needs, how much is free (``shown``: the name to give, the final one)."""
    free = _free_bytes(path.parent)
    room = "" if free is None else f", {size_text(free)} free"
    return OutputError(
        f"{shown or path}: no space left on the device ({size_text(needed)} to write{room})"
    )


def _is_full(exc: OSError) -> bool:
    import errno

    return exc.errno in (errno.ENOSPC, errno.EDQUOT)


def write_bytes(path: Path, data: bytes, shown: str | Path | None = None) -> None:
    """Write ``data`` to a new file ``path`` (in a temporary output folder), refusing first
    if the device has no room for it and turning a full device met while writing into
    :func:`no_space`'s one line (a library writing the file itself, as HDF5 does, can
    crash the process on a full disk: serialise to memory, then write here)."""
    free = _free_bytes(path.parent)
    if free is not None and free < len(data):
        raise no_space(path, len(data), shown)
    try:
        with open(path, "wb") as fh:
            fh.write(data)
    except OSError as exc:
        path.unlink(missing_ok=True)
        if _is_full(exc):
            raise no_space(path, len(data), shown) from None
        raise


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary sibling renamed into place (synced
    first): an interrupted write leaves the old file, or none, never half of one; a full
    device is one line naming the file (:func:`no_space`)."""
    write_streamed(path, lambda fh: fh.write(data), len(data))


def write_streamed(path: Path, fill, size: int | None = None) -> None:
    """:func:`write_atomic` of what ``fill(fh)`` writes into the open binary file ``fh``
    (streamed: nothing is held in memory); ``size`` the bytes expected, if known (said
    when the device is full)."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            fill(fh)
            fh.flush()
            os.fsync(fh.fileno())
        honour_signal()
        os.replace(tmp, path)
    except OSError as exc:
        written = tmp.stat().st_size if tmp.exists() else 0
        tmp.unlink(missing_ok=True)
        if _is_full(exc):
            raise no_space(path, size if size is not None else written) from None
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def json_restored(obj):
    """The inverse of :func:`json_safe` for the infinities (``"inf"``, ``"-inf"``)."""
    if isinstance(obj, dict):
        return {k: json_restored(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [json_restored(v) for v in obj]
    if obj == "inf" or obj == "-inf":
        return float(obj)
    return obj


def provenance(argv: Iterable[str] | None = None) -> dict[str, str]:
    """Who wrote a file: mesc, Python, numpy and numba versions, command line, date, platform."""
    import numba
    import numpy

    from . import __version__

    if argv is None:
        argv = _COMMAND.get() or sys.argv
    args = list(argv)
    if args and args[0].endswith(("__main__.py", "cli.py")):
        args[0] = "mesc"
    return {
        "mesc_version": __version__,
        "command": shlex.join(args) if args else "",
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "python_version": platform.python_version(),
        "numpy_version": numpy.__version__,
        "numba_version": numba.__version__,
        "platform": platform.platform(),
    }
