"""Tasks of the task-priority kinematic controller (eq. 10-24), one module per type, and their
registry (:mod:`uvms.control.tasks.base`)."""

from . import base_attitude, base_position, end_effector, joint_posture  # noqa: F401  (register)
from .base import TASK_TYPES, CompiledTask, Task, build_task, register_task
from .end_effector import EndEffectorConfiguration

__all__ = ["TASK_TYPES", "CompiledTask", "EndEffectorConfiguration", "Task", "build_task", "register_task"]
