"""PPO learners: aligned minibatches across agents; HetGPPO's joint value features."""

from rllib_cohet.learners.aligned_minibatch_iterator import AlignedMiniBatchIterator
from rllib_cohet.learners.aligned_ppo_learner import AlignedPPOTorchLearner
from rllib_cohet.learners.fast_torch_learner import FastPPOTorchLearner, FastTorchLearnerMixin
from rllib_cohet.learners.hetgppo_learner import HetGPPOLearner

__all__ = [
    "AlignedMiniBatchIterator", "AlignedPPOTorchLearner", "FastPPOTorchLearner",
    "FastTorchLearnerMixin", "HetGPPOLearner",
]
