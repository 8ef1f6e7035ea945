"""torch_mppi: batched Model Predictive Path Integral control in PyTorch."""

from torch_mppi.controllers import MPPI, SamplingController
from torch_mppi.costs import swingup_cost
from torch_mppi.metrics import evaluate
from torch_mppi.noise import GaussianNoise
from torch_mppi.sim import mismatched, simulate

__version__ = "0.1.0"
__all__ = ["MPPI", "GaussianNoise", "SamplingController", "evaluate", "mismatched", "simulate", "swingup_cost"]
