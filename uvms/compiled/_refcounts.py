"""Reference counts inline in uvms' machine code: a patch of numba's final optimisation.

Private: authors of tasks, controllers and schemes never meet it; :func:`uvms.compiled.njit`
marks the dispatchers it applies to. docs/performance.md, "Reference counts", has what it buys
(measured) and the condition under which it is right.
"""

from __future__ import annotations

import threading
import weakref

from numba.core import codegen as _codegen
from numba.core import config as _numba_config
from numba.core import event as _event

from ._cache import ATOMIC_WANTED

_OURS: weakref.WeakSet = weakref.WeakSet()  # the dispatchers made by uvms.compiled.njit
_compiling = threading.local()  # .stack: the dispatchers numba is compiling here, innermost last


def mark(disp):
    """Make ``disp`` (a numba dispatcher) uvms' compiled code: its library counts references
    inline and its cache entries carry that choice in their key; returns ``disp``."""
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
    once (``nogil=True``, ``parallel=True``) keep the counts right. After numba's passes (its
    pruning included), the machine code of a uvms dispatcher (one made by
    :func:`uvms.compiled.njit`; its own library, not the runtime's or numba's subroutines') gets
    the plain update inlined instead of the calls. numba's runtime is left as it is, and so is
    the compiled code of any other package in the process.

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
    if ATOMIC_WANTED or _numba_config.DEBUG_NRT:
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
