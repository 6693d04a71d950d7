"""An RLlib ``MultiAgentEnv`` view of one VMAS sub-env: the stock (reference) path.

RLlib's stock :class:`~ray.rllib.env.multi_agent_env_runner.MultiAgentEnvRunner` vectorises
a ``MultiAgentEnv`` as copies stepped in a Python loop, so this class wraps a
:class:`~rllib_cohet.envs.vmas_batch.VmasBatch` of one sub-env. It is the reference the
batched :class:`~rllib_cohet.envs.vmas_env_runner.VmasEnvRunner` is tested against, and the
path for anything that needs a plain ``MultiAgentEnv`` (e.g. ``num_envs_per_env_runner``
copies under the stock runner).

``env_config`` keys: see :class:`~rllib_cohet.envs.vmas_batch.VmasConfig`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from ray.rllib.env.multi_agent_env import MultiAgentEnv
from ray.rllib.utils.annotations import override
from ray.rllib.utils.typing import MultiAgentDict

from rllib_cohet.envs.vmas_batch import VmasBatch, VmasConfig
from rllib_cohet.process_setup import setup_process


class VmasMultiAgentEnv(MultiAgentEnv):
    """One VMAS sub-env with agent ids ``agent_0 .. agent_{n-1}``.

    Rewards are per agent, exactly as the scenario gives them. Episodes are truncated after
    ``max_steps`` (default 200) and terminated where the scenario reports done.
    """

    def __init__(self, config: dict[str, Any] | None = None) -> None:
        super().__init__()
        setup_process()
        self.vmas_config = VmasConfig.from_dict(dict(config or {}))
        self._first_seed = self.vmas_config.seed  # only the first reset uses it
        self.batch = VmasBatch(self.vmas_config, num_envs=1)
        self.layout = self.batch.layout
        self.agents = self.possible_agents = list(self.batch.agent_ids)
        self.observation_spaces = {aid: self.batch.observation_space for aid in self.agents}
        self.action_spaces = {aid: self.batch.action_space for aid in self.agents}
        self.observation_space = gym.spaces.Dict(self.observation_spaces)
        self.action_space = gym.spaces.Dict(self.action_spaces)

    @override(MultiAgentEnv)
    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[MultiAgentDict, MultiAgentDict]:
        if seed is None:
            seed, self._first_seed = self._first_seed, None
        obs = self.batch.reset(seed=seed)
        return self._per_agent(obs[0]), {aid: {} for aid in self.agents}

    @override(MultiAgentEnv)
    def step(self, action_dict: MultiAgentDict) -> tuple[MultiAgentDict, ...]:
        import torch

        actions = torch.as_tensor(np.stack([action_dict[aid] for aid in self.agents]))
        obs, rewards, terminated, truncated = self.batch.step(actions.unsqueeze(0).float())
        term, trunc = bool(terminated[0]), bool(truncated[0])
        rew = rewards[0].tolist()
        return (
            self._per_agent(obs[0]),
            {aid: r for aid, r in zip(self.agents, rew, strict=True)},
            {**{aid: term for aid in self.agents}, "__all__": term},
            {**{aid: trunc for aid in self.agents}, "__all__": trunc},
            {aid: {} for aid in self.agents},
        )

    def _per_agent(self, obs) -> MultiAgentDict:
        obs = obs.cpu().numpy()
        return {aid: obs[k] for k, aid in enumerate(self.agents)}
