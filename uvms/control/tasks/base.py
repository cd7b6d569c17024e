"""The task interface and its registry (CartesI/O-style: a YAML entry names a ``type``).

A task (eq. 10-13) is a small class: its Jacobian J (dim x nv) mapping zeta to the task velocity,
its error x_tilde = x_d - x and its commanded task velocity c = x_d_dot + K x_tilde (the bracket
of eq. 13/25), with a reference that follows set-points through a reference model
(:mod:`uvms.control.references`).

Two kinds:

* a **compiled** task (the built-in ones) holds its parameters and reference in a struct
  (``self.state``, see :mod:`uvms.compiled`) and registers three compiled functions for it:
  :func:`fill` (J and c), :func:`task_error` and :func:`advance` (its reference models' step).
  The loop calls them for every task of a stack in one compiled call; :meth:`Task.jacobian` and
  the other Python methods call the same functions.
* a **Python** task (a plugin) implements :meth:`Task.jacobian` and :meth:`Task.error` (and
  optionally :meth:`Task.feedforward` and :meth:`Task.step`) in numpy; a robot with one runs
  the loop stage by stage from Python (slower; see docs/extending.md).

A new task type is one module with a class decorated ``@register_task("name")``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ...compiled import generic, njit
from ...config import Section, registered, registrar
from ...model.kinematics import Kinematics
from ...model.robot import Robot
from ...schema import Key, Schema
from ..references import Schedule, vector_reference_step

TASK_TYPES: dict[str, type[Task]] = {}

# Compiled functions of a task's state (registered per state struct, dispatched by numba):
fill = generic("fill", 4)  # fill(task, kin, J, c): this task's rows of J (dim x nv) and c (dim)
task_error = generic("task_error", 3)  # task_error(task, kin, e): x_tilde (dim)
advance = generic("advance", 2)  # advance(task, dt): one step of the task's reference models


register_task = registrar(TASK_TYPES, "task")


def task_keys(name: str, dim: str) -> tuple[Key, ...]:
    """The keys every task entry has: ``type``, ``name`` (default ``name``) and ``gain`` (K of
    eq. 13, ``dim`` numbers)."""
    return (
        Key("type", "string", "The task type (this table's)."),
        Key("name", "string", "Unique within the robot's stack; names the task's log keys.", "", name),
        Key("gain", "number or numbers", "K of eq. (13): one number for all rows, or one per row; > 0.",
            "1/s", size=dim),
    )


class Task(ABC):
    """A task of the task-priority kinematic controller.

    Attributes:
        name: unique within a robot's stack (a YAML ``name``, default the type's).
        dim: number of rows.
        gain: K, one positive number per row [1/s].
        state: the compiled struct of a built-in task, or None for a Python task.
        schema: the keys of its YAML entry (docs/missions.md); None: any key (a plugin's choice).
    """

    type_name: ClassVar[str] = "task"
    schema: ClassVar[Schema | None] = None
    state = None
    cooperative: ClassVar[bool] = False  # a cooperation scheme can give its position reference
    position_given = False  # it has a position reference of its own (which a scheme would override)

    def __init__(self, name: str, dim: int, gain: np.ndarray) -> None:
        self.name = name
        self.dim = int(dim)
        self.gain = np.asarray(gain, dtype=float)

    @property
    def compiled(self) -> bool:
        return self.state is not None

    # -- what a Python task implements ------------------------------------------------------------
    @abstractmethod
    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """J (dim x nv), mapping zeta to the task velocity, at the kinematics ``kin``."""

    @abstractmethod
    def error(self, kin: Kinematics) -> np.ndarray:
        """x_tilde = x_d - x (or its attitude equivalent), dim."""

    def value(self, kin: Kinematics) -> np.ndarray | None:
        """x = f(xi) (eq. 10), dim; None if the task does not say (a Python task may)."""
        return None

    def feedforward(self, kin: Kinematics) -> np.ndarray:
        """x_d_dot, the reference's rate (default zero)."""
        return np.zeros(self.dim)

    def command(self, kin: Kinematics) -> np.ndarray:
        """c = x_d_dot + K x_tilde."""
        return self.feedforward(kin) + self.gain * self.error(kin)

    def step(self, dt: float) -> None:  # noqa: B027  (a task without a reference model has no step)
        """Advance the reference by dt [s] (after the step's control)."""

    # -- what every task has ----------------------------------------------------------------------
    def fill_rows(self, kin: Kinematics, J: np.ndarray, c: np.ndarray) -> None:
        """Write J and c into this task's rows (the Python path of the loop)."""
        J[:] = self.jacobian(kin)
        c[:] = self.command(kin)

    def attach_cooperation(self) -> tuple[np.ndarray, np.ndarray]:
        """For a ``cooperative`` task: let a cooperation scheme provide the position reference;
        returns the (p_d, v_d) arrays the scheme writes, NED [m, m/s], v_d with the scheme's
        position feedback included (eq. 9)."""
        raise NotImplementedError(f"task type '{self.type_name}' takes no cooperation references")

    def schedules(self) -> list[Schedule]:
        """The set-point schedules the loop updates."""
        return []

    def signals(self) -> dict[str, np.ndarray]:
        """Arrays logged every logged step, by log key suffix (1-D float arrays, read in place)."""
        return {}

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot, kin: Kinematics) -> Task:
        """Build from a YAML task entry; ``kin`` is the robot's kinematics at the initial state
        (for references that hold an initial value)."""
        raise NotImplementedError(f"task type '{cls.type_name}' cannot be built from YAML")


