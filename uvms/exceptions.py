"""The specific errors uvms raises.

Every error a user can cause through a file carries the file, the key and what was expected, and
renders as one line; the CLI prints that line and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path


class UvmsError(Exception):
    """Base class of every error uvms raises on purpose."""


class ConfigError(UvmsError, ValueError):
    """A value in a URDF, robot.yaml or mission file is missing, malformed or out of range.

    Args:
        file: The file the value came from.
        key: Dotted path of the offending key inside the file (empty for the whole file).
        expected: What was expected, and if useful what was found.
    """

    def __init__(self, file: str | Path | None, key: str, expected: str) -> None:
        self.file = str(file) if file is not None else "<input>"
        self.key = key
        self.expected = expected
        where = f"{self.file}: {key}" if key else self.file
        super().__init__(f"{where}: {expected}")


class UrdfError(ConfigError):
    """The URDF is missing, malformed, or lacks a link, joint or frame the YAML names."""


class RobotDescriptionError(ConfigError):
    """robot.yaml is invalid (unknown key, bad matrix, negative physical quantity, ...)."""


class ThrusterLayoutError(RobotDescriptionError):
    """The thruster layout cannot control every degree of freedom."""


class MissionError(ConfigError):
    """A mission file is invalid (unknown task, gain of wrong length, unsorted schedule, ...)."""


class CampaignError(ConfigError):
    """A campaign file is invalid (unknown dotted key, unknown distribution, empty grid, ...)."""


class StateError(UvmsError, ValueError):
    """A state handed to a public function is invalid (e.g. a zero quaternion)."""


class OutputExistsError(UvmsError):
    """An output file or folder exists and ``--force`` was not given."""


class ResultsWriteError(UvmsError):
    """A results file could not be written (a full disk, a file-size limit, a removed folder):
    which, why, and what was written before it."""


class SimulationDiverged(UvmsError):
    """The simulation produced NaN, Inf or speeds far beyond physical bounds.

    Args:
        time: Simulated time of the failure [s].
        robot: Name of the robot whose state diverged.
        quantity: What diverged, e.g. ``"v (generalized velocity)"``.
    """

    def __init__(self, time: float, robot: str, quantity: str) -> None:
        self.time = time
        self.robot = robot
        self.quantity = quantity
        super().__init__(f"simulation diverged at t = {time:.3f} s: robot '{robot}', {quantity}")


class Terminated(BaseException):
    """SIGTERM arrived during a run (``kill``, a batch system's time limit): the run stops like
    on Ctrl-C, and its partial results are written with the status ``terminated``. A
    BaseException, like KeyboardInterrupt, so that no ``except Exception`` swallows it."""
