"""torch_mppi/outputs.py: the progress bar's compiling phase and the summary line."""

from __future__ import annotations

import io
import time

from torch_mppi.outputs import COMPILING, Progress, summary


def test_progress_shows_compiling_then_restarts_its_timer():
    out = io.StringIO()
    bar = Progress(10, "acrobot", compiles=True, file=out)
    time.sleep(1.2)  # the first command compiling: the phase's timer keeps ticking meanwhile
    shown = out.getvalue()
    assert f"acrobot: {COMPILING}" in shown and "00:01" in shown
    bar(1, 10)  # the first step is done: the bar starts again, so its ETA counts compiled steps only
    assert bar.bar.n == 1 and bar.bar.format_dict["elapsed"] < 1.0
    assert bar.bar.desc.startswith("acrobot (compiled in 1.")
    for k in range(2, 11):
        bar(k, 10)
    bar.close()
    assert bar.bar.n == 10 and not bar._ticker.is_alive()


def test_progress_without_compiling_or_disabled():
    out = io.StringIO()
    bar = Progress(3, "cartpole", file=out)
    for k in range(1, 4):
        bar(k, 3)
    bar.close()
    assert "compiling" not in out.getvalue() and "3/3" in out.getvalue()
    quiet = io.StringIO()
    silent = Progress(3, "cartpole", enabled=False, compiles=True, file=quiet)
    silent(1, 3)
    silent.close()
    assert quiet.getvalue() == "" and silent._ticker is None


def test_summary_lines():
    ok = {"status": "ok", "success": True, "swingup_time": 3.61, "compute_ms_p50": 5.3, "realtime_factor": 1.9}
    assert summary("acrobot", ok) == "acrobot: success, swing-up 3.6 s, 5.3 ms/step, 1.9x real time"
    compiled = dict(ok, compiled=True, compile_seconds=18.24, compute_ms_p50=0.52, realtime_factor=19.0)
    assert summary("acrobot", compiled).endswith("0.5 ms/step, 19x real time, compiled in 18.2 s")
    refused = {"status": "config_error", "error": "config error: x=1"}
    assert summary("acrobot", refused) == "acrobot: config_error: config error: x=1"
