"""Hydra callbacks of the app (``hydra.callbacks`` in a config)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig


class SweepFolder(Callback):
    """Creates the sweep's folder before the sweeper starts, so that a sweeper can keep its own files there
    (the Optuna sweeper's SQLite study, ``storage: sqlite:///${hydra.sweep.dir}/optuna.db``)."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        Path(config.hydra.sweep.dir).mkdir(parents=True, exist_ok=True)
