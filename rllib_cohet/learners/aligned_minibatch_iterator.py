"""Minibatches that stay row-aligned across agents, with shuffling on.

RLlib's :class:`~ray.rllib.utils.minibatch_utils.MiniBatchCyclicIterator` shuffles each
module's batch with its own permutation, so row ``r`` of agent 0 and row ``r`` of agent 1 come
from different timesteps (67% of rows were misaligned in a measurement). A GNN trained on
such minibatches silently learns from other timesteps' neighbours. This iterator draws ONE
permutation per epoch and takes the same rows from every module's batch, so row ``r`` of
every module is the same sub-env at the same timestep in every minibatch.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch
import tree
from ray.rllib.core.columns import Columns
from ray.rllib.policy.sample_batch import MultiAgentBatch, SampleBatch
from ray.rllib.utils.minibatch_utils import MiniBatchCyclicIterator


def take_rows(batch: SampleBatch, rows: np.ndarray) -> SampleBatch:
    """The rows ``rows`` of ``batch``, in that order (a copy).

    Tensors are gathered with one ``index_select`` on a tensor index made once per call
    (indexing a tensor with a NumPy array converts the array on every column).
    """
    data = dict(batch)
    infos = data.pop(Columns.INFOS, None)
    index = torch.from_numpy(rows)

    def take(v):
        if isinstance(v, torch.Tensor):
            return v.index_select(0, index.to(v.device))
        return v[rows]

    out = SampleBatch(tree.map_structure(take, data))
    if infos is not None:
        out[Columns.INFOS] = [infos[i] for i in rows]
    return out


class AlignedMiniBatchIterator(MiniBatchCyclicIterator):
    """Cycles through equally long module batches in one shared (shuffled) row order.

    Same contract as :class:`MiniBatchCyclicIterator`: ``num_total_minibatches`` minibatches
    of ``minibatch_size`` rows per module, a new order each time the data is used up (an
    epoch). Every module batch must have the same number of rows; recurrent (sequence)
    batches are not supported. Its own copies of the arguments (``batch``, ...) are what it
    reads; the parent's private attributes are not.
    """

    def __init__(self, batch: MultiAgentBatch, *, num_epochs: int = 1,
                 minibatch_size: int, shuffle_batch_per_epoch: bool = False,
                 num_total_minibatches: int = 0, **kwargs) -> None:
        super().__init__(batch, num_epochs=num_epochs, minibatch_size=minibatch_size,
                         shuffle_batch_per_epoch=shuffle_batch_per_epoch,
                         num_total_minibatches=num_total_minibatches, **kwargs)
        self.batch, self.minibatch_size = batch, minibatch_size
        self.shuffle = shuffle_batch_per_epoch
        self.num_total_minibatches = num_total_minibatches or self.num_minibatches(
            batch, num_epochs=num_epochs, minibatch_size=minibatch_size)

    def __iter__(self) -> Iterator[MultiAgentBatch]:
        batches = self.batch.policy_batches
        lengths = {mid: len(b) for mid, b in batches.items()}
        if len(set(lengths.values())) != 1:
            raise ValueError(
                "Aligned minibatches need equally long module batches (one row per agent "
                f"and timestep); got rows per module {lengths}."
            )
        if any(Columns.SEQ_LENS in b for b in batches.values()):
            raise ValueError("AlignedMiniBatchIterator does not support recurrent batches.")
        n = next(iter(lengths.values()))
        shuffle = self.shuffle
        order = np.random.permutation(n) if shuffle else np.arange(n)
        cursor = 0
        for _ in range(self.num_total_minibatches):
            rows, need = [], self.minibatch_size
            while need > 0:
                take = order[cursor : cursor + need]
                rows.append(take)
                need -= len(take)
                cursor += len(take)
                if cursor >= n:  # epoch done: a new shared order
                    cursor = 0
                    order = np.random.permutation(n) if shuffle else order
            rows = np.concatenate(rows)
            yield MultiAgentBatch(
                {mid: take_rows(b, rows) for mid, b in batches.items()}, len(self.batch)
            )
