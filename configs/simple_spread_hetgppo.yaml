# MPE simple spread: agents cover distinct landmarks and avoid collisions.
# HetGPPO (per-agent GNN policies, Eq. 1), no intrinsic reward: the paper's baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
simple_spread_hetgppo:
  base: base/defaults.yaml
  env: mpe/simple_spread
  variant: hetgppo
