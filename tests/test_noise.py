import pytest
import torch

from torch_mppi.noise import GaussianNoise

F64 = torch.float64


def test_samples_have_the_covariance_and_are_seeded():
    sigma = torch.tensor([[4.0, 1.2], [1.2, 1.0]], dtype=F64)
    noise = GaussianNoise(2, sigma=sigma, dtype=F64)
    eps = noise.sample((4000, 50), torch.Generator().manual_seed(0))
    assert eps.shape == (4000, 50, 2)
    flat = eps.reshape(-1, 2)
    torch.testing.assert_close(flat.T @ flat / flat.shape[0], sigma, atol=0.03, rtol=0)
    again = noise.sample((4000, 50), torch.Generator().manual_seed(0))
    assert torch.equal(eps, again)
    torch.testing.assert_close(noise.precision, torch.linalg.inv(sigma))


def test_diagonal_std():
    noise = GaussianNoise(3, std=torch.tensor([1.0, 2.0, 3.0]), dtype=F64)
    torch.testing.assert_close(noise.sigma, torch.diag(torch.tensor([1.0, 4.0, 9.0], dtype=F64)))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"sigma": torch.tensor([[1.0, 2.0], [2.0, 1.0]])}, "positive definite"),
        ({"sigma": torch.tensor([[1.0, 0.5], [0.0, 1.0]])}, "symmetric"),
        ({"sigma": torch.eye(3)}, "shape"),
        ({"std": -1.0}, "std"),
        ({}, "exactly one"),
    ],
)
def test_bad_covariances_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GaussianNoise(2, **kwargs)
