import math

import pytest
import torch

from torch_mppi.integrators import euler, get_integrator, rk4, semi_implicit_euler
from torch_mppi.systems import Pendulum

F64 = torch.float64


def integrate(step, system, x, dt, t_end):
    u = torch.zeros(system.nu, dtype=F64)
    for _ in range(int(round(t_end / dt))):
        x = step(system, x, u, dt)
    return x


def test_orders_of_accuracy_on_the_linearised_pendulum():
    # small oscillation: theta(t) = a cos(w t) with w = sqrt(g / l); errors shrink as dt^p
    p = Pendulum(dtype=F64)
    a, w, t_end = 1e-4, math.sqrt(9.81), 1.0
    x0 = torch.tensor([a, 0.0], dtype=F64)
    exact = a * math.cos(w * t_end)
    for step, order in ((euler, 1), (semi_implicit_euler, 1), (rk4, 4)):
        errs = [abs(float(integrate(step, p, x0, dt, t_end)[0]) - exact) for dt in (0.01, 0.005)]
        assert math.log2(errs[0] / errs[1]) == pytest.approx(order, abs=0.3)


def test_semi_implicit_euler_uses_the_new_velocity():
    p = Pendulum(dtype=F64)
    x = torch.tensor([0.3, 0.0], dtype=F64)
    u = torch.zeros(1, dtype=F64)
    out = semi_implicit_euler(p, x, u, 0.1)
    v_new = 0.1 * -9.81 * math.sin(0.3)
    torch.testing.assert_close(out, torch.tensor([0.3 + 0.1 * v_new, v_new], dtype=F64))


def test_unknown_integrator_is_refused():
    with pytest.raises(ValueError, match="integrator='leapfrog'.*euler, semi_implicit_euler, rk4"):
        get_integrator("leapfrog")
