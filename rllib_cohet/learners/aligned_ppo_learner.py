"""PPO learner whose minibatches stay row-aligned across agents (same sub-env, same step)."""

from __future__ import annotations

from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.utils.annotations import override
from ray.rllib.utils.minibatch_utils import MiniBatchCyclicIterator

from rllib_cohet.learners.aligned_minibatch_iterator import AlignedMiniBatchIterator
from rllib_cohet.threads import pin_torch_threads


class AlignedPPOTorchLearner(PPOTorchLearner):
    """``PPOTorchLearner`` with :class:`AlignedMiniBatchIterator` minibatches.

    Needed by every model whose agents exchange messages in the loss (HetGPPO): the
    minibatch rows of all agents must be the same sub-env at the same timestep. One local
    Learner only: with ``num_learners > 1`` RLlib wraps sub-modules in DDP, and the joint
    forward would call other agents' networks past DDP's hooks.
    """

    @override(PPOTorchLearner)
    def build(self) -> None:
        pin_torch_threads()
        if self.config.num_learners > 1:
            raise ValueError(
                f"num_learners={self.config.num_learners}: HetGPPO's joint forward needs one "
                "Learner (set config.learners(num_learners=0 or 1))."
            )
        super().build()

    @override(PPOTorchLearner)
    def _create_iterator_if_necessary(self, *, shuffle_batch_per_epoch: bool = False, **kwargs):
        # RLlib's bookkeeping (skips, minibatch counts), then swap in the aligned iterator.
        stock = super()._create_iterator_if_necessary(shuffle_batch_per_epoch=False, **kwargs)
        if not isinstance(stock, MiniBatchCyclicIterator):
            return stock  # None (skip), a dummy iterator (no minibatching), or data iterators
        return AlignedMiniBatchIterator(
            stock._batch,
            num_epochs=kwargs.get("num_epochs", 1),
            minibatch_size=stock._minibatch_size,
            shuffle_batch_per_epoch=shuffle_batch_per_epoch and kwargs.get("num_epochs", 1) > 1,
            num_total_minibatches=stock._num_total_minibatches,
        )
