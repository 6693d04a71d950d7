# HetGPPO: per-agent GNN policies (Eq. 1).
# Reference profile v1 (docs/reference_profile.md), navigation; everything else is in
# base/navigation.yaml and base/common.yaml.
reference_navigation_hetgppo:
  base: base/navigation.yaml
  variant: hetgppo  # this file's variant
  policy:
    comm_radius: 0.75  # authors' late navigation script
