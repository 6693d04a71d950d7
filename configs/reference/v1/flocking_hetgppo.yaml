# HetGPPO: per-agent GNN policies (Eq. 1).
# Reference profile v1 (docs/reference_profile.md), flocking; everything else is in
# base/flocking.yaml and base/common.yaml.
reference_flocking_hetgppo:
  base: base/flocking.yaml
  variant: hetgppo  # this file's variant
  policy:
    comm_radius: 0.75  # authors' late flocking script
