# HetGPPO: per-agent GNN policies (Eq. 1).
# Reference profile v2 (docs/reference_profile.md), reverse_transport; everything else is in
# base/reverse_transport.yaml and base/common.yaml.
reference_v2_reverse_transport_hetgppo:
  base: base/reverse_transport.yaml
  variant: hetgppo  # this file's variant
  policy:
    comm_radius: 0.65  # authors' reverse transport script 652e0bb
