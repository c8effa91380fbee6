"""Rank zero from the environment that Lightning's DDP launcher and torchrun set."""

from __future__ import annotations

import pytest

from drillpinn.distributed import is_rank_zero


@pytest.mark.parametrize(
    ("environ", "expected"),
    [
        ({}, True),  # not distributed
        ({"LOCAL_RANK": "0", "NODE_RANK": "0"}, True),  # Lightning's rank 0 after the launch
        ({"LOCAL_RANK": "1"}, False),  # the process Lightning's ddp launcher started
        ({"LOCAL_RANK": "0", "NODE_RANK": "1"}, False),  # the first process of the second node
        ({"RANK": "3", "LOCAL_RANK": "0"}, False),  # torchrun
    ],
)
def test_rank_zero_from_the_environment(environ, expected):
    assert is_rank_zero(environ) is expected


def test_a_malformed_rank_is_refused_with_its_name():
    with pytest.raises(ValueError, match="LOCAL_RANK='one'"):
        is_rank_zero({"LOCAL_RANK": "one"})
