# MPE simple spread: agents cover distinct landmarks and avoid collisions.
# CoHet_self: r_int = error of the agent's own dynamics model (Eq. 6 with j = i), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
simple_spread_self:
  base: base/defaults.yaml
  env: mpe/simple_spread
  variant: cohet_self
