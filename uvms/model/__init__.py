"""The model of a UVMS: description (URDF + robot.yaml), kinematic tree, kinematics, hydrodynamics,
actuators and the dynamics of eq. (1)-(2), on Pinocchio."""

from .robot import Current, Robot, Terms, load_robot

__all__ = ["Current", "Robot", "Terms", "load_robot"]
