# VMAS reverse transport: agents push a heavy package together toward a random goal.
# CoHet_self: r_int = error of the agent's own dynamics model (Eq. 6 with j = i), on HetGPPO.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
reverse_transport_self:
  base: base/defaults.yaml
  env: reverse_transport
  variant: cohet_self
