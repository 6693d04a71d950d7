# MPE simple spread: agents cover distinct landmarks and avoid collisions.
# IPPO (independent per-agent MLP policies, no communication): the paper's second baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
simple_spread_ippo:
  base: base/defaults.yaml
  env: mpe/simple_spread
  cohet:
    variant: ippo
