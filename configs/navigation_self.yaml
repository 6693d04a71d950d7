# VMAS navigation: each agent must reach the landmark of its own colour.
# CoHet_self: r_int = error of the agent's own dynamics model (Eq. 6 with j = i), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
navigation_self:
  base: base/defaults.yaml
  env: navigation
  variant: cohet_self
