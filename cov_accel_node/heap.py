"""Large temporary arrays without fresh pages each time (glibc's malloc).

glibc gives an allocation above its mmap threshold (128 KB at start, raised as large
blocks are freed, up to 32 MB) a mapping of its own and unmaps it at free, and returns
free memory at the top of a heap to the system above its trim threshold: a 3 MB
covariance temporary then comes back as fresh pages, zeroed by the kernel and faulted
in one at a time. On this machine that cost about 3 us a page, 2.5 ms for 3 MB: in the
SLAM demo's full-map frame, 2,100 faults and 6 of the 11 ms of CPU the checks of an
answer took. Fixed thresholds keep freed blocks in the heap for the next array of that
size (the process keeps its peak of freed memory, tens of MB here, instead of giving it
back).
"""

from __future__ import annotations

import ctypes

M_TRIM_THRESHOLD = -1  # mallopt parameters (malloc.h)
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD = 32 * 1024 * 1024  # glibc's largest (HEAP_MAX_SIZE / 2 on 64-bit)
TRIM_THRESHOLD = 256 * 1024 * 1024


def keep_freed_memory() -> bool:
    """Set glibc's mmap and trim thresholds so that freed arrays up to 32 MB are reused
    (process-wide, from now on). False where the C library has no glibc ``mallopt``
    (nothing changes)."""
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the C library this process runs on
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)
                and mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
