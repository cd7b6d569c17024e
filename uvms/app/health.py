"""The health verdict of a run: what a control engineer would flag, in the terminal and in
``summary.json`` (``health``).

Per robot, after the mission's transient (``simulation.transient``): the end-effector position
and attitude errors, the share of samples with a saturated actuator (against the limits of each
instant, faults included), the conditioning of the allocation (B(theta) scaled by the actuator
limits, as the allocation solves it), the gain checks of docs/control.md on the gains the
controller reached, and what the controller itself checks
(its report's ``health``, :mod:`uvms.app.reports`: AGSTA's sliding surfaces
inside alpha_m and whether its adaptive gains still grow). The verdict is ``failed`` for a run
that did not complete, ``warnings`` if any check fails, else ``healthy``; ``uvms run --strict``
exits with status 1 on warnings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Section
from ..schema import Key, Schema

HEALTH = Schema("Health", (
    Key("ee_position_error", "number", "Warn when a robot's end-effector position error exceeds this after "
        "the transient; > 0.", "m", 0.05),
    Key("ee_orientation_error", "number", "Warn when its end-effector attitude error exceeds this after the "
        "transient; > 0.", "rad", 0.0872664626),
    Key("saturated_fraction", "number", "Warn when more than this share of the samples after the transient "
        "has an actuator saturated; in [0, 1].", "", 0.05),
    Key("allocation_condition", "number", "Warn when the condition number of B(theta) diag(limits) "
        "exceeds this at a logged sample (an allocation close to losing a direction); > 1.", "", 1000.0),
), "The mission's `health`: the limits of the health verdict every run ends with (in the "
   "terminal and summary.json; `uvms run --strict` exits 1 on a warning).")

# samples of the run at which B(theta) is evaluated for its conditioning
CONDITION_SAMPLES = 50


@dataclass(frozen=True)
class HealthLimits:
    ee_position_error: float = 0.05
    ee_orientation_error: float = 0.0872664626
    saturated_fraction: float = 0.05
    allocation_condition: float = 1000.0

    @classmethod
    def from_yaml(cls, top: Section) -> HealthLimits:
        if "health" not in top:
            return cls()
        s = top.section("health")
        out = cls(s.number("ee_position_error", 0.05, min=0.0, strict_min=True),
                  s.number("ee_orientation_error", 0.0872664626, min=0.0, strict_min=True),
                  s.number("saturated_fraction", 0.05, min=0.0, max=1.0),
                  s.number("allocation_condition", 1000.0, min=1.0, strict_min=True))
        s.finish()
        return out


def finding(check: str, ok: bool, message: str, value=None, limit=None) -> dict:
    """One check of the verdict (what :meth:`DynamicController.health` returns too)."""
    return {"check": check, "ok": bool(ok), "value": None if value is None else float(value),
            "limit": None if limit is None else float(limit), "message": message}


def sample_indices(n: int, samples: int) -> np.ndarray:
    """At most ``samples`` indices of ``n`` logged samples, evenly spread, first and last included."""
    return np.unique(np.linspace(0, n - 1, min(samples, n)).astype(int))


def worst_condition(matrices: np.ndarray) -> tuple[float, int]:
    """The largest 2-norm condition number of a stack of matrices (k x m x n; inf for a singular
    one), and the position in the stack of the first matrix that has it."""
    s = np.linalg.svd(matrices, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(s[:, -1] > 0, s[:, 0] / s[:, -1], np.inf)
    at = int(np.argmax(c))
    return max(float(c[at]), 1.0), at


def _condition(sr, t: np.ndarray, q: np.ndarray) -> float:
    """The largest condition number of B(theta) diag(limits) at some of the logged samples, with
    the limits of that instant (a dead actuator is a lost column)."""
    idx = sample_indices(len(q), CONDITION_SAMPLES)
    return worst_condition(sr.robot.thrust_matrices(q[idx]) * sr.limits_at(t[idx])[:, None, :])[0]


def robot_findings(log: dict, sr, summary: dict, after: np.ndarray, limits: HealthLimits,
                   transient: float) -> list[dict]:
    name, out = sr.name, []
    when = f"after the {transient:g}-s transient"
    e = summary.get("ee_position_error", {}).get("max")
    if e is not None:
        out.append(finding("ee_position_error", e <= limits.ee_position_error,
                           f"end-effector position error up to {1e3 * e:.3g} mm {when} (limit "
                           f"{1e3 * limits.ee_position_error:.3g} mm)", e, limits.ee_position_error))
    a = summary.get("ee_orientation_error_deg", {}).get("max")
    if a is not None:
        lim = np.rad2deg(limits.ee_orientation_error)
        out.append(finding("ee_orientation_error", a <= lim, f"end-effector attitude error up to {a:.3g} deg "
                           f"{when} (limit {lim:.3g} deg)", a, lim))
    t = log["t"]
    if after.any():
        sat = np.any(np.abs(log[f"{name}.u_cmd"][after]) > sr.limits_at(t[after]) + 1e-9, axis=1).mean()
        out.append(finding("saturated_fraction", sat <= limits.saturated_fraction,
                           f"{100 * sat:.3g} % of the samples {when} with an actuator saturated (limit "
                           f"{100 * limits.saturated_fraction:.3g} %)", sat, limits.saturated_fraction))
    q = log[f"{name}.q"]
    if len(q):
        c = _condition(sr, t, q)
        lost = "" if np.isfinite(c) else " (singular: a direction without actuation)"
        out.append(finding("allocation_condition", c <= limits.allocation_condition,
                           f"B(theta) diag(limits) has a condition number up to {c:.3g}{lost} (limit "
                           f"{limits.allocation_condition:.3g})", c if np.isfinite(c) else None,
                           limits.allocation_condition))
    for w in summary.get("gain_warnings", []):
        out.append(finding("gains", False, w))
    from .reports import controller_report  # its modules make findings with this module's finding

    out += controller_report(sr.controller).health(sr.controller, log, name, after,
                                                   list(sr.robot.dof_names))
    return out


def assess(status: str, message: str, robots: dict, findings: dict[str, list[dict]]) -> dict:
    """The ``health`` entry of summary.json: verdict, and per robot its checks."""
    warnings = [f"robot '{n}': {f['message']}" for n, fs in findings.items() for f in fs if not f["ok"]]
    if status != "completed":
        verdict = "failed"
        warnings.insert(0, f"the run {status}: {message}")
    else:
        verdict = "warnings" if warnings else "healthy"
    return {"verdict": verdict, "warnings": warnings, "checks": findings}


def health_lines(health: dict) -> list[str]:
    """The verdict as the terminal shows it: one line, then one per warning."""
    n = sum(len(fs) for fs in health["checks"].values())
    head = {"healthy": f"health: healthy ({n} checks passed)",
            "warnings": f"health: {len(health['warnings'])} warning(s) of {n} checks",
            "failed": "health: failed"}[health["verdict"]]
    return [head] + [f"  {w}" for w in health["warnings"]]
