"""Campaign files: a base mission and its variations, expanded into runs.

A campaign is one YAML file (``config/campaigns/paper_robustness.yaml``)::

    mission: ../missions/paper.yaml       # relative to the campaign file
    overrides: {simulation.duration: 60}  # fixed changes, applied first
    grid: {robots.phoenix.controller.beta: [60, 80, 100]}   # the Cartesian product
    random:                               # samples x the grid, common random numbers
      environment.current.speed: {uniform: [0.0, 0.5]}
    samples: 50
    seed: 1
    criteria: {phoenix.ee_position_error.max: {max: 0.006}}

Each run is the base mission with dotted keys set (:func:`uvms.config.set_dotted`): the
overrides, then its grid point, then its random draw. Its id is a hash of the mission it
resolves to (the mission file's data with those keys set, its own seed included), so that a run
keeps its id and its seed when the campaign grows; its seed (``simulation.seed``) is a hash of
the campaign's seed, the resolved mission without the seed and the replicate number.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...config import Section, closest, load_yaml, set_dotted, unshared
from ...exceptions import CampaignError, MissionError
from ...schema import Computed, Key, Schema

SEED_KEY = "simulation.seed"


def _uniform(rng, a, b):
    return rng.uniform(a, b)


def _normal(rng, mean, std):
    return rng.normal(mean, std)


def _log_uniform(rng, a, b):
    return np.exp(rng.uniform(np.log(a), np.log(b)))


# name -> (draw(rng, *args), the number of arguments, a check of the arguments or None)
DISTRIBUTIONS: dict[str, tuple[Callable, int, Callable | None]] = {
    "uniform": (_uniform, 2, lambda a, b: bool(np.all(a <= b)) or "expected [low, high] with low <= high"),
    "normal": (_normal, 2, lambda m, s: bool(np.all(s >= 0)) or "expected [mean, std] with std >= 0"),
    "log_uniform": (_log_uniform, 2, lambda a, b: bool(np.all((0 < a) & (a <= b)))
                    or "expected [low, high] with 0 < low <= high"),
}

CRITERION = Schema("Criterion", (
    Key("min", "number", "The figure passes if it is >= this.", "", Computed("no lower bound")),
    Key("max", "number", "The figure passes if it is <= this.", "", Computed("no upper bound")),
), "A value of `criteria`: bounds on one figure of the runs' table.")

CAMPAIGN = Schema("Campaign", (
    Key("name", "string", "Names the campaign folder (results/campaigns/<name>).", "",
        Computed("the file name without .yaml")),
    Key("description", "any", "Free text.", "", ""),
    Key("mission", "string", "The base mission, relative to the campaign file."),
    Key("overrides", "mapping", "Dotted mission key -> value, set in every run before its variations.",
        "", Computed("none")),
    Key("grid", "mapping", "Dotted mission key -> list of values; the runs are the Cartesian product.",
        "", Computed("none")),
    Key("random", "mapping", "Dotted mission key -> a distribution, one of `{uniform: [low, high]}`, "
        "`{normal: [mean, std]}`, `{log_uniform: [low, high]}` (numbers or lists of numbers for "
        "vectors, drawn per component) or `{choice: [value, ...]}`.", "", Computed("none")),
    Key("samples", "number", "The number of random draws (with `random`); every grid point runs with "
        "each draw.", "", Computed("1")),
    Key("repeats", "number", "Runs per variation, each with its own seed (only the random processes "
        "of the mission differ: current, noise).", "", 1),
    Key("seed", "number", "Seeds the draws and, through a hash, every run's `simulation.seed`.", "", 0),
    Key("criteria", "mapping", "Figure of the runs' table (e.g. `phoenix.ee_position_error.max`) -> a "
        "Criterion; the report gives the pass rates.", "", Computed("none"),
        schema=Schema("Criteria", (Key("<figure>", "mapping", "One criterion.", schema=CRITERION),))),
), "The top level of a campaign file (the file `uvms campaign` reads).")


@dataclass(frozen=True)
class Run:
    """One run of a campaign.

    Attributes:
        id: 12 hex digits of the hash of the mission it resolves to.
        seed: its ``simulation.seed``.
        values: the varied keys and their values (grid point, random draw).
        overrides: every dotted key to set in the base mission, in order.
    """

    id: str
    seed: int
    values: dict[str, Any]
    overrides: dict[str, Any]


@dataclass(frozen=True)
class Campaign:
    file: Path
    name: str
    mission: Path
    overrides: dict[str, Any]
    grid: dict[str, list]
    random: dict[str, tuple[str, list]]
    samples: int
    repeats: int
    seed: int
    criteria: dict[str, tuple[float | None, float | None]]
    runs: list[Run] = field(default_factory=list)

    @property
    def varied(self) -> list[str]:
        """The dotted keys that vary, in the file's order (grid, then random)."""
        return list(self.grid) + list(self.random)

    def section_of(self, key: str) -> str:
        """Where in the campaign file a dotted mission key is set."""
        for part in ("grid", "random", "overrides"):
            if key in getattr(self, part):
                return f"{part}.{key}"
        return key


