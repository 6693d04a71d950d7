# MPE simple spread: agents cover distinct landmarks and avoid collisions.
# IPPO (the HetGPPO agent network with communication off): the paper's second baseline.
# RLlib's default MLP module instead: --set cohet.variant=ippo_mlp.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
simple_spread_ippo:
  base: base/defaults.yaml
  env: mpe/simple_spread
  cohet:
    variant: ippo
