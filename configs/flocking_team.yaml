# VMAS flocking: agents flock around a landmark among random obstacles; collisions are penalised.
# CoHet_team: r_int = misalignment with the neighbours' predictions (Eqs. 3-6), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
flocking_team:
  base: base/defaults.yaml
  env: flocking
  variant: cohet_team
