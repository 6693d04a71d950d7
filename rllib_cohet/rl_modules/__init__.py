"""RLModules: HetGPPO's per-agent module and the MultiRLModule running the joint forward.

The fair IPPO (:class:`IPPOAgentModule`, :class:`IPPOMultiRLModule`) is the same network and
joint forward with communication off.
"""

from rllib_cohet.rl_modules.hetgppo_agent_module import HetGPPOAgentModule, IPPOAgentModule
from rllib_cohet.rl_modules.hetgppo_multi_rl_module import HetGPPOMultiRLModule, IPPOMultiRLModule

__all__ = [
    "HetGPPOAgentModule",
    "HetGPPOMultiRLModule",
    "IPPOAgentModule",
    "IPPOMultiRLModule",
]
