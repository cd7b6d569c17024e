"""The report interfaces and their registries (keyed by the controller's or scheme's ``type``)."""

from __future__ import annotations

import numpy as np

from ...config import registrar

CONTROLLER_REPORTS: dict[str, type[ControllerReport]] = {}
SCHEME_REPORTS: dict[str, type[SchemeReport]] = {}


class ControllerReport:
    """What a run reports of a controller type; every hook is optional."""

    def summary(self, controller, log: dict[str, np.ndarray], name: str, after: np.ndarray) -> dict:
        """Entries merged into robot ``name``'s summary (``after``: the samples after the
        transient)."""
        return {}

    def health(self, controller, log: dict[str, np.ndarray], name: str, after: np.ndarray,
               dof_names: list[str]) -> list[dict]:
        """Checks of the health verdict that only this controller knows, each made with
        :func:`uvms.app.health.finding`."""
        return []

    def figure(self, controller) -> dict | None:
        """What the controller's results figure shows (stored in summary.json, so that ``uvms
        plot`` can redraw it): ``signal`` (a log key suffix of the robot, one value per degree
        of freedom: one of the controller's ``signals()`` or the robot's own, such as
        ``xi_err``), ``label``, ``units`` (base, joints) and optionally ``bands`` (per DOF,
        drawn as +-band in the zoom after the transient) with ``band_label``, and ``adaptive``
        (a signal of adaptive gains, drawn on a log scale)."""
        return None


class SchemeReport:
    """What a run reports of a cooperation-scheme type; every hook is optional."""

    def summary(self, scheme, log: dict[str, np.ndarray], after: np.ndarray) -> dict:
        """Entries merged into the run's summary (``after``: the samples after the transient)."""
        return {}

    def markers(self, scheme) -> dict:
        """What the 3-D view draws (stored in summary.json): ``points``, pairs [actual, desired]
        of logged 3-vectors drawn as spheres; ``lines``, each ``{"key", "key_d"}`` of a logged
        vector and its reference drawn as a cylinder, centred at the midpoint of the end
        effectors of the robots ``between`` (actual and desired), or at the logged points
        ``at``/``at_d``."""
        return {"points": [], "lines": []}

    def figure(self, scheme) -> dict | None:
        """What the scheme's results figure shows: ``title`` and ``pairs``, a list of [actual
        key, desired key] of 3-vector signals."""
        return None


register_controller_report = registrar(CONTROLLER_REPORTS, "controller report")
register_scheme_report = registrar(SCHEME_REPORTS, "scheme report")


def controller_report(controller) -> ControllerReport:
    """The report of ``controller``'s type (the defaults when it has none)."""
    return CONTROLLER_REPORTS.get(controller.type_name, ControllerReport)()


def scheme_report(scheme) -> SchemeReport:
    """The report of ``scheme``'s type (the defaults when it has none)."""
    return SCHEME_REPORTS.get(scheme.type_name, SchemeReport)()


def error_stats(x: np.ndarray) -> dict:
    """``max`` and ``rms`` of the error norms ``x`` (None for no sample)."""
    return {"max": float(x.max()), "rms": float(np.sqrt(np.mean(x**2)))} if x.size else \
        {"max": None, "rms": None}
