# VMAS flocking: agents flock around a landmark among random obstacles; collisions are penalised.
# IPPO (independent per-agent MLP policies, no communication): the paper's second baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/config.py.
flocking_ippo:
  base: base/defaults.yaml
  env: flocking
  cohet:
    variant: ippo
