"""PPO learner whose minibatches stay row-aligned across agents (same sub-env, same step)."""

from __future__ import annotations

from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.utils.annotations import override
from ray.rllib.utils.minibatch_utils import MiniBatchCyclicIterator

from rllib_cohet.learners.aligned_minibatch_iterator import AlignedMiniBatchIterator
from rllib_cohet.learners.diversity_metrics import DiversityMetricsMixin
from rllib_cohet.learners.fast_torch_learner import FastPPOTorchLearner
from rllib_cohet.learners.gradient_all_reduce import AllReduceGradientsMixin
from rllib_cohet.learners.shared_parameters import SharedParametersMixin
from rllib_cohet.rllib_compat import cyclic_iterator_args


class AlignedPPOTorchLearner(
    AllReduceGradientsMixin, DiversityMetricsMixin, SharedParametersMixin, FastPPOTorchLearner
):
    """``PPOTorchLearner`` with :class:`AlignedMiniBatchIterator` minibatches (and the cheaper
    optimizer step of :class:`FastPPOTorchLearner`).

    Needed by every model whose agents exchange messages in the loss (HetGPPO): the
    minibatch rows of all agents must be the same sub-env at the same timestep. With
    ``num_learners >= 2`` the gradients are averaged by
    :class:`~rllib_cohet.learners.gradient_all_reduce.AllReduceGradientsMixin` (DDP wrappers
    would miss the joint forward's calls into other agents' networks). With parameter
    sharing, :class:`~rllib_cohet.learners.shared_parameters.SharedParametersMixin` weights
    the shared agents' losses and ties their parameters after each update;
    :class:`~rllib_cohet.learners.diversity_metrics.DiversityMetricsMixin` logs SND every
    ``diversity.snd_interval`` updates.
    """

    @override(PPOTorchLearner)
    def _create_iterator_if_necessary(self, *, shuffle_batch_per_epoch: bool = False, **kwargs):
        # RLlib's bookkeeping (skips, minibatch counts), then swap in the aligned iterator.
        stock = super()._create_iterator_if_necessary(shuffle_batch_per_epoch=False, **kwargs)
        if not isinstance(stock, MiniBatchCyclicIterator):
            return stock  # None (skip), a dummy iterator (no minibatching), or data iterators
        args = cyclic_iterator_args(stock)
        return AlignedMiniBatchIterator(
            args.batch,
            num_epochs=kwargs.get("num_epochs", 1),
            minibatch_size=args.minibatch_size,
            shuffle_batch_per_epoch=shuffle_batch_per_epoch and kwargs.get("num_epochs", 1) > 1,
            num_total_minibatches=args.num_total_minibatches,
        )
