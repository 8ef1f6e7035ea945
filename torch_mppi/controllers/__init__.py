"""Sampling controllers behind one small interface (:class:`SamplingController`)."""

from torch_mppi.controllers.base import Diagnostics, Samples, SamplingController
from torch_mppi.controllers.mppi import MPPI, free_energy, mppi_weights, path_integral_gain

__all__ = ["MPPI", "Diagnostics", "SamplingController", "Samples", "free_energy", "mppi_weights", "path_integral_gain"]
