"""ReLoBRaLo: weights follow the relative progress of each term and keep their sum."""

from __future__ import annotations

import torch

from drillpinn.training.balancing import ReLoBRaLo


def test_first_call_gives_unit_weights_and_sum_is_kept():
    b = ReLoBRaLo(3, alpha=0.0, temperature=1.0, saudade=0.0)
    g = torch.Generator().manual_seed(0)
    assert torch.equal(b.update(torch.tensor([1.0, 2.0, 3.0]), g), torch.ones(3))
    w = b.update(torch.tensor([1.0, 1.0, 3.0]), g)
    assert torch.isclose(w.sum(), torch.tensor(3.0))


def test_stalled_term_gets_more_weight():
    b = ReLoBRaLo(2, alpha=0.0, temperature=0.1, saudade=0.0)
    g = torch.Generator().manual_seed(0)
    b.update(torch.tensor([1.0, 1.0]), g)
    w = b.update(torch.tensor([0.1, 1.0]), g)  # term 0 improved 10x, term 1 stalled
    assert w[1] > 0.99 * 2 and w[0] < 0.01


def test_state_round_trip():
    a = ReLoBRaLo(2)
    g = torch.Generator().manual_seed(0)
    for losses in ([1.0, 2.0], [0.5, 1.5], [0.4, 1.0]):
        a.update(torch.tensor(losses), g)
    b = ReLoBRaLo(2)
    b.load_state_dict(a.state_dict())
    g1, g2 = torch.Generator().manual_seed(1), torch.Generator().manual_seed(1)
    assert torch.equal(
        a.update(torch.tensor([0.3, 0.9]), g1), b.update(torch.tensor([0.3, 0.9]), g2)
    )
