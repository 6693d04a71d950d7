"""Learner connector pieces."""

from rllib_cohet.connectors.add_joint_embeddings import AddJointEmbeddings

__all__ = ["AddJointEmbeddings"]
