#!/usr/bin/env python3
"""How many reference-count updates the compiled loop makes per step, and where they come from.

    python tools/refcounts.py [MISSION.yaml] [--duration S] [--top N]

numba adds one to an array's or StructRef's reference count (``NRT_incref``) for every view,
struct field or argument that compiled code keeps, and subtracts it again (``NRT_decref``);
its pruning pass removes the pairs it can prove redundant. This tool counts the ones that are
left (in uvms' machine code they are inlined, :func:`uvms.compiled._refcounts.inline_reference_counts`,
so they are counted in a build that keeps them calls): it compiles the mission's step into a
new, empty kernel cache with numba's own calls (``UVMS_ATOMIC_REFCOUNTS=1``) and a counter
update that records its caller's return address, runs the mission, and maps the addresses onto
the compiled functions (their symbols in the cached object code). Two processes: the first
compiles, the second loads the step from that cache, where the functions' addresses are known.
The user's kernel cache is not touched.

A developer's tool of docs/performance.md ("Reference counts"); it relies on numba internals
(``nrtdynmod._define_atomic_inc_dec``, the cache's object code), as uvms.compiled relies on
others (``CPUCodeLibrary._optimize_final_module``).
"""

from __future__ import annotations

import argparse
import bisect
import collections
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
N = 1 << 22  # ring buffer of return addresses per kind (a power of two)
_KEEP: list = []  # the ring buffers, alive to the end of the process


def _install_recorder():
    """numba's counter update (``nrt_atomic_add`` / ``nrt_atomic_sub``, inlined into NRT_incref /
    NRT_decref) as a plain update that also records the return address of NRT_incref /
    NRT_decref in ring buffers that this process allocates."""
    import llvmlite.binding as llb
    import numpy as np
    from llvmlite import ir
    from numba.core.runtime import nrtdynmod

    from uvms.compiled._refcounts import plain_update

    bufs = {"add": np.zeros(N, np.uint64), "sub": np.zeros(N, np.uint64), "n": np.zeros(2, np.uint64)}
    for k, a in bufs.items():
        llb.add_symbol(f"uvms_rc_{k}", a.ctypes.data)
    i32, i64 = ir.IntType(32), ir.IntType(64)

    def global_array(module, name, n):
        return module.globals.get(name) or ir.GlobalVariable(module, ir.ArrayType(i64, n), name)

    def inc_dec(module, op, ordering):
        # uvms' plain update (the new count returned, as numba's atomic form does), then the recording
        fn = ir.Function(module, ir.FunctionType(i64, [i64.as_pointer()]), name=f"nrt_atomic_{op}")
        fn.attributes.add("alwaysinline")
        b = ir.IRBuilder(fn.append_basic_block())
        new = plain_update(b, fn.args[0], op)
        slot = b.gep(global_array(module, "uvms_rc_n", 2), [ir.Constant(i32, 0), ir.Constant(i32, int(op == "sub"))])
        n = b.load(slot)
        b.store(b.add(n, ir.Constant(i64, 1)), slot)
        ra_fn = module.globals.get("llvm.returnaddress") or ir.Function(
            module, ir.FunctionType(ir.IntType(8).as_pointer(), [i32]), "llvm.returnaddress")
        ra = b.ptrtoint(b.call(ra_fn, [ir.Constant(i32, 0)]), i64)
        idx = b.and_(n, ir.Constant(i64, N - 1))
        b.store(ra, b.gep(global_array(module, f"uvms_rc_{op}", N), [ir.Constant(i32, 0), idx]))
        b.ret(new)
        return fn

    nrtdynmod._define_atomic_inc_dec = inc_dec
    _KEEP.append(bufs)  # compiled code writes into them until the process ends, objects freed included
    return bufs


def _record_loaded_objects() -> dict:
    """The object code of every library numba loads from its cache, with the library."""
    from numba.core import codegen

    store: dict = {}
    unserialize = codegen.CPUCodeLibrary._unserialize.__func__

    def patched(cls, cg, state):
        lib = unserialize(cls, cg, state)
        if state[1] == "object":
            store[state[0]] = (lib, state[2][0])
        return lib

    codegen.CPUCodeLibrary._unserialize = classmethod(patched)
    return store


