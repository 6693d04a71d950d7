# HetGPPO: per-agent GNN policies (Eq. 1).
# Reference profile v1 (docs/reference_profile.md), simple_spread; everything else is in
# base/simple_spread.yaml and base/common.yaml.
reference_simple_spread_hetgppo:
  base: base/simple_spread.yaml
  variant: hetgppo  # this file's variant
  policy:
    comm_radius: 0.45  # authors' late simple spread script
