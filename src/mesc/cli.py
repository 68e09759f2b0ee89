"""Command-line interface: parses arguments and calls the library, nothing else."""

from __future__ import annotations

import argparse
import logging
import math
import os
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from ._output import command_line
from .errors import MescError, OutputError, Terminated


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _build() -> argparse.ArgumentParser:
    common = _Parser(add_help=False)
    common.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the traceback of an error instead of one line",
    )
    parser = _Parser(
        prog="mesc",
        description="Multi-robot pursuit-evasion games with modified ESC.",
        parents=[common],
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"mesc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def command(name: str, help: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help, parents=[common])

    def settings(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override any scenario field, e.g. controller.k_at=0.0005, "
            "simulation.duration=20, pursuers[1].position=[2, 3] (repeatable; the value is "
            "read as TOML, else as text)",
        )

    out_help = (
        "output folder; an existing one is replaced as a whole at the end only if mesc wrote "
        "it and it holds nothing else (or with --force)"
    )
    rep = command("reproduce", "reproduce the paper's experiments and write a report")
    rep.add_argument(
        "--experiment",
        default="all",
        choices=["A", "B", "C1", "C2", "all"],
        help="which experiment to run (default: all)",
    )
    rep.add_argument(
        "--model",
        default="full",
        choices=["full", "reduced"],
        help="robot plant model (default: full)",
    )
    rep.add_argument("--out", required=True, help=out_help)
    rep.add_argument(
        "--force", action="store_true", help="replace --out even if mesc did not write it"
    )
    rep.add_argument("--quiet", action="store_true", help="no progress messages")
    rep.add_argument(
        "--ensemble",
        type=_seed,
        default=96,
        metavar="N",
        help="jittered games per ensemble of B, C1 and C2 (default 96; 0: no ensembles)",
    )
    rep.add_argument(
        "--jitter-position",
        type=float,
        default=1e-3,
        metavar="M",
        help="standard deviation of the pursuers' start shifts, per axis (m; default 0.001)",
    )
    rep.add_argument(
        "--jitter-heading",
        type=float,
        default=1e-3,
        metavar="RAD",
        help="standard deviation of the pursuers' heading shifts (rad; default 0.001)",
    )
    rep.add_argument(
        "--ensemble-seed", type=_seed, default=0, help="seed of the ensembles' draws (default 0)"
    )
    run = command("run", "run one scenario file and write metrics, trajectory, figures")
    run.add_argument(
        "scenario", help="scenario TOML file (or a shipped name: A, B_modified, C1, ...)"
    )
    run.add_argument("--out", required=True, help=out_help)
    run.add_argument(
        "--force", action="store_true", help="replace --out even if mesc did not write it"
    )
    run.add_argument(
        "--seed", type=_seed, default=None, help="seed of the random draws (default: the file's)"
    )
    run.add_argument(
        "--animate",
        action="store_true",
        help="also write animation.mp4 (ffmpeg on the PATH) or animation.gif",
    )
    run.add_argument(
        "--html", action="store_true", help="also write replay.html (interactive, offline)"
    )
    run.add_argument(
        "--mcap",
        action="store_true",
        help="also write trajectory.mcap (ROS 2 messages: Foxglove, ros2 bag play)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress messages")
    settings(run)
    val = command("validate", "check a scenario file without running it")
    val.add_argument("scenario", help="scenario TOML file (or a shipped name)")
    val.add_argument(
        "--show", action="store_true", help="print the scenario (with --set applied) as TOML"
    )
    settings(val)
    rp = command("replay", "write the interactive HTML replay of a `mesc run` folder")
    rp.add_argument("folder", help="folder written by `mesc run` (holds trajectory.nc)")
    rp.add_argument(
        "--out",
        default=None,
        help="HTML file (default: FOLDER/replay.html); an existing file is replaced only if "
        "`mesc replay` wrote it",
    )
    ex = command("export", "write a `mesc run` folder's game in another format (MCAP)")
    ex.add_argument("folder", help="folder written by `mesc run` (holds trajectory.nc)")
    ex.add_argument(
        "--format",
        default="mcap",
        choices=["mcap"],
        help="mcap: ROS 2 messages in an MCAP file, for Foxglove, PlotJuggler and "
        "`ros2 bag play` (docs/robotics.md; the default)",
    )
    ex.add_argument(
        "--out",
        default=None,
        help="file to write (default: FOLDER/trajectory.mcap); an existing file is replaced "
        "only if mesc wrote it",
    )
    tu = command("tune", "search parameters over many random games (Optuna; docs/tuning.md)")
    tu.add_argument("scenario", help="scenario TOML file with a [tune] table")
    tu.add_argument("--out", required=True, help="study folder (study.db, results, report)")
    tu.add_argument(
        "--storage",
        default=None,
        help="Optuna storage of the study: an RDB URL (default sqlite:///OUT/study.db; "
        "postgresql://...) or journal:FILE (Optuna's journal file); several processes may "
        "share one",
    )
    tu.add_argument(
        "--resume", action="store_true", help="continue the study in --out (its tune.json)"
    )
    tu.add_argument(
        "--trials", type=_positive, default=None, help="trials of this run (default: tune.trials)"
    )
    tu.add_argument(
        "--scheduler",
        default=None,
        help="Dask scheduler address, e.g. tcp://host:8786: each trial's games run on its "
        "workers (the same games, the same trials)",
    )
    tu.add_argument("--quiet", action="store_true", help="no progress bar")
    settings(tu)
    sw = command("sweep", "run many random games (Monte Carlo) into Parquet chunks")
    sw.add_argument(
        "scenario", help="scenario TOML file with a [random] section (and optionally [sweep])"
    )
    sw.add_argument("--count", type=_positive, required=True, help="games per grid point")
    sw.add_argument(
        "--seed",
        type=_seed,
        default=0,
        help="sweep seed (game i uses a seed derived from it and i)",
    )
    sw.add_argument("--out", required=True, help="sweep folder")
    sw.add_argument(
        "--workers",
        type=_positive,
        default=1,
        help="local worker processes (default 1: this process, all cores)",
    )
    sw.add_argument(
        "--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786"
    )
    sw.add_argument("--resume", action="store_true", help="complete an interrupted sweep in --out")
    sw.add_argument(
        "--allow-identical",
        action="store_true",
        help="run a sweep although the scenario draws nothing (every game the same)",
    )
    settings(sw)
    sw.add_argument(
        "--chunk-size", type=_positive, default=1000, help="games per Parquet chunk (default 1000)"
    )
    sw.add_argument(
        "--tol-pe",
        type=_distance,
        default=1.0,
        help="encirclement tolerance on pursuer-evader distances (m)",
    )
    sw.add_argument(
        "--tol-pp",
        type=_distance,
        default=0.25,
        help="encirclement tolerance on pursuer-pursuer distances (m)",
    )
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sm = command("summarize", "success rates, distance quantiles and figures of a sweep")
    sm.add_argument("folder", help="sweep folder written by `mesc sweep`")
    sm.add_argument(
        "--force",
        action="store_true",
        help="replace FOLDER/summary even if mesc did not write it (or it holds other files)",
    )
    be = command("bench", "measure scenario-steps/s of the engine and the plain-Python loop")
    be.add_argument("--games", type=_positive, default=2000, help="games in the compiled batch")
    be.add_argument("--steps", type=_positive, default=4000, help="steps per game (dt = 5 ms)")
    be.add_argument(
        "--reference-steps", type=_positive, default=1000, help="steps of the plain-Python loop"
    )
    be.add_argument(
        "--wide-vectors",
        action="store_true",
        help="also measure the lane-major loop with 512-bit vectors (AVX-512 CPUs), in a child "
        "process with NUMBA_CPU_FEATURES set; see docs/montecarlo.md#speed",
    )
    be.add_argument(
        "--controller",
        default="modified",
        metavar="KIND",
        help="controller kind of the games (any registered kind; default: modified)",
    )
    be.add_argument(
        "--imperfections",
        action="store_true",
        help="also run the games with every imperfection on (sensing noise, delay, dropout, "
        "actuator limits and noise, disturbance force) and report the slowdown",
    )
    be.add_argument(
        "--envs",
        action="store_true",
        help="measure env-steps/s of the batched environment (B = 1, 64, 1024, 4096) and of the "
        "single PettingZoo environment instead (needs mesc[rl]); see docs/envs.md",
    )
    be.add_argument(
        "--compile",
        action="store_true",
        help="compile the built-in kinds' pieces into an empty temporary cache, a kind after "
        "the other, and print a table: piece, seconds, peak memory (docs/architecture.md)",
    )
    be.add_argument(
        "--vmas-python",
        metavar="PYTHON",
        help="with --envs: a Python with VMAS and torch (benchmarks/make_rl_venv.sh) to measure "
        "VMAS simple_tag at the same B in the same run",
    )
    return parser


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


def _distance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive distance (m), got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive distance (m), got {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}")
    return value


def _run(args: argparse.Namespace) -> int:
    from .report import _stderr
    from .runner import run_to_folder
    from .sweep import parse_settings

    say = None if args.quiet else _stderr
    run_to_folder(
        args.scenario, args.out, seed=args.seed, animate=args.animate, progress=say,
        settings=parse_settings(args.set), html=args.html, force=args.force, mcap=args.mcap,
    )  # fmt: skip
    note = _removal(args.out)
    if say:
        names = sorted(p.name for p in Path(args.out).iterdir() if not p.name.startswith("."))
        say(f"wrote {args.out}/: {', '.join(names)}{f' ({note})' if note else ''}")
    elif "--force" in note:  # a user's files deleted: said even with --quiet
        print(f"mesc: {args.out}: {note}", file=sys.stderr)
    return 0


def _removal(out: str) -> str:
    """What replacing the folder ``out`` removed (:func:`mesc._output.removal_note`)."""
    from ._output import removal_note

    return removal_note(out)


def _replay(args: argparse.Namespace) -> int:
    from .replay import write_replay

    print(f"wrote {write_replay(args.folder, args.out)}")
    return 0


def _export(args: argparse.Namespace) -> int:
    from .robotics import write_mcap

    print(f"wrote {write_mcap(args.folder, args.out)}")
    return 0


def _tune(args: argparse.Namespace) -> int:
    from .sweep import parse_settings
    from .tune import run_tune

    bar = None

    def progress(done: int, total: int, note: str) -> None:
        nonlocal bar
        if args.quiet:
            return
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=total, unit="trial", desc="tune", dynamic_ncols=True)
        bar.n = done
        bar.set_postfix_str(note)
        bar.refresh()

    say = None if args.quiet else (lambda m: print(f"mesc: {m}", file=sys.stderr, flush=True))
    try:
        summary = run_tune(
            args.scenario, args.out, storage=args.storage, resume=args.resume,
            trials=args.trials, settings=parse_settings(args.set), progress=progress, say=say,
            scheduler=args.scheduler,
        )  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    best = summary["best"]
    print(
        f"wrote {args.out}/: {summary['trials']} trials; "
        + (
            "no feasible trial"
            if not best or not best[0]["feasible"]
            else f"best trial {best[0]['trial']} (best.toml)"
            if summary["pareto_size"] is None
            else f"{summary['pareto_size']} on the Pareto front ({len(best)} in pareto/)"
        )
        + ", report.md"
    )
    return 0


