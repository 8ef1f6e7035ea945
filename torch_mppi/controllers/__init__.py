"""Sampling controllers behind one small interface (:class:`SamplingController`), one file a variant.

Every module of this package is imported here, so a variant defined in a new file (a class with a ``name``)
is registered in :data:`CONTROLLERS` and becomes ``controller=NAME`` of the app with no other change.
"""

import importlib
import pkgutil

from torch_mppi.controllers.base import CONTROLLERS, Diagnostics, PlanState, Samples, SamplingController
from torch_mppi.controllers.cem import CEM
from torch_mppi.controllers.gain import path_integral_gain
from torch_mppi.controllers.log_mppi import LogMPPI
from torch_mppi.controllers.mppi import MPPI, free_energy, mppi_weights
from torch_mppi.controllers.predictive_sampling import PredictiveSampling
from torch_mppi.controllers.smooth_mppi import SmoothMPPI
from torch_mppi.controllers.system_noise import SystemNoiseMPPI
from torch_mppi.controllers.tsallis_mppi import TsallisMPPI, tsallis_log_weights

for _module in pkgutil.iter_modules(__path__):  # variants in files of their own register themselves
    importlib.import_module(f"{__name__}.{_module.name}")

__all__ = [
    "CEM", "CONTROLLERS", "MPPI", "Diagnostics", "LogMPPI", "PlanState", "PredictiveSampling", "SamplingController",
    "Samples", "SmoothMPPI", "SystemNoiseMPPI", "TsallisMPPI", "free_energy", "mppi_weights", "path_integral_gain",
    "tsallis_log_weights",
]
