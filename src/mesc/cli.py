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
    val = sub.add_parser("validate", help="check a scenario file without running it")
    val.add_argument("scenario", help="scenario TOML file")
    return parser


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

    say = None if args.quiet else _stderr
    run_to_folder(args.scenario, args.out, seed=args.seed, animate=args.animate, progress=say)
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
