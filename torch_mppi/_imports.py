"""Importing without the cyclic garbage collector: a context manager for the package's own heavy imports.

Importing torch, Hydra, Rerun and the rest creates about a million objects and almost no garbage, yet the
collector runs over and over while they load, each full collection walking everything loaded so far. On a
2-core CPU that was about 0.3 s of the app's startup (measured with ``gc.callbacks`` while
``python -m torch_mppi.run`` loaded its modules). Inside :func:`without_collections` the collector is paused;
on leaving it is switched back on only if it was on before, so a caller's own choice stands.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def without_collections() -> Iterator[None]:
    """Pause the cyclic garbage collector for the block (reference counting still frees what it can)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
