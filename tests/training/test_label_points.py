"""The label points of the data loss: uniform by default, weighted toward the bit on request."""

from __future__ import annotations

import torch

from drillpinn.training.module import label_indices


def _gen(seed: int = 0) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def test_zero_depth_weight_is_one_uniform_draw_over_the_grid():
    flat = label_indices(4, 256, 501, 100, 0.0, _gen())
    assert torch.equal(flat, torch.randint(0, 501 * 100, (4, 256), generator=_gen()))


def test_depth_weight_follows_the_linear_density():
    n_t, n_x, a = 51, 100, 3.0
    flat = label_indices(8, 20_000, n_t, n_x, a, _gen(1))
    assert flat.min() >= 0 and flat.max() < n_t * n_x
    x = (flat % n_x).double() / (n_x - 1)
    it = flat // n_x
    # density ∝ 1 + a·x on [0, 1]: mean x = (1/2 + a/3) / (1 + a/2) = 0.6 for a = 3
    assert abs(x.mean().item() - (0.5 + a / 3) / (1 + a / 2)) < 0.005
    # the bottom tenth holds ∫_0.9^1 (1 + 3x) dx / ∫_0^0.1 (1 + 3x) dx = 0.385 / 0.115 ≈ 3.35
    # times the top tenth's points
    ratio = (x > 0.9).double().mean() / (x < 0.1).double().mean()
    assert 3.1 < ratio.item() < 3.6
    # time stays uniform
    assert abs(it.double().mean().item() - (n_t - 1) / 2) < 0.3
