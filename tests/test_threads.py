from __future__ import annotations

import pytest
import torch

from clare.threads import torch_threads


def test_torch_threads_sets_the_count_in_the_block_and_restores_it_even_on_error():
    before = torch.get_num_threads()
    other = 1 if before != 1 else 2
    with torch_threads(other):
        assert torch.get_num_threads() == other
    assert torch.get_num_threads() == before
    with pytest.raises(RuntimeError), torch_threads(other):
        raise RuntimeError("boom")
    assert torch.get_num_threads() == before
    with torch_threads(0):  # clamped: torch refuses 0 threads
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before
