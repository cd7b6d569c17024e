"""N robots: an operation point and N - 1 virtual lines, the paper's eq. (3)-(9) generalised.

For robots 1..N with end-effector positions p_i (NED), the operation point is a weighted
centroid and each virtual line joins the end effectors of one edge of a tree over the robots:

    P = sum_i w_i p_i  (sum_i w_i = 1),    L_k = p_a(k) - p_b(k),  k = 1..N-1,

with the edges (a(k), b(k)) = (k, k+1) for ``graph: chain`` and (1, k+1) for ``graph: star``.
Stacked, rho = [P; L_1; ...; L_N-1] = (T (x) I_3) p with T = [w^T; e_a(k)^T - e_b(k)^T], which is
invertible for every tree and every weights summing to one. As in eq. (7)-(9), the smoothed
rho_d, rho_d_dot (a third-order reference model, section 6.2) give each robot's end-effector
position reference and velocity command with feedback on the rho errors,

    p_d = (T^-1 (x) I_3) rho_d,    p_dot_cmd = (T^-1 (x) I_3) (rho_d_dot + K (rho_d - rho)),

K = diag(K_P, K_L, ..., K_L). With N = 2, w = (1/2, 1/2): T = J_PL of eq. (5)-(7) and this is
exactly the paper's scheme (:mod:`uvms.control.cooperation.virtual_line`; a test compares the
two logs).

YAML::

    cooperation:
      type: operation_point_virtual_lines
      robots: [phoenix, eelume, rov]
      graph: chain                    # or star
      weights: [1, 1, 1]              # optional, normalised to sum 1 (default: equal)
      gain_P: 0.5                     # [1/s], one number or 3
      gain_L: 0.5                     # [1/s], one number, 3, or one 3-vector per line
      reference_model: {natural_frequency: 0.1, damping: 1.0}
      schedule:                       # a missing P or lines keeps the previous one
        - {t: 0.0, P: [0, 0, 0], lines: [[1.4, 0, 1.4], [0, 2, 0]]}
        - {t: 30.0, P: [5, 2, 1]}

Logged: ``P``, ``P_d``, ``P_set`` and ``L<k>``, ``L<k>_d``, ``L<k>_set`` for k = 1..N-1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...compiled import Channels, njit, record, struct
from ...config import Section, as_vector
from ...schema import Computed, Key, Schema
from ..references import (
    Schedule,
    VectorReference,
    vector_reference_step,
)
from .base import (
    GAIN_P,
    KEPT,
    CooperationScheme,
    advance,
    check_robots,
    read_rho_reference,
    references,
    register_cooperation,
    schedule_key,
    scheme_keys,
)

GRAPHS = ("chain", "star")


def edges(n: int, graph: str) -> list[tuple[int, int]]:
    """The (a, b) robot indices of each virtual line L = p_a - p_b."""
    return [(k, k + 1) for k in range(n - 1)] if graph == "chain" else [(0, k + 1) for k in range(n - 1)]


def coupling_matrix(weights: np.ndarray, graph: str) -> np.ndarray:
    """T with rho = (T (x) I_3) p: the weights, then one row e_a - e_b per line."""
    n = weights.size
    T = np.zeros((n, n))
    T[0] = weights
    for k, (a, b) in enumerate(edges(n, graph)):
        T[k + 1, a], T[k + 1, b] = 1.0, -1.0
    return T


@struct
@dataclass(frozen=True)
class VirtualLinesState:
    gather: Channels  # the robots' end-effector positions -> rows of p
    scatter_p: Channels  # rows of p_d -> the robots' end-effector tasks
    scatter_v: Channels  # rows of v_d -> the same
    T: np.ndarray  # (N, N)
    T_inv: np.ndarray  # (N, N)
    K: np.ndarray  # (N, 3): K_P, then K_L of each line [1/s]
    rho: VectorReference  # rho_d, 3N: [P_d; L_1,d; ...]
    p: np.ndarray  # (N, 3)
    p_d: np.ndarray  # (N, 3)
    v_d: np.ndarray  # (N, 3)
    w: np.ndarray  # (N, 3) scratch
    rho_now: np.ndarray  # (3N,) the actual [P; L_1; ...] (logged)


@njit(cache=True, fastmath=False)
def _references(s):  # pragma: no cover - compiled
    """Every robot's p_d and v_d from rho_d and the actual rho (module doc)."""
    record(s.gather, 0)
    n = s.p.shape[0]
    x, xd = s.rho.out, s.rho.xd
    T, Ti, p, K = s.T, s.T_inv, s.p, s.K
    for r in range(n):
        for c in range(3):
            acc = 0.0
            for j in range(n):
                acc += T[r, j] * p[j, c]
            s.rho_now[3 * r + c] = acc
            s.w[r, c] = xd[3 * r + c] + K[r, c] * (x[3 * r + c] - acc)
    for i in range(n):
        for c in range(3):
            vd, pd = 0.0, 0.0
            for j in range(n):
                vd += Ti[i, j] * s.w[j, c]
                pd += Ti[i, j] * x[3 * j + c]
            s.v_d[i, c] = vd
            s.p_d[i, c] = pd
    record(s.scatter_p, 0)
    record(s.scatter_v, 0)


