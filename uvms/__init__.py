"""uvms: simulation and control of cooperating underwater vehicle-manipulator systems.

Data flow, one subpackage per layer: :mod:`uvms.model` (description, kinematics, dynamics) ->
:mod:`uvms.control` (tasks, task priority, cooperation, controllers, allocation) ->
:mod:`uvms.sim` (the closed loop, integration, log) -> :mod:`uvms.app` (missions, results,
plots, 3-D view, command line). Conventions: NED world, FRD bodies, scalar-first standalone
quaternions, SI units.
"""

from __future__ import annotations

from .exceptions import ConfigError, UvmsError

__all__ = ["ConfigError", "Current", "Robot", "UvmsError", "load_robot"]
__version__ = "0.1.0"

# Loaded on first use: importing the package (the ``uvms`` command does it first of all) stays
# light, so that the command can take charge of Ctrl-C before numba and Pinocchio load. Every
# module with compiled code imports uvms.compiled first, which chooses numba's cache folder.
_FROM_MODEL = ("Current", "Robot", "load_robot")


def __getattr__(name: str):
    if name in _FROM_MODEL:
        from . import model

        return getattr(model, name)
    raise AttributeError(f"module 'uvms' has no attribute '{name}'")
