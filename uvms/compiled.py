"""Compiled state shared with Python: dataclasses that are also numba StructRefs.

Why: at 1 kHz a robot-step has a budget of a few microseconds per stage, and each Python call of
a compiled function costs about a microsecond before it does any work. So the closed loop runs
as one compiled call whose one argument carries everything (a StructRef), while Python keeps
readable objects whose numpy arrays are the very memory the compiled code reads and writes.

* :func:`struct` turns a dataclass into such a pair: ``obj.ref`` is a StructRef with the same
  field names. Fields hold contiguous numpy arrays (shared, never copied), numbers (constants
  once built), other structs or tuples of structs; fields declared with :func:`python_field`
  (a Pinocchio model, names) stay on the Python side.
* :func:`generic` makes a compiled function that dispatches on the struct type of its first
  argument, resolved at compile time: a task's ``fill``, a controller's ``control``, a
  cooperation scheme's ``step``. Each implementation is an ``@njit`` function registered with
  ``fn.register(StructClass, impl)`` in the module that defines the struct, so a new task,
  controller or scheme is one module, and the loop that calls ``fn`` never names it.

numba's on-disk cache is kept in a folder named after a hash of uvms' sources and of how
their machine code counts references (:func:`cache_dir`): numba checks only the timestamp of a
function's own file, so a changed kernel in another module would otherwise leave its (inlined)
callers stale.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import os
import sys
import threading
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
ATOMIC_ENV = "UVMS_ATOMIC_REFCOUNTS"  # "1": numba's own reference counts in uvms' code too
# read once: the compiled code, its cache folder and keys depend on it (inline_reference_counts);
# numba's reference-count debugging (NUMBA_DEBUG_NRT) keeps numba's counts too
_ATOMIC_WANTED = (os.environ.get(ATOMIC_ENV) == "1"
                  or os.environ.get("NUMBA_DEBUG_NRT", "0").strip() not in ("", "0"))


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/uvms/numba/<hash>`` (``~/.cache`` by default), the hash of every uvms
    source with compiled code (all but :mod:`uvms.app`, which has none) and of how that code
    counts references (:func:`inline_reference_counts`), so that :func:`kernels_cached` sees the
    step of this process's choice only."""
    h = hashlib.sha256(b"reference counts: numba's" if _ATOMIC_WANTED else b"reference counts: inline")
    for path in sorted(p for p in _PACKAGE.rglob("*.py") if p.relative_to(_PACKAGE).parts[0] != "app"):
        h.update(str(path.relative_to(_PACKAGE)).encode())
        h.update(path.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "uvms" / "numba"
    return base / h.hexdigest()[:16]


def kernels_cached() -> bool:
    """Whether numba's cache folder of this uvms already holds the loop's compiled step (else
    the next simulation compiles every kernel: about half a minute)."""
    d = Path(os.environ.get("NUMBA_CACHE_DIR") or cache_dir())
    return any(d.rglob("step.mission_steps-*.nbi")) or any(d.rglob("step.team_references-*.nbi"))


def _prune(base: Path, keep: Path, days: float = 30.0) -> None:
    """Remove cache folders of other uvms versions unused for ``days``."""
    limit = time.time() - days * 86400.0
    for d in base.iterdir():
        if d != keep and d.is_dir() and d.stat().st_mtime < limit:
            for f in d.rglob("*"):
                if f.is_file():
                    f.unlink(missing_ok=True)
            for sub in sorted(d.rglob("*"), reverse=True):
                sub.rmdir()
            d.rmdir()


def _set_cache_dir() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return  # the user's choice
    try:
        d = cache_dir()
        d.mkdir(parents=True, exist_ok=True)
        os.utime(d)
    except OSError:
        return  # not writable: numba's default (__pycache__ next to the sources)
    try:
        _prune(d.parent, d)
    except OSError:
        pass  # another process pruning at the same moment, or a folder in use: next time
    os.environ["NUMBA_CACHE_DIR"] = str(d)
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = str(d)


_set_cache_dir()

from numba import njit as _numba_njit  # noqa: E402  (after the cache folder is chosen)
from numba import types  # noqa: E402
from numba.core import caching as _caching  # noqa: E402
from numba.core import codegen as _codegen  # noqa: E402
from numba.core import config as _numba_config  # noqa: E402
from numba.core import event as _event  # noqa: E402
from numba.experimental import structref  # noqa: E402
from numba.extending import overload  # noqa: E402


def _locked_save(self, key, data) -> None:
    """numba's ``IndexDataCacheFile.save`` under an exclusive lock of the cache folder, the data
    file written before the index names it (numba's own save where the lock cannot be had: a
    folder outside numba's cache folder, a file system without ``flock``).

    Why: numba reads a function's index, picks the first free data-file number and writes the
    index, then the data, with no lock (numba issue 4807). Two processes compiling two overloads
    of one function at once (the workers of a campaign on a cold cache, the first run's helper
    of :mod:`uvms.app.first_compile`) can pick the same number, and the index then names a file
    that holds the other overload's machine code.
    """
    import fcntl

    root = _numba_config.CACHE_DIR
    here = os.path.abspath(self._cache_path)
    if not root or os.path.commonpath([here, os.path.abspath(root)]) != os.path.abspath(root):
        return NUMBA_SAVE(self, key, data)
    try:  # read-only suffices for flock: a folder shared by users whose umasks differ
        fd = os.open(os.path.join(here, ".uvms-cache-lock"), os.O_RDONLY | os.O_CREAT, 0o666)
    except OSError:
        return NUMBA_SAVE(self, key, data)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:  # no locks on this file system (NFS without lockd, some FUSE mounts)
            return NUMBA_SAVE(self, key, data)
        overloads = self._load_index()
        name = overloads.get(key)
        if name is None:
            taken = set(overloads.values())
            name = next(n for n in map(self._data_name, itertools.count(1)) if n not in taken)
        self._save_data(name, data)
        if overloads.get(key) != name:
            overloads[key] = name
            self._save_index(overloads)
    finally:
        os.close(fd)  # releases the lock


NUMBA_SAVE = _caching.IndexDataCacheFile.save  # numba's own, unlocked (tests show its race)


def lock_cache_writes() -> bool:
    """Make numba's on-disk cache writes safe between processes (:func:`_locked_save`), where
    the OS has ``flock`` (POSIX); returns whether they are locked. Runs when this module loads."""
    try:
        import fcntl  # noqa: F401
    except ImportError:  # Windows: numba's own writes
        return False
    _caching.IndexDataCacheFile.save = _locked_save
    return True


CACHE_WRITES_LOCKED = lock_cache_writes()  # the first run's helper needs them (uvms.app.first_compile)


_OURS: weakref.WeakSet = weakref.WeakSet()  # the dispatchers made by this module's njit
_compiling = threading.local()  # .stack: the dispatchers numba is compiling here, innermost last


def njit(fn=None, **options):
    """numba's ``njit`` (``@njit`` or ``@njit(cache=True, ...)``), whose dispatcher is uvms'
    compiled code: its machine code counts references inline (:func:`inline_reference_counts`),
    and its cache entries carry that choice in their key. Every uvms kernel and a compiled
    plugin use this one. A function that runs threads (``parallel=True``, ``nogil=True``) keeps
    numba's counts, and so does any uvms kernel whose code contains a parallel loop (a plugin's
    called from it). Compiled lazily: no signature (numba would compile it before it is marked)."""
    if fn is not None and not callable(fn):
        raise TypeError("uvms.compiled.njit compiles lazily: give no signature")
    if fn is None:
        return lambda f: njit(f, **options)
    disp = _numba_njit(**options)(fn)
    return disp if options.get("parallel") or options.get("nogil") else _ours(disp)


def _ours(disp):
    _OURS.add(disp)
    cache = getattr(disp, "_cache", None)
    key = getattr(cache, "_index_key", None)  # numba's NullCache (no cache=True) has none
    if key is not None:
        cache._index_key = lambda sig, codegen: (*key(sig, codegen), COUNTS_KEY)
    return disp


def plain_update(builder, count, op: str):
    """Load ``*count`` (a pointer to numba's count, a machine word), add (``op="add"``) or
    subtract one, store it; returns the new count: a reference count's update where no other
    thread changes it at once (:func:`inline_reference_counts`; ``tools/refcounts.py``)."""
    from llvmlite import ir
    from numba.core.runtime import nrtdynmod

    new = getattr(builder, op)(builder.load(count), ir.Constant(nrtdynmod._word_type, 1))
    builder.store(new, count)
    return new


def _plain_counts_ir() -> str:
    """``NRT_incref`` and ``NRT_decref`` as plain arithmetic on the count (load, add or subtract
    one, store; the destructor called when the count reaches zero), marked ``alwaysinline``."""
    from llvmlite import ir
    from numba.core import cgutils
    from numba.core.runtime import nrtdynmod

    word = nrtdynmod._word_type
    m = ir.Module("uvms_plain_counts")
    dtor = ir.Function(m, ir.FunctionType(ir.VoidType(), [nrtdynmod._pointer_type]), "NRT_MemInfo_call_dtor")
    for name, op in (("NRT_incref", "add"), ("NRT_decref", "sub")):
        fn = ir.Function(m, nrtdynmod.incref_decref_ty, name)
        fn.attributes.add("alwaysinline")
        [ptr] = fn.args
        b = ir.IRBuilder(fn.append_basic_block())
        with cgutils.if_likely(b, cgutils.is_not_null(b, ptr)):
            new = plain_update(b, b.bitcast(ptr, word.as_pointer()), op)
            if op == "sub":
                with cgutils.if_unlikely(b, b.icmp_unsigned("==", new, ir.Constant(word, 0))):
                    b.call(dtor, [ptr])
        b.ret_void()
    return str(m)


def _for_linking(module):
    """What numba's ``_get_module_for_linking`` makes of ``module``: a copy whose exported
    functions are ``linkonce_odr``, for callers to link in and inline."""
    import llvmlite.binding as llb

    mod = module.clone()
    for fn in mod.functions:
        if not fn.is_declaration and fn.linkage == llb.Linkage.external:
            fn.linkage = "linkonce_odr"
    return mod


def _inline_counts(library) -> None:
    """Replace, in ``library``'s final module (its machine code), every call of ``NRT_incref``
    and ``NRT_decref`` by the plain update, inlined. Callers keep linking in numba's module,
    calls included, so that their own pruning still finds the pairs across the call."""
    import llvmlite.binding as llb

    mod = library._final_module
    functions = {f.name for f in mod.functions}
    if functions & _THREADED:
        return  # a parallel loop inside (a parfor, e.g. a plugin's): its threads share counts
    names = functions & {"NRT_incref", "NRT_decref"}
    if not names:
        return
    library._shared_module = _for_linking(mod)
    for name in names:
        mod.get_function(name).linkage = "available_externally"  # the linker takes ours instead
    plain = llb.parse_assembly(_PLAIN_COUNTS_IR)
    plain.triple, plain.data_layout = mod.triple, mod.data_layout
    mod.link_in(plain)
    for name in ("NRT_incref", "NRT_decref"):
        mod.get_function(name).linkage = "internal"  # never the symbol the runtime exports
    pm = llb.create_new_module_pass_manager()
    pm.add_always_inliner_pass()
    pm.add_global_dead_code_eliminate_pass()
    pm.run(mod, library._codegen._pass_builder(opt=0))


_THREADED = {"numba_parallel_for", "do_scheduling_signed", "do_scheduling_unsigned"}  # numba's parfors


def _optimize_final_module(library) -> None:
    """numba's optimisation of a library's final module (its reference-count pruning
    included), then, for the library of a uvms dispatcher, :func:`_inline_counts`."""
    NUMBA_OPTIMIZE_FINAL(library)
    stack = getattr(_compiling, "stack", None)
    # the dispatcher's own library only (numba names it after the function): not numba's runtime
    # (made during a process's first compile), nor the process-wide subroutines and parfor
    # kernels finalised during that compile, whose machine code others may call
    if stack and stack[-1] in _OURS and library.name == stack[-1].py_func.__qualname__:
        _inline_counts(library)


class _Compiling(_event.Listener):
    """Keeps :data:`_compiling`'s stack: a library is finalised inside its dispatcher's compile."""

    def on_start(self, ev):
        if not hasattr(_compiling, "stack"):
            _compiling.stack = []
        _compiling.stack.append(ev.data["dispatcher"])

    def on_end(self, ev):
        _compiling.stack.pop()


def inline_reference_counts() -> bool:
    """Make uvms' compiled code count references with plain, inlined updates; runs when this
    module loads; returns whether it does.

    numba counts the references to every array and StructRef a compiled function touches
    (each view, each struct field read) and prunes the pairs it can prove redundant. What is
    left is a call of ``NRT_incref`` or ``NRT_decref`` per update, never inlined (the pruning
    finds them by name), each an atomic instruction so that threads running compiled code at
    once (``nogil=True``, ``parallel=True``) keep the counts right: some 500 pairs per step of
    the paper mission, about a tenth of its loop (docs/performance.md, "Reference counts", has
    the measurements). After numba's passes (its pruning included), the machine code of a
    uvms dispatcher (one made by :func:`njit`; its own library, not the runtime's or numba's
    subroutines') gets the plain update inlined instead of the calls. numba's runtime is left
    as it is, and so is the compiled code of any other package in the process.

    Plain updates are right as long as no other thread changes the same counts while uvms'
    code runs. uvms' kernels hold the GIL, so they never run at once with each other or with
    Python; what could is other compiled code that releases the GIL (``nogil=True``,
    ``parallel=True``) in another thread and holds references to the same arrays or StructRefs
    (uvms' compiled state, arrays made in compiled code), or that calls uvms' kernels itself.
    Such a program needs ``UVMS_ATOMIC_REFCOUNTS=1``: numba's own counts in uvms' code too. A
    kernel whose code contains a parallel loop (numba's parfors, a plugin's ``parallel=True``
    function called from the step) keeps numba's counts by itself. The choice is part of uvms'
    cache folder's name and of every cache entry's key of uvms' dispatchers, so code compiled
    one way is never loaded the other. Without the numba internals this relies on
    (``CPUCodeLibrary._optimize_final_module``, llvmlite's new pass manager) or under numba's
    reference-count debugging, the counts stay numba's.
    """
    if _ATOMIC_WANTED or _numba_config.DEBUG_NRT:
        return False
    import llvmlite.binding as llb

    lib = _codegen.CPUCodeLibrary
    if not (hasattr(lib, "_optimize_final_module") and hasattr(llb, "create_new_module_pass_manager")
            and hasattr(_codegen.CPUCodegen, "_pass_builder")):
        return False
    if lib._optimize_final_module is not _optimize_final_module:
        lib._optimize_final_module = _optimize_final_module
        _event.register("numba:compile", _Compiling())
    return True


NUMBA_OPTIMIZE_FINAL = _codegen.CPUCodeLibrary._optimize_final_module  # numba's own
_PLAIN_COUNTS_IR = _plain_counts_ir()
INLINE_COUNTS = inline_reference_counts()
COUNTS_KEY = "uvms: reference counts inline" if INLINE_COUNTS else "numba's reference counts"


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


__all__ = ["Channels", "cache_dir", "generic", "inline_reference_counts", "kernels_cached", "njit",
           "python_field", "record", "struct"]
