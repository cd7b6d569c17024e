"""Reading YAML with errors that name the file, the key and what was expected.

A :class:`Section` wraps one mapping of a YAML file together with its file and dotted key path.
Readers take values out of it with typed getters, each of which refuses a value of another shape
(a mapping where a list is expected, a list of mappings where numbers are, null) in one line;
:meth:`Section.finish` rejects any key that was not taken, suggesting the closest valid one. A
section that follows a schema (:mod:`uvms.schema`) takes a key only as declared: of its type, a
list's entries of the declared type, and in degrees with the suffix ``_deg`` (``rpy_deg``) only
where the schema declares the key in rad (converted to radians). A section without a schema (a
plugin's) takes no ``_deg``: on any key the suffix is an unknown key.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .exceptions import ConfigError
from .schema import GETTERS, REQUIRED, Computed, Schema, SchemaDrift, declared_schema, same_default

_MISSING = REQUIRED


_BOOL, _FLOAT = "tag:yaml.org,2002:bool", "tag:yaml.org,2002:float"


class _Strict:
    """YAML 1.2's core schema for plain scalars and no duplicate keys, on a PyYAML loader.

    YAML 1.1, PyYAML's default, reads ``no``, ``yes``, ``on``, ``off`` as booleans (a robot named
    ``no`` became ``False``) and ``1e-3`` (no dot) as a string; here only ``true``/``false`` are
    booleans and ``1e-3`` is a number. A key given twice in one mapping (a robot defined twice,
    ``dt`` twice) is an error instead of the last value silently winning; keys merged in with
    ``<<: *anchor`` may be overridden, as YAML intends.
    """

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: PyYAML's own error follows
                    continue
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key '{key}' (first at line {first.line + 1})",
                        key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


class StrictLoader(_Strict, getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """The safe loader of :class:`_Strict`'s rules on libyaml's parser when PyYAML has it (it
    nearly always does): the same nodes as the pure-Python parser, several times faster."""


class _ExplainingLoader(_Strict, yaml.SafeLoader):
    """The same rules on PyYAML's pure-Python parser, whose error messages name more (the
    character, the alias, the token expected): :func:`load_yaml` asks it why a file failed."""


def _core_schema(loader: type) -> None:
    loader.yaml_implicit_resolvers = {
        first: [(tag, rx) for tag, rx in resolvers if tag not in (_BOOL, _FLOAT)]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
    loader.add_implicit_resolver(_BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
    loader.add_implicit_resolver(  # after int's: 10 stays an int
        _FLOAT, re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)(?:[eE][-+]?[0-9]+)?"
                           r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"), list("-+0123456789."))


_core_schema(StrictLoader)
_core_schema(_ExplainingLoader)


def read_text(path: Path, error: type[ConfigError] = ConfigError) -> str:
    """A text file as UTF-8 (a byte-order mark allowed); anything else is a one-line error."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise error(path, "", f"cannot read file ({exc.strerror})") from None
    if b"\0" in raw:
        raise error(path, "", "not a text file (it contains NUL bytes)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise error(path, "", f"not UTF-8 text: byte 0x{raw[exc.start]:02x} on line {line} (save the file "
                    "as UTF-8)") from None


def _explained(text: str) -> yaml.YAMLError | None:
    """The pure-Python parser's account of why ``text`` is not valid YAML (None if it reads it)."""
    try:
        yaml.load(text, Loader=_ExplainingLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        return exc
    return None


def load_yaml(path: Path, error: type[ConfigError] = ConfigError) -> dict:
    """Parse a YAML file (:class:`StrictLoader`) whose top level must be a mapping."""
    text = read_text(path, error)
    try:
        data = yaml.load(text, Loader=StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as first:
        exc = _explained(text) or first
        mark = getattr(exc, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise error(path, "", f"malformed YAML{line}: {getattr(exc, 'problem', exc)}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise error(path, "", f"expected a mapping at the top level, found {type(data).__name__}")
    return data


def closest(name: str, valid: Iterable[str]) -> str:
    """' (did you mean X?)' for the closest valid name, or ''."""
    match = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.5)
    return f" (did you mean '{match[0]}'?)" if match else ""


def shown(value: Any) -> str:
    """A YAML value as a message shows it: null, true/false, otherwise Python's repr."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


def kind(value: Any) -> str:
    """The YAML shape of a value, with its article: a mapping, a list, a string, null, ..."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    return {dict: "a mapping", list: "a list", str: "a string"}.get(type(value), type(value).__name__)


def found(value: Any) -> str:
    """What a message says was found: its shape and the value (``a list ([1, 2])``, ``null``)."""
    return "null" if value is None else f"{kind(value)} ({shown(value)})"


def is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


# the shape of each entry of a list, by the entry type its key declares (uvms.schema.Key.entry)
_ENTRIES = {
    "string": ("a string", lambda v: isinstance(v, str)),
    "number": ("a number", is_number),
    "numbers": ("a list of numbers", lambda v: isinstance(v, list) and all(is_number(x) for x in v)),
    "number or numbers": ("a number or a list of numbers",
                          lambda v: is_number(v) or isinstance(v, list) and all(is_number(x) for x in v)),
    "boolean": ("true or false", lambda v: isinstance(v, bool)),
    "mapping": ("a mapping", lambda v: isinstance(v, dict)),
    "list": ("a list", lambda v: isinstance(v, list)),
    "matrix": ("a matrix (a list of lists of numbers)",
               lambda v: isinstance(v, list) and all(isinstance(r, list) and all(is_number(x) for x in r)
                                                       for r in v)),
}


class Section:
    """One YAML mapping with its provenance, read through validating getters."""

    def __init__(self, data: Any, file: Path | str, key: str = "",
                 error: type[ConfigError] = ConfigError, schema: Schema | None = None) -> None:
        self.file = Path(file)
        self.key = key
        self.error = error
        self.schema = schema
        if not isinstance(data, dict):
            raise error(file, key, f"expected a mapping, found {found(data)}" + (
                " (an empty key: give its keys, or leave it out)" if data is None else ""))
        self.data = data
        self._taken: set[str] = set()
        self._asked: set[str] = set()  # every key a reader looked for: the valid keys here

    # -- provenance ---------------------------------------------------------------------------
    def path(self, name: str) -> str:
        if not name:
            return self.key
        return f"{self.key}.{name}" if self.key else str(name)

    def fail(self, name: str, expected: str) -> ConfigError:
        return self.error(self.file, self.path(name), expected)

    # -- schema -------------------------------------------------------------------------------
    def follow(self, schema: Schema | None) -> Section:
        """Read this mapping through ``schema`` from now on (None: any key); returns self."""
        self.schema = schema
        return self

    def _declared(self, name: str, getter: str, default: Any) -> Any:
        """The default to use for ``name`` read by ``getter``; :class:`SchemaDrift` if the
        schema does not declare the key, or declares another type or default."""
        if self.schema is None:
            return default
        key = self.schema.find(name)
        where = f"{self.path(name)} (schema '{self.schema.title}')"
        if key is None:
            raise SchemaDrift(f"{where}: read by the code but not declared")
        if getter in GETTERS and key.type != "any" and key.type not in GETTERS[getter]:
            raise SchemaDrift(f"{where}: declared as {key.type}, read as {getter}")
        if getter == "contains" or isinstance(key.default, Computed):
            return default
        if key.default is REQUIRED:
            if default is not _MISSING:
                raise SchemaDrift(f"{where}: declared required, read with the default {default!r}")
            return default
        if default is _MISSING:
            return key.default
        if not same_default(default, key.default):
            raise SchemaDrift(f"{where}: declared default {key.default!r}, read with {default!r}")
        return default

    def _child_schema(self, name: str) -> Schema | None:
        key = self.schema.find(name) if self.schema is not None else None
        return key.schema if key is not None else None

    def _is_angle(self, name: str) -> bool:
        """Whether ``name`` also takes ``<name>_deg``: only a key the schema declares in rad (a
        section without a schema takes no ``_deg``)."""
        if self.schema is None:
            return False
        key = self.schema.find(name)
        return key is not None and key.angle

    # -- access -------------------------------------------------------------------------------
    def __contains__(self, name: str) -> bool:
        self._declared(name, "contains", None)
        self._asked.add(name)
        return name in self.data or (self._is_angle(name) and f"{name}_deg" in self.data)

    def keys(self) -> list[str]:
        return list(self.data.keys())

    def _raw(self, name: str, default: Any, getter: str = "raw") -> tuple[Any, float, str]:
        """Value, unit factor and the key actually used (``name`` or ``name_deg``)."""
        default = self._declared(name, getter, default)
        deg = f"{name}_deg" if self._is_angle(name) else None
        self._asked.add(name)
        if deg is not None:
            self._asked.add(deg)
        if name in self.data and deg in self.data:
            raise self.fail(name, f"give either '{name}' or '{deg}', not both")
        if deg in self.data:
            self._taken.add(deg)
            return self.data[deg], np.pi / 180.0, deg
        if name in self.data:
            self._taken.add(name)
            return self.data[name], 1.0, name
        if default is _MISSING:
            hint = (f" ('{name}_deg' does not stand for it: only a key declared in rad takes _deg)"
                    if f"{name}_deg" in self.data else "")
            raise self.fail(name, f"required key is missing{hint}")
        return default, 1.0, name

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        return self._raw(name, default)[0]

    def section(self, name: str, default: Any = _MISSING) -> Section:
        """A nested mapping, read through the schema its key declares."""
        value, _, used = self._raw(name, default, "section")
        return Section(value, self.file, self.path(used), self.error, self._child_schema(name))

    def items(self, name: str, default: Any = _MISSING) -> list[Section]:
        """The entries of a list of mappings, each read through the schema its key declares."""
        entries = self.list(name, default)
        return [Section(e, self.file, f"{self.path(name)}[{i}]", self.error, self._child_schema(name))
                for i, e in enumerate(entries)]

    def string(self, name: str, default: Any = _MISSING, choices: Iterable[str] | None = None) -> str:
        value, _, used = self._raw(name, default, "string")
        if not isinstance(value, str):
            raise self.fail(used, f"expected a string, found {shown(value)}")
        if choices is not None:
            choices = list(choices)
            if value not in choices:
                raise self.fail(used, f"'{value}' is not one of {choices}{closest(value, choices)}")
        return value

    def boolean(self, name: str, default: Any = _MISSING) -> bool:
        value, _, used = self._raw(name, default, "boolean")
        if not isinstance(value, bool):
            raise self.fail(used, f"expected true or false, found {shown(value)}")
        return value

    def number(self, name: str, default: Any = _MISSING, *, min: float | None = None,
               max: float | None = None, strict_min: bool = False) -> float:
        value, factor, used = self._raw(name, default, "number")
        if not is_number(value):
            raise self.fail(used, f"expected a number, found {shown(value)}")
        value = float(value)
        if not np.isfinite(value):
            raise self.fail(used, f"expected a finite number, found {value}")
        if min is not None and (value <= min if strict_min else value < min):
            rel = ">" if strict_min else ">="
            raise self.fail(used, f"expected a number {rel} {min}, found {value}")
        if max is not None and value > max:
            raise self.fail(used, f"expected a number <= {max}, found {value}")
        return value * factor

    def vector(self, name: str, length: int | None = None, default: Any = _MISSING, *,
               min: float | None = None, broadcast: bool = False) -> np.ndarray:
        """A list of numbers; with ``broadcast`` a single number fills ``length`` entries."""
        value, factor, used = self._raw(name, default, "vector")
        return as_vector(value, self.fail, used, length, min=min, broadcast=broadcast) * factor

    def matrix(self, name: str, shape: tuple[int, int], default: Any = _MISSING) -> np.ndarray:
        value, factor, used = self._raw(name, default, "matrix")
        if not _ENTRIES["matrix"][1](value):  # (numpy would read strings and booleans as numbers)
            raise self.fail(used, f"expected a {shape[0]}x{shape[1]} matrix: a list of {shape[0]} lists "
                            f"of {shape[1]} numbers, found {shown(value)}")
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):  # rows of different lengths
            raise self.fail(used, f"expected a {shape[0]}x{shape[1]} matrix of numbers") from None
        if arr.shape != shape:
            raise self.fail(used, f"expected a {shape[0]}x{shape[1]} matrix, found shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise self.fail(used, "expected finite numbers")
        return arr * factor

    def list(self, name: str, default: Any = _MISSING) -> list:
        """A list whose every entry has the type its key declares (:attr:`uvms.schema.Key.entry`:
        names are strings, a schema's entries mappings); without a schema, any entries."""
        value, _, used = self._raw(name, default, "list")
        if not isinstance(value, list):
            raise self.fail(used, f"expected a list, found {found(value)}")
        key = self.schema.find(name) if self.schema is not None else None
        if key is not None and key.entry in _ENTRIES:
            what, ok = _ENTRIES[key.entry]
            for i, entry in enumerate(value):
                if not ok(entry):
                    raise self.fail(f"{used}[{i}]", f"expected {what}, found {found(entry)}")
        return value

    def finish(self, extra_valid: Iterable[str] = ()) -> None:
        """Reject keys nobody took: a typo must not be ignored silently. The valid keys named in
        the message are the schema's, if the section follows one."""
        valid = sorted(self._taken | self._asked | set(extra_valid))
        if self.schema is not None:
            declared = self.schema.names()
            valid = sorted(set(declared) | {f"{k}_deg" for k in declared if self._is_angle(k)})
        for key in self.data:
            if key not in self._taken and key not in extra_valid:
                if self.schema is not None and key in valid:
                    raise self.fail(str(key), "a valid key, but it does not apply together with the other "
                                    f"keys given here ({sorted(map(str, self._taken))}; docs/missions.md)")
                raise self.fail(str(key), f"unknown key{closest(str(key), valid)}"
                                + (f"; valid keys here: {valid}" if valid else ""))


def as_vector(value: Any, fail, key: str, length: int | None = None, *, min: float | None = None,
              broadcast: bool = False) -> np.ndarray:
    """Validate a list of finite numbers (shared by :class:`Section` and list entries)."""
    if broadcast and is_number(value):
        if length is None:
            raise fail(key, "a single number needs a known length")
        value = [value] * length
    if not isinstance(value, (list, tuple)) or not all(is_number(v) for v in value):
        what = f"a list of {length} numbers" if length else "a list of numbers"
        if broadcast:
            what = f"a number or {what}"
        raise fail(key, f"expected {what}, found {shown(value)}")
    arr = np.array(value, dtype=float)
    if length is not None and arr.size != length:
        raise fail(key, f"expected {length} numbers, found {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise fail(key, "expected finite numbers")
    if min is not None and np.any(arr < min):
        raise fail(key, f"expected numbers >= {min}, found {arr.tolist()}")
    return arr


def registrar(registry: dict, what: str):
    """The decorator factory of a registry: ``@register("name")`` on a class stores it under
    ``name`` and sets its ``type_name``."""
    def register(name: str):
        def deco(cls):
            if name in registry and registry[name] is not cls:
                old = registry[name]
                raise ValueError(f"{what} type '{name}' is registered already (by {old.__module__}."
                                 f"{old.__qualname__}); choose another name")
            cls.type_name = name
            registry[name] = cls
            return cls

        return deco

    register.__doc__ = f"Class decorator: make a class the YAML {what} ``type`` ``name``."
    return register


def registered(sec: Section, registry: dict, what: str):
    """The class a section's ``type`` names in ``registry``; an unknown one is a one-line error
    with the closest name and the valid ones."""
    kind = sec.string("type")
    if kind not in registry:
        raise sec.fail("type", f"unknown {what} type '{kind}'{closest(kind, registry)}; valid types: "
                       f"{sorted(registry)}")
    cls = registry[kind]
    sec.follow(declared_schema(cls))  # a plugin without a schema of its own reads any key
    return cls


# -- dotted keys: one value deep inside a YAML document ------------------------------------------
def dotted_parts(key: str) -> list[str | int]:
    """``"robots.phoenix.tasks[0][1].gain"`` -> ``["robots", "phoenix", "tasks", 0, 1, "gain"]``.

    Raises:
        ValueError: an empty name or a malformed index.
    """
    parts: list[str | int] = []
    for name in str(key).split("."):
        base, _, rest = name.partition("[")
        if not base:
            raise ValueError(f"'{key}' is not a dotted key (an empty name)")
        parts.append(base)
        while rest:
            index, close, rest = rest.partition("]")
            if not close or not index.isdigit() or (rest and not rest.startswith("[")):
                raise ValueError(f"'{key}' is not a dotted key (expected name[index], index >= 0)")
            parts.append(int(index))
            rest = rest[1:]
    return parts


def unshared(value: Any) -> Any:
    """A copy of a YAML document with no shared mapping or list. ``copy.deepcopy`` keeps the
    sharing of YAML aliases (``*agsta``), so that a change through one robot's key would reach
    every robot that names the same anchor."""
    if isinstance(value, dict):
        return {k: unshared(v) for k, v in value.items()}
    if isinstance(value, list):
        return [unshared(v) for v in value]
    return value


def set_dotted(data: dict, key: str, value: Any) -> None:
    """Set the value at a dotted key, creating the mappings on the way that do not exist (the
    mission's own validation then names a misspelt one as an unknown key).

    Raises:
        ValueError: a malformed key, an index out of range, a name on a list or a step into a
            value that is neither a mapping nor a list (the message says which part).
    """
    parts = dotted_parts(key)
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = ".".join(str(p) for p in parts[:i]) or "the top level"
        if isinstance(part, int):
            if not isinstance(node, list):
                raise ValueError(f"'{key}': {where} is not a list")
            if part >= len(node):
                raise ValueError(f"'{key}': {where} has {len(node)} entries, no [{part}]")
        elif not isinstance(node, dict):
            raise ValueError(f"'{key}': {where} is a {type(node).__name__}, not a mapping")
        if last:
            node[part] = value
            return
        if isinstance(part, str) and node.get(part) is None:
            node[part] = [] if isinstance(parts[i + 1], int) else {}
        node = node[part]
