# VMAS navigation: each agent must reach the landmark of its own colour.
# IPPO (independent per-agent MLP policies, no communication): the paper's second baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
navigation_ippo:
  base: base/defaults.yaml
  env: navigation
  cohet:
    variant: ippo
