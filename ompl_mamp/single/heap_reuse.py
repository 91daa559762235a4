"""Keep freed memory for reuse. A lattice search allocates and frees tens of MB per call (its node
arrays as they grow, the other trucks' stacked tracks), and glibc's malloc hands every block over
its mmap threshold back to the kernel when it is freed, so the next call faults fresh zeroed pages
in again: on the 75 captured calls of n10-free-000, 6 % of the replay was the kernel's clear_page
(perf) and it took 1.9-2.6 s of system time. With the mmap threshold at 32 MB and the trim
threshold at 256 MB malloc reuses those blocks (0.7-0.9 s); at most 256 MB of freed heap stays
resident. Elsewhere than glibc this does nothing.
"""

from __future__ import annotations

import ctypes
import functools
import platform

MMAP_THRESHOLD = 32 << 20  # glibc's largest (DEFAULT_MMAP_THRESHOLD_MAX on 64-bit)
TRIM_THRESHOLD = 256 << 20
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # mallopt's parameter numbers (malloc.h)


@functools.cache
def reuse_freed_memory() -> bool:
    """Set glibc's thresholds, once per process; False where malloc is not glibc's."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    mallopt = ctypes.CDLL(None).mallopt
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
