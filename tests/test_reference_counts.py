"""uvms' compiled code counts references inline (uvms.compiled._refcounts.inline_reference_counts): its
machine code has no call of numba's NRT_incref / NRT_decref, the counts it leaves are numba's,
what it allocates is freed, and the two ways never share a cache entry."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest

from uvms import compiled
from uvms.compiled import _refcounts

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
needs_inline = pytest.mark.skipif(not _refcounts.INLINE_COUNTS,
                                  reason="UVMS_ATOMIC_REFCOUNTS=1: numba's own counts in this process")


def _views(a, n):
    """Views kept across a loop, a new array, a tuple of views: what numba counts."""
    out = np.empty((n, 3))
    s = 0.0
    for i in range(n):
        row = a[i % a.shape[0]]
        out[i] = row[:3]
        s += row[0]
    tail = out[1:]
    return tail, (tail, out[2]), s


def _library(disp):
    return disp.overloads[disp.signatures[0]].library


@needs_inline
def test_uvms_machine_code_has_no_reference_count_calls_and_what_callers_link_keeps_them():
    ours, numbas = compiled.njit(_views), numba.njit(_views)
    a = np.arange(12.0).reshape(4, 3)
    ours(a, 5)
    numbas(a, 5)
    mine, theirs = _library(ours), _library(numbas)
    assert "call void @NRT_incref" in theirs.get_llvm_str()  # what numba leaves: calls
    for call in ("call void @NRT_incref", "call void @NRT_decref"):
        assert call not in mine.get_llvm_str()
    assert "NRT_incref" not in mine.get_asm_str()
    # what a caller links in keeps numba's calls, so that the caller's pruning finds the pairs
    assert "call void @NRT_incref" in str(mine._get_module_for_linking())

    def caller(a, n):
        return ours(a, n)[2]

    numba_caller = numba.njit(caller)  # another package's code calling uvms': numba's counts
    assert numba_caller(a, 5) == ours(a, 5)[2]
    assert "call void @NRT_incref" in _library(numba_caller).get_llvm_str()
    uvms_caller = compiled.njit(caller)
    assert uvms_caller(a, 5) == ours(a, 5)[2]
    assert "call void @NRT_incref" not in _library(uvms_caller).get_llvm_str()


def test_the_runtime_and_code_compiled_after_uvms_keep_numbas_counts():
    """Only a uvms dispatcher's own machine code changes: numba's runtime, which numba builds
    inside the process's first compile (here a uvms dispatcher's), still defines and exports its
    NRT_incref / NRT_decref; numba's implementation of ``a.sum()`` compiled for it keeps numba's
    definitions; a numba function compiled afterwards calls them, and a threaded (parallel) uvms
    njit keeps them too, and so does a uvms kernel that calls a parallel function (its threads
    share the kernel's counts)."""
    probe = textwrap.dedent("""
        import numba, numpy as np
        from numba.core import codegen
        from numba.core.runtime import nrt
        from uvms.compiled import njit
        from uvms.compiled._refcounts import INLINE_COUNTS

        libraries = []
        create = codegen.CPUCodegen.create_library

        def recorded(self, name, **kw):
            libraries.append(create(self, name, **kw))
            return libraries[-1]

        codegen.CPUCodegen.create_library = recorded

        def views(a):
            out = np.empty((a.shape[0], 2))
            s = 0.0
            for i in range(a.shape[0]):
                row = a[i]
                out[i] = row[:2]
                s += row[0]
            return out[1:], (out[1:], out[2]), s + a.sum()

        a = np.ones((3, 2))
        ours = njit(views)
        ours(a)  # the process's first compile
        sums = [lib._final_module for lib in libraries if lib.name.endswith("array_sum_impl")]
        kept = bool(sums) and all("define linkonce_odr void @NRT_incref" in str(m) for m in sums)
        rt = nrt.rtsys.library  # built inside that compile
        exported = all(rt.get_function(n).linkage.name == "external" for n in ("NRT_incref", "NRT_decref"))
        theirs = numba.njit(views)
        theirs(a)
        threaded = njit(parallel=True)(views)
        threaded(a)
        parallel = numba.njit(parallel=True)(views)

        def calls_parallel(a):
            return parallel(a)[2]

        caller = njit(calls_parallel)  # a uvms kernel with a plugin's parallel loop inside
        caller(a)
        lib = lambda d: d.overloads[d.signatures[0]].library.get_llvm_str()
        print(INLINE_COUNTS, exported, kept, "atomicrmw" in rt.get_llvm_str(),
              "call void @NRT_incref" in lib(ours), "call void @NRT_incref" in lib(theirs),
              "call void @NRT_incref" in lib(threaded), "numba_parallel_for" in lib(caller),
              "define linkonce_odr void @NRT_incref" in lib(caller))
    """)
    env = {k: v for k, v in os.environ.items() if k not in ("UVMS_ATOMIC_REFCOUNTS", "NUMBA_DEBUG_NRT")}
    rc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=180, cwd=ROOT,
                        env=env)
    assert rc.returncode == 0, rc.stderr
    assert rc.stdout.split() == ["True", "True", "True", "True", "False", "True", "True", "True", "True"]


