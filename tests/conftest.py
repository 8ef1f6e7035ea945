import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).parent))  # the independent derivations in tests/lagrange.py


@pytest.fixture(scope="session")
def _session_compile_cache(tmp_path_factory):
    import hydra_util

    hydra_util.SESSION_CACHE = tmp_path_factory.mktemp("compile_cache")
    return hydra_util.SESSION_CACHE


@pytest.fixture(autouse=True)
def _no_persistent_compile_cache(monkeypatch, _session_compile_cache):
    """A test compiles afresh in its own process (the persistent compile cache off: the cache's own tests turn it
    on); CLI subprocesses started with ``hydra_util.env()`` share one folder of the session, never the user's."""
    monkeypatch.setenv("TORCH_MPPI_CACHE_DIR", "off")


@pytest.fixture(autouse=True)
def _seeded():
    torch.manual_seed(0)
    torch.set_num_threads(2)
    yield
