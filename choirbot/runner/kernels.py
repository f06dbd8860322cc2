"""The same arithmetic on every x86-64 machine: a run's processes use numpy's and
OpenBLAS's AVX2 kernels, whatever else the CPU offers.

Both libraries pick their kernels when they load, by the CPU: numpy's AVX-512 loops
where the CPU has AVX-512, OpenBLAS's SkylakeX kernels on Intel's AVX-512 CPUs and its
Zen kernels on AMD's. The kernels differ in their last bits (an order of summation, a
polynomial), and a closed-loop run turns a last bit into a millimetre: the flagship
ended at three places on three kinds of machine, a sample apart (measured, by forcing
each library's choice with the two variables below on one machine; docs/speed.md).
Pinned to the AVX2 kernels, which every x86-64 CPU with AVX2 and FMA runs (Intel
since 2013, AMD since 2015), a run repeats to the bit across machines: a sweep's runs on
a mixed cluster, a soak's on any CI machine. A variable the user set wins.
"""

from __future__ import annotations

import platform
from collections.abc import MutableMapping

#: numpy: its dispatched targets to leave out (names from ``__cpu_dispatch__``).
NUMPY_VARIABLE = "NPY_DISABLE_CPU_FEATURES"
#: OpenBLAS: the kernels to use (Haswell's are AVX2 and FMA).
OPENBLAS_VARIABLE = "OPENBLAS_CORETYPE"
OPENBLAS_KERNELS = "Haswell"


def _numpy_cpu() -> tuple[dict[str, bool], list[str]]:
    """numpy's view of this CPU: its features, and the targets it dispatches to."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return dict(__cpu_features__), list(__cpu_dispatch__)


def above_avx2(targets: list[str]) -> list[str]:
    """The dispatch targets beyond AVX2 (numpy 2.4 names ``X86_V4``, ``AVX512_ICL``...;
    older numpy ``AVX512F``, ``AVX512_SKX``...)."""
    return [t for t in targets if t == "X86_V4" or t.startswith("AVX512")]


def pin_kernels(env: MutableMapping[str, str]) -> None:
    """Set both variables in ``env`` (for processes yet to start: each library reads its
    own when it loads), on an x86-64 CPU with AVX2 and FMA; elsewhere (ARM, older CPUs,
    where the Haswell kernels would not run) nothing."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return
    features, targets = _numpy_cpu()
    if not (features.get("AVX2") and features.get("FMA3")):
        return
    env.setdefault(NUMPY_VARIABLE, " ".join(above_avx2(targets)))
    env.setdefault(OPENBLAS_VARIABLE, OPENBLAS_KERNELS)
