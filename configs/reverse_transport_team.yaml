# VMAS reverse transport: agents push a heavy package together toward a random goal.
# CoHet_team: r_int = misalignment with the neighbours' predictions (Eqs. 3-6), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
reverse_transport_team:
  base: base/defaults.yaml
  env: reverse_transport
  variant: cohet_team
