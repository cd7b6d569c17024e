"""The compiled core: what an author of a task, controller or cooperation scheme needs.

At 1 kHz a robot-step has a budget of a few microseconds per stage, and each Python call of a
compiled function costs about a microsecond before it does any work. So the closed loop runs as
one compiled call whose one argument carries everything, while Python keeps readable objects
whose numpy arrays are the very memory the compiled code reads and writes. Three tools make it:

* :func:`struct` turns a frozen dataclass into such a pair: ``obj.ref`` is a numba StructRef
  with the same field names. Fields hold contiguous numpy arrays (shared, never copied),
  numbers (constants once built), other structs or tuples of structs; fields declared with
  :func:`python_field` (a Pinocchio model, names) stay on the Python side.
* :func:`generic` makes a compiled function that dispatches on the struct type of its first
  argument, resolved at compile time: a task's ``fill``, a controller's ``control``, a
  cooperation scheme's ``step``. An implementation is registered with
  ``fn.register(StructClass, impl)`` in the module that defines the struct, so a new task,
  controller or scheme is one module, and the loop that calls ``fn`` never names it.
* :func:`njit` is numba's ``njit`` for uvms' kernels (and a compiled plugin's).

A controller in three steps (``uvms/control/controllers/pid.py`` is the full example)::

    @struct
    @dataclass(frozen=True)
    class MyState:
        gain: np.ndarray

    @njit(cache=True)
    def my_control(state, sig, dt):
        for i in range(sig.tau_c.shape[0]):
            sig.tau_c[i] = -state.gain[i] * sig.xi_err[i]

    control.register(MyState, my_control)

For uvms' own command: :func:`kernels_cached` and :func:`cache_dir` (numba's cache folder,
named after a hash of uvms' compiled sources, :mod:`uvms.compiled._cache`). How the machine
code counts references is private (:mod:`uvms.compiled._refcounts`).
"""

from __future__ import annotations

import dataclasses
import functools
import sys
from collections.abc import Callable
from dataclasses import dataclass

# isort: off
from ._cache import CACHE_WRITES_LOCKED, cache_dir, kernels_cached  # first: the cache folder
from numba import njit as _numba_njit
from numba import types
from numba.experimental import structref
from numba.extending import overload

from . import _refcounts
# isort: on


def njit(fn=None, **options):
    """numba's ``njit`` (``@njit`` or ``@njit(cache=True, ...)``) for uvms' compiled code: every
    uvms kernel and a compiled plugin use this one (its machine code counts references inline,
    :mod:`uvms.compiled._refcounts`). A function that runs threads (``parallel=True``,
    ``nogil=True``) is numba's own. Compiled lazily: no signature."""
    if fn is not None and not callable(fn):
        raise TypeError("uvms.compiled.njit compiles lazily: give no signature")
    if fn is None:
        return lambda f: njit(f, **options)
    disp = _numba_njit(**options)(fn)
    return disp if options.get("parallel") or options.get("nogil") else _refcounts.mark(disp)


def _numba_value(value, owner: str, name: str):
    """A field value as the StructRef holds it."""
    import numpy as np

    if hasattr(value, "_struct_type"):
        return value.ref
    if isinstance(value, tuple):
        return tuple(_numba_value(v, owner, name) for v in value)
    if isinstance(value, np.ndarray):
        # Pinocchio's (Eigen's) matrices are column-major views: F-contiguous is fine too
        if not (value.flags.c_contiguous or value.flags.f_contiguous):
            raise TypeError(f"{owner}.{name}: compiled state needs a contiguous array")
        return value
    if isinstance(value, (bool, int, float, np.bool_, np.integer, np.floating)):
        return value
    raise TypeError(f"{owner}.{name}: {type(value).__name__} cannot be compiled state")


def python_field(**kwargs):
    """A dataclass field that the compiled side does not see (``dataclasses.field`` arguments)."""
    return dataclasses.field(metadata={"python": True}, **kwargs)


