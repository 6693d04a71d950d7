# VMAS reverse transport: agents push a heavy package together toward a random goal.
# IPPO (independent per-agent MLP policies, no communication): the paper's second baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
reverse_transport_ippo:
  base: base/defaults.yaml
  env: reverse_transport
  cohet:
    variant: ippo
