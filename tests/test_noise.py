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


def test_low_rank_factor_gives_the_same_sample_on_every_joint():
    noise = GaussianNoise(2, factor=torch.tensor([[10.0], [10.0]], dtype=F64), dtype=F64)
    eps = noise.sample((1000, 5), torch.Generator().manual_seed(0))
    assert torch.equal(eps[..., 0], eps[..., 1])
    assert float(eps[..., 0].std()) == pytest.approx(10.0, rel=0.05)
    torch.testing.assert_close(noise.sigma, torch.full((2, 2), 100.0, dtype=F64))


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
        ({"factor": torch.ones(3, 1)}, "factor has shape"),
    ],
)
def test_bad_covariances_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GaussianNoise(2, **kwargs)


def test_wiener_paths_have_zero_mean_variance_nu_t_and_the_gaussian_density():
    """The report's eq. 1.5-1.7: increments with <dxi^2> = nu dt give x(t) ~ N(0, nu t)."""
    from torch_mppi.noise import WienerProcess

    nu, dt, steps, n = 0.7, 0.01, 200, 20000
    process = WienerProcess(nu, dtype=F64)
    paths = process.paths(n, steps, dt, torch.Generator().manual_seed(5))[..., 0]  # (n, steps + 1)
    for i in (10, 50, 200):
        t = i * dt
        x = paths[:, i]
        assert abs(float(x.mean())) < 4 * (nu * t / n) ** 0.5  # 4 standard errors
        assert float(x.var()) == pytest.approx(nu * t, rel=4 * (2 / n) ** 0.5)
        # Kolmogorov-Smirnov distance to the CDF of eq. 1.7's Gaussian
        xs = x.sort().values
        cdf = 0.5 * (1 + torch.erf(xs / (2 * nu * t) ** 0.5))
        ecdf = torch.arange(1, n + 1, dtype=F64) / n
        assert float((cdf - ecdf).abs().max()) < 1.63 / n**0.5  # the 1% critical value
        # the density integrates to one and peaks at 1 / sqrt(2 pi nu t)
        grid = torch.linspace(-6 * (nu * t) ** 0.5, 6 * (nu * t) ** 0.5, 2001, dtype=F64)
        assert float(torch.trapezoid(process.density(grid, t), grid)) == pytest.approx(1.0, abs=1e-6)
    # independent increments: the variance grows linearly, not faster
    v = paths.var(0)
    assert float(v[200] / v[100]) == pytest.approx(2.0, rel=0.06)


def _lowbias32(h):
    """The lowbias32 hash on uint32 NumPy arrays (independent of the torch code's int32 arithmetic)."""
    import numpy as np

    h = h.astype(np.uint32)
    h ^= h >> np.uint32(16)
    h *= np.uint32(0x7FEB352D)
    h ^= h >> np.uint32(15)
    h *= np.uint32(0x846CA68B)
    h ^= h >> np.uint32(16)
    return h


@pytest.mark.parametrize("count, key", [(1, 0), (7, 12345), (4096, -7), (10001, 2**31 - 2)])
def test_counter_normals_follow_their_documented_algorithm(count, key):
    """hash(hash(i) ^ key) -> 24-bit uniforms in (0, 1) -> Box-Muller; the pair's first halves, then the second."""
    import numpy as np

    from torch_mppi.noise import counter_normal, counter_normal_pair

    n = (count + 1) // 2
    i = np.arange(2 * n, dtype=np.uint32)
    bits = _lowbias32(_lowbias32(i) ^ np.uint32(key & 0xFFFFFFFF)) >> np.uint32(8)
    u = bits.astype(np.float64) * 2.0**-24 + 2.0**-25
    r, a = np.sqrt(-2.0 * np.log(u[:n])), 2 * np.pi * u[n:]
    expected = np.concatenate((r * np.cos(a), r * np.sin(a)))[:count]
    key_t = torch.tensor(key, dtype=torch.int32)
    got = counter_normal(count, key_t, torch.float64)
    np.testing.assert_allclose(got.numpy(), expected, rtol=0, atol=1e-12)
    first, second = counter_normal_pair(n, key_t, torch.float64)  # the two independent halves of the pairs
    np.testing.assert_allclose(torch.cat((first, second))[:count].numpy(), expected, rtol=0, atol=1e-12)


def test_the_two_halves_of_the_pairs_are_independent_standard_normals():
    from torch_mppi.noise import counter_normal_pair

    first, second = counter_normal_pair(200_000, torch.tensor(99, dtype=torch.int32), torch.float64)
    for z in (first, second):
        assert abs(float(z.mean())) < 0.01 and abs(float(z.std()) - 1.0) < 0.01
    assert abs(float(torch.corrcoef(torch.stack((first, second)))[0, 1])) < 0.01
    assert abs(float(torch.corrcoef(torch.stack((first**2, second**2)))[0, 1])) < 0.01  # not just uncorrelated


