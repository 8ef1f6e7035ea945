"""torch_mppi: batched Model Predictive Path Integral control in PyTorch."""

from torch_mppi._process import without_collections

with without_collections():  # torch and the rest load faster (torch_mppi._process)
    import torch_mppi.compiled  # noqa: F401  (registers the compiled engine of compile=True)
    from torch_mppi.controllers import (
        CEM,
        MPPI,
        LogMPPI,
        PredictiveSampling,
        SamplingController,
        SmoothMPPI,
        TsallisMPPI,
    )
    from torch_mppi.costs import swingup_cost
    from torch_mppi.metrics import evaluate
    from torch_mppi.noise import ColoredNoise, GaussianNoise
    from torch_mppi.sim import mismatched, simulate

__version__ = "0.1.0"
__all__ = [
    "CEM", "MPPI", "ColoredNoise", "GaussianNoise", "LogMPPI", "PredictiveSampling", "SamplingController", "SmoothMPPI",
    "TsallisMPPI", "evaluate", "mismatched", "simulate", "swingup_cost",
]
