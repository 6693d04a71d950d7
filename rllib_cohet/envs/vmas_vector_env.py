"""The ``self.env`` of :class:`~rllib_cohet.envs.VmasEnvRunner`: spaces in RLlib's terms.

RLlib's EnvRunner base class and its connector builders read the (single-agent-dict) spaces
of a vectorised multi-agent env from ``self.env``; this thin view gives them those of a
:class:`~rllib_cohet.envs.vmas_batch.VmasBatch`. Stepping goes through ``.batch``.
"""

from __future__ import annotations

import gymnasium as gym

from rllib_cohet.envs.vmas_batch import VmasBatch


class VmasVectorEnv:
    """Spaces and lifecycle of a :class:`VmasBatch`, as RLlib expects of ``EnvRunner.env``."""

    def __init__(self, batch: VmasBatch) -> None:
        self.batch = batch
        self.num_envs = batch.num_envs
        self.possible_agents = self.agents = list(batch.agent_ids)
        self.single_observation_space = gym.spaces.Dict(
            {aid: batch.observation_space for aid in self.agents}
        )
        self.single_action_space = gym.spaces.Dict({aid: batch.action_space for aid in self.agents})
        self.observation_space = self.single_observation_space
        self.action_space = self.single_action_space

    @property
    def unwrapped(self) -> VmasVectorEnv:
        return self

    def get_observation_space(self, agent_id: str) -> gym.Space:
        return self.batch.observation_space

    def get_action_space(self, agent_id: str) -> gym.Space:
        return self.batch.action_space

    def close(self) -> None:
        """VMAS holds no external resources; nothing to release."""
