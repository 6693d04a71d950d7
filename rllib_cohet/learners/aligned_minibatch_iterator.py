"""Minibatches that stay row-aligned across agents, with shuffling on.

RLlib's :class:`~ray.rllib.utils.minibatch_utils.MiniBatchCyclicIterator` shuffles each
module's batch with its own permutation, so row ``r`` of agent 0 and row ``r`` of agent 1 come
from different timesteps (67% of rows were misaligned in a measurement). A GNN trained on
such minibatches silently learns from other timesteps' neighbours. This iterator draws ONE
permutation per epoch and takes the same rows from every module's batch, so row ``r`` of
every module is the same sub-env at the same timestep in every minibatch.

Each epoch's order is gathered once per module and column (one ``index_select`` each); the
minibatches inside it are then slices of that copy (views). Only a minibatch that spans two
epochs (or is larger than the batch) is gathered row by row. The rows and their order are the
same either way.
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


def slice_rows(batch: SampleBatch, start: int, stop: int) -> SampleBatch:
    """The rows ``start`` to ``stop`` of ``batch`` (views of its tensors and arrays)."""
    data = dict(batch)
    infos = data.pop(Columns.INFOS, None)
    out = SampleBatch(tree.map_structure(lambda v: v[start:stop], data))
    if infos is not None:
        out[Columns.INFOS] = infos[start:stop]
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
        shuffle, size = self.shuffle, self.minibatch_size
        order = np.random.permutation(n) if shuffle else np.arange(n)
        epoch: dict | None = None  # every module's batch in ``order`` (made when first used)
        cursor = 0
        for _ in range(self.num_total_minibatches):
            if cursor + size <= n:  # inside this epoch's order: views of one gather per epoch
                if epoch is None:
                    epoch = {mid: take_rows(b, order) for mid, b in batches.items()}
                parts = {mid: slice_rows(b, cursor, cursor + size) for mid, b in epoch.items()}
                cursor += size
            else:  # across the end of an epoch (or larger than it): gathered row by row
                rows, need = [], size
                while need > 0:
                    take = order[cursor : cursor + need]
                    rows.append(take)
                    need -= len(take)
                    cursor += len(take)
                    if cursor >= n:  # epoch done: a new shared order
                        cursor, epoch = 0, None
                        order = np.random.permutation(n) if shuffle else order
                rows = np.concatenate(rows)
                parts = {mid: take_rows(b, rows) for mid, b in batches.items()}
            if cursor >= n:  # epoch done: a new shared order
                cursor, epoch = 0, None
                order = np.random.permutation(n) if shuffle else order
            yield MultiAgentBatch(parts, len(self.batch))
