"""VMAS for RLlib: scenarios, heterogeneity, the MultiAgentEnv adapter, the batched EnvRunner."""

from rllib_cohet.envs.obs_layout import ObsLayout
from rllib_cohet.envs.scenarios import SCENARIOS
from rllib_cohet.envs.vmas_batch import VmasBatch, VmasConfig
from rllib_cohet.envs.vmas_env_runner import VmasEnvRunner
from rllib_cohet.envs.vmas_multi_agent_env import VmasMultiAgentEnv

__all__ = [
    "SCENARIOS",
    "ObsLayout",
    "VmasBatch",
    "VmasConfig",
    "VmasEnvRunner",
    "VmasMultiAgentEnv",
]
