"""What a run reports of the paper's operation point and virtual line (eq. 3-9, Fig. 1)."""

from __future__ import annotations

import numpy as np

from .base import SchemeReport, error_stats, register_scheme_report


@register_scheme_report("operation_point_virtual_line")
class VirtualLineReport(SchemeReport):
    def summary(self, scheme, log, after) -> dict:
        return {"P_error": error_stats(np.linalg.norm(log["P"] - log["P_d"], axis=1)[after]),
                "L_error": error_stats(np.linalg.norm(log["L"] - log["L_d"], axis=1)[after])}

    def markers(self, scheme) -> dict:
        return {"points": [["P", "P_d"]], "lines": [{"key": "L", "key_d": "L_d", "at": "P", "at_d": "P_d"}]}

    def figure(self, scheme) -> dict:
        return {"title": "Operation point P and virtual line L vs references (Fig. 1)",
                "pairs": [["P", "P_d"], ["L", "L_d"]]}
