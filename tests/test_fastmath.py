"""The polynomial sine and cosine of compiled float32 code, against float64 torch."""

import math
import subprocess
import sys

import pytest
import torch

from torch_mppi.fastmath import as_numbers, register_lowering, sin_and_cos, sin_cos
from torch_mppi.inductor import compile_graph


def angles(limit: float, n: int = 200_000) -> torch.Tensor:
    g = torch.Generator().manual_seed(3)
    x = (torch.rand(n, generator=g, dtype=torch.float64) * 2 - 1) * limit
    quadrants = torch.arange(-40, 41, dtype=torch.float64) * (math.pi / 4)  # the ends of the reduction's range
    near = quadrants[:, None] + torch.tensor([-1e-6, 0.0, 1e-6], dtype=torch.float64)
    return torch.cat((x, near.flatten(), torch.tensor([0.0, -0.0]))).to(torch.float32)


def worst_errors(fn, x: torch.Tensor) -> tuple[float, float]:
    s, c = fn(x)
    exact = x.double()  # the float32 angle itself is what is evaluated
    return float((s.double() - exact.sin()).abs().max()), float((c.double() - exact.cos()).abs().max())


def test_tensor_form_is_accurate_to_float32():
    # (eager torch.sin: 3.6e-8, the compiler's SLEEF sine: 1.0e-7; 1.2e-7 is 2 units in the last place near 1)
    assert max(worst_errors(sin_cos, angles(40.0))) < 1.5e-7
    assert max(worst_errors(sin_cos, angles(4000.0))) < 2e-7


@pytest.mark.compile
def test_fused_operator_compiles_to_the_polynomial():
    assert register_lowering()
    x = angles(40.0)
    graph = compile_graph(lambda t: sin_cos(t, fused=True), [x])
    assert max(worst_errors(graph, x)) < 1.3e-7
    # the compiled values are the polynomial's (not torch.sin's): they match the tensor form to rounding
    for got, want in zip(graph(x), sin_cos(x)):
        torch.testing.assert_close(got, want, rtol=0, atol=3e-7)


@pytest.mark.compile
def test_quarter_operator_compiles_to_the_polynomial_without_reduction():
    from torch_mppi.fastmath import quarter_sin_and_cos

    assert register_lowering()
    x = angles(math.pi / 4)
    x = x[x.abs() <= math.pi / 4]
    with as_numbers():
        graph = compile_graph(lambda t: quarter_sin_and_cos(t), [x])
    assert max(worst_errors(graph, x)) < 1.3e-7
    s, c = torch.ops.torch_mppi.quarter_sin_cos_v1(x)  # run as it is: torch's
    assert torch.equal(s, torch.sin(x)) and torch.equal(c, torch.cos(x))
    assert torch.equal(quarter_sin_and_cos(x.double())[0], x.double().sin())  # eagerly, float64: torch's


def test_fused_operator_run_eagerly_is_torch_sin_and_cos():
    x = angles(10.0, 1000)
    s, c = torch.ops.torch_mppi.sin_cos_v1(x)
    assert torch.equal(s, torch.sin(x)) and torch.equal(c, torch.cos(x))


def test_torch_sin_and_cos_are_the_fused_pair_only_in_float32_cpu_code_traced_for_compiling():
    x32, x64 = angles(5.0, 100), angles(5.0, 100).double()
    assert torch.equal(torch.sin(x32), x32.sin())  # eagerly: torch.sin itself
    with as_numbers():
        s, c = torch.sin(x32), x32.cos()
        torch.testing.assert_close(s, x32.double().sin().float(), rtol=0, atol=1.5e-7)
        torch.testing.assert_close(c, x32.double().cos().float(), rtol=0, atol=1.5e-7)
        assert torch.sin(x32) is s  # one pair per tensor: the sine and cosine of x32 are computed once
        assert torch.equal(sin_and_cos(x64)[1], torch.cos(x64))  # float64: torch.cos
    traced = compile_graph(lambda t: (torch.sin(t), torch.cos(t) * 2.0), [x32])
    for got, want in zip(traced(x32), (x32.double().sin(), 2.0 * x32.double().cos())):
        torch.testing.assert_close(got.double(), want, rtol=0, atol=3e-7)


@pytest.mark.compile
def test_dtype_rules_patch_is_undone_after_compiling():
    from torch._inductor.dtype_propagation import DtypePropagationOpsHandler

    before = DtypePropagationOpsHandler.__dict__["__init__"]
    compile_graph(lambda t: (t * 2.0 + 1.0,), [torch.ones(8)])
    assert DtypePropagationOpsHandler.__dict__["__init__"] is before


@pytest.mark.cli
def test_without_custom_operators_the_fused_forms_are_the_torch_functions():
    """torch < 2.4 has no ``torch.library.custom_op``: importing still works and ``fused=True`` is torch's."""
    code = (
        "import torch\n"
        "del torch.library.custom_op\n"
        "from torch_mppi import fastmath\n"
        "x = torch.linspace(0.1, 3.0, 50)\n"
        "assert not fastmath.OPERATORS and not fastmath.register_lowering()\n"
        "s, c = fastmath.sin_cos(x, fused=True)\n"
        "assert torch.equal(s, torch.sin(x)) and torch.equal(c, torch.cos(x))\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
