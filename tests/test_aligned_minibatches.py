"""Minibatch rows stay aligned across agents in every epoch, with shuffling on."""

import numpy as np
import pytest
from ray.rllib.policy.sample_batch import MultiAgentBatch, SampleBatch
from ray.rllib.utils.minibatch_utils import MiniBatchCyclicIterator

from rllib_cohet.learners import AlignedMiniBatchIterator

ROWS, AGENTS = 60, 3


def _batch():
    # Each row carries its (sub-env, timestep) id; every agent has the same ids in order.
    return MultiAgentBatch(
        {f"agent_{k}": SampleBatch({"row": np.arange(ROWS), "x": np.arange(ROWS) * 10 + k})
         for k in range(AGENTS)},
        env_steps=ROWS,
    )


def _aligned(minibatch) -> bool:
    rows = [b["row"] for b in minibatch.policy_batches.values()]
    return all(np.array_equal(rows[0], r) for r in rows[1:])


def _run(iterator_cls, epochs=4, size=25):
    np.random.seed(0)
    it = iterator_cls(_batch(), num_epochs=epochs, minibatch_size=size,
                      shuffle_batch_per_epoch=True)
    return list(it)


def test_aligned_iterator_keeps_rows_aligned_in_every_minibatch():
    minibatches = _run(AlignedMiniBatchIterator)
    assert len(minibatches) == 10  # ceil(4 epochs * 60 rows / 25)
    assert all(_aligned(mb) for mb in minibatches)
    # other columns travel with their row
    for mb in minibatches:
        for k, b in enumerate(mb.policy_batches.values()):
            assert np.array_equal(b["x"], b["row"] * 10 + k)


def test_aligned_iterator_shuffles_and_covers_each_epoch():
    rows = np.concatenate([mb.policy_batches["agent_0"]["row"] for mb in _run(
        AlignedMiniBatchIterator, epochs=2, size=20)])
    first, second = rows[:ROWS], rows[ROWS:]
    assert sorted(first) == sorted(second) == list(range(ROWS))  # every row once per epoch
    assert not np.array_equal(first, np.arange(ROWS)) and not np.array_equal(first, second)


def test_stock_iterator_misaligns_rows():
    """The check above fails with RLlib's stock iterator: it shuffles each agent on its own."""
    minibatches = _run(MiniBatchCyclicIterator)
    assert not all(_aligned(mb) for mb in minibatches)


def test_unequal_agent_batches_are_refused():
    batch = _batch()
    batch.policy_batches["agent_2"] = SampleBatch({"row": np.arange(ROWS - 1)})
    with pytest.raises(ValueError, match="equally long"):
        list(AlignedMiniBatchIterator(batch, minibatch_size=10, num_epochs=1))


@pytest.mark.parametrize("size", [20, 25, 60, 70])
def test_minibatches_are_the_rows_of_one_permutation_per_epoch(size):
    """Slices of each epoch's gathered order, or (across an epoch's end) a row-by-row gather:
    either way the rows, in order, of one fresh permutation per epoch, drawn when the epoch
    ends (hand-computed here from the same seed). Sizes 20 and 60 divide the batch, 25 and 70
    make minibatches that span two epochs."""
    np.random.seed(0)
    orders = [np.random.permutation(ROWS) for _ in range(8)]
    expected = np.concatenate(orders)
    minibatches = _run(AlignedMiniBatchIterator, epochs=3, size=size)
    got = np.concatenate([mb.policy_batches["agent_1"]["row"] for mb in minibatches])
    assert len(minibatches) == -(-3 * ROWS // size)
    assert np.array_equal(got, expected[:len(got)])
    assert all(len(mb.policy_batches["agent_1"]) == size for mb in minibatches)
    for mb in minibatches:
        b = mb.policy_batches["agent_1"]
        assert np.array_equal(b["x"], b["row"] * 10 + 1)
