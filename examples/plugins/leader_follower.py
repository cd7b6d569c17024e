"""A cooperation-scheme plugin: a follower keeps its end effector at an offset from the leader's.

The leader's end effector follows the scheme's ``target`` (a set-point, with feedback gain K);
the follower's reference is the leader's actual end-effector position plus ``offset``, with the
leader's velocity command fed forward. Used by examples/plugin_cooperation.yaml;
docs/extending.md walks through it.
"""

import numpy as np

from uvms.app.reports import SchemeReport, register_scheme_report
from uvms.control.cooperation import CooperationScheme, register_cooperation
from uvms.control.cooperation.base import check_robots


@register_cooperation("leader_follower")
class LeaderFollower(CooperationScheme):
    def __init__(self, robots, target, offset, gain) -> None:
        super().__init__(robots)
        self.target, self.offset, self.gain = target, offset, gain
        self.error = np.zeros(3)  # logged: the follower's offset error [m]

    def attach(self, ee_pos, targets):
        self.ee_pos, self.targets = ee_pos, targets

    def references(self):
        (p_l, p_f), ((pd_l, vd_l), (pd_f, vd_f)) = self.ee_pos, self.targets
        pd_l[:] = self.target
        vd_l[:] = self.gain * (self.target - p_l)  # the feedback is the scheme's (eq. 9 style)
        pd_f[:] = p_l + self.offset
        vd_f[:] = vd_l + self.gain * (pd_f - p_f)
        self.error[:] = pd_f - p_f

    def step(self, dt):
        pass  # a constant target: nothing to advance

    def signals(self):
        return {"follower_error": self.error}

    @classmethod
    def from_yaml(cls, sec, tasks):
        robots = check_robots(sec, sec.list("robots"), tasks)
        if len(robots) != 2:
            raise sec.fail("robots", f"expected [leader, follower], found {robots}")
        return cls(robots, sec.vector("target", 3), sec.vector("offset", 3),
                   sec.number("gain", min=0.0, strict_min=True))


@register_scheme_report("leader_follower")
class LeaderFollowerReport(SchemeReport):
    """What the run's summary adds for this scheme (optional: a scheme reports nothing without)."""

    def summary(self, scheme, log, after):
        e = np.linalg.norm(log["follower_error"][after], axis=1)
        return {"follower_error_max": float(e.max()) if e.size else None}
