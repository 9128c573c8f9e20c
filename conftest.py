"""The suite's numbers do not depend on which x86 CPU runs it.

The recorded figures (``tests/benchmarks/data``) come from numpy's AVX2 kernels and OpenBLAS's
Haswell kernels; on a CPU with AVX-512, numpy and OpenBLAS pick other kernels whose results
differ in the last bits, and at the drivers' tiny scale a last bit can move a quantile break or
a tie and with it a recorded percentage. Both libraries read these settings when they are first
imported, which is after this file (pytest loads it before collecting anything); a setting the
caller already made wins. The simulator's own pin (XLA's instruction set) is part of the
product: ``mjxstack.jaxsetup``.
"""

import os
import platform
from importlib.metadata import version


def _numpy_at_least(major: int, minor: int) -> bool:
    try:
        return tuple(int(x) for x in version("numpy").split(".")[:2]) >= (major, minor)
    except (ValueError, ImportError):
        return False


if platform.machine().lower() in ("x86_64", "amd64"):
    # numpy 2.4 names its AVX-512 targets X86_V4, AVX512_ICL and AVX512_SPR (the names differ
    # before, and naming a target numpy does not build is an error: older numpy runs unpinned;
    # the oldest-versions run has no recorded figures)
    if _numpy_at_least(2, 4):
        os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", "X86_V4 AVX512_ICL AVX512_SPR")
    os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")
