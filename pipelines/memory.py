"""How an in-process `mrc sweep` keeps the memory a chunk frees for the next chunk.

Each chunk allocates the same arrays again (the model, the roots, the fields, the tables and the
parquet buffers). Given back to the system, they come back as fresh pages that Linux must fault
in and zero: with every column, that was ≈ 2.5 of ≈ 37 core-seconds per 10 M points for
numpy's arrays (glibc) and ≈ 1–2.5 s of system time for polars' (its jemalloc). Both settings
affect the whole process (its freed memory goes back to the system less eagerly), so `mrc
sweep` makes them for in-process runs only: not the library call `run_sweep`, nor Dask
workers, whose memory management relies on freed memory going back.
"""

import ctypes
import os
import sys

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters
REUSED_BELOW_BYTES = 256 << 20


def reuse_freed_memory() -> bool:
    """Have glibc keep the arrays a chunk frees (all below 256 MB) on its heap for the next
    chunk, instead of unmapping them (`mallopt`). False where the C library is not glibc."""
    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(
            libc.mallopt(M_MMAP_THRESHOLD, REUSED_BELOW_BYTES)
            and libc.mallopt(M_TRIM_THRESHOLD, 2 * REUSED_BELOW_BYTES)
        )
    except (OSError, AttributeError):
        return False


POLARS_ALLOCATOR_ENV = "_RJEM_MALLOC_CONF"  # polars' jemalloc reads it when polars is imported
POLARS_DECAY = "dirty_decay_ms:30000,muzzy_decay_ms:30000"


def keep_polars_freed_memory() -> bool:
    """Have polars' allocator keep freed pages for 30 s (jemalloc's dirty and muzzy decay:
    polars sets 0.5 s and 1 s on import and appends this variable to its own setting, so ours
    wins) so that the next chunk's tables and parquet buffers reuse them. An every-column
    10 M-point study on tmpfs made 230,000–260,000 page faults instead of 660,000–900,000 and
    ran in 17.6–17.7 s instead of 18.4–19.2, its peak RSS 1.30–1.41 GB instead of 1.08–1.12.
    Only before polars is imported (False after, or when the user has set the variable: theirs
    is kept)."""
    if "polars" in sys.modules or POLARS_ALLOCATOR_ENV in os.environ:
        return False
    os.environ[POLARS_ALLOCATOR_ENV] = POLARS_DECAY
    return True
