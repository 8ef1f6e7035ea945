"""The app's process: imports without the cyclic garbage collector, and an allocator that keeps the memory it
frees.

**Imports.** Importing torch, Hydra, Rerun and the rest creates about a million objects and almost no garbage,
yet the collector runs over and over while they load, each full collection walking everything loaded so far
(about 0.3 s of the app's startup on a 2-core CPU, timed with ``gc.callbacks``). Inside
:func:`without_collections` the collector is paused; on leaving it is switched back on only if it was on
before, so a caller's own choice stands. In the app's own process (:func:`app_process`) the loaded objects are
also moved out of the collector's reach on leaving (``gc.freeze()``): else the first collection after the
pause walks all of them at once (0.1-0.17 s there). A program that imports the package keeps its collector as
it was: nothing of it is frozen.

**Memory.** A compiled command allocates its intermediate buffers on every call and frees them at its end
(1.6 MB each at K = 4096, T = 100). glibc's allocator adapts its thresholds as it goes, and with some sequences
of sizes it hands freed memory back to the system and faults it in again, page by page, on the next command:
smooth MPPI's command (K = 4096) took 73-249 page faults per call in some processes, 0-13 once the thresholds
were fixed. :func:`keep_freed_memory` (called by the app's :func:`torch_mppi.run.run` and by ``experiments/bench.py``)
fixes the thresholds instead (``mallopt``, as the environment variables ``MALLOC_MMAP_THRESHOLD_`` and
``MALLOC_TRIM_THRESHOLD_`` would): buffers below 256 MiB come from the heap, and the heap keeps up to 1 GiB of
freed memory. The process's resident memory then stays at its peak.

**Switches.** ``TORCH_MPPI_OFF`` (a comma-separated list) switches pieces off one by one, to measure what each
earns (``experiments/rent.py``): ``gc_pause`` (:func:`without_collections`), ``allocator``
(:func:`keep_freed_memory`), and the private TorchInductor hooks of
:data:`torch_mppi.inductor.TESTED_ON` by their names (``compile_cache`` among them).
"""

from __future__ import annotations

import gc
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache

APP_MODULE = "torch_mppi.run"
APP_SCRIPT = "torch-mppi"
OFF_ENV = "TORCH_MPPI_OFF"


def switched_off() -> frozenset[str]:
    """The pieces named in ``TORCH_MPPI_OFF`` (see the module's docstring)."""
    return frozenset(name.strip() for name in os.environ.get(OFF_ENV, "").split(",") if name.strip())


def app_process() -> bool:
    """Whether this process is the app's command line: ``python [options] -m torch_mppi.run ...`` or the
    ``torch-mppi`` console script (read from ``sys.orig_argv``, the interpreter's own command line)."""
    argv = list(getattr(sys, "orig_argv", ()))
    ran_module = any(a == "-m" and b == APP_MODULE for a, b in zip(argv, argv[1:]))
    return ran_module or os.path.basename(sys.argv[0] if sys.argv else "") == APP_SCRIPT


@contextmanager
def without_collections() -> Iterator[None]:
    """Pause the cyclic garbage collector for the block (reference counting still frees what it can); in the
    app's process, freeze what the block loaded before the collector is back on."""
    enabled = gc.isenabled()
    if "gc_pause" in switched_off():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        if app_process():
            gc.freeze()
        if enabled:
            gc.enable()


# glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


@cache
def keep_freed_memory(mmap_threshold: int = 1 << 28, trim_threshold: int = 1 << 30) -> bool:
    """Serve allocations below ``mmap_threshold`` bytes from the heap and keep freed memory until more than
    ``trim_threshold`` is free at the heap's top (glibc's ``mallopt``; see the module's docstring). For the whole
    process, from now on; once per process. Returns whether it applied (False where the C library is not glibc)."""
    import ctypes
    import platform

    if platform.libc_ver()[0] != "glibc" or "allocator" in switched_off():
        return False
    try:
        mallopt = ctypes.CDLL("libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, mmap_threshold)) and bool(mallopt(_M_TRIM_THRESHOLD, trim_threshold))
