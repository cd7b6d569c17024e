"""uvms: simulation and control of cooperating underwater vehicle-manipulator systems.

Data flow, one subpackage per layer: :mod:`uvms.model` (description, kinematics, dynamics) ->
:mod:`uvms.control` (tasks, task priority, cooperation, controllers, allocation) ->
:mod:`uvms.sim` (the closed loop, integration, log) -> :mod:`uvms.app` (missions, results,
plots, 3-D view, command line). Conventions: NED world, FRD bodies, scalar-first standalone
quaternions, SI units.
"""

from . import compiled  # noqa: F401  (chooses numba's cache folder before anything compiles)
from .exceptions import ConfigError, UvmsError
from .model import Current, Robot, load_robot

__all__ = ["ConfigError", "Current", "Robot", "UvmsError", "load_robot"]
__version__ = "0.1.0"
