"""What a run reports of AGSTA (eq. 26-34): sigma inside alpha_m, the adaptive gains k1."""

from __future__ import annotations

import numpy as np

from ..health import finding
from .base import ControllerReport, register_controller_report

SIGMA_INSIDE = 0.9  # share of the samples after the transient with every |sigma_i| <= alpha_m
K1_GROWTH = 0.01  # relative growth of k1 over the last tenth of the run that counts as "still growing"


@register_controller_report("agsta")
class AgstaReport(ControllerReport):
    def summary(self, controller, log, name, after) -> dict:
        sigma = np.abs(log[f"{name}.sigma"][after])
        inside = sigma <= controller.gains.alpha_m
        t = log["t"]
        return {
            "sigma_inside_alpha_fraction": {
                "all": float(np.mean(np.all(inside, axis=1))) if inside.size else None,
                "base": float(np.mean(np.all(inside[:, :6], axis=1))) if inside.size else None,
                "joints": float(np.mean(np.all(inside[:, 6:], axis=1))) if inside.size else None,
                "per_dof": inside.mean(axis=0).tolist() if inside.size else None,
            },
            "k1_final": log[f"{name}.k1"][-1].tolist() if t.size else None,
            "alpha_m": controller.gains.alpha_m.tolist(),
        }

    def health(self, controller, log, name, after, dof_names) -> list[dict]:
        """sigma inside alpha_m (eq. 34) in at least :data:`SIGMA_INSIDE` of the samples after
        the transient; k1 (eq. 34a) grown by at most :data:`K1_GROWTH` over the last tenth of
        the run (an adaptive gain still growing has not found its level)."""
        sigma, k1, t = log[f"{name}.sigma"][after], log[f"{name}.k1"], log["t"]
        out = []
        if len(sigma):
            inside = float(np.mean(np.all(np.abs(sigma) <= controller.gains.alpha_m, axis=1)))
            out.append(finding("sigma_inside_alpha", inside >= SIGMA_INSIDE,
                               f"sliding surfaces all inside alpha_m in {100 * inside:.3g} % of the samples "
                               f"after the transient (expected >= {100 * SIGMA_INSIDE:g} %)",
                               inside, SIGMA_INSIDE))
        if len(t) > 10:
            i = np.searchsorted(t, t[0] + 0.9 * (t[-1] - t[0]))
            growth = (k1[-1] - k1[i]) / np.maximum(k1[i], 1e-300)
            grow = [dof_names[j] for j in np.flatnonzero(growth > K1_GROWTH)]
            out.append(finding("k1_settled", not grow, f"adaptive gain k1 grew by up to "
                               f"{100 * float(growth.max()):.3g} % over the last tenth of the run"
                               + (f" ({', '.join(grow)})" if grow else ""), float(growth.max()), K1_GROWTH))
        return out

    def figure(self, controller) -> dict:
        return {"signal": "sigma", "adaptive": "k1", "label": "sliding surface sigma (eq. 31)",
                "units": ["m/s, rad/s", "rad/s"], "bands": controller.gains.alpha_m.tolist(),
                "band_label": "alpha_m"}
