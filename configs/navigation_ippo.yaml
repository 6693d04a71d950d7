# VMAS navigation: each agent must reach the landmark of its own colour.
# IPPO (the HetGPPO agent network with communication off): the paper's second baseline.
# RLlib's default MLP module instead: --set cohet.variant=ippo_mlp.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
navigation_ippo:
  base: base/defaults.yaml
  env: navigation
  cohet:
    variant: ippo
