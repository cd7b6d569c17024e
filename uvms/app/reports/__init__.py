"""What a run reports of each controller and cooperation scheme, apart from their laws.

A controller's core (uvms.control.controllers) is its control law and state, a scheme's its
references; what a run says about them (summary entries, health findings, the results figure,
the 3-D view's markers) lives here, one module per type, in a registry keyed by the same YAML
``type``. A type without a report gets the defaults: nothing beyond what every run reports.

A plugin reports by registering a class here too::

    from uvms.app.reports import SchemeReport, register_scheme_report

    @register_scheme_report("leader_follower")
    class LeaderFollowerReport(SchemeReport):
        def summary(self, scheme, log, after):
            ...
"""

from . import agsta, pid, transport, virtual_line, virtual_lines  # noqa: E402, F401, I001  (built-ins)
from .base import (
    ControllerReport,
    SchemeReport,
    controller_report,
    error_stats,
    register_controller_report,
    register_scheme_report,
    scheme_report,
)

__all__ = ["ControllerReport", "SchemeReport", "controller_report", "error_stats",
           "register_controller_report", "register_scheme_report", "scheme_report"]
