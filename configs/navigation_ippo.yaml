# VMAS navigation: each agent must reach the landmark of its own colour.
# IPPO (the HetGPPO agent network with communication off): the paper's second baseline.
# RLlib's default MLP module instead: --set variant=ippo_mlp.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
navigation_ippo:
  base: base/defaults.yaml
  env: navigation
  variant: ippo
