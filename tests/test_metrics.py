"""torch_mppi/metrics.py: the intervals (Wilson, bootstrap) against known values, and the per-episode metrics
of the benchmark (time upright, peak |u|, control rate, high-frequency share, ESS share) on made-up episodes."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from torch_mppi.metrics import aggregate, bootstrap_interval, evaluate, high_frequency_share, wilson_interval
from torch_mppi.sim import Episode
from torch_mppi.systems import Pendulum


@pytest.mark.parametrize("k, n, lo, hi", [(20, 20, 0.839, 1.0), (10, 20, 0.299, 0.701), (0, 20, 0.0, 0.161)])
def test_wilson_interval_known_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got[0] == pytest.approx(lo, abs=1e-3) and got[1] == pytest.approx(hi, abs=1e-3)


def test_bootstrap_of_a_constant_sample_is_a_point():
    assert bootstrap_interval([2.5] * 7) == (2.5, 2.5)
    assert bootstrap_interval([4.0]) == (4.0, 4.0)
    assert all(math.isnan(v) for v in bootstrap_interval([]))


def test_bootstrap_matches_a_numpy_percentile_bootstrap_with_the_same_seed():
    sample = np.array([2.1, 3.4, 2.8, 5.0, 3.9, 2.2, 4.4, 3.1, 2.9, 6.2])
    rng = np.random.default_rng(7)
    medians = [np.median(rng.choice(sample, size=sample.size, replace=True)) for _ in range(2000)]
    expected = np.percentile(medians, [2.5, 97.5])
    assert bootstrap_interval(sample, resamples=2000, seed=7) == pytest.approx(tuple(expected), abs=1e-12)
    lo, hi = bootstrap_interval(sample)  # the defaults are seeded: the same numbers twice
    assert (lo, hi) == bootstrap_interval(sample) and lo < np.median(sample) < hi


def test_bootstrap_width_matches_the_median_standard_error():
    # median of n normals: standard error sqrt(pi / 2) sigma / sqrt(n); the 95% interval spans about 3.92 of it
    x = np.random.default_rng(0).normal(10.0, 2.0, size=400)
    lo, hi = bootstrap_interval(x)
    assert hi - lo == pytest.approx(3.92 * math.sqrt(math.pi / 2) * 2.0 / 20.0, rel=0.2)
    assert lo < 10.0 < hi


def test_bootstrap_refuses_a_bad_level():
    with pytest.raises(ValueError, match="level=1.5"):
        bootstrap_interval([1.0, 2.0], level=1.5)


def test_high_frequency_share_of_sines():
    dt, t = 0.01, torch.arange(500, dtype=torch.float64) * 0.01
    slow, fast = torch.sin(2 * math.pi * 1.0 * t), torch.sin(2 * math.pi * 20.0 * t)
    u = torch.stack((slow, fast, slow + fast, torch.full_like(t, 3.0)))[..., None]  # (4, T, 1)
    share = high_frequency_share(u, dt)
    assert share[0] < 1e-6 and share[1] > 1 - 1e-6
    assert float(share[2]) == pytest.approx(0.5, abs=1e-6) and float(share[3]) == 0.0


def test_evaluate_time_upright_peak_rate_and_ess_share():
    model = Pendulum(dtype=torch.float64)
    T, dt = 10, 0.1
    up = torch.tensor([False, False, True, True, False, True, True, True, True, True, True])
    states = torch.where(up[:, None], model.upright(), model.hanging())
    u = torch.arange(T, dtype=torch.float64)[:, None] * torch.tensor([1.0, -1.0]).repeat(T // 2)[:, None]
    ep = Episode(time=torch.arange(T + 1, dtype=torch.float64) * dt, states=states, commands=u, applied=u,
                 costs=torch.zeros(T, dtype=torch.float64), dt=dt, diagnostics={"ess": torch.full((T,), 8.0)})
    m = evaluate(model, ep, num_samples=32)
    assert float(m["time_upright"]) == pytest.approx(8 * dt)
    assert float(m["peak_u"]) == 9.0  # commands 0, -1, 2, -3, ..., -9
    assert float(m["control_rate"]) == pytest.approx(np.abs(np.diff(u.numpy()[:, 0])).mean() / dt)
    assert float(m["ess_share"]) == 0.25
    assert "ess_share" not in evaluate(model, ep)  # no K given


def test_aggregate_adds_the_interval_of_the_swingup_time_and_the_new_means():
    per = {"success": torch.tensor([True, False, True, True]),
           "swingup_time": torch.tensor([3.0, float("nan"), 5.0, 4.0]),
           "energy": torch.ones(4), "effort": torch.ones(4), "smoothness": torch.zeros(4), "cost": torch.ones(4),
           "time_upright": torch.tensor([2.0, 0.0, 1.0, 1.0]), "peak_u": torch.tensor([1.0, 7.0, 2.0, 3.0]),
           "ess_share": torch.tensor([0.1, 0.2, 0.3, 0.4], dtype=torch.float64)}
    agg = aggregate(per)
    assert agg["swingup_time"] == 4.0 and agg["swingup_time_ci95"] == list(bootstrap_interval([3.0, 5.0, 4.0]))
    assert 3.0 <= agg["swingup_time_ci95"][0] <= 4.0 <= agg["swingup_time_ci95"][1] <= 5.0
    assert agg["time_upright"] == 1.0 and agg["peak_u"] == 7.0 and agg["ess_share"] == pytest.approx(0.25)
    none = aggregate({**per, "success": torch.zeros(4, dtype=torch.bool)})
    assert math.isnan(none["swingup_time"]) and all(math.isnan(v) for v in none["swingup_time_ci95"])
