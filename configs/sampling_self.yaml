# VMAS sampling: agents with lidars of different ranges collect one-time rewards on a grid.
# CoHet_self: r_int = error of the agent's own dynamics model (Eq. 6 with j = i), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
sampling_self:
  base: base/defaults.yaml
  env: sampling
  variant: cohet_self
