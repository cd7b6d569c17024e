"""Joint-limit avoidance as the weight of the weighted pseudoinverse (eq. 25, Sarkar et al. 1999).

Sarkar, Yuh and Podder (1999) take the weighted least-norm weight of Chan and Dubey (1995):

    H(theta) = sum_i (theta_max,i - theta_min,i)^2 / (4 (theta_max,i - theta_i)(theta_i - theta_min,i)),
    dH/dtheta_i = (theta_max - theta_min)^2 (2 theta_i - theta_max - theta_min)
                  / (4 (theta_max - theta_i)^2 (theta_i - theta_min)^2),
    w_i = 1 + |dH/dtheta_i|   if |dH/dtheta_i| is growing (moving towards a limit),
    w_i = 1                   otherwise,

so that W = diag(w_base, w_1 .. w_n) and J_W^+ = W^-1 J^T (J W^-1 J^T)^-1 moves joints near a
limit less. H is infinite at a limit; uvms clamps theta to within ``margin`` of each limit so the
weight stays finite. ``rule: smooth`` drops the direction test (w_i = 1 + |dH/dtheta_i| always),
which keeps zeta_d continuous when a joint reverses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import njit, struct
from ..config import Section
from ..model.robot import Robot
from ..schema import Key, Schema

RULES = {"none": 0, "sarkar": 1, "smooth": 2}

SCHEMA = Schema("Weight", (
    Key("type", "string", "`joint_limits`: W(theta) of Sarkar et al. (1999) in the weighted pseudoinverse "
        "(eq. 25); `none`: W = I.", choices=("joint_limits", "none")),
    Key("rule", "string", "`sarkar`: w_i = 1 + |dH/dtheta_i| while moving towards a limit, else 1; "
        "`smooth`: always 1 + |dH/dtheta_i| (zeta_d continuous when a joint reverses).", "", "sarkar",
        choices=("sarkar", "smooth")),
    Key("base_weight", "number or numbers", "The weights of the six base degrees of freedom (larger: the "
        "base moves less); > 0.", "", 1.0, size="6"),
    Key("margin", "number", "theta is clamped this far inside each limit, so that W stays finite; > 0.",
        "rad", 1e-3),
), "The robot's `weight`: W of the weighted pseudoinverse J_W^+ = W^-1 J^T (J W^-1 J^T)^-1 (eq. 25).")


@struct
@dataclass(frozen=True)
class JointLimitWeight:
    """W(theta) of eq. (25): its rule (0 none: W = I; 1 sarkar; 2 smooth), the joint limits
    [rad or m], the margin [rad or m], the base weights (6) and the state of the direction test
    (``prev``, the last |dH/dtheta|; -1 before the first step)."""

    rule: int
    lower: np.ndarray
    upper: np.ndarray
    margin: float
    base_weight: np.ndarray
    prev: np.ndarray

    @classmethod
    def none(cls, robot: Robot) -> JointLimitWeight:
        return cls(0, robot.joint_lower.copy(), robot.joint_upper.copy(), 1e-3, np.ones(6),
                   np.full(robot.n_joints, -1.0))

    @property
    def rule_name(self) -> str:
        return next(k for k, v in RULES.items() if v == self.rule)

    def weights(self, theta: np.ndarray) -> np.ndarray:
        """Diagonal of W (6 + n) at the joint values theta; advances the direction test."""
        out = np.empty(6 + self.lower.size)
        joint_limit_weights(self.ref, np.asarray(theta, dtype=float), out)
        return out

    def reset(self) -> None:
        self.prev[:] = -1.0

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot) -> JointLimitWeight:
        """``{type: joint_limits, rule: sarkar | smooth, base_weight, margin}`` or ``{type: none}``."""
        kind = sec.string("type", choices=("joint_limits", "none"))
        if kind == "none":
            extra = [k for k in sec.keys() if k != "type"]
            if extra:
                raise sec.fail(str(extra[0]), "'type: none' (W = I) takes no other key")
            sec.finish()
            return cls.none(robot)
        rule = sec.string("rule", "sarkar", choices=("sarkar", "smooth"))
        base = sec.vector("base_weight", 6, 1.0, broadcast=True)
        if np.any(base <= 0):
            raise sec.fail("base_weight", "expected positive weights")
        margin = sec.number("margin", 1e-3, min=0.0, strict_min=True)
        sec.finish()
        return cls(RULES[rule], robot.joint_lower.copy(), robot.joint_upper.copy(), margin, base,
                   np.full(robot.n_joints, -1.0))


@njit(cache=True, fastmath=False)
def joint_limit_weights(w, theta, out):  # pragma: no cover - compiled
    """The diagonal of W(theta) into ``out`` (6 + n); updates ``w.prev`` (rule sarkar).
    Oracle: ``oracles.JointLimitWeights`` (tests/test_control_priority.py)."""
    nb = w.base_weight.shape[0]
    for i in range(nb):
        out[i] = 1.0 if w.rule == 0 else w.base_weight[i]
    for j in range(theta.shape[0]):
        if w.rule == 0:
            out[nb + j] = 1.0
            continue
        lo, hi, margin = w.lower[j], w.upper[j], w.margin
        th = min(max(theta[j], lo + margin), hi - margin)
        rng = hi - lo
        g = abs(rng * rng * (2 * th - hi - lo) / (4 * (hi - th) ** 2 * (th - lo) ** 2))
        wj = 1.0 + g
        if w.rule == 1:
            if w.prev[j] >= 0.0 and g < w.prev[j]:
                wj = 1.0
            w.prev[j] = g
        out[nb + j] = wj
