"""VMAS for RLlib: scenarios, heterogeneity, the MultiAgentEnv adapter, the batched EnvRunner.

The RLlib classes (:class:`VmasEnvRunner`, :class:`VmasMultiAgentEnv`) are imported lazily
(PEP 562), so :class:`VmasBatch` and the other Ray-free parts import on a machine without Ray
(the GPU check's Ray-free tier).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rllib_cohet.envs.obs_layout import ObsLayout
from rllib_cohet.envs.scenarios import SCENARIOS
from rllib_cohet.envs.vmas_batch import VmasBatch, VmasConfig

if TYPE_CHECKING:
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

_LAZY = {
    "VmasEnvRunner": "rllib_cohet.envs.vmas_env_runner",
    "VmasMultiAgentEnv": "rllib_cohet.envs.vmas_multi_agent_env",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
