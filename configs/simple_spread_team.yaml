# MPE simple spread: agents cover distinct landmarks and avoid collisions.
# CoHet_team: r_int = misalignment with the neighbours' predictions (Eqs. 3-6), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
simple_spread_team:
  base: base/defaults.yaml
  env: mpe/simple_spread
  variant: cohet_team
