"""Whether one command fits in memory, checked before any rollout: :func:`command_memory` estimates the bytes a
command's rollout keeps alive at its peak, :func:`available_memory` what the model's device has left (free GPU
memory, or the machine's available memory below a cgroup's limit), and :func:`check_memory` refuses a
``controller.num_samples`` that cannot fit, in one line with the numbers and the K that fits.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig

from torch_mppi.build import _error
from torch_mppi.systems import ControlAffineSystem

#: live values per sample and model step of one command, per state and control component: the measured peaks of
#: a command are about 5 (eager) and 12 (compiled) x (nx + nu) for the cart-pole, 14 (eager) for the 7-joint
#: arm, whose cost runs forward kinematics (docs/reliability.md)
LIVE_VALUES_PER_COMPONENT = 16


def available_memory(device: torch.device) -> tuple[int, str] | None:
    """Bytes a new allocation may take on ``device`` and where the number comes from (None: unknown)."""
    if device.type == "cuda":
        return torch.cuda.mem_get_info(device)[0], "free GPU memory (torch.cuda.mem_get_info)"
    found: tuple[int, str] | None = None
    try:
        import psutil

        found = int(psutil.virtual_memory().available), "available memory (psutil)"
    except ImportError:
        try:
            for line in open("/proc/meminfo"):
                if line.startswith("MemAvailable:"):
                    found = 1024 * int(line.split()[1]), "MemAvailable in /proc/meminfo"
        except OSError:
            pass
    try:  # a cgroup (v2) limit below what the machine has free
        limit = open("/sys/fs/cgroup/memory.max").read().strip()
        if limit != "max":
            left = int(limit) - int(open("/sys/fs/cgroup/memory.current").read())
            if found is None or left < found[0]:
                found = left, "the cgroup's memory.max less memory.current"
    except (OSError, ValueError):
        pass
    return found


def command_memory(cfg: DictConfig, model: ControlAffineSystem) -> int:
    """Bytes one command's rollout keeps alive at its peak, estimated: K x horizon x substeps x episodes x the
    dtype's size x :data:`LIVE_VALUES_PER_COMPONENT` x (nx + nu)."""
    node = cfg.controller
    steps = int(node.horizon) * int(node.get("substeps", 1))
    live = LIVE_VALUES_PER_COMPONENT * (model.nx + model.nu)
    size = torch.finfo(model.dtype).bits // 8
    return int(node.num_samples) * steps * int(cfg.sim.episodes) * size * live


def check_memory(cfg: DictConfig, model: ControlAffineSystem) -> None:
    """Refuse a command that cannot fit in the memory left on the model's device, with the numbers."""
    found = available_memory(model.device)
    if found is None:
        return
    have, where = found
    need = command_memory(cfg, model)
    if need <= have:
        return
    node, gb = cfg.controller, 1e9
    per_sample = need / int(node.num_samples)
    raise _error(
        f"controller.num_samples={node.num_samples} is not accepted: one command needs about {need / gb:.1f} GB "
        f"(K={node.num_samples} x horizon {node.horizon} x substeps {node.get('substeps', 1)} x "
        f"{cfg.sim.episodes} episode(s) x {torch.finfo(model.dtype).bits // 8} bytes x "
        f"{LIVE_VALUES_PER_COMPONENT * (model.nx + model.nu)} live values) but {have / gb:.1f} GB is free ({where}); "
        f"K <= {max(0, int(have // per_sample))} fits"
    )
