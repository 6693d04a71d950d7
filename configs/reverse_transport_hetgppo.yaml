# VMAS reverse transport: agents push a heavy package together toward a random goal.
# HetGPPO (per-agent GNN policies, Eq. 1), no intrinsic reward: the paper's baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
reverse_transport_hetgppo:
  base: base/defaults.yaml
  env: reverse_transport
  variant: hetgppo