def _validate(args: argparse.Namespace) -> int:
    from .runner import check_record_size, describe, load_with_settings
    from .scenario_file import dumps, shipped_name, written_kind
    from .sweep import load_sweep_file, parse_settings

    settings = parse_settings(args.set)
    sc = load_with_settings(args.scenario, settings)
    check_record_size(sc.realize())  # the draws must succeed, the record fit in memory
    if shipped_name(args.scenario) is None:
        import tomllib

        from .scenario_file import read_text

        # a [sweep] table must name real parameters, its ranges draw valid values, and
        # --set must not set what it varies (an autopilot test is swept only if it asks)
        doc = tomllib.loads(read_text(args.scenario))
        if "tune" in doc:  # its study: the table, the ranges against the scenario
            from .tune import load_tune_file

            load_tune_file(args.scenario, settings)
        elif sc.kind != "autopilot" or "sweep" in doc:
            load_sweep_file(args.scenario, count=1, settings=settings)
    if args.show:
        sys.stdout.write(dumps(sc))
    else:
        print(f"ok: {describe(sc, written_kind(args.scenario, settings))}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from ._output import check_out, force_replace
    from .ensemble import EnsembleSpec
    from .report import EXPERIMENTS, _stderr, reproduce

    check_out(args.out, force=args.force)
    experiments = list(EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    ensemble = None
    if args.ensemble:
        ensemble = EnsembleSpec(
            runs=args.ensemble, position_jitter=args.jitter_position,
            heading_jitter=args.jitter_heading, seed=args.ensemble_seed,
        )  # fmt: skip
    with force_replace(args.force):
        reproduce(
            args.out, experiments, model=args.model, progress=None if args.quiet else _stderr,
            ensemble=ensemble,
        )  # fmt: skip
    note = _removal(args.out)
    if not args.quiet:
        _stderr(
            f"wrote {args.out}/metrics.json and {args.out}/report.md{f' ({note})' if note else ''}"
        )
    elif "--force" in note:
        print(f"mesc: {args.out}: {note}", file=sys.stderr)
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import chunks_on_disk, load_sweep_file, parse_settings, run_sweep

    spec = load_sweep_file(
        args.scenario, count=args.count, seed=args.seed, chunk_size=args.chunk_size,
        encircle_tolerance=(args.tol_pe, args.tol_pp), settings=parse_settings(args.set),
    )  # fmt: skip
    bar = None

    def progress(done: int, total: int, elapsed: float) -> None:
        nonlocal bar
        if args.quiet:
            return
        if bar is None:  # the first call comes once every check has passed
            from tqdm import tqdm

            print(
                f"mesc: sweep of {total} games into {args.out} ({done} already done)",
                file=sys.stderr,
                flush=True,
            )
            bar = tqdm(total=total, initial=done, unit="game", desc="sweep", dynamic_ncols=True)
        bar.n = done
        bar.refresh()

    try:
        run_sweep(
            spec,
            args.out,
            resume=args.resume,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=progress,
            allow_identical=args.allow_identical,
        )
    except KeyboardInterrupt as exc:
        if bar is not None:
            bar.close()
            bar = None
        kept = chunks_on_disk(args.out, spec)
        if kept is None:
            exc.add_note("nothing was written")
        elif kept == spec.total:
            exc.add_note(f"all {kept} games were written before the signal: {args.out} is complete")
        else:
            exc.add_note(
                f"kept {kept} of {spec.total} games in {args.out} "
                "(rerun the same command with --resume to run the rest)"
            )
        raise
    except (OSError, OutputError) as exc:  # a full disk (mesc._output.no_space), ...
        kept = chunks_on_disk(args.out, spec)
        if not kept or kept == spec.total:
            raise
        text = str(exc) if isinstance(exc, OutputError) else f"{exc.filename}: {exc.strerror}"
        raise OutputError(
            f"{text}; kept {kept} of {spec.total} games in {args.out} (make room, then rerun "
            "the same command with --resume to run the rest)"
        ) from None
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        print(
            f"wrote {spec.total} games to {args.out}/chunks; `mesc summarize {args.out}` for the statistics",
            file=sys.stderr,
        )
    return 0


def _summarize(args: argparse.Namespace) -> int:
    from .summary import summarize

    _, text = summarize(args.folder, force=args.force)
    print(text)
    note = _removal(str(Path(args.folder) / "summary"))
    print(f"(figures and summary.json in {args.folder}/summary{f'; {note}' if note else ''})")
    return 0


def _kind(name: str) -> str:
    from .controllers import get_controller

    return get_controller(name, where="--controller").name


def _bench(args: argparse.Namespace) -> int:
    from .bench import format_bench, format_env_bench, run_bench, run_env_bench

    if args.compile:
        from .bench import format_compile_bench, run_compile_bench

        print(format_compile_bench(run_compile_bench()))
        return 0
    if args.envs:
        kind = _kind(args.controller)
        print(format_env_bench(run_env_bench(controller=kind, vmas_python=args.vmas_python)))
        return 0

    print(
        format_bench(
            run_bench(
                games=args.games,
                steps=args.steps,
                reference_steps=args.reference_steps,
                wide=args.wide_vectors,
                controller=_kind(args.controller),
                imperfections=args.imperfections,
            )
        )
    )
    return 0


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _on_signal(signum: int, frame: object) -> None:
    from ._output import defer_signal

    if defer_signal(signum):  # a folder is being renamed into place: raise right after
        return
    # one signal is enough: ignore the next ones while the clean-up runs
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Terminated(signum)


def _dispatch(args: argparse.Namespace) -> int:
    commands = {
        "reproduce": _reproduce,
        "run": _run,
        "validate": _validate,
        "replay": _replay,
        "export": _export,
        "tune": _tune,
        "sweep": _sweep,
        "summarize": _summarize,
        "bench": _bench,
    }
    return commands[args.command](args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mesc`` command; returns the exit code.

    Errors are one line on stderr: exit 2 for a bad argument, input file or output path,
    1 for an internal error (``--debug`` shows its traceback), 130 after Ctrl-C (SIGINT)
    and 143 after SIGTERM, saying what was kept.
    """
    parser = _build()
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        parser.print_help(sys.stderr)
        return 2
    args = parser.parse_args(argv)
    debug = getattr(args, "debug", False)
    if getattr(args, "quiet", False):  # no progress, and no compile messages (mesc._jit)
        from ._jit import compile_messages

        compile_messages(False)
    from ._output import clear_signal, received_signal

    handlers = {}
    clear_signal()
    hook = sys.unraisablehook
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            handlers[sig] = signal.signal(sig, _on_signal)
        sys.unraisablehook = _unraisable(hook)
    try:
        with command_line(["mesc", *argv]):
            code = _dispatch(args)
        if received_signal():  # its exception was lost in a finaliser after the last write
            return _report_interrupt(args, Terminated(received_signal()))
        return code
    except KeyboardInterrupt as exc:
        return _report_interrupt(args, exc)
    except BrokenPipeError:
        # the reader went away (`mesc summarize DIR | head -1`): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except Exception as exc:
        interrupt = _interrupt_behind(exc)
        if interrupt is not None and not debug:  # a clean-up failed after Ctrl-C / SIGTERM
            return _report_interrupt(args, interrupt)
        if debug:
            raise
        if isinstance(exc, MescError):
            msg, code = str(exc), 2
        elif isinstance(exc, OSError):
            where = f"{exc.filename}: " if exc.filename else ""
            msg, code = f"{where}{exc.strerror or exc}", 2
        elif isinstance(exc, MemoryError):
            msg, code = "out of memory (use a shorter duration or a larger record_every)", 2
        else:
            msg = f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback)"
            code = 1
        print(f"mesc: error: {_one_line(msg)}", file=sys.stderr)
        return code
    finally:
        for sig, old in handlers.items():
            signal.signal(sig, old)
        sys.unraisablehook = hook
        clear_signal()


def _unraisable(default):
    """A ``sys.unraisablehook`` that keeps quiet about the CLI's interruption raised in a
    finaliser (where Python cannot raise it: :func:`mesc._output.honour_signal` raises it
    again before anything is put in place) and passes anything else to ``default``."""

    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            return
        default(unraisable)

    return hook


def _interrupt_behind(exc: BaseException) -> KeyboardInterrupt | None:
    """The ``KeyboardInterrupt`` an exception was raised while handling, if any."""
    seen = set()
    cur: BaseException | None = exc
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, KeyboardInterrupt):
            return cur
        seen.add(id(cur))
        cur = cur.__context__
    return None


def _report_interrupt(args: argparse.Namespace, exc: KeyboardInterrupt) -> int:
    signum = exc.signum if isinstance(exc, Terminated) else signal.SIGINT
    name = signal.Signals(signum).name
    notes = getattr(exc, "__notes__", None) or [_nothing_written(args)]
    print(f"mesc: interrupted ({name}); {'; '.join(notes)}", file=sys.stderr)
    return 128 + int(signum)


def _nothing_written(args: argparse.Namespace) -> str:
    out = getattr(args, "out", None) or getattr(args, "folder", None)
    if out is None:
        return "nothing was written"
    from pathlib import Path

    from ._output import committed

    if any(Path(out) == c for c in committed):
        return f"{out} was complete before the signal and is kept"
    state = "left as it was" if Path(out).exists() else "not created"
    return f"nothing was written ({out} {state}, no temporary folder left)"


def entry() -> None:
    """The ``mesc`` console script and ``python -m mesc``: :func:`main`, then exit.

    After an interruption the process exits within seconds even if an exit handler of a
    library (a thread or child process being joined) would wait for ever.
    """
    code = main()
    if code >= 128:
        # interrupted: the exit handlers run (multiprocessing's release the workers'
        # semaphores, else its resource tracker warns on stderr), within seconds
        timer = threading.Timer(10.0, os._exit, args=(code,))
        timer.daemon = True
        timer.start()
        sys.exit(code)
    # The work is done and every file is in place: leave without the interpreter's
    # teardown, in which Arrow's Parquet thread pools may abort the process (SIGABRT,
    # "terminate called without an active exception", apache/arrow#34314) after a
    # successful run.
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more to say
            pass
    logging.shutdown()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
