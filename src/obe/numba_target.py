"""numba's code-generation target, fixed wherever the host can run it: the deep results'
bits then do not depend on the CPU's make.

numba compiles for the host CPU by default, and LLVM's tuning for it decides how the kernels'
``reassoc`` sums (``obe.algorithms.deep.kernels``, ``fastmath={"reassoc", "contract"}``) are
split into vector lanes: Intel's AVX-512 targets prefer 256-bit vectors, AMD's ``znver4``
512-bit ones, so the same code sums in another order. Measured (2026-12-22): Acrobot DQN seed 0
of the committed block, retrained on an AMD EPYC (``znver4``), equals the committed rows (made
on an Intel Xeon) up to step 14,000 and then draws another curve; with ``NUMBA_CPU_NAME`` set
to ``skylake-avx512``, ``icelake-server`` or ``sapphirerapids`` it equals them bit for bit over
all 50,000 steps; ``haswell`` (AVX2 only) differs again.

So every ``obe`` process (a job of the DAG, a test, a benchmark) sets ``NUMBA_CPU_NAME`` to
:data:`TARGET` before numba loads, on every host whose CPU has the target's AVX-512 subsets
(Intel from Skylake-SP, AMD from Zen 4); elsewhere numba keeps the host's target and the deep
tables may differ in the last bits (README, *Speed*). A ``NUMBA_CPU_NAME`` set by the
user is left alone. The tabular kernels use no fast-math flag: their bits do not depend on the
target (the retrained tabular tables are bit-identical on both machines above).
"""
from __future__ import annotations

import os
import sys

#: LLVM's name of the target: the oldest Intel AVX-512 server core, whose tuning (256-bit
#: vectors) the later Intel targets share (same bits, above).
TARGET = "skylake-avx512"

#: The CPU flags (``/proc/cpuinfo``) the target's code needs.
NEEDS = ("avx", "avx2", "fma", "bmi2", "avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl")


def host_flags(cpuinfo: str = "/proc/cpuinfo") -> set[str]:
    """The host CPU's feature flags (empty where ``cpuinfo`` cannot be read: not Linux)."""
    try:
        with open(cpuinfo) as f:
            for line in f:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def pin(flags: set[str] | None = None) -> str | None:
    """Set ``NUMBA_CPU_NAME`` to :data:`TARGET` for this process where the host runs it; return
    the target in force (None: the host's own). It must run before numba's first compile, which
    importing ``obe`` ensures for every ``obe`` process."""
    if "NUMBA_CPU_NAME" in os.environ:
        return os.environ["NUMBA_CPU_NAME"] or None
    if not set(NEEDS) <= (host_flags() if flags is None else flags):
        return None
    os.environ["NUMBA_CPU_NAME"] = TARGET
    if "numba" in sys.modules:  # loaded before obe: read the setting again (numba's codegen
        sys.modules["numba"].core.config.reload_config()  # reads it at its first compile)
    return TARGET


def host_cpu() -> str:
    """LLVM's name for this CPU (what numba's "host" target compiles for, e.g. ``znver3`` or
    ``skylake-avx512``): it tells apart machines that ``/proc/cpuinfo`` names alike (an AMD
    EPYC with AVX-512 and one without both read "AMD EPYC"), whose bits and CPU seconds differ."""
    try:
        import llvmlite.binding as llvm

        return llvm.get_host_cpu_name()
    except Exception:  # noqa: BLE001 - a record without it, never a failed publish or run
        return "unknown"


def codegen_target() -> str:
    """The CPU numba compiles for in this process: ``NUMBA_CPU_NAME`` where set (the pin of
    :func:`pin`, or the user's), else ``host:<LLVM's name for this CPU>``. Two processes with
    the same value sum the deep kernels in the same order; a deep checkpoint records it, so a
    job is never resumed on a machine that would continue it in other bits."""
    return os.environ.get("NUMBA_CPU_NAME") or f"host:{host_cpu()}"
