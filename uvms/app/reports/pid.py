"""What a run reports of the PID controller: how long its integrator was held (anti-windup)."""

from __future__ import annotations

import numpy as np

from ..health import finding
from .base import ControllerReport, register_controller_report

INTEGRATOR_HELD = 0.5  # health: the largest share of samples with the integrator held


@register_controller_report("pid")
class PidReport(ControllerReport):
    def summary(self, controller, log, name, after) -> dict:
        frozen, s = log[f"{name}.frozen"][after], controller.state
        return {"integrator_frozen_fraction": frozen.mean(axis=0).tolist() if frozen.size else None,
                "gains": {"K_p": s.K_p.tolist(), "K_i": s.K_i.tolist(), "K_d": s.K_d.tolist()}}

    def health(self, controller, log, name, after, dof_names) -> list[dict]:
        """The integrator held in at most :data:`INTEGRATOR_HELD` of the samples after the
        transient: held longer, the loop runs saturated and the integral action is gone."""
        frozen = log[f"{name}.frozen"][after]
        if not len(frozen):
            return []
        share = frozen.mean(axis=0)
        held = [dof_names[j] for j in np.flatnonzero(share > INTEGRATOR_HELD)]
        return [finding("integrator_held", not held, f"integrator held in up to "
                        f"{100 * float(share.max()):.3g} % of the samples after the transient"
                        + (f" ({', '.join(held)})" if held else ""),
                        float(share.max()), INTEGRATOR_HELD)]

    def figure(self, controller) -> dict:
        return {"signal": "xi_err", "label": "configuration error xi_tilde (eq. 30)",
                "units": ["m, -", "rad"]}
