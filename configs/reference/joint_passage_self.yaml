# CoHet_self: r_int from the agent's own dynamics model, on HetGPPO.
# Reference profile v2 (docs/reference_profile.md), joint_passage; everything else is in
# base/joint_passage_cohet.yaml and base/common.yaml.
reference_v2_joint_passage_self:
  base: base/joint_passage_cohet.yaml
  variant: cohet_self  # this file's variant
