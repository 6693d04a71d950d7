# MPE simple spread: agents cover distinct landmarks and avoid collisions.
# CoHet_team: r_int = misalignment with the neighbours' predictions (Eqs. 3-6), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
simple_spread_team:
  base: base/defaults.yaml
  env: mpe/simple_spread
  cohet:
    variant: cohet_team