@pytest.mark.parametrize("count, key", [(1, 0), (7, 12345), (4096, -7), (10001, 2**31 - 2)])
def test_counter_planes_follow_their_documented_algorithm(count, key):
    """Five hashes per element (hash(hash(j count + i) ^ key)) -> R^2 = -2 log(u1 u2), its share w = u3 in the first
    plane, each plane's direction from 24 bits (an angle in (0, pi/4), the octant); standard_pair joins the planes'
    halves."""
    import numpy as np

    from torch_mppi.noise import counter_normal_planes

    i = np.arange(5 * count, dtype=np.uint32)
    bits = _lowbias32(_lowbias32(i) ^ np.uint32(key & 0xFFFFFFFF)) >> np.uint32(8)
    u = (bits.astype(np.float64) * 2.0**-24 + 2.0**-25).reshape(5, count)
    squared = -2.0 * np.log(u[0] * u[1])
    r1, r2 = np.sqrt(squared * u[2]), np.sqrt(squared * (1.0 - u[2]))
    expected = []
    for r, b in ((r1, bits[3 * count:4 * count]), (r2, bits[4 * count:])):  # b: the direction's 24 bits
        t = (b >> np.uint32(3)).astype(np.float64) * (np.pi / 4 * 2.0**-21) + np.pi / 4 * 2.0**-22
        swap = (b >> np.uint32(2)) & np.uint32(1)
        x, y = np.where(swap == 1, np.sin(t), np.cos(t)), np.where(swap == 1, np.cos(t), np.sin(t))
        sign_x = 1.0 - 2.0 * ((b >> np.uint32(1)) & np.uint32(1))
        sign_y = 1.0 - 2.0 * (b & np.uint32(1))
        expected += [r * sign_x * x, r * sign_y * y]
    key_t = torch.tensor(key, dtype=torch.int32)
    got = [z for plane in counter_normal_planes(count, key_t, F64) for z in plane]
    for g, e in zip(got, expected):
        np.testing.assert_allclose(g.numpy(), e, rtol=0, atol=1e-12)
    size = 2 * count - 1  # an odd size: the second plane's last element is cut
    first, second = GaussianNoise(1, std=1.0, dtype=F64).standard_pair((size,), key_t)
    np.testing.assert_allclose(first[:, 0].numpy(), np.concatenate((expected[0], expected[2]))[:size], rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(second[:, 0].numpy(), np.concatenate((expected[1], expected[3]))[:size], rtol=0,
                               atol=1e-12)


def test_the_four_sets_of_the_planes_are_independent_standard_normals():
    from torch_mppi.noise import counter_normal_planes

    n = 200_000
    sets = [z for plane in counter_normal_planes(n, torch.tensor(-4321, dtype=torch.int32), F64) for z in plane]
    ecdf = torch.arange(1, n + 1, dtype=F64) / n
    for z in sets:
        assert abs(float(z.mean())) < 0.01 and abs(float(z.std()) - 1.0) < 0.01
        cdf = 0.5 * (1 + torch.erf(z.sort().values / 2**0.5))
        assert float((cdf - ecdf).abs().max()) < 1.63 / n**0.5  # Kolmogorov-Smirnov at 1%
    z = torch.stack(sets)
    off_diagonal = ~torch.eye(4, dtype=torch.bool)
    assert float(torch.corrcoef(z)[off_diagonal].abs().max()) < 0.01
    assert float(torch.corrcoef(z**2)[off_diagonal].abs().max()) < 0.01  # not just uncorrelated
    squared = (z**2).sum(0)  # chi-square with 4 degrees of freedom: mean 4, variance 8
    assert float(squared.mean()) == pytest.approx(4.0, rel=0.01)
    assert float(squared.var()) == pytest.approx(8.0, rel=0.03)


@pytest.mark.parametrize("rng, dtype, colored", [("counter", F64, False), ("torch", F64, False),
                                                 ("counter", torch.float32, False), ("counter", F64, True)],
                         ids=["counter", "torch", "counter-float32", "colored"])
def test_a_combined_pair_is_the_function_of_the_pair(rng, dtype, colored):
    from torch_mppi.noise import ColoredNoise

    noise = (ColoredNoise(2, std=1.5, beta=1.0, dtype=dtype, rng=rng) if colored
             else GaussianNoise(2, std=1.5, dtype=dtype, rng=rng))
    shape = (7, 3, 5)  # (N, batch, K)
    drawn = noise.draw_pair(shape, torch.Generator().manual_seed(3))
    first, second = noise.standard_pair(shape, drawn)
    assert first.shape == second.shape == (*shape, 2)
    combined = noise.combined_pair(shape, drawn, lambda n, z: n * torch.exp(0.5 * z))
    assert torch.equal(combined, first * torch.exp(0.5 * second))
