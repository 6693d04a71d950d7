"""The HetGPPO learner: aligned minibatches, and joint embeddings ahead of GAE."""

from __future__ import annotations

from ray.rllib.connectors.learner import GeneralAdvantageEstimation
from ray.rllib.utils.annotations import override

from rllib_cohet.connectors.add_joint_embeddings import AddJointEmbeddings
from rllib_cohet.learners.aligned_ppo_learner import AlignedPPOTorchLearner
from rllib_cohet.rllib_compat import learner_connector


class HetGPPOLearner(AlignedPPOTorchLearner):
    """:class:`AlignedPPOTorchLearner` + :class:`AddJointEmbeddings` right before GAE."""

    @override(AlignedPPOTorchLearner)
    def build(self) -> None:
        super().build()
        learner_connector(self).insert_before(GeneralAdvantageEstimation, AddJointEmbeddings())
