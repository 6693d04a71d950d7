# IPPO: the HetGPPO agent network with communication off (the authors' IPPO).
# Reference profile v2 (docs/reference_profile.md), joint_passage; everything else is in
# base/joint_passage.yaml and base/common.yaml.
reference_v2_joint_passage_ippo:
  base: base/joint_passage.yaml
  variant: ippo  # this file's variant
