# VMAS reverse transport: agents push a heavy package together toward a random goal.
# IPPO (the HetGPPO agent network with communication off): the paper's second baseline.
# RLlib's default MLP module instead: --set variant=ippo_mlp.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
reverse_transport_ippo:
  base: base/defaults.yaml
  env: reverse_transport
  variant: ippo
