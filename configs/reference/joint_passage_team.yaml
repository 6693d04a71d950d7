# CoHet_team: r_int from the neighbours' dynamics models, on HetGPPO.
# Reference profile v2 (docs/reference_profile.md), joint_passage; everything else is in
# base/joint_passage_cohet.yaml and base/common.yaml.
reference_v2_joint_passage_team:
  base: base/joint_passage_cohet.yaml
  variant: cohet_team  # this file's variant
