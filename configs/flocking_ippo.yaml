# VMAS flocking: agents flock around a landmark among random obstacles; collisions are penalised.
# IPPO (the HetGPPO agent network with communication off): the paper's second baseline.
# RLlib's default MLP module instead: --set variant=ippo_mlp.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
flocking_ippo:
  base: base/defaults.yaml
  env: flocking
  variant: ippo
