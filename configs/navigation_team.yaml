# VMAS navigation: each agent must reach the landmark of its own colour.
# CoHet_team: r_int = misalignment with the neighbours' predictions (Eqs. 3-6), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
navigation_team:
  base: base/defaults.yaml
  env: navigation
  variant: cohet_team
