"""Results folder: ``log.npz``, ``summary.json``, ``mission.yaml`` and the figures.

Files are written to a temporary name in the folder and renamed into place, so an interrupted
write never leaves a truncated file where a good one stood.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from ..config import load_yaml
from ..exceptions import ConfigError, OutputExistsError, ResultsWriteError
from ..sim.simulation import Simulation, SimulationResult, ee_attitude_error_deg
from .health import assess, robot_findings, sample_indices, worst_condition
from .info import gain_check
from .reports import controller_report, scheme_report

if TYPE_CHECKING:
    from ..model.payload import Payload

TRANSIENT = 10.0  # [s] the default of simulation.transient (the paper's "after the initial transient")


# -- outputs ---------------------------------------------------------------------------------------
# An output path the user gave that cannot be written (a folder under a file, without write
# permission, on a read-only file system) is bad input: one line naming it, exit 2. A fault of
# the machine (a full disk) names it too, with exit 1 (an OSError: uvms.app.cli).
PATH_ERRNOS = frozenset({errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOTDIR, errno.EISDIR, errno.ENOENT,
                         errno.EEXIST, errno.ENAMETOOLONG, errno.ELOOP})


def check_writable(path: Path, folder: bool = False, what: str = "") -> None:
    """Refuse, before any work, an output that cannot be written: a file where a folder goes
    (``folder``) or a folder where a file goes, a path under a file, or in a folder this process
    may not write; ``what`` names it in the line (``the results folder``). Writes nothing."""
    path = Path(path)
    cannot = f"{path}: cannot write {what}" if what else f"{path}: cannot be written"
    if folder and path.exists() and not path.is_dir():
        raise OutputExistsError(f"{path}: exists and is not a folder")
    if not folder and path.is_dir():
        raise OutputExistsError(f"{path}: is a folder; expected the name of a file to write")
    where = (path if folder else path.parent).absolute()
    while not where.exists() and where != where.parent:
        where = where.parent
    if not where.is_dir():
        raise OutputExistsError(f"{cannot} ({where} is a file, not a folder)")
    if not os.access(where, os.W_OK | os.X_OK):
        raise OutputExistsError(f"{cannot} (no permission to write in {where})")


def output_error(path: Path, exc: OSError) -> Exception:
    """The error of an output ``path`` whose write failed with ``exc``, naming ``path`` (not a
    temporary file beside it): bad input (exit 2) or a fault of the machine (exit 1)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    code = exc.errno
    if code is None:  # a library's own OSError (foxglove's: "Permission denied (os error 13)")
        m = re.search(r"\(os error (\d+)\)", str(exc))
        code = int(m.group(1)) if m else None
        reason = re.sub(r"\s*\(os error \d+\)", "", reason)
    if code in PATH_ERRNOS:
        return OutputExistsError(f"{path}: cannot be written ({reason})")
    return OSError(code, reason, str(path))


def write_output(path: Path, write) -> Path:
    """:func:`atomic_write` of a command's output (a figure, mission.html, a CSV file, the
    comparison), its failure naming ``path`` (:func:`output_error`)."""
    try:
        atomic_write(path, write)
    except OSError as exc:
        raise output_error(path, exc) from None
    return Path(path)


def make_folder(path: Path) -> Path:
    """``mkdir -p`` of an output folder, its failure naming it (:func:`output_error`)."""
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise output_error(path, exc) from None
    return Path(path)


def check_output(out: Path, force: bool) -> None:
    """Refuse a results folder that cannot be written: not a folder, in use by another run,
    holding files without ``force``, or with ``force`` holding files but no run (no log.npz or
    summary.json: a folder of the user's). Writes nothing: the command checks it before the
    mission's load, which may compile for half a minute."""
    out = Path(out)
    check_writable(out, folder=True, what="the results folder")
    lock = out / LOCK
    if lock.is_file():
        pid = _lock_owner(lock)
        if pid is not None:
            raise OutputExistsError(f"{out}: in use by another uvms run (process {pid}); wait for it, or "
                                    "choose another --out")
    held = [p for p in out.iterdir() if p.name != LOCK] if out.is_dir() else []
    if held and not force:
        raise OutputExistsError(f"{out}: output folder exists; use --force to overwrite it "
                                "(or --out to write elsewhere)")
    if held and not any(p.name in ("log.npz", "summary.json") or _leftover(p.name) for p in held):
        # --force replaces a run, not a folder of the user's (`--out . --force`)
        raise OutputExistsError(f"{out}: exists and is not a uvms results folder (no log.npz or "
                                "summary.json); --force replaces a run only: choose another --out")


