# VMAS sampling: agents with lidars of different ranges collect one-time rewards on a grid.
# HetGPPO (per-agent GNN policies, Eq. 1), no intrinsic reward: the paper's baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
sampling_hetgppo:
  base: base/defaults.yaml
  env: sampling
  variant: hetgppo