def _symbols(store: dict, scratch: Path) -> list[tuple[int, int, str]]:
    """(address, size, name) of every function in the loaded libraries, sorted."""
    out = []
    for k, (lib, obj) in enumerate(store.values()):
        path = scratch / f"lib{k}.o"
        path.write_bytes(obj)
        rows = []
        nm = subprocess.run(["nm", "-S", "--defined-only", str(path)], capture_output=True, text=True)
        for line in nm.stdout.splitlines():
            parts = line.split()
            if len(parts) == 4 and parts[2] in "tTWw":
                rows.append((int(parts[0], 16), int(parts[1], 16), parts[2], parts[3]))
        base = None
        for off, _, kind, name in rows:
            if kind == "T":
                try:
                    base = lib.get_pointer_to_function(name) - off
                    break
                except Exception:  # noqa: BLE001  (a symbol the engine does not export)
                    continue
        if base is not None:
            out += [(base + off, size, name) for off, size, _, name in rows]
    return sorted(out)


def _short(name: str) -> str:
    """uvms.model.hydrodynamics.hydro_terms for numba's mangled name of it."""
    if not name.startswith("_ZN"):
        return name
    s, parts = name[3:], []
    while s and s[0].isdigit():
        n = re.match(r"\d+", s).group()
        s = s[len(n):]
        parts.append(s[:int(n)])
        s = s[int(n):]
    return ".".join(parts).replace("_3clocals_3e", "<locals>")


def _child(args) -> int:
    os.environ["NUMBA_CACHE_DIR"] = args.cache
    sys.path.insert(0, str(ROOT))
    bufs = _install_recorder()
    store = _record_loaded_objects()
    from uvms.app.mission import load_mission
    from uvms.sim.simulation import Simulation

    mission = load_mission(args.mission)
    mission.duration = args.duration
    sim = Simulation(mission)
    sim.prepare()
    if args.phase == "compile":
        return 0
    syms = _symbols(store, Path(args.cache))
    starts = [a for a, _, _ in syms]

    def where(addr: int) -> str:
        i = bisect.bisect_right(starts, addr) - 1
        if i >= 0 and addr < syms[i][0] + syms[i][1]:
            return _short(syms[i][2])
        return "(outside the step's libraries)"

    bufs["n"][:] = 0
    sim.run()
    steps = round(mission.duration / mission.dt)
    print(f"{args.mission}: {steps} steps")
    for op, label in (("add", "NRT_incref"), ("sub", "NRT_decref")):
        n = int(bufs["n"][int(op == "sub")])
        seen = collections.Counter(bufs[op][:min(n, N)].tolist())
        per_fn = collections.Counter()
        for addr, k in seen.items():
            per_fn[where(addr)] += k
        total = sum(per_fn.values())
        print(f"{label}: {n / steps:.1f} per step, from {len(seen)} call sites; by calling function:")
        for name, k in per_fn.most_common(args.top):
            print(f"  {k / total * n / steps:7.1f}  {name}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mission", nargs="?", default=str(ROOT / "config/missions/paper.yaml"))
    p.add_argument("--duration", type=float, default=2.0, help="simulated seconds to count over")
    p.add_argument("--top", type=int, default=20)
    p.add_argument("--phase", choices=["compile", "count"], help=argparse.SUPPRESS)
    p.add_argument("--cache", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.phase:
        return _child(args)
    with tempfile.TemporaryDirectory(prefix="uvms-refcounts-") as cache:
        for phase in ("compile", "count"):
            cmd = [sys.executable, __file__, args.mission, "--duration", str(args.duration),
                   "--top", str(args.top), "--phase", phase, "--cache", cache]
            if subprocess.run(cmd, env={**os.environ, "UVMS_ATOMIC_REFCOUNTS": "1"}).returncode != 0:
                return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
