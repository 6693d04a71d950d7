# VMAS flocking: agents flock around a landmark among random obstacles; collisions are penalised.
# CoHet_self: r_int = error of the agent's own dynamics model (Eq. 6 with j = i), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
flocking_self:
  base: base/defaults.yaml
  env: flocking
  variant: cohet_self