@njit(cache=True, fastmath=False)
def _advance(s, dt):  # pragma: no cover - compiled
    vector_reference_step(s.rho, dt)


references.register(VirtualLinesState, _references)
advance.register(VirtualLinesState, _advance)


@register_cooperation("operation_point_virtual_lines")
class OperationPointVirtualLines(CooperationScheme):
    """An operation point and N - 1 virtual lines over N robots (module doc)."""

    schema = Schema("Cooperation operation_point_virtual_lines", scheme_keys(
        "N >= 2 distinct robot names, in the order of `weights` and of the lines.") + (
        Key("graph", "string", "The virtual lines: `chain` L_k = p_k - p_k+1, `star` L_k = p_1 - p_k+1.",
            "", "chain", choices=GRAPHS),
        Key("weights", "numbers", "P = sum_i w_i p_i with w normalised to sum 1; >= 0, positive sum.", "",
            Computed("equal: the centroid"), size="N"),
        GAIN_P,
        Key("gain_L", "any", "Feedback gain on the lines' errors (eq. 9): one number, 3 numbers, or one "
            "3-vector per line (N - 1); >= 0.", "1/s"),
        schedule_key("operation_point_virtual_lines", "Set-points of P and of the lines over time.",
                     Key("lines", "list", "L_d of every line: N - 1 3-vectors in NED.", "m", Computed(KEPT),
                         items="numbers")),
    ), "N robots: a weighted operation point and N - 1 virtual lines; with N = 2 the paper's scheme.")

    def __init__(self, robots: list[str], graph: str, weights: np.ndarray, gains: np.ndarray,
                 rho: VectorReference) -> None:
        super().__init__(robots)
        self.graph = graph
        self.weights = np.asarray(weights, dtype=float)
        self.T = coupling_matrix(self.weights, graph)
        self.K = np.asarray(gains, dtype=float)  # (N, 3)
        self.rho = rho
        n = len(robots)
        self._now = np.zeros(3 * n)
        self._p, self._pd, self._vd = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))

    def attach(self, ee_pos: list[np.ndarray], targets: list[tuple[np.ndarray, np.ndarray]]) -> None:
        n = len(self.robots)
        rows = lambda a: tuple(a[i:i + 1] for i in range(n))  # noqa: E731  (2-D views of one row)
        self.state = VirtualLinesState(
            Channels(tuple(ee_pos), rows(self._p)),
            Channels(tuple(self._pd[i] for i in range(n)), tuple(t[0].reshape(1, 3) for t in targets)),
            Channels(tuple(self._vd[i] for i in range(n)), tuple(t[1].reshape(1, 3) for t in targets)),
            self.T, np.linalg.inv(self.T), self.K, self.rho, self._p, self._pd, self._vd, np.zeros((n, 3)),
            self._now)

    @property
    def lines(self) -> list[str]:
        return [f"L{k + 1}" for k in range(len(self.robots) - 1)]

    def schedules(self) -> list[Schedule]:
        return [self.rho.schedule]

    def signals(self) -> dict[str, np.ndarray]:
        r, out = self.rho, {}
        for k, key in enumerate(["P"] + self.lines):
            sl = slice(3 * k, 3 * k + 3)
            out.update({key: self._now[sl], f"{key}_d": r.out[sl], f"{key}_set": r.setpoint[sl]})
        return out

    @classmethod
    def from_yaml(cls, sec: Section, tasks: dict) -> OperationPointVirtualLines:
        robots = check_robots(sec, sec.list("robots"), tasks)
        n = len(robots)
        graph = sec.string("graph", "chain", choices=GRAPHS)
        w = sec.vector("weights", n, [1.0] * n, min=0.0)
        if w.sum() <= 0:
            raise sec.fail("weights", f"expected weights with a positive sum, found {w.tolist()}")
        w = w / w.sum()
        gain_P = sec.vector("gain_P", 3, broadcast=True, min=0.0)
        raw = sec.raw("gain_L")
        if isinstance(raw, list) and raw and isinstance(raw[0], list):
            if len(raw) != n - 1:
                raise sec.fail("gain_L", f"expected one 3-vector per line ({n - 1}), found {len(raw)}")
            gain_L = np.array([as_vector(g, sec.fail, f"gain_L[{k}]", 3, min=0.0, broadcast=True)
                               for k, g in enumerate(raw)])
        else:
            gain_L = np.tile(sec.vector("gain_L", 3, broadcast=True, min=0.0), (n - 1, 1))
        rho = read_rho_reference(sec, lambda s, previous: _lines(s, n, previous, first=previous is None),
                                 lambda P, lines: np.concatenate([P] + list(lines)))
        return cls(robots, graph, w, np.vstack([gain_P, gain_L]), rho)


def _lines(s: Section, n: int, previous, first: bool) -> list[np.ndarray]:
    """The schedule entry's ``lines``: N - 1 vectors [m]; missing after the first: the previous."""
    if "lines" not in s:
        if first:
            raise s.fail("lines", "required key is missing (the first set-point gives every line)")
        return previous
    raw = s.list("lines")
    if len(raw) != n - 1:
        raise s.fail("lines", f"expected {n - 1} lines (one 3-vector each, NED [m]), found {len(raw)}")
    return [as_vector(v, s.fail, f"lines[{k}]", 3) for k, v in enumerate(raw)]
