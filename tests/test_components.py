"""Code written on (..., n) tensors, run on the rollout's components when traced: the same numbers, and a graph
of per-component operations (no stacked buffer) for the operations the components support."""

import pytest
import torch
from torch.fx.experimental.proxy_tensor import make_fx

from torch_mppi.components import Components, Stacked, component_mode, components_of, layout_view, state_view
from torch_mppi.fastmath import as_numbers

F64 = torch.float64
GOAL = torch.tensor([3.0, 0.0, -1.0, 0.5], dtype=F64)
W = torch.tensor([10.0, 1.0, 10.0, 1.0], dtype=F64)
Q = torch.tensor([[2.0, 0.5, 0.0, 0.0], [0.5, 1.0, 0.0, 0.0], [0.0, 0.0, 3.0, 0.0], [0.0, 0.0, 0.0, 1.0]], dtype=F64)

# expressions a user writes on x (..., K, 4) and u (..., K, 1)
EXPRESSIONS = {
    "weighted": lambda x, u: ((x - GOAL) ** 2 * W).sum(-1) + 0.01 * (u * u).sum(dim=-1),
    "indexing": lambda x, u: 10 * torch.cos(x[..., 0]) + x[..., 1:3].sum(-1) - x[..., [0, 3]].mean(-1) * u[..., 0],
    "unbind": lambda x, u: (lambda q, qd, r, rd: q * rd - torch.sin(r) * qd)(*x.unbind(-1)),
    "matrix": lambda x, u: ((x - GOAL) @ Q * (x - GOAL)).sum(-1),
    "where": lambda x, u: torch.where(x[..., 0] > 0, x[..., 1], -x[..., 1]) + torch.clamp(x, max=0.5).sum(-1),
    "stack": lambda x, u: torch.stack((x[..., 0] ** 2, torch.cos(x[..., 2])), dim=-1).sum(-1),
    "cat": lambda x, u: torch.cat((x[..., :2], u), dim=-1).abs().sum(-1),
    "reflected": lambda x, u: (1.0 - x).sum(-1) + (GOAL / (2.0 + x.abs())).sum(-1) - (2 ** x[..., 1]),
    "batch index": lambda x, u: x[:, :, 2] + x[0][..., 1],
    "fallback": lambda x, u: torch.linalg.vector_norm(x, dim=-1) + x.amax(-1),  # on the stacked tensor
}
PER_COMPONENT = set(EXPRESSIONS) - {"fallback"}


def traced(fn, *inputs):
    with as_numbers():
        return make_fx(fn)(*inputs)


@pytest.mark.parametrize("name", list(EXPRESSIONS))
def test_expressions_on_components_equal_the_tensor_code(name):
    expr = EXPRESSIONS[name]
    g = torch.Generator().manual_seed(2)
    x_t, u_t = torch.randn(4, 3, 8, generator=g, dtype=F64), torch.randn(1, 3, 8, generator=g, dtype=F64)

    def on_components(x_t, u_t):
        with component_mode():
            return (expr(state_view(Components(x_t.unbind(0))), layout_view(u_t)),)

    graph = traced(on_components, x_t, u_t)
    expected = expr(x_t.movedim(0, -1), u_t.movedim(0, -1))
    torch.testing.assert_close(graph(x_t, u_t)[0], expected, rtol=1e-12, atol=1e-12)
    stacked = [n for n in graph.graph.nodes if n.op == "call_function" and ("cat" in str(n.target) or "stack" in str(
        n.target))]
    constants = [n for n in graph.graph.nodes if n.op == "get_attr"]
    if name in PER_COMPONENT:
        assert not stacked and not constants  # per-component operations, constants as literals
    else:
        assert stacked


def test_a_stacked_tensor_answers_like_a_tensor():
    parts = [torch.full((2, 3), float(i)) for i in range(4)]
    x = Stacked(parts)
    assert x.shape == (2, 3, 4) and x.ndim == 3 and x.size(-1) == 4 and len(x) == 2 and x.dtype == torch.float32
    torch.testing.assert_close(x.tensor(), torch.stack(parts, -1))
    assert x[..., 2] is parts[2]  # the component itself
    assert isinstance(x + 1.0, Stacked) and torch.equal((x * 2.0)[..., 3], parts[3] * 2.0)
    broadcast = Stacked([torch.ones(3), torch.zeros(2, 3)])  # components broadcast to the batch shape
    assert broadcast.shape == (2, 3, 2) and components_of(broadcast)[0].shape == (2, 3)


def test_eager_views_are_component_by_component_in_memory():
    x = Components(torch.arange(8.0).reshape(4, 2).unbind(0))
    view = state_view(x)
    assert isinstance(view, torch.Tensor) and view.shape == (2, 4) and view[..., 1].is_contiguous()
    controls = torch.arange(6.0).reshape(1, 6)
    assert layout_view(controls).shape == (6, 1) and layout_view(controls).data_ptr() == controls.data_ptr()
