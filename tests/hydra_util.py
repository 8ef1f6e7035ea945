"""Shared helpers of the Hydra-app tests: compose the app's config without running it, and a subprocess env."""

from __future__ import annotations

import os
from pathlib import Path

from hydra import compose, initialize_config_dir

from torch_mppi.run import CONF_DIR

REPO = Path(__file__).resolve().parents[1]


def compose_cfg(*overrides: str):
    """``conf/config.yaml`` composed with ``overrides`` (no HydraConfig: for ``run``/``build`` in tests)."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def env() -> dict[str, str]:
    """The environment of a CLI subprocess: this checkout first on the path, no Hydra tracebacks, no display."""
    e = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    e["PYTHONPATH"] = str(REPO) + os.pathsep + e.get("PYTHONPATH", "")
    e["MPLBACKEND"] = "Agg"
    return e
