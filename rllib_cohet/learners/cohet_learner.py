"""CoHet on top of a PPO learner: the intrinsic-reward connector and the dynamics models.

:class:`CoHetLearnerMixin` adds to a PPO learner's pipeline the next observations and
:class:`~rllib_cohet.connectors.CoHetIntrinsicReward` (after ``NumpyToTensor``, i.e. before
GAE), and gives the learner-only dynamics module its own optimizer and learning rate. It is
combined with each policy learner below (the paper: CoHet works with any decentralised
policy optimiser). Its settings are one :class:`~rllib_cohet.settings.IntrinsicSettings`,
read once in ``build()`` (``self.intrinsic``); the agent order and the observation layout
are the dynamics module's (from the config, i.e. the env's).
"""

from __future__ import annotations

import torch
from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.connectors.common.add_observations_from_episodes_to_batch import (
    AddObservationsFromEpisodesToBatch,
)
from ray.rllib.connectors.common.numpy_to_tensor import NumpyToTensor
from ray.rllib.connectors.learner import AddNextObservationsFromEpisodesToTrainBatch
from ray.rllib.utils.minibatch_utils import MiniBatchCyclicIterator

from rllib_cohet.connectors.cohet_intrinsic_reward import CoHetIntrinsicReward
from rllib_cohet.learners.fast_torch_learner import FastPPOTorchLearner
from rllib_cohet.learners.gradient_all_reduce import AllReduceGradientsMixin
from rllib_cohet.learners.hetgppo_learner import HetGPPOLearner
from rllib_cohet.rl_modules.dynamics_module import DYNAMICS_MODULE_ID
from rllib_cohet.rllib_compat import iterator_batch, learner_connector, learner_module_spec
from rllib_cohet.settings import IntrinsicSettings


class CoHetLearnerMixin(AllReduceGradientsMixin):
    """Mixed in before a ``PPOTorchLearner`` subclass (see the module docstring).

    Several learners average all gradients, the dynamics models' too, by one all-reduce
    (:class:`~rllib_cohet.learners.gradient_all_reduce.AllReduceGradientsMixin`): the
    intrinsic-reward connector calls the dynamics models directly, past any DDP wrapper.
    """

    def build(self) -> None:
        #: The CoHet settings, read once from the config.
        self.intrinsic = IntrinsicSettings.from_learner_config(self.config)
        # The dynamics models see one agent's spaces (RLlib fills in only the agents').
        specs = learner_module_spec(self).rl_module_specs
        agent_spec = next(s for mid, s in specs.items() if mid != DYNAMICS_MODULE_ID)
        specs[DYNAMICS_MODULE_ID].observation_space = agent_spec.observation_space
        specs[DYNAMICS_MODULE_ID].action_space = agent_spec.action_space
        super().build()
        dynamics = self.module[DYNAMICS_MODULE_ID]
        space = self.module[dynamics.agent_ids[0]].action_space
        pipeline = learner_connector(self)
        pipeline.insert_after(
            AddObservationsFromEpisodesToBatch, AddNextObservationsFromEpisodesToTrainBatch()
        )
        pipeline.insert_after(
            NumpyToTensor,
            CoHetIntrinsicReward(
                settings=self.intrinsic,
                agent_ids=dynamics.agent_ids,
                layout=dynamics.layout,
                action_low=space.low,
                action_high=space.high,
                normalize_actions=self.config.normalize_actions,
                clip_actions=self.config.clip_actions,
            ),
        )

    def _create_iterator_if_necessary(self, **kwargs):
        iterator = super()._create_iterator_if_necessary(**kwargs)
        epochs = self.intrinsic.dynamics_epochs
        if epochs is None or not isinstance(iterator, MiniBatchCyclicIterator):
            return iterator
        return _DynamicsEpochs(iterator, epochs)

    def configure_optimizers_for_module(self, module_id, config=None) -> None:
        if module_id != DYNAMICS_MODULE_ID:
            return super().configure_optimizers_for_module(module_id, config)
        module = self.module[module_id]
        self.register_optimizer(
            module_id=module_id,
            optimizer_name="dynamics",
            optimizer=torch.optim.Adam(module.parameters()),
            params=self.get_parameters(module),
            lr_or_lr_schedule=self.intrinsic.dynamics_lr,
        )


class _DynamicsEpochs:
    """Passes ``iterator``'s minibatches through; the dynamics models' rows only for the
    first ``epochs`` passes over the data (their loss and optimizer step then stop until the
    next update), PPO's as many as it asks for."""

    def __init__(self, iterator, epochs: int) -> None:
        self.iterator, self.epochs = iterator, epochs
        self.rows = len(iterator_batch(iterator).policy_batches.get(DYNAMICS_MODULE_ID, ()))

    def __iter__(self):
        seen = 0
        for minibatch in self.iterator:
            if seen >= self.epochs * self.rows:
                minibatch.policy_batches.pop(DYNAMICS_MODULE_ID, None)
            else:
                seen += len(minibatch.policy_batches.get(DYNAMICS_MODULE_ID, ()))
            yield minibatch


class CoHetPPOLearner(CoHetLearnerMixin, FastPPOTorchLearner):
    """CoHet with independent per-agent PPO (IPPO)."""


class CoHetHetGPPOLearner(CoHetLearnerMixin, HetGPPOLearner):
    """CoHet with HetGPPO (aligned minibatches, joint embeddings before GAE)."""


#: policy learner -> the same learner with CoHet.
COHET_LEARNERS = {
    PPOTorchLearner: CoHetPPOLearner,
    FastPPOTorchLearner: CoHetPPOLearner,
    HetGPPOLearner: CoHetHetGPPOLearner,
}

__all__ = ["COHET_LEARNERS", "CoHetHetGPPOLearner", "CoHetLearnerMixin", "CoHetPPOLearner"]
