"""Cooperation schemes (end effectors of a team -> each robot's end-effector references), one
module per type, and their registry (:mod:`uvms.control.cooperation.base`)."""

from . import transport, virtual_line, virtual_lines  # noqa: F401  (register the types)
from .base import COOPERATION_TYPES, CooperationScheme, build_cooperation, register_cooperation
from .transport import ObjectTransport
from .virtual_line import OperationPointVirtualLine
from .virtual_lines import OperationPointVirtualLines

__all__ = ["COOPERATION_TYPES", "CooperationScheme", "ObjectTransport", "OperationPointVirtualLine",
           "OperationPointVirtualLines", "build_cooperation", "register_cooperation"]
