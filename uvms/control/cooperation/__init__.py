"""Cooperation schemes (end effectors of a team -> each robot's end-effector references), one
module per type, and their registry (:mod:`uvms.control.cooperation.base`)."""

from . import virtual_line  # noqa: F401  (register the types)
from .base import COOPERATION_TYPES, CooperationScheme, build_cooperation, register_cooperation
from .virtual_line import OperationPointVirtualLine

__all__ = ["COOPERATION_TYPES", "CooperationScheme", "OperationPointVirtualLine", "build_cooperation",
           "register_cooperation"]