def prepare_output(out: Path, force: bool) -> Path:
    """Create the results folder and take it (its lock); refuse what :func:`check_output` does."""
    out = Path(out)
    check_output(out, force)
    lock = out / LOCK
    try:
        out.mkdir(parents=True, exist_ok=True)
        if lock.is_file():  # stale: its process is gone (checked above), killed or crashed
            for tmp in out.glob(".*"):  # what its atomic writes left half-done
                if tmp.is_file() and tmp.name != LOCK:
                    tmp.unlink(missing_ok=True)
            lock.unlink(missing_ok=True)
        # O_EXCL: of two runs started into the same folder at once, one gets it
        fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
    except FileExistsError:
        raise OutputExistsError(f"{out}: in use by another uvms run; choose another --out") from None
    except OSError as exc:
        raise OutputExistsError(f"{out}: cannot write the results folder ({exc.strerror})") from None
    if force and any(p.name != LOCK for p in out.iterdir()):
        _REPLACING.add(out.resolve())  # removed at this run's first write (write_results)
    return out


LOCK = ".uvms-run.lock"  # the process that owns a results folder while it runs


def _lock_owner(lock: Path) -> int | None:
    """The live process that holds a results folder's lock, or None (stale or unreadable)."""
    try:
        pid = int(lock.read_text().strip())
    except (OSError, ValueError):
        return None
    if pid == os.getpid():
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        return pid
    return pid


def release_output(out: Path) -> None:
    """Remove the run's lock of a results folder (at the end of the run, whatever its end)."""
    lock = Path(out) / LOCK
    _REPLACING.discard(Path(out).resolve())
    if lock.is_file() and _lock_owner(lock) is None:
        lock.unlink(missing_ok=True)


# What uvms writes into a results folder: a run (log, mission, summary; figures), `uvms view`
# (mission.html), `uvms export` with its default --out (csv/, mission.mcap) and `uvms compare
# --out` into it (comparison.md, .png). `uvms run --force` removes these of the earlier run, and
# nothing else: a file of the user's beside them stays.
RUN_FILES = ("log.npz", "mission.yaml", "summary.json")
DERIVED_FILES = ("mission.html", "mission.mcap", "comparison.md", "comparison.png")
FIGURE = re.compile(r"fig\d+_\w+\.png")  # every uvms figure, this version's (plots.FIGURES) and older
CSV_FOLDER = "csv"  # `uvms export --format csv`: <robot>.csv and mission.csv
# results folders whose earlier run this process's run replaces (prepare_output with --force)
_REPLACING: set[Path] = set()


def _ours(name: str) -> bool:
    return name in RUN_FILES or name in DERIVED_FILES or bool(FIGURE.fullmatch(name))


def _leftover(name: str) -> bool:
    """A temporary file of an interrupted write of one of uvms's files (``.log.npz.x1y2.npz``,
    ``.mission.html.tmp``, ``.mission.mcap.part``)."""
    if not name.startswith("."):
        return False
    rest = name[1:]
    return any(rest.startswith(f"{n}.") for n in (*RUN_FILES, *DERIVED_FILES)) or \
        bool(re.match(r"fig\d+_\w+\.png\.", rest))


def earlier_outputs(out: Path, keep: Path | None = None) -> list[Path]:
    """The files of an earlier run that ``uvms run --force`` removes from ``out``: summary.json
    first (what marks a folder as results), then what was derived from the run (figures,
    mission.html, mission.mcap, comparison.*, csv/'s mission.csv and <robot>.csv of the robots
    its summary names), mission.yaml and the
    temporary files of interrupted writes (not ``keep``: the new log's); log.npz is not listed
    (the new log replaces it)."""
    out = Path(out)
    if not out.is_dir():
        return []
    keep = Path(keep).absolute() if keep is not None else None
    found = [p for p in out.iterdir() if p.is_file() and p.name != "log.npz" and p.absolute() != keep
             and (_ours(p.name) or _leftover(p.name))]
    csv = out / CSV_FOLDER
    if csv.is_dir():  # what `uvms export --format csv` wrote for the earlier run's robots, no other
        names = {"mission.csv"} | {f"{r}.csv" for r in _robots_of(out / "summary.json")}
        found += sorted(p for p in csv.iterdir() if p.is_file() and p.name in names)
    first = {"summary.json": 0, "mission.yaml": 2}
    return sorted(found, key=lambda p: (first.get(p.name, 1) if p.parent == out else 1, p.name))