class CompiledTask(Task):
    """A task whose state struct has :func:`fill`, :func:`task_error` and :func:`advance`
    registered: its Python methods call those compiled functions. The state's array ``x``
    holds the task value, written by both (so that it is logged at no extra pass)."""

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        J, c = np.zeros((self.dim, kin.v.size)), np.zeros(self.dim)
        fill(self.state, kin, J, c)
        return J

    def value(self, kin: Kinematics) -> np.ndarray:
        """x of eq. (10) at ``kin`` (the compiled functions write it into ``state.x``)."""
        e = np.zeros(self.dim)
        task_error(self.state, kin, e)
        return self.state.x.copy()

    def error(self, kin: Kinematics) -> np.ndarray:
        e = np.zeros(self.dim)
        task_error(self.state, kin, e)
        return e

    def command(self, kin: Kinematics) -> np.ndarray:
        J, c = np.zeros((self.dim, kin.v.size)), np.zeros(self.dim)
        fill(self.state, kin, J, c)
        return c

    def fill_rows(self, kin: Kinematics, J: np.ndarray, c: np.ndarray) -> None:
        fill(self.state, kin, J, c)

    def step(self, dt: float) -> None:
        advance(self.state, dt)


class ReferenceTask(CompiledTask):
    """A compiled task whose state has one vector ``reference``
    (:class:`~uvms.control.references.VectorReference`): its schedule, its log and its step
    (register :func:`advance_reference` as the state's :func:`advance`)."""

    def schedules(self) -> list[Schedule]:
        return [self.state.reference.schedule]

    def signals(self) -> dict[str, np.ndarray]:
        return {f"{self.name}.x": self.state.x, f"{self.name}.x_d": self.state.reference.out}


@njit(cache=True, fastmath=False)
def advance_reference(t, dt):  # pragma: no cover - compiled
    """:func:`advance` of a state with one vector ``reference``."""
    vector_reference_step(t.reference, dt)


def read_axes(sec: Section, names: tuple[str, ...], default: list[str] | None = None) -> list[int]:
    """``axes``: distinct names among ``names`` (all of them by default, if ``default``), as indices."""
    axes = sec.list("axes") if default is None else sec.list("axes", default)
    for a in axes:
        if a not in names:
            raise sec.fail("axes", f"'{a}' is not one of {list(names)}")
    if not axes or len(set(axes)) != len(axes):
        raise sec.fail("axes", f"expected distinct axes among {list(names)}, found {axes}")
    return [names.index(a) for a in axes]


def read_gain(sec: Section, dim: int) -> np.ndarray:
    """``gain`` as a number (K = k I) or a list of ``dim`` numbers, all > 0."""
    raw = sec.raw("gain")
    if isinstance(raw, list) and len(raw) != dim:
        raise sec.fail("gain", f"expected {dim} numbers (the task's dimension), found {len(raw)}")
    g = sec.vector("gain", dim, broadcast=True)
    if np.any(g <= 0):
        raise sec.fail("gain", f"expected positive gains, found {g.tolist()}")
    return g


def build_task(sec: Section, robot: Robot, kin: Kinematics) -> Task:
    """The task of a YAML entry, by its ``type``; unknown keys are refused."""
    task = registered(sec, TASK_TYPES, "task").from_yaml(sec, robot, kin)
    sec.finish()
    return task
