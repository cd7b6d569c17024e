"""The cooperation-scheme interface and its registry.

A cooperation scheme couples the robots of a team through their end effectors: from the actual
end-effector positions of its robots and its own set-points (through a reference model) it gives
each robot's end-effector position reference p_d and velocity command v_d, the velocity with
the scheme's position feedback included (eq. 7-9 for the paper's scheme). The robots'
end-effector tasks take these as their position reference (they must have one).

As for tasks and controllers, a compiled scheme keeps its state in a struct (``self.state``,
built by :meth:`CooperationScheme.attach`) with :func:`references` and :func:`advance`
registered; a Python scheme implements :meth:`CooperationScheme.references` and
:meth:`CooperationScheme.step` in numpy. A new scheme is one module with a class decorated
``@register_cooperation("name")``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ...compiled import generic
from ...config import Section, closest, found, registered, registrar
from ...schema import Computed, Key, Schema
from ..references import (
    REFERENCE_MODEL,
    SET_POINT_TIME,
    Schedule,
    VectorReference,
    check_overlaps,
    read_reference_model,
    schedule_entries,
)

COOPERATION_TYPES: dict[str, type[CooperationScheme]] = {}

references = generic("references", 1)  # references(scheme): p_d, v_d of every robot of the scheme
advance = generic("advance", 2)  # advance(scheme, dt): one step of the scheme's reference model


register_cooperation = registrar(COOPERATION_TYPES, "cooperation")


class CooperationScheme(ABC):
    """A cooperation scheme over ``robots`` (names, in the scheme's order).

    Attributes:
        state: the compiled struct (after :meth:`attach`), or None for a Python scheme.
        schema: the keys of its YAML section (docs/missions.md); None: any key (a plugin's choice).
    """

    type_name: ClassVar[str] = "cooperation"
    schema: ClassVar[Schema | None] = None
    # a scheme that moves the mission's carried object: from_yaml(sec, tasks, carried) and
    # attach_object(grasps) before attach
    needs_object: ClassVar[bool] = False
    # the scheme gives the end-effector attitude reference too: targets (p_d, v_d, q_d, w_d)
    attitude: ClassVar[bool] = False
    state = None

    def __init__(self, robots: list[str]) -> None:
        self.robots = list(robots)

    @property
    def compiled(self) -> bool:
        return self.state is not None

    @abstractmethod
    def attach(self, ee_pos: list[np.ndarray], targets: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """Bind the scheme to its robots, in order: each one's end-effector position array
        (NED, updated by the loop) and the (p_d, v_d) arrays of its end-effector task, which
        :meth:`references` writes."""

    def references(self) -> None:
        """Write every robot's p_d and v_d for this instant (a compiled scheme runs its
        compiled form)."""
        if self.state is None:
            raise NotImplementedError(f"cooperation type '{self.type_name}': a scheme without a "
                                      "compiled state implements references()")
        references(self.state)

    def step(self, dt: float) -> None:
        """Advance the scheme's reference by dt [s], after the step's control (nothing, for a
        Python scheme that does not override it)."""
        if self.state is not None:
            advance(self.state, dt)

    def schedules(self) -> list[Schedule]:
        return []

    def signals(self) -> dict[str, np.ndarray]:
        """Mission-level arrays logged every logged step, by log key (1-D float arrays)."""
        return {}

    @classmethod
    def from_yaml(cls, sec: Section, tasks: dict) -> CooperationScheme:
        """Build from the mission's ``cooperation`` section; ``tasks`` maps every robot name to
        its cooperative task (:attr:`uvms.control.tasks.Task.cooperative`: the end-effector
        task), or None if it has none."""
        raise NotImplementedError(f"cooperation type '{cls.type_name}' cannot be built from YAML")


def scheme_keys(robots: str) -> tuple[Key, ...]:
    """``type``, ``robots`` and the ``reference_model`` every operation-point scheme has."""
    return (
        Key("type", "string", "The cooperation scheme (this table's)."),
        Key("robots", "list", f"{robots} Each has an end_effector_configuration task without a "
            "`position` of its own: the scheme gives its position reference (eq. 7-9).", items="string"),
        Key("reference_model", "mapping", "The reference model of the scheme's set-points "
            "(section 6.2).", schema=REFERENCE_MODEL),
    )


GAIN_P = Key("gain_P", "number or numbers", "Feedback gain on the operation point's error (eq. 9); >= 0.",
             "1/s", size="3")
KEPT = "required at t = 0; then the previous"


def schedule_key(scheme: str, meaning: str, line: Key) -> Key:
    """The ``schedule`` of an operation-point scheme: entries ``t``, ``P`` and ``line`` (the
    virtual lines' set-points), P and ``line`` required at t = 0 and then kept if missing."""
    entry = Schema(f"Set-point of {scheme}", (
        SET_POINT_TIME,
        Key("P", "numbers", "The operation point P_d in NED.", "m", Computed(KEPT), size="3"),
        line,
    ), "An entry of the scheme's `schedule`.")
    return Key("schedule", "list", meaning, schema=entry)


def read_rho_reference(sec: Section, read_lines, compose) -> VectorReference:
    """rho_d of an operation-point scheme from its ``reference_model`` and ``schedule``: each
    entry's ``P`` and lines (``read_lines(entry, previous)``, previous None at t = 0), kept from
    the previous entry when missing; ``compose(P, lines)`` gives the entry's rho."""
    model = read_reference_model(sec)
    times, values, P, lines = [], [], None, None
    for i, s in enumerate(schedule_entries(sec)):
        P = s.vector("P", 3) if i == 0 else s.vector("P", 3, list(P))
        lines = read_lines(s, lines)
        s.finish()
        times.append(s.number("t"))
        values.append(compose(P, lines))
    check_overlaps(sec, times, values, model)
    return VectorReference.build(times, values, model)


def check_robots(sec: Section, names: list, tasks: dict, minimum: int = 2) -> list[str]:
    """The scheme's ``robots``: distinct, defined, each with a cooperative task (the
    end-effector task) that has no position reference of its own. A plugin's scheme without a
    schema gets its ``robots`` unchecked by the getter: the names are checked here too."""
    for i, r in enumerate(names):
        if not isinstance(r, str):
            raise sec.fail(f"robots[{i}]", f"expected a robot name (a string), found {found(r)}")
    if len(names) < minimum or len(set(map(str, names))) != len(names):
        raise sec.fail("robots", f"expected at least {minimum} different robot names, found {names}")
    for r in names:
        if r not in tasks:
            raise sec.fail("robots", f"robot '{r}' is not defined under 'robots'{closest(str(r), tasks)}; "
                           f"defined: {sorted(tasks)}")
        if tasks[r] is None:
            raise sec.fail("robots", f"robot '{r}' has no end_effector_configuration task to receive "
                           "the cooperative references")
        if tasks[r].position_given:
            raise sec.fail("robots", f"robot '{r}': its end-effector task has a 'position' reference, but "
                           "a cooperating robot's position reference comes from the cooperation scheme")
    return [str(r) for r in names]


def build_cooperation(sec: Section, tasks: dict, carried=None) -> CooperationScheme:
    """The mission's scheme; ``carried``: its :class:`~uvms.sim.robot.ObjectSetup`, or None."""
    cls = registered(sec, COOPERATION_TYPES, "cooperation")
    scheme = cls.from_yaml(sec, tasks, carried) if cls.needs_object else cls.from_yaml(sec, tasks)
    sec.finish()
    return scheme
