"""Importing without the cyclic garbage collector: a context manager for the package's own heavy imports.

Importing torch, Hydra, Rerun and the rest creates about a million objects and almost no garbage, yet the
collector runs over and over while they load, each full collection walking everything loaded so far (about
0.3 s of the app's startup on a 2-core CPU, timed with ``gc.callbacks``). Inside :func:`without_collections`
the collector is paused; on leaving it is switched back on only if it was on before, so a caller's own choice
stands.

In the app's own process (``python -m torch_mppi.run`` or the ``torch-mppi`` script, :func:`app_process`) the
loaded objects are also moved out of the collector's reach on leaving (``gc.freeze()``), as the app's entry
does anyway: else the first collection after the pause walks all of them at once (0.1-0.17 s there). A program
that imports the package keeps its collector as it was: nothing of it is frozen.
"""

from __future__ import annotations

import gc
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

APP_MODULE = "torch_mppi.run"
APP_SCRIPT = "torch-mppi"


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
    gc.disable()
    try:
        yield
    finally:
        if app_process():
            gc.freeze()
        if enabled:
            gc.enable()
