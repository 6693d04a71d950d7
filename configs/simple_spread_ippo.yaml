# MPE simple spread: agents cover distinct landmarks and avoid collisions.
# IPPO (the HetGPPO agent network with communication off): the paper's second baseline.
# RLlib's default MLP module instead: --set variant=ippo_mlp.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
simple_spread_ippo:
  base: base/defaults.yaml
  env: mpe/simple_spread
  variant: ippo
