# VMAS sampling: agents with lidars of different ranges collect one-time rewards on a grid.
# CoHet_team: r_int = misalignment with the neighbours' predictions (Eqs. 3-6), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
sampling_team:
  base: base/defaults.yaml
  env: sampling
  variant: cohet_team
