# HetGPPO: per-agent GNN policies (Eq. 1).
# Reference profile v2 (docs/reference_profile.md), joint_passage; everything else is in
# base/joint_passage.yaml and base/common.yaml.
reference_v2_joint_passage_hetgppo:
  base: base/joint_passage.yaml
  variant: hetgppo  # this file's variant
  policy:
    comm_radius: 0.75  # authors' joint passage script 5e97511
