"""numpy's SIMD code paths, capped at AVX2 in every process that draws a figure: the committed
figures' bits then do not depend on whether the host has AVX-512.

numpy picks, at import, the widest SIMD variant of its maths loops (``log10``, ``exp``, ...)
that the CPU runs, and the AVX-512 variants round some results differently in the last bit.
matplotlib's log axes transform the data with numpy, so a figure on a log axis moves by a
rounding-level offset, which reaches a PDF's coordinates and, now and then, a PNG pixel.
Measured (2026-12-25, AMD EPYC ``znver5``, numpy 2.4.6, ``numpy.show_runtime()``: found
X86_V3 X86_V4 AVX512_ICL): the published-mode rebuild of every committed figure and table equals
the committed files (made on AVX2 hosts) but ``bonus_taylor.png``, ``moment_scaling.png`` and
``moment_scaling.pdf``; with numpy's AVX-512 groups disabled (``NPY_DISABLE_CPU_FEATURES``,
numpy's runtime switch) those three are byte-identical too.

So each figure command (its subparser sets ``draws_figure``; ``python -m obe plot``, ``theory
*-figure``, ``scaling-plot``) sets :data:`DISABLED` before numpy loads (names a host lacks are
no-ops). Only figures: training and tables keep numpy's host paths, because the committed run
data were made on hosts of both kinds and are checked bit for bit as they are (a cap there
could move a retrained Acrobot seed, whose dynamics call numpy's ``sin``/``cos``), and the
tables regenerate byte for byte on both kinds without it. A ``NPY_DISABLE_CPU_FEATURES`` set by
the user is left alone; numpy reads it once, at its import, so a process that loaded numpy
before (a test, a notebook) keeps the host's paths and :func:`pin` returns None.
"""
from __future__ import annotations

import os
import sys

VAR = "NPY_DISABLE_CPU_FEATURES"
#: numpy 2's names of its AVX-512 dispatch groups (``numpy.show_runtime()``)
DISABLED = "X86_V4 AVX512_ICL AVX512_SPR"


def pin() -> str | None:
    """Set :data:`VAR` to :data:`DISABLED` if numpy is not loaded yet; return the setting in
    force for numpy (None: numpy was loaded first, its dispatch is the host's)."""
    if "numpy" in sys.modules:
        return None
    return os.environ.setdefault(VAR, DISABLED)
