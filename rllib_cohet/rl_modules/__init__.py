"""RLModules: HetGPPO's per-agent module and the MultiRLModule running the joint forward."""

from rllib_cohet.rl_modules.hetgppo_agent_module import HETGPPO_DEFAULTS, HetGPPOAgentModule
from rllib_cohet.rl_modules.hetgppo_multi_rl_module import HetGPPOMultiRLModule

__all__ = ["HETGPPO_DEFAULTS", "HetGPPOAgentModule", "HetGPPOMultiRLModule"]
