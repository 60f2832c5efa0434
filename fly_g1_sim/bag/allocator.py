"""Keeping the recorder's large transient buffers out of the malloc heap (issue #6: flat resident memory).

The writer builds every chunk in memory (about ``chunk_size`` bytes, copied two or three times while it is
serialized and written), and a backlog fills the hand-over queue. glibc serves blocks of at least its mmap
threshold (128 KiB) with their own mappings, returned to the OS on free, but by default it raises that
threshold to the size of every mmapped block that is freed (up to 32 MiB): after the first chunk, chunk
buffers come from the heap, where freed space between live blocks stays resident, so the resident size keeps
the pages of the largest backlog or burst seen so far. :func:`fix_mmap_threshold` sets the threshold once
(``mallopt(M_MMAP_THRESHOLD)``, which also turns the dynamic adjustment off), so large buffers always get
mappings of their own. It changes only where blocks come from, never their contents; where the C library is
not glibc it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util

M_MMAP_THRESHOLD = -3
"""glibc ``<malloc.h>`` parameter number of ``mallopt``."""


def fix_mmap_threshold(nbytes: int) -> bool:
    """Serve allocations of at least ``nbytes`` [bytes] by mmap, with glibc's dynamic threshold off.

    Returns True if glibc accepted it; False where ``mallopt`` is not available (not glibc) or ``nbytes`` is
    out of glibc's range (0 < nbytes <= 32 MiB on 64-bit).
    """
    if nbytes <= 0:
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return mallopt(M_MMAP_THRESHOLD, int(nbytes)) == 1
