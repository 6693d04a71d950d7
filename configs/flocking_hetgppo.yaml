# VMAS flocking: agents flock around a landmark among random obstacles; collisions are penalised.
# HetGPPO (per-agent GNN policies, Eq. 1), no intrinsic reward: the paper's baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
flocking_hetgppo:
  base: base/defaults.yaml
  env: flocking
  variant: hetgppo
