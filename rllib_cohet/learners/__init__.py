"""PPO learners: aligned minibatches across agents; HetGPPO's joint value features.

The RLlib learners are imported lazily (PEP 562), so the Ray-free parts
(:mod:`rllib_cohet.learners.joint_ppo_terms`) import on a machine without Ray.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rllib_cohet.learners.aligned_minibatch_iterator import AlignedMiniBatchIterator
    from rllib_cohet.learners.aligned_ppo_learner import AlignedPPOTorchLearner
    from rllib_cohet.learners.fast_torch_learner import (
        FastPPOTorchLearner,
        FastTorchLearnerMixin,
    )
    from rllib_cohet.learners.hetgppo_learner import HetGPPOLearner

__all__ = [
    "AlignedMiniBatchIterator", "AlignedPPOTorchLearner", "FastPPOTorchLearner",
    "FastTorchLearnerMixin", "HetGPPOLearner",
]

_LAZY = {
    "AlignedMiniBatchIterator": "rllib_cohet.learners.aligned_minibatch_iterator",
    "AlignedPPOTorchLearner": "rllib_cohet.learners.aligned_ppo_learner",
    "FastPPOTorchLearner": "rllib_cohet.learners.fast_torch_learner",
    "FastTorchLearnerMixin": "rllib_cohet.learners.fast_torch_learner",
    "HetGPPOLearner": "rllib_cohet.learners.hetgppo_learner",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