def test_uvms_njit_takes_numbas_forms_but_no_signature():
    def f(x):
        return x + 1.0

    forms = compiled.njit(f), compiled.njit(cache=False)(f), compiled.njit(f, cache=False)
    assert [g(1.0) for g in forms] == [2.0, 2.0, 2.0]
    assert compiled.njit(f, cache=False) in _refcounts._OURS
    with pytest.raises(TypeError, match="no signature"):
        compiled.njit("float64(float64)")(f)


def test_the_counts_uvms_code_leaves_are_numbas():
    """The reference counts of what compiled code returns (a view of a new array, views in a
    tuple) are the same from a uvms dispatcher as from numba's own."""
    ours, numbas = compiled.njit(_views), numba.njit(_views)
    a = np.arange(12.0).reshape(4, 3)
    r_ours, r_numbas = ours(a, 5), numbas(a, 5)
    for x, y in ((r_ours[0], r_numbas[0]), (r_ours[1][1], r_numbas[1][1])):
        assert x.base.refcount == y.base.refcount  # the MemInfo that numba allocated
        assert np.array_equal(x, y)
    count = r_ours[0].base.refcount
    again = ours(r_ours[0], 2), numbas(r_numbas[0], 2)  # a result passed back in: counts as before
    assert r_ours[0].base.refcount == count == r_numbas[0].base.refcount
    assert again[0][2] == again[1][2] == r_ours[0][0, 0] + r_ours[0][1, 0]


@pytest.mark.parametrize("atomic", ["0", "1"])
def test_what_uvms_code_allocates_and_drops_is_freed(atomic):
    """20 000 arrays of 80 kB made and dropped in a loop of a uvms dispatcher leave the peak
    memory where it was (a decrement that never reached zero would free nothing: 1.6 GB)."""
    probe = textwrap.dedent("""
        import resource, sys
        import numpy as np
        from uvms.compiled import njit
        from uvms.compiled._refcounts import INLINE_COUNTS

        @njit
        def churn(n):
            s = 0.0
            for i in range(n):
                s += np.ones(10000)[0]
            return s

        churn(1)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        assert churn(20000) == 20000.0
        print(INLINE_COUNTS, (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024)
    """)
    rc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, cwd=ROOT,
                        env={**os.environ, "UVMS_ATOMIC_REFCOUNTS": atomic})
    assert rc.returncode == 0, rc.stderr
    inline, growth_mb = rc.stdout.split()
    assert inline == ("True" if atomic == "0" else "False")
    assert float(growth_mb) < 50.0, growth_mb


def test_code_compiled_one_way_is_never_loaded_the_other(tmp_path):
    """A uvms dispatcher's cache entry carries how it counts references: a process with the
    other choice compiles its own entry instead of loading the first one's machine code, in a
    folder shared by both (``NUMBA_CACHE_DIR``); uvms' own cache folder differs between the two,
    so that whether the step is compiled (``kernels_cached``) is known for each."""
    (tmp_path / "kernel_mod.py").write_text(textwrap.dedent("""
        from uvms.compiled import njit

        @njit(cache=True)
        def twice(a):
            b = a[1:]
            return 2.0 * b.sum()
    """))
    probe = ("import sys, numpy as np\nsys.path.insert(0, sys.argv[1])\nimport kernel_mod\n"
             "assert kernel_mod.twice(np.arange(4.0)) == 12.0\n"
             "from uvms.compiled import cache_dir\n"
             "print(sum(kernel_mod.twice.stats.cache_hits.values()), cache_dir().name)\n")
    folders = set()

    def hits(atomic: str) -> int:
        env = {**os.environ, "UVMS_ATOMIC_REFCOUNTS": atomic, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
        rc = subprocess.run([sys.executable, "-c", probe, str(tmp_path)], capture_output=True, text=True,
                            timeout=120, cwd=ROOT, env=env)
        assert rc.returncode == 0, rc.stderr
        n, folder = rc.stdout.split()
        folders.add((atomic, folder))
        return int(n)

    assert [hits("0"), hits("1"), hits("0"), hits("1")] == [0, 0, 1, 1]
    assert len(folders) == 2 and len({f for _, f in folders}) == 2
