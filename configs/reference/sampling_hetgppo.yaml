# HetGPPO: per-agent GNN policies (Eq. 1).
# Reference profile v2 (docs/reference_profile.md), sampling; everything else is in
# base/sampling.yaml and base/common.yaml.
reference_v2_sampling_hetgppo:
  base: base/sampling.yaml
  variant: hetgppo  # this file's variant
  policy:
    comm_radius: 0.5  # authors' sampling script 63d7d0f
