"""rllib-cohet: CoHet and HetGPPO for heterogeneous multi-agent RL on VMAS, as an RLlib plugin.

Importing it changes nothing in the process: the malloc setting and torch's thread count are
made where a process is ours (:mod:`rllib_cohet.process_setup`).
"""

__version__ = "0.1.0"
