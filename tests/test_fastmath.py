"""The float32 sine and cosine of compiled kernels against float64 references."""

import math

import torch

from torch_mppi.compiled import compile_graph
from torch_mppi.fastmath import fast_sincos
from torch_mppi.systems.base import as_numbers, sincos


def test_fast_sincos_is_accurate_over_many_turns():
    x64 = torch.cat((torch.linspace(-1e4, 1e4, 400_001, dtype=torch.float64),
                     torch.arange(-64, 65, dtype=torch.float64) * (math.pi / 4)))  # quadrant edges too
    x = x64.float()
    s, c = fast_sincos(x)
    exact = x.double()  # the float32 angles themselves
    assert (s.double() - torch.sin(exact)).abs().max() < 2e-7
    assert (c.double() - torch.cos(exact)).abs().max() < 2e-7
    assert s.dtype == c.dtype == torch.float32


def test_fast_sincos_propagates_nonfinite_values():
    s, c = fast_sincos(torch.tensor([float("nan"), float("inf"), -float("inf")]))
    assert torch.isnan(s).all() and torch.isnan(c).all()


def test_compiled_kernel_gives_the_same_values_as_eager():
    x = torch.linspace(-50, 50, 4099)
    graph = compile_graph(lambda t: fast_sincos(t), [x])
    s, c = graph(x)
    es, ec = fast_sincos(x)
    torch.testing.assert_close(s, es, rtol=0, atol=1e-7)
    torch.testing.assert_close(c, ec, rtol=0, atol=1e-7)


def test_sincos_switches_only_while_tracing_float32():
    x32, x64 = torch.tensor([0.3]), torch.tensor([0.3], dtype=torch.float64)
    assert torch.equal(sincos(x32)[0], torch.sin(x32))  # eager: the library functions
    with as_numbers():
        assert torch.equal(sincos(x32)[0], fast_sincos(x32)[0])
        assert torch.equal(sincos(x64)[0], torch.sin(x64))  # float64 keeps them while tracing too
