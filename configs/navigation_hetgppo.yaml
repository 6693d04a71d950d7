# VMAS navigation: each agent must reach the landmark of its own colour.
# HetGPPO (per-agent GNN policies, Eq. 1), no intrinsic reward: the paper's baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
navigation_hetgppo:
  base: base/defaults.yaml
  env: navigation
  variant: hetgppo
