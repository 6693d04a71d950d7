"""Freed memory stays with the process: no page faults for every large tensor.

glibc's malloc serves a request above its mmap threshold (128 KiB at first, adapting up to
32 MiB) with a fresh ``mmap`` and gives it back to the kernel with ``munmap`` on ``free``.
The next tensor of that size is then a new mapping, and each of its 4 KiB pages faults (and
is zeroed by the kernel) on first touch. A HetGPPO update allocates and frees tensors of
hundreds of MB per layer and minibatch (reverse transport: 4096 samples x 8 agents x 7
neighbours x 256 features is 235 MB), so on a reverse-transport iteration the process spent a
third of its CPU time in the kernel: 10.2 s of system time against 21.8 s of user time, 3.1
million page faults (the former ``benchmarks/allocator.py``, docs/performance_history.md).

:func:`keep_freed_memory` tells glibc to serve every request from its heap (``M_MMAP_MAX`` 0)
and to keep what is freed at the top of it (``M_TRIM_THRESHOLD`` 2 GiB, ``M_TOP_PAD`` 64 MiB),
so the pages of a freed tensor are reused by the next one. The arithmetic is unchanged (bit
for bit the same weights); the process keeps its peak heap (40-55% more peak resident
memory on that iteration). :func:`rllib_cohet.process_setup.setup_process` calls it where a
process is ours (the CLI, our EnvRunners, envs and Learners; not on import), so the driver,
EnvRunners, Learners and Tune trials do. ``RLLIB_COHET_MALLOC=default`` in
the environment leaves glibc's defaults; a C library other than glibc (macOS, musl) is left
as it is.
"""

from __future__ import annotations

import ctypes
import os
import sys

#: glibc's ``mallopt`` parameters (malloc.h).
M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_MAX = -1, -2, -4
#: Free memory at the top of the heap kept before it is returned (mallopt takes an int).
TRIM_THRESHOLD = 2**31 - 1
#: Extra bytes the heap grows by at each ``brk`` (fewer system calls).
TOP_PAD = 64 << 20
#: The environment variable that opts out (value ``default``).
OPT_OUT = "RLLIB_COHET_MALLOC"

_applied: bool | None = None


def keep_freed_memory() -> bool:
    """Sets glibc's malloc to keep freed memory (see the module's docstring), once per
    process; returns whether it is set (False: opted out, or not glibc)."""
    global _applied
    if _applied is not None:
        return _applied
    _applied = False
    if os.environ.get(OPT_OUT, "").strip().lower() == "default" or not sys.platform.startswith(
            "linux"):
        return False
    try:
        libc = ctypes.CDLL(None)
        version, mallopt = libc.gnu_get_libc_version, libc.mallopt  # glibc has both
    except (OSError, AttributeError):
        return False
    version.restype = ctypes.c_char_p
    if not version():
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    _applied = all(mallopt(param, value) == 1 for param, value in (
        (M_MMAP_MAX, 0), (M_TRIM_THRESHOLD, TRIM_THRESHOLD), (M_TOP_PAD, TOP_PAD)))
    return _applied
