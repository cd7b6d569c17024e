"""What a run reports of the closed-chain object transport: the object's pose errors, the
constraint's drift and the internal force."""

from __future__ import annotations

import numpy as np

from .base import SchemeReport, error_stats, register_scheme_report


@register_scheme_report("object_transport")
class TransportReport(SchemeReport):
    def summary(self, scheme, log, after) -> dict:
        pos = np.linalg.norm(log["object.pos"] - log["object.pos_d"], axis=1)[after]
        dots = np.abs(np.sum(log["object.quat"] * log["object.quat_d"], axis=1))
        att = np.rad2deg(2.0 * np.arccos(np.clip(dots, -1.0, 1.0)))[after]
        out = {"object_position_error": error_stats(pos), "object_attitude_error_deg": error_stats(att),
               "constraint_error_max": float(np.nanmax(log["constraint_error"])),
               "constraint_angle_max": float(np.nanmax(log["constraint_angle"]))}
        f = log["internal_force"][after]
        if f.size:
            out["internal_force"] = {"min": float(f.min()), "max": float(f.max()),
                                     "mean": float(f.mean())}
        return out

    def markers(self, scheme) -> dict:
        return {"points": [["object.pos", "object.pos_d"]], "lines": []}

    def figure(self, scheme) -> dict:
        return {"title": "Object position vs reference", "pairs": [["object.pos", "object.pos_d"]]}
