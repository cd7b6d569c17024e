#!/usr/bin/env python3
"""PID gains per degree of freedom from the mass matrix at a mission's initial state.

    python tools/tune_pid.py MISSION.yaml --base-bandwidth 2.0 --joint-bandwidth 4.0

Per degree of freedom i, with m_i = M_ii(theta_0) (rigid body plus added mass) and the
bandwidth omega (rad/s) of its group (base or joints): K_p = m_i omega^2, K_d = 2 m_i omega
(critical damping of m x_ddot + K_d x_dot + K_p x = 0, the damping and the coupling between
degrees of freedom neglected), K_i = K_p omega / 10 (an integral time of 10 / omega, slow next
to the PD so that it removes the steady offsets of restoring forces and currents without
taking phase margin). Prints a YAML ``controller`` section per robot.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from uvms.app.mission import load_mission  # noqa: E402


def gains(M_diag: np.ndarray, omega: np.ndarray) -> dict[str, list[float]]:
    K_p = M_diag * omega**2
    return {"K_p": K_p, "K_i": K_p * omega / 10.0, "K_d": 2.0 * M_diag * omega}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mission")
    ap.add_argument("--base-bandwidth", type=float, default=2.0, help="omega of the base DOF [rad/s]")
    ap.add_argument("--joint-bandwidth", type=float, default=4.0, help="omega of the joints [rad/s]")
    a = ap.parse_args()
    m = load_mission(a.mission)
    out = {}
    for name, s in m.robots.items():
        M = s.robot.mass_matrix(s.q0)
        omega = np.r_[np.full(6, a.base_bandwidth), np.full(s.robot.n_joints, a.joint_bandwidth)]
        g = gains(np.diag(M), omega)
        out[name] = {"type": "pid", **{k: [float(f"{x:.4g}") for x in v] for k, v in g.items()}}
    print(f"# python tools/tune_pid.py {a.mission} --base-bandwidth {a.base_bandwidth:g} "
          f"--joint-bandwidth {a.joint_bandwidth:g}")
    print(yaml.safe_dump(out, sort_keys=False, default_flow_style=None, width=110))
    return 0


if __name__ == "__main__":
    sys.exit(main())
