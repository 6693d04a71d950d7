# VMAS joint passage: two linked agents pass a narrow gap in a wall.
# HetGPPO (per-agent GNN policies, Eq. 1), no intrinsic reward: the paper's baseline.
# Everything else is shared: base/defaults.yaml and the defaults in rllib_cohet/settings.py.
joint_passage_hetgppo:
  base: base/defaults.yaml
  env: joint_passage
  variant: hetgppo
