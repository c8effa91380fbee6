"""Collocation sampler and surface-signal interpolation."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from drillpinn.physics import interpolate_signal, sample_collocation


def test_shapes_ranges_and_boundaries():
    pts = sample_collocation(3, 64, torch.Generator().manual_seed(0), n_boundary=5)
    assert pts.interior.shape == (3, 64, 2) and pts.top.shape == pts.bit.shape == (3, 5, 2)
    assert pts.interior.min() >= 0 and pts.interior.max() <= 1
    assert torch.all(pts.top[..., 1] == 0) and torch.all(pts.bit[..., 1] == 1)
    assert 0 <= pts.top[..., 0].min() and pts.bit[..., 0].max() <= 1
    assert sample_collocation(1, 64, torch.Generator()).top.shape == (1, 8, 2)


def test_seeded_and_deterministic():
    a = sample_collocation(2, 16, torch.Generator().manual_seed(42))
    b = sample_collocation(2, 16, torch.Generator().manual_seed(42))
    c = sample_collocation(2, 16, torch.Generator().manual_seed(43))
    assert torch.equal(a.interior, b.interior) and torch.equal(a.top, b.top)
    assert not torch.equal(a.interior, c.interior)


def test_bad_sizes_raise():
    with pytest.raises(ValueError, match="positive"):
        sample_collocation(0, 16, torch.Generator())


def test_interpolate_signal_is_exact_on_linear_signals():
    t = torch.linspace(0, 1, 21, dtype=torch.float64)
    signal = torch.stack([3 * t + 1, -2 * t])  # (batch=2, time=21)
    query = torch.tensor([[0.0, 0.123, 1.0], [0.05, 0.5, 0.999]], dtype=torch.float64)
    got = interpolate_signal(signal, query)
    expected = torch.stack([3 * query[0] + 1, -2 * query[1]])
    np.testing.assert_allclose(got.numpy(), expected.numpy(), rtol=1e-13, atol=1e-15)


def test_interpolate_signal_hold():
    signal = torch.tensor([[0.0, 10.0, 20.0]])  # samples at t̂ = 0, 0.5, 1
    query = torch.tensor([[0.0, 0.49, 0.5, 0.99, 1.0]])
    got = interpolate_signal(signal, query, mode="hold")
    assert got.tolist() == [[0.0, 0.0, 10.0, 10.0, 20.0]]
    with pytest.raises(ValueError, match="mode"):
        interpolate_signal(signal, query, mode="cubic")
