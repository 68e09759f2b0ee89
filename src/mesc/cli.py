"""Command-line interface: parses arguments and calls the library, nothing else."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .errors import MescError


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _build() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mesc", description="Multi-robot pursuit-evasion games with modified ESC."
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"mesc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    rep = sub.add_parser("reproduce", help="reproduce the paper's experiments and write a report")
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
    rep.add_argument("--out", required=True, help="output folder (replaced as a whole at the end)")
    rep.add_argument("--quiet", action="store_true", help="no progress messages")
    run = sub.add_parser("run", help="run one scenario file and write metrics, trajectory, figures")
    run.add_argument(
        "scenario", help="scenario TOML file (or a shipped name: A, B_modified, C1, ...)"
    )
    run.add_argument("--out", required=True, help="output folder (replaced as a whole at the end)")
    run.add_argument(
        "--seed", type=_seed, default=None, help="seed of the random draws (default: the file's)"
    )
    run.add_argument("--animate", action="store_true", help="also write animation.gif")
    run.add_argument("--quiet", action="store_true", help="no progress messages")
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter, e.g. controller.k_at=0.0005 (repeatable)",
    )
    val = sub.add_parser("validate", help="check a scenario file without running it")
    val.add_argument("scenario", help="scenario TOML file")
    sw = sub.add_parser("sweep", help="run many random games (Monte Carlo) into Parquet chunks")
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
        "--chunk-size", type=_positive, default=1000, help="games per Parquet chunk (default 1000)"
    )
    sw.add_argument(
        "--tol-pe",
        type=float,
        default=1.0,
        help="encirclement tolerance on pursuer-evader distances (m)",
    )
    sw.add_argument(
        "--tol-pp",
        type=float,
        default=0.25,
        help="encirclement tolerance on pursuer-pursuer distances (m)",
    )
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sm = sub.add_parser(
        "summarize", help="success rates, distance quantiles and figures of a sweep"
    )
    sm.add_argument("folder", help="sweep folder written by `mesc sweep`")
    be = sub.add_parser(
        "bench", help="measure scenario-steps/s of the engine and the plain-Python loop"
    )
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
    return parser


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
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
        settings=parse_settings(args.set),
    )  # fmt: skip
    if say:
        say(f"wrote {args.out}/metrics.json, trajectory.nc and figures")
    return 0


def _validate(args: argparse.Namespace) -> int:
    from .runner import describe
    from .scenario_file import load_scenario

    sc = load_scenario(args.scenario)
    sc.realize()  # the draws must succeed too
    print(f"ok: {describe(sc)}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from .report import EXPERIMENTS, _stderr, reproduce

    experiments = list(EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    reproduce(args.out, experiments, model=args.model, progress=None if args.quiet else _stderr)
    if not args.quiet:
        _stderr(f"wrote {args.out}/metrics.json and {args.out}/report.md")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import load_sweep_file, run_sweep

    spec = load_sweep_file(
        args.scenario, count=args.count, seed=args.seed, chunk_size=args.chunk_size,
        encircle_tolerance=(args.tol_pe, args.tol_pp),
    )  # fmt: skip
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=spec.total, unit="game", desc="sweep", dynamic_ncols=True)

    def progress(done: int, total: int, elapsed: float) -> None:
        if bar is not None:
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
        )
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

    _, text = summarize(args.folder)
    print(text)
    print(f"(figures and summary.json in {args.folder}/summary)")
    return 0


def _kind(name: str) -> str:
    from .controllers import get_controller

    return get_controller(name, where="--controller").name


def _bench(args: argparse.Namespace) -> int:
    from .bench import format_bench, run_bench

    print(
        format_bench(
            run_bench(
                games=args.games,
                steps=args.steps,
                reference_steps=args.reference_steps,
                wide=args.wide_vectors,
                controller=_kind(args.controller),
            )
        )
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mesc`` command; returns the exit code."""
    parser = _build()
    args = parser.parse_args(argv)
    try:
        if args.command == "reproduce":
            return _reproduce(args)
        if args.command == "run":
            return _run(args)
        if args.command == "validate":
            return _validate(args)
        if args.command == "sweep":
            return _sweep(args)
        if args.command == "summarize":
            return _summarize(args)
        if args.command == "bench":
            return _bench(args)
    except MescError as exc:
        print(f"mesc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mesc: interrupted; nothing was written", file=sys.stderr)
        return 130
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
