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
    """

    def __init__(self, game: int, robot: str, time: float) -> None:
        self.game = game
        self.robot = robot
        self.time = time
        super().__init__(
            f"numerical blow-up: {robot} of game {game} diverged at t = {time:.3f} s "
            "(state non-finite or above the divergence bounds); nothing was written"
        )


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
