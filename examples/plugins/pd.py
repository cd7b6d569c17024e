"""A controller plugin: a PD law on the tracking errors, in numpy.

tau_c = -K_p xi_tilde - K_d (zeta - zeta_d), per degree of freedom (xi_tilde of eq. 30 in the
base frame). Used by examples/plugin_controller.yaml; docs/extending.md walks through it.
"""

import numpy as np

from uvms.control.controllers import DynamicController, register_controller
from uvms.control.controllers.base import dof_vector


@register_controller("pd")
class Pd(DynamicController):
    def __init__(self, K_p: np.ndarray, K_d: np.ndarray) -> None:
        self.K_p, self.K_d = K_p, K_d
        self.power = np.zeros(1)  # logged: the power the controller puts in, tau_c . zeta [W]

    def control(self, sig, dt):
        sig.tau_c[:] = -self.K_p * sig.xi_err - self.K_d * (sig.v - sig.zeta_d)
        self.power[0] = sig.tau_c @ sig.v

    def signals(self):
        return {"power": self.power}  # logged as <robot>.power

    @classmethod
    def from_yaml(cls, sec, robot):
        return cls(dof_vector(sec, "K_p", robot), dof_vector(sec, "K_d", robot))
