"""numba's code-generation target is fixed where the host runs it (``obe.numba_target``): the
deep kernels' reassociated sums then come out in one order on Intel and AMD CPUs alike (the
bit-for-bit check of a retrained deep seed: tests/results/test_published_data.py)."""
import os
import re
import subprocess
import sys

import pytest

from obe import numba_target

AVX512 = set(numba_target.NEEDS) | {"sse4_2"}


@pytest.fixture
def clean_env(monkeypatch):
    monkeypatch.delenv("NUMBA_CPU_NAME", raising=False)
    return monkeypatch


def test_pins_the_target_on_an_avx512_host(clean_env):
    assert numba_target.pin(AVX512) == numba_target.TARGET
    assert os.environ["NUMBA_CPU_NAME"] == numba_target.TARGET


@pytest.mark.parametrize("missing", ["avx512bw", "avx512vl", "avx2"])
def test_keeps_the_host_target_where_the_target_cannot_run(clean_env, missing):
    assert numba_target.pin(AVX512 - {missing}) is None
    assert "NUMBA_CPU_NAME" not in os.environ


def test_a_users_setting_wins(clean_env):
    clean_env.setenv("NUMBA_CPU_NAME", "haswell")
    assert numba_target.pin(AVX512) == "haswell"
    assert os.environ["NUMBA_CPU_NAME"] == "haswell"


def test_host_flags_reads_cpuinfo(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nflags\t\t: fpu avx2 avx512f\n\nflags\t: other\n")
    assert numba_target.host_flags(str(info)) == {"fpu", "avx2", "avx512f"}
    assert numba_target.host_flags(str(tmp_path / "missing")) == set()


_ASM = """
import sys
if sys.argv[1] == "numba_first":
    import numba
import numba
import numpy as np
import obe

@numba.njit(fastmath={"reassoc", "contract"})
def total(x):
    acc = np.float32(0)
    for v in x:
        acc += v
    return acc

total(np.ones(64, np.float32))
print(next(iter(total.inspect_asm().values())))
"""


def _asm(order: str, cpu_name: str | None) -> str:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CPU_NAME"}
    if cpu_name:
        env["NUMBA_CPU_NAME"] = cpu_name
    asm = subprocess.run([sys.executable, "-c", _ASM, order], env=env, capture_output=True,
                         text=True, timeout=120, check=True).stdout
    return re.sub(r"\S*_ZN\S*", "SYMBOL", asm)  # mangled names carry a per-process tag


@pytest.mark.parametrize("order", ["obe_first", "numba_first"])
def test_every_obe_process_compiles_for_the_target(order):
    """A fresh process that imports obe (also after numba) compiles a reassociated sum to the
    same machine code as one told the target explicitly, where the host has it; on other
    hosts, to the host's own code. (On an AMD Zen 4 host the two targets' code differs: 512-
    against 256-bit lanes.)"""
    want = numba_target.TARGET if set(numba_target.NEEDS) <= numba_target.host_flags() else None
    assert _asm(order, None) == _asm(order, want)
