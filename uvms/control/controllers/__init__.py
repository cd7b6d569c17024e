"""Dynamic controllers (tracking errors -> generalized forces), one module per type, and their
registry (:mod:`uvms.control.controllers.base`)."""

from . import agsta, pid  # noqa: F401  (register the types)
from .agsta import Agsta, AgstaGains
from .base import CONTROLLER_TYPES, ControlSignals, DynamicController, build_controller, register_controller
from .pid import Pid

__all__ = ["CONTROLLER_TYPES", "Agsta", "AgstaGains", "ControlSignals", "DynamicController", "Pid",
           "build_controller", "register_controller"]
