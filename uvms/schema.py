"""Declared YAML keys: the one description of every mission key.

A :class:`Schema` lists the keys of one YAML mapping as :class:`Key` entries (type, unit,
default, meaning). A :class:`~uvms.config.Section` that follows a schema lets its readers take
only declared keys, of the declared type, with the declared default (a literal default is the
schema's: a reader that omits it gets it, one that passes another value is drift). Registered
types (tasks, controllers, cooperation schemes) carry their schema as the class attribute
``schema``. ``tools/mission_reference.py`` renders every schema reachable from the mission's into
docs/missions.md, and a test fails when the file and the code disagree.

A reader reading an undeclared key, or one of another type, raises :class:`SchemaDrift`: a bug in
uvms or in a plugin, not in the user's file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Computed:
    """A default that depends on the rest of the file or the robot, described in words."""

    text: str


# the types a key may have, and the Section getters that may read each
TYPES = ("number", "numbers", "number or numbers", "string", "boolean", "mapping", "list", "matrix", "any")
GETTERS = {"number": {"number"}, "vector": {"numbers", "number or numbers"}, "string": {"string"},
           "boolean": {"boolean"}, "section": {"mapping"}, "list": {"list"}, "matrix": {"matrix"}}


@dataclass(frozen=True)
class Key:
    """One YAML key.

    Attributes:
        name: The key; ``<...>`` matches any name (e.g. ``<robot name>``), ``x-*`` any name with
            that prefix.
        type: One of :data:`TYPES`.
        meaning: One or two sentences, with equation numbers where they apply.
        unit: SI unit; ``rad`` makes an angle key, which also takes ``<name>_deg`` in degrees.
        default: :data:`REQUIRED`, a literal, or :class:`Computed`.
        size: For numbers and lists: how many ("3", "6 + n").
        choices: The values a string may take.
        items: For a list: the type of each entry, one of :data:`TYPES` (``string`` for a list
            of names, ``numbers`` for a list of vectors); a list with a ``schema`` holds
            mappings, a list with a ``registry`` priority levels (lists).
        schema: The schema of a mapping value, or of each entry of a list.
        registry: For a mapping typed by its ``type`` key: ``task``, ``controller`` or
            ``cooperation`` (the schema comes from the registered class).
    """

    name: str
    type: str
    meaning: str
    unit: str = ""
    default: Any = REQUIRED
    size: str = ""
    choices: tuple[str, ...] = ()
    schema: Schema | None = None
    registry: str = ""
    items: str = ""

    def __post_init__(self) -> None:
        if self.type not in TYPES:
            raise ValueError(f"key '{self.name}': type '{self.type}' is not one of {TYPES}")
        if self.items and (self.type != "list" or self.items not in TYPES):
            raise ValueError(f"key '{self.name}': items '{self.items}' needs type list and one of {TYPES}")

    @property
    def entry(self) -> str:
        """The type of each entry of a list key: ``items``, else ``mapping`` for a list with a
        schema, ``list`` (priority levels) for one with a registry, else ``any``."""
        if self.items:
            return self.items
        if self.schema is not None:
            return "mapping"
        return "list" if self.registry else "any"

    @property
    def angle(self) -> bool:
        """An angle in rad: the key also takes ``<name>_deg`` in degrees."""
        return self.unit == "rad"

    def matches(self, name: str) -> bool:
        if self.name.startswith("<"):
            return True
        if self.name.endswith("*"):
            return name.startswith(self.name[:-1])
        return name == self.name


@dataclass(frozen=True)
class Schema:
    """The keys of one YAML mapping; ``title`` heads its table in docs/missions.md."""

    title: str
    keys: tuple[Key, ...]
    intro: str = ""
    _index: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        for k in self.keys:
            if k.name in self._index:
                raise ValueError(f"schema '{self.title}': key '{k.name}' declared twice")
            self._index[k.name] = k

    def find(self, name: str) -> Key | None:
        key = self._index.get(name)
        if key is not None:
            return key
        return next((k for k in self.keys if k.matches(name)), None)

    def names(self) -> list[str]:
        return [k.name for k in self.keys if not k.name.startswith("<") and not k.name.endswith("*")]

    @property
    def anchor(self) -> str:
        return anchor(self.title)


def anchor(title: str) -> str:
    """The anchor a Markdown heading gets (GitHub's rule: lower case; letters, digits, ``-`` and
    ``_`` kept, spaces to ``-``, the rest dropped)."""
    return "".join("-" if c == " " else c for c in title.lower() if c.isalnum() or c in " -_")


def extend(schema: Schema, title: str, keys: tuple[Key, ...], intro: str = "") -> Schema:
    """``schema``'s keys followed by ``keys``, under a new title."""
    return Schema(title, schema.keys + tuple(keys), intro)


def declared_schema(cls: type) -> Schema | None:
    """The schema a registered class declares itself (not one it inherits: a plugin that
    subclasses a built-in type and reads other keys must not be held to its parent's)."""
    schema = cls.__dict__.get("schema")
    return schema if isinstance(schema, Schema) else None


class SchemaDrift(RuntimeError):
    """A reader took a key its section's schema does not declare, or declares otherwise."""


def same_default(a: Any, b: Any) -> bool:
    """Whether a reader's default equals the schema's (lists and tuples alike)."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same_default(x, y) for x, y in zip(a, b, strict=True))
    def number(x: Any) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool)

    if number(a) and number(b):
        return float(a) == float(b)
    return type(a) is type(b) and a == b
