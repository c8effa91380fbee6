"""The data module's split of the wells among DDP ranks."""

from __future__ import annotations

import pytest

from drillpinn.data.datamodule import EpochSeededSampler


@pytest.mark.parametrize("n", [6, 7])
def test_ranks_share_the_single_process_order_by_stride(n):
    single = EpochSeededSampler(n, seed=3)
    single.set_epoch(2)
    order = list(single)
    shares = []
    for rank in range(2):
        sampler = EpochSeededSampler(n, seed=3, rank=rank, world=2)
        sampler.set_epoch(2)
        shares.append(list(sampler))
        assert len(shares[-1]) == len(sampler) == -(-n // 2)
    # rank r holds positions r, r + 2, …: batches of B/2 per rank interleave into those of B
    interleaved = [w for pair in zip(*shares, strict=True) for w in pair]
    assert interleaved[:n] == order
    assert interleaved[n:] == order[: len(interleaved) - n]  # the padding repeats the first wells


def test_epochs_reshuffle_and_validation_keeps_the_order():
    a, b = EpochSeededSampler(8, seed=0, rank=1, world=2), EpochSeededSampler(8, seed=0)
    first = list(a)
    a.set_epoch(1)
    assert list(a) != first
    assert list(EpochSeededSampler(5, 0, rank=1, world=2, shuffle=False)) == [1, 3, 0]
    assert sorted(b) == list(range(8))


def test_a_rank_outside_the_world_is_refused():
    with pytest.raises(ValueError, match="rank 2 is not in"):
        EpochSeededSampler(4, seed=0, rank=2, world=2)