def _robots_of(summary: Path) -> list[str]:
    """The robots an earlier run's summary.json names (none if it cannot be read)."""
    try:
        robots = json.loads(summary.read_text()).get("robots", {})
    except (OSError, ValueError, AttributeError):
        return []
    return [str(r) for r in robots] if isinstance(robots, dict) else []


def remove_earlier_outputs(out: Path, keep: Path | None = None) -> None:
    """Remove what :func:`earlier_outputs` lists, and csv/ if that leaves it empty."""
    out = Path(out)
    for p in earlier_outputs(out, keep):
        p.unlink(missing_ok=True)
    with contextlib.suppress(OSError):
        (out / CSV_FOLDER).rmdir()  # only if empty: a file of the user's in it stays


def atomic_write(path: Path, write, before_replace=None) -> None:
    """Call ``write(tmp_path)`` then rename onto ``path``; ``before_replace(tmp_path)``, if
    given, is called once the file is written whole, just before the rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; results are ordinary files
        if before_replace is not None:
            before_replace(Path(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _stats(x: np.ndarray) -> dict:
    if x.size == 0:
        return {"max": None, "rms": None}
    return {"max": float(np.max(x)), "rms": float(np.sqrt(np.mean(x**2)))}


# B(theta) is evaluated at this many logged samples at most, evenly spread
THRUST_CONDITION_SAMPLES = 2000


def thrust_condition(robot, q_log: np.ndarray, t: np.ndarray) -> dict | None:
    """The condition number of the base rows of B(theta) (thrusters only: the 6 x n_thrusters
    map from thrust to base wrench, the geometry's, without the limits) along the logged motion:
    its largest value and when. None for a robot without thrusters; one evaluation when every
    thruster sits on the base link (B is then constant)."""
    act = robot.actuators
    if act.n_thrusters == 0:  # B_P = I (base actuation) and joint torques only
        return None
    cols = slice(act.col0, act.col0 + act.n_thrusters)
    base = robot.description.base_link
    moving = any(th.link != base for th in robot.description.thrusters)
    idx = sample_indices(len(t), THRUST_CONDITION_SAMPLES if moving else 1)
    worst, k = worst_condition(robot.thrust_matrices(q_log[idx])[:, :6, cols])
    return {"max": worst, "at_t": float(t[idx[k]]), "samples": int(idx.size)}


def _robot_summary(log: dict, sr, t: np.ndarray, after: np.ndarray, span: float, events: list[float]) -> dict:
    """Figures of merit of one robot; what its tasks and controller have, and nothing else."""
    name, rb = sr.name, sr.robot
    out: dict = {"tasks": [{"name": tk.name, "type": tk.type_name} for tk in sr.tasks],
                 "controller": sr.controller.type_name}
    if f"{name}.ee_pos_d" in log:
        e = np.linalg.norm(log[f"{name}.ee_pos"] - log[f"{name}.ee_pos_d"], axis=1)
        out["ee_position_error"] = _stats(e[after])
    if f"{name}.ee_quat_d" in log:
        ang = ee_attitude_error_deg(log[f"{name}.ee_quat"], log[f"{name}.ee_quat_d"])
        out["ee_orientation_error_deg"] = _stats(ang[after])
    u = log[f"{name}.u"]
    lim = rb.actuator_limits
    is_joint = rb.actuators.is_joint
    thr = ~is_joint
    peak = np.abs(u).max(axis=0) if u.size else np.zeros(lim.size)
    peak_after = np.abs(u[after]).max(axis=0) if after.any() else np.zeros(lim.size)
    theta = log[f"{name}.q"][:, 7:]
    margin = np.minimum(theta - rb.joint_lower, rb.joint_upper - theta) if theta.size else theta
    du = np.abs(np.diff(u[after], axis=0)).sum(axis=0) / span if span > 0 else np.zeros(lim.size)
    rms = np.sqrt(np.mean(u[after] ** 2, axis=0)) if after.any() else np.zeros(lim.size)
    rpy = log[f"{name}.rpy"]
    rpy_at = {}
    for te in events + [float(t[-1]) if t.size else 0.0]:
        idx = np.searchsorted(t, te - 1e-9) - 1 if te > 0 else 0
        if 0 <= idx < t.size:
            rpy_at[f"{t[idx]:.2f}"] = np.rad2deg(rpy[idx]).tolist()
    out.update({
        "peak_thrust": float(peak[thr].max()) if thr.any() else 0.0,
        "peak_thrust_fraction": float((peak / lim)[thr].max()) if thr.any() else 0.0,
        "peak_torque": float(peak[is_joint].max()) if is_joint.any() else 0.0,
        "peak_torque_fraction": float((peak / lim)[is_joint].max()) if is_joint.any() else 0.0,
        "peak_thrust_after_transient": float(peak_after[thr].max()) if thr.any() else 0.0,
        "peak_torque_after_transient": float(peak_after[is_joint].max()) if is_joint.any() else 0.0,
        "peak_actuator": dict(zip(rb.actuator_names, peak.tolist(), strict=True)),
        "rms_actuator_after_transient": dict(zip(rb.actuator_names, rms.tolist(), strict=True)),
        # against the limits of each instant: an actuator fault lowers them
        "saturated_fraction": float(np.mean(np.any(np.abs(log[f"{name}.u_cmd"]) > sr.limits_at(t) + 1e-9,
                                                   axis=1)))
        if u.size else 0.0,
        "min_joint_limit_distance_deg": float(np.rad2deg(margin.min())) if margin.size else None,
        "input_total_variation_per_s": {
            "per_actuator": dict(zip(rb.actuator_names, du.tolist(), strict=True)),
            "max_relative_to_limit": float((du / lim).max()) if du.size else None,
        },
        "base_rpy_deg_before_events": rpy_at,
    })
    cond = thrust_condition(rb, log[f"{name}.q"], t) if t.size else None
    if cond is not None:
        out["thrust_condition"] = cond
    report = controller_report(sr.controller)
    out.update(report.summary(sr.controller, log, name, after))
    out.update({
        "controller_figure": report.figure(sr.controller),
        "dof_names": list(rb.dof_names),
        "actuator_names": list(rb.actuator_names),
        "actuator_limits": dict(zip(rb.actuator_names, lim.tolist(), strict=True)),
        "joint_limits_deg": {n: [float(np.rad2deg(lo)), float(np.rad2deg(hi))] for n, lo, hi
                             in zip(rb.joint_names, rb.joint_lower, rb.joint_upper, strict=True)},
    })
    return out


def summarize(result: SimulationResult, sim: Simulation) -> dict:
    """The figures of merit of a run (see the README, "Results")."""
    log, mission = result.log, sim.mission
    t = log["t"]
    after = t > mission.transient
    span = float(t[after][-1] - t[after][0]) if after.sum() > 1 else 0.0
    out: dict = {"mission": mission.name, "status": result.status, "message": result.message,
                 "simulated_time": float(t[-1]) if t.size else 0.0, "samples": int(t.size),
                 "wall_time": result.wall_time,
                 "real_time_factor": (float(t[-1]) / result.wall_time) if result.wall_time > 0 and t.size
                 else None,
                 "dt": mission.dt, "integrator": mission.integrator,
                 "transient": mission.transient, "cooperation": [], "robots": {}}
    for s in sim.schemes:
        report = scheme_report(s)
        out["cooperation"].append({"type": s.type_name, "robots": s.robots, "figure": report.figure(s),
                                   "markers": report.markers(s)})
        out.update(report.summary(s, log, after))
    events = sim.event_times()
    for name, sr in sim.robots.items():
        out["robots"][name] = _robot_summary(log, sr, t, after, span, events)
        # the gains the controller reached against the sampled-stability limits (docs/control.md)
        run = {k: log[f"{name}.{k}"] for k in sr.controller.signals()}
        out["robots"][name]["gain_warnings"] = gain_check(sr.setup, mission, run)
    findings = {name: robot_findings(log, sr, out["robots"][name], after, mission.health, mission.transient)
                for name, sr in sim.robots.items()}
    out["health"] = assess(result.status, result.message, sim.robots, findings)
    return out


def write_results(out: Path, result: SimulationResult, sim: Simulation) -> dict:
    """Write log.npz, mission.yaml and summary.json into ``out``; returns the summary.

    Each file is written whole or not at all (:func:`atomic_write`), the log first (what a run
    is for) and the summary last (what says the folder is results). A write that fails (a full
    disk) raises :class:`~uvms.exceptions.ResultsWriteError` naming the file, the reason and the
    files already written; a file it would have replaced (a checkpoint's) is left as it was.

    The first write of a run with ``--force`` over an earlier run (:func:`prepare_output`)
    removes that run's files (:func:`earlier_outputs`) once the new log is written whole, just
    before it takes the old one's place: a failure before then leaves the earlier run whole.
    """
    out = Path(out)
    log = dict(result.log)
    log["status"] = np.array(result.status)

    def write_log(p: Path) -> None:
        # stored, not deflated: simulated floats hardly compress, and deflating them costs a
        # large part of a short run's wall time (tools/bench.py startup)
        with open(p, "wb") as f:
            np.savez(f, **log)

    summary = summarize(result, sim)
    # summary.json last: it is what marks a folder as results (a checkpoint's too), so a process
    # killed between two writes never leaves a summary beside a folder that plot or view refuse
    files = (("log.npz", write_log),
             ("mission.yaml", lambda p: p.write_text(
                 yaml.safe_dump(sim.mission.data, sort_keys=False, default_flow_style=None))),
             ("summary.json", lambda p: p.write_text(json.dumps(summary, indent=2))))
    # with --force over an earlier run, its files go once the new log is written whole (a full
    # disk before then leaves the earlier run as it was), before the log takes its place: the
    # folder never holds files of two runs
    replacing = out.resolve() in _REPLACING
    removed: list[bool] = []

    def replace_earlier(tmp: Path) -> None:
        remove_earlier_outputs(out, keep=tmp)
        _REPLACING.discard(out.resolve())
        removed.append(True)

    written: list[str] = []
    for name, write in files:
        try:
            atomic_write(out / name, write, replace_earlier if replacing and name == "log.npz" else None)
        except OSError as exc:
            kept = ", ".join(written) if written else "nothing"
            old = " (the file there before is unchanged)" if (out / name).exists() and not removed else ""
            raise ResultsWriteError(f"{out / name}: could not be written ({exc.strerror or exc}){old}; "
                                    f"written before it: {kept}") from None
        written.append(name)
    return summary


CHECKPOINT = "incomplete"  # the status of a checkpoint's summary.json: the run had not finished


def write_checkpoint(out: Path, sim: Simulation, t: float, wall: float) -> None:
    """The log so far and its summary (status ``incomplete``), so that a process killed
    outright (SIGKILL, a crash, a power cut) leaves a readable log up to this instant; the run's
    own end replaces both."""
    message = (f"checkpoint at t = {t:.3f} s (wall {wall:.0f} s): the run had not finished when these "
               "files were written")
    write_results(out, SimulationResult(sim.log.trimmed(), CHECKPOINT, message, wall, t), sim)


# -- reading a results folder ---------------------------------------------------------------------
# Every reader (plot, view, export, compare) takes a folder through these checks, so that a
# damaged or inconsistent one (a member cut short or of another width, of text, a summary key
# missing or of the wrong type) is one line naming the file and the key, never a traceback from
# deep inside matplotlib, numpy or Pinocchio.

# what numpy and zipfile raise on a log.npz cut short, overwritten or with a damaged entry
CORRUPT = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)
NUMBERS = "biuf"  # the dtype kinds of a log member: bool, int, unsigned, float


def log_member(log, path: Path, key: str, tail: tuple = (), n: int | None = None) -> np.ndarray:
    """Member ``key`` of a log (a mapping of arrays, of :func:`log_headers`, or an open npz
    file), checked: present, of numbers, of shape ``(n, *tail)`` (any number of rows with ``n``
    None)."""
    if key not in (log.files if hasattr(log, "files") else log):
        raise ConfigError(path, key, "missing array in the simulation log")
    a = log[key]
    a = a if hasattr(a, "dtype") else np.asarray(a)
    if a.dtype.kind not in NUMBERS:
        raise ConfigError(path, key, f"expected an array of numbers, found {a.dtype}")
    if a.ndim == 0 or a.shape[1:] != tuple(tail) or (n is not None and a.shape[0] != n):
        want = ("N" if n is None else str(n),) + tuple(str(x) for x in tail)
        one = "," if len(want) == 1 else ""
        raise ConfigError(path, key, f"expected shape ({', '.join(want)}{one}), one row per sample of t, "
                          f"found {a.shape}")
    return a


def check_log(path: Path, log: dict) -> int:
    """A log as `uvms run` writes it: ``t`` of one or more samples, and every other member
    (``status`` aside) an array of numbers with a row per sample. Returns the samples."""
    n = log_member(log, path, "t").shape[0]
    if n == 0:
        raise ConfigError(path, "t", "expected at least one sample (the log is empty)")
    for key in log:
        if key not in ("t", "status"):
            log_member(log, path, key, log[key].shape[1:], n)
    return n


class _Header:
    """The shape and dtype of a log member, read from its header alone."""

    def __init__(self, shape: tuple, dtype: np.dtype) -> None:
        self.shape, self.dtype, self.ndim = tuple(shape), dtype, len(shape)


def log_headers(path: Path) -> dict[str, _Header]:
    """The members of a log.npz, their shapes and dtypes, without reading their data (what
    :func:`check_log` needs, for a reader that reads a few members only)."""
    out = {}
    with zipfile.ZipFile(path) as z:
        for name in z.namelist():
            if name.endswith(".npy"):
                with z.open(name) as f:
                    version = np.lib.format.read_magic(f)
                    read = np.lib.format.read_array_header_1_0 if version == (1, 0) else \
                        np.lib.format.read_array_header_2_0
                    shape, _, dtype = read(f)
                out[name[:-4]] = _Header(shape, dtype)
    return out


def read_log(folder: Path) -> dict[str, np.ndarray]:
    """log.npz of a results folder, with a one-line error when it is missing, unreadable or not
    a log (:func:`check_log`)."""
    path = Path(folder) / "log.npz"
    if not path.is_file():
        raise ConfigError(folder, "", "no log.npz in this folder (is it a uvms results folder?)")
    try:
        with np.load(path) as f:
            log = {k: f[k] for k in f.files}
    except CORRUPT as exc:
        raise ConfigError(path, "", f"unreadable log ({type(exc).__name__}: {exc}); run the mission "
                          "again") from None
    check_log(path, log)
    return log


def _number(x, none: bool = False) -> bool:
    return (x is None and none) or (isinstance(x, (int, float)) and not isinstance(x, bool))


def _strings(x) -> bool:
    return isinstance(x, list) and all(isinstance(v, str) for v in x)


class _Summary:
    """The checks of one summary.json: each names the dotted key and what was expected."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def expect(self, ok: bool, key: str, what: str) -> None:
        if not ok:
            raise ConfigError(self.path, key, f"expected {what} (the summary `uvms run` writes)")

    def mapping(self, d: dict, key: str, name: str, optional: bool = False) -> dict | None:
        value = d.get(name)
        self.expect(isinstance(value, dict) or (optional and value is None), f"{key}.{name}" if key else name,
                    "a mapping")
        return value

    def robot(self, name: str, info) -> None:
        key = f"robots.{name}"
        self.expect(isinstance(info, dict), key, "a mapping of the robot's figures")
        self.expect(_strings(info.get("actuator_names")), f"{key}.actuator_names", "a list of names")
        dofs = info.get("dof_names")
        self.expect(_strings(dofs) and len(dofs) >= 6, f"{key}.dof_names", "a list of 6 or more names")
        joints = self.mapping(info, key, "joint_limits_deg")
        self.expect(len(joints) == len(dofs) - 6, f"{key}.joint_limits_deg",
                    f"a [lower, upper] per joint: {len(dofs) - 6} by dof_names")
        for j, lim in joints.items():
            self.expect(isinstance(lim, list) and len(lim) == 2 and all(map(_number, lim)),
                        f"{key}.joint_limits_deg.{j}", "[lower, upper] in degrees")
        limits = self.mapping(info, key, "actuator_limits")
        for a in info["actuator_names"]:
            self.expect(_number(limits.get(a)), f"{key}.actuator_limits.{a}", "the actuator's limit")
        fig = self.mapping(info, key, "controller_figure", optional=True)
        if fig is not None:
            k = f"{key}.controller_figure"
            self.expect(isinstance(fig.get("signal"), str), f"{k}.signal", "a log key of the robot")
            self.expect(fig.get("adaptive") is None or isinstance(fig["adaptive"], str), f"{k}.adaptive",
                        "a log key of the robot")
            bands = fig.get("bands")
            self.expect(bands is None or (isinstance(bands, list) and len(bands) == len(dofs)
                                          and all(map(_number, bands))), f"{k}.bands", "a number per DOF")
            units = fig.get("units")
            self.expect(units is None or (_strings(units) and len(units) == 2), f"{k}.units",
                        "[base units, joint units]")
            for text in ("label", "band_label"):
                self.expect(isinstance(fig.get(text, ""), str), f"{k}.{text}", "text")
        tv = self.mapping(info, key, "input_total_variation_per_s")
        self.expect(_number(tv.get("max_relative_to_limit"), none=True),
                    f"{key}.input_total_variation_per_s.max_relative_to_limit", "a number or null")
        self.expect(_number(info.get("saturated_fraction")), f"{key}.saturated_fraction", "a number")
        for err in ("ee_position_error", "ee_orientation_error_deg"):
            stats = self.mapping(info, key, err, optional=True)
            for stat in ("max", "rms") if stats is not None else ():
                self.expect(_number(stats.get(stat), none=True), f"{key}.{err}.{stat}", "a number or null")
        self.expect(isinstance(info.get("controller", ""), str), f"{key}.controller", "the controller's type")

    def cooperation(self, summary: dict) -> None:
        coop = summary.get("cooperation", [])
        self.expect(isinstance(coop, list) and all(isinstance(c, dict) for c in coop), "cooperation",
                    "a list of mappings, one per cooperation scheme")
        for i, c in enumerate(coop):
            key = f"cooperation[{i}]"
            fig = self.mapping(c, key, "figure", optional=True)
            if fig is not None:
                pairs = fig.get("pairs")
                self.expect(isinstance(pairs, list) and all(_strings(p) and len(p) == 2 for p in pairs),
                            f"{key}.figure.pairs", "a list of [key, desired key]")
                self.expect(isinstance(fig.get("title", ""), str), f"{key}.figure.title", "text")
            markers = self.mapping(c, key, "markers", optional=True)
            if markers is not None:
                points = markers.get("points", [])
                self.expect(isinstance(points, list) and all(_strings(p) and len(p) == 2 for p in points),
                            f"{key}.markers.points", "a list of [key, desired key]")
                lines = markers.get("lines", [])
                self.expect(isinstance(lines, list) and all(map(_marker_line, lines)), f"{key}.markers.lines",
                            "a list of {key, key_d, at, at_d} or {key, key_d, between: [robot, robot]}")


def _marker_line(line) -> bool:
    if not (isinstance(line, dict) and all(isinstance(line.get(k), str) for k in ("key", "key_d"))):
        return False
    if "between" in line:
        return _strings(line["between"]) and len(line["between"]) == 2
    return isinstance(line.get("at"), str) and isinstance(line.get("at_d"), str)


def _load_summary(path: Path):
    """The parsed summary.json at ``path``, or a one-line error when it cannot be read."""
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(path, "", f"unreadable summary ({exc}); `uvms run` writes it") from None


def read_summary(folder: Path) -> dict:
    """summary.json of a results folder, with a one-line error when it is missing, unreadable, or
    not the summary `uvms run` writes (a key the readers use missing or of the wrong type)."""
    path = Path(folder) / "summary.json"
    if not path.is_file():
        raise ConfigError(folder, "", "no summary.json in this folder (is it a uvms results folder?)")
    summary = _load_summary(path)
    if not isinstance(summary, dict) or not isinstance(summary.get("robots"), dict):
        raise ConfigError(path, "robots", "expected the summary `uvms run` writes")
    check = _Summary(path)
    check.expect(bool(summary["robots"]), "robots", "a mapping of one or more robots")
    for name, info in summary["robots"].items():
        check.robot(name, info)
    check.expect(_number(summary.get("transient", TRANSIENT)), "transient", "a time in seconds")
    check.cooperation(summary)
    return summary


def summary_markers(folder: Path) -> list[dict] | None:
    """The cooperation schemes' markers of a folder's summary.json (checked), or None without a
    summary (a folder written by hand: ``uvms view`` needs its log and mission only)."""
    path = Path(folder) / "summary.json"
    if not path.is_file():
        return None
    summary = _load_summary(path)
    if not isinstance(summary, dict):
        raise ConfigError(path, "cooperation", "expected the summary uvms run writes")
    _Summary(path).cooperation(summary)
    return [c["markers"] for c in summary.get("cooperation", []) if c.get("markers")]


# a robot's log members by the summary's names: key -> the shape of a row (``dofs``: one value per
# degree of freedom, ``actuators``: per actuator, ``q``: the configuration, 7 + the joints);
# the first three every run logs, the others when they are there
ROBOT_MEMBERS = {"q": "q", "u": "actuators", "rpy": (3,), "u_cmd": "actuators", "q_measured": "q",
                 "v": "dofs", "v_measured": "dofs", "zeta_d": "dofs", "tau": "dofs", "tau_c": "dofs",
                 "xi_err": "dofs", "ee_pos": (3,), "ee_pos_d": (3,), "ee_quat": (4,), "ee_quat_d": (4,),
                 "grasp_wrench": (6,)}
REQUIRED = ("q", "u", "rpy")
# the mission's members a reader takes apart: key -> the shape of a row (``None``: any width)
MISSION_MEMBERS = {"current": (3,), "object.pos": (3,), "object.pos_d": (3,), "object.quat": (4,),
                   "object.quat_d": (4,), "object.nu": (6,), "internal_force": None,
                   "constraint_error": None, "constraint_angle": None}


def check_results(folder: Path, log: dict, summary: dict) -> None:
    """The log against its summary: each robot's members of the widths its summary names (its
    joints, degrees of freedom and actuators), the desired end-effector pose beside the actual
    one, the cooperation figure's signals 3-vectors."""
    path = Path(folder) / "log.npz"
    n = len(log["t"])
    for name, info in summary["robots"].items():
        width = {"q": 7 + len(info["joint_limits_deg"]), "dofs": len(info["dof_names"]),
                 "actuators": len(info["actuator_names"])}
        members = dict(ROBOT_MEMBERS)
        fig = info.get("controller_figure") or {}
        members |= {fig[k]: "dofs" for k in ("signal", "adaptive") if fig.get(k)}
        for member, shape in members.items():
            key = f"{name}.{member}"
            if member in REQUIRED or key in log:
                log_member(log, path, key, (width[shape],) if isinstance(shape, str) else shape, n)
        for actual in ("ee_pos", "ee_quat"):
            if f"{name}.{actual}_d" in log:
                log_member(log, path, f"{name}.{actual}", (3 if actual == "ee_pos" else 4,), n)
    for c in summary.get("cooperation", []):
        for pair in (c.get("figure") or {}).get("pairs", []):
            for key in pair:
                if key in log:
                    log_member(log, path, key, (3,), n)
    for key, shape in MISSION_MEMBERS.items():
        if key in log:
            a = log_member(log, path, key, log[key].shape[1:] if shape is None else shape, n)
            if a.ndim != 2:
                raise ConfigError(path, key, f"expected shape ({n}, M), found {a.shape}")


def read_results(folder: Path) -> tuple[dict[str, np.ndarray], dict]:
    """log.npz and summary.json of a results folder, each checked and checked against the other
    (:func:`read_log`, :func:`read_summary`, :func:`check_results`): what every reader starts
    with."""
    folder = Path(folder)
    summary = read_summary(folder)
    log = read_log(folder)
    check_results(folder, log, summary)
    return log, summary


def _entry_dir(mission: Path, key: str, entry, what: str) -> Path:
    """The directory ``entry["path"]`` of a mission.yaml entry (relative to the folder), checked."""
    path = entry.get("path") if isinstance(entry, dict) else None
    if not isinstance(path, str) or not path:
        raise ConfigError(mission, f"{key}.path", f"expected the {what}'s directory")
    p = Path(path).expanduser()
    if not p.is_absolute():
        p = mission.parent / p
    if not p.exists():
        raise ConfigError(mission, f"{key}.path", f"{what} directory not found: {p}")
    return p


def mission_robots(results_dir: Path) -> dict:
    """Robots named by ``results_dir/mission.yaml``, loaded, in the mission's order."""
    from ..model.robot import load_robot

    mission = results_dir / "mission.yaml"
    if not mission.is_file():
        raise ConfigError(mission, "", "missing: the results folder has no mission.yaml naming its robots")
    robots = load_yaml(mission).get("robots")
    if not isinstance(robots, dict) or not robots:
        raise ConfigError(mission, "robots", "expected a mapping robot name -> {path: robot directory}")
    return {str(name): load_robot(_entry_dir(mission, f"robots.{name}", entry, "robot"))
            for name, entry in robots.items()}


def mission_object(results_dir: Path) -> tuple[Payload, dict[str, str]] | None:
    """The carried object of ``results_dir/mission.yaml``, or None without one.

    Returns:
        ``(payload, grasps)``: the :class:`~uvms.model.payload.Payload` loaded from
        ``object.path`` and ``object.grasps``, robot name -> the object's link it holds, in the
        mission's order.
    """
    from ..model.payload import load_payload

    mission = results_dir / "mission.yaml"
    entry = load_yaml(mission).get("object") if mission.is_file() else None
    if entry is None:
        return None
    grasps = entry.get("grasps") if isinstance(entry, dict) else None
    if not isinstance(grasps, dict) or not grasps:
        raise ConfigError(mission, "object.grasps", "expected a mapping robot name -> object link")
    return (load_payload(_entry_dir(mission, "object", entry, "object")),
            {str(r): str(link) for r, link in grasps.items()})