def _plain(x: Any) -> Any:
    """numpy scalars and arrays as the YAML types a mission reads."""
    if isinstance(x, np.ndarray):
        return [_plain(v) for v in x.tolist()]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def _distribution(sec: Section, key: str) -> tuple[str, list]:
    spec = sec.data[key]
    if not isinstance(spec, dict) or len(spec) != 1:
        raise sec.fail(key, "expected a distribution: a mapping with one of "
                       f"{sorted(DISTRIBUTIONS) + ['choice']} and its arguments")
    kind, args = next(iter(spec.items()))
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise sec.fail(f"{key}.choice", "expected a non-empty list of values")
        return kind, args
    if kind not in DISTRIBUTIONS:
        valid = sorted(DISTRIBUTIONS) + ["choice"]
        raise sec.fail(f"{key}.{kind}", f"unknown distribution '{kind}'{closest(str(kind), valid)}; "
                       f"valid: {valid}")
    _, n, check = DISTRIBUTIONS[kind]
    if not isinstance(args, list) or len(args) != n:
        raise sec.fail(f"{key}.{kind}", f"expected a list of {n} arguments, found {args!r}")
    try:
        arrays = [np.array(a, dtype=float) for a in args]
        np.broadcast_shapes(*(a.shape for a in arrays))
    except (TypeError, ValueError):
        raise sec.fail(f"{key}.{kind}", "expected numbers, or lists of numbers of one length") from None
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise sec.fail(f"{key}.{kind}", "expected finite numbers")
    ok = check(*arrays) if check is not None else True
    if ok is not True:
        raise sec.fail(f"{key}.{kind}", ok)
    return kind, args


def _draw(rng: np.random.Generator, kind: str, args: list) -> Any:
    if kind == "choice":
        return args[int(rng.integers(len(args)))]
    draw = DISTRIBUTIONS[kind][0]
    return _plain(draw(rng, *(np.array(a, dtype=float) for a in args)))


