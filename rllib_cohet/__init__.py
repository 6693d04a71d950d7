"""rllib-cohet: CoHet and HetGPPO for heterogeneous multi-agent RL on VMAS, as an RLlib plugin."""

from rllib_cohet.allocator import keep_freed_memory
from rllib_cohet.threads import pin_torch_threads

keep_freed_memory()
pin_torch_threads()

__all__ = ["keep_freed_memory", "pin_torch_threads"]
__version__ = "0.1.0"