def struct(cls: type) -> type:
    """Class decorator: ``cls`` (a dataclass) gains ``.ref``, its StructRef with the same fields.

    The StructRef is built on first access and kept; its arrays are the dataclass' arrays.
    The constructor is compiled once and cached by numba (a StructRefProxy's own constructor
    would be compiled anew in every process).
    """
    if not dataclasses.is_dataclass(cls):
        cls = dataclasses.dataclass(cls)
    names = [f.name for f in dataclasses.fields(cls) if not f.metadata.get("python")]
    if "ref" in names:
        raise TypeError(f"{cls.__name__}: a struct field cannot be called 'ref' (the StructRef's name)")
    module = sys.modules[cls.__module__]
    g = module.__dict__

    class StructType(types.StructRef):
        def preprocess_fields(self, fields):
            return tuple((n, types.unliteral(t)) for n, t in fields)

    StructType.__name__ = StructType.__qualname__ = f"{cls.__name__}Type"
    StructType.__module__ = cls.__module__
    structref.register(StructType)

    class Proxy(structref.StructRefProxy):
        pass

    Proxy.__name__ = Proxy.__qualname__ = f"{cls.__name__}Ref"
    Proxy.__module__ = cls.__module__
    structref.define_proxy(Proxy, StructType, names)
    # module globals, so that numba's cache can find them again by name
    g[StructType.__name__] = StructType
    g[Proxy.__name__] = Proxy
    args = ", ".join(names)
    fname = f"_new_{cls.__name__}"
    src = f"def {fname}({args}):\n    return {Proxy.__name__}({args})\n"
    exec(compile(src, module.__file__, "exec"), g)
    ctor = njit(cache=True)(g[fname])
    g[fname] = ctor

    def ref(self):
        values = [_numba_value(getattr(self, n), cls.__name__, n) for n in names]
        return ctor(*values)

    cls.ref = functools.cached_property(ref)
    cls.ref.__set_name__(cls, "ref")
    cls._struct_type = StructType
    return cls


def _as_ref(a):
    return a.ref if hasattr(a, "_struct_type") else a


def generic(name: str, arity: int) -> Callable:
    """A compiled function ``name(obj, ...)`` of ``arity`` arguments, dispatched at compile time
    on the struct type of ``obj``.

    In compiled code, ``name(obj.ref-typed value, ...)`` is resolved by numba's typing to the
    implementation registered for that type. From Python, ``name(obj, ...)`` calls the same
    implementation, with every struct argument replaced by its ``.ref``. The returned function
    carries ``register(cls, impl)`` (make the ``@njit`` function ``impl`` the implementation for
    instances of ``cls``) and ``impl(obj)`` (the implementation for a struct class or instance).
    """
    registry: dict[type, Callable] = {}
    params = ", ".join(f"a{i}" for i in range(arity))

    def impl_of(obj) -> Callable:
        t = getattr(obj, "_struct_type", None)
        if t not in registry:
            what = getattr(obj, "__name__", type(obj).__name__)
            raise TypeError(f"{name}: no compiled implementation for {what}")
        return registry[t]

    ns: dict = {"impl_of": impl_of, "r": _as_ref}
    refs = ", ".join(f"r(a{i})" for i in range(arity))
    exec(f"def {name}({params}):\n    return impl_of(a0)({refs})\n", ns)
    stub = ns[name]

    def typer(a0):
        impl = registry.get(type(a0))
        if impl is None:
            return None
        ns2 = {"impl": impl}
        exec(f"def call({params}):\n    return impl({params})\n", ns2)
        return ns2["call"]

    # numba matches the typing function's signature with the implementation's: same parameters
    ns3: dict = {"typer": typer}
    exec(f"def _typer({params}):\n    return typer(a0)\n", ns3)
    overload(stub)(ns3["_typer"])

    def register(cls: type, impl: Callable) -> Callable:
        registry[cls._struct_type] = impl
        return impl

    stub.register = register
    stub.impl = impl_of
    stub.registry = registry
    return stub


@struct
@dataclass(frozen=True)
class Channels:
    """Sources (1-D float64 arrays, read in place) and their destinations (rows x size arrays):
    :func:`record` copies every source into one row of its destination (the log's rows; a
    cooperation scheme's gather and scatter of end-effector positions)."""

    src: tuple
    dst: tuple


def _copy_rows(ch, row):  # noqa: ARG001  (compiled only: see the overload below)
    raise TypeError("compiled code only")


@overload(_copy_rows)
def _copy_rows_typer(ch, row):
    """The copy of every channel unrolled, each tuple element taken at a constant index.

    Why: indexing a tuple of arrays with a loop variable makes numba copy the whole tuple for
    every access, many times the cost of the unrolled copy (docs/performance.md, the log).
    """
    n = len(ch.field_dict["src"])
    lines = ["def impl(ch, row):", "    src, dst = ch.src, ch.dst"]
    for k in range(n):
        lines += [f"    s, d = src[{k}], dst[{k}]", "    for i in range(s.shape[0]):",
                  "        d[row, i] = s[i]"]
    ns: dict = {}
    exec("\n".join(lines) + "\n", ns)
    return ns["impl"]


@njit(cache=True, fastmath=False)
def record(ch, row):  # pragma: no cover - compiled
    """Copy every source into row ``row`` of its log array."""
    _copy_rows(ch, row)


__all__ = ["CACHE_WRITES_LOCKED", "Channels", "cache_dir", "generic", "kernels_cached", "njit",
           "python_field", "record", "struct"]