def _digest(data: Any) -> str:
    text = json.dumps(data, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def resolve(base: dict, overrides: dict[str, Any]) -> dict:
    """The base mission's data with the dotted keys set (ValueError on a key that cannot be)."""
    data = unshared(base)
    for key, value in overrides.items():
        set_dotted(data, key, value)
    return data


def _int(sec: Section, name: str, default: int, low: int) -> int:
    x = sec.number(name, default, min=low)
    if x != int(x):
        raise sec.fail(name, f"expected a whole number, found {x}")
    return int(x)


def load_campaign(path: str | Path) -> Campaign:
    """Read a campaign file and expand its runs; nothing runs here."""
    path = Path(path)
    top = Section(load_yaml(path, CampaignError), path, "", CampaignError, CAMPAIGN)
    name = top.string("name", path.stem)
    top.raw("description", "")
    mission = (path.parent / top.string("mission")).resolve()
    if not mission.is_file():
        raise top.fail("mission", f"mission file '{mission}' does not exist")
    overrides = dict(top.section("overrides", {}).data) if "overrides" in top else {}
    grid: dict[str, list] = {}
    if "grid" in top:
        g = top.section("grid")
        if not g.keys():
            raise g.fail("", "expected at least one dotted key with a list of values")
        for key in g.keys():
            values = g.data[key]
            if not isinstance(values, list) or not values:
                raise g.fail(str(key), f"expected a non-empty list of values, found {values!r}")
            grid[str(key)] = values
    random: dict[str, tuple[str, list]] = {}
    if "random" in top:
        r = top.section("random")
        if not r.keys():
            raise r.fail("", "expected at least one dotted key with a distribution")
        random = {str(k): _distribution(r, k) for k in r.keys()}
    samples = _int(top, "samples", 1, 1) if "samples" in top else 1
    if "samples" in top and not random:
        raise top.fail("samples", "samples draw the 'random' keys, and there are none")
    repeats = _int(top, "repeats", 1, 1)
    seed = _int(top, "seed", 0, 0)
    criteria = {}
    if "criteria" in top:
        for fig in top.section("criteria").keys():
            c = Section(top.data["criteria"][fig], path, f"criteria.{fig}", CampaignError, CRITERION)
            lo = c.number("min") if "min" in c else None
            hi = c.number("max") if "max" in c else None
            if lo is None and hi is None:
                raise c.fail("", "expected 'min', 'max' or both")
            c.finish()
            criteria[str(fig)] = (lo, hi)
    _check_seed_keys(top, overrides, grid, random, repeats)
    for key in list(overrides) + list(grid) + list(random):
        where = "overrides" if key in overrides else "grid" if key in grid else "random"
        if (key in overrides) + (key in grid) + (key in random) > 1:
            raise top.fail(f"{where}.{key}", "a key is set in one of overrides, grid and random only")
    top.finish()
    camp = Campaign(path, name, mission, overrides, grid, random, samples, repeats, seed, criteria)
    return Campaign(**{**camp.__dict__, "runs": expand(camp)})


def _check_seed_keys(top: Section, overrides: dict, grid: dict, random: dict, repeats: int) -> None:
    """A seed the campaign file sets itself must be a whole number, and cannot repeat."""
    values = ([("overrides", overrides[SEED_KEY])] if SEED_KEY in overrides else []) + \
        [("grid", v) for v in grid.get(SEED_KEY, [])]
    if SEED_KEY in random:
        raise top.fail(f"random.{SEED_KEY}", "a run's seed is not drawn: give 'repeats' (each repeat "
                       "has its own seed) or list seeds in 'grid'")
    for where, v in values:
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise top.fail(f"{where}.{SEED_KEY}", f"expected whole numbers >= 0, found {v!r}")
    if values and repeats > 1:
        raise top.fail("repeats", f"repeats give each run its own seed, and the file sets {SEED_KEY}: "
                       "give one or the other")


def expand(camp: Campaign) -> list[Run]:
    """Every run: grid points x random draws x repeats (draws in file order, seeded)."""
    base = load_yaml(camp.mission, MissionError)
    rng = np.random.default_rng(camp.seed)
    draws = [{k: _draw(rng, kind, args) for k, (kind, args) in camp.random.items()}
             for _ in range(camp.samples if camp.random else 1)]
    points = [dict(zip(camp.grid, combo, strict=True)) for combo in itertools.product(*camp.grid.values())]
    runs, seen = [], set()
    for point in points:
        for draw in draws:
            values = {**point, **draw}
            overrides = {**camp.overrides, **values}
            try:
                data = resolve(base, overrides)
            except ValueError as exc:
                key = next((k for k in overrides if str(exc).startswith(f"'{k}'")), "")
                raise CampaignError(camp.file, camp.section_of(key), f"cannot set this mission key: "
                                    f"{exc}") from None
            for rep in range(camp.repeats):
                final = dict(overrides)
                if SEED_KEY not in final:
                    final[SEED_KEY] = _seed(camp, data, rep)
                run_id = _digest(resolve(base, final))[:12]
                if run_id in seen:
                    continue  # the same mission twice (e.g. a choice drawn twice): run it once
                seen.add(run_id)
                runs.append(Run(run_id, int(final[SEED_KEY]), values, final))
    return runs


def _seed(camp: Campaign, data: dict, rep: int) -> int:
    return int(_digest([camp.seed, data, rep])[:8], 16)


def check_first_run(camp: Campaign) -> None:
    """Load the first run's mission (the overrides and every varied key set): a misspelt dotted
    key, or a value the mission refuses, is then a one-line error naming the campaign file and the
    key, before anything runs. Values of later runs are checked by the run itself (status
    ``invalid``)."""
    from ..mission import load_mission

    run = camp.runs[0]
    try:
        load_mission(camp.mission, run.overrides)
    except MissionError as exc:
        key = next((k for k in sorted(run.overrides, key=len, reverse=True)
                    if exc.key == k or exc.key.startswith((f"{k}.", f"{k}[", f"{k}_deg"))
                    or k.startswith(f"{exc.key}.") and exc.key), None)
        if key is None or key == SEED_KEY:
            raise
        raise CampaignError(camp.file, camp.section_of(key), f"{exc.expected} (in the mission "
                            f"{camp.mission.name}, key {exc.key})") from None
