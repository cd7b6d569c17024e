"""What a run reports of the N-robot operation point and its N - 1 virtual lines."""

from __future__ import annotations

import numpy as np

from ...control.cooperation.virtual_lines import edges
from .base import SchemeReport, error_stats, register_scheme_report


@register_scheme_report("operation_point_virtual_lines")
class VirtualLinesReport(SchemeReport):
    def summary(self, scheme, log, after) -> dict:
        return {f"{key}_error": error_stats(np.linalg.norm(log[key] - log[f"{key}_d"], axis=1)[after])
                for key in ["P"] + scheme.lines}

    def markers(self, scheme) -> dict:
        names = scheme.robots
        return {"points": [["P", "P_d"]],
                "lines": [{"key": key, "key_d": f"{key}_d", "between": [names[a], names[b]]}
                          for key, (a, b) in zip(scheme.lines, edges(len(names), scheme.graph), strict=True)]}

    def figure(self, scheme) -> dict:
        return {"title": f"Operation point P and virtual lines {', '.join(scheme.lines)} vs references",
                "pairs": [[key, f"{key}_d"] for key in ["P"] + scheme.lines]}
