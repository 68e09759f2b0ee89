"""Error hierarchy of mesc.

Every error raised on purpose by the library derives from :class:`MescError`, so a caller
(the CLI in particular) can catch one type and report a one-line message.
"""

from __future__ import annotations


class MescError(Exception):
    """Base class of every error raised by mesc on purpose."""


class ParameterError(MescError, ValueError):
    """A parameter is out of its valid range (names the field, the value, what is expected)."""


class ScenarioError(MescError, ValueError):
    """A scenario (file or object) is malformed or physically impossible."""


class SimulationDivergedError(MescError, RuntimeError):
    """The closed loop blew up: a state became non-finite or absurdly large.

    Attributes
    ----------
    game : int
        Index of the game in the batch.
    robot : str
        Name of the robot whose state diverged (``"pursuer 2"``, ``"evader 0"``).
    time : float
        Simulation time (s) of the first sample where the divergence was detected.
    source : str or None
        What gave the robot a non-finite command (``"controller kind 'x' (plug-in from
        module m)"``), when that was the cause; ``None`` for a blow-up of the state.
    """

    def __init__(self, game: int, robot: str, time: float, source: str | None = None) -> None:
        self.game = game
        self.robot = robot
        self.time = time
        self.source = source
        if source is None:
            text = (
                f"numerical blow-up: {robot} of game {game} diverged at t = {time:.3f} s "
                "(state non-finite or above the divergence bounds)"
            )
        else:
            text = (
                f"non-finite command: {source} gave {robot} of game {game} a non-finite "
                f"velocity command at t = {time:.3f} s"
            )
        super().__init__(text + "; nothing was written")


class OutputError(MescError):
    """An output path cannot be written or may not be replaced (names the path and why)."""


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by the CLI's SIGTERM handler (a ``KeyboardInterrupt``,
    so every clean-up that handles Ctrl-C handles it too).

    Attributes
    ----------
    signum : int
        The signal received.
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signum)
