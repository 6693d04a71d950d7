# VMAS sampling: agents with lidars of different ranges collect one-time rewards on a grid.
# IPPO (the HetGPPO agent network with communication off): the paper's second baseline.
# RLlib's default MLP module instead: --set variant=ippo_mlp.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
sampling_ippo:
  base: base/defaults.yaml
  env: sampling
  variant: ippo
