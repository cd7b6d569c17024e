"""A rigid payload that robots carry: one body, described like a vehicle link.

An object is a URDF + ``robot.yaml`` pair as for a robot (docs/vehicles.md), without actuators:
one rigid body (only fixed joints; its fixed child links are its grasp frames and any geometry),
its mass and inertia from the URDF, its displaced volume, centre of buoyancy, added mass and
damping from the YAML. It is a :class:`~uvms.model.robot.Robot` whose configuration is the
free-flyer's [p, quaternion] and whose velocity is nu = [v, omega] in its body frame, so its
dynamics (eq. 2 with n = 0: M_RB + M_A, C, D and g) is the robots' own code.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import RobotDescriptionError, UrdfError
from .description import RobotDescription, read_description
from .robot import Robot


class Payload(Robot):
    """A carried object (see the module doc)."""

    def __init__(self, desc: RobotDescription) -> None:
        super().__init__(desc)
        if self.nv != 6:
            raise UrdfError(desc.urdf_path, f"joint '{self.joint_names[0]}'", "an object is one rigid "
                            "body: its URDF may have fixed joints only")
        if not self.mass > 0.0:
            raise RobotDescriptionError(desc.yaml_path, "urdf", f"an object needs a mass > 0 (its URDF "
                                        f"<inertial> elements give {self.mass:g} kg)")

    def _check_actuation(self) -> None:
        """An object has no actuators: nothing to check."""

    def links(self) -> list[str]:
        """The URDF links of the object (its grasp frames among them)."""
        return [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]

    def frame(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """The placement (R, p) of a link's frame in the object's body frame.

        Raises:
            KeyError: no such link.
        """
        if not self.model.existFrame(link, pin.BODY):
            raise KeyError(link)
        f = self.model.frames[self.model.getFrameId(link, pin.BODY)]
        return f.placement.rotation.copy(), f.placement.translation.copy()


def load_payload(path: str | Path, water_density: float | None = None) -> Payload:
    """Load an object directory (or its robot.yaml), validated; ``water_density`` as for
    :func:`~uvms.model.robot.load_robot`."""
    return Payload(read_description(path, water_density, payload=True))
