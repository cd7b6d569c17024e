"""A task plugin: hold the end effector at a given depth (one row), in numpy.

x = z_e (the end effector's NED z), J = the z row of the end-effector Jacobian, x_tilde = z_d - z.
Used by examples/plugin_task.yaml; docs/extending.md walks through it.
"""

import numpy as np

from uvms.control.tasks import Task, register_task
from uvms.schema import Computed, Key, Schema


@register_task("ee_depth")
class EndEffectorDepth(Task):
    # optional: the keys of the YAML entry; then from_yaml may read only these, as declared
    schema = Schema("Task ee_depth", (
        Key("type", "string", "ee_depth"),
        Key("name", "string", "Unique within the robot's stack.", "", "ee_depth"),
        Key("gain", "number", "K of eq. (13); > 0.", "1/s"),
        Key("depth", "number", "The end effector's depth (NED z).", "m", Computed("hold the initial depth")),
    ))

    def __init__(self, name: str, gain: float, depth: float) -> None:
        super().__init__(name, 1, np.array([gain]))
        self.depth = depth

    def jacobian(self, kin):
        return kin.ee_J[2:3]  # d z_e / d zeta: the third row, world axes

    def error(self, kin):
        return np.array([self.depth - kin.ee_pos[2]])

    @classmethod
    def from_yaml(cls, sec, robot, kin):
        # sec is the task's YAML entry; every key it holds must be read (typos are refused)
        depth = sec.number("depth") if "depth" in sec else float(kin.ee_pos[2])  # default: hold it
        return cls(sec.string("name", "ee_depth"), sec.number("gain", min=0.0, strict_min=True), depth)
